"""Run the paper's hard cases at full size with the default settings (pF-JST) and with the
classical baseline (disp + leapfrog, no dissipation), and collect each example's own figures.

    python benchmarks/hard_cases.py [--cases bending twisting ...] [--quick]

Each case runs its example deck (examples/<case>/in.<case>) in a scratch folder under
benchmarks/_work/hard/, then the example's analyse.py; the printed figures and the LAMMPS Loop
time go to benchmarks/results/hard_cases.json.  --quick shortens the end times (a smoke run).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys

from pfsph.benchlib import Bench
from pfsph.cases import BASELINE
from pfsph.io import error_lines, loops
from pfsph.run import run as run_lmp

B = Bench.of(__file__)
ROOT = B.root

# (case, label, -var overrides)
RUNS = [
    ("rod1d", "pF-JST", {}),
    ("punch", "pF-JST", {}),
    ("punch", "disp", BASELINE),
    ("tensile_cube", "pF-JST", {}),
    ("tensile_cube", "kappa4 0", {"kappa4": 0, "extra": "kappa2 0"}),
    ("spinning_cube", "pF-JST", {}),
    ("spinning_cube", "no projection", {"extra": "angmom no"}),
    ("twisting", "pF-JST nu 0.45", {"tend": 0.3}),
    ("twisting", "pF-JST nu 0.49", {"tend": 0.3, "nu": 0.49}),
    ("twisting", "disp nu 0.45", {"tend": 0.3, **BASELINE}),
    ("bending", "pF-JST nu 0.45", {"tend": 1.0}),
    ("bending", "pF-JST nu 0.49", {"tend": 1.0, "nu": 0.49}),
    ("bending", "disp nu 0.45", {"tend": 1.0, **BASELINE}),
]
QUICK = {
    "punch": {"tend": 1e-4},
    "tensile_cube": {"tend": 1e-3},
    "spinning_cube": {"tend": 0.02},
    "twisting": {"tend": 0.02},
    "bending": {"tend": 0.05},
    "rod1d": {"periods": 1},
}


def run(case: str, label: str, vars: dict, quick: bool) -> dict:
    work = ROOT / "benchmarks" / "_work" / "hard" / f"{case}_{re.sub(r'[^A-Za-z0-9.]+', '_', label)}"
    work.mkdir(parents=True, exist_ok=True)
    v = dict(vars)
    if quick:
        v.update(QUICK.get(case, {}))
    p = run_lmp(B.examples / case / f"in.{case}", vars=v, cwd=work, log="log.lammps")
    rec = {
        "case": case,
        "label": label,
        "vars": v,
        "command": " ".join(p.cmd[1:]),
        "wall_s": p.wall,
        "returncode": p.returncode,
    }
    m = loops(p.output)
    if m:
        lt, steps, atoms = m[-1].time, m[-1].steps, m[-1].atoms
        rec.update(loop_time=lt, steps=steps, particles=atoms, us_per_particle_step=1e6 * lt / max(1, steps * atoms))
    errs = error_lines(p.output)
    if errs:
        rec["error"] = errs[0]
    a = subprocess.run(
        [sys.executable, str(B.examples / case / "analyse.py")], cwd=work, capture_output=True, text=True
    )
    rec["analysis"] = a.stdout.strip().splitlines()
    return rec


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", nargs="*")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    out = []
    for case, label, vars in RUNS:
        if args.cases and case not in args.cases:
            continue
        rec = run(case, label, vars, args.quick)
        out.append(rec)
        status = rec.get("error", "completed")
        print(
            f"== {case} [{label}] rc {rec['returncode']} {status[:140]}  "
            f"({rec.get('loop_time', float('nan')):.1f} s, {rec.get('us_per_particle_step', float('nan')):.2f} us/particle-step)",
            flush=True,
        )
        for line in rec["analysis"]:
            print("   ", line, flush=True)
    res = ROOT / "benchmarks" / "results" / ("hard_cases_quick.json" if args.quick else "hard_cases.json")
    res.parent.mkdir(exist_ok=True)
    res.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
