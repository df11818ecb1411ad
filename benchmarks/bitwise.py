"""Bitwise fingerprints of trajectories: the hashes of the final x, v and F of every example deck
at its test size (both formulations), of the bending column for 0.04 s (leapfrog and rk3), of
the punch at the example's resolution (5 mm of travel), and of the spinning cube under rk3 (the
projection's exact last stage), on
1 rank, 2 ranks and 1 rank x 2 OpenMP threads (pair_style pfsph/omp).

A behaviour-preserving change must leave every hash unchanged.  Run it with the old and the new
build (each installed in its own virtual environment) and compare:

    python benchmarks/bitwise.py --venv /path/to/old/.venv --out old.json
    python benchmarks/bitwise.py --venv .venv --out new.json
    python benchmarks/bitwise.py --compare old.json new.json

Rows are matched by reference position; each hash is the SHA-256 of the float64 bytes of the
array in that order.

The runs on 2 ranks split the box along its last axis (z in 3D, y in 2D: `processors 1 1 *` or
`processors 1 * 1` ahead of the deck).  create_atoms numbers the atoms of each rank after those
of the ranks before it, looping over that axis outermost, so this split gives every atom the ID
it has on one rank; the bond sums run in ID order, so a rank-invariant build then gives the same
hashes on 1 rank, 2 ranks and 2 threads.  Every record is checked for that (the list of runs
whose three configurations disagree is printed, and makes the exit status 1), besides the
comparison of two records.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from pfsph.benchlib import Bench
from pfsph.cases import BASELINE  # the reduced sizes of the example tests
from pfsph.cases import EXAMPLE_SIZES as SMALL
from pfsph.io import loops, read_dump
from pfsph.run import MPI_ENV, run

EXAMPLES = Bench.of(__file__).examples
# 0.0402 s of the 3969-particle column (200 steps of rk2 at cfl 0.3 when it was the default; 80 of
# the leapfrog, 120 of rk3 now)
BENDING200 = {"n": 9, "tend": 0.0402, "tdump": 1.0}
# the punch at the example's resolution (25 x 9, split in y on 2 ranks), the example's 5 mm of
# travel: its symmetry plane, sticking punch and clamped base
PUNCH9 = {"ny": 9, "tend": 5e-4, "tdump": 1.0}
# the example deck of each run name that is not an example's own
DECK_OF = {"bending200": "bending", "punch9": "punch"}

WRAPPER = """\
processors      {grid}
include         {deck}
compute         bitref all pfsph/atom x0 y0 z0
run             0 post no
write_dump      all custom final.dump id x y z vx vy vz c_bitref[1] c_bitref[2] c_bitref[3] &
                f_PFSPH_STATE[1] f_PFSPH_STATE[2] f_PFSPH_STATE[3] f_PFSPH_STATE[4] f_PFSPH_STATE[5] &
                f_PFSPH_STATE[6] f_PFSPH_STATE[7] f_PFSPH_STATE[8] f_PFSPH_STATE[9] &
                modify sort id format float %.17g
