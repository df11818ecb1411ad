"""Shared pytest fixtures and helpers for the pfsph test suite (tests/README.md).

* ``lmp``                      fixture: one in-process LAMMPS instance per test, closed afterwards
* ``run_lmp(deck, np=...)``    :func:`pfsph.run.run` with the suite's options: ``lmp`` (or
                               ``mpirun -np N lmp``) in a subprocess, quiet, with a timeout that
                               fails the test; a run on more than one rank needs ``@pytest.mark.mpi``
* ``write_block_data(...)``    a LAMMPS data file of a simple-cubic block with fixed atom IDs
* ``ROOT``, ``EXAMPLES``, ``DECKS``  the source tree, its examples/ and the small decks (tests/decks)

The readers of what LAMMPS writes (dumps, thermo tables, ERROR lines) are :mod:`pfsph.io`.
This file is importable from every test folder (``pythonpath = ["tests"]`` in pyproject.toml).
Keep it generic: style-specific helpers belong in the test modules.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import pytest

import pfsph  # noqa: F401  (preloads the mpich wheel's libmpi before lammps is imported)
from pfsph import run as _run

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
EXAMPLES = ROOT / "examples"
DECKS = TESTS / "decks"


# --------------------------------------------------------------------------- markers


_CURRENT: pytest.Item | None = None


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Remember the running test (module fixtures run inside its setup) for run_lmp's check."""
    global _CURRENT
    _CURRENT = item


# --------------------------------------------------------------------------- in-process LAMMPS


@pytest.fixture
def lmp():
    """A fresh in-process LAMMPS instance (no log file, no screen output), closed after the test."""
    from lammps import lammps

    inst = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        yield inst
    finally:
        inst.close()


# --------------------------------------------------------------------------- subprocess runs


def run_lmp(
    deck: str | os.PathLike,
    np: int = 1,
    vars: dict[str, object] | None = None,
    timeout: float = 120.0,
    cwd: str | os.PathLike | None = None,
    args: Sequence[str] = (),
    env: dict[str, str] | None = None,
) -> _run.Result:
    """Run a LAMMPS deck with the venv's ``lmp`` in a subprocess; unpacks as ``rc, out``.

    ``deck`` is a path to an existing file or the text of a deck (anything containing a newline
    is taken as text and written to ``in.lmp`` in ``cwd``).  ``np > 1`` runs
    ``mpirun -np N lmp`` and is only allowed in a test marked ``mpi``.  ``vars`` become
    ``-var name value`` options.  ``cwd`` is the working directory (output files land there); by
    default a fresh temporary directory.  The whole process group is killed when ``timeout``
    seconds pass, and the test fails with the output seen so far: an MPI run that hangs must
    never hang the suite.
    """
    if np > 1 and _CURRENT is not None and _CURRENT.get_closest_marker("mpi") is None:
        pytest.fail(f"{_CURRENT.nodeid} runs mpirun -np {np}: mark it @pytest.mark.mpi (tests/README.md)")
    res = _run.run(deck, np=np, vars=vars, args=args, cwd=cwd, env=env, timeout=timeout)
    if res.timed_out:
        pytest.fail(f"run_lmp: timeout after {timeout} s: {' '.join(res.cmd)}\n{res.output[-4000:]}")
    return res


# --------------------------------------------------------------------------- input data


def write_block_data(
    path: str | os.PathLike,
    n: Sequence[int],
    dx: float,
    origin: Sequence[float] = (0.0, 0.0, 0.0),
    box: Sequence[Sequence[float]] = ((-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)),
    mass: float = 1.0,
) -> int:
    """Write a LAMMPS data file (atom_style atomic, 1 type) of an nx x ny x nz simple-cubic block
    with spacing dx whose first particle sits at ``origin + dx/2``.  IDs run x fastest, then y,
    then z, independent of the MPI decomposition (``create_atoms`` numbers atoms by owning
    rank, so its IDs change with the processor grid).  Returns the number of atoms."""
    nx, ny, nz = (int(k) for k in n)
    natoms = nx * ny * nz
    out = ["pfsph test block (tests/conftest.py write_block_data)", "", f"{natoms} atoms", "1 atom types", ""]
    for (lo, hi), ax in zip(box, "xyz"):
        out.append(f"{lo!r} {hi!r} {ax}lo {ax}hi")
    out += ["", "Masses", "", f"1 {mass!r}", "", "Atoms # atomic", ""]
    tag = 0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                tag += 1
                x = origin[0] + (i + 0.5) * dx
                y = origin[1] + (j + 0.5) * dx
                z = origin[2] + (k + 0.5) * dx
                out.append(f"{tag} 1 {x!r} {y!r} {z!r}")
    Path(path).write_text("\n".join(out) + "\n")
    return natoms
