"""The dissipation/scheme study: every candidate setting of fix pfsph/integrate (scheme, cfl, kappa4,
D2) on the seven example decks, with each case's error measure, energy figures and cost, so that
the defaults can be chosen from one table (benchmarks/results/dissipation_summary.md).

    .venv/bin/python benchmarks/dissipation.py [--cases rod1d cube ...] [--candidates rk2-old ...]
                                               [-j 2] [--quick] [--report] [--plugin SO]

Every candidate is given in full on the deck's command line (-var scheme/cfl/kappa4/formulation and
-var extra "kappa2 X sensor_form F sensor S"; the rod deck's kappa2/sensor variables and the cube
deck's kappa2 variable get the same values), never the integrator's defaults.  The candidates
without D2 pass kappa2 0 with sensor_form difference sensor 0.1, which the integrator ignores
when kappa2 is 0.  A cfl the integrator refuses (its ERROR names the largest stable cfl) is
recorded as the outcome "refused".

Cases (examples/<case>/in.<case>, one run folder each under the bench work folder):
  rod1d          N = 200, 400, 4 periods: tip-u RMS, overshoot, period error (pfsph.cases.rod_errors)
  cube           cube_lowdisp N = 9, 17, 33: e_v, e_P at T/8 and 3T/8 (cube_errors_from_dumps:
                 volume-weighted L2 over the particles divided by the largest exact |v|, |P|_F
                 over the particles at that time), orders 17 -> 33
  bending        n = 9 to 1 s (nhist 10): energy loss, eta_p (history c_e[11] and shepard_eta of the
                 dumps), min J, tip-centre peak ux, and the relative L2 error of the pressure over
                 the particles with Z > 1 m at t = 0.39 s against two n = 17 references (rk2-old,
                 lf-k32-diff, run to 0.40 s), matched by reference position; the dump interval is
                 chosen so that a dump lands on the step nearest 0.39 s
  twisting       n = 9 to 0.3 s (nhist 10): completed or failure time, min J, energy, twist peak, eta_p
  punch          default size to 1 ms (10 mm of travel): travel reached, min J at 5 mm, energy budget
                 with the punch work, eta_p
  tensile        tensile_cube n = 11 to 10 ms: energy loss, eta_p over 5-10 ms and its ratio to a
                 kappa4 = kappa2 = 0 run of the same scheme and cfl (the roughness ratio), c_N
  spinning       spinning_cube n = 11 to 0.2 s: E(end)/E0 - 1, largest relative drift of L, min J

Cost = LAMMPS Loop time per simulated second (also the process wall time).  Records:
benchmarks/results/dissipation.json (one per case x candidate x size; a rerun replaces the records
it makes and keeps the others), figures results/dissipation_<case>.png, the tables
results/dissipation_summary.md.  --report rebuilds figures and tables from the JSON (and the
bending pressure errors from the run folders' dumps).  --quick: tiny sizes, results in the work
folder (dissipation_quick/), not in results/.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import re
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from pfsph.analysis import energy_figures, plugin_detectors, punch_work, shepard_eta
from pfsph.benchlib import Bench, finite, write_json
from pfsph.cases import LowDispersionCube, Rod, cube_errors_from_dumps, generic_phase_errors, rod_errors
from pfsph.io import parse_log, read_frames, read_history, read_thermo

B = Bench.of(__file__)

# --------------------------------------------------------------------------------- candidates

DIFF = ("0.3", "difference", "0.1")
PEAK = ("1", "peak", "0.015")
NOD2 = ("0", "difference", "0.1")  # kappa2 0: the sensor is not evaluated


def _cand(scheme, cfl, k4, d2, formulation="pF", kj="0"):
    return {
        "scheme": scheme,
        "cfl": cfl,
        "kappa4": k4,
        "kappa2": d2[0],
        "sensor_form": d2[1],
        "sensor": d2[2],
        "formulation": formulation,
        "kappaj": kj,
    }


CANDIDATES = {
    "rk2-old": _cand("rk2", "0.3", "0.125", PEAK),
    "rk2-noD2": _cand("rk2", "0.3", "0.125", NOD2),
    "rk2-diff": _cand("rk2", "0.3", "0.125", DIFF),
    "lf-k16-diff": _cand("verlet", "0.75", "0.0625", DIFF),
    "lf-k32-diff": _cand("verlet", "0.75", "0.03125", DIFF),
    "lf-k64-diff": _cand("verlet", "0.75", "0.015625", DIFF),
    "lf-k128-diff": _cand("verlet", "0.75", "0.0078125", DIFF),
    "lf-k32-noD2": _cand("verlet", "0.75", "0.03125", NOD2),
    "lf-k64-noD2": _cand("verlet", "0.75", "0.015625", NOD2),
    "lf-k32-peak": _cand("verlet", "0.75", "0.03125", PEAK),
    "lf-cfl05-k32-diff": _cand("verlet", "0.5", "0.03125", DIFF),
    "rk3-k32-diff": _cand("rk3", "0.75", "0.03125", DIFF),
    "rk3-k0": _cand("rk3", "0.75", "0", NOD2),
    # leapfrog with more D2 at fronts: kappa2 0.6 / 1, or the difference sensor's threshold halved
    "lf-k32-diff-k2-0.6": _cand("verlet", "0.75", "0.03125", ("0.6", "difference", "0.1")),
    "lf-k32-diff-k2-1": _cand("verlet", "0.75", "0.03125", ("1", "difference", "0.1")),
    "lf-k32-diff-s0.05": _cand("verlet", "0.75", "0.03125", ("0.3", "difference", "0.05")),
    "lf-k32-diff-k2-1.5": _cand("verlet", "0.75", "0.03125", ("1.5", "difference", "0.1")),
    "lf-k32-diff-k2-2": _cand("verlet", "0.75", "0.03125", ("2", "difference", "0.1")),
    "lf-k32-diff-s0.07": _cand("verlet", "0.75", "0.03125", ("0.3", "difference", "0.07")),
    "lf-k32-diff-k2-0.6-s0.07": _cand("verlet", "0.75", "0.03125", ("0.6", "difference", "0.07")),
    # the default of session 17 (kappa2 1.5, threshold 0.1) with a higher threshold alone: off at
    # the smooth pressure extrema of coarse fields, but also behind the rod's front
    "lf-k32-diff-k2-1.5-s0.15": _cand("verlet", "0.75", "0.03125", ("1.5", "difference", "0.15")),
    "lf-k32-diff-k2-1.5-s0.2": _cand("verlet", "0.75", "0.03125", ("1.5", "difference", "0.2")),
    # with the curvature test of D2's bonds: a stronger D2 and a lower threshold; the default is
    # kappa2 3 with the threshold 0.085 (defaults.h), between its two neighbours
    "lf-k32-diff-k2-3": _cand("verlet", "0.75", "0.03125", ("3", "difference", "0.1")),
    "lf-k32-diff-k2-3-s0.08": _cand("verlet", "0.75", "0.03125", ("3", "difference", "0.08")),
    "lf-k32-diff-k2-3-s0.085": _cand("verlet", "0.75", "0.03125", ("3", "difference", "0.085")),
    "lf-k32-diff-k2-3-s0.09": _cand("verlet", "0.75", "0.03125", ("3", "difference", "0.09")),
    # the volumetric D4 (kappaj) beside a weaker D4 on the momentum
    "lf-k32-diff-kj32": _cand("verlet", "0.75", "0.03125", DIFF, kj="0.03125"),
    "lf-k64-diff-kj32": _cand("verlet", "0.75", "0.015625", DIFF, kj="0.03125"),
    "lf-k128-diff-kj32": _cand("verlet", "0.75", "0.0078125", DIFF, kj="0.03125"),
    "lf-k64-diff-kj64": _cand("verlet", "0.75", "0.015625", DIFF, kj="0.015625"),
    "disp-lf": _cand("verlet", "0.75", "0", NOD2, "disp"),
    "disp-lf-cfl03": _cand("verlet", "0.3", "0", NOD2, "disp"),
}
# tensile only: the undamped runs the roughness ratio divides by (pF, kappa4 = kappa2 = 0), one per
# scheme/cfl of the candidates (rk3-k0 is the rk3 cfl 0.75 one)
BASELINES = {
    "base-rk2-cfl0.3": _cand("rk2", "0.3", "0", NOD2),
    "base-verlet-cfl0.75": _cand("verlet", "0.75", "0", NOD2),
    "base-verlet-cfl0.5": _cand("verlet", "0.5", "0", NOD2),
    "base-verlet-cfl0.3": _cand("verlet", "0.3", "0", NOD2),
}
BASE_OF = {
    ("rk2", "0.3"): "base-rk2-cfl0.3",
    ("verlet", "0.75"): "base-verlet-cfl0.75",
    ("verlet", "0.5"): "base-verlet-cfl0.5",
    ("verlet", "0.3"): "base-verlet-cfl0.3",
    ("rk3", "0.75"): "rk3-k0",
}
REFS = ("rk2-old", "lf-k32-diff")  # the bending n = 17 references
# the finer reference (--fine-reference): the default settings at n = 33 (every 4th point is an
# n = 9 point), to 0.40 s; its errors are keyed "<label> n=33"
# (run with the defaults of its day: kappa2 1.5, threshold 0.1, before the curvature test; D2 is
# off on the bending column either way)
FINE_REF = ("lf-k32-diff-k2-1.5", 33)
FINE_KEY = f"{FINE_REF[0]} n={FINE_REF[1]}"

CASES = ("rod1d", "cube", "bending", "twisting", "punch", "tensile", "spinning")
DECK = {
    "rod1d": "rod1d",
    "cube": "cube_lowdisp",
    "bending": "bending",
    "twisting": "twisting",
    "punch": "punch",
    "tensile": "tensile_cube",
    "spinning": "spinning_cube",
}

FULL = {
    "rod1d": {"sizes": [200, 400], "vars": {"periods": 4}},
    "cube": {"sizes": [9, 17, 33], "vars": {}},
    "bending": {"sizes": [9], "vars": {"tend": 1.0, "nhist": 10}, "t_p": 0.39, "ref_n": 17, "ref_tend": 0.40},
    "twisting": {"sizes": [9], "vars": {"tend": 0.3, "nhist": 10}},
    "punch": {"sizes": [9], "vars": {"tend": 1e-3}},
    "tensile": {"sizes": [11], "vars": {"tend": 0.01}, "window": (0.005, 0.010)},
    "spinning": {"sizes": [11], "vars": {"tend": 0.2}},
}
QUICK = {
    "rod1d": {"sizes": [50, 100], "vars": {"periods": 1}},
    "cube": {"sizes": [5, 9], "vars": {}},
    "bending": {"sizes": [5], "vars": {"tend": 0.05, "nhist": 10}, "t_p": 0.02, "ref_n": 9, "ref_tend": 0.025},
    "twisting": {"sizes": [5], "vars": {"tend": 0.02, "nhist": 10}},
    "punch": {"sizes": [5], "vars": {"tend": 1e-4}},
    "tensile": {"sizes": [5], "vars": {"tend": 1e-3}, "window": (0.0005, 0.001)},
    "spinning": {"sizes": [5], "vars": {"tend": 0.02}},
}
SIZEVAR = {"rod1d": "N", "cube": "N", "bending": "n", "twisting": "n", "punch": "ny", "tensile": "n", "spinning": "n"}

# material data of the decks, for the time step the deck computes (variable dt) -- bending only
RUBBER = {"E": 17e6, "nu": 0.45, "rho": 1100.0}
TIMEOUT = {"bending": 3600.0, "twisting": 2400.0, "cube": 2400.0}

TARGETS = {
    "bending": "energy loss <= 6 %, mean eta_p <= 0.20, min J >= 0.93, bulk pressure error <= 0.17 (against both references)",
    "tensile": "roughness ratio <= 0.6 and energy loss <= 40 %",
    "rod1d": "tip-u RMS <= 1.0 % at N = 200, overshoot <= 10 % at 200 and 400",
    "cube": "orders >= 1.9 (17 -> 33; e_v and e_P at T/8 and 3T/8) and e_v(T/8) <= 0.015 at 9^3 on the "
    "issue's scale, the exact largest |v| at T/8 (the tables divide by the amplitude, sqrt 2 times that: "
    "e_v(T/8) <= 0.0106 in them)",
    "spinning": "|E(end)/E0 - 1| <= 1 % and L drift <= 1e-12",
    "punch": "travel reached >= 8.4 mm",
    "twisting": "completes 0.3 s",
}


def deck_vars(case: str, label: str, cand: dict, size: int, extra_vars: dict) -> dict:
    """The -var list of one run: the size, the case's fixed settings, then the candidate in full."""
    v = {SIZEVAR[case]: size, **extra_vars}
    v.update(scheme=cand["scheme"], cfl=cand["cfl"], kappa4=cand["kappa4"], formulation=cand["formulation"])
    if case == "rod1d":  # the rod deck writes kappa2/sensor before ${extra}: the same values there
        v.update(kappa2=cand["kappa2"], sensor=cand["sensor"])
    if case == "cube":  # the cube deck writes kappa2 before ${extra}; its dt comes from cfl (timestep)
        v.update(kappa2=cand["kappa2"])
    v["extra"] = f"kappa2 {cand['kappa2']} sensor_form {cand['sensor_form']} sensor {cand['sensor']}"
    if cand.get("kappaj", "0") != "0":
        v["extra"] += f" kappaj {cand['kappaj']}"
    return v


