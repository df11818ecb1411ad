"""Errors of the low-dispersion cube against the exact solution (docs/theory.md (73)-(74)).

    python analyse.py PREFIX N [CFL]     # PREFIX.*.dump written by in.cube_lowdisp -var out PREFIX
Prints the relative L2 errors of velocity and stress at every dumped phase (T/8, T/4, 3T/8), each
relative to the amplitude of its field (the largest exact |v| or Frobenius |P| over the particles
and over time: v at T/4, P at t = 0; pfsph.cases.LowDispersionCube.errors), so that e_P stays
finite at T/4, where the exact stress vanishes.
"""

import glob
import sys

from pfsph.cases import cube_errors_from_dumps


def errors(prefix, n, cfl=0.3):
    """The errors (dicts with step, phase, e_v, e_P) of the dumps PREFIX.*.dump of an n^3 run made
    with the given cfl (the deck's step, which lands on T/8, depends on it)."""
    return cube_errors_from_dumps(sorted(glob.glob(f"{prefix}.*.dump")), n, cfl)


def main(argv):
    prefix, n = argv[1], int(argv[2])
    cfl = float(argv[3]) if len(argv) > 3 else 0.3
    for r in errors(prefix, n, cfl):
        print(f"t/T = {r['phase']:.4f}  e_v = {r['e_v']:.4e}  e_P = {r['e_P']:.4e}")


if __name__ == "__main__":
    main(sys.argv)
