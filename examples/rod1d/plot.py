"""Picture of a rod1d run (in.rod1d): tip displacement and velocity against the exact
triangle / square waves of the clamped-free rod (peak u = v0 L / c, v = +-v0, period 4 L / c).

    python plot.py [tip.dat] [--L 1.0] [--v0 5.0] [--c 5000] [--out rod1d_tip.png]
"""

import argparse

import numpy as np

from pfsph.io import read_history


def exact(t, L, v0, c):
    """Tip u and v of the clamped-free rod with a uniform initial velocity v0."""
    T = 4 * L / c
    s = np.mod(t, T) / T  # phase in [0, 1)
    v = np.where((s < 0.25) | (s >= 0.75), v0, -v0)
    tri = np.where(s < 0.5, np.minimum(s, 0.5 - s), -np.minimum(s - 0.5, 1.0 - s))
    return 4 * tri * v0 * L / c, v  # peak v0 L / c at s = 1/4


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("hist", nargs="?", default="tip.dat")
    ap.add_argument("--L", type=float, default=1.0)
    ap.add_argument("--v0", type=float, default=5.0)
    ap.add_argument("--c", type=float, default=5000.0)
    ap.add_argument("--out", default="rod1d_tip.png")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = read_history(a.hist)
    t, u, v = h[:, 1], h[:, 2], h[:, 3]
    ue, ve = exact(t, a.L, a.v0, a.c)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    ax[0].plot(1e3 * t, 1e3 * ue, "k--", lw=1, label="exact")
    ax[0].plot(1e3 * t, 1e3 * u, "C0", lw=1.2, label="pfsph")
    ax[0].set_ylabel("tip u (mm)")
    ax[0].legend(loc="upper right")
    ax[1].plot(1e3 * t, ve, "k--", lw=1, label="exact")
    ax[1].plot(1e3 * t, v, "C3", lw=1.0, label="pfsph")
    ax[1].set_ylabel("tip v (m/s)")
    ax[1].set_xlabel("t (ms)")
    rms = np.sqrt(np.mean((u - ue) ** 2)) / (a.v0 * a.L / a.c)
    fig.suptitle(f"rod1d: clamped-free rod, tip response (u RMS error {100 * rms:.2f} % of the peak)")
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