# --------------------------------------------------------------------------------- run helpers

_REFUSED = re.compile(r"is not stable with scheme .*?(?:the largest stable cfl is ([-+0-9.eE]+)|no cfl is stable)")


def integrator_log(log: Path) -> dict:
    """What the log says of the integrator: the settings in force and the stability line
    (pfsph.io.parse_log), the refusal, the warnings (first five distinct)."""
    out: dict = {}
    if not log.exists():
        return out
    text = log.read_text(errors="replace")
    p = parse_log(log).get("pfsph")
    if p:
        out["settings"] = {
            k: p[k] for k in ("scheme", "dt", "dt_cp_h", "kappa4", "kappa2", "sensor_form", "sensor", "angmom")
        }
        if "max_stable_cfl" in p:
            out["stability"] = {
                "dt_omega_max": p["dt_omega_max"],
                "dt_d4_rate": p["dt_d4_rate"],
                "largest_stable_cfl": p["max_stable_cfl"],
                "d2_cap": p["d2_cap"],
            }
    m = _REFUSED.search(text)
    if m:
        out["refused"] = True
        out["largest_stable_cfl"] = float(m.group(1)) if m.group(1) else 0.0
    warns = []
    for ln in text.splitlines():
        if ln.startswith("WARNING") and ln not in warns:
            warns.append(ln)
    if warns:
        out["warnings"] = warns[:5]
        out["n_distinct_warnings"] = len(warns)
    return out


