"""How fast each CPU of this machine is, and what that does to a 2-rank speed-up.

A 2-rank run waits for its slower rank at every halo exchange and reduction, so on a machine whose
CPUs run at different speeds (a shared virtual machine: the host gives each virtual CPU its own
share of time) the speed-up over 1 rank is at most 2 t_fast / t_slow, whatever the code does.  This
script measures that: the same 1-rank run pinned to each CPU in turn (the child inherits the
affinity), an unpinned 1-rank run and a 2-rank run, in rounds, alternating the order.  (The bound
holds only while the speeds hold; on a shared host they change between runs, so a round's
2 t_fast / t_slow is an indication, not a limit.)

    .venv/bin/python benchmarks/core_speed.py [--rounds 5] [--steps 600] [--n 9] [--scheme verlet]
                                              [--out results/core_speed.json]

Deck: benchmarks/decks/bending_pfsph.in (the 9 x 9 x 49 bending column by default), no dumps,
Loop time per particle-step.  Reported per round and as medians: the pinned times, their ratio
slow / fast, the 2-rank speed-up over the unpinned 1-rank run and the bound 2 t_fast / t_slow of
the same round.  About 2 minutes with the defaults.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from pfsph import run as _run
from pfsph.benchlib import Bench, write_json

B = Bench.of(__file__)


def cost(variables: dict, wd: Path, nprocs: int = 1, cpu: int | None = None) -> float:
    """Loop time per particle-step (µs) of one run, pinned to one CPU if cpu is given."""
    every = os.sched_getaffinity(0)
    try:
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
        rec = B.run_lmp(B.decks / "bending_pfsph.in", variables, wd, nprocs=nprocs, timeout=900)
    finally:
        os.sched_setaffinity(0, every)
    if rec.get("returncode") != 0:
        raise SystemExit(f"core_speed: the run failed ({wd}): {rec.get('error')}")
    return 1e6 * rec["loop_time"] / (rec["steps"] * rec["atoms"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--n", type=int, default=9)
    ap.add_argument("--scheme", default="verlet", choices=["verlet", "rk2", "rk3"])
    ap.add_argument("--out", type=Path, default=B.results / "core_speed.json")
    a = ap.parse_args(argv)
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        print("core_speed: needs at least 2 CPUs", file=sys.stderr)
        return 2
    cpus = cpus[:2]
    B.pinned = _run.pin_plugin(
        Path(tempfile.mkdtemp(prefix="pfsph_cores_")) / "plugin", None, potentials=B.root / "potentials"
    )
    variables = {"n": a.n, "nsteps": a.steps, "scheme": a.scheme}
    rounds = []
    for k in range(a.rounds):
        wd = Path(tempfile.mkdtemp(prefix=f"pfsph_cores_{k}_"))
        order = cpus if k % 2 == 0 else cpus[::-1]
        t = {f"cpu{c}": cost(variables, wd / f"cpu{c}", cpu=c) for c in order}
        t["unpinned"] = cost(variables, wd / "unpinned")
        t["two_ranks"] = cost(variables, wd / "two", nprocs=2)
        fast, slow = min(t[f"cpu{c}"] for c in cpus), max(t[f"cpu{c}"] for c in cpus)
        t["slow_over_fast"] = slow / fast
        t["speedup"] = t["unpinned"] / t["two_ranks"]
        t["speedup_bound"] = 2.0 * fast / slow
        rounds.append(t)
        print(
            f"round {k}: "
            + ", ".join(f"cpu{c} {t[f'cpu{c}']:.3g}" for c in cpus)
            + f" µs; unpinned {t['unpinned']:.3g}; "
            f"2 ranks {t['two_ranks']:.3g} µs per particle-step; slow/fast {t['slow_over_fast']:.3f}; "
            f"2-rank speed-up {t['speedup']:.3f} (bound 2 t_fast/t_slow {t['speedup_bound']:.3f})",
            flush=True,
        )
    med = {key: statistics.median(r[key] for r in rounds) for key in rounds[0]}
    print(
        f"medians: slow/fast {med['slow_over_fast']:.3f}, 2-rank speed-up {med['speedup']:.3f}, "
        f"bound {med['speedup_bound']:.3f}"
    )
    write_json(
        a.out,
        {
            "machine": B.machine(),
            "deck": "benchmarks/decks/bending_pfsph.in",
            "variables": variables,
            "cpus": cpus,
            "rounds": rounds,
            "medians": med,
            "reproduce": ".venv/bin/python benchmarks/core_speed.py " + " ".join(argv or sys.argv[1:]),
        },
    )
    print("core_speed: wrote", a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
