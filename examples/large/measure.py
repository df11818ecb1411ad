"""Run in.large and measure what it needs: the wall time, LAMMPS's own memory line, and the
resident memory of the LAMMPS processes (sampled from /proc every second: the largest sum over
the ranks at one instant, and the sum of each rank's peak), written to large_run.json.

    python measure.py [--np 2] [--vars n=49 tend=0.1] [--out large_run.json]

--np 1 runs lmp directly, otherwise through the mpiexec of the same virtual environment."""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def descendants(root: int) -> list[int]:
    """The process IDs below root (from the parent IDs in /proc/*/stat)."""
    parent: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        parent[int(d)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, todo = [], [root]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def memory_kib(pid: int) -> tuple[str, int, int] | None:
    """(name, VmRSS, VmHWM) of a process, in KiB."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    f = dict(re.findall(r"^(\w+):\s+(\S+)", status, re.M))
    if "VmRSS" not in f:
        return None
    return f.get("Name", "?"), int(f["VmRSS"]), int(f.get("VmHWM", f["VmRSS"]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--np", type=int, default=2, help="MPI ranks (default 2, the machine's cores)")
    ap.add_argument("--vars", nargs="*", default=[], help="deck variables as name=value")
    ap.add_argument("--out", default="large_run.json")
    a = ap.parse_args()
    venv_bin = Path(sys.executable).parent
    lmp = shutil.which("lmp", path=str(venv_bin)) or shutil.which("lmp")
    if lmp is None:
        sys.exit("measure.py: no lmp next to this python or on PATH (install the project first, README.md)")
    cmd = [lmp, "-in", str(HERE / "in.large")]
    for v in a.vars:
        name, _, value = v.partition("=")
        if not value:
            sys.exit(f"measure.py: --vars takes name=value, got {v!r}")
        cmd += ["-var", name, value]
    if a.np > 1:
        mpiexec = shutil.which("mpiexec", path=str(venv_bin)) or shutil.which("mpiexec")
        if mpiexec is None:
            sys.exit("measure.py: no mpiexec found for --np > 1")
        cmd = [mpiexec, "-np", str(a.np), *cmd]
    print(" ".join(cmd), flush=True)
    t0 = time.time()
    log = open("measure.log", "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    peak_sum, hwm = 0, {}
    while proc.poll() is None:
        now = 0
        for pid in descendants(proc.pid) + [proc.pid]:
            m = memory_kib(pid)
            if m and m[0].startswith("lmp"):
                now += m[1]
                hwm[pid] = max(hwm.get(pid, 0), m[2])
        peak_sum = max(peak_sum, now)
        time.sleep(1.0)
    wall = time.time() - t0
    log.close()
    text = Path("measure.log").read_text()
    atoms = re.findall(r"with (\d+) atoms", text)
    mem = re.findall(r"Per MPI rank memory allocation \(min/avg/max\) = ([\d.]+) \| ([\d.]+) \| ([\d.]+) Mbytes", text)
    loops = re.findall(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps", text)
    out = {
        "command": " ".join(cmd),
        "returncode": proc.returncode,
        "wall_s": wall,
        "particles": int(atoms[-1]) if atoms else None,
        "ranks": a.np,
        "lammps_memory_MB_per_rank_max": max(float(m[2]) for m in mem) if mem else None,
        "rss_peak_sum_GiB": peak_sum / 2**20,
        "rss_rank_peaks_sum_GiB": sum(hwm.values()) / 2**20,
        "loop_s": float(loops[-1][0]) if loops else None,
        "steps": int(loops[-1][2]) if loops else None,
        "setup_s": wall - float(loops[-1][0]) if loops else None,
    }
    if out["particles"] and out["steps"] and out["loop_s"]:
        out["us_per_particle_step_per_rank"] = out["loop_s"] * a.np / (out["particles"] * out["steps"]) * 1e6
        out["bytes_per_particle_rss"] = out["rss_rank_peaks_sum_GiB"] * 2**30 / out["particles"]
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    for k, v in out.items():
        print(f"{k}: {v}")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
