"""Key figures of a tensile-cube run (in.tensile_cube): reads the history file (fix ave/time) and,
if present, the dump for the pressure-smoothness indicator eta_p (formulation.md §10, §C6).
The chequerboard figures c_N and eta_p are time means over the window [t0, t1] (5-10 ms).

    python analyse.py [tensile.dat] [dump.tensile_cube] [--window 0.005 0.010] [--plot t.png]

History columns: step t KE SE TE minJ top_uz pmax pmin cN,
then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
"""
import argparse
import os

import numpy as np


def read_history(path):
    return np.loadtxt(path, comments="#", ndmin=2)


def energy_figures(t, E):
    """E_final/E0, the largest E(t)/E0 - 1 and the largest rise above the running minimum / E0."""
    E0 = E[0]
    rise = np.max(E - np.minimum.accumulate(E)) / abs(E0)
    return E[-1] / E0, np.max(E) / E0 - 1.0, rise


def read_dump(path):
    """Frames of a LAMMPS text dump as (step, dict column -> array sorted by id)."""
    frames = []
    with open(path) as f:
        lines = f.readlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1])
            n = int(lines[i + 3])
            cols = lines[i + 8].split()[2:]
            data = np.array([l.split() for l in lines[i + 9:i + 9 + n]], dtype=float)
            data = data[np.argsort(data[:, 0])]
            frames.append((step, {c: data[:, k] for k, c in enumerate(cols)}))
            i += 9 + n
        else:
            i += 1
    return frames


def shepard_eta(X, p, hratio=1.3):
    """eta_p = ||p - S(p)|| / ||p - mean p|| with S the Shepard average of the Wendland C2 kernel
    (support 2h, h = hratio dx) over the reference lattice X (uniform volumes); also returns the
    two norms so that a run can be averaged with a fixed normaliser."""
    d = X.shape[1]
    dx = np.min([np.min(np.diff(np.unique(np.round(X[:, a], 9)))) for a in range(d)
                 if len(np.unique(np.round(X[:, a], 9))) > 1])
    h = hratio * dx
    idx = np.rint((X - X.min(axis=0)) / dx).astype(int)
    shape = idx.max(axis=0) + 1
    grid = -np.ones(shape, dtype=int)
    grid[tuple(idx.T)] = np.arange(len(X))
    r = int(np.ceil(2 * h / dx))
    num = np.zeros(len(X))
    den = np.zeros(len(X))
    for off in np.ndindex(*([2 * r + 1] * d)):
        o = np.array(off) - r
        q = np.linalg.norm(o) * dx / h
        if q >= 2.0:
            continue
        w = (1 - q / 2) ** 4 * (2 * q + 1)
        j = idx + o
        ok = np.all((j >= 0) & (j < shape), axis=1)
        jj = -np.ones(len(X), dtype=int)
        jj[ok] = grid[tuple(j[ok].T)]
        ok &= jj >= 0
        num[ok] += w * p[jj[ok]]
        den[ok] += w
    S = num / den
    a = np.linalg.norm(p - S)
    b = np.linalg.norm(p - p.mean())
    return (a / b if b > 0 else np.nan), a, b


def eta_history(dumpfile, dims=3):
    frames = read_dump(dumpfile)
    keys = "xyz"[:dims]
    X = np.column_stack([frames[0][1][k] for k in keys])
    out = []
    for step, fr in frames[1:]:
        out.append((step,) + shepard_eta(X, fr["pressure"]))
    return np.array(out)


def plugin_detectors(h, first, t=None, window=None):
    """Means of the detector columns of compute pfsph/global (c_e[11..14]: eta_p, c_N, mean
    hourglass error, fixed-normaliser roughness) if the history has them; step 0 is skipped
    (p = 0 there).  With window = (t0, t1) only those times are averaged."""
    if h.shape[1] < first + 4:
        return None
    rows = np.arange(1, len(h))
    if window is not None and t is not None:
        rows = rows[(t[rows] >= window[0]) & (t[rows] <= window[1])]
    if len(rows) == 0:
        return None
    d = h[rows, first:first + 4]
    return {"eta_p": d[:, 0].mean(), "c_N": d[:, 1].mean(), "hg_mean": d[:, 2].mean(),
            "hg_max": d[:, 2].max(), "rough_fixed": d[:, 3].mean()}


def print_detectors(h, first, t=None, window=None, label="over the run"):
    d = plugin_detectors(h, first, t, window)
    if d:
        print(f"compute pfsph/global detectors, time means {label}: eta_p {d['eta_p']:.4f}, "
              f"c_N {d['c_N']:.4g}, hourglass error {d['hg_mean']:.4g} (max {d['hg_max']:.4g}), "
              f"fixed-normaliser roughness {d['rough_fixed']:.4g}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="tensile.dat")
    ap.add_argument("dump", nargs="?", default="dump.tensile_cube")
    ap.add_argument("--window", nargs=2, type=float, default=[0.005, 0.010])
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    step, t, E, minJ, uz, cN = h[:, 0], h[:, 1], h[:, 4], h[:, 5], h[:, 6], h[:, 9]
    rf, emax, rise = energy_figures(t, E)
    w = (t >= a.window[0]) & (t <= a.window[1])
    print(f"steps {int(step[-1])}, end time {t[-1]:.6g} s")
    print(f"min J over the run {minJ.min():.6g} (at t = {t[np.argmin(minJ)]:.4g} s)")
    print(f"energy: E0 = {E[0]:.6g} J, E_end/E0 = {rf:.6f}, max E/E0 - 1 = {emax:.3e}, "
          f"largest rise above the running minimum = {100 * rise:.3f} % of E0 "
          f"({'above' if rise > 0.005 else 'within'} 0.5 %)")
    print(f"top-centre uz: max {uz.max():.6g} m at t = {t[np.argmax(uz)]:.4g} s")
    print(f"pressure range over the run [{h[:, 8].min():.4g}, {h[:, 7].max():.4g}] Pa; "
          f"in the window [{h[w, 8].min() if w.any() else np.nan:.4g}, {h[w, 7].max() if w.any() else np.nan:.4g}] Pa")
    if w.any():
        print(f"c_N: mean over [{a.window[0]:g}, {a.window[1]:g}] s = {cN[w].mean():.4g}, max {cN[w].max():.4g}")
    print_detectors(h, 10)
    print_detectors(h, 10, t, a.window, label=f"over [{a.window[0]:g}, {a.window[1]:g}] s")
    if os.path.exists(a.dump):
        eta = eta_history(a.dump)
        if len(eta):
            dt = t[-1] / step[-1]
            te = eta[:, 0] * dt
            ww = (te >= a.window[0] - 0.5 * dt) & (te <= a.window[1] + 0.5 * dt)
            print(f"eta_p over {len(eta)} dump frames: mean {np.nanmean(eta[:, 1]):.4f}; in the window "
                  f"({ww.sum()} frames): mean {np.nanmean(eta[ww, 1]) if ww.any() else np.nan:.4f}, "
                  f"fixed-normaliser {eta[ww, 2].mean() / eta[ww, 3].mean() if ww.any() else np.nan:.4f}")
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        ax[0].plot(t, uz)
        ax[0].set_ylabel("top-centre $u_z$ (m)")
        ax[1].plot(t, E / E[0])
        ax[1].set_ylabel("$E/E_0$")
        ax[2].semilogy(t, np.maximum(cN, 1e-16))
        ax[2].set_ylabel("$c_N$")
        ax[2].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(a.plot, dpi=120)


if __name__ == "__main__":
    main()
