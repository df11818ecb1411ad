"""Pictures of a twisting-column run (in.twisting): the deformed column in 3D with the particles
coloured by pressure at several dump times; the twist and energy histories come from
analyse.py --plot.

    python plot.py [dump.twisting] [--hist twist.dat] [--frames 4] [--out twisting_pressure.png]
"""

import argparse

import numpy as np

from pfsph.analysis import column_panel, pick, read_dump, steptime


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dump", nargs="?", default="dump.twisting")
    ap.add_argument("--hist", default="twist.dat")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--out", default="twisting_pressure.png")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = read_dump(a.dump)
    time_of = steptime(a.hist, "t = {:.3g} s")
    sel = pick(frames, a.frames)
    vmax = max(max(np.percentile(np.abs(f["pressure"]), 99) for _, f in sel), 1.0)  # clip the base corners
    fig = plt.figure(figsize=(3.0 * len(sel) + 1.2, 6.0))
    for j, (step, f) in enumerate(sel):
        ax = fig.add_subplot(1, len(sel), j + 1, projection="3d")
        sc = column_panel(ax, f, vmax, time_of(step), size=4)
    fig.subplots_adjust(left=0.0, right=0.88, wspace=0.0)
    cax = fig.add_axes([0.9, 0.2, 0.015, 0.6])
    fig.colorbar(sc, cax=cax, label="pressure (Pa), clipped at the 99th percentile", extend="both")
    fig.suptitle(f"twisting column: pressure on the deformed shape ({len(sel[0][1]['x'])} particles)")
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
