"""The angular-momentum projection's share of the step, in 1D, 2D and 3D, measured two ways:
  * inside the run: fix pfsph/integrate times its projections and logs "the angular-momentum
    projection took X s of the Y s loop (Z %)" at the end of a run (same process, same load:
    the figure this script reports first);
  * from outside: each deck run with the projection on and with `angmom no`, alternating inside
    every pair (on, off, then off, on), the share 1 - t_off / t_on taken pair by pair (on this
    shared VM the pairs scatter by tens of per cent; builds without the log line get only this).

    .venv/bin/python benchmarks/projection_cost.py [--plugin SO ...] [--pairs 7] [--schemes rk2 verlet]
                                                   [--dims 1d 2d 3d] [--set nx=161 ny=17 ...]
                                                   [--out results/projection_cost.json]

Decks (one rank, no dumps, Loop time):
  1d  benchmarks/decks/line1d.in   2000 particles on a line, neo-Hookean, `dim 1` (the projection
                                   restores the total force only)
  2d  benchmarks/decks/block2d.in  81 x 9 = 729 particles, a plane-strain cantilever block
                                   (kappa2 0)
  3d  benchmarks/decks/bending_pfsph.in  the 9 x 9 x 49 = 3969 bending column (the scheme's D2)

With several --plugin builds, every pair runs each build once in turn, so that old and new
builds see the same machine.  About 4 minutes per build and scheme with the defaults.
"""

from __future__ import annotations

import argparse
import re
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

from pfsph import run as _run
from pfsph.benchlib import Bench, write_json

B = Bench.of(__file__)

DECKS = {
    "1d": ("line1d.in", {"N": 2000, "nsteps": 4000}),
    "2d": ("block2d.in", {"nx": 81, "ny": 9, "nsteps": 3000}),
    "3d": ("bending_pfsph.in", {"n": 9, "nsteps": 200}),
}


PROJ_LINE = re.compile(r"angular-momentum projection took ([0-9.eE+-]+) s of the ([0-9.eE+-]+) s loop")


def loop_time(pin: _run.Pinned, deck: str, variables: dict, wd: Path) -> tuple[float, int, int, float | None]:
    B.pinned = pin  # Bench.run_lmp runs the pinned build
    rec = B.run_lmp(B.decks / deck, variables, wd, timeout=1800)
    if rec["returncode"] != 0:
        raise SystemExit(f"projection_cost: {deck} failed ({pin.source}): {rec.get('error')}")
    m = PROJ_LINE.findall((wd / "log.lammps").read_text(errors="replace"))
    inside = float(m[-1][0]) / float(m[-1][1]) if m else None
    return rec["loop_time"], rec["steps"], rec["atoms"], inside


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plugin", nargs="+", default=[None], help="pfsphplugin.so builds (default: the installed one)")
    ap.add_argument("--pairs", type=int, default=7, help="on/off pairs per case [7]")
    ap.add_argument("--schemes", nargs="+", default=["rk2", "verlet"], choices=["rk2", "rk3", "verlet"])
    ap.add_argument("--dims", nargs="+", default=list(DECKS), choices=list(DECKS))
    ap.add_argument("--out", type=Path, default=B.results / "projection_cost.json")
    ap.add_argument(
        "--set", nargs="+", default=[], metavar="VAR=VALUE", help="deck variables to override (e.g. nx=161)"
    )
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="pfsph_proj_"))
    pins = [_run.pin_plugin(tmp / f"plugin{k}", p, potentials=B.root / "potentials") for k, p in enumerate(a.plugin)]
    out = {"machine": B.machine(), "builds": [p.record() for p in pins], "pairs": a.pairs, "cases": []}
    for dim in a.dims:
        deck, base_vars = DECKS[dim]
        base_vars = {**base_vars, **dict(kv.split("=", 1) for kv in a.set)}
        for scheme in a.schemes:
            times = [{"on": [], "off": []} for _ in pins]
            inside = [[] for _ in pins]
            for k in range(a.pairs):
                for b, pin in enumerate(pins):
                    for setting in ("on", "off") if k % 2 == 0 else ("off", "on"):
                        v = {**base_vars, "scheme": scheme}
                        if dim == "1d":
                            v["angmom"] = "yes" if setting == "on" else "no"
                        elif setting == "off":
                            v["extra"] = "angmom no"
                        wd = tmp / f"{dim}_{scheme}_{b}_{k}_{setting}"
                        t, steps, atoms, share = loop_time(pin, deck, v, wd)
                        times[b][setting].append(t)
                        if setting == "on" and share is not None:
                            inside[b].append(share)
            for b, pin in enumerate(pins):
                shares = [1.0 - off / on for on, off in zip(times[b]["on"], times[b]["off"])]
                rec = {
                    "dim": dim,
                    "deck": f"benchmarks/decks/{deck}",
                    "vars": {**base_vars, "scheme": scheme},
                    "particles": atoms,
                    "steps": steps,
                    "build": pin.record(),
                    "loop_time": times[b],
                    "share_pairs": shares,
                    "share_median": statistics.median(shares),
                    # from the fastest run of each setting (the least disturbed on a shared machine)
                    "share_minima": 1.0 - min(times[b]["off"]) / min(times[b]["on"]),
                    "share_inside": inside[b],
                    "share_inside_median": statistics.median(inside[b]) if inside[b] else None,
                    "ns_per_particle_step": {
                        s: 1e9 * statistics.median(times[b][s]) / (steps * atoms) for s in ("on", "off")
                    },
                }
                out["cases"].append(rec)
                ins = rec["share_inside_median"]
                print(
                    f"{dim} {scheme:6s} build {b} ({pin.md5[:8]}): projection "
                    + (f"{100 * ins:.1f} % of the loop timed inside; " if ins is not None else "")
                    + f"{100 * rec['share_median']:.1f} % from on/off pairs "
                    f"({', '.join(f'{100 * s:.1f}' for s in shares)}), {100 * rec['share_minima']:.1f} % "
                    "from their minima; "
                    f"{rec['ns_per_particle_step']['on']:.0f} / {rec['ns_per_particle_step']['off']:.0f} ns per "
                    "particle-step on / off",
                    flush=True,
                )
    write_json(a.out, out)
    shutil.rmtree(tmp, ignore_errors=True)
    print(f"projection_cost: wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
