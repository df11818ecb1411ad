"""Key figures of a twisting-column run (in.twisting): reads the history file (fix ave/time) and,
if present, the dump for the pressure-smoothness indicator eta_p (docs/theory.md (66)-(69), §13).

    python analyse.py [twist.dat] [dump.twisting] [--plot twist.png]

History columns: step t KE SE TE minJ corner_x corner_y corner_z twist_wrapped pmax pmin,
then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
The top-corner twist angle is unwrapped here from the corner's position about the Z axis.
"""

import argparse

import numpy as np

from pfsph.analysis import plot_histories, print_detectors, print_energy, print_eta, print_swing, read_history


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="twist.dat")
    ap.add_argument("dump", nargs="?", default="dump.twisting")
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    t, E, minJ = h[:, 1], h[:, 4], h[:, 5]
    theta = np.unwrap(np.arctan2(h[:, 7], h[:, 6])) - np.arctan2(h[0, 7], h[0, 6])
    print(f"steps {int(h[-1, 0])}, end time {t[-1]:.6g} s")
    print_energy(t, E, minJ)
    print_swing(t, theta, "top-corner twist", "rad", "twist")
    print(f"top-corner height: min z = {h[:, 8].min():.6g} m")
    print(f"pressure range over the run [{h[:, 11].min():.4g}, {h[:, 10].max():.4g}] Pa")
    print_detectors(h, 12)
    print_eta(a.dump)
    if a.plot:
        plot_histories(t, [(theta, "top-corner twist (rad)"), (E / E[0], "$E/E_0$")], "t (s)", a.plot)


if __name__ == "__main__":
    main()
