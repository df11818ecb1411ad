"""The Python code of the tree passes ruff (pinned in the ``test`` extra; settings in
pyproject.toml): ``ruff check`` and ``ruff format --check`` on python/, tests/, benchmarks/ and
examples/.  Fix the findings with ``ruff format`` and ``ruff check --fix`` (tests/README.md)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import ROOT

FOLDERS = ["python", "tests", "benchmarks", "examples"]

import ruff  # noqa: E402,F401  (the test extra pins it: a missing ruff is a failure, not a skip)


@pytest.mark.parametrize(
    "args",
    [["check", "--no-fix", "--output-format", "concise"], ["format", "--check", "--diff"]],
    ids=["check", "format"],
)
def test_ruff(args):
    p = subprocess.run(
        [sys.executable, "-m", "ruff", *args, *FOLDERS], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    rc = p.returncode
    assert rc == 0, f"ruff {' '.join(args)}:\n{p.stdout[-6000:]}{p.stderr[-2000:]}"
