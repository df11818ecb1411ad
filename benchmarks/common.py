"""Shared helpers of the benchmark scripts: running lmp, parsing its log, the machine record.

Every timing is LAMMPS's own "Loop time" (setup and neighbour-list builds outside the loop are
not counted); memory is LAMMPS's "Per MPI rank memory allocation" line.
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

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
DECKS = BENCH / "decks"
# PFSPH_BENCH_RESULTS / PFSPH_BENCH_WORK redirect the records and the run folders (the test suite's
# smoke runs of the scripts write to a temporary folder, not over the committed results)
RESULTS = Path(os.environ.get("PFSPH_BENCH_RESULTS", BENCH / "results"))
WORK = Path(os.environ.get("PFSPH_BENCH_WORK", BENCH / "work"))   # run folders (logs, dumps); not versioned
VENV = ROOT / ".venv" / "bin"
LMP = str(VENV / "lmp")
MPIRUN = str(VENV / "mpirun")
EXAMPLES = ROOT / "examples"

# MPICH busy-polls by default: on a shared 2-core machine that steals the other rank's core
ENV = dict(os.environ,
           MPIR_CVAR_CH4_PROGRESS_THROTTLE="1",
           MPIR_CVAR_CH4_PROGRESS_THROTTLE_NO_PROGRESS_COUNT="16",
           OMP_NUM_THREADS="1")

_F = r"([-+0-9.eE]+)"

# The plugin in .venv is rebuilt by other developers while the benchmarks run.  pin_plugin()
# copies the installed pfsphplugin.so once (or the one given) and every run then uses the real
# lmp binary with LAMMPS_PLUGIN_PATH pointing at that copy only (what .venv/bin/lmp does, with
# the installed folder), so that one sweep is made with one build.
_PIN: dict = {}


def _site_packages() -> Path:
    return next((ROOT / ".venv" / "lib").glob("python3*/site-packages"))


def pin_plugin(path: str | Path | None = None) -> dict:
    import shutil
    src = Path(path) if path else _site_packages() / "pfsph" / "pfsphplugin.so"
    data = src.read_bytes()
    md5 = hashlib.md5(data).hexdigest()
    dst = WORK / "plugin" / md5
    dst.mkdir(parents=True, exist_ok=True)
    (dst / "pfsphplugin.so").write_bytes(data)
    mpich = (_site_packages() / ".." / "..").resolve()          # the mpich wheel puts libmpi in .venv/lib
    # the copy is not next to the package's potentials folder: point LAMMPS_POTENTIALS at the
    # repository's (material files of the decks, e.g. rubber.pfsph)
    env = dict(ENV, LAMMPS_PLUGIN_PATH=str(dst), LAMMPS_POTENTIALS=ENV.get("LAMMPS_POTENTIALS", str(ROOT / "potentials")),
               LD_LIBRARY_PATH=":".join(x for x in (os.environ.get("LD_LIBRARY_PATH"), str(mpich)) if x))
    _PIN.update(md5=md5, source=str(src), dir=str(dst), env=env,
                lmp=str(_site_packages() / "lammps" / "lmp"))
    _ = shutil  # noqa: F841
    return {"md5": md5, "source": str(src), "copy": str(dst / "pfsphplugin.so")}


def parse_log(path: str | Path) -> dict:
    """Loop time, steps, atoms, ranks, memory (MB, min/avg/max), pfsph/integrate settings,
    MACHDYN neighbour count, LAMMPS version, errors, and the last thermo rows."""
    text = Path(path).read_text(errors="replace")
    out: dict = {"log": str(path)}
    m = re.search(r"LAMMPS \((.+?)\)", text)
    out["lammps_version"] = m.group(1) if m else None
    loops = re.findall(r"Loop time of " + _F + r" on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    if loops:
        lt, nprocs, steps, atoms = loops[-1]
        out.update(loop_time=float(lt), nprocs=int(nprocs), steps=int(steps), atoms=int(atoms))
    m = re.search(r"([0-9.]+)% CPU use with (\d+) MPI tasks x (\d+) OpenMP threads", text)
    if m and "loop_time" in out:
        # share of the loop's wall time the process got: on a shared machine Loop time x CPU use
        # (the loop's CPU seconds, per rank) is the less noisy figure
        out["cpu_use"] = float(m.group(1)) / 100.0
        out["loop_cpu"] = out["loop_time"] * out["cpu_use"]
    mem = re.findall(r"Per MPI rank memory allocation \(min/avg/max\) = " + _F + r" \| " + _F + r" \| " + _F, text)
    if mem:
        out["memory_mb"] = [float(v) for v in mem[-1]]
    m = re.search(r"pfsph/integrate: scheme (\w+), dt = " + _F + r" \(dt c_p/h = " + _F + r", dt c_p/dx = "
                  + _F + r"\), kappa4 = " + _F + r", kappa2 = " + _F + r" \(sensor " + _F + r"\), angmom (\w+)", text)
    if m:
        out["pfsph"] = {"scheme": m.group(1), "dt": float(m.group(2)), "dt_cp_h": float(m.group(3)),
                        "dt_cp_dx": float(m.group(4)), "kappa4": float(m.group(5)), "kappa2": float(m.group(6)),
                        "sensor": float(m.group(7)), "angmom": m.group(8)}
    m = re.search(r"average # of neighbors/particle in group tlsph = " + _F, text)
    if m:
        out["machdyn_neighbours"] = float(m.group(1))
    errs = re.findall(r"^ERROR.*$", text, re.M)
    if errs:
        out["error"] = errs[-1]
    return out


def run_lmp(deck: str | Path, variables: dict, workdir: str | Path, nprocs: int = 1,
            timeout: float = 900.0, threads: int = 0) -> dict:
    """Run one deck in workdir (created), return parse_log() of its log plus wall seconds of the
    whole process.  Never raises on a failed run: the record carries 'error' / 'returncode'.
    threads > 0 runs pair_style pfsph/omp with that many OpenMP threads per rank (-sf omp -pk omp N)."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    exe = _PIN.get("lmp", LMP)
    cmd = [exe, "-in", str(deck), "-log", "log.lammps", "-screen", "none", "-nocite"]
    for k, v in variables.items():
        cmd += ["-var", str(k), str(v)]
    env = dict(_PIN.get("env", ENV))
    if threads > 0:
        cmd += ["-sf", "omp", "-pk", "omp", str(threads)]
        env["OMP_NUM_THREADS"] = str(threads)
    if nprocs > 1:
        cmd = [MPIRUN, "-np", str(nprocs)] + cmd
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=workdir, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           timeout=timeout)
        rc, tail = p.returncode, p.stdout.decode(errors="replace")[-2000:]
    except subprocess.TimeoutExpired:
        rc, tail = -9, "timeout"
    wall = time.perf_counter() - t0
    (workdir / "stdout.txt").write_text(tail)
    rec = parse_log(workdir / "log.lammps") if (workdir / "log.lammps").exists() else {}
    shown = [".venv/bin/lmp" if c == exe else ".venv/bin/mpirun" if c == MPIRUN else
             str(Path(c).relative_to(ROOT)) if c.startswith(str(ROOT)) else
             c[c.index("examples/"):] if "/examples/" in c else c for c in cmd]
    rec.update(command=" ".join(shown), process_wall=wall, returncode=rc, plugin_md5=_PIN.get("md5"),
               threads=max(threads, 1))
    if rc != 0 and "error" not in rec:
        rec["error"] = tail.strip().splitlines()[-1] if tail.strip() else f"returncode {rc}"
    return rec


