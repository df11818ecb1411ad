"""Which clamp pollutes the rows next to it least (docs/theory.md §6, (65))?

The tensile cube (11^3, neo-Hookean steel, w = 500 sin(pi Z/2), base clamped) is run to 2 ms
with two clamp treatments:
  plain      the base layer held by fix pfsph/velocity 0 0 0
  layers     three extra clamped layers below the base (Z = -dx, -2dx, -3dx)
(an antisymmetric mirror plane at Z = 0 was a third; that plane type was removed, docs/theory.md (43))
and the pressure roughness of each row is measured: r_a = p_a - (mean of p over a's lattice
neighbours inside the body), RMS over the row, divided by the RMS of p - mean(p) over the body,
then averaged over the dumps after 0.5 ms.  Usage:
    python benchmarks/clamp_study.py [--tend 2e-3] [--n 11]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from pfsph.benchlib import Bench
from pfsph.io import read_dump
from pfsph.run import lmp_path
from pfsph.run import run as run_lmp

DECK = """
units si
dimension 3
boundary f f f
atom_modify map array
variable dx equal 1.0/({n}-1)
lattice sc ${{dx}}
region box block -0.6 1.6 -0.6 1.6 -0.6 1.8 units box
region cube block $(-0.5*v_dx) $(1+0.5*v_dx) $(-0.5*v_dx) $(1+0.5*v_dx) $(-0.5*v_dx-{extra}*v_dx) $(1+0.5*v_dx) units box
create_box 1 box
create_atoms 1 region cube
mass 1 $(7000*v_dx^3)
pair_style pfsph
pair_coeff * * neohookean rho 7000 E 21e9 nu 0.3
region base block INF INF INF INF INF $(0.5*v_dx) units box
group base region base
variable vz atom 500*sin(PI*z/2)*(z>0)
velocity all set 0 0 v_vz units box
{mirror}
fix clamp base pfsph/velocity 0 0 0
fix step all pfsph/integrate
neighbor $(v_dx) bin
compute s all pfsph/atom pressure x0 y0 z0
dump d all custom {every} {dump}.*.dump id c_s[1] c_s[2] c_s[3] c_s[4]
dump_modify d sort id format float %.12g
run $(ceil({tend}/(0.3*1.3*v_dx/2009.6)))
"""


def load(files: list[Path]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """step -> (reference positions, pressure), ID-sorted"""
    out = {}
    for fn in files:
        d = read_dump(fn)[0].data
        out[int(fn.name.split(".")[1])] = (d[:, 2:5], d[:, 1])
    return out


def row_errors(run: dict, ref: dict, n: int, nref: int, dt: float, dtref: float) -> np.ndarray:
    """RMS pressure difference against the fine reference at the same points and times, per
    row Z = k dx, divided by the RMS of the reference pressure about its mean."""
    dx = 1.0 / (n - 1)
    per_row = []
    for step, (X, p) in run.items():
        t = step * dt
        sref = min(ref, key=lambda s: abs(s * dtref - t))
        if abs(sref * dtref - t) > 0.5 * dtref or t < 0.25 * max(run) * dt:
            continue
        Xr, pr = ref[sref]
        key = {tuple(np.rint(x / dx * 1000).astype(int)): v for x, v in zip(Xr, pr)}
        scale = np.sqrt(np.mean((pr - pr.mean()) ** 2))
        body = X[:, 2] > -0.5 * dx
        kz = np.rint(X[:, 2] / dx).astype(int)
        e = np.array([p[i] - key.get(tuple(np.rint(X[i] / dx * 1000).astype(int)), np.nan) for i in range(len(p))])
        per_row.append([np.sqrt(np.nanmean(e[body & (kz == k)] ** 2)) / scale for k in range(n)])
    return np.mean(per_row, axis=0)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tend", type=float, default=2e-3)
    ap.add_argument("--n", type=int, default=11)
    ap.add_argument("--lmp", default=str(lmp_path()))
    args = ap.parse_args()
    result = {}
    nref = 3 * args.n - 2
    with tempfile.TemporaryDirectory() as tmp:

        def run(name: str, n: int, mirror: str, extra: int, every: int) -> dict:
            prefix = os.path.join(tmp, name)
            deck = DECK.format(n=n, extra=extra, mirror=mirror, every=every, dump=prefix, tend=args.tend)
            rc, out = run_lmp(deck, cwd=tmp, lmp=args.lmp, nocite=False, deck_name=f"in.{name}")
            if rc != 0:
                raise RuntimeError(f"{name} failed:\n{out[-2000:]}")
            return load(sorted(Path(tmp).glob(f"{name}.*.dump")))

        dt = 0.3 * 1.3 / (args.n - 1) / 2009.6
        dtref = 0.3 * 1.3 / (nref - 1) / 2009.6
        ref = run("reference", nref, "", 0, 3)
        for name, mirror, extra in [
            ("plain", "", 0),
            ("layers", "", 3),
        ]:
            r = row_errors(run(name, args.n, mirror, extra, 1), ref, args.n, nref, dt, dtref)
            result[name] = r.tolist()
            print(
                f"{name:7s} pressure error by row 0..4: "
                + " ".join(f"{v:.4f}" for v in r[:5])
                + f"   rows 5..{args.n - 1} mean {np.mean(r[5:]):.4f}",
                flush=True,
            )
    out = Bench.of(__file__).results / "clamp_study.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"tend": args.tend, "n": args.n, "rows": result}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
