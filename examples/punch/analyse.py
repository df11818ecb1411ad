"""Key figures of a punch run (in.punch): reads the history file (fix ave/time) and, if present,
the dump for the pressure-smoothness indicator eta_p (docs/theory.md (66)-(69), §13).

    python analyse.py [punch.dat] [dump.punch] [--vpunch 10] [--plot punch.png]

History columns: step t KE SE TE minJ travel fy pmax pmin, where fy is the internal force on the
punch particles (N per m thickness); the punch pushes with -fy, so its power is -fy * (-vpunch).
The punch does work, so the energy figure is the budget E(t) - E0 - W(t) (W = punch work, from
the last column, compute pfsph/global's external work c_e[15], which weighs the particle on the
symmetry plane by its share 1/2 as the energies do): spurious energy creation shows as a positive
residual.  Then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
"""

import argparse

import numpy as np

from pfsph.analysis import plot_histories, print_detectors, print_eta, punch_work, read_history


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="punch.dat")
    ap.add_argument("dump", nargs="?", default="dump.punch")
    ap.add_argument("--vpunch", type=float, default=10.0)
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    t, E, minJ, travel, fy = h[:, 1], h[:, 4], h[:, 5], h[:, 6], h[:, 7]
    W = punch_work(h, a.vpunch)
    resid = E - E[0] - W
    scale = E[0] + W[-1]
    print(f"steps {int(h[-1, 0])}, end time {t[-1]:.6g} s, punch travel {1e3 * travel[-1]:.4g} mm")
    print(
        f"min J over the run {minJ.min():.6g} (at t = {t[np.argmin(minJ)]:.4g} s, "
        f"travel {1e3 * travel[np.argmin(minJ)]:.3g} mm)"
    )
    print(
        f"energy: E0 = {E[0]:.6g} J/m, E_end = {E[-1]:.6g} J/m, punch work W = {W[-1]:.6g} J/m, "
        f"E_end/(E0 + W) = {E[-1] / scale:.6f}"
    )
    print(
        f"budget residual (E - E0 - W)/(E0 + W_end): max {resid.max() / scale:+.3e}, "
        f"end {resid[-1] / scale:+.3e} ({'above' if resid.max() / scale > 0.005 else 'within'} +0.5 %)"
    )
    print(f"punch force -fy: end {-fy[-1]:.6g} N/m, largest magnitude {np.abs(fy).max():.6g} N/m")
    print(f"pressure range over the run [{h[:, 9].min():.4g}, {h[:, 8].max():.4g}] Pa")
    print_detectors(h, 10)
    print_eta(a.dump, dims=2, last=True)
    if a.plot:
        plot_histories(1e3 * travel, [(-fy, "punch force (N/m)"), (minJ, "min J")], "punch travel (mm)", a.plot)


if __name__ == "__main__":
    main()
