"""LAMMPS's load balancing with a pfsph body: ``fix balance`` moving the sub-domain cuts while
the block of test_migration.py drifts and spins through a 2 x 1 x 1 grid.

A pfsph run is bitwise identical on any fixed decomposition (test_migration.py).  Under the
'shift' balancer it agrees with one rank to round-off only, and the reason is LAMMPS, not pfsph:
that balancer moves positions by up to an ulp (they pass through box fractions and back), while
cuts given by hand leave them alone.  The last test shows both on a body without pfsph.
What pfsph must and does give under the balancer: no particle or bond lost, the reference data
unchanged, the state equal to one rank's to round-off, and the same bits every time the same
balanced run is repeated (docs/lammps_commands.md).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import DECKS, run_lmp, write_block_data
from pfsph.io import error_lines, read_dump

DECK = DECKS / "foundation_migration.lmp"
N = (8, 8, 8)
DX = 0.1
BOX = ((-0.2, 3.8), (-0.2, 2.6), (-0.2, 1.6))
NSTEPS = 200
VARS = {"nsteps": NSTEPS, "skin": 0.04, "vx": 12.0, "vy": 7.0, "vz": 2.0, "w": 10.0}
# threshold 1.0: rebalance at every 10th step, whatever the imbalance
BALANCE = "fix bal all balance 10 1.0 shift x 10 1.0 out cuts.txt"

STATE = ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"] + [f"f_PFSPH_STATE[{k}]" for k in range(1, 10)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("balance")
    data = base / "block.data"
    write_block_data(data, N, DX, origin=(0.0, 0.0, 0.0), box=BOX, mass=1.0)
    cache = {}

    def get(name, np_, balance, comm="brick"):
        if name in cache:
            return cache[name]
        wd = base / name
        wd.mkdir()
        v = dict(VARS, data=data, balance=balance, comm=comm)
        if comm == "brick":
            v.update(px=np_, py=1, pz=1)
        rc, out = run_lmp(DECK, np=np_, vars=v, cwd=wd, timeout=180)
        assert rc == 0 and not error_lines(out), f"{name} failed (rc {rc}):\n{out[-3000:]}"
        final = read_dump(wd / "final.dump")[0].sorted("id")
        owners = read_dump(wd / "owners.dump")
        cache[name] = (out, final, owners, wd)
        return cache[name]

    return get


def _cuts(path):
    """The x coordinates of the inner cut at each rebalance (fix balance's 'out' file)."""
    cuts = []
    for block in path.read_text().split("ITEM: TIMESTEP")[1:]:
        if "ITEM: NODES" not in block:  # each rebalance writes its nodes, then its cubes
            continue
        nodes = block.split("ITEM: NODES")[1].split("ITEM:")[0].split("\n")[1:]
        xs = sorted({float(r.split()[2]) for r in nodes if r.strip()})
        assert len(xs) == 3, xs  # box low, the cut, box high
        cuts.append(xs[1])
    return np.array(cuts)


@pytest.mark.mpi
def test_balanced_run_agrees_with_one_rank(runs):
    """The cut follows the drifting block; nothing is lost and the state is one rank's to round-off."""
    _, ref, _, _ = runs("np1", 1, "")
    out, fr, owners, wd = runs("np2_balanced", 2, BALANCE)

    # the balancer really worked: the cut moved with the block (2.55 m in x) and particles
    # changed owner through the run
    cuts = _cuts(wd / "cuts.txt")
    assert len(cuts) >= NSTEPS // 10 - 1
    assert cuts.max() - cuts.min() > 2.0, cuts
    procs = np.array([f.sorted("id").col("proc") for f in owners])
    assert np.any(procs != procs[0], axis=0).mean() > 0.5
    m = re.search(r"Neighbor list builds = (\d+)", out)
    assert m and int(m.group(1)) >= NSTEPS // 10

    # nothing lost, the reference configuration is the same body
    assert np.array_equal(fr.col("id"), ref.col("id"))
    for c in ("c_s[4]", "c_s[5]"):  # volume, partner count: exact
        assert np.array_equal(fr.col(c), ref.col(c)), c
    # X0 was taken after the set-up's rebalance: the same positions to an ulp
    X0, X0_ref = fr.cols("c_s[")[:, :3], ref.cols("c_s[")[:, :3]
    assert np.max(np.abs(X0 - X0_ref)) <= 4 * np.finfo(float).eps * 4.0

    # the state to round-off after 200 steps of a body that moved 3 m and turned 2 rad
    for c in STATE:
        a, b = fr.col(c), ref.col(c)
        scale = max(np.max(np.abs(b)), 1e-300)
        rel = np.max(np.abs(a - b)) / scale
        assert rel < 1e-11, f"{c}: balanced 2-rank run differs from 1 rank by {rel:.3g} (relative)"


@pytest.mark.mpi
def test_balanced_run_is_reproducible(runs):
    """The same balanced run twice gives the same bits (the balancer is deterministic by count)."""
    _, a, _, _ = runs("np2_balanced", 2, BALANCE)
    _, b, _, _ = runs("np2_balanced_again", 2, BALANCE)
    for c in STATE:
        assert np.array_equal(a.col(c), b.col(c)), c


@pytest.mark.mpi
def test_recursive_bisection_keeps_every_bit(runs):
    """comm_style tiled with the rcb balancer, 3 ranks, rebalanced every 10 steps: the cuts are
    set without touching the positions, so the run is bitwise one rank's."""
    _, ref, _, _ = runs("np1", 1, "")
    out, fr, owners, _ = runs("np3_rcb", 3, "fix bal all balance 10 1.0 rcb", comm="tiled")
    procs = np.array([f.sorted("id").col("proc") for f in owners])
    assert np.any(procs != procs[0], axis=0).mean() > 0.5
    assert len(np.unique(procs)) == 3
    assert np.array_equal(fr.col("id"), ref.col("id"))
    for c in [f"c_s[{k}]" for k in range(1, 7)] + STATE:
        assert np.array_equal(fr.col(c), ref.col(c)), f"{c} under rcb differs from 1 rank"


LAMMPS_ONLY = """
units si
atom_modify map array
boundary f f f
processors 2 1 1
read_data {data}
pair_style zero 0.2
pair_coeff * *
write_dump all custom before.dump id x y z modify sort id format float %.17g
balance 1.0 x 0.3
write_dump all custom cut.dump id x y z modify sort id format float %.17g
balance 1.0 shift x 10 1.0
write_dump all custom shift.dump id x y z modify sort id format float %.17g
"""


@pytest.mark.mpi
def test_lammps_balancer_itself_moves_positions(tmp_path):
    """Why the balanced run is not bitwise: with no pfsph in the run, a cut given by hand keeps
    every position's bits and the shift balancer moves positions by up to an ulp.  (If a LAMMPS
    release stops doing this, this test fails, and the balanced runs above may then be required
    to be bitwise equal too.)"""
    data = tmp_path / "block.data"
    write_block_data(data, N, DX, origin=(0.0, 0.0, 0.0), box=BOX, mass=1.0)
    rc, out = run_lmp(LAMMPS_ONLY.format(data=data), np=2, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-2000:]
    before, cut, shift = (
        read_dump(tmp_path / f"{n}.dump")[0].sorted("id").data[:, 1:] for n in ("before", "cut", "shift")
    )
    assert np.array_equal(cut, before)
    d = np.abs(shift - before)
    assert np.count_nonzero(d) > 0
    assert np.all(d <= np.spacing(np.abs(before)) + np.spacing(4.0))


PRE_NO = """units si
atom_modify map array
boundary s s s
processors 2 1 1
read_data {data}
mass 1 1.0
pair_style pfsph
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
neighbor 0.04 bin
variable vx atom 2.0*(y-0.35)
variable vy atom -2.0*(x-0.35)
velocity all set v_vx v_vy 0.5 units box
fix step all pfsph/integrate
run 20
{between}
run 40 {opts}
write_dump all custom final.dump id x y z vx vy vz modify sort id format float %.17g
"""


@pytest.mark.mpi
def test_balance_before_run_pre_no_is_an_error(tmp_path):
    """'run N pre no' makes no set-up: after a balance moved particles between the ranks their
    forces are gone (LAMMPS does not carry forces with migrating atoms) and the bonds' partner
    indices point at the old ghosts; the run ran on with wrong forces (1.2e-3 m off the run without
    the balance after 40 steps).  It is an error; with pre yes the run keeps every bit."""
    data = tmp_path / "block.data"
    write_block_data(data, (8, 8, 8), 0.1, box=((-0.2, 1.0), (-0.2, 1.0), (-0.2, 1.0)), mass=1.0)
    finals = {}
    for name, between, opts in (
        ("plain", "", ""),
        ("balanced", "balance 1.0 x 0.3", ""),
        ("pre-no", "balance 1.0 x 0.3", "pre no post no"),
    ):
        wd = tmp_path / name
        wd.mkdir()
        rc, out = run_lmp(PRE_NO.format(data=data, between=between, opts=opts), np=2, cwd=wd, timeout=180)
        if name == "pre-no":
            assert rc != 0 and re.search(
                r"particles changed processors since the last run .* use 'run N' \(pre yes\)", out
            ), out[-3000:]
            continue
        assert rc == 0 and not error_lines(out), f"{name} failed (rc {rc}):\n{out[-3000:]}"
        finals[name] = read_dump(wd / "final.dump")[0].sorted("id").data
    assert np.array_equal(finals["plain"], finals["balanced"]), np.abs(finals["plain"] - finals["balanced"]).max()
