"""Shared pytest fixtures and helpers for the pfsph test suite.

* ``lmp``                      fixture: one in-process LAMMPS instance per test, closed afterwards
* ``run_lmp(deck, np=...)``    run ``lmp`` (or ``mpirun -np N lmp``) in a subprocess, with a timeout
* ``read_dump(path)``          frames of a ``dump custom`` / ``write_dump`` text file
* ``read_thermo(output)``      the thermo tables of a LAMMPS screen output
* ``write_block_data(...)``    a LAMMPS data file of a simple-cubic block with fixed atom IDs
* ``DECKS``                    the folder of the small input decks (tests/decks)

Keep this file generic: style-specific helpers belong in the test modules.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Dict, List, NamedTuple, Optional, Sequence, Union

import numpy as np
import pytest

import pfsph  # noqa: F401  (preloads the mpich wheel's libmpi before lammps is imported)

TESTS = Path(__file__).resolve().parent
DECKS = TESTS / "decks"

# the venv's executables sit next to its python (do not resolve the symlink of python itself)
BIN = Path(sys.executable).parent
LMP = BIN / "lmp"
MPIRUN = BIN / "mpirun"

#: command-line options of every subprocess run (quiet, no log file, no citation reminder)
LMP_ARGS = ("-log", "none", "-nocite")

#: MPICH busy-polls while waiting; with more ranks than cores (``-np 4`` on 2 cores) every
#: message then waits for a scheduler time slice (measured: 9 s instead of 0.7 s for a 200-step
#: run).  Throttled polling (usleep after 16 idle polls) makes oversubscribed runs fast and
#: changes nothing in the results.
MPI_ENV = {
    "MPIR_CVAR_CH4_PROGRESS_THROTTLE": "1",
    "MPIR_CVAR_CH4_PROGRESS_THROTTLE_NO_PROGRESS_COUNT": "16",
    "OMP_NUM_THREADS": "1",
}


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


class LmpRun(NamedTuple):
    """Result of :func:`run_lmp`; unpacks as ``rc, out = run_lmp(...)``."""

    returncode: int
    output: str     # stdout + stderr


def run_lmp(
    deck: Union[str, os.PathLike],
    np: int = 1,
    vars: Optional[Dict[str, object]] = None,
    timeout: float = 120.0,
    cwd: Optional[Union[str, os.PathLike]] = None,
    args: Sequence[str] = (),
    env: Optional[Dict[str, str]] = None,
) -> LmpRun:
    """Run a LAMMPS deck with the venv's ``lmp`` in a subprocess and return (returncode, output).

    ``deck`` is a path to an existing file or the text of a deck (anything containing a newline
    is taken as text and written to ``in.lmp`` in ``cwd``).  ``np > 1`` runs
    ``mpirun -np N lmp``.  ``vars`` become ``-var name value`` options.  ``cwd`` is the working
    directory (output files land there); by default a fresh temporary directory.  The whole
    process group is killed when ``timeout`` seconds pass, and the test fails with the output
    seen so far: an MPI run that hangs must never hang the suite.
    """
    workdir = Path(cwd) if cwd is not None else Path(tempfile.mkdtemp(prefix="pfsph_run_"))
    workdir.mkdir(parents=True, exist_ok=True)
    deck_str = os.fspath(deck)
    if "\n" in deck_str:
        deck_path = workdir / "in.lmp"
        deck_path.write_text(deck_str)
    else:
        deck_path = Path(deck_str).resolve()
        if not deck_path.is_file():
            raise FileNotFoundError(f"run_lmp: deck {deck_str} does not exist")
    cmd: List[str] = []
    if np > 1:
        cmd += [str(MPIRUN), "-np", str(int(np))]
    cmd += [str(LMP), "-in", str(deck_path), *LMP_ARGS]
    for name, value in (vars or {}).items():
        cmd += ["-var", str(name), str(value)]
    cmd += list(args)
    full_env = dict(os.environ)
    for k, v in MPI_ENV.items():
        full_env.setdefault(k, v)
    full_env.update(env or {})
    proc = subprocess.Popen(
        cmd,
        cwd=workdir,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        env=full_env,
        start_new_session=True,   # own process group: a timeout kills mpirun and every rank
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        pytest.fail(f"run_lmp: timeout after {timeout} s: {' '.join(cmd)}\n{out[-4000:]}")
    return LmpRun(proc.returncode, out)


def error_lines(output: str) -> List[str]:
    """The lines of a LAMMPS output that start with 'ERROR:' (also 'ERROR on proc N:')."""
    return [ln for ln in output.splitlines() if ln.startswith("ERROR")]


# --------------------------------------------------------------------------- output parsing


class DumpFrame(NamedTuple):
    timestep: int
    natoms: int
    box: np.ndarray          # (3, 2) lo/hi (orthogonal boxes)
    columns: List[str]
    data: np.ndarray         # (natoms, ncolumns) float64, in file order

    def col(self, name: str) -> np.ndarray:
        """One column by its name in the ITEM: ATOMS header."""
        return self.data[:, self.columns.index(name)]

    def cols(self, prefix: str) -> np.ndarray:
        """All columns whose name starts with ``prefix`` (e.g. 'c_s[' or 'f_PFSPH_STATE[')."""
        idx = [k for k, c in enumerate(self.columns) if c.startswith(prefix)]
        return self.data[:, idx]

    def sorted(self, key: str = "id") -> "DumpFrame":
        """The same frame with rows sorted by a column (atom ID by default)."""
        order = np.argsort(self.col(key), kind="stable")
        return self._replace(data=self.data[order])


def read_dump(path: Union[str, os.PathLike]) -> List[DumpFrame]:
    """All frames of a text ``dump custom`` file (numbers parsed with float(): a value written
    with ``format float %.17g`` round-trips bitwise)."""
    lines = Path(path).read_text().splitlines()
    frames: List[DumpFrame] = []
    i = 0
    while i < len(lines):
        if not lines[i].startswith("ITEM: TIMESTEP"):
            i += 1
            continue
        step = int(lines[i + 1])
        natoms = int(lines[i + 3])
        box = np.array([[float(t) for t in lines[i + 5 + k].split()[:2]] for k in range(3)])
        header = lines[i + 8]
        if not header.startswith("ITEM: ATOMS"):
            raise ValueError(f"read_dump: unexpected line {header!r} in {path}")
        columns = header.split()[2:]
        rows = lines[i + 9:i + 9 + natoms]
        data = np.array([[float(t) for t in r.split()] for r in rows], dtype=np.float64)
        data = data.reshape(natoms, len(columns))
        frames.append(DumpFrame(step, natoms, box, columns, data))
        i += 9 + natoms
    return frames


def read_thermo(output: str) -> List[Dict[str, np.ndarray]]:
    """The thermo tables of a LAMMPS output, one dict {column name: values} per run."""
    tables: List[Dict[str, np.ndarray]] = []
    lines = output.splitlines()
    i = 0
    while i < len(lines):
        words = lines[i].split()
        if words and words[0] == "Step":
            names = words
            rows = []
            i += 1
            while i < len(lines) and not lines[i].startswith("Loop time"):
                w = lines[i].split()
                if len(w) == len(names):
                    try:
                        rows.append([float(t) for t in w])
                    except ValueError:
                        pass   # a warning line with the same number of words
                i += 1
            arr = np.array(rows, dtype=np.float64).reshape(-1, len(names))
            tables.append({n: arr[:, k] for k, n in enumerate(names)})
        i += 1
    return tables


# --------------------------------------------------------------------------- input data


def write_block_data(
    path: Union[str, os.PathLike],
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
    out = ["pfsph test block (tests/conftest.py write_block_data)", "",
           f"{natoms} atoms", "1 atom types", ""]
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
