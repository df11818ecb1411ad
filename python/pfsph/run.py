"""The one launcher of LAMMPS runs: ``lmp -in DECK`` (or ``mpirun -np N lmp -in DECK``) in a
working folder, with ``-var`` options, extra arguments, the MPICH environment of a shared machine
and a timeout that kills the whole process group.  The tests, the benchmarks and the examples all
start their runs through :func:`run`.

    from pfsph.run import run
    res = run("examples/bending/in.bending", np=2, vars={"n": 5, "tend": 0.05}, cwd="out", timeout=300)
    rc, out = res                         # unpacks as (returncode, output)

The executables are those of one virtual environment (:func:`bin_dir`): the folder of
``sys.executable`` (the running interpreter's venv), or ``<venv>/bin`` when a venv is given.

:func:`pin_plugin` copies the installed ``pfsphplugin.so`` once and returns what a run needs to
use that copy (the real ``lmp`` binary of the ``lammps`` wheel with ``LAMMPS_PLUGIN_PATH`` at the
copy, which is what the venv's ``lmp`` launcher does with the installed folder): a series of runs
then uses one build even when the installed plugin is rebuilt meanwhile.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

__all__ = [
    "MPI_ENV",
    "Pinned",
    "Result",
    "bin_dir",
    "command",
    "lmp_path",
    "mpirun_path",
    "pin_plugin",
    "run",
    "site_packages",
]

PathLike = Union[str, os.PathLike]

#: MPICH busy-polls while waiting; with more ranks than cores (``-np 4`` on 2 cores) every
#: message then waits for a scheduler time slice (measured: 9 s instead of 0.7 s for a 200-step
#: run), and on a shared 2-core machine a waiting rank steals the other's core.  Throttled
#: polling (usleep after 16 idle polls) makes oversubscribed runs fast and changes nothing in
#: the results.  One OpenMP thread unless a run asks for more.
MPI_ENV: dict[str, str] = {
    "MPIR_CVAR_CH4_PROGRESS_THROTTLE": "1",
    "MPIR_CVAR_CH4_PROGRESS_THROTTLE_NO_PROGRESS_COUNT": "16",
    "OMP_NUM_THREADS": "1",
}


def bin_dir(venv: PathLike | None = None) -> Path:
    """The folder of ``lmp`` and ``mpirun``: ``<venv>/bin``, else the folder of the running
    interpreter (not resolved: a venv's python is a symlink to the base interpreter)."""
    return Path(venv) / "bin" if venv else Path(sys.executable).parent


def lmp_path(venv: PathLike | None = None) -> Path:
    return bin_dir(venv) / "lmp"


def mpirun_path(venv: PathLike | None = None) -> Path:
    return bin_dir(venv) / "mpirun"


def site_packages(venv: PathLike | None = None) -> Path:
    """The site-packages folder of the venv of :func:`bin_dir`."""
    return next((bin_dir(venv).parent / "lib").glob("python3*/site-packages"))


@dataclass(frozen=True)
class Pinned:
    """A pinned copy of the plugin: runs with ``pinned=`` use ``lmp`` with ``env``."""

    md5: str
    source: str
    copy: str
    lmp: str  # the real lmp binary of the lammps wheel
    env: dict[str, str] = field(default_factory=dict)  # LAMMPS_PLUGIN_PATH, LAMMPS_POTENTIALS, LD_LIBRARY_PATH

    def record(self) -> dict:
        """What a benchmark record keeps of it."""
        return {"md5": self.md5, "source": self.source, "copy": self.copy}


# the instruction-set copies of the plugin installed beside pfsphplugin.so (CMakeLists.txt)
VARIANT_GLOB = "pfsph-*.so"


def pin_plugin(
    dest: PathLike,
    plugin: PathLike | None = None,
    venv: PathLike | None = None,
    potentials: PathLike | None = None,
) -> Pinned:
    """Copy ``plugin`` (default: the venv's installed ``pfsph/pfsphplugin.so``) to
    ``<dest>/<md5>/pfsphplugin.so``, with the instruction-set copies beside it
    (``pfsph-x86-64-v3.so``, which the plugin hands over to on CPUs that have it; the md5 covers
    them too).  The copy is not next to the package's potentials folder: ``LAMMPS_POTENTIALS`` is
    the environment's, else ``potentials`` (the decks' material files)."""
    sp = site_packages(venv)
    src = Path(plugin) if plugin else sp / "pfsph" / "pfsphplugin.so"
    data = src.read_bytes()
    variants = {p.name: p.read_bytes() for p in sorted(src.parent.glob(VARIANT_GLOB))}
    h = hashlib.md5(data)
    for name, blob in variants.items():
        h.update(name.encode())
        h.update(blob)
    md5 = h.hexdigest()
    dst = Path(dest) / md5
    dst.mkdir(parents=True, exist_ok=True)
    (dst / "pfsphplugin.so").write_bytes(data)
    for name, blob in variants.items():
        (dst / name).write_bytes(blob)
    mpich = (sp / ".." / "..").resolve()  # the mpich wheel puts libmpi in <venv>/lib
    env = {
        "LAMMPS_PLUGIN_PATH": str(dst),
        "LD_LIBRARY_PATH": ":".join(x for x in (os.environ.get("LD_LIBRARY_PATH"), str(mpich)) if x),
    }
    pot = os.environ.get("LAMMPS_POTENTIALS", str(potentials) if potentials else None)
    if pot:
        env["LAMMPS_POTENTIALS"] = pot
    return Pinned(md5, str(src), str(dst / "pfsphplugin.so"), str(sp / "lammps" / "lmp"), env)


def command(
    deck: PathLike | None,
    *,
    np: int = 1,
    vars: Mapping[str, object] | None = None,
    args: Sequence[str] = (),
    log: str | None = "none",
    screen: str | None = None,
    nocite: bool = True,
    omp_threads: int = 0,
    lmp: PathLike | None = None,
    venv: PathLike | None = None,
) -> list[str]:
    """The command line: ``[mpirun -np N] lmp [-in DECK] [-log LOG] [-screen S] [-nocite]
    [-var k v ...] [-sf omp -pk omp T] [args]``.  ``log``/``screen`` None leave the option out
    (LAMMPS's default: log.lammps, output on the screen)."""
    cmd: list[str] = []
    if np > 1:
        cmd += [str(mpirun_path(venv)), "-np", str(int(np))]
    cmd.append(str(lmp) if lmp else str(lmp_path(venv)))
    if deck is not None:
        cmd += ["-in", os.fspath(deck)]
    if log is not None:
        cmd += ["-log", log]
    if screen is not None:
        cmd += ["-screen", screen]
    if nocite:
        cmd.append("-nocite")
    for name, value in (vars or {}).items():
        cmd += ["-var", str(name), str(value)]
    if omp_threads > 0:
        cmd += ["-sf", "omp", "-pk", "omp", str(omp_threads)]
    return cmd + [str(a) for a in args]


@dataclass
class Result:
    """What :func:`run` returns; unpacks as ``rc, out = run(...)``."""

    cmd: list[str]
    cwd: Path
    returncode: int | None  # None when the run was killed by the timeout
    output: str  # stdout and stderr, interleaved as written
    wall: float  # seconds, the whole process
    timed_out: bool = False

    def __iter__(self) -> Iterator:
        return iter((self.returncode, self.output))


def _drop_own_plugin_dir(env: dict[str, str]) -> None:
    """The venv's ``lmp`` launcher (the lammps wheel's) puts the entry points' plugin folders in
    front of ``LAMMPS_PLUGIN_PATH`` itself.  A parent process that imported ``lammps`` has them
    there already, so the child's path would name pfsph's folder twice and LAMMPS load the plugin
    twice (each of its log lines twice): leave the launcher to add it."""
    path = env.get("LAMMPS_PLUGIN_PATH")
    if not path:
        return
    from pfsph import plugin_dir

    own = os.path.realpath(plugin_dir())
    keep = [p for p in path.split(os.pathsep) if p and os.path.realpath(p) != own]
    if keep:
        env["LAMMPS_PLUGIN_PATH"] = os.pathsep.join(keep)
    else:
        del env["LAMMPS_PLUGIN_PATH"]


def run(
    deck: PathLike | None,
    *,
    np: int = 1,
    vars: Mapping[str, object] | None = None,
    args: Sequence[str] = (),
    cwd: PathLike | None = None,
    env: Mapping[str, str] | None = None,
    timeout: float | None = None,
    log: str | None = "none",
    screen: str | None = None,
    nocite: bool = True,
    omp_threads: int = 0,
    venv: PathLike | None = None,
    lmp: PathLike | None = None,
    pinned: Pinned | None = None,
    deck_name: str = "in.lmp",
) -> Result:
    """Run LAMMPS once and wait for it.

    ``deck`` is a path to an existing file, or the text of a deck (a ``str`` holding a newline),
    which is written to ``<cwd>/<deck_name>``; None runs ``lmp`` without ``-in`` (e.g. with
    ``args=["-h"]``).  ``np > 1`` runs ``mpirun -np N``.  ``cwd`` (created) is the working folder,
    where output files land; by default a fresh temporary folder.  The environment is the
    process's, with :data:`MPI_ENV` for what it does not set, then the pinned plugin's, then
    ``env``; ``omp_threads > 0`` adds ``-sf omp -pk omp T`` and ``OMP_NUM_THREADS=T``.  When
    ``timeout`` seconds pass the whole process group (mpirun and every rank) is killed and the
    result has ``timed_out`` set, ``returncode`` None and the output seen so far.  Never raises
    for a failed run."""
    workdir = Path(cwd) if cwd is not None else Path(tempfile.mkdtemp(prefix="pfsph_run_"))
    workdir.mkdir(parents=True, exist_ok=True)
    deck_path: Path | None = None
    if deck is not None:
        text = os.fspath(deck)
        if "\n" in text:
            deck_path = workdir / deck_name
            deck_path.write_text(text)
        else:
            deck_path = Path(text).resolve()
            if not deck_path.is_file():
                raise FileNotFoundError(f"pfsph.run: deck {text} does not exist")
    cmd = command(
        deck_path,
        np=np,
        vars=vars,
        args=args,
        log=log,
        screen=screen,
        nocite=nocite,
        omp_threads=omp_threads,
        lmp=lmp or (pinned.lmp if pinned else None),
        venv=venv,
    )
    full_env = dict(os.environ)
    for k, v in MPI_ENV.items():
        full_env.setdefault(k, v)
    full_env.update(pinned.env if pinned else {})
    full_env.update(env or {})
    if lmp is None and pinned is None:
        _drop_own_plugin_dir(full_env)
    if omp_threads > 0:
        full_env["OMP_NUM_THREADS"] = str(omp_threads)
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd,
        cwd=workdir,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        errors="replace",
        env=full_env,
        start_new_session=True,  # own process group: a timeout kills mpirun and every rank
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
        timed_out = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        timed_out = True
    return Result(cmd, workdir, None if timed_out else proc.returncode, out, time.perf_counter() - t0, timed_out)
