"""Resolution sweeps of rod1d and cube-lowdisp for pF-JST, disp, machdyn and machdyn-rec: error and
wall time per run, work-precision plots (benchmarks/RESULTS.md, "Time to solution at equal accuracy").

    .venv/bin/python benchmarks/sweeps.py [--cases rod1d cube] [--methods pF-JST disp machdyn machdyn-rec]
                                          [--rod-n 50 100 200 400 800] [--rod-n-machdyn 25 50 100 200 400]
                                          [--cube-n 5 9 17 33] [--plugin SO] [--tree DIR] [--reparse]
                                          [--jobs 2] [--no-merge]

Methods:
  pF-JST   the example deck with the integrator's defaults (examples/rod1d/in.rod1d,
           examples/cube_lowdisp/in.cube_lowdisp)
  disp     the same decks with formulation disp, scheme verlet, kappa4 0
  machdyn  benchmarks/decks/machdyn_rod.in, benchmarks/decks/machdyn_cube.in (smd/tlsph), support
           2.6 dx (pfsph's neighbours) and a fixed dt c_p/dx = 0.39 (pfsph's)
  machdyn-rec  the same decks at MACHDYN's own recommended settings (LAMMPS's examples/smd):
           support 2.01 dx and fix smd/adjust_dt 0.1 (-var support 2.01 -var adjust 0.1); the rod
           runs to the first step at or past 4 periods, the cube lands on T/8, 2T/8, 3T/8 with one
           shortened step each (so its log has six runs: its Loop time and steps are the sums)
Errors: rod -- tip-u RMS over 4 periods as a fraction of the 1 mm amplitude (pfsph.cases.rod_errors;
also over 2 periods), overshoot, period; cube -- relative L2 e_v, e_P at T/8 and 3T/8
(pfsph.cases.cube_errors_from_dumps; for machdyn the same norms on the octant of its full domain).
Wall time = LAMMPS Loop time (of the whole run: the sum over the log's runs).  At most --jobs
single-rank runs at once (default 2 = the cores).
Writes benchmarks/results/{rod1d,cube}_<method>.json, sweep_{rod1d,cube}.csv,
workprecision_{rod1d,cube}.png, convergence_cube.png.  When only some methods are run, the
records of the others are read from results/ (not rerun, their runs unchanged) so that the
evaluation, the CSV and the plots still cover every method (--no-merge: only the methods run);
with --reparse, the methods not named are merged the same way.  Cube errors on one scale: see
cube_error_scale (the records made before commit 04c90b5 are normalised differently).
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import math
import re
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from pfsph.benchlib import Bench, finite, us_per_particle_step, write_json
from pfsph.cases import LowDispersionCube, Rod, cube_errors_from_dumps, generic_phase_errors, later_frames, rod_errors
from pfsph.io import loops, parse_log, read_history

B = Bench.of(__file__)
DECKS, RESULTS, WORK = B.decks, B.results, B.work
run_lmp = B.run_lmp
METHODS = ("pF-JST", "disp", "machdyn", "machdyn-rec")
MACHDYN = ("machdyn", "machdyn-rec")
ROD_DECK = B.examples / "rod1d" / "in.rod1d"
CUBE_DECK = B.examples / "cube_lowdisp" / "in.cube_lowdisp"
DISP_VARS = {"formulation": "disp", "scheme": "verlet", "kappa4": "0"}
#: MACHDYN at its own recommended settings: the smd examples' support 2.01 dx and adaptive step
REC_VARS = {"support": "2.01", "adjust": "0.1"}
COLORS = {"pF-JST": "tab:blue", "disp": "tab:orange", "machdyn": "tab:green", "machdyn-rec": "tab:red"}


# ------------------------------------------------------------------------------------- runs


def integrator_defaults() -> dict:
    """The pfsph/integrate defaults of formulation pF, read from a zero-step run of a deck that
    sets none of them (the rod deck passes 'sensor' explicitly, so the default sensor is needed
    to run it with the integrator's own settings)."""
    rec = run_lmp(DECKS / "bending_pfsph.in", {"n": 5, "nsteps": 0}, WORK / "probe_defaults")
    return rec.get("pfsph", {})


def deck_default(deck: Path, name: str) -> str | None:
    """The value of 'variable NAME index VALUE' in a deck (None if not declared)."""
    for line in deck.read_text().splitlines():
        w = line.split()
        if w[:3] == ["variable", name, "index"] and len(w) > 3:
            return w[3]
    return None


def set_examples(root: str | Path | None) -> None:
    """Take the example decks from another tree (e.g. an export of a commit), not the work tree."""
    global ROD_DECK, CUBE_DECK
    if root:
        ROD_DECK = Path(root) / "examples" / "rod1d" / "in.rod1d"
        CUBE_DECK = Path(root) / "examples" / "cube_lowdisp" / "in.cube_lowdisp"


def sweep_run(case: str, method: str, n: int, out: str, defaults: dict) -> tuple[dict, Path]:
    """One run of a sweep in a fresh folder: the machdyn deck, or the example deck (with the
    baseline's settings for disp); returns its record and folder."""
    wd = WORK / f"{case}_{method}_{n}"
    shutil.rmtree(wd, ignore_errors=True)
    var = {"N": n, "out": out}
    if method in MACHDYN:
        deck = DECKS / ("machdyn_rod.in" if case == "rod1d" else "machdyn_cube.in")
        if method == "machdyn-rec":
            var.update(REC_VARS)
    else:
        deck = ROD_DECK if case == "rod1d" else CUBE_DECK
        if method == "disp":
            var.update(DISP_VARS)
        elif case == "rod1d" and deck_default(deck, "sensor") not in (None, "default") and "sensor" in defaults:
            var["sensor"] = defaults["sensor"]  # the integrator's default, not the deck's
    rec = run_lmp(deck, var, wd)
    if method == "machdyn-rec":
        whole_run(rec)
    rec.update(case=case, method=method, n=n)
    return rec, wd


_CPU = re.compile(r"([0-9.]+)% CPU use with \d+ MPI tasks")


def whole_run(rec: dict) -> dict:
    """Loop time, steps and loop CPU seconds of the whole log (parse_log keeps the last run only):
    the adaptive-step decks run in segments (machdyn_cube.in with -var adjust: six runs)."""
    log = Path(rec.get("log", ""))
    if not log.exists():
        return rec
    runs = loops(log)
    if len(runs) > 1:
        cpu = [float(c) / 100.0 for c in _CPU.findall(log.read_text(errors="replace"))]
        rec["runs_in_log"] = len(runs)
        rec["loop_time"] = sum(r.time for r in runs)
        rec["steps"] = sum(r.steps for r in runs)
        if len(cpu) == len(runs):
            rec["loop_cpu"] = sum(r.time * c for r, c in zip(runs, cpu))
            rec["cpu_use"] = rec["loop_cpu"] / rec["loop_time"] if rec["loop_time"] else None
    return rec


def rod_task(method: str, n: int, defaults: dict) -> dict:
    rec, wd = sweep_run("rod1d", method, n, "tip.dat", defaults)
    hist = wd / "tip.dat"
    if "error" not in rec and hist.exists():
        d = read_history(hist)
        t, u, v = d[:, 1], d[:, 2], d[:, 3]
        T = Rod().period
        for per in (2, 4):
            m = t <= per * T * (1 + 1e-9)
            if t[-1] >= per * T * (1 - 1e-6):
                r = rod_errors(t[m], u[m], v[m])
                rec[f"rms_{per}T"], rec[f"overshoot_{per}T"], rec[f"period_error_{per}T"] = (
                    r["rms"],
                    r["overshoot"],
                    r["period_error"],
                )
        rec["t_end"] = float(t[-1])
    return rec


def machdyn_cube_errors(
    files, n: int, cube=LowDispersionCube(), dtc: float = 0.39, adaptive: bool = False
) -> list[dict]:
    """Errors of a machdyn_cube.in run: octant X,Y,Z >= 0 of the full domain, Cauchy stress
    against the linear solution, exact solution shifted by T/4 (the run starts at t = T/4).
    adaptive: a run with -var adjust (smd/adjust_dt), whose k-th frame (in step order) is at
    exactly k T/8 after the start; else the fixed step of dtc."""
    dx = 1.0 / (n - 1)
    n8 = math.ceil((cube.period / 8) / (dtc * dx / cube.cd))
    dt = (cube.period / 8) / n8
    out = []
    comps = [(0, 0, "Sxx"), (1, 1, "Syy"), (2, 2, "Szz"), (0, 1, "Sxy"), (0, 2, "Sxz"), (1, 2, "Syz")]
    frames = sorted(later_frames(files), key=lambda fr: fr.timestep)
    for k, fr in enumerate(frames, start=1):
        step = fr.timestep
        t = k * cube.period / 8 if adaptive else step * dt
        X = fr.take(["X", "Y", "Z"])
        m = (X >= -1e-9 * dx).all(axis=1)
        X = X[m]
        v = fr.take(["vx", "vy", "vz"])[m]
        S = np.zeros((len(X), 3, 3))
        for a, b, k in comps:
            S[:, a, b] = S[:, b, a] = fr.col(k)[m]
        ev, eP = cube.errors(X, np.full(len(X), dx**3), v, S, cube.period / 4 + t)
        out.append({"step": step, "phase": t / cube.period, "e_v": ev, "e_P": eP})
    return sorted(out, key=lambda r: r["step"])


def cube_task(method: str, n: int, defaults: dict) -> dict:
    rec, wd = sweep_run("cube", method, n, "cube", defaults)
    files = sorted(glob.glob(str(wd / "cube.*.dump")))
    if "error" not in rec and files:
        errs = (
            machdyn_cube_errors(files, n, adaptive=method == "machdyn-rec")
            if method in MACHDYN
            else cube_errors_from_dumps(files, n)
        )
        rec.update(generic_phase_errors(errs))
        # as computed (pfsph.cases.LowDispersionCube.errors: by the amplitudes); see cube_error_scale
        rec.update({f"{k}_amp": rec[k] for k in PHASE_KEYS if k in rec}, cube_error_norm="amplitude")
        phase_means(rec)
        for f in files:  # the dumps are large; the errors are kept
            Path(f).unlink()
    return rec


PHASE_KEYS = ("e_v_T8", "e_v_3T8", "e_P_T8", "e_P_3T8")


def phase_means(rec: dict) -> None:
    if all(rec.get(k) is not None for k in PHASE_KEYS):
        rec["e_v"] = 0.5 * (rec["e_v_T8"] + rec["e_v_3T8"])
        rec["e_P"] = 0.5 * (rec["e_P_T8"] + rec["e_P_3T8"])


def cube_error_scale(recs: dict[str, list[dict]]) -> str:
    """Put the cube errors of every record on one scale.  Since commit 04c90b5 the errors are
    normalised by the amplitudes of the exact fields (pfsph.cases.LowDispersionCube.errors); records
    made before carry no 'cube_error_norm' and were normalised by the largest exact |v|, |P| at the
    time of the frame.  At the generic phases (|sin wt| = |cos wt| = 1/sqrt 2, docs/theory.md (74))
    that is exactly sqrt 2 x the amplitude-normalised error, so when such records are merged, the
    new runs' errors (kept as computed in e_*_amp) are written x sqrt 2 on the old scale."""
    new = [r for rs in recs.values() for r in rs if r.get("cube_error_norm")]
    old = any(not r.get("cube_error_norm") for rs in recs.values() for r in rs)
    norm = "max_exact_at_t" if old else "amplitude"
    for r in new:
        for k in PHASE_KEYS:
            if r.get(f"{k}_amp") is not None:
                r[k] = r[f"{k}_amp"] * (math.sqrt(2.0) if old else 1.0)
        r["cube_error_norm"] = norm
        phase_means(r)
    return norm


# ------------------------------------------------------------------------------ evaluation


def orders(recs: list[dict], key: str) -> list[dict]:
    """Observed orders between consecutive resolutions, dx = 1/(n-1)."""
    pts = sorted((r["n"], r[key]) for r in recs if r.get(key) is not None and finite(r.get(key)))
    return [
        {"from": a, "to": b, "order": math.log(ea / eb) / math.log((b - 1) / (a - 1))}
        for (a, ea), (b, eb) in zip(pts, pts[1:])
        if ea > 0 and eb > 0
    ]


def wall_at_error(recs: list[dict], key: str, e: float, tkey: str = "loop_time") -> float | None:
    """Wall time to reach error e, by log-log interpolation along the sweep (None outside it)."""
    pts = sorted((r[tkey], r[key]) for r in recs if finite(r.get(key)) and r.get(tkey))
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        lo, hi = min(e0, e1), max(e0, e1)
        if lo <= e <= hi and e0 != e1:
            s = (math.log(e) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + s * (math.log(t1) - math.log(t0)))
    return None


def time_ratio(pf: list[dict], other: list[dict], key: str, tkey: str = "loop_time") -> dict:
    """t_pF(e) / t_other(e) on the error levels of both sweeps that both reach (benchmarks/RESULTS.md:
    pF-JST reaches a given error in <= 1/2 of the other's wall time)."""
    levels = sorted({r[key] for r in pf + other if finite(r.get(key))})
    ratios = []
    for e in levels:
        a, b = wall_at_error(pf, key, e, tkey), wall_at_error(other, key, e, tkey)
        if a and b:
            ratios.append({"error": e, "t_pF": a, "t_other": b, "ratio": a / b})
    out = {"levels": ratios}
    if ratios:
        rs = [r["ratio"] for r in ratios]
        out.update(min=min(rs), median=float(np.median(rs)), max=max(rs), met=max(rs) <= 0.5)
    else:
        pe = [(r[tkey], r[key]) for r in pf if finite(r.get(key)) and r.get(tkey)]
        oe = [(r[tkey], r[key]) for r in other if finite(r.get(key)) and r.get(tkey)]
        if pe and oe and max(e for _, e in pe) < min(e for _, e in oe):
            # every pF-JST run is more accurate than the other's finest: bound by the coarsest run
            tb = min(pe)[0] / max(oe)[0]
            out.update(
                note="no overlap: pF-JST's coarsest run is more accurate than the other's finest",
                bound=tb,
                met=tb <= 0.5,
            )
        else:
            out.update(note="no overlap of the error ranges", met=None)
    return out


def evaluate(case: str, recs: dict[str, list[dict]]) -> dict[str, dict]:
    """The targets, per method."""
    ev: dict[str, dict] = {m: {} for m in recs}
    pf = recs.get("pF-JST", [])
    if case == "rod1d":
        r200 = next((r for r in pf if r["n"] == 200), None)
        if r200 and finite(r200.get("rms_4T")) is not None:
            ev["pF-JST"]["rod_accuracy_200"] = {
                "rms_4T": r200["rms_4T"],
                "overshoot": r200["overshoot_4T"],
                "period_error": r200["period_error_4T"],
                "target": "tip-u RMS <= 1.1 % and overshoot <= 15 % (same run), period within 0.5 %",
                "met": bool(
                    r200["rms_4T"] <= 0.011 and r200["overshoot_4T"] <= 0.15 and abs(r200["period_error_4T"]) <= 0.005
                ),
            }
        for m in recs:
            ev[m]["order_rms_4T"] = orders(recs[m], "rms_4T")
        for other in ("machdyn", "machdyn-rec", "disp"):
            if other in recs and pf:
                ev["pF-JST"][f"time_ratio_vs_{other}"] = time_ratio(pf, recs[other], "rms_4T")
                ev["pF-JST"][f"cpu_ratio_vs_{other}"] = time_ratio(pf, recs[other], "rms_4T", "loop_cpu")
    else:
        for m in recs:
            for key in ("e_v_T8", "e_v_3T8", "e_P_T8", "e_P_3T8", "e_v", "e_P"):
                ev[m][f"order_{key}"] = orders(recs[m], key)
        if pf:
            o = {
                k: next((x["order"] for x in orders(pf, k) if x["from"] == 17 and x["to"] == 33), None)
                for k in ("e_v", "e_P", "e_v_T8", "e_v_3T8", "e_P_T8", "e_P_3T8")
            }
            d33 = next((r for r in recs.get("disp", []) if r["n"] == 33), None)
            p33 = next((r for r in pf if r["n"] == 33), None)
            below = None
            if d33 and p33 and finite(p33.get("e_v")) and finite(d33.get("e_v")):
                below = bool(p33["e_v"] < d33["e_v"] and p33["e_P"] < d33["e_P"])
            per_phase = {
                k: bool(p33[k] < d33[k])
                for k in ("e_v_T8", "e_v_3T8", "e_P_T8", "e_P_3T8")
                if p33 and d33 and finite(p33.get(k)) and finite(d33.get(k))
            }
            ok = None if o["e_v"] is None or o["e_P"] is None else bool(min(o["e_v"], o["e_P"]) >= 1.8)
            ev["pF-JST"]["cube_order_17_33"] = {
                "orders": o,
                "error_constant_below_disp_at_33": below,
                "below_disp_at_33_per_phase": per_phase,
                "error_ratio_pF_over_disp_at_33": {k: p33[k] / d33[k] for k in per_phase},
                "target": "order >= 1.8 for velocity and stress between 17^3 and 33^3, error constant below disp's",
                "met": (ok and below) if ok is not None and below is not None else None,
            }
            for other in ("machdyn", "machdyn-rec", "disp"):
                if other in recs:
                    ev["pF-JST"][f"time_ratio_vs_{other}"] = {k: time_ratio(pf, recs[other], k) for k in ("e_v", "e_P")}
                    ev["pF-JST"][f"cpu_ratio_vs_{other}"] = {
                        k: time_ratio(pf, recs[other], k, "loop_cpu") for k in ("e_v", "e_P")
                    }
    return ev


# ----------------------------------------------------------------------------------- output


def plot(case: str, recs: dict[str, list[dict]], tkey: str = "loop_time") -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    keys = (
        [("rms_4T", "tip-u RMS error over 4 periods (fraction of 1 mm)")]
        if case == "rod1d"
        else [("e_v", "velocity error e_v (mean of T/8, 3T/8)"), ("e_P", "stress error e_P (mean of T/8, 3T/8)")]
    )
    fig, axes = plt.subplots(1, len(keys), figsize=(6.0 * len(keys), 4.6), squeeze=False)
    for ax, (key, label) in zip(axes[0], keys):
        for m, rs in recs.items():
            pts = sorted((r[tkey], r[key], r["n"]) for r in rs if finite(r.get(key)) and r.get(tkey))
            if not pts:
                continue
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", color=COLORS.get(m), label=m)
            for t, e, n in pts:
                ax.annotate(str(n), (t, e), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xlabel(
            "wall time, LAMMPS Loop time (s)"
            if tkey == "loop_time"
            else "Loop time x CPU use (s): the loop's CPU seconds"
        )
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle(
        f"{case}: work-precision (labels: "
        + ("particles along the rod N)" if case == "rod1d" else "particles per edge of the octant N)")
    )
    fig.tight_layout()
    p = RESULTS / (f"workprecision_{case}.png" if tkey == "loop_time" else f"workprecision_{case}_cpu.png")
    fig.savefig(p, dpi=120)
    plt.close(fig)
    out.append(p)
    if case == "cube" and tkey == "loop_time":
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
        for ax, q in zip(axes, ("e_v", "e_P")):
            for m, rs in recs.items():
                for tag, ls in (("T8", "o-"), ("3T8", "s--")):
                    pts = sorted((1.0 / (r["n"] - 1), r[f"{q}_{tag}"]) for r in rs if finite(r.get(f"{q}_{tag}")))
                    if pts:
                        ax.loglog(*zip(*pts), ls, color=COLORS.get(m), label=f"{m} {tag.replace('T8', 'T/8')}")
            xs = np.array([1 / 32, 1 / 4])
            ax.loglog(xs, 0.5 * (xs / xs[1]) ** 2 * 1e-1, "k:", label="order 2")
            ax.set_xlabel("dx")
            ax.set_ylabel(q)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle("cube-lowdisp: convergence at the generic phases")
        fig.tight_layout()
        p = RESULTS / "convergence_cube.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        out.append(p)
    return out


RUN_FIELDS = ["method", "n", "atoms", "steps", "loop_time", "us_per_particle_step", "cpu_use"]
CSV_FIELDS = {
    "rod1d": [*RUN_FIELDS, "rms_4T", "overshoot_4T", "period_error_4T", "rms_2T", "overshoot_2T", "error"],
    "cube": [*RUN_FIELDS, "e_v_T8", "e_v_3T8", "e_P_T8", "e_P_3T8", "e_v", "e_P", "error"],
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=["rod1d", "cube"], choices=["rod1d", "cube"])
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--rod-n", nargs="+", type=int, default=[50, 100, 200, 400, 800])
    ap.add_argument(
        "--rod-n-machdyn",
        nargs="+",
        type=int,
        default=[25, 50, 100, 200, 400],
        help="machdyn (and machdyn-rec) carries 4 particles per rod section and costs ~20x per "
        "particle-step: its N = 800 run takes ~10 min on the shared machine",
    )
    ap.add_argument("--cube-n", nargs="+", type=int, default=[5, 9, 17, 33])
    ap.add_argument("--jobs", type=int, default=2, help="single-rank runs at once (at most the 2 cores)")
    ap.add_argument("--plugin", help="pfsphplugin.so to use (default: a copy of the installed one)")
    ap.add_argument("--tree", help="source tree whose examples/ decks to run (default: this repository)")
    ap.add_argument(
        "--reparse",
        action="store_true",
        help="do not run: re-read the logs of the runs recorded in results/ and redo the evaluation",
    )
    ap.add_argument(
        "--no-merge",
        action="store_true",
        help="evaluate, tabulate and plot only the methods run (default: also the records in results/ "
        "of the methods not run, unchanged)",
    )
    a = ap.parse_args(argv)
    from tqdm import tqdm

    results: dict[str, dict[str, list[dict]]] = {c: {m: [] for m in a.methods} for c in a.cases}
    if a.reparse:
        mach, defaults = None, {}
        for c in a.cases:
            for m in a.methods:
                f = RESULTS / f"{c}_{m}.json"
                if not f.exists():
                    continue
                d = json.loads(f.read_text())
                mach, defaults = d["machine"], d.get("integrator_defaults_pF", {})
                for r in d["runs"]:
                    if Path(r.get("log", "")).exists():
                        r.update(parse_log(r["log"]))
                        if m == "machdyn-rec":
                            whole_run(r)
                    r["us_per_particle_step"] = us_per_particle_step(r)
                    results[c][m].append(r)
    else:
        mach = B.machine()
        mach["pinned_plugin"] = B.pin_plugin(a.plugin)
        set_examples(a.tree)
        mach["example_decks"] = {"rod1d": str(ROD_DECK), "cube": str(CUBE_DECK)}
        defaults = integrator_defaults()
        tasks = []
        for case in a.cases:
            for m in a.methods:
                for n in (a.rod_n_machdyn if m in MACHDYN else a.rod_n) if case == "rod1d" else a.cube_n:
                    # rough cost (particle-steps) so the longest runs start first
                    cost = (
                        (n * (4 if m in MACHDYN else 1)) * n
                        if case == "rod1d"
                        else ((2 * n - 1) ** 3 if m in MACHDYN else n**3) * n
                    )
                    tasks.append((cost, case, m, n))
        tasks.sort(reverse=True)
        with ThreadPoolExecutor(max_workers=max(1, min(a.jobs, 2))) as ex:
            futs = {
                ex.submit(rod_task if c == "rod1d" else cube_task, m, n, defaults): (c, m, n) for _, c, m, n in tasks
            }
            bar = tqdm(total=len(futs), desc="sweeps", unit="run")
            for f in as_completed(futs):
                c, m, n = futs[f]
                rec = f.result()
                rec["us_per_particle_step"] = us_per_particle_step(rec)
                results[c][m].append(rec)
                bar.set_postfix_str(
                    f"{c} {m} {n}: {rec.get('loop_time', float('nan')):.1f} s" + (" ERROR" if "error" in rec else "")
                )
                bar.update()
            bar.close()
        mach["installed_plugin_md5_at_end"] = B.machine()["plugin_md5"]
    for case in a.cases:
        recs = {m: sorted(v, key=lambda r: r["n"]) for m, v in results[case].items() if v}
        # the methods not run this time: their stored records, for the evaluation, CSV and plots
        stored = {}
        if not a.no_merge:
            for m in METHODS:
                f = RESULTS / f"{case}_{m}.json"
                if m not in recs and f.exists():
                    stored[m] = json.loads(f.read_text())
                    recs[m] = stored[m]["runs"]
            recs = {m: recs[m] for m in METHODS if m in recs}
        if case == "cube":
            print("cube errors normalised:", cube_error_scale(recs))
        ev = evaluate(case, recs)
        for m, rs in recs.items():
            if m in stored:  # not rerun: the same record, with the evaluation against the new runs
                write_json(RESULTS / f"{case}_{m}.json", {**stored[m], "evaluation": ev.get(m, {})})
                continue
            write_json(
                RESULTS / f"{case}_{m}.json",
                {
                    "case": case,
                    "method": m,
                    "machine": mach,
                    "integrator_defaults_pF": defaults,
                    "lammps_version": (mach or {}).get("lammps_version"),
                    "runs": rs,
                    "evaluation": ev.get(m, {}),
                    "reproduce": "  ".join(sorted({r["command"] for r in rs})),
                },
            )
        with open(RESULTS / f"sweep_{case}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=CSV_FIELDS[case], extrasaction="ignore")
            w.writeheader()
            for rs in recs.values():
                for r in rs:
                    w.writerow(
                        {k: (r.get(k) if not isinstance(r.get(k), float) else f"{r[k]:.6g}") for k in CSV_FIELDS[case]}
                    )
        for tk in ("loop_time", "loop_cpu"):
            for p in plot(case, recs, tk):
                print("wrote", p)
        print(case, "evaluation:")
        for m, e in ev.items():
            for k, v in e.items():
                if "ratio" in k:
                    vs = v.items() if "levels" not in v else [("", v)]
                    print(f"  {m} {k}:", {kk: (vv.get("max", vv.get("bound")), vv.get("met")) for kk, vv in vs})
                else:
                    print(f"  {m} {k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
