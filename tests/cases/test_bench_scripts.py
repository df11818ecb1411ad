"""The benchmark commands work on a fresh install (issue "speed": every figure reproducible by one
documented command): ``python -m pfsph.bench`` finds the scripts, and benchmarks/million.py runs
end to end at a tiny size, writing its record (with the memory and cost targets evaluated from
real runs) to a temporary folder instead of over benchmarks/results/."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

from conftest import ROOT


def test_bench_help_lists_the_scripts():
    p = subprocess.run(
        [sys.executable, "-m", "pfsph.bench", "--help"], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert p.returncode == 0, p.stderr
    for name in ("sweeps", "speed", "million", "checks", "report"):
        assert f"pfsph.bench {name}" in p.stdout
        assert (ROOT / "benchmarks" / f"{name}.py").exists()


def test_million_script_tiny(tmp_path):
    env = dict(os.environ, PFSPH_BENCH_RESULTS=str(tmp_path / "results"), PFSPH_BENCH_WORK=str(tmp_path / "work"))
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "pfsph.bench",
            "million",
            "--n",
            "8",
            "--steps",
            "3",
            "--small",
            "5",
            "--small-steps",
            "3",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=300,
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    rec = json.loads((tmp_path / "results" / "million.json").read_text())
    assert rec["particles"] == 8**3 and rec["steps"] == 3
    assert rec["small"]["particles"] == 5**3
    for r in rec["runs"]:
        assert r["returncode"] == 0 and not r.get("error"), r
        assert math.isfinite(r["us_per_particle_step"]) and r["us_per_particle_step"] > 0
    assert "reference bonds built" in rec["bonds_line"]
    t = rec["targets"]
    assert 0 < t["fits_24GiB"]["value"] < 24 and t["fits_24GiB"]["met"] is True
    assert math.isfinite(t["cost_within_1.5x"]["value"]) and t["cost_within_1.5x"]["value"] > 0
    assert (ROOT / "benchmarks" / "results" / "million.json").exists()  # the committed record is untouched
    committed = json.loads((ROOT / "benchmarks" / "results" / "million.json").read_text())
    assert committed["particles"] == 10**6


def test_scaling_model_from_the_stored_record(tmp_path):
    """benchmarks/scaling.py --model-only rebuilds the 10^8-particle model from the stored runs:
    the compute term is the measured cost per particle-step times the particles per rank, each
    term is positive, and the efficiency is below 1 and falls as the sub-domains shrink."""
    rec = tmp_path / "scaling.json"
    rec.write_text((ROOT / "benchmarks" / "results" / "scaling.json").read_text())
    p = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "scaling.py"), "--model-only", "--out", str(rec)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    m = json.loads(rec.read_text())["model"]
    c = m["inputs"]["c_per_particle_step_s_cluster_core"]
    effs = []
    for case in m["cases"]:
        assert math.isclose(case["terms_s"]["compute"], c * case["particles_per_rank"], rel_tol=1e-12)
        assert all(t > 0 for t in case["terms_s"].values())
        assert math.isclose(case["t_step_s"], sum(case["terms_s"].values()), rel_tol=1e-12)
        effs.append(case["parallel_efficiency"])
    assert 0 < effs[1] < effs[0] < 1, effs
