"""Errors of the low-dispersion cube against the exact solution (docs/theory.md (73)-(74)).

    python analyse.py PREFIX N [CFL]     # PREFIX.*.dump written by in.cube_lowdisp -var out PREFIX
Prints the relative L2 errors of velocity and stress at every dumped phase (T/8, T/4, 3T/8).
"""

import glob
import sys

from pfsph.cases import cube_errors_from_dumps

prefix, n = sys.argv[1], int(sys.argv[2])
cfl = float(sys.argv[3]) if len(sys.argv) > 3 else 0.3
for r in cube_errors_from_dumps(glob.glob(f"{prefix}.*.dump"), n, cfl):
    print(f"t/T = {r['phase']:.4f}  e_v = {r['e_v']:.4e}  e_P = {r['e_P']:.4e}")
