"""The one reader of what LAMMPS writes: text dumps, ``fix ave/time`` history files, the thermo
tables and the summary lines of a screen output or log file.

* :func:`read_frames` / :func:`read_dump`: the frames of a text dump (``dump custom``,
  ``dump atom``, ``write_dump``; an optional ``ITEM: TIME``; orthogonal or triclinic box bounds) as
  :class:`Frame` tuples with columns by name (:meth:`Frame.col`, :meth:`Frame.cols`), an ID-sorted
  copy (:meth:`Frame.sorted`) and a ``{column: array}`` view (:meth:`Frame.as_dict`);
* :func:`read_history`: a ``fix ave/time`` file as a 2-D array (rows of step, values...);
* :func:`read_thermo`: the thermo tables of a run, one ``{column: array}`` per ``run``;
* :func:`error_lines`, :func:`loops` and :func:`parse_log`: the ERROR lines, the "Loop time"
  lines and the figures the benchmarks record (loop time, CPU use, memory, integrator settings).

Every number is parsed with Python's ``float()``, so a value written with ``format float %.17g``
round-trips bitwise.  Where a function takes an output, a ``str`` is the text itself and an
``os.PathLike`` (a ``Path``) is a file to read.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import NamedTuple, Union

import numpy as np

__all__ = [
    "Frame",
    "Loop",
    "error_lines",
    "last_thermo",
    "loops",
    "parse_log",
    "read_dump",
    "read_frames",
    "read_history",
    "read_thermo",
]

PathLike = Union[str, os.PathLike]


class Frame(NamedTuple):
    """One frame of a text dump."""

    timestep: int
    box: np.ndarray  # (3, 2) lo/hi (for a triclinic box: the bounding box)
    columns: list[str]
    data: np.ndarray  # (natoms, ncolumns) float64, in file order
    time: float | None = None  # the ITEM: TIME value ('dump_modify time yes'), else None

    @property
    def natoms(self) -> int:
        return len(self.data)

    def col(self, name: str) -> np.ndarray:
        """One column by its name in the ITEM: ATOMS header."""
        return self.data[:, self.columns.index(name)]

    def take(self, names: Sequence[str]) -> np.ndarray:
        """The named columns, in that order, as an (natoms, len(names)) array."""
        return self.data[:, [self.columns.index(c) for c in names]]

    def cols(self, prefix: str) -> np.ndarray:
        """All columns whose name starts with ``prefix`` (e.g. 'c_s[' or 'f_PFSPH_STATE[')."""
        idx = [k for k, c in enumerate(self.columns) if c.startswith(prefix)]
        return self.data[:, idx]

    def sorted(self, key: str = "id") -> Frame:
        """The same frame with rows sorted by a column (atom ID by default)."""
        order = np.argsort(self.col(key), kind="stable")
        return self._replace(data=self.data[order])

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{column name: values}`` in row order."""
        return {c: self.data[:, k] for k, c in enumerate(self.columns)}


def _text(src: str | os.PathLike) -> str:
    return Path(src).read_text(errors="replace") if isinstance(src, os.PathLike) else src


def _numbers(words: list[str], count: int) -> np.ndarray:
    return np.fromiter(map(float, words), dtype=np.float64, count=count)


def read_frames(path: PathLike) -> Iterator[Frame]:
    """The frames of a LAMMPS text dump, one at a time, in file order."""
    with open(path) as f:
        lines = iter(f)
        for line in lines:
            if not line.startswith("ITEM: TIMESTEP"):
                continue
            step = int(next(lines).split()[0])
            item = next(lines)
            time = None
            if item.startswith("ITEM: TIME"):  # 'dump_modify time yes' adds a TIME item
                time = float(next(lines).split()[0])
                item = next(lines)
            if not item.startswith("ITEM: NUMBER OF ATOMS"):
                raise ValueError(f"{path}: unexpected line {item.strip()!r}")
            natoms = int(next(lines).split()[0])
            next(lines)  # ITEM: BOX BOUNDS ...
            box = np.array([[float(t) for t in next(lines).split()[:2]] for _ in range(3)])
            header = next(lines)
            if not header.startswith("ITEM: ATOMS"):
                raise ValueError(f"{path}: unexpected line {header.strip()!r}")
            columns = header.split()[2:]
            words = "".join(next(lines) for _ in range(natoms)).split()
            if len(words) != natoms * len(columns):
                raise ValueError(
                    f"{path}: step {step}: {len(words)} values for {natoms} atoms x {len(columns)} columns"
                )
            data = _numbers(words, len(words)).reshape(natoms, len(columns))
            yield Frame(step, box, columns, data, time)


def read_dump(path: PathLike) -> list[Frame]:
    """All frames of a text dump as a list."""
    return list(read_frames(path))


def read_history(path: PathLike) -> np.ndarray:
    """A ``fix ave/time`` file: rows of (step, values...), '#' lines skipped, always 2-D."""
    return np.loadtxt(path, comments="#", ndmin=2)