def history(path: Path) -> np.ndarray | None:
    """The fix ave/time file; a run killed mid-line leaves a short last row, which is dropped."""
    if not path.exists():
        return None
    try:
        h = read_history(path)
    except ValueError:
        rows = [ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
        ncol = max(map(len, rows)) if rows else 0
        h = np.array([[float(w) for w in r] for r in rows if len(r) == ncol]).reshape(-1, ncol)
    return h if h.size else None


def energy_record(t, E) -> dict:
    rf, emax, rise = energy_figures(t, E)
    return {
        "E0": float(E[0]),
        "E_end_over_E0": float(rf),
        "energy_loss": float(1.0 - rf),
        "max_E_over_E0_minus_1": float(emax),
        "largest_rise_over_E0": float(rise),
    }


def thermo_energy(log: Path) -> dict:
    """Energy figures from the thermo table of the last run (decks without an energy history)."""
    tabs = [t for t in read_thermo(log) if "c_e[3]" in t and len(t["Step"])] if log.exists() else []
    if not tabs:
        return {}
    tab = tabs[-1]
    rec = energy_record(tab["Time"], tab["c_e[3]"])
    rec["energy_source"] = f"thermo c_e[3], {len(tab['Step'])} rows"
    return rec


def run_case(
    case: str,
    label: str,
    cand: dict,
    size: int,
    cfg: dict,
    workroot: Path,
    extra: dict | None = None,
    role: str = "candidate",
) -> tuple[dict, Path]:
    """Run one deck in a fresh folder; the common part of every record."""
    wd = workroot / case / f"{label}_{SIZEVAR[case]}{size}"
    if wd.exists():
        for f in wd.iterdir():
            if f.is_file():
                f.unlink()
    wd.mkdir(parents=True, exist_ok=True)
    v = deck_vars(case, label, cand, size, {**cfg["vars"], **(extra or {})})
    deck = B.examples / DECK[case] / f"in.{DECK[case]}"
    rec = B.run_lmp(deck, v, wd, timeout=TIMEOUT.get(case, 1800.0))
    ilog = integrator_log(wd / "log.lammps")
    completed = rec.get("returncode") == 0 and "error" not in rec
    outcome = (
        "completed"
        if completed
        else ("refused" if ilog.get("refused") else "timeout" if rec.get("returncode") == -9 else "failed")
    )
    out = {
        "case": case,
        "candidate": label,
        "role": role,
        "size": size,
        "size_var": SIZEVAR[case],
        "settings_given": cand,
        "vars": {k: str(x) for k, x in v.items()},
        "command": rec.get("command"),
        "run_folder": str(wd.relative_to(B.root)) if wd.is_relative_to(B.root) else str(wd),
        "outcome": outcome,
        "completed": completed,
        "error": rec.get("error"),
        "returncode": rec.get("returncode"),
        "process_wall": rec.get("process_wall"),
        "loop_time": rec.get("loop_time"),
        "steps": rec.get("steps"),
        "particles": rec.get("atoms"),
        "cpu_use": rec.get("cpu_use"),
        "plugin_md5": rec.get("plugin_md5"),
        "ce15_19_end": None,
        "ce15_19_note": "not printed or recorded by the deck (its thermo/history use c_e[1..14])",
        **ilog,
    }
    return out, wd


def cost_fields(rec: dict, t_sim: float | None) -> None:
    rec["t_simulated"] = finite(t_sim)
    if rec.get("loop_time") is not None and t_sim:
        rec["loop_per_sim_unit"] = rec["loop_time"] / t_sim
        rec["wall_per_sim_unit"] = rec["process_wall"] / t_sim


# --------------------------------------------------------------------------------- the cases


def do_rod(label, cand, n, cfg, workroot):
    rec, wd = run_case("rod1d", label, cand, n, cfg, workroot)
    h = history(wd / "tip.dat")
    if h is not None and len(h) > 1:
        t, u, v = h[:, 1], h[:, 2], h[:, 3]
        rec.update(rod_errors(t, u, v))
        rec["tip_rms"] = rec.pop("rms")
        rec["periods_simulated"] = float(t[-1] / Rod().period)
        cost_fields(rec, float(t[-1]))
    rec.update(thermo_energy(wd / "log.lammps"))
    rec["minJ"], rec["minJ_note"] = None, "not printed or recorded by the deck"
    return rec


def do_cube(label, cand, n, cfg, workroot):
    rec, wd = run_case("cube", label, cand, n, cfg, workroot)
    files = sorted(glob.glob(str(wd / "cube.*.dump")))
    if files:
        errs = cube_errors_from_dumps(files, n, float(cand["cfl"]))
        rec.update(generic_phase_errors(errs))
        rec["errors_at_dumps"] = errs
        rec["error_normalisation"] = (
            "volume-weighted L2 over the particles / the amplitude: max over the particles of "
            "the exact |v| at T/4 and Frobenius |P| at 0 (pfsph.cases.LowDispersionCube.errors; "
            "records made before this normaliser divided by the exact values at that time, "
            "which makes T/8 and 3T/8 errors sqrt(2) larger)"
        )
        steps = max(int(Path(f).name.split(".")[1]) for f in files)
        cost_fields(rec, steps * LowDispersionCube().step_size(n, float(cand["cfl"]))[1])
        for f in files:  # the dumps are large; the errors are kept
            Path(f).unlink()
    rec.update(thermo_energy(wd / "log.lammps"))
    rec["minJ"], rec["minJ_note"] = None, "not printed or recorded by the deck"
    return rec


def deck_dt(cfl: float, n: int, hratio: float = 1.3, mat=RUBBER) -> float:
    """The deck's variable dt of in.bending (cfl hratio dx / c_p)."""
    E, nu, rho = mat["E"], mat["nu"], mat["rho"]
    cp = math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) / rho)
    return cfl * hratio * (1.0 / (n - 1)) / cp


def dump_plan(dt: float, t_p: float, tdump: float = 0.05) -> dict:
    """A dump interval (steps) that divides the step nearest t_p, as near tdump as possible (between
    tdump/2 and 2 tdump); the deck's interval is round(tdump/dt), so tdump = interval * dt."""
    base = t_p / dt
    for S in sorted(
        {math.floor(base), math.ceil(base), math.floor(base) - 1, math.ceil(base) + 1}, key=lambda s: abs(s - base)
    ):
        divs = [d for d in range(1, S + 1) if S % d == 0 and 0.5 * tdump <= d * dt <= 2.0 * tdump]
        if divs:
            d = min(divs, key=lambda d: abs(d * dt - tdump))
            return {"step": S, "interval": d, "tdump": repr(d * dt), "t_step": S * dt}
    return {"step": round(base), "interval": round(base), "tdump": repr(round(base) * dt), "t_step": round(base) * dt}


def tagged_frames(wd: Path, steps: set[int]) -> dict[int, dict]:
    """{step: {id-sorted columns}} of the dump frames at the given steps (step 0 for the reference positions)."""
    out = {}
    f = wd / "dump.bending"
    if not f.exists():
        return out
    for fr in read_frames(f):
        if fr.timestep in steps:
            out[fr.timestep] = fr.sorted("id").as_dict()
    return out


def dump_eta(path: Path, dims: int, t_of_step=None, window=None) -> dict:
    """shepard_eta of every dump frame after step 0 (reference lattice from step 0): mean eta_p, and the
    fixed-normaliser mean; with window only the frames in it."""
    if not path.exists():
        return {}
    X, rows = None, []
    for fr in read_frames(path):
        d = fr.sorted("id")
        if X is None:
            X = d.take(["x", "y", "z"][:dims])
            continue
        if window is not None and t_of_step is not None:
            tt = t_of_step(fr.timestep)
            if not (window[0] - 1e-12 <= tt <= window[1] + 1e-12):
                continue
        rows.append(shepard_eta(X, d.col("pressure")))
    if not rows:
        return {}
    a = np.array(rows)
    return {
        "eta_p_dump_mean": float(np.nanmean(a[:, 0])),
        "eta_p_dump_fixed": float(a[:, 1].mean() / a[:, 2].mean()),
        "eta_p_dump_frames": len(a),
    }


def history_common(rec, h, tcol, Ecol, Jcol, first_det, window=None):
    t, E = h[:, tcol], h[:, Ecol]
    rec.update(energy_record(t, E))
    rec["energy_source"] = f"history total energy, {len(t)} rows"
    rec["minJ"] = float(h[:, Jcol].min())
    rec["t_minJ"] = float(t[np.argmin(h[:, Jcol])])
    rec["t_end_history"] = float(t[-1])
    det = plugin_detectors(h, first_det)
    if det:
        rec["eta_p_hist_mean"] = float(det["eta_p"])
        rec["cN_hist_mean"] = float(det["c_N"])
        rec["rough_fixed_hist_mean"] = float(det["rough_fixed"])
    if window is not None:
        dw = plugin_detectors(h, first_det, t, window)
        if dw:
            rec["eta_p_hist_window"] = float(dw["eta_p"])
            rec["cN_detector_window"] = float(dw["c_N"])
    return t


def do_bending(label, cand, n, cfg, workroot, role="candidate", tend=None):
    dt = deck_dt(float(cand["cfl"]), n)
    plan = dump_plan(dt, cfg["t_p"], min(0.05, cfg["t_p"] / 4))
    extra = {"tdump": plan["tdump"]}
    if tend is not None:
        extra["tend"] = tend
    rec, wd = run_case("bending", label, cand, n, cfg, workroot, extra, role)
    rec["pressure_dump"] = {**plan, "t_target": cfg["t_p"]}
    dt_run = (rec.get("settings") or {}).get("dt")
    if dt_run:
        rec["pressure_dump"]["t_step_run"] = plan["step"] * dt_run
    h = history(wd / "tip.dat")
    if h is not None and len(h) > 1:
        t = history_common(rec, h, 1, 4, 5, 10)
        ux = h[:, 6]
        k = int(np.argmax(np.abs(ux)))
        rec["tip_ux_peak"], rec["t_tip_ux_peak"] = float(ux[k]), float(t[k])
        cost_fields(rec, float(t[-1]))
        rec.update(dump_eta(wd / "dump.bending", 3))
    return rec


