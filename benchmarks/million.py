"""10^6 particles on one rank: memory and cost per particle-step of pF-JST (defaults), against
the same deck at 16^3 = 4096 particles in the same script (benchmarks/RESULTS.md, "10^6 particles fit in
24 GiB with the per-particle-step cost within 1.5x of the small case").

    .venv/bin/python benchmarks/million.py [--n 100] [--steps 20] [--small 16] [--small-steps 300]
                                           [--plugin SO] [--store full|lean]

The deck is benchmarks/decks/million.in (a free, vibrating neo-Hookean block).  Runs the small
block, then the big one, then the small one again (the cost of the small case is the mean of
the two, which brackets any drift of the machine's load).  Writes results/million.json and
copies the big run's log to results/million.log (million_lean.json and .log with --store lean:
pair_style pfsph store lean).  About 5 minutes on this machine.  The cost ratio is also given
per bond-step: an inner particle has 78 bonds, the 16^3 block's particles 66 on average.
"""

from __future__ import annotations

import argparse
import re
import resource
import shutil
import sys

from pfsph.benchlib import Bench, us_per_particle_step, write_json

B = Bench.of(__file__)

MB = 1024.0 * 1024.0


def run(n: int, steps: int, tag: str, store: str) -> dict:
    wd = B.work / f"million_{n}_{tag}"
    rec = B.run_lmp(B.decks / "million.in", {"n": n, "nsteps": steps, "store": store}, wd, timeout=3600)
    rec["n"] = n
    rec["us_per_particle_step"] = us_per_particle_step(rec)
    if rec.get("memory_mb") and rec.get("atoms"):
        rec["bytes_per_particle"] = rec["memory_mb"][1] * MB / rec["atoms"]
    log = wd / "log.lammps"
    if log.exists():
        for ln in log.read_text(errors="replace").splitlines():
            if "reference bonds built" in ln:
                rec["bonds_line"] = ln.strip()
                m = re.search(r"([0-9.]+) per particle", ln)
                rec["bonds_per_particle"] = float(m.group(1)) if m else None
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--small", type=int, default=16)
    ap.add_argument("--small-steps", type=int, default=300)
    ap.add_argument("--plugin")
    ap.add_argument("--store", choices=["full", "lean"], default="full")
    a = ap.parse_args(argv)
    name = "million" if a.store == "full" else "million_lean"
    mach = B.machine()
    mach["pinned_plugin"] = B.pin_plugin(a.plugin)
    s1 = run(a.small, a.small_steps, "before", a.store)
    big = run(a.n, a.steps, "big", a.store)
    # the largest resident set of the runs so far (the big one): what the machine had to hold,
    # beyond LAMMPS's own count of its arrays
    peak_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024.0
    s2 = run(a.small, a.small_steps, "after", a.store)
    small_cost = 0.5 * (s1["us_per_particle_step"] + s2["us_per_particle_step"])
    ratio = big["us_per_particle_step"] / small_cost
    # an inner particle has more bonds than one at a surface, and the small block is more surface:
    # the same ratio per bond-step says what the size itself costs (caches, TLB, memory)
    bb, bs = big.get("bonds_per_particle"), s1.get("bonds_per_particle")
    ratio_bond = ratio * bs / bb if bb and bs else None
    gib = (big.get("memory_mb") or [0, 0, 0])[1] / 1024.0
    out = {
        "case": name,
        "store": a.store,
        "machine": mach,
        "particles": big.get("atoms"),
        "steps": big.get("steps"),
        "loop_time_s": big.get("loop_time"),
        "us_per_particle_step": big["us_per_particle_step"],
        "memory_mb_per_rank": (big.get("memory_mb") or [None, None])[1],
        "bytes_per_particle": big.get("bytes_per_particle"),
        "peak_rss_bytes": peak_rss,
        "peak_rss_bytes_per_particle": peak_rss / big["atoms"] if big.get("atoms") else None,
        "bonds_line": big.get("bonds_line"),
        "small": {
            "particles": s1.get("atoms"),
            "us_per_particle_step": [s1["us_per_particle_step"], s2["us_per_particle_step"]],
        },
        "cost_ratio_to_small": ratio,
        "bonds_per_particle": {"big": bb, "small": bs},
        "cost_ratio_to_small_per_bond": ratio_bond,
        "targets": {
            "fits_24GiB": {
                "value": gib,
                "met": 0 < gib < 24.0,
                "target": "10^6 particles fit in 24 GiB (GiB per rank)",
            },
            "cost_within_1.5x": {
                "value": ratio,
                "met": ratio <= 1.5,
                "target": "cost per particle-step within 1.5x of the small case",
            },
        },
        "runs": [s1, big, s2],
        "command": ".venv/bin/python benchmarks/million.py " + " ".join(argv or sys.argv[1:]),
    }
    write_json(B.results / f"{name}.json", out)
    log = B.work / f"million_{a.n}_big" / "log.lammps"
    if log.exists():
        shutil.copy(log, B.results / f"{name}.log")
    print(
        f"{big.get('atoms')} particles: {big['us_per_particle_step']:.3g} us/particle-step, "
        f"{gib:.2f} GiB per rank ({out['bytes_per_particle']:.0f} bytes per particle; peak RSS "
        f"{out['peak_rss_bytes_per_particle']:.0f}); {s1.get('atoms')} particles: {small_cost:.3g} us; ratio {ratio:.2f}"
        + (f" ({ratio_bond:.2f} per bond-step: {bb:.2f} against {bs:.2f} bonds per particle)" if ratio_bond else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
