"""Every example deck runs to completion at a reduced size (the -var overrides of its README),
for both formulations, and its analysis script reads what the deck wrote."""

from __future__ import annotations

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


@pytest.mark.parametrize("case", ["bending", "twisting", "tensile_cube", "spinning_cube", "punch"])
def test_example_analysis_reads_the_output(tmp_path, case):
    rc, out = run_lmp(EXAMPLES / case / f"in.{case}", vars=SMALL[case], cwd=tmp_path, timeout=300)
    assert rc == 0, out[-3000:]
    res = subprocess.run(
        [sys.executable, str(EXAMPLES / case / "analyse.py")], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "min J" in res.stdout or "J" in res.stdout