def bulk_pressure_error(rec: dict, ref: dict, zmin: float = 1.0) -> dict | None:
    """Relative L2 error of the pressure over the particles with reference Z > zmin, at the shared
    reference points of the run and the reference (matched on the reference's lattice)."""
    wd, wr = B.root / rec["run_folder"], B.root / ref["run_folder"]
    sc, sr = rec["pressure_dump"]["step"], ref["pressure_dump"]["step"]
    fc, fr = tagged_frames(wd, {0, sc}), tagged_frames(wr, {0, sr})
    if sc not in fc or sr not in fr or 0 not in fc or 0 not in fr:
        return None
    dxr = 1.0 / (ref["size"] - 1)

    def keys(f0):
        X = np.column_stack([f0["x"] + 0.5, f0["y"] + 0.5, f0["z"]]) / dxr
        k = np.rint(X).astype(np.int64)
        return k, np.abs(X - k).max(), f0["z"]

    kc, offc, Zc = keys(fc[0])
    kr, offr, _ = keys(fr[0])
    if offc > 1e-6 or offr > 1e-6:
        return {"error": f"the lattices do not nest (offsets {offc:.3g}, {offr:.3g} of the reference spacing)"}
    index = {tuple(k): i for i, k in enumerate(kr)}
    sel = [(i, index.get(tuple(k))) for i, k in enumerate(kc) if Zc[i] > zmin + 1e-9]
    miss = sum(j is None for _, j in sel)
    pairs = np.array([(i, j) for i, j in sel if j is not None])
    pc, pr = fc[sc]["pressure"][pairs[:, 0]], fr[sr]["pressure"][pairs[:, 1]]
    tc = rec["pressure_dump"].get("t_step_run", rec["pressure_dump"]["t_step"])
    tr = ref["pressure_dump"].get("t_step_run", ref["pressure_dump"]["t_step"])
    return {
        "rel_L2": float(np.linalg.norm(pc - pr) / np.linalg.norm(pr)),
        "points": len(pairs),
        "unmatched": miss,
        "t_run": tc,
        "t_ref": tr,
        "ref_plugin_md5": ref.get("plugin_md5"),
    }


def do_twisting(label, cand, n, cfg, workroot):
    rec, wd = run_case("twisting", label, cand, n, cfg, workroot)
    h = history(wd / "twist.dat")
    if h is not None and len(h) > 1:
        t = history_common(rec, h, 1, 4, 5, 12)
        theta = np.unwrap(np.arctan2(h[:, 7], h[:, 6])) - np.arctan2(h[0, 7], h[0, 6])
        k = int(np.argmax(np.abs(theta)))
        rec["twist_peak"], rec["t_twist_peak"] = float(theta[k]), float(t[k])
        rec["failure_time"] = None if rec["completed"] else float(t[-1])
        cost_fields(rec, float(t[-1]))
        rec.update(dump_eta(wd / "dump.twisting", 3))
    return rec


def do_punch(label, cand, n, cfg, workroot, vpunch=10.0):
    rec, wd = run_case("punch", label, cand, n, cfg, workroot)
    h = history(wd / "punch.dat")
    if h is not None and len(h) > 1:
        t, E, minJ, travel = h[:, 1], h[:, 4], h[:, 5], h[:, 6]
        W = punch_work(h, vpunch)  # (the plane's particle counted by its share, as in E)
        scale = E[0] + W[-1]
        rec.update(
            E0=float(E[0]),
            punch_work=float(W[-1]),
            E_end_over_E0_plus_W=float(E[-1] / scale),
            energy_loss=float(1.0 - E[-1] / scale),
            budget_residual_max=float((E - E[0] - W).max() / scale),
            energy_source="history total energy and the punch work c_e[15] of the history",
        )
        rec["travel_reached_mm"] = float(1e3 * travel[-1])
        rec["minJ"] = float(minJ.min())
        rec["t_end_history"] = float(t[-1])
        at5 = np.nonzero(travel >= 5e-3 - 1e-12)[0]
        rec["minJ_at_5mm"] = float(minJ[: at5[0] + 1].min()) if len(at5) else None
        rec["minJ_at_5mm_note"] = "min J over the run up to 5 mm of travel (None: 5 mm not reached)"
        det = plugin_detectors(h, 10)
        if det:
            rec["eta_p_hist_mean"], rec["cN_hist_mean"] = float(det["eta_p"]), float(det["c_N"])
        cost_fields(rec, float(t[-1]))
        rec.update(dump_eta(wd / "dump.punch", 2))
    return rec


def do_tensile(label, cand, n, cfg, workroot, role="candidate"):
    rec, wd = run_case("tensile", label, cand, n, cfg, workroot, role=role)
    h = history(wd / "tensile.dat")
    if h is not None and len(h) > 1:
        w = cfg["window"]
        t = history_common(rec, h, 1, 4, 5, 10, window=w)
        inw = (t >= w[0]) & (t <= w[1])
        rec["cN_window"] = float(h[inw, 9].mean()) if inw.any() else None
        rec["window"] = list(w)
        rec["window_reached"] = bool(t[-1] >= w[1] * (1 - 1e-9))
        cost_fields(rec, float(t[-1]))
        dt = t[-1] / h[-1, 0]
        ew = dump_eta(wd / "dump.tensile_cube", 3, lambda s: s * dt, w)
        rec.update({k.replace("dump", "dump_window"): x for k, x in ew.items()})
    return rec


def do_spinning(label, cand, n, cfg, workroot):
    rec, wd = run_case("spinning", label, cand, n, cfg, workroot)
    h = history(wd / "spin.dat")
    if h is not None and len(h) > 1:
        t = history_common(rec, h, 1, 4, 5, 14)
        rec["energy_change"] = rec["E_end_over_E0"] - 1.0
        L = h[:, 9:12]
        dL = np.linalg.norm(L - L[0], axis=1) / np.linalg.norm(L[0])
        rec["L_drift_max"], rec["L_drift_end"] = float(dL.max()), float(dL[-1])
        cost_fields(rec, float(t[-1]))
    return rec


RUNNERS = {
    "rod1d": do_rod,
    "cube": do_cube,
    "bending": do_bending,
    "twisting": do_twisting,
    "punch": do_punch,
    "tensile": do_tensile,
    "spinning": do_spinning,
}


# --------------------------------------------------------------------------------- evaluation


def key(r: dict) -> str:
    return f"{r['case']}|{r['candidate']}|{r['size']}"


def find(recs, case, cand, size=None, role=None):
    for r in recs:
        if (
            r["case"] == case
            and r["candidate"] == cand
            and (size is None or r["size"] == size)
            and (role is None or r.get("role") == role)
        ):
            return r
    return None


def postprocess(recs: list[dict], cfgs: dict) -> None:
    """The figures that need more than one run: bending pressure errors against the references,
    tensile roughness ratios, cube orders."""
    for r in recs:
        # (the n = 17 references get their distance from the finer one, in the same column)
        is_ref17 = r.get("role") == "reference" and r["size"] == cfgs["bending"]["ref_n"]
        if r["case"] == "bending" and (r.get("role") == "candidate" or is_ref17):
            # recomputed where both dumps are at hand; otherwise the value computed when they were
            # is kept (run folders are not versioned: a fresh checkout has none of them)
            prev = r.get("bulk_pressure_error") or {}
            r["bulk_pressure_error"] = {}
            refs = []
            if not is_ref17:
                refs = [(ref, find(recs, "bending", ref, cfgs["bending"]["ref_n"], role="reference")) for ref in REFS]
            fine = find(recs, "bending", FINE_REF[0], FINE_REF[1], role="reference")
            if fine is not None or prev.get(FINE_KEY):
                refs.append((FINE_KEY, fine))
            for ref, rr in refs:
                have = rr is not None and all((B.root / x["run_folder"] / "dump.bending").exists() for x in (r, rr))
                if not have and prev.get(ref):
                    r["bulk_pressure_error"][ref] = prev[ref]
                elif rr is None:
                    r["bulk_pressure_error"][ref] = {"error": "no reference run"}
                elif not r.get("completed") and not (B.root / r["run_folder"] / "dump.bending").exists():
                    r["bulk_pressure_error"][ref] = None
                else:
                    try:
                        r["bulk_pressure_error"][ref] = bulk_pressure_error(r, rr)
                    except Exception as e:  # noqa: BLE001 - recorded
                        r["bulk_pressure_error"][ref] = {"error": f"{type(e).__name__}: {e}"}
        if r["case"] == "tensile":
            base = BASE_OF.get((r["settings_given"]["scheme"], r["settings_given"]["cfl"]))
            rb = find(recs, "tensile", base, r["size"]) if base else None
            r["roughness_base"] = base
            if r["settings_given"]["formulation"] != "pF":
                r["roughness_base_note"] = "the pF undamped run of the same scheme and cfl"
            if rb is not None and rb.get("eta_p_hist_window") and r.get("eta_p_hist_window") is not None:
                r["roughness_ratio"] = r["eta_p_hist_window"] / rb["eta_p_hist_window"]
                if rb.get("eta_p_dump_window_mean") and r.get("eta_p_dump_window_mean") is not None:
                    r["roughness_ratio_dump"] = r["eta_p_dump_window_mean"] / rb["eta_p_dump_window_mean"]
            else:
                r["roughness_ratio"] = None
                r["roughness_ratio_note"] = (
                    f"base run {base} " + ("missing" if rb is None else rb["outcome"])
                    if base
                    else "no undamped run of this scheme/cfl"
                )
    sizes = cfgs["cube"]["sizes"]
    if len(sizes) >= 2:
        a, b = sizes[-2], sizes[-1]
        for r in recs:
            if r["case"] == "cube" and r["size"] == b:
                ra = find(recs, "cube", r["candidate"], a)
                o = {}
                for q in ("e_v_T8", "e_P_T8", "e_v_3T8", "e_P_3T8"):
                    if ra and finite(ra.get(q)) and finite(r.get(q)) and r[q] > 0:
                        o[q] = math.log(ra[q] / r[q]) / math.log((b - 1) / (a - 1))
                r["orders"] = {"from": a, "to": b, **o}


