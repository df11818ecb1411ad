"""The instruction-set copies of the plugin (docs/install.md, "Vector code for every CPU").

The installed ``pfsphplugin.so`` is the baseline x86-64 build; beside it, ``pfsph-x86-64-v3.so``
and ``pfsph-x86-64-v4.so`` are the same plugin built for x86-64-v3 (AVX2, FMA) and x86-64-v4
(AVX-512).  The baseline hands its styles over to the highest copy the CPU runs;
``PFSPH_ISA=baseline`` keeps the baseline and ``PFSPH_ISA=x86-64-v3`` stops at x86-64-v3.  The
builds round differently (fused multiply-adds, Eigen's wider packets), so their trajectories
agree to round-off, not bit for bit: the bound is asserted here on a bending column.  Within one
build, ranks, threads and restarts agree bitwise (tests/parallel), whichever build runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pfsph
from conftest import run_lmp
from pfsph.io import error_lines, read_dump

VARIANT = pfsph.plugin_path().parent / "pfsph-x86-64-v3.so"
VARIANT_V4 = pfsph.plugin_path().parent / "pfsph-x86-64-v4.so"
# the x86-64-v3 level: AVX, AVX2, BMI1, BMI2, F16C, FMA, LZCNT (abm), MOVBE, XSAVE
V3_FLAGS = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"}
# x86-64-v4 adds AVX512F, AVX512BW, AVX512CD, AVX512DQ, AVX512VL
V4_FLAGS = V3_FLAGS | {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}


def _cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


HAS_V3 = V3_FLAGS <= _cpu_flags()
HAS_V4 = V4_FLAGS <= _cpu_flags()
needs_variant = pytest.mark.skipif(
    not (VARIANT.exists() and HAS_V3), reason="no pfsph-x86-64-v3.so installed, or this CPU lacks x86-64-v3"
)
needs_v4 = pytest.mark.skipif(
    not (VARIANT.exists() and VARIANT_V4.exists() and HAS_V4),
    reason="no pfsph-x86-64-v3.so and pfsph-x86-64-v4.so installed, or this CPU lacks x86-64-v4",
)
# what runs when PFSPH_ISA is unset: the highest copy this CPU runs
AUTO = "x86-64-v4" if (HAS_V4 and VARIANT_V4.exists()) else "x86-64-v3"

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
def test_the_highest_copy_runs_by_default_and_the_others_on_request(tmp_path):
    out, _ = _run(tmp_path, "auto", None)
    assert f"pair pfsph: {AUTO} build" in out, out[-2000:]
    out, _ = _run(tmp_path, "base", {"PFSPH_ISA": "baseline"})
    assert "pair pfsph: baseline x86-64 build" in out, out[-2000:]
    out, _ = _run(tmp_path, "asked", {"PFSPH_ISA": "x86-64-v3"})
    assert "pair pfsph: x86-64-v3 build" in out, out[-2000:]
    # the value in any case
    out, _ = _run(tmp_path, "upper", {"PFSPH_ISA": "BaseLine"})
    assert "pair pfsph: baseline x86-64 build" in out and "WARNING" not in out, out[-2000:]


@needs_v4
def test_an_avx512_cpu_runs_the_x86_64_v4_copy(tmp_path):
    out, _ = _run(tmp_path, "auto", None)
    assert "pair pfsph: x86-64-v4 build" in out, out[-2000:]
    out, _ = _run(tmp_path, "asked", {"PFSPH_ISA": "x86-64-v4"})
    assert "pair pfsph: x86-64-v4 build" in out, out[-2000:]
    assert "WARNING" not in out


@needs_variant
def test_an_unknown_isa_value_warns_and_picks_automatically(tmp_path):
    out, _ = _run(tmp_path, "bogus", {"PFSPH_ISA": "avx9000"})
    assert "PFSPH_ISA='avx9000' is not auto, baseline, x86-64-v3 or x86-64-v4" in out, out[-2000:]
    assert f"pair pfsph: {AUTO} build" in out


def _agree_to_round_off(a, b, what):
    """Positions to 1e-9 of the largest displacement and velocities to 1e-9 of the largest speed
    after 0.2 s (measured: 6e-15 and 4e-14 between the x86-64-v3 copy and the baseline)."""
    x, y = a.take(["x", "y", "z"]), b.take(["x", "y", "z"])
    u = x - a.take(["c_s[1]", "c_s[2]", "c_s[3]"])
    v, w = a.take(["vx", "vy", "vz"]), b.take(["vx", "vy", "vz"])
    umax, vmax = np.abs(u).max(), np.abs(v).max()
    assert umax > 1.0 and vmax > 1.0, "the column hardly moved: the comparison would say nothing"
    dx, dv = np.abs(x - y).max(), np.abs(v - w).max()
    assert dx <= 1e-9 * umax, (what, dx, umax)
    assert dv <= 1e-9 * vmax, (what, dv, vmax)
    # and they are two builds, not one: some bits differ
    assert dx > 0.0 or dv > 0.0, f"{what}: the runs are bitwise equal: is the copy used?"


@needs_variant
def test_the_builds_agree_to_round_off(tmp_path):
    """Not bitwise (the builds round differently), but to round-off of the motion, some hundred
    leapfrog steps of a bending column."""
    _, base = _run(tmp_path, "base", {"PFSPH_ISA": "baseline"})
    _, v3 = _run(tmp_path, "v3", {"PFSPH_ISA": "x86-64-v3"})
    _agree_to_round_off(v3, base, "x86-64-v3 against the baseline")


@needs_v4
def test_the_x86_64_v4_copy_gives_the_x86_64_v3_bits(tmp_path):
    """Both copies have FMA, so the compiler fuses the same multiply-adds, and without fast-math
    the wider vectors change no result: the same bits (docs/install.md, "Which bits differ";
    benchmarks/bitwise.py found all its 69 runs identical).  A difference here means some code
    now rounds by the vector width, and mixed clusters would no longer run the same bits."""
    _, v3 = _run(tmp_path, "v3", {"PFSPH_ISA": "x86-64-v3"})
    _, v4 = _run(tmp_path, "v4", {"PFSPH_ISA": "x86-64-v4"})
    _, base = _run(tmp_path, "base", {"PFSPH_ISA": "baseline"})
    _agree_to_round_off(v4, base, "x86-64-v4 against the baseline")
    for c in ("x", "y", "z", "vx", "vy", "vz"):
        assert np.array_equal(v4.take([c]), v3.take([c])), f"{c}: the x86-64-v4 and x86-64-v3 copies differ"


@needs_v4
def test_the_projection_sums_give_the_same_bits_in_wide_and_128_bit_vectors(tmp_path):
    """The exact sums of the angular-momentum projection run in the widest vectors the copy has
    on AMD's cores and in 128-bit ones on Intel's (PFSPH_SUM_VECTORS overrides the vendor;
    docs/install.md).  They are integer sums, so the width must change no bit of the motion; the
    log line of the projection says which width ran, so the two runs are not one run twice."""
    out_w, wide = _run(tmp_path, "wide", {"PFSPH_SUM_VECTORS": "wide"})
    out_n, narrow = _run(tmp_path, "narrow", {"PFSPH_SUM_VECTORS": "narrow"})
    assert "its sums in wide vectors" in out_w, out_w[-2000:]
    assert "its sums in 128-bit vectors" in out_n, out_n[-2000:]
    v = wide.take(["vx", "vy", "vz"])
    assert np.abs(v).max() > 1.0, "the column hardly moved: the comparison would say nothing"
    for c in ("x", "y", "z", "vx", "vy", "vz"):
        assert np.array_equal(wide.take([c]), narrow.take([c])), f"{c}: the two vector widths differ"


@needs_v4
def test_a_sum_vectors_value_in_any_case_is_taken_and_a_bad_one_warns(tmp_path):
    """PFSPH_SUM_VECTORS is read in any case, as PFSPH_ISA is; a value that is not auto, wide or
    narrow gets a WARNING naming it, and the CPU's own choice runs."""
    out, _ = _run(tmp_path, "upper", {"PFSPH_SUM_VECTORS": "NARROW"})
    assert "its sums in 128-bit vectors" in out and "WARNING" not in out, out[-2000:]
    out, _ = _run(tmp_path, "bad", {"PFSPH_SUM_VECTORS": "avx"})
    assert "PFSPH_SUM_VECTORS='avx' is not auto, wide or narrow; using auto" in out, out[-2000:]
