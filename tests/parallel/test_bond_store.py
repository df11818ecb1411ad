"""The bond store's reference bond vectors (docs/fix_pfsph_state.md, "Bond storage") are
recomputed from the reference positions instead of being stored, wherever that gives the stored
vectors to the bit.  That holds for a body that does not reach across a periodic boundary (free,
clamped or with mirror planes), and not for one bonded across a periodic boundary, which keeps
them.  Exchange buffers then carry the bonds without the vectors and the receiving rank
recomputes them from the ghosts' reference positions, so a struck bar that drifts across the
sub-domain boundary, with D2 (which reads the vectors) acting at its front, must give the same
bits on 1 and 2 ranks."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_lmp
from pfsph.io import error_lines, read_dump

DERIVED = "pfsph: the reference bond vectors are recomputed from the reference positions"


def _bar(boundary: str, box_hi: int, bar_hi: float) -> str:
    """A 4 x 4 rubber-like bar along x (spacing 0.1 m) from x = 0 to bar_hi lattice spacings, in a
    box from -1 (0 when periodic along x) to box_hi spacings."""
    lo = 0 if boundary.startswith("p") else -1
    return f"""
units           si
dimension       3
boundary        {boundary}
atom_modify     map array
lattice         sc 0.1
region          box block {lo} {box_hi} -1 4 -1 4
create_box      1 box
region          bar block 0 {bar_hi} 0 3.5 0 3.5
create_atoms    1 region bar
mass            1 1.0
pair_style      pfsph hratio 1.3
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.03 bin
"""


# a 16 x 4 x 4 bar struck at its left end (3 m/s against the rest) and drifting along x at
# 1.5 m/s in a fixed box, so that about half of it crosses x = 1.95 (the middle of the box: the
# 2-rank cut) in the run
STRUCK_BAR = (
    _bar("f f f", 40, 15.5)
    + """neigh_modify    every 1 delay 0 check yes
region          left block INF 0.5 INF INF INF INF
group           left region left
velocity        all set 1.5 0 0 units box
velocity        left set -1.5 0 0 units box
fix             step all pfsph/integrate
compute         s all pfsph/atom sensor
compute         smax all reduce max c_s
thermo_style    custom step c_smax
run             300
write_dump      all custom final.dump id x y z vx vy vz fx fy fz f_PFSPH_STATE[*] modify sort id format float %.17g
"""
)


@pytest.mark.mpi
def test_a_struck_bar_with_derived_bond_geometry_is_the_same_on_1_and_2_ranks(tmp_path):
    """D2 acts at the end of the run, particles migrate between the two ranks, and the 1- and
    2-rank runs agree to the bit; both say that the bond vectors are recomputed."""
    finals = {}
    for np_ in (1, 2):
        wd = tmp_path / f"np{np_}"
        wd.mkdir()
        deck = STRUCK_BAR if np_ == 1 else STRUCK_BAR.replace("create_box", "processors 2 1 1\ncreate_box")
        rc, out = run_lmp(deck, np=np_, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        assert out.count(DERIVED) == 1, out[-3000:]
        sw = [float(line.split()[1]) for line in out.splitlines() if line.strip().startswith("300 ")]
        assert sw and sw[-1] > 0.0, out[-3000:]  # D2 is on somewhere at the end
        finals[np_] = read_dump(wd / "final.dump")[0].sorted("id")
    a, b = finals[1], finals[2]
    x = a.col("x")
    assert x.min() < 1.95 < x.max()  # the bar started left of the cut (x <= 1.5) and crossed it
    for c in ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"] + [f"f_PFSPH_STATE[{k}]" for k in range(1, 10)]:
        assert np.array_equal(a.col(c), b.col(c)), c


def test_a_body_bonded_across_a_periodic_boundary_keeps_the_block(tmp_path):
    """A bar filling a box periodic along x is bonded to itself across the face: its ghosts' X0
    are those of their owners, the recomputed bond vectors would differ, and they are kept (no
    message).  The same bar in a shrink-wrapped box recomputes them."""
    run = """velocity        all set 0 1 0 units box
fix             step all pfsph/integrate angmom no
run             10
"""
    periodic = _bar("p s s", 10, 9.99) + run
    rc, out = run_lmp(periodic, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert DERIVED not in out
    rc, out = run_lmp(_bar("s s s", 10, 9.99) + run, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert out.count(DERIVED) == 1
