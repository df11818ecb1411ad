"""Write benchmarks/RESULTS.md from the JSON records in benchmarks/results/.

.venv/bin/python benchmarks/report.py
"""

from __future__ import annotations

import json
import math
import sys

from pfsph.benchlib import Bench

B = Bench.of(__file__)
BENCH, RESULTS = B.bench, B.results

METHODS = ("pF-JST", "disp", "machdyn", "machdyn-rec")


def load(name: str):
    p = RESULTS / name
    return json.loads(p.read_text()) if p.exists() else None


def f(x, spec=".3g", pct=False):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{100 * x:{spec}} %" if pct else f"{x:{spec}}"


def met(x):
    return "–" if x is None else ("**met**" if x else "**not met**")


def sweep_records(case: str) -> dict:
    """{method: record} of the sweep records of a case that exist."""
    recs = {m: load(f"{case}_{m}.json") for m in METHODS}
    return {m: r for m, r in recs.items() if r}


#: the header of the first cells of a sweep table (run_cells) and the rule under an 11-column header
RUN_HEADER = "| method | N | particles | steps | Loop time (s) | CPU use | µs/particle-step | "
RUN_RULE = "|---|---|---|---|---|---|---|---|---|---|---|"


def run_cells(m: str, r: dict) -> str:
    """The first cells of a sweep table row: method, N, particles, steps, Loop time, CPU use, cost."""
    return (
        f"| {m} | {r['n']} | {r.get('atoms', '–')} | {r.get('steps', '–')} | {f(r.get('loop_time'))} | "
        f"{f(r.get('cpu_use'), '.0f', True)} | {f(r.get('us_per_particle_step'))} | "
    )


def sweep_table(out: list[str], recs: dict, header: str, cells) -> None:
    """A table of every run of a sweep: the common first cells, then header / cells(run)."""
    out += [RUN_HEADER + header, RUN_RULE]
    for m, d in recs.items():
        for r in d["runs"]:
            out.append(run_cells(m, r) + cells(r) + (f" ERROR: {r['error']}" if r.get("error") else ""))


def rod_section(out: list[str]) -> dict:
    recs = sweep_records("rod1d")
    if not recs:
        return {}
    out += [
        "## rod1d: resolution sweep",
        "",
        "Tip-u RMS error as a fraction of the 1 mm amplitude (4 periods = 3.2 ms; also over 2 periods), "
        "velocity overshoot above v0, period error from the upward zero crossings of u "
        "(`pfsph.cases.rod_errors`). Wall = LAMMPS Loop time; CPU = Loop time × the log's CPU use "
        "(the loop's CPU seconds, less sensitive to background load).",
        "",
    ]
    sweep_table(
        out,
        recs,
        "RMS 4T | overshoot | period error | RMS 2T |",
        lambda r: (
            f"{f(r.get('rms_4T'), '.3f', True)} | {f(r.get('overshoot_4T'), '.1f', True)} | "
            f"{f(r.get('period_error_4T'), '+.3f', True)} | {f(r.get('rms_2T'), '.3f', True)} |"
        ),
    )
    out.append("")
    out += ["Observed orders of the 4-period tip-u RMS (consecutive resolutions):", ""]
    for m, d in recs.items():
        o = d["evaluation"].get("order_rms_4T", [])
        out.append(f"* {m}: " + ", ".join(f"{x['from']}→{x['to']}: {x['order']:.2f}" for x in o))
    out.append("")
    return recs


def host_note(case: str, recs: dict, other: str, key: str | None) -> str:
    """A comparison of records made on different hosts (lscpu model names differ): say so and, for
    machdyn-rec, add the ratio with its Loop times divided by MACHDYN's measured slow-down on its host
    (results/machdyn_rec_host_check.json)."""
    pf, ot = recs["pF-JST"]["machine"], recs[other]["machine"]
    if pf.get("cpu_model") == ot.get("cpu_model"):
        return ""
    out = (
        f"; **different hosts**: pF-JST {str(pf.get('date', ''))[:10]} on '{pf.get('cpu_model')}', {other} "
        f"{str(ot.get('date', ''))[:10]} on '{ot.get('cpu_model')}'"
    )
    chk = load("machdyn_rec_host_check.json")
    if other == "machdyn-rec" and chk and case in chk.get("cases", {}):
        from sweeps import time_ratio

        fac = chk["cases"][case]["host_factor_geomean"]
        runs = [dict(r, loop_time=r["loop_time"] / fac) for r in recs[other]["runs"] if r.get("loop_time")]
        tr = time_ratio(recs["pF-JST"]["runs"], runs, key)
        out += (
            f"; host-corrected (its Loop times ÷ {fac:.2f}, machdyn's slow-down on that host, "
            f"`results/machdyn_rec_host_check.json`): {ratio_line(tr)}"
        )
    return out


