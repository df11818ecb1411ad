"""Run the benchmark scripts of a pfsph source tree (they are not installed with the package).

    python -m pfsph.bench sweeps [args]   # rod1d + cube-lowdisp resolution sweeps, work-precision
    python -m pfsph.bench speed  [args]   # bending column: cost per particle-step, ranks, threads, memory
    python -m pfsph.bench million [args]  # 10^6 particles on one rank against 16^3 of the same deck
    python -m pfsph.bench checks [args]   # side checks quoted in benchmarks/notes.md
    python -m pfsph.bench report          # benchmarks/RESULTS.md from benchmarks/results/*.json
    python -m pfsph.bench all             # sweeps, speed, million, checks, report in turn

The source tree is found from the current directory upwards (the folder that holds
benchmarks/sweeps.py), or from the environment variable PFSPH_ROOT.  The full sweeps are run
by hand, not in CI (benchmarks.md "Output").
"""
from __future__ import annotations

import os
import runpy
import sys
from pathlib import Path

SCRIPTS = {"sweeps": "sweeps.py", "speed": "speed.py", "million": "million.py", "checks": "checks.py",
           "report": "report.py"}


def find_root() -> Path:
    cands = []
    if os.environ.get("PFSPH_ROOT"):
        cands.append(Path(os.environ["PFSPH_ROOT"]))
    here = Path.cwd().resolve()
    cands += [here, *here.parents, *Path(__file__).resolve().parents]
    for c in cands:
        if (c / "benchmarks" / "sweeps.py").exists():
            return c
    raise SystemExit("pfsph.bench: no benchmarks/sweeps.py found from the current directory upwards; "
                     "run it inside the pfsph source tree or set PFSPH_ROOT")


def run(name: str, args: list[str]) -> int:
    script = find_root() / "benchmarks" / SCRIPTS[name]
    old = sys.argv
    sys.argv = [str(script), *args]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as e:
        return int(e.code or 0)
    finally:
        sys.argv = old
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in (*SCRIPTS, "all"):
        print(__doc__)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    if argv[0] == "all":
        for name in ("sweeps", "speed", "million", "checks", "report"):
            rc = run(name, [])
            if rc:
                return rc
        return 0
    return run(argv[0], argv[1:])


if __name__ == "__main__":
    sys.exit(main())
