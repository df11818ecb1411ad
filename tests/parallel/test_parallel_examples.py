"""Parallel invariance of every example deck at a reduced size: 1, 2, 3 and 4 MPI ranks
(oversubscribed on 2 cores) and a second processor grid on 2 ranks give the same final positions.

The example decks are run unchanged through a small wrapper deck that sets ``processors`` and
``include``s them, then writes the final state (with the reference positions X of compute
pfsph/atom) with full precision.  ``create_atoms`` numbers atoms by owning rank, so atom IDs
differ between decompositions; the rows are matched by their reference position X instead.

Required: final positions equal to <= 1e-10 relative (max |x - x_1rank| / max |x_1rank|, and the
same relative to the largest displacement).  Bitwise equality is expected too: whether it holds is
recorded per run in ``BITWISE`` and printed in the summary test (run with -s to see it).
"""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from conftest import EXAMPLES, run_lmp
from pfsph.io import error_lines, read_dump

# a few hundred particles at most, tens of steps
SMALL = {
    "rod1d": {"N": 60, "periods": 0.1},
    "cube_lowdisp": {"N": 5},
    "bending": {"n": 5, "tend": 0.006},
    "twisting": {"n": 5, "tend": 0.006},
    # the twisting column again, with the wider skin it sets between its two runs
    "large": {"n": 5, "tend": 0.006},
    "punch": {"ny": 5, "tend": 4e-4},
    "tensile_cube": {"n": 5, "tend": 1e-3},
    "spinning_cube": {"n": 5, "tend": 0.006},
    # dropped 5 mm: in contact with the wall/region floor from step ~75 of 145
    "bouncing": {"n": 4, "drop": 0.005, "tend": 0.06},
}

# (ranks, processors grid); None = LAMMPS's choice
CONFIGS = [(1, None), (2, None), (3, None), (4, None), (2, "other")]

WRAPPER = """\
processors      {grid}
include         {deck}
compute         wrapref all pfsph/atom x0 y0 z0
run             0 post no
write_dump      all custom final.dump id x y z vx vy vz c_wrapref[1] c_wrapref[2] c_wrapref[3] &
                modify sort id format float %.17g
"""

# every test here runs on several ranks; the results fixture (~45 s) and the bending run (~17 s)
pytestmark = [pytest.mark.mpi, pytest.mark.slow]

TOL = 1e-10
BITWISE = {}


def _other_grid(case, default):
    """A 2-rank grid split along another axis than LAMMPS's default choice."""
    if case in ("punch", "rod1d"):  # 2D boxes: x or y
        return "2 1 1" if default[0] == 1 else "1 2 1"
    return "1 1 2" if default[2] == 1 else "2 1 1"


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    base = tmp_path_factory.mktemp("parallel_examples")

    def run(case, np_, grid):
        wd = base / f"{case}_np{np_}_{grid.replace(' ', 'x').replace('*', 'a')}"
        wd.mkdir()
        deck = WRAPPER.format(grid=grid, deck=EXAMPLES / case / f"in.{case}")
        rc, out = run_lmp(deck, np=np_, vars=SMALL[case], cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), f"{case} np {np_} grid {grid}: rc {rc}\n{out[-3000:]}"
        m = re.search(r"(\d+) by (\d+) by (\d+) MPI processor grid", out)
        fr = read_dump(wd / "final.dump")[-1]
        steps = max(int(k) for k in re.findall(r"Loop time of \S+ on \d+ procs for (\d+) steps", out))
        return tuple(int(g) for g in m.groups()), fr, steps

    out = {}
    # the default-grid runs first (the other grid depends on the default 2-rank grid)
    jobs = [(c, n, "* * *") for c in SMALL for n in (1, 2, 3, 4)]
    with ThreadPoolExecutor(2) as ex:
        for (c, n, _g), r in zip(jobs, ex.map(lambda j: run(*j), jobs)):
            out[(c, n, None)] = r
        jobs2 = [(c, 2, _other_grid(c, out[(c, 2, None)][0])) for c in SMALL]
        for (c, n, _g), r in zip(jobs2, ex.map(lambda j: run(*j), jobs2)):
            out[(c, n, "other")] = r
    return out


