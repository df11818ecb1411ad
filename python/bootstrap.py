#!/usr/bin/env python3
"""Create ./.venv and install pfsph into it, using nothing but Python 3 and PyPI.

    python3 python/bootstrap.py            # the package (and its plotting extras)
    python3 python/bootstrap.py --test     # the package and the test requirements

On a fresh Debian 12 `python3 -m venv` may lack ensurepip (the python3-venv package); then the
venv is made without pip and pip itself is fetched from PyPI as a wheel and installed with
itself, so that no apt step is needed.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
PY = VENV / "bin" / "python"


def run(cmd: list[str]) -> None:
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.check_call([str(c) for c in cmd])


def has_pip() -> bool:
    return PY.exists() and subprocess.call([str(PY), "-m", "pip", "--version"],
                                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) == 0


def bootstrap_pip() -> None:
    """Install pip into the venv from PyPI's own wheel (no get-pip, no apt)."""
    with urllib.request.urlopen("https://pypi.org/pypi/pip/json", timeout=60) as r:
        meta = json.load(r)
    url = next(f["url"] for f in meta["urls"] if f["filename"].endswith(".whl"))
    with tempfile.TemporaryDirectory() as tmp:
        whl = Path(tmp) / url.rsplit("/", 1)[-1]
        urllib.request.urlretrieve(url, whl)
        run([PY, f"{whl}/pip", "install", "--no-index", str(whl)])


def main() -> int:
    extras = "test,plot" if "--test" in sys.argv[1:] else "plot"
    if not PY.exists():
        if subprocess.call([sys.executable, "-m", "venv", str(VENV)]) != 0 or not has_pip():
            run([sys.executable, "-m", "venv", "--clear", "--without-pip", str(VENV)])
    if not has_pip():
        bootstrap_pip()
    run([PY, "-m", "pip", "install", "-q", "--upgrade", "pip"])
    run([PY, "-m", "pip", "install", f"{ROOT}[{extras}]"])
    print(f"pfsph installed in {VENV}; lmp is {VENV / 'bin' / 'lmp'}")
    return 0


if __name__ == "__main__":
    os.chdir(ROOT)
    sys.exit(main())
