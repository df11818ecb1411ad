"""Tip errors of the 1D rod against the exact square/triangle waves (docs/theory.md (70)-(72)).

python analyse.py [tip.dat ...]      # files written by in.rod1d (-var out NAME)
"""

import sys

from pfsph.cases import read_history, rod_errors

for fn in sys.argv[1:] or ["tip.dat"]:
    d = read_history(fn)
    r = rod_errors(d[:, 1], d[:, 2], d[:, 3])
    print(
        f"{fn}: tip-u RMS {100 * r['rms']:.3f} %, velocity overshoot {100 * r['overshoot']:.1f} %, "
        f"period error {100 * r['period_error']:+.3f} %"
    )
