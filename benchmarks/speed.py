"""Cost per particle-step, 2-rank speed-up and memory per particle on the bending column,
pF-JST against machdyn in the same script (benchmarks/RESULTS.md, "Speed").

    .venv/bin/python benchmarks/speed.py [--repeats 5] [--steps9 300] [--steps17 100] [--plugin SO]
                                         [--no-hratio] [--no-ranks] [--only-rec]

Runs one simulation at a time (the machine has 2 cores; a 2-rank run takes both), alternating
the two methods inside every repeat so that both see the same background load.  Cost =
Loop time / (steps x particles): for pF-JST one step is a full TVD-RK2 step (two force
evaluations), for machdyn one velocity-Verlet step (one evaluation).  Both run at
dt c_p / dx = 0.39 with the same neighbours (support 2.6 dx).  Reported: the minimum over the
repeats (the least disturbed run) and the median; ratios pF-JST / machdyn per repeat, then the
median.  Memory: "Per MPI rank memory allocation" x ranks / particles (and, in the JSON, the slope
between 3969 and 28033 particles -- distorted by LAMMPS growing nmax in steps of 16384 atoms).
Also: pair_style pfsph/omp on 1 rank x 2 threads (-sf omp -pk omp 2); pF-JST memory and cost at hratio 1.2 / 1.3 / 1.5, and the final tip displacement and energy
on 1-4 ranks (trajectories identical to round-off across rank counts).
Also machdyn-rec, MACHDYN at its own recommended settings (LAMMPS's examples/smd: support 2.01 dx,
fix smd/adjust_dt 0.1, i.e. ~0.2 dx/c_p instead of 0.39), 1 rank, alternating with the same pF-JST
runs, and pF-JST with leapfrog (-var scheme verlet, the integrator's default scheme, at its default
cfl): the cost per particle-step and, since the steps differ, the time to solution = Loop time per
simulated second (elapsed time from the final thermo row: Time, or v_t = f_dtfix for smd/adjust_dt),
as ratios pF-JST / machdyn-rec per repeat, median ("machdyn_rec" in bending_speed.json).
--only-rec runs only those and machdyn at equal support (pF-JST, machdyn, machdyn-rec, pF-JST
leapfrog; 1 rank) and puts the summary into the existing bending_speed.json, the rest unchanged.
Writes benchmarks/results/bending_speed.json, bending_<method>.json, speed_bending.csv, speed_bending.png.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys

from pfsph.benchlib import Bench, us_per_particle_step, write_json
from pfsph.io import last_thermo

B = Bench.of(__file__)
RESULTS = B.results
DECK = {
    "pF-JST": B.decks / "bending_pfsph.in",
    "machdyn": B.decks / "bending_machdyn.in",
    "machdyn-rec": B.decks / "bending_machdyn.in",
    "pF-JST-verlet": B.decks / "bending_pfsph.in",
}
#: the -var settings of the methods that share a deck: MACHDYN's recommended support and adaptive
#: step (LAMMPS's examples/smd), pfsph's leapfrog (the integrator's default scheme and its cfl)
METHOD_VARS = {"machdyn-rec": {"support": 2.01, "adjust": 0.1}, "pF-JST-verlet": {"scheme": "verlet"}}
REC = ("machdyn-rec", "pF-JST-verlet")
PARTICLES = {9: 3969, 17: 28033}
MB = 1024.0 * 1024.0


def one(method: str, n: int, nprocs: int, steps: int, tag: str, extra: dict | None = None, threads: int = 0) -> dict:
    var = {"n": n, "nsteps": steps}
    var.update(METHOD_VARS.get(method, {}))
    var.update(extra or {})
    wd = B.work / f"speed_{method}_{n}_{nprocs}x{max(threads, 1)}_{tag}"
    rec = B.run_lmp(DECK[method], var, wd, nprocs=nprocs, threads=threads)
    rec.update(method=method, n=n, ranks=nprocs, tag=tag, us_per_particle_step=us_per_particle_step(rec))
    if rec.get("loop_cpu") and rec.get("steps"):
        # the loop's CPU seconds per rank: what the cost would be with the cores to itself
        # (it leaves out time a rank waits for the other, so it flatters the 2-rank runs)
        rec["us_cpu_per_particle_step"] = 1e6 * rec["loop_cpu"] / (rec["steps"] * rec["atoms"])
    if rec.get("memory_mb"):
        rec["bytes_per_particle"] = rec["memory_mb"][1] * MB * nprocs / PARTICLES[n]
    rec["final"] = last_thermo(wd / "log.lammps") if (wd / "log.lammps").exists() else {}
    # simulated time (smd/adjust_dt leaves LAMMPS's 'time' wrong: the decks print v_t = f_dtfix)
    t_sim = rec["final"].get("v_t", rec["final"].get("Time"))
    if t_sim and rec.get("loop_time") and rec.get("steps", 0) > 1:
        rec["t_sim"] = t_sim
        # smd/adjust_dt makes the first step 1e-16 s: a long run's cost per simulated second is that
        # of the other steps, so the simulated time is counted as steps x their mean dt
        t_run = t_sim * rec["steps"] / (rec["steps"] - 1) if "v_t" in rec["final"] else t_sim
        rec["loop_per_simulated_s"] = rec["loop_time"] / t_run
    return rec


def rec_summary(runs: list[dict]) -> dict:
    """pF-JST against machdyn-rec (and pF-JST leapfrog against both), 1 rank, paired by repeat:
    cost per particle-step and time to solution (Loop time per simulated second)."""
    out = {}
    for n in (9, 17):
        by = {
            m: {
                x["tag"]: x
                for x in runs
                if x["kind"] == "main"
                and x["method"] == m
                and x["n"] == n
                and x["ranks"] == 1
                and x.get("loop_per_simulated_s")
                and not x.get("error")
            }
            for m in ("pF-JST", "machdyn", "machdyn-rec", "pF-JST-verlet")
        }
        row = {}
        for m, rs in by.items():
            if rs:
                row[m] = {
                    "us_median": statistics.median(x["us_per_particle_step"] for x in rs.values()),
                    "us_min": min(x["us_per_particle_step"] for x in rs.values()),
                    "loop_per_simulated_s_median": statistics.median(x["loop_per_simulated_s"] for x in rs.values()),
                    "mean_dt": statistics.median(
                        x["loop_time"] / x["loop_per_simulated_s"] / x["steps"] for x in rs.values()
                    ),
                    # c_p of the decks' E = 17 MPa, nu = 0.45, rho = 1100; dx = 1/(n-1)
                    "mean_dt_cp_dx": statistics.median(
                        x["loop_time"] / x["loop_per_simulated_s"] / x["steps"] for x in rs.values()
                    )
                    * (17e6 * 0.55 / (1.45 * 0.1) / 1100) ** 0.5
                    * (n - 1),
                    "steps": next(iter(rs.values()))["steps"],
                    "repeats": len(rs),
                }
        pairs = (
            ("pF-JST", "machdyn-rec"),
            ("pF-JST", "machdyn"),
            ("pF-JST-verlet", "machdyn-rec"),
            ("pF-JST-verlet", "pF-JST"),
        )
        for a_, b_ in pairs:
            tags = sorted(set(by[a_]) & set(by[b_]))
            if tags:
                row[f"{a_}/{b_}"] = {
                    "per_step_ratio_median": statistics.median(
                        by[a_][t]["us_per_particle_step"] / by[b_][t]["us_per_particle_step"] for t in tags
                    ),
                    "time_to_solution_ratio_median": statistics.median(
                        by[a_][t]["loop_per_simulated_s"] / by[b_][t]["loop_per_simulated_s"] for t in tags
                    ),
                    "pairs": len(tags),
                }
        out[PARTICLES[n]] = row
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps9", type=int, default=300)
    ap.add_argument("--steps17", type=int, default=100)
    ap.add_argument("--no-hratio", action="store_true")
    ap.add_argument("--plugin", help="pfsphplugin.so to use (default: a copy of the installed one)")
    ap.add_argument("--no-ranks", action="store_true", help="skip the 1-4 rank trajectory check")
    ap.add_argument(
        "--only-rec",
        action="store_true",
        help="only pF-JST, machdyn, machdyn-rec and pF-JST leapfrog on 1 rank; the summary goes into the existing "
        "bending_speed.json (key machdyn_rec), the rest of it unchanged",
    )
    a = ap.parse_args(argv)
    from tqdm import tqdm

    mach = B.machine()
    mach["pinned_plugin"] = B.pin_plugin(a.plugin)
    steps = {9: a.steps9, 17: a.steps17}
    plan = [
        ("main", m, n, r, rep)
        for rep in range(a.repeats)
        for n in (9, 17)
        for r in (1, 2)
        for m in ("pF-JST", "machdyn")
    ]
    # pair_style pfsph/omp, 1 rank x 2 threads, inside the same repeats (after the 1-rank runs)
    plan_omp = [("omp", "pF-JST", n, 1, rep) for rep in range(a.repeats) for n in (9, 17)]
    # MACHDYN at its recommended settings and pfsph's leapfrog, 1 rank, in the same repeats
    plan_rec = [("main", m, n, 1, rep) for rep in range(a.repeats) for n in (9, 17) for m in REC]
    if a.only_rec:
        plan = [p for p in plan if p[3] == 1]  # pF-JST and machdyn (equal support), 1 rank
        plan_omp = []
        a.no_hratio = a.no_ranks = True
    merged = []
    for rep in range(a.repeats):
        merged += [p for p in plan if p[4] == rep] + [p for p in plan_rec if p[4] == rep]
        merged += [p for p in plan_omp if p[4] == rep]
    plan = merged
    if not a.no_hratio:
        plan += [("hratio", "pF-JST", n, 1, h) for h in (1.2, 1.3, 1.5) for n in (9, 17)]
    if not a.no_ranks:
        plan += [("ranks", "pF-JST", 9, r, 0) for r in (1, 2, 3, 4)]
    runs = []
    for kind, m, n, r, x in tqdm(plan, desc="bending speed", unit="run"):
        if kind == "main":
            rec = one(m, n, r, steps[n], f"rep{x}")
        elif kind == "omp":
            rec = one(m, n, r, steps[n], f"rep{x}", threads=2)
        elif kind == "hratio":
            rec = one(m, n, r, max(50, steps[n] // 2), f"h{x}", {"hratio": x})
            rec["hratio"] = x
        else:
            rec = one(m, n, r, 200, "ranks")
        rec["kind"] = kind
        runs.append(rec)
    mach["installed_plugin_md5_at_end"] = B.machine()["plugin_md5"]
    rec_sum = rec_summary(runs)
    print("machdyn-rec", rec_sum)
    if a.only_rec:
        return write_rec(rec_sum, runs, mach, argv)

    # ---- summary
    table = []
    for n in (9, 17):
        for r in (1, 2):
            row = {"particles": PARTICLES[n], "ranks": r}
            per = {}
            for m in ("pF-JST", "machdyn"):
                rs = [
                    x
                    for x in runs
                    if x["kind"] == "main"
                    and x["method"] == m
                    and x["n"] == n
                    and x["ranks"] == r
                    and x.get("loop_time")
                ]
                c = [x["us_per_particle_step"] for x in rs]
                cc = [x["us_cpu_per_particle_step"] for x in rs if x.get("us_cpu_per_particle_step")]
                per[m] = rs
                row[f"{m}_us_min"] = min(c) if c else None
                row[f"{m}_us_median"] = statistics.median(c) if c else None
                row[f"{m}_us_cpu_median"] = statistics.median(cc) if cc else None
                row[f"{m}_cpu_use_median"] = (
                    statistics.median([x["cpu_use"] for x in rs if x.get("cpu_use")]) if rs else None
                )
                row[f"{m}_steps"] = rs[0]["steps"] if rs else None
                row[f"{m}_bytes_per_particle"] = rs[0].get("bytes_per_particle") if rs else None
            pairs = [
                p["us_per_particle_step"] / q["us_per_particle_step"] for p, q in zip(per["pF-JST"], per["machdyn"])
            ]
            row["ratio_median"] = statistics.median(pairs) if pairs else None
            pc = [
                p["us_cpu_per_particle_step"] / q["us_cpu_per_particle_step"]
                for p, q in zip(per["pF-JST"], per["machdyn"])
                if p.get("us_cpu_per_particle_step") and q.get("us_cpu_per_particle_step")
            ]
            row["ratio_cpu_median"] = statistics.median(pc) if pc else None
            row["ratio_of_min"] = (
                row["pF-JST_us_min"] / row["machdyn_us_min"] if row["pF-JST_us_min"] and row["machdyn_us_min"] else None
            )
            table.append(row)
    speedup = {}
    for m in ("pF-JST", "machdyn"):
        for n in (9, 17):
            t1 = next((t for t in table if t["particles"] == PARTICLES[n] and t["ranks"] == 1), {})
            t2 = next((t for t in table if t["particles"] == PARTICLES[n] and t["ranks"] == 2), {})
            if t1.get(f"{m}_us_min") and t2.get(f"{m}_us_min"):
                speedup[f"{m}_{PARTICLES[n]}"] = {
                    "from_min": t1[f"{m}_us_min"] / t2[f"{m}_us_min"],
                    "from_median": t1[f"{m}_us_median"] / t2[f"{m}_us_median"],
                    "from_cpu_median": t1[f"{m}_us_cpu_median"] / t2[f"{m}_us_cpu_median"]
                    if t2.get(f"{m}_us_cpu_median")
                    else None,
                }
    # pair_style pfsph/omp, 1 rank x 2 threads, against pfsph on 1 rank (same repeats)
    omp = {}
    for n in (9, 17):
        t1 = [
            x
            for x in runs
            if x["kind"] == "main"
            and x["method"] == "pF-JST"
            and x["n"] == n
            and x["ranks"] == 1
            and x.get("loop_time")
        ]
        t2 = [x for x in runs if x["kind"] == "omp" and x["n"] == n and x.get("loop_time")]
        md = [
            x
            for x in runs
            if x["kind"] == "main"
            and x["method"] == "machdyn"
            and x["n"] == n
            and x["ranks"] == 1
            and x.get("loop_time")
        ]
        if t1 and t2:
            c2 = [x["us_per_particle_step"] for x in t2]
            omp[PARTICLES[n]] = {
                "us_min": min(c2),
                "us_median": statistics.median(c2),
                "speedup_median": statistics.median(
                    [p["us_per_particle_step"] / q["us_per_particle_step"] for p, q in zip(t1, t2)]
                ),
                "ratio_to_machdyn_1rank_median": statistics.median(
                    [q["us_per_particle_step"] / r["us_per_particle_step"] for q, r in zip(t2, md)]
                )
                if md
                else None,
            }
    marginal = {}
    for m in ("pF-JST", "machdyn"):
        a9 = next(
            (
                x
                for x in runs
                if x["kind"] == "main" and x["method"] == m and x["n"] == 9 and x["ranks"] == 1 and x.get("memory_mb")
            ),
            None,
        )
        a17 = next(
            (
                x
                for x in runs
                if x["kind"] == "main" and x["method"] == m and x["n"] == 17 and x["ranks"] == 1 and x.get("memory_mb")
            ),
            None,
        )
        if a9 and a17:
            marginal[m] = (a17["memory_mb"][1] - a9["memory_mb"][1]) * MB / (PARTICLES[17] - PARTICLES[9])
    hr = []
    for h in (1.2, 1.3, 1.5):
        rs = {x["n"]: x for x in runs if x["kind"] == "hratio" and x.get("hratio") == h}
        if 9 in rs and 17 in rs and rs[9].get("memory_mb") and rs[17].get("memory_mb"):
            hr.append(
                {
                    "hratio": h,
                    "bytes_per_particle_3969": rs[9]["bytes_per_particle"],
                    "bytes_per_particle_28033": rs[17]["bytes_per_particle"],
                    "marginal_bytes_per_particle": (rs[17]["memory_mb"][1] - rs[9]["memory_mb"][1])
                    * MB
                    / (PARTICLES[17] - PARTICLES[9]),
                    "us_per_particle_step_3969": rs[9]["us_per_particle_step"],
                    "us_per_particle_step_28033": rs[17]["us_per_particle_step"],
                    "dt_cp_dx": rs[9].get("pfsph", {}).get("dt_cp_dx"),
                }
            )
    ranks = [
        {"ranks": x["ranks"], "loop_time": x.get("loop_time"), "final": x.get("final")}
        for x in runs
        if x["kind"] == "ranks"
    ]
    ident = None
    if ranks and all(x["final"] for x in ranks):
        ref = ranks[0]["final"]
        ident = {
            k: max(abs(x["final"][k] - ref[k]) / max(abs(ref[k]), 1e-300) for x in ranks)
            for k in ref
            if k not in ("Step", "Time")
        }
    r3969 = next((t for t in table if t["particles"] == 3969 and t["ranks"] == 1), {})
    r28033 = next((t for t in table if t["particles"] == 28033 and t["ranks"] == 1), {})
    targets = {
        "cost_ratio_le_1": {
            "value": r3969.get("ratio_median"),
            "met": (r3969.get("ratio_median") or 9) <= 1.0,
            "target": "pF-JST full RK2 step no slower than machdyn's step (ratio <= 1.0), 3969, 1 rank",
        },
        "cost_ratio_le_1_28033": {
            "value": r28033.get("ratio_median"),
            "met": (r28033.get("ratio_median") or 9) <= 1.0,
            "target": "the same at 28033 particles, 1 rank",
        },
        "cost_ratio_le_0.5": {
            "value": r3969.get("ratio_median"),
            "met": (r3969.get("ratio_median") or 9) <= 0.5,
            "target": "ambition ratio <= 0.5",
        },
        "speedup_2rank_ge_1.8": {
            "value": speedup.get("pF-JST_3969", {}).get("from_median"),
            "met": (speedup.get("pF-JST_3969", {}).get("from_median") or 0) >= 1.8,
            "target": "2-rank speed-up >= 1.8 on the bending column (3969)",
        },
        "ranks_identical": {
            "value": ident,
            "met": None if ident is None else max(ident.values()) < 1e-10,
            "target": "trajectories identical to round-off across 1-4 ranks (relative difference "
            "of the final tip displacement and energies < 1e-10)",
        },
    }
    out = {
        "case": "bending",
        "machine": mach,
        "lammps_version": mach.get("lammps_version"),
        "table": table,
        "speedup_2rank": speedup,
        "omp_2threads": omp,
        "marginal_bytes_per_particle": marginal,
        "hratio": hr,
        "ranks": ranks,
        "ranks_max_relative_difference": ident,
        "targets": targets,
        "machdyn_rec": rec_sum,
        "runs": runs,
        "reproduce": ".venv/bin/python benchmarks/speed.py " + " ".join(argv or sys.argv[1:]),
    }
    write_json(RESULTS / "bending_speed.json", out)
    write_json(RESULTS / "bending_machdyn-rec.json", rec_record(rec_sum, runs, mach))
    for m in ("pF-JST", "machdyn"):
        write_json(
            RESULTS / f"bending_{m}.json",
            {
                "case": "bending",
                "method": m,
                "machine": mach,
                "lammps_version": mach.get("lammps_version"),
                "table": [
                    {k: v for k, v in t.items() if k.startswith(m) or k in ("particles", "ranks")} for t in table
                ],
                "speedup_2rank": {k: v for k, v in speedup.items() if k.startswith(m)},
                "marginal_bytes_per_particle": marginal.get(m),
                "runs": [x for x in runs if x["method"] == m],
                "targets": targets if m == "pF-JST" else {},
            },
        )
    with open(RESULTS / "speed_bending.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "method",
                "particles",
                "ranks",
                "tag",
                "steps",
                "loop_time",
                "us_per_particle_step",
                "memory_mb_avg",
                "bytes_per_particle",
                "hratio",
            ]
        )
        for x in runs:
            w.writerow(
                [
                    x["method"],
                    PARTICLES[x["n"]],
                    x["ranks"],
                    x["tag"],
                    x.get("steps"),
                    x.get("loop_time"),
                    f"{x['us_per_particle_step']:.4g}",
                    (x.get("memory_mb") or [None, None])[1],
                    f"{x.get('bytes_per_particle', float('nan')):.0f}",
                    x.get("hratio", 1.3),
                ]
            )
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.2))
        labels = [f"{t['particles']}\n{t['ranks']} rank{'s' if t['ranks'] > 1 else ''}" for t in table]
        xs = range(len(table))
        ax.bar([i - 0.27 for i in xs], [t["pF-JST_us_min"] or 0 for t in table], 0.27, label="pF-JST (RK2 step)")
        ax.bar([i for i in xs], [t["machdyn_us_min"] or 0 for t in table], 0.27, label="machdyn (VV step)")
        ax.bar(
            [i + 0.27 for i in xs],
            [omp.get(t["particles"], {}).get("us_min", 0) if t["ranks"] == 1 else 0 for t in table],
            0.27,
            label="pF-JST, pfsph/omp 2 threads",
        )
        ax.set_xticks(list(xs), labels)
        ax.set_ylabel("µs per particle-step (min over repeats)")
        ax.set_title("bending column: cost per particle-step")
        ax.legend()
        fig.tight_layout()
        fig.savefig(RESULTS / "speed_bending.png", dpi=120)
        plt.close(fig)
    except Exception as e:  # noqa: BLE001
        print("plot failed:", e)
    for t in table:
        print(t)
    print("speed-up", speedup)
    print("omp 2 threads", omp)
    print("marginal bytes/particle", marginal)
    print("hratio", hr)
    print("ranks identical", ident)
    print("targets", {k: (v["value"], v["met"]) for k, v in targets.items()})
    return 0


def rec_record(rec_sum: dict, runs: list[dict], mach: dict) -> dict:
    return {
        "case": "bending",
        "method": "machdyn-rec",
        "settings": METHOD_VARS,
        "machine": mach,
        "lammps_version": mach.get("lammps_version"),
        "summary": rec_sum,
        "runs": [x for x in runs if x["method"] in REC],
    }


def write_rec(rec_sum: dict, runs: list[dict], mach: dict, argv) -> int:
    """--only-rec: the summary into the existing bending_speed.json (its other records unchanged)
    with the pF-JST runs it was paired with, and bending_machdyn-rec.json."""
    import json

    f = RESULTS / "bending_speed.json"
    d = json.loads(f.read_text()) if f.exists() else {"case": "bending"}
    d["machdyn_rec"] = rec_sum
    d["machdyn_rec_run"] = {
        "machine": mach,
        "reproduce": ".venv/bin/python benchmarks/speed.py " + " ".join(argv or sys.argv[1:]),
        "paired_runs": [x for x in runs if x["method"] in ("pF-JST", "machdyn")],
    }
    write_json(f, d)
    write_json(RESULTS / "bending_machdyn-rec.json", rec_record(rec_sum, runs, mach))
    return 0


if __name__ == "__main__":
    sys.exit(main())
