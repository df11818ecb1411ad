"""Instructions executed by plugin builds on the bending column, counted by valgrind's callgrind:
a figure that does not depend on the machine's load (the same binary and input give the same
count), to set beside the alternating timings of ab_builds.py.

    .venv/bin/python benchmarks/count_instructions.py OLD/pfsphplugin.so NEW/pfsphplugin.so \
        [--n 9] [--steps 20]

Prints, per build, the instructions of the whole run and of its most expensive functions (the
names of a stripped older build show as addresses).  Needs valgrind (Debian's package).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from pfsph import run as _run
from pfsph.benchlib import Bench

B = Bench.of(__file__)


def count(plugin: Path, n: int, steps: int, top: int, extra: list) -> None:
    work = Path(tempfile.mkdtemp(prefix="pfsph_cg_"))
    pin = _run.pin_plugin(work / "plugin", plugin, potentials=B.root / "potentials")
    out = work / "callgrind.out"
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", pin.lmp]
    cmd += ["-in", str(B.decks / "bending_pfsph.in"), "-var", "n", str(n), "-var", "nsteps", str(steps)]
    for name, value in extra:
        cmd += ["-var", name, value]
    cmd += ["-log", "none", "-screen", "none"]
    res = subprocess.run(cmd, cwd=work, env=dict(os.environ, **pin.env), capture_output=True, text=True)
    total = re.search(r"I\s+refs:\s+([\d,]+)", res.stderr)
    if res.returncode != 0 or not total:
        raise SystemExit(f"count_instructions: valgrind failed for {plugin}:\n{res.stderr[-2000:]}")
    print(f"{plugin} (md5 {pin.md5}): {total.group(1)} instructions in all")
    ann = subprocess.run(["callgrind_annotate", str(out)], capture_output=True, text=True).stdout
    rows = [
        ln for ln in ann.splitlines() if re.match(r"^\s*[\d,]+ \(\s*[\d.]+%\)\s+\S", ln) and "PROGRAM TOTALS" not in ln
    ]
    for ln in rows[:top]:
        print("   ", ln[:160])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("plugins", nargs="+", type=Path, help="pfsphplugin.so files")
    ap.add_argument("--n", type=int, default=9)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--top", type=int, default=6)
    ap.add_argument(
        "--var",
        nargs=2,
        action="append",
        default=[],
        metavar=("NAME", "VALUE"),
        help="more -var settings of the deck, e.g. --var scheme verlet",
    )
    a = ap.parse_args(argv)
    if not shutil.which("valgrind"):
        raise SystemExit("count_instructions: valgrind is not installed (apt install valgrind)")
    for p in a.plugins:
        count(p, a.n, a.steps, a.top, a.var)
    return 0


if __name__ == "__main__":
    sys.exit(main())
