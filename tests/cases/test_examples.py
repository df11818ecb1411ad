"""Every example deck runs to completion at a reduced size (the -var overrides of its README),
for both formulations, and its analysis script reads what the deck wrote."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import EXAMPLES, run_lmp
from pfsph.cases import BASELINE
from pfsph.cases import EXAMPLE_SIZES as SMALL
from pfsph.io import error_lines, read_thermo


@pytest.mark.parametrize("method", ["pF-JST", "disp"])
@pytest.mark.parametrize("case", sorted(SMALL))
def test_example_runs(tmp_path, case, method):
    deck = EXAMPLES / case / f"in.{case}"
    assert deck.is_file()
    vars = dict(SMALL[case])
    if method == "disp":
        vars.update(BASELINE)
    rc, out = run_lmp(deck, vars=vars, cwd=tmp_path, timeout=300)
    assert rc == 0, out[-3000:]
    assert not error_lines(out)
    tables = read_thermo(out)
    assert tables and len(tables[-1]["Step"]) >= 2
    assert "Loop time" in out


@pytest.mark.parametrize("case", ["bending", "twisting", "tensile_cube", "spinning_cube", "punch", "large"])
def test_example_analysis_reads_the_output(tmp_path, case):
    rc, out = run_lmp(EXAMPLES / case / f"in.{case}", vars=SMALL[case], cwd=tmp_path, timeout=300)
    assert rc == 0, out[-3000:]
    res = subprocess.run(
        [sys.executable, str(EXAMPLES / case / "analyse.py")], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "min J" in res.stdout or "J" in res.stdout


def test_a_fast_body_hears_of_its_rebuilds_and_the_large_deck_widens_the_skin(tmp_path):
    """The twisting column's rim moves about 0.28 dx per step: with the example's 1 dx skin LAMMPS
    rebuilds every second step and fix pfsph/integrate says so after the run; examples/large
    (the same column) sets a 3 dx skin after its set-up run, rebuilds at most half as often and
    hears nothing of it."""
    counts = {}
    for case in ("twisting", "large"):
        rc, out = run_lmp(EXAMPLES / case / f"in.{case}", vars={"n": 5, "tend": 0.04}, cwd=tmp_path / case, timeout=120)
        assert rc == 0, out[-3000:]
        builds = [int(b) for b in re.findall(r"Neighbor list builds = (\d+)", out)]
        steps = [int(s) for s in re.findall(r"Loop time of \S+ on \d+ procs for (\d+) steps", out)]
        assert steps[-1] >= 20
        counts[case] = builds[-1]
        told = re.search(r"rebuilt the neighbour lists (\d+) times in (\d+) steps .* the body moves fast", out)
        if case == "twisting":
            assert builds[-1] > steps[-1] / 4
            assert told and int(told.group(1)) == builds[-1] and int(told.group(2)) == steps[-1], out[-3000:]
        else:
            assert told is None, out[-3000:]
    assert counts["large"] <= counts["twisting"] / 2, counts
