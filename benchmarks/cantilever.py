"""Slender members: the first bending period of a steel cantilever against Euler-Bernoulli beam
theory, by particles across the section, for the default p-F settings and the classical
baseline (disp + leapfrog, no dissipation), with the damping per period.

    .venv/bin/python benchmarks/cantilever.py [--sizes 3 4 5 6] [--periods 3]

Runs examples/cantilever/in.cantilever (1 m long, 0.1 m square section) in run folders under
benchmarks/work/cantilever/ with one pinned plugin build, one run at a time, and evaluates each
with the example's analyse.py: T1/T_EB, the logarithmic decrement per period and the energy lost
per period.  Writes results/cantilever.json and results/cantilever.png.  Euler-Bernoulli
neglects shear and rotary inertia: for h/L = 0.1 Timoshenko's beam has a period about 0.6 %
longer, so T1/T_EB converges to about 1.006, not 1.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys

import numpy as np

from pfsph.benchlib import Bench, write_json
from pfsph.cases import BASELINE

B = Bench.of(__file__)
DECK = B.examples / "cantilever" / "in.cantilever"
METHODS = {"pF (defaults)": {}, "disp (baseline)": dict(BASELINE)}


def _analysis():
    spec = importlib.util.spec_from_file_location("cantilever_analyse", B.examples / "cantilever" / "analyse.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", type=int, default=[3, 4, 5, 6])
    ap.add_argument("--periods", type=float, default=3.0)
    ap.add_argument("--replot", action="store_true", help="redo the orders and the figure from results/cantilever.json")
    a = ap.parse_args(argv)
    if a.replot:
        old = json.loads((B.results / "cantilever.json").read_text())
        return report(old["records"], old["machine"], old["pinned"], a.sizes)
    an = _analysis()
    machine, pinned = B.machine(), B.pin_plugin()
    recs = []
    for label, extra in METHODS.items():
        for n in a.sizes:
            wd = B.work / "cantilever" / f"{'pF' if label.startswith('pF') else 'disp'}_n{n}"
            rec = B.run_lmp(DECK, {"n": n, "periods": a.periods, **extra}, wd)
            out = {
                "method": label,
                "n": n,
                "command": rec.get("command"),
                "loop_time": rec.get("loop_time"),
                "steps": rec.get("steps"),
                "particles": rec.get("atoms"),
                "error": rec.get("error"),
                "plugin_md5": rec.get("plugin_md5"),
            }
            if rec.get("returncode") == 0:
                r = an.analyse(str(wd / "tip.dat"), 1.0, 0.1, 200e9, 7850.0)
                out.update(
                    T1=r["T1"],
                    T_EB=r["T_EB"],
                    ratio=r["ratio"],
                    log_decrement=r["log_decrement"],
                    energy_loss_per_period=r["energy_loss_per_period"],
                )
            recs.append(out)
            print(
                f"{label:16s} n = {n}: T1/T_EB {out.get('ratio', float('nan')):.4f}, log decrement "
                f"{out.get('log_decrement', float('nan')):.3g}, energy lost per period "
                f"{100 * out.get('energy_loss_per_period', float('nan')):.3f} %, loop {out.get('loop_time')} s"
                + (f"  ERROR {out['error']}" if out.get("error") else ""),
                flush=True,
            )
    return report(recs, machine, pinned, a.sizes)


def report(recs: list, machine: dict, pinned: dict, sizes: list) -> int:
    # the order at which T1/T_EB approaches 1: the slope of log(T1/T_EB - 1) against log(dx) over
    # the three finest sizes of each method (with the limit taken as 1, not Timoshenko's 1.006)
    orders = {}
    for label in METHODS:
        rr = [(r["n"], r["ratio"]) for r in recs if r["method"] == label and "ratio" in r and r["ratio"] > 1.0]
        if len(rr) >= 3:
            n, r = np.array(rr[-3:]).T
            orders[label] = float(np.polyfit(np.log(1.0 / n), np.log(r - 1.0), 1)[0])
            print(f"{label}: T1/T_EB - 1 ~ dx^{orders[label]:.2f} over n = {', '.join(str(int(k)) for k in n)}")
    write_json(B.results / "cantilever.json", {"machine": machine, "pinned": pinned, "records": recs, "orders": orders})
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for label in METHODS:
        rr = [r for r in recs if r["method"] == label and "ratio" in r]
        axes[0].plot([r["n"] for r in rr], [r["ratio"] - 1.0 for r in rr], "o-", label=label)
        axes[1].plot([r["n"] for r in rr], [100 * r["energy_loss_per_period"] for r in rr], "o-", label=label)
    axes[0].set_xscale("log")
    axes[0].set_yscale("log")
    axes[0].set_xlabel("particles across the section")
    axes[0].set_ylabel("T1 / T_EB − 1")
    axes[0].set_xticks(sizes, [str(n) for n in sizes])
    axes[1].set_xlabel("particles across the section")
    axes[1].set_ylabel("energy lost per period (%)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.suptitle("steel cantilever 1 m × 0.1 m × 0.1 m, first mode (benchmarks/cantilever.py)")
    fig.tight_layout()
    fig.savefig(B.results / "cantilever.png", dpi=120)
    print("wrote", B.results / "cantilever.json", B.results / "cantilever.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
