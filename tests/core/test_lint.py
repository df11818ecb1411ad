"""The tree is formatted and lint-free: ``ruff check`` and ``ruff format --check`` on the Python
of python/, tests/, benchmarks/ and examples/ (settings in pyproject.toml), and ``clang-format``
on the C++ of src/ and tests/core/cpp (settings in .clang-format).  Both tools are pinned in the
``test`` extra: a missing one is a failure, not a skip.  Fix the findings with ``ruff format``,
``ruff check --fix`` and ``clang-format -i`` (tests/README.md)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

FOLDERS = ["python", "tests", "benchmarks", "examples"]
CPP = sorted(str(p.relative_to(ROOT)) for d in ("src", "tests/core/cpp") for p in (ROOT / d).rglob("*.[ch]*"))


@pytest.mark.parametrize(
    "args",
    [["check", "--no-fix", "--output-format", "concise"], ["format", "--check", "--diff"]],
    ids=["check", "format"],
)
def test_ruff(args):
    p = subprocess.run(
        [sys.executable, "-m", "ruff", *args, *FOLDERS], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, f"ruff {' '.join(args)}:\n{p.stdout[-6000:]}{p.stderr[-2000:]}"


def test_clang_format():
    exe = Path(sys.executable).parent / "clang-format"
    assert exe.exists(), "clang-format is missing: install the test extra (python3 python/bootstrap.py --test)"
    assert len(CPP) > 30 and "src/lammps/pair_pfsph.cpp" in CPP
    p = subprocess.run([str(exe), "--dry-run", "--Werror", *CPP], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"clang-format --dry-run:\n{p.stderr[-6000:]}"
