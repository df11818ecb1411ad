"""Key figures of a spinning-cube run (in.spinning_cube): reads the history file (fix ave/time).

    python analyse.py [spin.dat] [--plot spin.png]

History columns: step t KE SE TE minJ Px Py Pz Lx Ly Lz pmax pmin (momenta about the origin),
then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
Drifts are relative to |L(0)| (angular) and to the linear-momentum scale M omega a / 2 (rim speed).
"""

import argparse

import numpy as np

from pfsph.analysis import plot_histories, print_detectors, print_energy, read_history


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="spin.dat")
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    t, E, minJ = h[:, 1], h[:, 4], h[:, 5]
    P, L = h[:, 6:9], h[:, 9:12]
    L0 = np.linalg.norm(L[0])
    dL = np.linalg.norm(L - L[0], axis=1) / L0
    # |L0| = I omega, I = M a^2 / 6 (unit cube, a = 1): the momentum scale M omega a / 2 = 3 |L0| / a
    pscale = 3.0 * L0
    dP = np.linalg.norm(P - P[0], axis=1) / pscale
    print(f"steps {int(h[-1, 0])}, end time {t[-1]:.6g} s")
    print_energy(t, E, minJ)
    k = np.argmax(E > E[0] * 1.005)
    if E.max() > E[0] * 1.005:
        print(f"energy first exceeds 1.005 E0 at t = {t[k]:.4g} s")
    print(
        f"angular momentum: |L0| = {L0:.10g}, relative drift max {dL.max():.3e}, end {dL[-1]:.3e} "
        f"(Lz end/start = {L[-1, 2] / L[0, 2]:.10f})"
    )
    print(f"linear momentum: relative drift max {dP.max():.3e} (|P| max {np.abs(P).max():.3e} kg m/s)")
    print_detectors(h, 14)
    if a.plot:
        panels = [(E / E[0], "$E/E_0$"), (np.maximum(dL, 1e-17), "$|L-L_0|/|L_0|$", "log"), (minJ, "min J")]
        plot_histories(t, panels, "t (s)", a.plot, figsize=(7, 8))


if __name__ == "__main__":
    main()