def us_per_particle_step(rec: dict) -> float:
    if not rec.get("steps") or not rec.get("atoms"):
        return math.nan
    return 1e6 * rec["loop_time"] / (rec["steps"] * rec["atoms"])


def plugin_md5() -> str | None:
    try:
        out = subprocess.run([str(VENV / "python"), "-c", "import pfsph; print(pfsph.plugin_path())"],
                             capture_output=True, text=True, env=ENV).stdout.strip()
        return hashlib.md5(Path(out).read_bytes()).hexdigest()
    except Exception:  # noqa: BLE001 - a record field, not a failure
        return None


def machine() -> dict:
    """lscpu model and cores, LAMMPS version, the plugin build and the git state."""
    info: dict = {}
    try:
        ls = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for key, name in (("Model name", "cpu_model"), ("CPU(s)", "cpus"), ("Core(s) per socket", "cores_per_socket"),
                          ("Thread(s) per core", "threads_per_core"), ("Hypervisor vendor", "hypervisor")):
            m = re.search(rf"^{re.escape(key)}:\s+(.+)$", ls, re.M)
            if m:
                info[name] = m.group(1).strip()
    except FileNotFoundError:
        pass
    try:
        h = subprocess.run([LMP, "-h"], capture_output=True, text=True, env=ENV).stdout
        m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", h)
        info["lammps_version"] = m.group(1).strip() if m else None
    except FileNotFoundError:
        info["lammps_version"] = None
    info["plugin_md5"] = plugin_md5()
    try:
        info["git_head"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                          text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src", "examples"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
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
