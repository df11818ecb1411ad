"""Analysis of a large twisting-column run (in.large): prints the figures README.md quotes (peak
twist of the top corner and its time, energy kept, min J) and, with --plot, draws the surface
particles of the deformed column coloured by pressure at the dump frames beside the twist angle
and energy histories.

    python analyse.py [dump.large] [--hist twist.dat] [--plot large.png] [--frames 3]
"""

import argparse

import numpy as np

from pfsph.analysis import column_panel, pick, read_dump, steptime
from pfsph.io import read_history


def twist_unwrapped(h):
    """The top corner's twist angle (column 7, wrapped to (-pi, pi]) made continuous in time."""
    return np.unwrap(h[:, 6])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dump", nargs="?", default="dump.large")
    ap.add_argument("--hist", default="twist.dat")
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--plot", metavar="PNG", help="write the picture to this file")
    a = ap.parse_args()

    h = read_history(a.hist)
    t, E, minJ, tw = h[:, 1], h[:, 4], h[:, 5], twist_unwrapped(h)
    k = int(np.argmax(tw))
    print(f"twist peak {tw[k]:.3f} rad at t = {t[k]:.4g} s; E_end/E0 {E[-1] / E[0]:.4f}; min J {minJ.min():.4f}")
    if not a.plot:
        return

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = read_dump(a.dump)
    time_of = steptime(a.hist, "t = {:.3g} s")
    sel = pick(frames, a.frames)
    vmax = max(max(np.percentile(np.abs(f["pressure"]), 99) for _, f in sel), 1.0)  # clip the base corners
    n = len(sel)
    fig = plt.figure(figsize=(2.6 * n + 6.0, 6.5))
    gs = fig.add_gridspec(2, n + 3, width_ratios=[1.0] * n + [0.05, 0.55, 1.4], wspace=0.15, hspace=0.3)
    for j, (step, f) in enumerate(sel):
        ax = fig.add_subplot(gs[:, j], projection="3d")
        sc = column_panel(ax, f, vmax, time_of(step), size=0.3)
    fig.colorbar(
        sc, cax=fig.add_subplot(gs[:, n]), label="pressure (Pa), clipped at the 99th percentile", extend="both"
    )
    ax = fig.add_subplot(gs[0, n + 2])
    ax.plot(t, tw, "k-")
    ax.set_ylabel("twist of the top corner (rad)")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(gs[1, n + 2])
    ax.plot(t, E / E[0], "k-")
    ax.set_ylabel("E / E0")
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
    nsurf = len(sel[0][1]["x"])
    fig.suptitle(f"twisting column: pressure on the deformed shape ({nsurf} surface particles shown)")
    fig.subplots_adjust(left=0.0, right=0.95, top=0.9, bottom=0.08)
    fig.savefig(a.plot, dpi=110)
    print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
