"""Convergence picture of the low-dispersion cube (in.cube_lowdisp): the velocity and stress errors
at T/8 and 3T/8 against the particle spacing dx = 1/(N - 1), log-log, with a slope-2 line.

    python plot.py [--run] [--sizes 9 17 33] [--prefix lf] [--vars "scheme verlet cfl 0.75"]
                   [--out convergence.png]

Reads the dumps PREFIX<N>.*.dump of the runs `lmp -in in.cube_lowdisp -var N <N> -var out PREFIX<N>
-var k v ...` (the pairs of --vars); --run first makes the runs whose dumps are missing, one after
the other, in the current folder.  The errors are those of analyse.py (imported from it), with the
cfl of --vars (the deck's 0.3 when --vars has none).
"""

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from pfsph.run import run

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from analyse import errors  # noqa: E402  (the example's own analysis script, next to this file)

SERIES = [("e_v", 0.125, "$e_v$, T/8", "C0o-"), ("e_v", 0.375, "$e_v$, 3T/8", "C0s--")]
SERIES += [("e_P", 0.125, "$e_P$, T/8", "C3o-"), ("e_P", 0.375, "$e_P$, 3T/8", "C3s--")]


def deck_vars(text):
    """'k1 v1 k2 v2 ...' -> {k1: v1, ...}."""
    words = text.split()
    if len(words) % 2:
        raise SystemExit(f"--vars needs name value pairs: {text!r}")
    return dict(zip(words[::2], words[1::2]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[9, 17, 33])
    ap.add_argument("--prefix", default="lf", help="dump prefix: PREFIX<N>.*.dump")
    ap.add_argument("--vars", default="scheme verlet cfl 0.75", help="the -var pairs of the runs")
    ap.add_argument("--run", action="store_true", help="run the deck for the sizes whose dumps are missing")
    ap.add_argument("--out", default="convergence.png")
    a = ap.parse_args()
    dvars = deck_vars(a.vars)
    cfl = float(dvars.get("cfl", 0.3))

    rows = []
    for n in a.sizes:
        prefix = f"{a.prefix}{n}"
        if a.run and not list(Path(".").glob(f"{prefix}.*.dump")):
            res = run(HERE / "in.cube_lowdisp", vars={"N": n, **dvars, "out": prefix}, cwd=".")
            loop = [ln for ln in res.output.splitlines() if ln.startswith("Loop time")]
            print(f"ran N = {n}: rc {res.returncode}, {loop[-1] if loop else 'no Loop time'}")
            if res.returncode != 0:
                raise SystemExit(res.output[-3000:])
        errs = {round(r["phase"], 3): r for r in errors(prefix, n, cfl)}
        if not errs:
            raise SystemExit(f"no dumps {prefix}.*.dump (run the deck, or pass --run)")
        rows.append((n, errs))
        print(f"N = {n:3d}: " + "  ".join(f"{k} {ph:g}T {errs[ph][k]:.3e}" for k, ph, *_ in SERIES))
    for (n1, e1), (n2, e2) in zip(rows, rows[1:]):
        r = math.log((n2 - 1) / (n1 - 1))
        print(
            f"order {n1}->{n2}: "
            + "  ".join(f"{k} {ph:g}T {math.log(e1[ph][k] / e2[ph][k]) / r:.2f}" for k, ph, *_ in SERIES)
        )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dx = np.array([1.0 / (n - 1) for n, _ in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    for key, ph, label, style in SERIES:
        ax.loglog(dx, [e[ph][key] for _, e in rows], style, label=label)
    # slope-2 reference: half the smallest error at the finest spacing, there
    e_min = min(rows[-1][1][ph][key] for key, ph, *_ in SERIES)
    ax.loglog(dx, 0.5 * e_min * (dx / dx[-1]) ** 2, "k:", label="slope 2")
    ax.set_xlabel("particle spacing dx = 1/(N - 1) (m)")
    ax.set_ylabel("relative L2 error (of the amplitude)")
    ax.set_xticks(dx, [f"{d:.3g}\n(N = {n})" for d, (n, _) in zip(dx, rows)])
    ax.minorticks_off()
    ax.legend()
    method = "disp" if dvars.get("formulation") == "disp" else "pF-JST"
    settings = " ".join(f"{k} {v}" for k, v in dvars.items() if k != "formulation") or "the deck's settings"
    ax.set_title(f"low-dispersion cube, {method} ({settings})", fontsize=10)
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
