"""Key figures of a bending-column run (in.bending): reads the history file (fix ave/time) and,
if present, the dump for the pressure-smoothness indicator eta_p (docs/theory.md (66)-(69), §13).

    python analyse.py [tip.dat] [dump.bending] [--plot tip.png]

History columns: step t KE SE TE minJ tip_ux tip_uz pmax pmin,
then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
"""

import argparse

from pfsph.analysis import plot_histories, print_detectors, print_energy, print_eta, print_swing, read_history


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="tip.dat")
    ap.add_argument("dump", nargs="?", default="dump.bending")
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    t, E, minJ, ux = h[:, 1], h[:, 4], h[:, 5], h[:, 6]
    print(f"steps {int(h[-1, 0])}, end time {t[-1]:.6g} s")
    print_energy(t, E, minJ)
    print_swing(t, ux, "tip-centre ux", "m", "tip-centre ux")
    print(f"pressure range over the run [{h[:, 9].min():.4g}, {h[:, 8].max():.4g}] Pa")
    print_detectors(h, 10)
    print_eta(a.dump)
    if a.plot:
        plot_histories(t, [(ux, "tip-centre $u_x$ (m)"), (E / E[0], "$E/E_0$")], "t (s)", a.plot)


if __name__ == "__main__":
    main()
