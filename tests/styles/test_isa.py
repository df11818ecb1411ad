"""The instruction-set copies of the plugin (docs/install.md, "Vector code for every CPU").

The installed ``pfsphplugin.so`` is the baseline x86-64 build; beside it, ``pfsph-x86-64-v3.so``
is the same plugin built for x86-64-v3 (AVX2, FMA).  On a CPU that has x86-64-v3 the baseline
hands its styles over to that copy; ``PFSPH_ISA=baseline`` keeps the baseline.  The two builds
round differently (fused multiply-adds, Eigen's wider packets), so their trajectories agree to
round-off, not bit for bit: the bound is asserted here on a bending column.  Within one build,
ranks, threads and restarts agree bitwise (tests/parallel), whichever build runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pfsph
from conftest import run_lmp
from pfsph.io import error_lines, read_dump

VARIANT = pfsph.plugin_path().parent / "pfsph-x86-64-v3.so"
# the x86-64-v3 level: AVX, AVX2, BMI1, BMI2, F16C, FMA, LZCNT (abm), MOVBE, XSAVE
V3_FLAGS = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"}


def _cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


HAS_V3 = V3_FLAGS <= _cpu_flags()
needs_variant = pytest.mark.skipif(
    not (VARIANT.exists() and HAS_V3), reason="no pfsph-x86-64-v3.so installed, or this CPU lacks x86-64-v3"
)

# a clamped column kicked sideways (examples/bending at 5 x 5 x 25), 0.2 s
DECK = """
variable dx equal 0.25
units si
dimension 3
boundary s s s
atom_modify map array
lattice sc ${dx} origin 0 0 0
region column block -0.625 0.625 -0.625 0.625 -0.125 6.125 units box
create_box 1 column
create_atoms 1 region column
mass 1 $(1100*v_dx^3)
pair_style pfsph hratio 1.3
pair_coeff * * neohookean rho 1100 E 17e6 nu 0.45
neighbor $(v_dx) bin
region base block INF INF INF INF INF $(0.5*v_dx) units box
group base region base
velocity all set 10 0 0 units box
fix clamp base pfsph/velocity 0 0 0
fix step all pfsph/integrate
compute s all pfsph/atom x0 y0 z0
run 0 post no
run $(round(0.2/dt)) post no
write_dump all custom final.dump id x y z vx vy vz c_s[1] c_s[2] c_s[3] modify sort id format float %.17g
"""


def _run(tmp_path: Path, tag: str, env: dict | None):
    wd = tmp_path / tag
    wd.mkdir()
    rc, out = run_lmp(DECK, cwd=wd, env=env, timeout=300)
    assert rc == 0 and not error_lines(out), out[-3000:]
    return out, read_dump(wd / "final.dump")[-1]


@needs_variant
def test_the_x86_64_v3_build_runs_by_default_and_the_baseline_on_request(tmp_path):
    out, _ = _run(tmp_path, "auto", None)
    assert "pair pfsph: x86-64-v3 build" in out, out[-2000:]
    out, _ = _run(tmp_path, "base", {"PFSPH_ISA": "baseline"})
    assert "pair pfsph: baseline x86-64 build" in out, out[-2000:]
    out, _ = _run(tmp_path, "asked", {"PFSPH_ISA": "x86-64-v3"})
    assert "pair pfsph: x86-64-v3 build" in out, out[-2000:]


@needs_variant
def test_an_unknown_isa_value_warns_and_picks_automatically(tmp_path):
    out, _ = _run(tmp_path, "bogus", {"PFSPH_ISA": "avx9000"})
    assert "PFSPH_ISA=avx9000 is not auto, baseline or x86-64-v3" in out, out[-2000:]
    assert "pair pfsph: x86-64-v3 build" in out


@needs_variant
def test_the_two_builds_agree_to_round_off(tmp_path):
    """Not bitwise (the builds round differently), but to round-off of the motion: after 0.2 s
    (some hundred leapfrog steps) positions agree to 1e-9 of the largest displacement and velocities
    to 1e-9 of the largest speed (measured: 6e-15 and 4e-14)."""
    _, a = _run(tmp_path, "v3", None)
    _, b = _run(tmp_path, "base", {"PFSPH_ISA": "baseline"})
    x, y = a.take(["x", "y", "z"]), b.take(["x", "y", "z"])
    u = x - a.take(["c_s[1]", "c_s[2]", "c_s[3]"])
    v, w = a.take(["vx", "vy", "vz"]), b.take(["vx", "vy", "vz"])
    umax, vmax = np.abs(u).max(), np.abs(v).max()
    assert umax > 1.0 and vmax > 1.0, "the column hardly moved: the comparison would say nothing"
    dx, dv = np.abs(x - y).max(), np.abs(v - w).max()
    assert dx <= 1e-9 * umax, (dx, umax)
    assert dv <= 1e-9 * vmax, (dv, vmax)
    # and they are two builds, not one: some bits differ
    assert dx > 0.0 or dv > 0.0, "the baseline and the x86-64-v3 runs are bitwise equal: is the copy used?"
