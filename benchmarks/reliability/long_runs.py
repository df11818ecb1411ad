#!/usr/bin/env python3
"""Long-run reliability check (a script, not a test): the tensile cube and the spinning cube of
examples/ for many steps (100000 by default), reporting

* stability: the run reached the requested step count without an ERROR, min J > 0, all finite;
* energy: the total energy c_e[3] must be non-increasing (JST only removes energy); the largest
  step-to-step increase, relative to the initial energy, is reported with a tolerance;
* momentum: for the free spinning cube the linear momentum and the angular momentum about the
  origin (conserved to round-off by the projection); for the clamped tensile cube momentum is not
  conserved (the clamp reacts) and only its range is reported;
* wall time (total, and LAMMPS's Loop time).

Results: benchmarks/results/long_runs_<case>_<steps>.json.  Run directories under
benchmarks/work/long_runs/.

    .venv/bin/python benchmarks/reliability/long_runs.py                 # 100000 steps (long)
    .venv/bin/python benchmarks/reliability/long_runs.py --steps 2000    # quick check
    .venv/bin/python benchmarks/reliability/long_runs.py --case spinning_cube --n 9 --np 2 --cfl 0.1
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

from pfsph.benchlib import Bench
from pfsph.io import error_lines, loops, read_history
from pfsph.run import MPI_ENV, run

B = Bench.of(__file__)
EXAMPLES = B.examples
RESULTS = B.bench / "results"
WORK = B.bench / "work" / "long_runs"

# material constants of the decks (for the time step, to turn a step count into an end time)
CASES = {
    "tensile_cube": dict(
        E=21e9,
        nu=0.3,
        rho=7000.0,
        hist="tensile.dat",
        cols=["t", "ke", "se", "etot", "minJ", "uz", "pmax", "pmin", "cN", "eta_p", "c_N", "hourglass", "eta_p_fixed"],
    ),
    "spinning_cube": dict(
        E=17e6,
        nu=0.45,
        rho=1100.0,
        hist="spin.dat",
        cols=[
            "t",
            "ke",
            "se",
            "etot",
            "minJ",
            "px",
            "py",
            "pz",
            "Lx",
            "Ly",
            "Lz",
            "pmax",
            "pmin",
            "eta_p",
            "c_N",
            "hourglass",
            "eta_p_fixed",
        ],
    ),
}


def dt_of(case, n, cfl, hratio=1.3):
    c = CASES[case]
    E, nu, rho = c["E"], c["nu"], c["rho"]
    cp = math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) / rho)
    return cfl * hratio * (1.0 / (n - 1)) / cp


def read_hist(path, cols):
    h = read_history(path)[:, 1:]  # drop the TimeStep column
    return {name: h[:, k].tolist() for k, name in enumerate(cols)}, len(h)


def run_case(case, steps, n, cfl, np_, timeout, energy_tol):
    dt = dt_of(case, n, cfl)
    # the deck runs ceil(tend/dt) steps: aim at the middle of the step so that rounding cannot add one
    tend = (steps - 0.5) * dt
    nhist = max(1, steps // 2000)
    wd = WORK / f"{case}_{steps}"
    wd.mkdir(parents=True, exist_ok=True)
    v = {
        "n": n,
        "tend": repr(tend),
        "cfl": cfl,
        "nhist": nhist,
        "nthermo": 20,
        "tdump": repr(tend * 2),
        "dumpfile": "dump.long",
    }
    p = run(EXAMPLES / case / f"in.{case}", np=np_, vars=v, cwd=wd, env=MPI_ENV, timeout=timeout, log="log.lammps")
    rc, out, timed_out, wall, cmd = p.returncode, p.output, p.timed_out, p.wall, p.cmd
    errors = error_lines(out)
    warnings = sorted({ln for ln in out.splitlines() if ln.startswith("WARNING")})
    m = loops(out)
    loop_time, done_steps, natoms = (m[-1].time, m[-1].steps, m[-1].atoms) if m else (None, None, None)

    res = dict(
        case=case,
        requested_steps=steps,
        steps=done_steps,
        natoms=natoms,
        n=n,
        cfl=cfl,
        np=np_,
        dt=dt,
        t_end=tend,
        history_interval=nhist,
        returncode=rc,
        timed_out=timed_out,
        errors=errors,
        warnings=warnings,
        wall_time_s=wall,
        loop_time_s=loop_time,
        steps_per_s=(done_steps / loop_time if loop_time else None),
        command=" ".join(cmd),
        workdir=str(wd),
    )
    hist_path = wd / CASES[case]["hist"]
    if hist_path.is_file():
        h, nrows = read_hist(hist_path, CASES[case]["cols"])
        finite = all(math.isfinite(x) for col in h.values() for x in col)
        E = h["etot"]
        E0 = E[0]
        incs = [b - a for a, b in zip(E, E[1:])]
        max_inc = max(incs) if incs else 0.0
        res["history_rows"] = nrows
        res["finite"] = finite
        res["min_J"] = min(h["minJ"])
        res["energy"] = dict(
            initial=E0,
            final=E[-1],
            relative_change=(E[-1] - E0) / abs(E0),
            max_step_increase_relative=max_inc / abs(E0),
            tolerance=energy_tol,
            non_increasing=max_inc <= energy_tol * abs(E0),
            n_increases_above_tol=sum(1 for d in incs if d > energy_tol * abs(E0)),
        )
        if case == "spinning_cube":
            L0 = h["Lz"][0]
            p_scale = abs(L0) / 0.5  # |p| scale: L / (half the cube's size)
            res["momentum"] = dict(
                conserved_expected=True,
                max_abs_linear=max(max(abs(x) for x in h[c]) for c in ("px", "py", "pz")),
                max_abs_linear_relative=max(max(abs(x) for x in h[c]) for c in ("px", "py", "pz")) / p_scale,
                Lz_initial=L0,
                Lz_final=h["Lz"][-1],
                Lz_max_relative_drift=max(abs(x - L0) for x in h["Lz"]) / abs(L0),
                Lxy_max_relative=max(max(abs(x) for x in h[c]) for c in ("Lx", "Ly")) / abs(L0),
            )
            res["momentum"]["conserved"] = (
                res["momentum"]["Lz_max_relative_drift"] < 1e-10 and res["momentum"]["max_abs_linear_relative"] < 1e-10
            )
        else:
            res["momentum"] = dict(
                conserved_expected=False, note="clamped base: the clamp's reaction changes the momentum"
            )
    res["stable"] = bool(
        rc == 0 and not errors and done_steps == steps and res.get("finite", False) and res.get("min_J", 0) > 0
    )
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=100000)
    ap.add_argument("--case", choices=sorted(CASES) + ["all"], default="all")
    ap.add_argument("--n", type=int, default=7, help="particles per edge (default 7 -> 343)")
    ap.add_argument("--cfl", type=float, default=0.3)
    ap.add_argument("--np", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=None, help="seconds per run (default: 0.05 s per step + 60)")
    ap.add_argument(
        "--energy-tol",
        type=float,
        default=1e-12,
        help="allowed step-to-step rise of the total energy, relative to the initial energy",
    )
    a = ap.parse_args(argv)
    timeout = a.timeout or 60 + 0.05 * a.steps
    RESULTS.mkdir(parents=True, exist_ok=True)
    cases = sorted(CASES) if a.case == "all" else [a.case]
    summary = []
    for case in cases:
        res = run_case(case, a.steps, a.n, a.cfl, a.np, timeout, a.energy_tol)
        res["machine"] = dict(host=platform.node(), python=sys.version.split()[0], cpus=os.cpu_count())
        res["date"] = time.strftime("%Y-%m-%d %H:%M:%S")
        out = RESULTS / f"long_runs_{case}_{a.steps}.json"
        out.write_text(json.dumps(res, indent=1))
        summary.append((case, out, res))
        e = res.get("energy", {})
        mom = res.get("momentum", {})
        print(
            f"{case}: stable={res['stable']} steps={res['steps']}/{a.steps} natoms={res['natoms']} "
            f"wall={res['wall_time_s']:.1f}s minJ={res.get('min_J')} "
            f"dE/E0={e.get('relative_change')} max rise={e.get('max_step_increase_relative')} "
            f"non_increasing={e.get('non_increasing')} momentum_conserved={mom.get('conserved', 'n/a')} -> {out}"
        )
        for ln in res["errors"][:3]:
            print("   ", ln)
    return 0 if all(r["stable"] for _, _, r in summary) else 1


if __name__ == "__main__":
    sys.exit(main())