def targets(recs: list[dict], cfgs: dict) -> dict:
    """Which candidates meet each case's targets (None: not measurable for that candidate)."""
    out: dict = {}
    cands = sorted({r["candidate"] for r in recs if r.get("role") == "candidate"}, key=order_key)

    def get(case, c, size=None):
        return find(recs, case, c, size, role="candidate")

    for c in cands:
        res = {}
        r = get("bending", c)
        if r:
            pe = r.get("bulk_pressure_error") or {}
            errs = [(pe.get(ref) or {}).get("rel_L2") for ref in REFS]
            ok = r.get("completed") and all(e is not None for e in errs)
            res["bending"] = (
                bool(
                    ok
                    and r["energy_loss"] <= 0.06
                    and r.get("eta_p_hist_mean", 9) <= 0.20
                    and r["minJ"] >= 0.93
                    and max(errs) <= 0.17
                )
                if ok
                else False
            )
        r = get("tensile", c)
        if r:
            rr = r.get("roughness_ratio")
            res["tensile"] = (
                bool(r.get("completed") and rr is not None and rr <= 0.6 and r["energy_loss"] <= 0.40)
                if r.get("completed") and rr is not None
                else (False if not r.get("completed") else None)
            )
        s = cfgs["rod1d"]["sizes"]
        rs = [get("rod1d", c, n) for n in s]
        if all(rs):
            if all(x.get("completed") and x.get("tip_rms") is not None for x in rs):
                res["rod1d"] = bool(rs[0]["tip_rms"] <= 0.010 and all(x["overshoot"] <= 0.10 for x in rs))
            else:
                res["rod1d"] = False
        s = cfgs["cube"]["sizes"]
        r33, r9 = get("cube", c, s[-1]), get("cube", c, s[0])
        if r33 and r9:
            o = r33.get("orders") or {}
            vals = [o.get(q) for q in ("e_v_T8", "e_P_T8", "e_v_3T8", "e_P_3T8")]
            if all(v is not None for v in vals) and r9.get("e_v_T8") is not None:
                # the target's scale is the exact |v| at T/8, amplitude / sqrt 2 (LowDispersionCube.errors)
                res["cube"] = bool(min(vals) >= 1.9 and r9["e_v_T8"] * math.sqrt(2.0) <= 0.015)
            else:
                res["cube"] = False
        r = get("spinning", c)
        if r:
            res["spinning"] = (
                bool(r.get("completed") and abs(r["energy_change"]) <= 0.01 and r["L_drift_max"] <= 1e-12)
                if r.get("completed")
                else False
            )
        r = get("punch", c)
        if r:
            res["punch"] = bool(r.get("travel_reached_mm") is not None and r["travel_reached_mm"] >= 8.4)
        r = get("twisting", c)
        if r:
            res["twisting"] = bool(r.get("completed"))
        out[c] = res
    return out


def order_key(label: str) -> int:
    names = list(CANDIDATES) + list(BASELINES)
    return names.index(label) if label in names else len(names)


# --------------------------------------------------------------------------------- output


def fmt(x, spec=".3g", pct=False):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if pct:
        return f"{100 * x:{spec}} %"
    return f"{x:{spec}}"


def status(r):
    if r is None:
        return "not run"
    if r["outcome"] == "refused":
        return f"refused (max cfl {r.get('largest_stable_cfl', float('nan')):.3g})"
    if r["outcome"] != "completed":
        return r["outcome"]
    return "ok"


def pe(r, ref):
    return ((r.get("bulk_pressure_error") or {}).get(ref) or {}).get("rel_L2") if r else None


# per case: the table's columns (header, function of the record)
def columns(case, cfgs):
    cost = ("Loop s / sim s", lambda r: fmt(r.get("loop_per_sim_unit"), ".4g"))
    wall = ("wall s", lambda r: fmt(r.get("process_wall"), ".1f"))
    st = ("outcome", status)
    if case == "bending":
        return [
            st,
            ("E loss", lambda r: fmt(r.get("energy_loss"), ".2f", True)),
            ("max E/E0−1", lambda r: fmt(r.get("max_E_over_E0_minus_1"), ".2g")),
            ("η_p hist", lambda r: fmt(r.get("eta_p_hist_mean"), ".3f")),
            ("η_p dump", lambda r: fmt(r.get("eta_p_dump_mean"), ".3f")),
            ("min J", lambda r: fmt(r.get("minJ"), ".4f")),
            ("tip ux peak (m)", lambda r: fmt(r.get("tip_ux_peak"), ".4f")),
            ("at t (s)", lambda r: fmt(r.get("t_tip_ux_peak"), ".3f")),
            ("p err vs rk2-old", lambda r: fmt(pe(r, "rk2-old"), ".3f")),
            ("p err vs lf-k32-diff", lambda r: fmt(pe(r, "lf-k32-diff"), ".3f")),
            ("p err vs n=33", lambda r: fmt(pe(r, FINE_KEY), ".3f")),
            cost,
            wall,
        ]
    if case == "twisting":
        return [
            st,
            ("failure t (s)", lambda r: fmt(r.get("failure_time"), ".4f")),
            ("E loss", lambda r: fmt(r.get("energy_loss"), ".2f", True)),
            ("max E/E0−1", lambda r: fmt(r.get("max_E_over_E0_minus_1"), ".2g")),
            ("min J", lambda r: fmt(r.get("minJ"), ".4f")),
            ("twist peak (rad)", lambda r: fmt(r.get("twist_peak"), ".4f")),
            ("η_p hist", lambda r: fmt(r.get("eta_p_hist_mean"), ".3f")),
            ("η_p dump", lambda r: fmt(r.get("eta_p_dump_mean"), ".3f")),
            cost,
            wall,
        ]
    if case == "punch":
        return [
            st,
            ("travel (mm)", lambda r: fmt(r.get("travel_reached_mm"), ".3f")),
            ("min J to 5 mm", lambda r: fmt(r.get("minJ_at_5mm"), ".4f")),
            ("min J", lambda r: fmt(r.get("minJ"), ".4f")),
            ("E_end/(E0+W)", lambda r: fmt(r.get("E_end_over_E0_plus_W"), ".4f")),
            ("budget resid max", lambda r: fmt(r.get("budget_residual_max"), ".2g")),
            ("η_p hist", lambda r: fmt(r.get("eta_p_hist_mean"), ".3f")),
            ("η_p dump", lambda r: fmt(r.get("eta_p_dump_mean"), ".3f")),
            cost,
            wall,
        ]
    if case == "tensile":
        return [
            st,
            ("E loss", lambda r: fmt(r.get("energy_loss"), ".2f", True)),
            ("max E/E0−1", lambda r: fmt(r.get("max_E_over_E0_minus_1"), ".2g")),
            ("min J", lambda r: fmt(r.get("minJ"), ".4f")),
            ("η_p 5–10 ms", lambda r: fmt(r.get("eta_p_hist_window"), ".3f")),
            ("base", lambda r: r.get("roughness_base") or "–"),
            ("rough. ratio", lambda r: fmt(r.get("roughness_ratio"), ".3f")),
            ("ratio (dumps)", lambda r: fmt(r.get("roughness_ratio_dump"), ".3f")),
            ("c_N 5–10 ms", lambda r: fmt(r.get("cN_window"), ".3g")),
            cost,
            wall,
        ]
    if case == "spinning":
        return [
            st,
            ("E(end)/E0−1", lambda r: fmt(r.get("energy_change"), ".3g")),
            ("max E/E0−1", lambda r: fmt(r.get("max_E_over_E0_minus_1"), ".2g")),
            ("L drift max", lambda r: fmt(r.get("L_drift_max"), ".2e")),
            ("min J", lambda r: fmt(r.get("minJ"), ".4f")),
            cost,
            wall,
        ]
    return []


