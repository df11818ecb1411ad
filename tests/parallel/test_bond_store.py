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


# the struck bar of 150 steps on 2 ranks, then a command that moves the particles between the
# ranks outside a run (LAMMPS clears the ghosts; the next run rebuilds them)
MOVED = STRUCK_BAR.replace("create_box", "processors 2 1 1\ncreate_box").split("run             300")[0] + (
    "compute         d all pfsph/atom hourglass psmooth\nrun             150\nbalance         1.0 x 0.3\n"
)
READ_BACK = """units           si
read_restart    state.restart
pair_style      pfsph hratio 1.3
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.03 bin
neigh_modify    every 1 delay 0 check yes
fix             step all pfsph/integrate
run             100
write_dump      all custom final.dump id x y z vx vy vz fx fy fz f_PFSPH_STATE[*] modify sort id format float %.17g
"""


@pytest.mark.mpi
def test_a_restart_written_without_the_ghosts_reads_back(tmp_path):
    """`write_restart noinit` after `balance` between runs: the ghosts are gone, so the bonds to
    particles of the other rank are written without their (recomputed) vectors, and the reading
    side recomputes them. The continuation is the one from a file written with the ghosts
    rebuilt (plain write_restart)."""
    finals = []
    for opt in ("noinit", ""):
        wd = tmp_path / (opt or "init")
        wd.mkdir()
        rc, out = run_lmp(MOVED + f"write_restart   state.restart {opt}\n", np=2, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        rc, out = run_lmp(READ_BACK, np=2, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        assert out.count(DERIVED) == 1, out[-3000:]
        finals.append(read_dump(wd / "final.dump")[0].sorted("id"))
    for c in ["x", "vx", "fx", "f_PFSPH_STATE[1]"]:
        assert np.array_equal(finals[0].col(c), finals[1].col(c)), c


@pytest.mark.mpi
def test_the_detectors_after_particles_moved_between_runs_say_what_to_do(tmp_path):
    """Between runs, after `balance` moved particles between the ranks, the detectors would read
    the last run's ghosts: an ERROR that names the remedy, and after `run 0 post no` they work and
    give the values of the same state without the balance."""
    dump = "write_dump      all custom d.dump id c_d[*] modify sort id format float %.17g\n"
    rc, out = run_lmp(MOVED + dump, np=2, cwd=tmp_path, timeout=120)
    assert rc != 0 or error_lines(out)
    assert "do 'run 0 post no' before evaluating them" in out, out[-3000:]
    values = []
    for extra in ("run             0 post no\n", None):
        wd = tmp_path / ("balanced" if extra else "plain")
        wd.mkdir()
        deck = MOVED + extra if extra else MOVED.replace("balance         1.0 x 0.3\n", "")
        rc, out = run_lmp(deck + dump, np=2, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        values.append(read_dump(wd / "d.dump")[0].sorted("id"))
    for c in ["c_d[1]", "c_d[2]"]:
        assert np.array_equal(values[0].col(c), values[1].col(c)), c
