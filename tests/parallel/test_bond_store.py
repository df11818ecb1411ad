"""The bond store's reference bond vectors (docs/fix_pfsph_state.md, "Bond storage") are
recomputed from the reference positions instead of being stored, wherever that gives the stored
vectors to the bit.  That holds for a body that does not reach across a periodic boundary (free,
clamped or with mirror planes), and not for one bonded across a periodic boundary, which keeps
them.  Exchange buffers then carry the bonds without the vectors and the receiving rank
recomputes them from the ghosts' reference positions, so a struck bar that drifts across the
sub-domain boundary, with D2 (which reads the vectors) acting at its front, must give the same
bits on 1 and 2 ranks.

Under `pair_style pfsph store lean` the store also leaves out each bond's flux record where it is,
to the bit, the partner's first record of its bond back (equal volumes, no mirror planes, no
bonds across a periodic boundary): the evaluation reads it from the partner's row, and from the
ghosts' copies of their owners' rows.  The trajectories are the same bits as under store full."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_lmp
from pfsph.io import error_lines, read_dump

DERIVED = "pfsph: the reference bond vectors are recomputed from the reference positions"
REVERSE = "pfsph: the flux records of the bonds are read from the partners' rows"


def _bar(boundary: str, box_hi: int, bar_hi: float, store: str = "full") -> str:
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
pair_style      pfsph hratio 1.3 store {store}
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
def test_a_struck_bar_with_derived_bond_geometry_is_the_same_on_1_and_2_ranks_and_in_both_stores(tmp_path):
    """D2 acts at the end of the run, particles migrate between the two ranks, and the 1- and
    2-rank runs agree to the bit, under store full and store lean (where the bonds to the other
    rank's particles read the ghosts' copies of the rows); all say that the bond vectors are
    recomputed, the lean ones that the flux records are read from the partners' rows."""
    finals = {}
    for np_, store in ((1, "full"), (2, "full"), (1, "lean"), (2, "lean")):
        wd = tmp_path / f"np{np_}{store}"
        wd.mkdir()
        deck = STRUCK_BAR.replace("store full", f"store {store}")
        if np_ > 1:
            deck = deck.replace("create_box", f"processors {np_} 1 1\ncreate_box")
        rc, out = run_lmp(deck, np=np_, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        assert out.count(DERIVED) == 1, out[-3000:]
        assert out.count(REVERSE) == (store == "lean"), out[-3000:]
        sw = [float(line.split()[1]) for line in out.splitlines() if line.strip().startswith("300 ")]
        assert sw and sw[-1] > 0.0, out[-3000:]  # D2 is on somewhere at the end
        finals[np_, store] = read_dump(wd / "final.dump")[0].sorted("id")
    a = finals[1, "full"]
    x = a.col("x")
    assert x.min() < 1.95 < x.max()  # the bar started left of the cut (x <= 1.5) and crossed it
    for key, b in finals.items():
        for c in ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"] + [f"f_PFSPH_STATE[{k}]" for k in range(1, 10)]:
            assert np.array_equal(a.col(c), b.col(c)), (key, c)


def test_a_body_bonded_across_a_periodic_boundary_keeps_the_block(tmp_path):
    """A bar filling a box periodic along x is bonded to itself across the face: its ghosts' X0
    are those of their owners, the recomputed bond vectors would differ, and they are kept (no
    message).  The same bar in a shrink-wrapped box recomputes them."""
    run = """velocity        all set 0 1 0 units box
fix             step all pfsph/integrate angmom no
run             10
"""
    periodic = _bar("p s s", 10, 9.99, "lean") + run
    rc, out = run_lmp(periodic, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert DERIVED not in out and REVERSE not in out
    assert "store lean keeps the full bond store: the body is bonded across a periodic boundary" in out
    rc, out = run_lmp(_bar("s s s", 10, 9.99, "lean") + run, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert out.count(DERIVED) == 1 and out.count(REVERSE) == 1


# the struck bar of 150 steps on 2 ranks, then a command that moves the particles between the
# ranks outside a run (LAMMPS clears the ghosts; the next run rebuilds them)
MOVED = STRUCK_BAR.replace("create_box", "processors 2 1 1\ncreate_box").split("run             300")[0] + (
    "compute         d all pfsph/atom hourglass psmooth\nrun             150\nbalance         1.0 x 0.3\n"
)
READ_BACK = """units           si
read_restart    state.restart
pair_style      pfsph hratio 1.3 store full
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.03 bin
neigh_modify    every 1 delay 0 check yes
fix             step all pfsph/integrate
run             100
write_dump      all custom final.dump id x y z vx vy vz fx fy fz f_PFSPH_STATE[*] modify sort id format float %.17g
"""


@pytest.mark.mpi
@pytest.mark.parametrize("write_store,read_store", [("full", "full"), ("lean", "lean"), ("lean", "full")])
def test_a_restart_written_without_the_ghosts_reads_back(tmp_path, write_store, read_store):
    """`write_restart noinit` after `balance` between runs: the ghosts are gone, so the bonds to
    particles of the other rank are written without their (recomputed) vectors, and under store
    lean without their flux records; the reading side recomputes them, under either store. The
    continuation is the one from a file written with the ghosts rebuilt (plain write_restart)."""
    finals = []
    for opt in ("noinit", ""):
        wd = tmp_path / (opt or "init")
        wd.mkdir()
        deck = MOVED.replace("store full", f"store {write_store}") + f"write_restart   state.restart {opt}\n"
        rc, out = run_lmp(deck, np=2, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        rc, out = run_lmp(READ_BACK.replace("store full", f"store {read_store}"), np=2, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        assert out.count(DERIVED) == 1 and out.count(REVERSE) == (read_store == "lean"), out[-3000:]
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


def test_stream_b_is_kept_where_a_bond_is_not_its_partners_bond_back(tmp_path):
    """The flux record of bond (a, b) is b's record of its bond back only with equal volumes and
    without mirror images: a bar with one particle of another mass (so another volume), or with
    a mirror plane, keeps stream B (no message); a bar without either does not."""
    run = """velocity        all set 0 1 0 units box
fix             step all pfsph/integrate
run             20
"""
    plain = _bar("s s s", 10, 9.99, "lean").replace("create_box      1 box", "create_box      2 box")
    plain = plain.replace("mass            1 1.0", "mass            * 1.0")
    cases = {
        "plain": (plain, True),
        "mass": (
            plain.replace(
                "mass            * 1.0", "mass            1 1.0\nmass            2 1.25\nset             atom 7 type 2"
            ),
            False,
        ),
        "plane": (
            plain.replace(
                "neighbor        0.03 bin", "neighbor        0.03 bin\nfix             sym all pfsph/symmetry x 0.0"
            ),
            False,
        ),
    }
    for name, (deck, reverse) in cases.items():
        wd = tmp_path / name
        wd.mkdir()
        rc, out = run_lmp(deck + run, cwd=wd, timeout=60)
        assert rc == 0 and not error_lines(out), out[-3000:]
        assert out.count(REVERSE) == (1 if reverse else 0), (name, out[-3000:])
        why = {"mass": "particles of different volumes", "plane": "the body has mirror planes"}
        if not reverse:
            assert "pfsph: store lean keeps the full bond store: " in out and why[name] in out, out[-3000:]
        assert "Loop time" in out


@pytest.mark.mpi
def test_the_store_can_change_between_runs(tmp_path):
    """150 steps under store full, then store lean (the check passes, stream B is dropped), then
    store full again (stream B is rebuilt from the partners' rows), on 2 ranks: the 450 steps are
    the uninterrupted full run's bits."""
    head = STRUCK_BAR.replace("create_box", "processors 2 1 1\ncreate_box").split("run             300")[0]
    restyle = "pair_style      pfsph hratio 1.3 store {}\npair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3\n"
    dump = "write_dump      all custom final.dump id x y z vx vy vz fx fy fz f_PFSPH_STATE[*] modify sort id format float %.17g\n"
    split = head + "run 150\n" + restyle.format("lean") + "run 150\n" + restyle.format("full") + "run 150\n" + dump
    whole = head + "run 450\n" + dump
    finals = []
    for name, deck in (("split", split), ("whole", whole)):
        wd = tmp_path / name
        wd.mkdir()
        rc, out = run_lmp(deck, np=2, cwd=wd, timeout=180)
        assert rc == 0 and not error_lines(out), out[-3000:]
        if name == "split":
            assert out.count(REVERSE) == 1 and "stored again (store full)" in out, out[-3000:]
        finals.append(read_dump(wd / "final.dump")[0].sorted("id"))
    for c in ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"]:
        assert np.array_equal(finals[0].col(c), finals[1].col(c)), c