def write_summary(path: Path, recs: list[dict], cfgs: dict, meta: dict) -> None:
    tg = targets(recs, cfgs)
    cands = [c for c in sorted({r["candidate"] for r in recs if r.get("role") == "candidate"}, key=order_key)]
    L = ["# Dissipation study: the records of benchmarks/dissipation.py", ""]
    md5s = sorted({r.get("plugin_md5") or "?" for r in recs})
    L += [
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} from {len(recs)} records of `results/dissipation.json`; "
        f"plugin md5 {', '.join(md5s)}; git {meta.get('git_head')}; {meta.get('cpu_model')}, "
        f"{meta.get('cpus')} CPUs, runs {meta.get('jobs')} at a time (so the costs include the other run's load).",
        "",
        "Candidates (every one given in full on the command line):",
        "",
        "| label | scheme | cfl | κ4 | κ2 | sensor | formulation |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cands + [b for b in BASELINES if any(r["candidate"] == b for r in recs)]:
        d = {**CANDIDATES, **BASELINES}[c]
        sens = f"{d['sensor_form']} {d['sensor']}" if d["kappa2"] != "0" else "(unused)"
        L.append(f"| {c} | {d['scheme']} | {d['cfl']} | {d['kappa4']} | {d['kappa2']} | {sens} | {d['formulation']} |")
    L += [
        "",
        "Cost: LAMMPS Loop time per simulated second (the whole loop: integrator, history compute, dumps). "
        "'refused': the integrator's setup refused the cfl (ERROR with the largest stable cfl).",
        "",
    ]

    def table(case, rows, cols):
        L.append("| candidate | " + " | ".join(h for h, _ in cols) + " |")
        L.append("|---" * (len(cols) + 1) + "|")
        for name, r in rows:
            L.append(f"| {name} | " + " | ".join(f(r) if r else "not run" for _, f in cols) + " |")
        L.append("")

    for case in CASES:
        crecs = [r for r in recs if r["case"] == case]
        if not crecs:
            continue
        L += [f"## {case}", "", f"Targets: {TARGETS[case]}.", ""]
        if case == "rod1d":
            s = cfgs["rod1d"]["sizes"]
            cols = [("outcome", lambda rr: " / ".join(status(x) for x in rr))]
            for n in s:
                cols += [
                    (
                        f"RMS {n}",
                        lambda rr, n=n: fmt(
                            (find(rr, "rod1d", rr[0]["candidate"], n) or {}).get("tip_rms"), ".3f", True
                        ),
                    ),
                    (
                        f"overshoot {n}",
                        lambda rr, n=n: fmt(
                            (find(rr, "rod1d", rr[0]["candidate"], n) or {}).get("overshoot"), ".1f", True
                        ),
                    ),
                    (
                        f"period err {n}",
                        lambda rr, n=n: fmt(
                            (find(rr, "rod1d", rr[0]["candidate"], n) or {}).get("period_error"), "+.3f", True
                        ),
                    ),
                    (
                        f"E loss {n}",
                        lambda rr, n=n: fmt(
                            (find(rr, "rod1d", rr[0]["candidate"], n) or {}).get("energy_loss"), ".2f", True
                        ),
                    ),
                    (
                        f"Loop s/sim ms {n}",
                        lambda rr, n=n: fmt(
                            1e-3
                            * ((find(rr, "rod1d", rr[0]["candidate"], n) or {}).get("loop_per_sim_unit") or math.nan),
                            ".3g",
                        ),
                    ),
                ]
            rows = []
            for c in cands:
                rr = [find(crecs, "rod1d", c, n) for n in s]
                rows.append((c, [x for x in rr if x] or None))
            table(case, rows, cols)
        elif case == "cube":
            s = cfgs["cube"]["sizes"]
            cols = [("outcome", lambda rr: " / ".join(status(x) for x in rr))]
            for n in s:
                for q, tag in (
                    ("e_v_T8", "e_v T/8"),
                    ("e_P_T8", "e_P T/8"),
                    ("e_v_3T8", "e_v 3T/8"),
                    ("e_P_3T8", "e_P 3T/8"),
                ):
                    cols.append(
                        (
                            f"{tag} {n}³",
                            lambda rr, n=n, q=q: fmt((find(rr, "cube", rr[0]["candidate"], n) or {}).get(q), ".3g"),
                        )
                    )
            for q, tag in (
                ("e_v_T8", "ord e_v T/8"),
                ("e_P_T8", "ord e_P T/8"),
                ("e_v_3T8", "ord e_v 3T/8"),
                ("e_P_3T8", "ord e_P 3T/8"),
            ):
                cols.append(
                    (
                        tag,
                        lambda rr, q=q, nb=s[-1]: fmt(
                            ((find(rr, "cube", rr[0]["candidate"], nb) or {}).get("orders") or {}).get(q), ".2f"
                        ),
                    )
                )
            cols.append(
                (
                    f"Loop s {s[-1]}³",
                    lambda rr, nb=s[-1]: fmt((find(rr, "cube", rr[0]["candidate"], nb) or {}).get("loop_time"), ".3g"),
                )
            )
            rows = [(c, [x for x in (find(crecs, "cube", c, n) for n in s) if x] or None) for c in cands]
            table(case, rows, cols)
        else:
            cols = columns(case, cfgs)
            rows = [(c, find(crecs, case, c, role="candidate")) for c in cands]
            rows += [(f"{b} (base)", find(crecs, case, b)) for b in BASELINES if find(crecs, case, b)]
            if case == "bending":
                rows += [
                    (
                        f"{c} n={cfgs['bending']['ref_n']} ref. to {cfgs['bending']['ref_tend']} s",
                        find(crecs, case, c, cfgs["bending"]["ref_n"], role="reference"),
                    )
                    for c in REFS
                    if find(crecs, case, c, cfgs["bending"]["ref_n"], role="reference")
                ]
                fine = find(crecs, case, FINE_REF[0], FINE_REF[1], role="reference")
                if fine:
                    rows.append((f"{FINE_KEY} ref. to {cfgs['bending']['ref_tend']} s", fine))
            table(case, rows, cols)
        met = [c for c in cands if tg.get(c, {}).get(case)]
        L.append(f"**Meet the targets:** {', '.join(met) if met else 'none'}.")
        L.append("")
        L.append(paragraph(case, crecs, cands, cfgs))
        L.append("")
    L += [
        "## Targets met, per candidate",
        "",
        "| candidate | " + " | ".join(CASES) + " |",
        "|---" * (len(CASES) + 1) + "|",
    ]
    for c in cands:
        L.append(
            f"| {c} | "
            + " | ".join(fmt(tg.get(c, {}).get(k)) if tg.get(c, {}).get(k) is not None else "–" for k in CASES)
            + " |"
        )
    L.append("")
    notes = meta.get("notes") or []
    if notes:
        L += ["## Notes", ""] + [f"* {n}" for n in notes] + [""]
    path.write_text("\n".join(L))


