"""Shared code of the benchmark scripts in ``benchmarks/`` (a folder of the source tree, not
installed): the tree's folders, runs of ``lmp`` with a pinned plugin, the records' machine
description and JSON output.

The scripts import it from the installed package, with no ``sys.path`` edits; each one finds its
source tree from its own location:

    from pfsph.benchlib import Bench
    B = Bench.of(__file__)                      # B.root, B.decks, B.examples, B.results, B.work
    mach = B.machine()
    mach["pinned_plugin"] = B.pin_plugin(args.plugin)
    rec = B.run_lmp(B.decks / "million.in", {"n": 8}, B.work / "million_8")

Every timing is LAMMPS's own "Loop time" (setup and neighbour-list builds outside the loop are
not counted); memory is LAMMPS's "Per MPI rank memory allocation" line (:func:`pfsph.io.parse_log`).
``PFSPH_BENCH_RESULTS`` / ``PFSPH_BENCH_WORK`` redirect the records and the run folders (the test
suite's smoke runs of the scripts write to a temporary folder, not over the committed results).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Union

from . import run as _run
from .io import parse_log

__all__ = ["Bench", "find_root", "finite", "us_per_particle_step", "write_json"]

PathLike = Union[str, os.PathLike]


def find_root(start: PathLike | None = None) -> Path:
    """The source tree: ``PFSPH_ROOT``, else the first folder at or above ``start`` (default: the
    current directory), else above this file, that holds ``benchmarks/sweeps.py``."""
    cands = []
    if os.environ.get("PFSPH_ROOT"):
        cands.append(Path(os.environ["PFSPH_ROOT"]))
    here = Path(start).resolve() if start is not None else Path.cwd().resolve()
    cands += [here, *here.parents, *Path(__file__).resolve().parents]
    for c in cands:
        if (c / "benchmarks" / "sweeps.py").exists():
            return c
    raise SystemExit(
        "pfsph: no benchmarks/sweeps.py found from the current directory upwards; "
        "run it inside the pfsph source tree or set PFSPH_ROOT"
    )


class Bench:
    """The folders of one source tree and the runs made from it (with at most one pinned plugin)."""

    def __init__(self, root: PathLike):
        self.root = Path(root).resolve()
        self.bench = self.root / "benchmarks"
        self.decks = self.bench / "decks"
        self.examples = self.root / "examples"
        self.results = Path(os.environ.get("PFSPH_BENCH_RESULTS", self.bench / "results"))
        self.work = Path(os.environ.get("PFSPH_BENCH_WORK", self.bench / "work"))  # run folders; not versioned
        self.pinned: _run.Pinned | None = None

    @classmethod
    def of(cls, script: PathLike) -> Bench:
        """The tree that holds ``script`` (a file somewhere under its ``benchmarks/``)."""
        return cls(find_root(Path(script).resolve().parent))

    # The plugin in the venv is rebuilt by other developers while the benchmarks run.
    # pin_plugin() copies the installed pfsphplugin.so once (or the one given) and every run then
    # uses the real lmp binary with LAMMPS_PLUGIN_PATH pointing at that copy only (what the venv's
    # lmp does, with the installed folder), so that one sweep is made with one build.
    def pin_plugin(self, path: PathLike | None = None) -> dict:
        self.pinned = _run.pin_plugin(self.work / "plugin", path, potentials=self.root / "potentials")
        return self.pinned.record()

    def run_lmp(
        self,
        deck: PathLike,
        variables: dict,
        workdir: PathLike,
        nprocs: int = 1,
        timeout: float = 900.0,
        threads: int = 0,
    ) -> dict:
        """Run one deck in workdir (created), return parse_log() of its log plus wall seconds of
        the whole process.  Never raises on a failed run: the record carries 'error' /
        'returncode'.  threads > 0 runs pair_style pfsph/omp with that many OpenMP threads per
        rank (-sf omp -pk omp N)."""
        workdir = Path(workdir)
        r = _run.run(
            deck,
            np=nprocs,
            vars=variables,
            cwd=workdir,
            env=_run.MPI_ENV,
            timeout=timeout,
            log="log.lammps",
            screen="none",
            omp_threads=threads,
            pinned=self.pinned,
        )
        rc, tail = (-9, "timeout") if r.timed_out else (r.returncode, r.output[-2000:])
        (workdir / "stdout.txt").write_text(tail)
        rec = parse_log(workdir / "log.lammps") if (workdir / "log.lammps").exists() else {}
        exe, mpirun = r.cmd[3 if nprocs > 1 else 0], str(_run.mpirun_path())
        root = str(self.root)
        shown = [
            ".venv/bin/lmp"
            if c == exe
            else ".venv/bin/mpirun"
            if c == mpirun
            else str(Path(c).relative_to(root))
            if c.startswith(root)
            else c[c.index("examples/") :]
            if "/examples/" in c
            else c
            for c in r.cmd
        ]
        rec.update(
            command=" ".join(shown),
            process_wall=r.wall,
            returncode=rc,
            plugin_md5=self.pinned.md5 if self.pinned else None,
            threads=max(threads, 1),
        )
        if rc != 0 and "error" not in rec:
            rec["error"] = tail.strip().splitlines()[-1] if tail.strip() else f"returncode {rc}"
        return rec

    def machine(self) -> dict:
        """lscpu model and cores, LAMMPS version, the plugin build and the git state."""
        info: dict = {}
        try:
            ls = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
            for key, name in (
                ("Model name", "cpu_model"),
                ("CPU(s)", "cpus"),
                ("Core(s) per socket", "cores_per_socket"),
                ("Thread(s) per core", "threads_per_core"),
                ("Hypervisor vendor", "hypervisor"),
            ):
                m = re.search(rf"^{re.escape(key)}:\s+(.+)$", ls, re.M)
                if m:
                    info[name] = m.group(1).strip()
        except FileNotFoundError:
            pass
        try:
            h = _run.run(None, args=["-h"], cwd=self.work, env=_run.MPI_ENV, timeout=120, nocite=False).output
            m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", h)
            info["lammps_version"] = m.group(1).strip() if m else None
        except FileNotFoundError:
            info["lammps_version"] = None
        info["plugin_md5"] = plugin_md5()
        try:
            info["git_head"] = subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"], cwd=self.root, capture_output=True, text=True
            ).stdout.strip()
            dirty = subprocess.run(
                ["git", "status", "--porcelain", "--", "src", "examples"],
                cwd=self.root,
                capture_output=True,
                text=True,
            ).stdout.strip()
            info["git_dirty_src_examples"] = bool(dirty)
        except FileNotFoundError:
            pass
        info["python"] = sys.version.split()[0]
        info["date"] = time.strftime("%Y-%m-%d %H:%M:%S %Z")
        try:
            info["loadavg_at_start"] = os.getloadavg()
        except OSError:
            pass
        return info


def plugin_md5() -> str | None:
    """md5 of the installed pfsphplugin.so now (None if there is none)."""
    try:
        from . import plugin_path

        return hashlib.md5(plugin_path().read_bytes()).hexdigest()
    except Exception:  # noqa: BLE001 - a record field, not a failure
        return None


def us_per_particle_step(rec: dict) -> float:
    if not rec.get("steps") or not rec.get("atoms"):
        return math.nan
    return 1e6 * rec["loop_time"] / (rec["steps"] * rec["atoms"])


def write_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1, default=_json_default) + "\n")


def _json_default(o):
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:
        pass
    return str(o)


def finite(x) -> float | None:
    """JSON-safe float (None for nan/inf)."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None
