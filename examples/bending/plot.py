"""Pictures of a bending-column run (in.bending): the pressure on the deformed mid-plane Y = 0
(side view x-z, particles coloured by pressure) at several dump times; the tip and energy
histories come from analyse.py --plot.

    python plot.py [dump.bending] [--frames 6] [--out bending_pressure.png]
"""

import argparse

import numpy as np

from pfsph.analysis import pick, read_dump, steptime


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dump", nargs="?", default="dump.bending")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--hist", default="tip.dat", help="history file (step -> time for the titles)")
    ap.add_argument("--out", default="bending_pressure.png")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = read_dump(a.dump)
    time_of = steptime(a.hist)
    X = np.column_stack([frames[0][1][c] for c in "xyz"])  # step 0: the reference lattice
    y0 = X[np.argmin(np.abs(X[:, 1])), 1]
    mid = np.abs(X[:, 1] - y0) < 1e-9
    sel = pick(frames, a.frames)
    vmax = max(max(np.max(np.abs(f["pressure"][mid])) for _, f in sel), 1.0)
    fig, axs = plt.subplots(1, len(sel), figsize=(2.2 * len(sel) + 1.5, 4.8), sharey=True, constrained_layout=True)
    for ax, (step, f) in zip(np.atleast_1d(axs), sel):
        sc = ax.scatter(f["x"][mid], f["z"][mid], c=f["pressure"][mid], cmap="coolwarm", vmin=-vmax, vmax=vmax, s=12)
        ax.set_aspect("equal")
        ax.set_xlim(-4.5, 4.5)
        ax.set_ylim(-0.3, 6.4)
        ax.set_title(time_of(step), fontsize=9)
        ax.set_xlabel("x (m)")
    np.atleast_1d(axs)[0].set_ylabel("z (m)")
    fig.colorbar(sc, ax=axs, label="pressure (Pa)", shrink=0.8)
    fig.suptitle(f"bending column: pressure on the mid-plane Y = {y0:g} ({len(X)} particles)")
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
