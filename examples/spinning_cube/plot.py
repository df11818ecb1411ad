"""Picture of a spinning-cube run (in.spinning_cube): the relative angular-momentum drift
|L(t) - L(0)| / |L(0)| (log scale, momenta about the origin) and the kinetic, strain and total
energies over E0, from the history file the deck writes (spin.dat).

    python plot.py [spin.dat] [--out spinning_cube.png]

History columns: step t KE SE TE minJ Px Py Pz Lx Ly Lz pmax pmin (then the detectors).
"""

import argparse

import numpy as np

from pfsph.analysis import read_history


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("hist", nargs="?", default="spin.dat")
    ap.add_argument("--out", default="spinning_cube.png")
    a = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = read_history(a.hist)
    t, KE, SE, E = h[:, 1], h[:, 2], h[:, 3], h[:, 4]
    L = h[:, 9:12]
    dL = np.linalg.norm(L - L[0], axis=1) / np.linalg.norm(L[0])
    E0 = E[0]

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True, constrained_layout=True)
    nz = dL > 0  # the first row is exactly 0 (and so may be a few others)
    ax[0].semilogy(t[nz], dL[nz], "C0", lw=1)
    ax[0].set_ylabel("$|L(t) - L(0)|\\,/\\,|L(0)|$")
    ax[0].set_title(f"angular momentum: largest drift {dL.max():.2g}", fontsize=10)
    ax[1].plot(t, E / E0, "k", lw=1.4, label="total")
    ax[1].plot(t, KE / E0, "C3", lw=1, label="kinetic")
    ax[1].plot(t, SE / E0, "C2", lw=1, label="strain")
    ax[1].set_ylabel("$E(t)/E_0$")
    ax[1].set_xlabel("t (s)")
    ax[1].legend(loc="center right")
    ax[1].set_title(f"energy: E_end/E0 = {E[-1] / E0:.3f}", fontsize=10)
    fig.suptitle(f"spinning cube ({int(h[-1, 0])} steps to t = {t[-1]:.3g} s)")
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
