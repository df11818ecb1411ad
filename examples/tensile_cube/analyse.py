"""Key figures of a tensile-cube run (in.tensile_cube): reads the history file (fix ave/time) and,
if present, the dump for the pressure-smoothness indicator eta_p (docs/theory.md (66)-(69), §13).
The chequerboard figures c_N and eta_p are time means over the window [t0, t1] (5-10 ms).

    python analyse.py [tensile.dat] [dump.tensile_cube] [--window 0.005 0.010] [--plot t.png]

History columns: step t KE SE TE minJ top_uz pmax pmin cN,
then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
"""

import argparse
import os

import numpy as np

from pfsph.analysis import eta_history, plot_histories, print_detectors, print_energy, read_history


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="tensile.dat")
    ap.add_argument("dump", nargs="?", default="dump.tensile_cube")
    ap.add_argument("--window", nargs=2, type=float, default=[0.005, 0.010])
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    step, t, E, minJ, uz, cN = h[:, 0], h[:, 1], h[:, 4], h[:, 5], h[:, 6], h[:, 9]
    w = (t >= a.window[0]) & (t <= a.window[1])
    print(f"steps {int(step[-1])}, end time {t[-1]:.6g} s")
    print_energy(t, E, minJ)
    print(f"top-centre uz: max {uz.max():.6g} m at t = {t[np.argmax(uz)]:.4g} s")
    print(
        f"pressure range over the run [{h[:, 8].min():.4g}, {h[:, 7].max():.4g}] Pa; "
        f"in the window [{h[w, 8].min() if w.any() else np.nan:.4g}, {h[w, 7].max() if w.any() else np.nan:.4g}] Pa"
    )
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
            print(
                f"eta_p over {len(eta)} dump frames: mean {np.nanmean(eta[:, 1]):.4f}; in the window "
                f"({ww.sum()} frames): mean {np.nanmean(eta[ww, 1]) if ww.any() else np.nan:.4f}, "
                f"fixed-normaliser {eta[ww, 2].mean() / eta[ww, 3].mean() if ww.any() else np.nan:.4f}"
            )
    if a.plot:
        panels = [(uz, "top-centre $u_z$ (m)"), (E / E[0], "$E/E_0$"), (np.maximum(cN, 1e-16), "$c_N$", "log")]
        plot_histories(t, panels, "t (s)", a.plot, figsize=(7, 8))


if __name__ == "__main__":
    main()