"""

# (ranks, OpenMP threads of pair_style pfsph/omp; 0 = pair_style pfsph)
CONFIGS = {"np1": (1, 0), "np2": (2, 0), "omp2": (1, 2)}


def runs() -> list[tuple[str, str, dict]]:
    out = []
    for case, small in SMALL.items():
        out.append((case, "pF-JST", dict(small)))
        out.append((case, "disp", dict(small, **BASELINE)))
    out.append(("bending200", "pF-JST", dict(BENDING200)))
    out.append(("bending200", "pF-rk3", dict(BENDING200, scheme="rk3")))
    out.append(("punch9", "pF-JST", dict(PUNCH9)))
    # a free body under rk3: the projection's last stage with the torque target (RK3_LAST)
    out.append(("spinning_cube", "pF-rk3", dict(SMALL["spinning_cube"], scheme="rk3")))
    return out


def read_final(path: Path) -> dict:
    fr = read_dump(path)[0]
    n, data = fr.natoms, fr.data
    c = {name: k for k, name in enumerate(fr.columns)}
    X = data[:, [c["c_bitref[1]"], c["c_bitref[2]"], c["c_bitref[3]"]]]
    order = np.lexsort((X[:, 2], X[:, 1], X[:, 0]))
    pick = lambda names: np.ascontiguousarray(data[order][:, [c[k] for k in names]])  # noqa: E731
    arrays = {
        "x": pick(["x", "y", "z"]),
        "v": pick(["vx", "vy", "vz"]),
        "F": pick([f"f_PFSPH_STATE[{k}]" for k in range(1, 10)]),
    }
    return {k: hashlib.sha256(a.tobytes()).hexdigest()[:16] for k, a in arrays.items()} | {"natoms": n}


def one(venv: Path | None, case: str, method: str, vars_: dict, config: str, store: str | None = None) -> dict:
    ranks, threads = CONFIGS[config]
    deck_case = DECK_OF.get(case, case)
    with tempfile.TemporaryDirectory(prefix="pfsph_bitwise_") as wd:
        wd = Path(wd)
        path = EXAMPLES / deck_case / f"in.{deck_case}"
        # split along the axis create_atoms loops over outermost (the IDs of one rank)
        grid = "1 * 1" if re.search(r"^dimension\s+2\b", path.read_text(), re.M) else "1 1 *"
        if store:
            # the example's deck with 'store STORE' on its pair_style line
            text = re.sub(r"^(pair_style\s+pfsph\S*[^#\n]*)", rf"\1 store {store}", path.read_text(), flags=re.M)
            path = wd / f"in.{deck_case}"
            path.write_text(text)
        deck = WRAPPER.format(grid=grid, deck=path)
        rc = run(
            deck,
            np=ranks,
            vars=vars_,
            cwd=wd,
            venv=venv,
            env=MPI_ENV,
            omp_threads=threads,
            timeout=900,
            log="log.lammps",
            screen="none",
            deck_name="in.wrap",
        ).returncode
        log = (wd / "log.lammps").read_text(errors="replace") if (wd / "log.lammps").exists() else ""
        if rc != 0 or not (wd / "final.dump").exists():
            return {"error": f"rc {rc}: " + "\n".join(ln for ln in log.splitlines() if "ERROR" in ln)[-500:]}
        return read_final(wd / "final.dump") | {"steps": max(lp.steps for lp in loops(log))}


def variant_mismatches(rec: dict) -> list[str]:
    """The runs (case/method) whose configurations (1 rank, 2 ranks, 2 threads) do not share
    their hashes of x, v and F."""
    groups: dict[str, list[tuple]] = {}
    for key, r in rec.items():
        run_, _, _cfg = key.rpartition("/")
        groups.setdefault(run_, []).append(tuple(r.get(k) for k in ("x", "v", "F")))
    return sorted(k for k, hashes in groups.items() if len(set(hashes)) > 1)


def report_invariance(rec: dict, name: str) -> bool:
    bad = variant_mismatches(rec)
    nruns = len({k.rpartition("/")[0] for k in rec})
    print(f"{name}: {nruns - len(bad)} of {nruns} runs identical on 1 rank, 2 ranks and 2 threads")
    for k in bad:
        print(f"  differs between {', '.join(sorted(CONFIGS))}: {k}")
    return not bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--venv",
        type=Path,
        default=None,
        help="virtual environment with lmp and mpirun (default: the running python's)",
    )
    ap.add_argument("--out", type=Path, help="JSON file for the hashes")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("OLD", "NEW"), help="compare two hash files")
    ap.add_argument("-j", type=int, default=2, help="runs at a time")
    ap.add_argument("--store", choices=["full", "lean"], help="pair_style pfsph store keyword (default: the decks')")
    a = ap.parse_args()
    if a.compare:
        old, new = (json.loads(p.read_text()) for p in a.compare)
        bad = [k for k in old if old[k] != new.get(k)]
        missing = [k for k in new if k not in old]
        for k in sorted(old):
            mark = "same" if old[k] == new.get(k) else "DIFFERENT"
            print(f"{k:36s} {mark:9s} x {old[k].get('x', '-')} v {old[k].get('v', '-')} F {old[k].get('F', '-')}")
        print(
            f"{len(old) - len(bad)} of {len(old)} runs bitwise identical"
            + (f"; only in NEW: {missing}" if missing else "")
        )
        invariant = report_invariance(new, str(a.compare[1]))
        return 1 if bad or not invariant else 0
    jobs = [(c, m, v, cfg) for c, m, v in runs() for cfg in CONFIGS]
    with ThreadPoolExecutor(a.j) as ex:
        res = list(ex.map(lambda j: one(a.venv.resolve() if a.venv else None, *j, store=a.store), jobs))
    out = {f"{c}/{m}/{cfg}": r for (c, m, _, cfg), r in zip(jobs, res)}
    errors = {k: r for k, r in out.items() if "error" in r}
    text = json.dumps(out, indent=1, sort_keys=True)
    if a.out:
        a.out.write_text(text + "\n")
    else:
        print(text)
    for k, r in errors.items():
        print(f"{k}: {r['error']}", file=sys.stderr)
    invariant = report_invariance(out, str(a.out) if a.out else "this build")
    return 1 if errors or not invariant else 0


if __name__ == "__main__":
    sys.exit(main())
