"""Scale-out evidence: strong and weak scaling on 1, 2 and 4 ranks (4 oversubscribed on this
2-core machine, so its times are not speed-ups: its counters are the point), MPI x OpenMP
hybrids, the code's own communication counters, and a model of the time per step of 10^8
particles on 64 and 512 nodes of a typical cluster.

    .venv/bin/python benchmarks/scaling.py [--plugin SO] [--steps 100] [--out results/scaling.json]
    .venv/bin/python benchmarks/scaling.py --model-only      # the model again from the record in --out
                                                             # (read, then rewritten with the model)

What the runs give (per run, from the log):
  * Loop time, the cost per particle-step, and LAMMPS's Comm share of the loop;
  * fix pfsph/integrate's line at the end of a run: per step and rank, the halo values the
    ghosts received from the pair's forward communications, their number, the ghosts per rank,
    and the global reductions (the stress check; the projection, n x 70 64-bit integers).

Strong scaling: the bending column 13 x 13 x 73 = 12337 particles (benchmarks/decks/
bending_pfsph.in, the leapfrog default).  Weak scaling: the free block of benchmarks/decks/
million.in with n^3 = 4096 particles per rank (n = 16, 20, 25 for 1, 2, 4 ranks).  Hybrids:
1 x 2 and 2 x 2 (ranks x threads, pair_style pfsph/omp).

The model (written into results/scaling.json; benchmarks/RESULTS.md quotes it) takes
  t_step = c N/P                                  the measured cost per particle-step, one core
         + 6 f alpha + B_node / beta_node         f forward communications, each 6 messages of
                                                  a brick decomposition; B_node = (w + 3) 8 bytes
                                                  x the ghosts of a node's 4 x 4 x 4 block of
                                                  sub-domains, through its one port (w values
                                                  per ghost and step, measured; 3 for LAMMPS's
                                                  own positions); copies inside a node are left out
         + r 2 log2(P) (alpha + b / beta)         r reductions (recursive doubling), b bytes
with the ghosts of a cubic sub-domain of n particles, (n^(1/3) + 2 d)^3 - n, d the ghost depth in
spacings (fitted to the measured ghost counts), and stated network figures.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import sys
from pathlib import Path

from pfsph.benchlib import Bench, us_per_particle_step, write_json

B = Bench.of(__file__)

COUNTERS = re.compile(
    r"per step and rank: ([0-9.eE+-]+) halo values received \(([0-9.eE+-]+) kB; min ([0-9.eE+-]+), max "
    r"([0-9.eE+-]+)\) in ([0-9.eE+-]+) forward communications, for ([0-9.eE+-]+) ghosts \(min ([0-9.eE+-]+), "
    r"max ([0-9.eE+-]+)\); ([0-9.eE+-]+) global reductions, ([0-9.eE+-]+) of them the projection's \((\d+) bytes each\)"
)
COMM = re.compile(r"^Comm\s+\|.*\|\s+([0-9.]+)\s*$", re.M)

# a typical cluster node and network (stated, not measured): 2 x 32 cores, one 100 Gb/s
# InfiniBand port (12.5 GB/s) shared by its 64 ranks, 1.5 us point-to-point latency
NODE = {"cores": 64, "alpha_s": 1.5e-6, "beta_node_Bps": 12.5e9, "core_speed_vs_this_vm": 1.5}


def run_case(tag: str, deck: str, variables: dict, nprocs: int, threads: int, steps: int) -> dict:
    wd = B.work / f"scaling_{tag}"
    rec = B.run_lmp(B.decks / deck, {**variables, "nsteps": steps}, wd, nprocs=nprocs, threads=threads, timeout=1800)
    text = (wd / "log.lammps").read_text(errors="replace") if (wd / "log.lammps").exists() else ""
    m = COUNTERS.findall(text)
    if not m:
        raise SystemExit(f"scaling: no counters line in {wd}/log.lammps ({rec.get('error')})")
    c = [float(x) for x in m[-1]]
    rec.update(
        tag=tag,
        ranks=nprocs,
        threads=max(threads, 1),
        us_per_particle_step=us_per_particle_step(rec),
        halo_values_per_step=c[0],
        halo_kB_per_step=c[1],
        halo_values_min_max=[c[2], c[3]],
        forward_comms_per_step=c[4],
        ghosts_per_rank=c[5],
        ghosts_min_max=[c[6], c[7]],
        reductions_per_step=c[8],
        projection_reductions_per_step=c[9],
        projection_bytes=int(c[10]),
        values_per_ghost=c[0] / c[5] if c[5] else None,
        comm_share=float(COMM.findall(text)[-1]) / 100.0 if COMM.findall(text) else None,
    )
    print(
        f"{tag:14s} {nprocs}x{max(threads, 1)}: {rec['atoms']} particles, {rec['us_per_particle_step']:.3g} us per "
        f"particle-step (wall), Comm {100 * (rec['comm_share'] or 0):.1f} %, ghosts per rank {c[5]:.0f}, halo "
        f"{c[1]:.3g} kB per step and rank in {c[4]:.3g} forward comms, {c[8]:.3g} reductions per step",
        flush=True,
    )
    return rec


def ghost_depth(runs: list[dict]) -> float:
    """The ghost depth d (in spacings) that fits the measured ghosts per rank of the weak-scaling
    blocks: for a sub-domain that is a slab/brick of the block, ghosts = measured; solve the
    one-parameter model for each multi-rank run and take the median."""
    ds = []
    for r in runs:
        if r["ranks"] < 2 or not r["ghosts_per_rank"]:
            continue
        n_side = round(r["atoms"] ** (1 / 3))
        # LAMMPS splits the cube into a px x py x pz grid: P = 2 -> 2x1x1, 4 -> 2x2x1; a sub-domain
        # is n_side/px x n_side/py x n_side/pz, with ghosts on its inner faces only
        grid = {2: (2, 1, 1), 4: (2, 2, 1)}.get(r["ranks"])
        if not grid:
            continue
        sub = [n_side / g for g in grid]
        inner = [g > 1 for g in grid]

        def ghosts(d, sub=sub, inner=inner):
            box = [s + (d if i else 0.0) for s, i in zip(sub, inner)]  # one inner face per split axis
            return math.prod(box) - math.prod(sub)

        lo, hi = 0.0, 20.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ghosts(mid) < r["ghosts_per_rank"] else (lo, mid)
        ds.append(0.5 * (lo + hi))
    return statistics.median(ds) if ds else 3.6


def model(rec: dict) -> dict:
    """Time per step of 10^8 particles on 64 and 512 nodes (one rank per core)."""
    one = next(r for r in rec["strong"] if r["ranks"] == 1 and r["threads"] == 1)
    two = next(r for r in rec["strong"] if r["ranks"] == 2 and r["threads"] == 1)
    c_vm = one["us_per_particle_step"] * 1e-6
    c = c_vm / NODE["core_speed_vs_this_vm"]
    d = ghost_depth(rec["weak"])
    w = statistics.median(r["values_per_ghost"] for r in rec["strong"] + rec["weak"] if r.get("values_per_ghost"))
    f = two["forward_comms_per_step"]
    r_red = two["reductions_per_step"]
    b_proj = two["projection_bytes"]
    out = {
        "inputs": {
            "c_per_particle_step_s_this_vm": c_vm,
            "c_per_particle_step_s_cluster_core": c,
            "ghost_depth_spacings": d,
            "values_per_ghost_pfsph": w,
            "values_per_ghost_lammps_x": 3,
            "forward_comms_per_step": f,
            "reductions_per_step": r_red,
            "projection_message_bytes": b_proj,
            **NODE,
        },
        "cases": [],
    }
    N = 1e8
    for nodes in (64, 512):
        P = nodes * NODE["cores"]
        n = N / P
        s = n ** (1 / 3)
        ghosts = (s + 2 * d) ** 3 - n
        halo_bytes = (w + 3) * 8 * ghosts
        # the off-node part: a node holds a 4 x 4 x 4 block of sub-domains; its faces are off-node
        node_side = 4 * s
        off_node_ghosts = (node_side + 2 * d) ** 3 - node_side**3
        off_node_bytes = (w + 3) * 8 * off_node_ghosts  # per node, through its one port
        t_compute = c * n
        t_halo_latency = f * 6 * NODE["alpha_s"]
        t_halo_bw = off_node_bytes / NODE["beta_node_Bps"]  # w counts the values of all f communications
        t_red = r_red * 2 * math.log2(P) * NODE["alpha_s"] + (b_proj * 2 * math.log2(P) / NODE["beta_node_Bps"])
        total = t_compute + t_halo_latency + t_halo_bw + t_red
        terms = {"compute": t_compute, "halo latency": t_halo_latency, "halo bandwidth": t_halo_bw, "reductions": t_red}
        out["cases"].append(
            {
                "nodes": nodes,
                "ranks": P,
                "particles_per_rank": n,
                "ghosts_per_rank": ghosts,
                "ghost_fraction": ghosts / n,
                "halo_bytes_per_rank": halo_bytes,
                "off_node_bytes_per_node": off_node_bytes,
                "t_step_s": total,
                "terms_s": terms,
                "limited_by": max(terms, key=terms.get),
                "parallel_efficiency": t_compute / total,
            }
        )
    # the sub-domain size below which communication costs as much as the compute
    lo, hi = 10.0, 1e7
    for _ in range(80):
        n = math.sqrt(lo * hi)
        s = n ** (1 / 3)
        node_side = 4 * s
        comm_t = (
            f * 6 * NODE["alpha_s"] + (w + 3) * 8 * ((node_side + 2 * d) ** 3 - node_side**3) / NODE["beta_node_Bps"]
        )
        lo, hi = (n, hi) if comm_t > c * n else (lo, n)
    out["break_even_particles_per_rank"] = math.sqrt(lo * hi)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plugin", help="pfsphplugin.so to pin (default: a copy of the installed one)")
    ap.add_argument("--steps", type=int, default=100, help="steps of the strong runs (the weak ones: half) [100]")
    ap.add_argument(
        "--out", type=Path, default=B.results / "scaling.json", help="the record [benchmarks/results/scaling.json]"
    )
    ap.add_argument("--model-only", action="store_true", help="no runs: the model from the runs in --out")
    a = ap.parse_args(argv)
    if a.model_only:
        if not a.out.exists():
            raise SystemExit(f"scaling: no record at {a.out}; run without --model-only first")
        rec = json.loads(a.out.read_text())
    else:
        rec = {"machine": B.machine()}
        rec["machine"]["pinned_plugin"] = B.pin_plugin(a.plugin)
        rec["strong"] = [
            run_case(f"strong_{p}x{t or 1}", "bending_pfsph.in", {"n": 13, "scheme": "verlet"}, p, t, a.steps)
            for p, t in ((1, 0), (2, 0), (4, 0), (1, 2), (2, 2))
        ]
        rec["weak"] = [
            run_case(f"weak_{p}", "million.in", {"n": n}, p, 0, max(a.steps // 2, 10))
            for p, n in ((1, 16), (2, 20), (4, 25))
        ]
        one = rec["strong"][0]
        for r in rec["strong"]:
            r["speedup_vs_1x1"] = one["loop_time"] / r["loop_time"] if r.get("loop_time") else None
    rec["model"] = model(rec)
    for cse in rec["model"]["cases"]:
        t = cse["terms_s"]
        print(
            f"model: 10^8 particles on {cse['nodes']} nodes ({cse['ranks']} ranks, {cse['particles_per_rank']:.0f} per "
            f"rank, ghosts {cse['ghost_fraction']:.2f} x the particles): {1e3 * cse['t_step_s']:.2f} ms per step = compute "
            f"{1e3 * t['compute']:.2f} + halo latency {1e3 * t['halo latency']:.3f} + halo bandwidth "
            f"{1e3 * t['halo bandwidth']:.3f} + reductions {1e3 * t['reductions']:.3f} ms; limited by "
            f"{cse['limited_by']}, efficiency {cse['parallel_efficiency']:.2f}"
        )
    print(
        f"model: communication equals the compute at {rec['model']['break_even_particles_per_rank']:.0f} particles "
        "per rank"
    )
    write_json(a.out, rec)
    print(f"scaling: wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