def paragraph(case, crecs, cands, cfgs) -> str:
    """Plain facts of a case from its numbers."""
    cr = [r for r in crecs if r.get("role") == "candidate"]
    refused = sorted({r["candidate"] for r in cr if r["outcome"] == "refused"}, key=order_key)
    failed = sorted(
        {
            f"{r['candidate']} ({r['outcome']}{', ' + r['size_var'] + '=' + str(r['size']) if case in ('rod1d', 'cube') else ''})"
            for r in cr
            if r["outcome"] in ("failed", "timeout")
        }
    )
    s = []
    if refused:
        s.append(f"Refused at setup: {', '.join(refused)}.")
    if failed:
        s.append(f"Failed during the run: {', '.join(failed)}.")

    def rng(field, sel=None, f=".3g", pct=False, size=None):
        vals = [
            (r[field], r["candidate"])
            for r in cr
            if finite(r.get(field)) is not None and (size is None or r["size"] == size) and (sel is None or sel(r))
        ]
        if not vals:
            return None
        lo, hi = min(vals), max(vals)
        return f"{fmt(lo[0], f, pct)} ({lo[1]}) to {fmt(hi[0], f, pct)} ({hi[1]})"

    if case == "rod1d":
        n0 = cfgs["rod1d"]["sizes"][0]
        for fld, name, f in (
            ("tip_rms", "tip-u RMS", ".3f"),
            ("overshoot", "overshoot", ".1f"),
            ("energy_loss", "energy loss", ".2f"),
        ):
            x = rng(fld, f=f, pct=True, size=n0)
            if x:
                s.append(f"At N = {n0} the {name} ranges from {x}.")
    elif case == "cube":
        n1 = cfgs["cube"]["sizes"][-1]
        x = rng("e_P_T8", size=n1)
        if x:
            s.append(f"e_P(T/8) at {n1}³ ranges from {x}.")
        ords = [
            (min(v for k, v in (r.get("orders") or {}).items() if k.startswith("e_")), r["candidate"])
            for r in cr
            if r["size"] == n1 and any(k.startswith("e_") for k in (r.get("orders") or {}))
        ]
        if ords:
            s.append(
                f"The smallest of the four 17→33 orders ranges from {min(ords)[0]:.2f} ({min(ords)[1]}) to "
                f"{max(ords)[0]:.2f} ({max(ords)[1]})."
            )
    elif case == "bending":
        x = rng("energy_loss", lambda r: r["completed"], ".2f", True)
        if x:
            s.append(f"Energy loss over 1 s: {x}.")
        for ref in REFS:
            vals = [(pe(r, ref), r["candidate"]) for r in cr if pe(r, ref) is not None]
            if vals:
                s.append(
                    f"Bulk pressure error against the {ref} reference: {min(vals)[0]:.3f} ({min(vals)[1]}) to "
                    f"{max(vals)[0]:.3f} ({max(vals)[1]})."
                )
        x = rng("eta_p_hist_mean", lambda r: r["completed"], ".3f")
        if x:
            s.append(f"Mean η_p (history): {x}.")
    elif case == "twisting":
        ok = [r["candidate"] for r in cr if r["completed"]]
        s.append(f"{len(ok)} of {len(cr)} runs complete 0.3 s.")
        x = rng("energy_loss", lambda r: r["completed"], ".2f", True)
        if x:
            s.append(f"Energy loss of the completed runs: {x}.")
    elif case == "punch":
        x = rng("travel_reached_mm", f=".3f")
        if x:
            s.append(f"Travel reached (mm): {x}.")
        fin = [r["candidate"] for r in cr if r["completed"]]
        if fin:
            s.append(f"Run to the end time ({cfgs['punch']['vars']['tend']:g} s) without stopping: {', '.join(fin)}.")
    elif case == "tensile":
        x = rng("roughness_ratio")
        if x:
            s.append(f"Roughness ratio: {x}.")
        x = rng("energy_loss", lambda r: r["completed"], ".1f", True)
        if x:
            s.append(f"Energy loss over 10 ms: {x}.")
    elif case == "spinning":
        x = rng("energy_change", lambda r: r["completed"], ".3g")
        if x:
            s.append(f"E(end)/E0 − 1: {x}.")
        x = rng("L_drift_max", lambda r: r["completed"], ".2e")
        if x:
            s.append(f"Largest relative L drift: {x}.")
    return " ".join(s)