def ratio_line(tr: dict) -> str:
    if not tr:
        return "–"
    if "levels" in tr and tr["levels"]:
        return f"{tr['min']:.2g} … {tr['max']:.2g} (median {tr['median']:.2g}, {len(tr['levels'])} error levels)"
    if "bound" in tr:
        return f"< {tr['bound']:.2g} ({tr['note']})"
    return tr.get("note", "–")


def cube_section(out: list[str]) -> dict:
    recs = sweep_records("cube")
    if not recs:
        return {}
    out += [
        "## cube-lowdisp: resolution sweep",
        "",
        "Relative L2 errors of velocity and stress at the generic phases T/8 and 3T/8 "
        "(`pfsph.cases.cube_errors_from_dumps`; machdyn: the same norms on the octant, Cauchy stress, "
        "see the set-up notes). N = particles per edge of the octant.",
        "",
    ]
    sweep_table(
        out,
        recs,
        "e_v T/8 | e_v 3T/8 | e_P T/8 | e_P 3T/8 |",
        lambda r: (
            f"{f(r.get('e_v_T8'), '.3e')} | {f(r.get('e_v_3T8'), '.3e')} | "
            f"{f(r.get('e_P_T8'), '.3e')} | {f(r.get('e_P_3T8'), '.3e')} |"
        ),
    )
    out += [
        "",
        "Observed orders (dx = 1/(N−1)):",
        "",
        "| method | quantity | 5→9 | 9→17 | 17→33 |",
        "|---|---|---|---|---|",
    ]
    for m, d in recs.items():
        for q in ("e_v_T8", "e_v_3T8", "e_P_T8", "e_P_3T8"):
            o = {(x["from"], x["to"]): x["order"] for x in d["evaluation"].get(f"order_{q}", [])}
            out.append(
                f"| {m} | {q.replace('_T8', ' T/8').replace('_3T8', ' 3T/8')} | "
                + " | ".join(f(o.get(k), ".2f") for k in ((5, 9), (9, 17), (17, 33)))
                + " |"
            )
    out.append("")
    return recs


def rec_table(out: list[str], rec: dict | None, mach: dict | None = None) -> None:
    """machdyn-rec (MACHDYN at support 2.01 dx with fix smd/adjust_dt 0.1) against pF-JST, 1 rank:
    cost per particle-step and time to solution (Loop time per simulated second)."""
    if not rec:
        return
    out += [
        "",
        "MACHDYN at its own recommended settings (**machdyn-rec**: support 2.01 Δx and `fix smd/adjust_dt 0.1`, "
        "as in LAMMPS's examples/smd; `-var support 2.01 -var adjust 0.1`), 1 rank, alternating in every repeat "
        "with pF-JST (the deck's rk2, cfl 0.3), machdyn at equal support and pF-JST with leapfrog "
        "(`-var scheme verlet`, the integrator's default scheme and cfl). The steps differ, so besides the "
        "cost per particle-step the **time to solution** is compared: Loop time per simulated second "
        "(elapsed time from the final thermo row). Ratios: medians of the per-repeat ratios."
        + (f" Measured on {str(mach.get('date', ''))[:10]} on '{mach.get('cpu_model')}'." if mach else ""),
        "",
        "| particles | method | µs/particle-step (median / min) | mean dt·c_p/Δx | Loop s per simulated s |",
        "|---|---|---|---|---|",
    ]
    for n, row in sorted(rec.items(), key=lambda kv: int(kv[0])):
        for m in ("pF-JST", "pF-JST-verlet", "machdyn", "machdyn-rec"):
            r = row.get(m)
            if r:
                out.append(
                    f"| {n} | {m} | {f(r['us_median'])} / {f(r['us_min'])} | {f(r.get('mean_dt_cp_dx'), '.3f')} | "
                    f"{f(r['loop_per_simulated_s_median'])} |"
                )
    out += [
        "",
        "| particles | ratio | per particle-step | time to solution |",
        "|---|---|---|---|",
    ]
    for n, row in sorted(rec.items(), key=lambda kv: int(kv[0])):
        for k in ("pF-JST/machdyn-rec", "pF-JST/machdyn", "pF-JST-verlet/machdyn-rec", "pF-JST-verlet/pF-JST"):
            r = row.get(k)
            if r:
                out.append(
                    f"| {n} | {k} | **{f(r['per_step_ratio_median'], '.2f')}** | "
                    f"**{f(r['time_to_solution_ratio_median'], '.2f')}** |"
                )


