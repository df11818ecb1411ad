"""Helpers shared by the example analysis scripts (examples/*/analyse.py): history files,
dumps, energy figures and the pressure-smoothness indicator eta_p of docs/theory.md (66)-(69).

The files are read by :mod:`pfsph.io`; ``read_history`` is that module's, kept here for the
scripts that import it from ``pfsph.analysis``."""

import os

import numpy as np

from .io import read_frames, read_history


def energy_figures(t, E):
    """E_final/E0, the largest E(t)/E0 - 1 and the largest rise above the running minimum / E0."""
    E0 = E[0]
    rise = np.max(E - np.minimum.accumulate(E)) / abs(E0)
    return E[-1] / E0, np.max(E) / E0 - 1.0, rise


def read_dump(path):
    """Frames of a LAMMPS text dump as (step, dict column -> array sorted by id)."""
    return [(fr.timestep, fr.sorted("id").as_dict()) for fr in read_frames(path)]


def shepard_eta(X, p, hratio=1.3):
    """eta_p = ||p - S(p)|| / ||p - mean p|| with S the Shepard average of the Wendland C2 kernel
    (support 2h, h = hratio dx) over the reference lattice X (uniform volumes); also returns the
    two norms so that a run can be averaged with a fixed normaliser."""
    d = X.shape[1]
    dx = np.min(
        [np.min(np.diff(np.unique(np.round(X[:, a], 9)))) for a in range(d) if len(np.unique(np.round(X[:, a], 9))) > 1]
    )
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


def print_eta(dumpfile, dims=3, last=False):
    """The eta_p line the examples print, from the dump's pressure column (nothing without the
    dump); returns the eta_p history (step, eta, |p - S p|, |p - mean p|) or None."""
    if not os.path.exists(dumpfile):
        return None
    eta = eta_history(dumpfile, dims)
    if len(eta):
        tail = f"last {eta[-1, 1]:.4f}, " if last else ""
        print(
            f"eta_p over {len(eta)} dump frames: mean {np.nanmean(eta[:, 1]):.4f}, {tail}"
            f"fixed-normaliser mean {eta[:, 2].mean() / eta[:, 3].mean():.4f}"
        )
    return eta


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
    d = h[rows, first : first + 4]
    return {
        "eta_p": d[:, 0].mean(),
        "c_N": d[:, 1].mean(),
        "hg_mean": d[:, 2].mean(),
        "hg_max": d[:, 2].max(),
        "rough_fixed": d[:, 3].mean(),
    }


def print_detectors(h, first, t=None, window=None, label="over the run"):
    d = plugin_detectors(h, first, t, window)
    if d:
        print(
            f"compute pfsph/global detectors, time means {label}: eta_p {d['eta_p']:.4f}, "
            f"c_N {d['c_N']:.4g}, hourglass error {d['hg_mean']:.4g} (max {d['hg_max']:.4g}), "
            f"fixed-normaliser roughness {d['rough_fixed']:.4g}"
        )


def pick(frames, k):
    """k frames evenly spread over the run (always the first and the last)."""
    idx = np.unique(np.round(np.linspace(0, len(frames) - 1, min(k, len(frames)))).astype(int))
    return [frames[i] for i in idx]


def steptime(hist, fmt="t = {:.3g} s", scale=1.0):
    """step -> panel title, from the history file's step and time columns (else 'step N')."""
    if hist and os.path.exists(hist):
        h = read_history(hist)
        return lambda step: fmt.format(scale * np.interp(step, h[:, 0], h[:, 1]))
    return lambda step: f"step {step}"


def print_energy(t, E, minJ):
    """The min J and energy lines every example prints (E non-increasing within 0.5 % passes)."""
    rf, emax, rise = energy_figures(t, E)
    print(f"min J over the run {minJ.min():.6g} (at t = {t[np.argmin(minJ)]:.4g} s)")
    print(
        f"energy: E0 = {E[0]:.6g} J, E_end/E0 = {rf:.6f}, max E/E0 - 1 = {emax:.3e}, "
        f"largest rise above the running minimum = {100 * rise:.3f} % of E0 "
        f"({'above' if rise > 0.005 else 'within'} 0.5 %)"
    )


def print_swing(t, y, name, unit, short):
    """The peak (largest |y|) and final value of a history y(t), and when it first returns
    through 0 (half a period of a swinging body)."""
    k = np.argmax(np.abs(y))
    print(f"{name}: peak {y[k]:.6g} {unit} at t = {t[k]:.4g} s; final {y[-1]:.6g} {unit}")
    s = np.where(np.diff(np.sign(y[1:])) != 0)[0]
    if len(s):
        print(f"{short} first returns through 0 at t = {t[s[0] + 1]:.4g} s (half period)")


def plot_histories(x, panels, xlabel, out, figsize=None):
    """Stacked history panels [(y, ylabel), ...] against x, written to the PNG file out; a panel
    (y, ylabel, "log") has a logarithmic y axis.  figsize defaults to (7, 3 per panel)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(len(panels), 1, figsize=figsize or (7, 3 * len(panels)), sharex=True)
    for axi, (y, label, *scale) in zip(ax, panels):
        (axi.semilogy if scale == ["log"] else axi.plot)(x, y)
        axi.set_ylabel(label)
    ax[-1].set_xlabel(xlabel)
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def column_panel(ax, frame, vmax, title, size=4):
    """One 3D panel of the 1 x 1 x 6 m column (bending, twisting, large): the particles of a dump
    frame at their current positions coloured by pressure in [-vmax, vmax]; returns the scatter
    (for the colour bar)."""
    sc = ax.scatter(
        frame["x"],
        frame["y"],
        frame["z"],
        c=frame["pressure"],
        cmap="coolwarm",
        vmin=-vmax,
        vmax=vmax,
        s=size,
        depthshade=False,
    )
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(0, 6.2)
    ax.set_box_aspect((1, 1, 3.1))
    ax.view_init(elev=15, azim=-60)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([-1, 0, 1])
    ax.set_yticks([-1, 0, 1])
    return sc


def punch_work(h, vpunch):
    """The punch's work since the first row of an examples/punch history: compute pfsph/global's
    external work c_e[15] (column 14), which counts the particle on the symmetry plane with its
    share 1/2 like the energies; histories without that column: the trapezoid rule on the power
    -fy * (-vpunch) (fy column 7, t column 1), which counts it in full."""
    if h.shape[1] > 14:
        return h[:, 14] - h[0, 14]
    power = h[:, 7] * vpunch
    return np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(h[:, 1]))])