def figures(recs: list[dict], cfgs: dict, outdir: Path, prefix: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    out = []
    sz = cfgs

    def panel(ax, pts, ylabel, title, norm, logy=True, markers=None):
        """pts: (label, x, y, loss, marker)."""
        good = [p for p in pts if finite(p[1]) is not None and finite(p[2]) is not None]
        for lab, x, y, loss, mk in good:
            ax.scatter(
                [x],
                [y],
                c=[loss if finite(loss) is not None else np.nan],
                cmap="viridis",
                norm=norm,
                marker=mk,
                s=55,
                edgecolors="k",
                linewidths=0.5,
                plotnonfinite=True,
            )
            ax.annotate(lab, (x, y), textcoords="offset points", xytext=(4, 3), fontsize=6.5)
        # the Pareto front of each marker group (smaller cost and smaller y)
        for mk in sorted({p[4] for p in good}):
            g = sorted((p[1], p[2]) for p in good if p[4] == mk and (not logy or p[2] > 0))
            front, best = [], math.inf
            for x, y in g:
                if y < best:
                    front.append((x, y))
                    best = y
            if len(front) > 1:
                ax.step(*zip(*front), where="post", color="0.5", lw=0.8, ls="--")
        ax.set_xscale("log")
        if logy and good and all(p[2] > 0 for p in good):
            ax.set_yscale("log")
        ax.set_xlabel("cost: Loop time per simulated second (s/s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        return good

    def finish(fig, axes, case, norm, notes):
        sm = plt.cm.ScalarMappable(norm=norm, cmap="viridis")
        fig.colorbar(sm, ax=axes, label="energy loss 1 − E_end/E0" + (" (E0 + punch work)" if case == "punch" else ""))
        if notes:
            fig.text(0.01, 0.01, "\n".join(notes), fontsize=7, va="bottom")
        p = outdir / f"{prefix}_{case}.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        out.append(p)

    for case in CASES:
        cr = [r for r in recs if r["case"] == case and r.get("role") == "candidate"]
        if not cr:
            continue
        losses = [r.get("energy_loss") for r in cr if finite(r.get("energy_loss")) is not None]
        norm = Normalize(vmin=min(losses + [0.0]), vmax=max(losses + [1e-3]))
        notes = []
        bad = [
            f"{r['candidate']}{' ' + r['size_var'] + str(r['size']) if case in ('rod1d', 'cube') else ''}: {status(r)}"
            for r in cr
            if r["outcome"] != "completed"
        ]
        if bad:
            notes.append("not plotted: " + "; ".join(bad))
        if case == "rod1d":
            n0, n1 = sz["rod1d"]["sizes"][0], sz["rod1d"]["sizes"][-1]
            fig, axes = plt.subplots(1, 2, figsize=(13, 5.6))
            for ax, fld, name in (
                (axes[0], "tip_rms", "tip-u RMS (fraction of the amplitude)"),
                (axes[1], "overshoot", "velocity overshoot (fraction of v0)"),
            ):
                pts = [
                    (
                        r["candidate"],
                        r.get("loop_per_sim_unit"),
                        r.get(fld),
                        r.get("energy_loss"),
                        "o" if r["size"] == n0 else "s",
                    )
                    for r in cr
                    if r["completed"]
                ]
                panel(ax, pts, name, f"rod1d, circles N = {n0}, squares N = {n1}", norm)
            fig.subplots_adjust(bottom=0.2, right=0.86, wspace=0.35)
            finish(fig, list(axes), case, norm, notes)
        elif case == "cube":
            s = sz["cube"]["sizes"]
            fig, ax = plt.subplots(figsize=(8.5, 5.8))
            mks = {s[-2]: "o", s[-1]: "s"}
            pts = [
                (r["candidate"], r.get("loop_per_sim_unit"), r.get("e_P_T8"), r.get("energy_loss"), mks[r["size"]])
                for r in cr
                if r["completed"] and r["size"] in mks
            ]
            panel(
                ax,
                pts,
                "e_P at T/8 (relative L2 / max |P_exact|)",
                f"cube_lowdisp e_P(T/8): circles {s[-2]}³, squares {s[-1]}³",
                norm,
            )
            fig.subplots_adjust(bottom=0.2, right=0.82)
            finish(fig, ax, case, norm, notes)
        else:
            fig, ax = plt.subplots(figsize=(8.5, 5.8))
            if case == "bending":
                pts = [
                    (r["candidate"], r.get("loop_per_sim_unit"), pe(r, "rk2-old"), r.get("energy_loss"), "o")
                    for r in cr
                    if r["completed"]
                ]
                panel(
                    ax, pts, "bulk pressure error at 0.39 s vs rk2-old n=17 (rel. L2, Z > 1 m)", "bending n = 9", norm
                )
            elif case == "twisting":
                pts = [
                    (r["candidate"], r.get("loop_per_sim_unit"), r.get("energy_loss"), r.get("energy_loss"), "o")
                    for r in cr
                    if r["completed"]
                ]
                panel(ax, pts, "energy loss 1 − E(0.3 s)/E0", "twisting n = 9 (completed runs)", norm, logy=False)
            elif case == "spinning":
                pts = [
                    (r["candidate"], r.get("loop_per_sim_unit"), r.get("energy_change"), r.get("energy_loss"), "o")
                    for r in cr
                    if r["completed"]
                ]
                panel(ax, pts, "energy change E(end)/E0 − 1", "spinning cube n = 11", norm, logy=False)
                ax.axhline(0.0, color="k", lw=0.6)
            elif case == "punch":
                pts = [
                    (
                        r["candidate"],
                        r.get("loop_per_sim_unit"),
                        r.get("travel_reached_mm"),
                        r.get("energy_loss"),
                        "o" if r["completed"] else "X",
                    )
                    for r in cr
                    if r.get("travel_reached_mm") is not None
                ]
                panel(
                    ax,
                    pts,
                    "punch travel reached (mm; higher is better)",
                    "punch to 10 mm (x: stopped early; front line not meaningful here)",
                    norm,
                    logy=False,
                )
                notes = [n for n in notes if "failed" not in n] or notes
            elif case == "tensile":
                pts = [
                    (r["candidate"], r.get("loop_per_sim_unit"), r.get("roughness_ratio"), r.get("energy_loss"), "o")
                    for r in cr
                    if r["completed"]
                ]
                panel(
                    ax,
                    pts,
                    "roughness ratio: mean η_p(5–10 ms) / that of the κ = 0 run",
                    "tensile cube n = 11",
                    norm,
                    logy=False,
                )
            fig.subplots_adjust(bottom=0.2, right=0.82)
            finish(fig, ax, case, norm, notes)
    return out


# --------------------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    ap.add_argument("--candidates", nargs="+", choices=list(CANDIDATES), default=list(CANDIDATES))
    ap.add_argument("-j", "--jobs", type=int, default=2, help="runs at a time (default 2 = the cores)")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test); results in the work folder")
    ap.add_argument("--report", action="store_true", help="no runs: figures and tables from the JSON")
    ap.add_argument(
        "--fine-reference",
        action="store_true",
        help=f"also run the bending reference {FINE_REF[0]} at n = {FINE_REF[1]} (~15 min on one core)",
    )
    ap.add_argument("--no-references", action="store_true", help="bending: keep the stored n = 17 references")
    ap.add_argument("--plugin", help="pfsphplugin.so to pin (default: a copy of the installed one)")
    a = ap.parse_args(argv)
    cfgs = QUICK if a.quick else FULL
    workroot = B.work / ("dissipation_quick" if a.quick else "dissipation")
    outdir = workroot / "results" if a.quick else B.results
    outdir.mkdir(parents=True, exist_ok=True)
    jpath = outdir / "dissipation.json"
    old = json.loads(jpath.read_text()) if jpath.exists() else {"records": [], "machine": {}}
    recs: dict[str, dict] = {key(r) + "|" + r.get("role", "candidate"): r for r in old.get("records", [])}
    meta = dict(old.get("machine") or {})
    t_start = time.time()
    if not a.report:
        meta = B.machine()
        meta["pinned_plugin"] = B.pin_plugin(a.plugin)
        meta["jobs"] = a.jobs
        print(f"pinned plugin md5 {meta['pinned_plugin']['md5']} (installed now: {meta['plugin_md5']})", flush=True)
        tasks = []  # (priority, case, label, cand, size, role)
        if "bending" in a.cases:
            n = cfgs["bending"]["ref_n"]
            if not a.no_references:
                for ref in REFS:
                    tasks.append((1e12, "bending", ref, CANDIDATES[ref], n, "reference"))
            if a.fine_reference and not a.quick:
                tasks.append((2e12, "bending", FINE_REF[0], CANDIDATES[FINE_REF[0]], FINE_REF[1], "reference"))
        for case in a.cases:
            labels = list(a.candidates)
            if case == "tensile":
                need = {
                    BASE_OF[(CANDIDATES[c]["scheme"], CANDIDATES[c]["cfl"])]
                    for c in a.candidates
                    if (CANDIDATES[c]["scheme"], CANDIDATES[c]["cfl"]) in BASE_OF
                }
                labels += sorted(b for b in need if b in BASELINES)
                if "rk3-k0" in need and "rk3-k0" not in labels:
                    labels.append("rk3-k0")
                    print("tensile: rk3-k0 added (the undamped run of rk3 cfl 0.75)", flush=True)
            for lab in labels:
                cand = {**CANDIDATES, **BASELINES}[lab]
                for size in cfgs[case]["sizes"]:
                    # rough cost so the longest runs start first
                    c = {"rk2": 2, "rk3": 3, "verlet": 1}[cand["scheme"]] / float(cand["cfl"])
                    dim = 1 if case == "rod1d" else 2 if case == "punch" else 3
                    w = {"bending": 1e4, "twisting": 3e3, "cube": 1.0}.get(case, 1.0)
                    tasks.append((c * size ** (dim + 1) * w, case, lab, cand, size, "candidate"))
        tasks.sort(key=lambda t: -t[0])
        print(f"{len(tasks)} runs, {a.jobs} at a time, in {workroot}", flush=True)
        lock = threading.Lock()
        done = [0]

        def work(t):
            _, case, lab, cand, size, role = t
            fn = RUNNERS[case]
            if case == "bending":
                r = fn(
                    lab,
                    cand,
                    size,
                    cfgs[case],
                    workroot,
                    role=role,
                    tend=cfgs["bending"]["ref_tend"] if role == "reference" else None,
                )
            elif case == "tensile":
                r = fn(lab, cand, size, cfgs[case], workroot, role="baseline" if lab in BASELINES else role)
            else:
                r = fn(lab, cand, size, cfgs[case], workroot)
            with lock:
                done[0] += 1
                extra = f" ({r['error'][:110]})" if r.get("error") else ""
                print(
                    f"[{done[0]}/{len(tasks)}] {case} {lab} {r['size_var']}={size} {role}: {r['outcome']}"
                    f" loop {fmt(r.get('loop_time'), '.1f')} s, wall {fmt(r.get('process_wall'), '.1f')} s{extra}",
                    flush=True,
                )
            return r

        with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
            futs = [ex.submit(work, t) for t in tasks]
            for f in as_completed(futs):
                r = f.result()
                recs[key(r) + "|" + r["role"]] = r
        meta["installed_plugin_md5_at_end"] = B.machine()["plugin_md5"]
        meta["study_wall_s"] = time.time() - t_start
        meta["invocation"] = " ".join(["benchmarks/dissipation.py", *(argv if argv is not None else sys.argv[1:])])
    allrecs = sorted(recs.values(), key=lambda r: (CASES.index(r["case"]), order_key(r["candidate"]), r["size"]))
    postprocess(allrecs, cfgs)
    md5s = sorted({r.get("plugin_md5") or "?" for r in allrecs})
    meta["notes"] = [
        "c_e[15..19] (W_ext, D4/D2 energy, projection work, E − E0 − W_ext) are not printed or recorded by any example "
        "deck, so they are not in these records.",
        "bending: the dump interval is chosen so that a frame falls on the step nearest 0.39 s (record "
        "pressure_dump); the run's and the reference's frame times differ by at most half a step of each.",
        "tensile: the roughness ratio divides the history detector's mean η_p (c_e[11]) over 5–10 ms by that "
        "of the κ4 = κ2 = 0 pF run of the same scheme and cfl; 'ratio (dumps)' uses shepard_eta of the dumps.",
    ]
    if len(md5s) > 1:
        meta["notes"].append(f"records from more than one plugin build: {', '.join(md5s)}")
    write_json(
        jpath,
        {
            "machine": meta,
            "plugin_md5s": md5s,
            "targets": targets(allrecs, cfgs),
            "target_text": TARGETS,
            "records": allrecs,
        },
    )
    print("wrote", jpath)
    for p in figures(allrecs, cfgs, outdir, "dissipation"):
        print("wrote", p)
    sp = outdir / "dissipation_summary.md"
    write_summary(sp, allrecs, cfgs, meta)
    print("wrote", sp)
    print(f"total {time.time() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