def speed_section(out: list[str]) -> dict | None:
    d = load("bending_speed.json")
    if not d:
        return None
    out += [
        "## Bending column: cost per particle-step, parallel speed-up, memory",
        "",
        "One pF-JST step = a full TVD-RK2 step (two force evaluations, JST, projection); one machdyn step = "
        "one velocity-Verlet step (one evaluation). Both at dt·c_p/dx = 0.39 with the same neighbours "
        "(support 2.6 dx). Runs one at a time, the two methods alternating in every repeat; "
        "min and median over the repeats; the ratio is the median of the per-repeat ratios. "
        + (
            f"Measured on {d['machine'].get('date', '?')[:10]} on '{d['machine'].get('cpu_model', '?')}' "
            f"(repository HEAD {d['machine'].get('git_head', '?')}; `.venv/bin/python benchmarks/speed.py`)."
            if d.get("machine")
            else ""
        ),
        "",
        "| particles | ranks | pF-JST µs (min / median) | machdyn µs (min / median) | **ratio pF-JST/machdyn** "
        "(median of pairs) | ratio of the minima | CPU-time µs pF / machdyn (median) | CPU-time ratio | "
        "CPU use pF / machdyn | steps |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in d["table"]:
        out.append(
            f"| {t['particles']} | {t['ranks']} | {f(t['pF-JST_us_min'])} / {f(t['pF-JST_us_median'])} | "
            f"{f(t['machdyn_us_min'])} / {f(t['machdyn_us_median'])} | **{f(t['ratio_median'], '.2f')}** | "
            f"{f(t['ratio_of_min'], '.2f')} | {f(t.get('pF-JST_us_cpu_median'))} / "
            f"{f(t.get('machdyn_us_cpu_median'))} | {f(t.get('ratio_cpu_median'), '.2f')} | "
            f"{f(t.get('pF-JST_cpu_use_median'), '.0f', True)} / {f(t.get('machdyn_cpu_use_median'), '.0f', True)} | "
            f"{t['pF-JST_steps']} |"
        )
    rec_table(out, d.get("machdyn_rec"), (d.get("machdyn_rec_run") or {}).get("machine") or d.get("machine"))
    out += ["", "2-rank speed-up (1-rank time / 2-rank time):", ""]
    for k, v in d["speedup_2rank"].items():
        out.append(
            f"* {k.replace('_', ' at ')} particles: **{v['from_median']:.2f}** (from the medians), "
            f"{v['from_min']:.2f} (from the minima), {f(v.get('from_cpu_median'), '.2f')} (from the CPU times, "
            "which leave out the time a rank waits)"
        )
    if d.get("omp_2threads"):
        out += [
            "",
            "pair_style pfsph/omp (`-sf omp -pk omp 2`), 1 rank x 2 threads, in the same repeats "
            "(bitwise the same trajectory as 1 thread):",
            "",
        ]
        for n, o in sorted(d["omp_2threads"].items()):
            out.append(
                f"* {n} particles: {f(o['us_min'])} / {f(o['us_median'])} µs per particle-step (min / median), "
                f"**{o['speedup_median']:.2f}x** the 1-thread speed (median of per-repeat ratios); "
                f"{f(o.get('ratio_to_machdyn_1rank_median'), '.2f')} of machdyn's 1-rank step"
            )
    out += [
        "",
        'Memory (LAMMPS "Per MPI rank memory allocation", avg × ranks / particles). LAMMPS sizes the '
        "per-atom arrays by atom->nmax, which grows in steps of 16384 atoms per rank, so below 16384 particles "
        "per rank part of the figure is empty slots; machdyn's bonds are sized that way too. pfsph's bonds, most "
        "of its memory, are stored for the owned particles only, without padding (the compact store of "
        "docs/fix_pfsph_state.md; before it, 151 MB at 3969 particles, `benchmarks/results/checks.json`), "
        "so its small runs are close to its cost per particle:",
        "",
        "| method | particles | ranks | MB per rank (avg) | bytes/particle |",
        "|---|---|---|---|---|",
    ]
    seen = set()
    for r in d["runs"]:
        key = (r["method"], r["n"], r["ranks"])
        if r["kind"] != "main" or key in seen or not r.get("memory_mb"):
            continue
        seen.add(key)
        out.append(
            f"| {r['method']} | {r.get('atoms')} | {r['ranks']} | {r['memory_mb'][1]:.1f} | "
            f"{r['bytes_per_particle']:.0f} |"
        )
    chk = load("checks.json")
    if chk:
        sc = {(x["method"], x["atoms"]): x for x in chk.get("scale", []) if x.get("memory_mb")}
        for m in ("pF-JST", "machdyn"):
            a, b = sc.get((m, 12337)), sc.get((m, 28033))
            if a and b:
                out.append("")
                out.append(
                    f"* {m}: {(b['memory_mb'][1] - a['memory_mb'][1]) * 1048576 / 16384:.0f} bytes per extra "
                    "atom slot between 12337 and 28033 particles (16384 → 32768 slots; includes the neighbour "
                    "list of the 15696 extra particles)"
                )
    out.append("")
    if d.get("hratio"):
        out += [
            "",
            "pF-JST by hratio (1 rank; the time step scales with h, cfl 0.3):",
            "",
            "| hratio | bytes/particle 3969 | bytes/particle 28033 | "
            "µs/particle-step 3969 | µs/particle-step 28033 | dt·c_p/dx |",
            "|---|---|---|---|---|---|",
        ]
        for h in d["hratio"]:
            errs = [
                x.get("error")
                for x in d["runs"]
                if x["kind"] == "hratio" and x.get("hratio") == h["hratio"] and x.get("error")
            ]
            out.append(
                f"| {h['hratio']} | {h['bytes_per_particle_3969']:.0f} | {h['bytes_per_particle_28033']:.0f} | "
                f"{f(h['us_per_particle_step_3969'])} | "
                f"{f(h['us_per_particle_step_28033'])} | {f(h['dt_cp_dx'])} |"
                + (" run failed: " + "; ".join(e[:160] for e in errs) if errs else "")
            )
    if d.get("ranks"):
        out += [
            "",
            "pF-JST trajectory on 1–4 ranks (3969 particles, 200 steps; final thermo row):",
            "",
            "| ranks | Loop time (s) | tip ux | total energy | min J |",
            "|---|---|---|---|---|",
        ]
        for r in d["ranks"]:
            fin = r.get("final") or {}
            out.append(
                f"| {r['ranks']} | {f(r.get('loop_time'))} | {fin.get('c_tipux', '–')} | "
                f"{fin.get('c_e[3]', '–')} | {fin.get('c_e[10]', '–')} |"
            )
        if d.get("ranks_max_relative_difference"):
            out.append("")
            out.append(
                "Largest relative difference to the 1-rank run: "
                + ", ".join(f"{k}: {v:.1e}" for k, v in d["ranks_max_relative_difference"].items())
            )
    out.append("")
    return d


def main() -> int:
    notes = (BENCH / "notes.md").read_text() if (BENCH / "notes.md").exists() else ""
    body: list[str] = []
    rod = rod_section(body)
    cube = cube_section(body)
    speed = speed_section(body)
    mach = None
    for src in [*(rod or {}).values(), *(cube or {}).values(), speed]:
        if src:
            mach = src["machine"]
            break
    head = [
        "# pfsph benchmark results",
        "",
        "Generated by `benchmarks/report.py` from the JSON records in `benchmarks/results/`; "
        "the set-up notes and the discussion come from `benchmarks/notes.md`.",
        "",
    ]
    if mach:
        head += [
            "## Machine",
            "",
            f"* CPU: {mach.get('cpu_model')} — {mach.get('cpus')} CPUs ({mach.get('cores_per_socket')} cores per "
            f"socket, {mach.get('threads_per_core')} thread per core, hypervisor {mach.get('hypervisor', '–')}); "
            "the load during each set of runs is stated in the set-up notes below",
            f"* LAMMPS: {mach.get('lammps_version')} (the PyPI wheel `lammps==2025.7.22.4.0`, MACHDYN in the "
            "same `lmp`)",
            f"* pfsph: plugin used by every run: md5 {(mach.get('pinned_plugin') or {}).get('md5')}, "
            f"copied from `{(mach.get('pinned_plugin') or {}).get('source')}`"
            + (
                " — built from commit " + str(mach.get("git_head")) + " with `git archive HEAD` + "
                "`.venv/bin/pip wheel --no-deps --no-build-isolation` (the work tree's src/ and .venv were being "
                "changed by other developers); the example decks run from the same export"
                if "plugin_head" in str((mach.get("pinned_plugin") or {}).get("source"))
                else ""
            )
            + f". Repository HEAD at the run: {mach.get('git_head')}.",
            f"* Python {mach.get('python')}, run on {mach.get('date')}",
            "",
        ]
    # targets summary
    tg = ["## Targets", "", "| target | measured | status |", "|---|---|---|"]
    if rod and "pF-JST" in rod:
        e = rod["pF-JST"]["evaluation"]
        a = e.get("rod_accuracy_200", {})
        tg.append(
            f"| rod1d, pF-JST, 200 particles: tip-u RMS ≤ 1.1 % and overshoot ≤ 15 % in the same run, period "
            f"within 0.5 % | RMS {f(a.get('rms_4T'), '.2f', True)}, overshoot {f(a.get('overshoot'), '.1f', True)}, "
            f"period {f(a.get('period_error'), '+.3f', True)} | {met(a.get('met'))} |"
        )
        for o in ("machdyn", "machdyn-rec", "disp"):
            tr = e.get(f"time_ratio_vs_{o}")
            cr = e.get(f"cpu_ratio_vs_{o}")
            if tr:
                tg.append(
                    f"| rod1d time to solution: pF-JST ≤ ½ of {o}'s wall time at equal tip-u RMS | "
                    f"Loop-time ratio {ratio_line(tr)}; CPU-time ratio {ratio_line(cr)}"
                    f"{host_note('rod1d', rod, o, 'rms_4T')} | {met(tr.get('met'))} |"
                )
    if cube and "pF-JST" in cube:
        e = cube["pF-JST"]["evaluation"]
        a = e.get("cube_order_17_33", {})
        o = a.get("orders", {})
        tg.append(
            f"| cube-lowdisp, pF-JST: order ≥ 1.8 for velocity and stress between 17³ and 33³, error constant "
            f"below disp's | orders (mean of T/8, 3T/8) v {f(o.get('e_v'), '.2f')}, P {f(o.get('e_P'), '.2f')}; "
            f"T/8: v {f(o.get('e_v_T8'), '.2f')}, P {f(o.get('e_P_T8'), '.2f')}; 3T/8: v {f(o.get('e_v_3T8'), '.2f')}, "
            f"P {f(o.get('e_P_3T8'), '.2f')}; error below disp's at 33³ on the phase mean: "
            f"{a.get('error_constant_below_disp_at_33')}; per phase, pF-JST/disp = "
            + ", ".join(
                f"{k.replace('_T8', ' T/8').replace('_3T8', ' 3T/8')} {v:.2f}"
                for k, v in (a.get("error_ratio_pF_over_disp_at_33") or {}).items()
            )
            + f" | {met(a.get('met'))}"
            + (
                " on the phase mean; **not met** per phase"
                if a.get("met") and not all((a.get("below_disp_at_33_per_phase") or {"x": True}).values())
                else ""
            )
            + " |"
        )
        for oth in ("machdyn", "machdyn-rec", "disp"):
            tr = e.get(f"time_ratio_vs_{oth}")
            cr = e.get(f"cpu_ratio_vs_{oth}")
            if tr:
                for q in ("e_v", "e_P"):
                    tg.append(
                        f"| cube time to solution ({q}): pF-JST ≤ ½ of {oth}'s wall time | "
                        f"Loop-time ratio {ratio_line(tr[q])}; CPU-time ratio {ratio_line(cr[q])}"
                        f"{host_note('cube', cube, oth, q)} | {met(tr[q].get('met'))} |"
                    )
    if speed:
        tab = {(t["particles"], t["ranks"]): t for t in speed["table"]}
        su = speed.get("speedup_2rank", {})
        for k, v in speed["targets"].items():
            val = v["value"]
            if isinstance(val, dict):
                val = ", ".join(f"{kk} {vv:.1e}" for kk, vv in val.items())
            elif isinstance(val, float):
                val = f"{val:.2f}"
            if k.startswith("cost_ratio"):
                t = tab.get((28033, 1) if k.endswith("28033") else (3969, 1), {})
                val += (
                    f" (median of per-repeat ratios; ratio of the minima {f(t.get('ratio_of_min'), '.2f')}, "
                    f"of CPU times {f(t.get('ratio_cpu_median'), '.2f')})"
                )
            if k.startswith("speedup"):
                t2 = tab.get((3969, 2), {})
                use = t2.get("pF-JST_cpu_use_median")
                val += (
                    f" wall-clock (median; machdyn {f(su.get('machdyn_3969', {}).get('from_median'), '.2f')}); "
                    f"at 28033 particles {f(su.get('pF-JST_28033', {}).get('from_median'), '.2f')} "
                    f"(machdyn {f(su.get('machdyn_28033', {}).get('from_median'), '.2f')}); CPU use per rank "
                    f"{f(use, '.0f', True)}"
                )
            tg.append(f"| {v['target']} | {val} | {met(v['met'])} |")
        for n, o in sorted((speed.get("omp_2threads") or {}).items()):
            tg.append(
                f"| (no target) pair_style pfsph/omp, 1 rank x 2 threads, {n} particles | speed-up "
                f"{o['speedup_median']:.2f} over 1 thread; {o['us_median']:.3g} µs per particle-step = "
                f"{f(o.get('ratio_to_machdyn_1rank_median'), '.2f')} of machdyn's 1-rank step | – |"
            )
    mil = load("million.json")
    if mil and mil.get("targets"):
        t = mil["targets"]
        tg.append(
            f"| 10^6 particles fit in 24 GiB, cost per particle-step within 1.5x of the small case | "
            f"{t['fits_24GiB']['value']:.2f} GiB on one rank ({f(mil.get('bytes_per_particle'), '.0f')} bytes per "
            f"particle); {mil['us_per_particle_step']:.3g} µs per particle-step against "
            f"{f(sum(mil['small']['us_per_particle_step']) / 2, '.3g')} µs at {mil['small']['particles']} "
            f"particles of the same deck: ratio **{t['cost_within_1.5x']['value']:.2f}** | "
            f"{met(t['fits_24GiB']['met'] and t['cost_within_1.5x']['met'])} |"
        )
    lean = load("million_lean.json")
    if lean and lean.get("bytes_per_particle"):
        tg.append(
            f"| (no target) the same block under pair_style pfsph store lean | "
            f"{(lean.get('memory_mb_per_rank') or 0) / 1024.0:.2f} GiB ({lean['bytes_per_particle']:.0f} bytes per "
            f"particle, peak RSS {f(lean.get('peak_rss_bytes_per_particle'), '.0f')}); {lean['us_per_particle_step']:.3g} "
            f"µs per particle-step, ratio {lean['cost_ratio_to_small']:.2f} to the small block | – |"
        )
    tg.append("")
    text = "\n".join(head + tg + [notes] + body) + "\n"
    (BENCH / "RESULTS.md").write_text(text)
    print("wrote", BENCH / "RESULTS.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
