"""Parallel invariance under migration: a neo-Hookean block that drifts and spins through a box
decomposed over 1, 2, 3 and 4 MPI ranks (several processor grids) must give the same state.

The code is owner-computes over tag-sorted reference partner lists, so the ID-ordered results are
expected to be bitwise identical whatever the decomposition: the reference data (X0, V, partner
count, bond hash) and the evolving state (x, v, f = V dp/dt, F) are compared exactly.  The test
also checks that the body really did cross sub-domain boundaries, and that particles changed
owner, so that it cannot pass by construction.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import DECKS, run_lmp, write_block_data
from pfsph.io import error_lines, read_dump, read_thermo

DECK = DECKS / "foundation_migration.lmp"
N = (8, 8, 8)  # 512 particles
DX = 0.1
BOX = ((-0.2, 3.8), (-0.2, 2.6), (-0.2, 1.6))
NSTEPS = 200
SKIN = 0.04
# drift (12, 7, 2) m/s and spin 10 rad/s about z: in 200 steps (t = 0.21 s) the centre moves by
# (2.55, 1.49, 0.43) and the block turns by 2.1 rad; it stays inside the fixed box
VARS = {"nsteps": NSTEPS, "skin": SKIN, "vx": 12.0, "vy": 7.0, "vz": 2.0, "w": 10.0}

# (ranks, processor grid or None for LAMMPS's choice)
CONFIGS = [
    (2, None),  # 2 x 1 x 1
    (2, (1, 2, 1)),
    (3, None),  # 3 x 1 x 1
    (4, None),  # 2 x 2 x 1
    (4, (4, 1, 1)),
]

REFERENCE_COLUMNS = ["c_s[1]", "c_s[2]", "c_s[3]", "c_s[4]", "c_s[5]", "c_s[6]"]  # X0 vol np hash
STATE_COLUMNS = ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"] + [f"f_PFSPH_STATE[{k}]" for k in range(1, 10)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run each configuration once (lazily) and keep (output, final frame, owner frames, grid)."""
    base = tmp_path_factory.mktemp("migration")
    data = base / "block.data"
    write_block_data(data, N, DX, origin=(0.0, 0.0, 0.0), box=BOX, mass=1.0)  # V = m / rho0 = 1e-3 = dx^3
    cache = {}

    def get(np_, grid=None):
        key = (np_, grid)
        if key in cache:
            return cache[key]
        name = f"np{np_}" + ("" if grid is None else "_" + "".join(map(str, grid)))
        wd = base / name
        wd.mkdir()
        v = dict(VARS, data=data)
        if grid is not None:
            v.update(px=grid[0], py=grid[1], pz=grid[2])
        rc, out = run_lmp(DECK, np=np_, vars=v, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), f"{name} failed (rc {rc}):\n{out[-3000:]}"
        m = re.search(r"(\d+) by (\d+) by (\d+) MPI processor grid", out)
        assert m, out
        got_grid = tuple(int(g) for g in m.groups())
        assert np.prod(got_grid) == np_
        if grid is not None:
            assert got_grid == grid
        final = read_dump(wd / "final.dump")
        assert len(final) == 1
        owners = read_dump(wd / "owners.dump")
        cache[key] = (out, final[0].sorted("id"), owners, got_grid)
        return cache[key]

    return get


def test_serial_reference_is_sane(runs):
    """The 1-rank run is a real test case: the body moved, spun and stayed intact."""
    out, fr, _, _ = runs(1)
    assert fr.natoms == int(np.prod(N))
    assert np.array_equal(fr.col("id"), np.arange(1, fr.natoms + 1))
    th = read_thermo(out)[-1]
    assert th["Step"][-1] == NSTEPS
    # min J stays near 1 (a rigid motion, small centrifugal strain)
    assert np.all(np.abs(th["c_e[10]"] - 1.0) < 0.05)
    # F carries the rotation of about 2.1 rad about z: F_xx ~ cos, F_yx ~ sin
    F = fr.cols("f_PFSPH_STATE[")
    theta = np.arctan2(F[:, 3], F[:, 0])
    assert np.allclose(theta, 10.0 * float(th["Time"][-1]), atol=0.05)
    # reneighbouring (and thus exchange) happened often
    builds = int(re.search(r"Neighbor list builds = (\d+)", out).group(1))
    assert builds >= NSTEPS // 4, builds
    # the reference data are what the block data file says
    assert np.all(fr.col("c_s[4]") == 1.0e-3)  # V = m / rho0 = dx^3
    assert fr.col("c_s[5]").min() > 10  # corner particles still have partners


def _config_id(cfg):
    n, g = cfg
    return f"np{n}" + ("" if g is None else "-" + "x".join(map(str, g)))


@pytest.mark.mpi
@pytest.mark.parametrize("np_,grid", CONFIGS, ids=[_config_id(c) for c in CONFIGS])
def test_parallel_invariance(runs, np_, grid):
    """ID-ordered X0, V, partner count, bond hash, x, v, f and F bitwise equal to 1 rank."""
    _, ref, _, _ = runs(1)
    out, fr, owners, got_grid = runs(np_, grid)

    # ---- the body really crossed sub-domain boundaries
    th = read_thermo(out)[-1]
    shift = np.array([th[c][-1] - th[c][0] for c in ("v_mx", "v_my", "v_mz")])
    width = np.array([(hi - lo) / g for (lo, hi), g in zip(BOX, got_grid)])
    split = np.array(got_grid) > 1
    assert np.any(np.abs(shift[split]) > width[split]), (shift, width, got_grid)
    # (nearly) every particle changed owner, at many different times during the run
    procs = np.array([f.sorted("id").col("proc") for f in owners])  # (frames, atoms)
    changed = np.any(procs != procs[0], axis=0)
    assert changed.mean() > 0.9, changed.mean()
    moves = np.count_nonzero(np.diff(procs, axis=0), axis=1)  # changes per interval
    assert np.count_nonzero(moves) >= 3, moves
    assert len(np.unique(procs)) == np_  # every rank owned particles at some point

    # ---- identical results
    assert np.array_equal(fr.col("id"), ref.col("id"))
    for c in REFERENCE_COLUMNS:
        assert np.array_equal(fr.col(c), ref.col(c)), f"reference column {c} differs"
    for c in STATE_COLUMNS:
        a, b = fr.col(c), ref.col(c)
        if not np.array_equal(a, b):
            rel = np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)
            pytest.fail(
                f"{c} on {np_} ranks (grid {got_grid}) is not bitwise equal to 1 rank: "
                f"{np.count_nonzero(a != b)} values differ, max relative {rel:.3g}"
            )
