"""Pictures of a punch run (in.punch, 2D plane strain): the particles on the deformed billet
coloured by pressure at several dump times (the symmetry half X >= 0; the punch is the top-left
third); the force and min J histories come from analyse.py --plot.

    python plot.py [dump.punch] [--hist punch.dat] [--frames 4] [--out punch_pressure.png]
"""

import argparse

import numpy as np

from pfsph.analysis import pick, read_dump, steptime


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dump", nargs="?", default="dump.punch")
    ap.add_argument("--hist", default="punch.dat")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--out", default="punch_pressure.png")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = read_dump(a.dump)
    time_of = steptime(a.hist, "t = {:.3g} ms", scale=1e3)
    sel = pick(frames, a.frames)
    vmax = max(max(np.max(np.abs(f["pressure"])) for _, f in sel), 1.0)
    fig, axs = plt.subplots(len(sel), 1, figsize=(7, 1.9 * len(sel) + 0.8), sharex=True, constrained_layout=True)
    for ax, (step, f) in zip(np.atleast_1d(axs), sel):
        sc = ax.scatter(1e3 * f["x"], 1e3 * f["y"], c=f["pressure"], cmap="coolwarm", vmin=-vmax, vmax=vmax, s=22)
        ax.set_aspect("equal")
        ax.set_xlim(-0.5, 31)
        ax.set_ylim(-0.5, 11)
        ax.set_ylabel("y (mm)")
        ax.set_title(time_of(step), fontsize=9)
    np.atleast_1d(axs)[-1].set_xlabel("x (mm)")
    fig.colorbar(sc, ax=axs, label="pressure (Pa)", shrink=0.8)
    fig.suptitle(f"punch: pressure on the deformed billet ({len(sel[0][1]['x'])} particles)")
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