def read_thermo(output: PathLike) -> list[dict[str, np.ndarray]]:
    """The thermo tables of a LAMMPS screen output or log (text, or a Path), one dict
    ``{column name: values}`` per run.  A table starts at its 'Step ...' header and ends at
    'Loop time' (or the end of the text); lines with another number of words, or words that are
    not numbers (warnings), are skipped."""
    tables: list[dict[str, np.ndarray]] = []
    lines = _text(output).splitlines()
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
                        pass  # a warning line with the same number of words
                i += 1
            arr = np.array(rows, dtype=np.float64).reshape(-1, len(names))
            tables.append({n: arr[:, k] for k, n in enumerate(names)})
        i += 1
    return tables


def last_thermo(output: PathLike) -> dict[str, float]:
    """The last row of the last thermo table as ``{column: value}`` ({} without one)."""
    tables = read_thermo(output)
    if not tables or not len(tables[-1]["Step"]):
        return {}
    return {name: float(values[-1]) for name, values in tables[-1].items()}


def error_lines(output: PathLike) -> list[str]:
    """The lines of a LAMMPS output that start with 'ERROR' ('ERROR:', 'ERROR on proc N:')."""
    return [ln for ln in _text(output).splitlines() if ln.startswith("ERROR")]


class Loop(NamedTuple):
    """One 'Loop time of T on P procs for S steps with N atoms' line."""

    time: float
    procs: int
    steps: int
    atoms: int


_F = r"([-+0-9.eE]+)"
_LOOP = re.compile(r"Loop time of " + _F + r" on (\d+) procs for (\d+) steps with (\d+) atoms")


def loops(output: PathLike) -> list[Loop]:
    """Every 'Loop time' line of an output, in order."""
    return [Loop(float(t), int(p), int(s), int(n)) for t, p, s, n in _LOOP.findall(_text(output))]


def parse_log(path: PathLike) -> dict:
    """What the benchmarks record from a log: loop time, steps, atoms, ranks (of the last run),
    CPU use, memory (MB, min/avg/max), the pfsph/integrate settings line, MACHDYN's neighbour
    count, the LAMMPS version and the last ERROR line."""
    text = Path(path).read_text(errors="replace")
    out: dict = {"log": str(path)}
    m = re.search(r"LAMMPS \((.+?)\)", text)
    out["lammps_version"] = m.group(1) if m else None
    runs = loops(text)
    if runs:
        last = runs[-1]
        out.update(loop_time=last.time, nprocs=last.procs, steps=last.steps, atoms=last.atoms)
    m = re.search(r"([0-9.]+)% CPU use with (\d+) MPI tasks x (\d+) OpenMP threads", text)
    if m and "loop_time" in out:
        # share of the loop's wall time the process got: on a shared machine Loop time x CPU use
        # (the loop's CPU seconds, per rank) is the less noisy figure
        out["cpu_use"] = float(m.group(1)) / 100.0
        out["loop_cpu"] = out["loop_time"] * out["cpu_use"]
    mem = re.findall(r"Per MPI rank memory allocation \(min/avg/max\) = " + _F + r" \| " + _F + r" \| " + _F, text)
    if mem:
        out["memory_mb"] = [float(v) for v in mem[-1]]
    # the integrator's settings line (printed at set-up and again when the settings change: the
    # last one is in force at the end) and its stability line
    ms = list(
        re.finditer(
            r"pfsph/integrate: scheme (\w+), dt = "
            + _F
            + r" \(dt c_p/h = "
            + _F
            + r", dt c_p/dx = "
            + _F
            + r"\), kappa4 = "
            + _F
            + r"(?: \(off\))?(?:, kappaj = [-+0-9.eE]+)?, kappa2 = "
            + _F
            + r" \((?:off|sensor (?:([a-z]+) )?"
            + _F
            + r")\), angmom (\w+)",
            text,
        )
    )
    if ms:
        m = ms[-1]
        out["pfsph"] = {
            "scheme": m.group(1),
            "dt": float(m.group(2)),
            "dt_cp_h": float(m.group(3)),
            "dt_cp_dx": float(m.group(4)),
            "kappa4": float(m.group(5)),
            "kappa2": float(m.group(6)),
            # (none with kappa2 0: the line says "off"; older logs without a form had the peak one)
            "sensor_form": None if m.group(8) is None else (m.group(7) or "peak"),
            "sensor": None if m.group(8) is None else float(m.group(8)),
            "angmom": m.group(9),
        }
    ms = list(
        re.finditer(
            r"pfsph/integrate: stability: dt omega_max = "
            + _F
            + r", dt D4 rate = "
            + _F
            + r", largest stable cfl "
            + _F
            + r", D2 cap "
            + _F,
            text,
        )
    )
    if ms and "pfsph" in out:
        m = ms[-1]
        out["pfsph"].update(
            dt_omega_max=float(m.group(1)),
            dt_d4_rate=float(m.group(2)),
            max_stable_cfl=float(m.group(3)),
            d2_cap=float(m.group(4)),
        )
    m = re.search(r"average # of neighbors/particle in group tlsph = " + _F, text)
    if m:
        out["machdyn_neighbours"] = float(m.group(1))
    errs = error_lines(text)
    if errs:
        out["error"] = errs[-1]
    return out
