"""pair_style pfsph/omp (picked by ``-sf omp``): the particle loops on OpenMP threads.

Every loop of an evaluation writes only to its own particle's rows and every global sum is
either a maximum, an integer (the projection's fixed-point sums) or summed in local order after
the loop, so the trajectory must not depend on the thread count at all: each example deck at a
reduced size is run serially and with 2 and 3 threads (``-sf omp -pk omp N``, oversubscribed on
2 cores), and on 2 MPI ranks x 2 threads against 2 ranks serially, and the final positions and
velocities must be **bitwise** equal.  The log must show that the threaded style ran.
"""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from test_parallel_examples import EXAMPLES, SMALL

from conftest import run_lmp
from pfsph.io import error_lines, read_dump

WRAPPER = """\
include         {deck}
run             0 post no
write_dump      all custom final.dump id x y z vx vy vz modify sort id format float %.17g
"""

# (ranks, threads); threads 0 = pair_style pfsph without the suffix
CONFIGS = [(1, 0), (1, 2), (1, 3), (2, 0), (2, 2)]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    base = tmp_path_factory.mktemp("omp")

    def run(case, np_, nth):
        wd = base / f"{case}_np{np_}_t{nth}"
        wd.mkdir()
        deck = WRAPPER.format(deck=EXAMPLES / case / f"in.{case}")
        args = ["-sf", "omp", "-pk", "omp", str(nth)] if nth else []
        rc, out = run_lmp(
            deck, np=np_, vars=SMALL[case], cwd=wd, timeout=180, args=args, env={"OMP_NUM_THREADS": str(max(nth, 1))}
        )
        assert rc == 0 and not error_lines(out), f"{case} np {np_} threads {nth}: rc {rc}\n{out[-3000:]}"
        fr = read_dump(wd / "final.dump")[-1].sorted("id")
        return out, fr

    jobs = [(c, n, t) for c in SMALL for n, t in CONFIGS]
    with ThreadPoolExecutor(2) as ex:
        return {j: r for j, r in zip(jobs, ex.map(lambda j: run(*j), jobs))}


@pytest.mark.mpi  # results: the 2-rank configurations too
@pytest.mark.slow  # results: 35 runs, ~45 s
@pytest.mark.parametrize("np_,nth", [c for c in CONFIGS if c[1]], ids=lambda c: str(c))
@pytest.mark.parametrize("case", sorted(SMALL))
def test_threads_bitwise(results, case, np_, nth):
    out, fr = results[(case, np_, nth)]
    ref_out, ref = results[(case, np_, 0)]
    # the threaded style ran with the requested thread count; the plain one did not thread
    assert re.search(rf"pair pfsph/omp: {nth} OpenMP thread\(s\) per MPI rank", out), out[-2000:]
    assert "pfsph/omp" not in ref_out
    m = re.findall(r"Loop time of \S+ on (\d+) procs", out)
    assert m and int(m[-1]) == np_ * nth
    assert fr.natoms == ref.natoms >= 20
    assert np.array_equal(fr.col("id"), ref.col("id"))
    moved = False
    for c in ("x", "y", "z", "vx", "vy", "vz"):
        a, b = fr.col(c), ref.col(c)
        assert np.array_equal(a, b), f"{case} np {np_} x {nth} threads: {c} differs by {np.max(np.abs(a - b)):.3g}"
        moved |= c.startswith("v") and bool(np.any(a != 0))
    assert moved, "nothing moved: the comparison would be empty"


def test_omp_style_without_suffix(tmp_path):
    """``pair_style pfsph/omp`` named in a deck takes its threads from OMP_NUM_THREADS."""
    deck = (EXAMPLES / "cube_lowdisp" / "in.cube_lowdisp").read_text()
    deck = re.sub(r"^pair_style\s+pfsph\b", "pair_style      pfsph/omp", deck, count=1, flags=re.M)
    assert "pfsph/omp" in deck
    (tmp_path / "in.omp").write_text(deck)
    rc, out = run_lmp(
        tmp_path / "in.omp", vars=SMALL["cube_lowdisp"], cwd=tmp_path, timeout=120, env={"OMP_NUM_THREADS": "2"}
    )
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert "pair pfsph/omp: 2 OpenMP thread(s) per MPI rank" in out
