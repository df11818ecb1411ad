"""Pictures of a tensile-cube run (in.tensile_cube): the pressure on the deformed mid-plane
Y = 0.5 (side view x-z, particles coloured by pressure) at several dump times, where a
chequerboard would show as alternating colours; the u_z, energy and c_N histories come from
analyse.py --plot.

    python plot.py [dump.tensile_cube] [--hist tensile.dat] [--frames 6] [--out tensile_pressure.png]
"""

import argparse

import numpy as np

from pfsph.analysis import pick, read_dump, steptime


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dump", nargs="?", default="dump.tensile_cube")
    ap.add_argument("--hist", default="tensile.dat")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--out", default="tensile_pressure.png")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = read_dump(a.dump)
    time_of = steptime(a.hist, "t = {:.3g} ms", scale=1e3)
    X = np.column_stack([frames[0][1][c] for c in "xyz"])  # step 0: the reference lattice
    y0 = X[np.argmin(np.abs(X[:, 1] - 0.5)), 1]
    mid = np.abs(X[:, 1] - y0) < 1e-9
    sel = pick(frames, a.frames)
    # each panel on its own colour scale (the pressure changes sign and size through the run)
    fig, axs = plt.subplots(1, len(sel), figsize=(2.6 * len(sel) + 0.5, 4.0), sharey=True, constrained_layout=True)
    for ax, (step, f) in zip(np.atleast_1d(axs), sel):
        p = f["pressure"][mid]
        v = max(np.max(np.abs(p)), 1.0)
        sc = ax.scatter(f["x"][mid], f["z"][mid], c=p, cmap="coolwarm", vmin=-v, vmax=v, s=30)
        ax.set_aspect("equal")
        ax.set_xlim(-0.15, 1.15)
        ax.set_ylim(-0.05, 1.3)
        ax.set_title(time_of(step), fontsize=9)
        ax.set_xlabel("x (m)")
        cb = fig.colorbar(sc, ax=ax, orientation="horizontal", pad=0.02, aspect=15)
        cb.formatter.set_powerlimits((0, 0))
        cb.ax.tick_params(labelsize=7)
    np.atleast_1d(axs)[0].set_ylabel("z (m)")
    fig.suptitle(f"tensile cube: pressure (Pa) on the mid-plane Y = {y0:g} ({len(X)} particles)")
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
