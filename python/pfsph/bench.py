"""Run the benchmark scripts of a pfsph source tree (they are not installed with the package).

    python -m pfsph.bench sweeps [args]   # rod1d + cube-lowdisp resolution sweeps, work-precision
    python -m pfsph.bench speed  [args]   # bending column: cost per particle-step, ranks, threads, memory
    python -m pfsph.bench million [args]  # 10^6 particles on one rank against 16^3 of the same deck
    python -m pfsph.bench checks [args]   # side checks quoted in benchmarks/notes.md
    python -m pfsph.bench report          # benchmarks/RESULTS.md from benchmarks/results/*.json
    python -m pfsph.bench all             # sweeps, speed, million, checks, report in turn

The source tree is found from the current directory upwards (the folder that holds
benchmarks/sweeps.py), or from the environment variable PFSPH_ROOT.  The full sweeps are run
by hand, not in CI (benchmarks/RESULTS.md, "Output").

The scripts are plain files of the source tree (``.venv/bin/python benchmarks/speed.py`` works as
well); the code they share is the installed module :mod:`pfsph.benchlib`, so none of them edits
``sys.path``.
"""

from __future__ import annotations

import runpy
import sys

from .benchlib import find_root

SCRIPTS = {
    "sweeps": "sweeps.py",
    "speed": "speed.py",
    "million": "million.py",
    "checks": "checks.py",
    "report": "report.py",
}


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
