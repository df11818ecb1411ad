"""Two builds of the plugin (or two settings of one build) against each other on the bending
column: microseconds per particle-step of the same deck (benchmarks/decks/bending_pfsph.in, 1
rank), A and B alternating inside every pair of runs (A B, then B A), so that both see the same
background load.

    .venv/bin/python benchmarks/ab_builds.py --a OLD/pfsphplugin.so --b NEW/pfsphplugin.so \
        [--pairs 5] [--steps9 300] [--steps17 60] [--sizes 9 17] [--out results/ab_builds.json]
    .venv/bin/python benchmarks/ab_builds.py --a PLUGIN --avars scheme=verlet \
        --bvars scheme=verlet formulation=disp kappa4=0 kappa2=0 [--deck examples/bending/in.bending \
        --vars tend=1.0 --steps9 0]          # two settings of one build (--b defaults to --a);
                                             # --steps9 0: the deck's own run length
    .venv/bin/python benchmarks/ab_builds.py --a PLUGIN --bnp 2 ...   # 1 rank against 2: speed-up A/B

Cost with several ranks is the wall-clock Loop time / (steps x particles).

Cost = LAMMPS Loop time / (steps x particles); one step is a full TVD-RK2 step.  Reported per
size: the median and the minimum cost of each build over the pairs, the median of the per-pair
ratios B / A and the ratio of the minima (the least disturbed runs: on a shared machine the
noise only ever adds time).
Both plugins run in the lammps wheel of the running venv (pfsph.run.pin_plugin).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from pfsph import run as _run
from pfsph.benchlib import Bench, write_json
from pfsph.io import loops

B = Bench.of(__file__)
PARTICLES = {9: 3969, 17: 28033}


def cost(plugin: _run.Pinned, n: int, steps: int, workdir: Path, deck: Path, extra: dict, np: int = 1) -> float:
    r = _run.run(
        deck,
        np=np,
        vars={"n": n, **({"nsteps": steps} if steps > 0 else {}), **extra},
        cwd=workdir,
        env=_run.MPI_ENV,
        timeout=1800,
        log="log.lammps",
        screen="none",
        pinned=plugin,
    )
    if r.returncode != 0:
        raise SystemExit(f"ab_builds: run failed ({plugin.source}, n {n}):\n{r.output[-2000:]}")
    loop = loops(workdir / "log.lammps")[-1]
    return 1e6 * loop.time / (loop.steps * loop.atoms)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", required=True, help="pfsphplugin.so of build A (the reference)")
    ap.add_argument("--b", default=None, help="pfsphplugin.so of build B (default: A's)")
    ap.add_argument("--avars", nargs="*", default=[], metavar="NAME=VALUE", help="-var settings of the A runs")
    ap.add_argument("--bvars", nargs="*", default=[], metavar="NAME=VALUE", help="-var settings of the B runs")
    ap.add_argument("--vars", nargs="*", default=[], metavar="NAME=VALUE", help="-var settings of both")
    ap.add_argument("--deck", type=Path, default=B.decks / "bending_pfsph.in")
    ap.add_argument("--anp", type=int, default=1, help="MPI ranks of the A runs")
    ap.add_argument("--bnp", type=int, default=1, help="MPI ranks of the B runs (B/A < 1: the speed-up is A/B)")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--steps9", type=int, default=300)
    ap.add_argument("--steps17", type=int, default=60)
    ap.add_argument("--sizes", type=int, nargs="+", default=[9, 17])
    ap.add_argument("--out", type=Path, default=B.results / "ab_builds.json")
    a = ap.parse_args(argv)
    a.b = a.b or a.a

    def pairs(items):
        return dict(s.split("=", 1) for s in items)

    extra = {"A": {**pairs(a.vars), **pairs(a.avars)}, "B": {**pairs(a.vars), **pairs(a.bvars)}}
    tmp = Path(tempfile.mkdtemp(prefix="pfsph_ab_"))
    pins = {
        "A": _run.pin_plugin(tmp / "plugins", a.a, potentials=B.root / "potentials"),
        "B": _run.pin_plugin(tmp / "plugins", a.b, potentials=B.root / "potentials"),
    }
    out = {
        "machine": B.machine(),
        "A": pins["A"].record(),
        "B": pins["B"].record(),
        "deck": str(a.deck.resolve().relative_to(B.root)) if a.deck.resolve().is_relative_to(B.root) else str(a.deck),
        "vars": extra,
        "ranks": {"A": a.anp, "B": a.bnp},
        "sizes": {},
    }
    for n in a.sizes:
        steps = a.steps9 if n == 9 else a.steps17
        costs = {"A": [], "B": []}
        for k in range(a.pairs):
            for label in "AB" if k % 2 == 0 else "BA":
                wd = tmp / f"n{n}_{k}_{label}"
                np_ = a.anp if label == "A" else a.bnp
                costs[label].append(cost(pins[label], n, steps, wd, a.deck, extra[label], np_))
        ratios = [b / x for x, b in zip(costs["A"], costs["B"])]
        rec = {
            "particles": PARTICLES.get(n),
            "steps": steps,
            "us_per_particle_step": costs,
            "median": {k: statistics.median(v) for k, v in costs.items()},
            "min": {k: min(v) for k, v in costs.items()},
            "ratio_B_over_A": ratios,
            "median_ratio": statistics.median(ratios),
        }
        out["sizes"][str(n)] = rec
        print(
            f"n {n} ({rec['particles']} particles, {steps} steps): A {rec['median']['A']:.3f} us, "
            f"B {rec['median']['B']:.3f} us per particle-step (medians); B/A median of the pairs "
            f"{rec['median_ratio']:.4f}, of the minima {rec['min']['B'] / rec['min']['A']:.4f} "
            f"(pairs {', '.join(f'{r:.3f}' for r in ratios)})",
            flush=True,
        )
    write_json(a.out, out)
    print(f"ab_builds: wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