def _by_reference(fr):
    X = np.column_stack([fr.col("c_wrapref[1]"), fr.col("c_wrapref[2]"), fr.col("c_wrapref[3]")])
    key = np.round(X / (np.ptp(X) + 1e-300) * 1e6).astype(np.int64)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    x = np.column_stack([fr.col("x"), fr.col("y"), fr.col("z")])
    assert len(np.unique(key[order], axis=0)) == len(key), "reference positions are not distinct"
    return X[order], x[order]


@pytest.mark.parametrize("np_,grid", CONFIGS, ids=[f"np{n}" + ("-other-grid" if g else "") for n, g in CONFIGS])
@pytest.mark.parametrize("case", sorted(SMALL))
def test_example_parallel_invariance(results, case, np_, grid):
    g1, ref, steps1 = results[(case, 1, None)]
    gN, fr, stepsN = results[(case, np_, grid)]
    assert np.prod(gN) == np_
    if grid == "other":
        assert gN != results[(case, 2, None)][0]
    assert 5 <= steps1 <= 200 and stepsN == steps1, (steps1, stepsN)
    assert 20 <= ref.natoms <= 1000 and fr.natoms == ref.natoms
    X1, x1 = _by_reference(ref)
    XN, xN = _by_reference(fr)
    assert np.array_equal(X1, XN), "reference positions differ"
    diff = np.max(np.abs(xN - x1))
    scale = np.max(np.abs(x1))
    umax = np.max(np.abs(x1 - X1))
    assert umax > 0, "the body did not move"
    BITWISE[(case, np_, grid)] = (bool(np.array_equal(xN, x1)), diff / scale, gN)
    assert diff <= TOL * scale, f"{case} on {gN}: max |dx| {diff:.3g}, relative {diff / scale:.3g}"
    assert diff <= TOL * max(umax, 1e-300) * 10, f"{case} on {gN}: max |dx| {diff:.3g} vs max |u| {umax:.3g}"


def test_parallel_summary(results):
    """Print which runs were bitwise equal to 1 rank (informational; the tolerance is checked above)."""
    lines = []
    for (case, np_, grid), (gN, fr, _) in sorted(results.items(), key=lambda kv: (kv[0][0], kv[0][1], str(kv[0][2]))):
        if np_ == 1:
            continue
        b = BITWISE.get((case, np_, grid))
        if b is None:
            X1, x1 = _by_reference(results[(case, 1, None)][1])
            _, xN = _by_reference(fr)
            d = np.max(np.abs(xN - x1)) / np.max(np.abs(x1))
            b = (bool(np.array_equal(xN, x1)), d, gN)
        lines.append(f"{case:14s} np{np_} grid {'x'.join(map(str, gN)):6s} bitwise={b[0]!s:5s} rel={b[1]:.3g}")
    print("\n" + "\n".join(lines))


def test_bending_same_on_1_2_4_ranks(tmp_path):
    """examples/bending/in.bending for 200 steps (reduced section) on 1, 2 and 4 ranks: the same
    positions to <= 1e-10 relative (the code is owner-computes with order-independent global
    sums, so they are expected to be bitwise equal)."""
    deck = EXAMPLES / "bending" / "in.bending"
    final = {}
    for np_ in (1, 2, 4):
        d = tmp_path / f"np{np_}"
        d.mkdir()
        extra = d / "in.wrap"
        extra.write_text(
            f"include {deck}\nwrite_dump all custom final.dump id x y z vx vy vz modify sort id format float %.17g\n"
        )
        rc, out = run_lmp(
            extra, np=np_, vars={"n": 5, "tend": 200 * 0.000402, "dumpfile": "none.dump"}, cwd=d, timeout=300
        )
        assert rc == 0, out[-3000:]
        fr = read_dump(d / "final.dump")[-1].sorted()
        final[np_] = fr.data
    ref = final[1]
    for np_ in (2, 4):
        err = np.abs(final[np_] - ref).max() / np.abs(ref).max()
        assert err <= 1e-10, (np_, err)
