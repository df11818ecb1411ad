"""Side checks behind the findings in RESULTS.md ("Issues"): what the default D2 costs and does,
the hratio 1.2 failure of the bending column, how the cost per particle-step grows with N, and
what the D2 does to the 2-rank speed-up (the load imbalance it causes: LAMMPS's Pair time per rank).

    .venv/bin/python benchmarks/checks.py [--plugin SO] [--tree DIR]

One run at a time.  Writes benchmarks/results/checks.json.
"""

from __future__ import annotations

import argparse
import glob
import statistics
import sys
from pathlib import Path

from pfsph.benchlib import Bench, us_per_particle_step, write_json
from pfsph.cases import cube_errors_from_dumps, generic_phase_errors

B = Bench.of(__file__)
DECKS, RESULTS, WORK = B.decks, B.results, B.work
run_lmp = B.run_lmp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plugin")
    ap.add_argument("--tree", help="source tree whose examples/ to run (default: this repository)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    from tqdm import tqdm

    mach = B.machine()
    mach["pinned_plugin"] = B.pin_plugin(a.plugin)
    ex = Path(a.tree) / "examples" if a.tree else B.examples
    out: dict = {"machine": mach}

    def cost(rec):
        return {
            "loop_time": rec.get("loop_time"),
            "cpu_use": rec.get("cpu_use"),
            "steps": rec.get("steps"),
            "us_per_particle_step": us_per_particle_step(rec),
            "pfsph": rec.get("pfsph"),
            "error": rec.get("error"),
            "command": rec.get("command"),
        }

    plan = [("k2cost", k2, rep) for rep in range(a.repeats) for k2 in ("default", "0")]
    plan += [("k2cube", (n, k2), 0) for n in (9, 17) for k2 in ("default", "0.5", "0")]
    plan += [("h12", v, 0) for v in ({}, {"kappa2": 0}, {"kappa2": 0, "kappa4": 0.25}, {"kappa2": 0, "kappa4": 0.0625})]
    plan += [("scale", (m, n), 0) for n in (9, 13, 17) for m in ("pF-JST", "machdyn")]
    plan += [
        ("imbalance", (np_, k2), rep)
        for rep in range(a.repeats)
        for k2 in ("default", "0", "0 angmom no")
        for np_ in (1, 2)
    ]
    res: dict = {"k2cost": [], "k2cube": [], "h12": [], "scale": [], "imbalance": []}
    for kind, x, rep in tqdm(plan, desc="checks", unit="run"):
        if kind == "k2cost":
            r = run_lmp(
                DECKS / "bending_pfsph.in", {"n": 9, "nsteps": 300, "kappa2": x}, WORK / f"chk_k2cost_{x}_{rep}"
            )
            res[kind].append(dict(cost(r), kappa2=x, rep=rep))
        elif kind == "k2cube":
            n, k2 = x
            wd = WORK / f"chk_k2cube_{n}_{k2}"
            r = run_lmp(ex / "cube_lowdisp" / "in.cube_lowdisp", {"N": n, "kappa2": k2, "out": "c"}, wd)
            files = sorted(glob.glob(str(wd / "c.*.dump")))
            errs = generic_phase_errors(cube_errors_from_dumps(files, n)) if files else {}
            for f in files:
                Path(f).unlink()
            res[kind].append(dict(cost(r), n=n, kappa2=k2, **errs))
        elif kind == "imbalance":
            np_, k2 = x
            var = {"n": 9, "nsteps": 300, "kappa2": k2.split()[0]}
            if "angmom" in k2:
                var["extra"] = "angmom no"  # the projection off: its reductions' share
            wd = WORK / f"chk_imbalance_{np_}_{k2.replace(' ', '_')}_{rep}"
            r = run_lmp(DECKS / "bending_pfsph.in", var, wd, nprocs=np_)
            pair = None
            log = wd / "log.lammps"
            if log.exists():
                for ln in log.read_text(errors="replace").splitlines():
                    if ln.startswith("Pair "):
                        pair = [float(v) for v in ln.split("|")[1:4]]  # min, avg, max seconds
            res[kind].append(dict(cost(r), ranks=np_, kappa2=k2, rep=rep, pair_min_avg_max=pair))
        elif kind == "h12":
            var = {"n": 9, "nsteps": 200, "hratio": 1.2}
            var.update(x)
            r = run_lmp(DECKS / "bending_pfsph.in", var, WORK / f"chk_h12_{len(res['h12'])}")
            res[kind].append(dict(cost(r), vars=var))
        else:
            m, n = x
            deck = DECKS / ("bending_pfsph.in" if m == "pF-JST" else "bending_machdyn.in")
            r = run_lmp(deck, {"n": n, "nsteps": {9: 300, 13: 150, 17: 100}[n]}, WORK / f"chk_scale_{m}_{n}")
            res[kind].append(dict(cost(r), method=m, n=n, atoms=r.get("atoms"), memory_mb=r.get("memory_mb")))
    out.update(res)
    d = [r["us_per_particle_step"] for r in res["k2cost"] if r["kappa2"] == "default"]
    z = [r["us_per_particle_step"] for r in res["k2cost"] if r["kappa2"] == "0"]
    out["k2cost_summary"] = {
        "default_median_us": statistics.median(d),
        "kappa2_0_median_us": statistics.median(z),
        "ratio": statistics.median(d) / statistics.median(z),
    }
    imb = {}
    for k2 in ("default", "0", "0 angmom no"):
        t1 = [r["loop_time"] for r in res["imbalance"] if r["kappa2"] == k2 and r["ranks"] == 1 and r["loop_time"]]
        t2 = [r for r in res["imbalance"] if r["kappa2"] == k2 and r["ranks"] == 2 and r["loop_time"]]
        if t1 and t2:
            imb[k2] = {
                "speedup_median": statistics.median(t1) / statistics.median([r["loop_time"] for r in t2]),
                "pair_max_over_avg_median": statistics.median(
                    [r["pair_min_avg_max"][2] / r["pair_min_avg_max"][1] for r in t2 if r["pair_min_avg_max"]]
                ),
            }
    out["imbalance_summary"] = imb
    write_json(RESULTS / "checks.json", out)
    print("D2 cost:", out["k2cost_summary"])
    print("2-rank speed-up and Pair max/avg by kappa2:", imb)
    for r in res["k2cube"]:
        print("cube", r["n"], "kappa2", r["kappa2"], {k: f"{r[k]:.3g}" for k in r if k.startswith("e_")})
    for r in res["h12"]:
        print("hratio 1.2", r["vars"], r["steps"], (r["error"] or "")[:140])
    for r in res["scale"]:
        print("scale", r["method"], r["atoms"], f"{r['us_per_particle_step']:.2f} us", r["cpu_use"], r["memory_mb"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
