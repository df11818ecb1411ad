"""The solver against exact solutions: the 1D rod and the low-dispersion cube (benchmarks/RESULTS.md).

Small, fast versions of the benchmark cases, run from the example decks with -var overrides.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, run_lmp
from pfsph.cases import Rod, cube_errors_from_dumps, read_history, rod_errors


def run_rod(tmp_path: Path, **vars) -> dict:
    out = tmp_path / f"tip_{'_'.join(f'{k}{v}' for k, v in vars.items()) or 'default'}.dat"
    rc, log = run_lmp(EXAMPLES / "rod1d" / "in.rod1d", vars={**vars, "out": out}, cwd=tmp_path, timeout=300)
    assert rc == 0, log[-3000:]
    d = read_history(out)
    return {"t": d[:, 1], "u": d[:, 2], "v": d[:, 3], **rod_errors(d[:, 1], d[:, 2], d[:, 3])}


def test_rod1d_defaults_meet_the_targets(tmp_path):
    """200 particles, 4 periods, default settings: tip-u RMS <= 1.1 % of the amplitude, the
    velocity overshoot at the fronts <= 10 % of v0 (8.0 % measured; 16 % with the former default
    kappa2 0.3) and the period within 0.5 % (benchmarks/RESULTS.md, rod1d); the run is stable (no
    growth of the tip signal)."""
    r = run_rod(tmp_path)
    assert r["t"][-1] >= 4 * Rod().period * 0.999
    assert r["rms"] <= 0.011, r
    assert 0.0 < r["overshoot"] <= 0.10, r
    assert abs(r["period_error"]) <= 0.005, r
    # the last period's tip amplitude is not larger than the first's: no instability
    T = Rod().period
    first, last = np.abs(r["u"][r["t"] < T]).max(), np.abs(r["u"][r["t"] > 3 * T]).max()
    assert last <= 1.02 * first


def test_rod1d_converges_first_order(tmp_path):
    """The tip error falls with resolution (first order in dx with the square-wave data)."""
    rms = {n: run_rod(tmp_path, N=n)["rms"] for n in (100, 200, 400)}
    assert rms[400] < rms[200] < rms[100]
    order = math.log(rms[100] / rms[400], 4)
    assert 0.8 < order < 1.3, rms


def test_rod1d_rk2_without_dissipation_blows_up(tmp_path):
    """docs/theory.md (54)-(55): TVD-RK2 without dissipation (kappa4 = kappa2 = 0) is unstable: a warning at setup, and
    the run stops with an error (energy created, or a particle and its J), never a silent NaN."""
    rc, log = run_lmp(
        EXAMPLES / "rod1d" / "in.rod1d",
        vars={"scheme": "rk2", "kappa4": 0, "kappa2": 0, "periods": 4, "out": "tip.dat"},
        cwd=tmp_path,
        timeout=300,
    )
    assert rc != 0
    assert any("weakly unstable at every cfl" in ln for ln in log.splitlines() if ln.startswith("WARNING")), log[-2000:]
    # the energy check or the inversion check stops it, whichever sees it first
    errors = [ln for ln in log.splitlines() if ln.startswith("ERROR")]
    assert any("has J = det F" in ln or "the energy grew by" in ln for ln in errors), log[-2000:]


def cube_errors(tmp_path: Path, n: int, formulation: str, scheme: str, kappa4) -> list[dict]:
    prefix = tmp_path / f"cube_{formulation}_{n}"
    rc, log = run_lmp(
        EXAMPLES / "cube_lowdisp" / "in.cube_lowdisp",
        vars={"N": n, "formulation": formulation, "scheme": scheme, "kappa4": kappa4, "out": prefix},
        cwd=tmp_path,
        timeout=300,
    )
    assert rc == 0, log[-3000:]
    errs = cube_errors_from_dumps(sorted(tmp_path.glob(f"{prefix.name}.*.dump")), n)
    # the generic phases T/8 and 3T/8 (docs/theory.md (74))
    return [e for e in errs if abs(e["phase"] - 0.25) > 0.01]


@pytest.mark.parametrize(
    "formulation,scheme,kappa4,sizes",
    [pytest.param("pF", "rk2", "default", (17, 33), marks=pytest.mark.slow), ("disp", "verlet", 0, (9, 17))],
)
def test_cube_lowdisp_second_order(tmp_path, formulation, scheme, kappa4, sizes):
    """Mirror-ghost symmetry and skew-symmetry planes: velocity and stress converge at second
    order at T/8 and 3T/8 for both formulations (docs/theory.md §6, (65), (74)).  pF-JST with its
    defaults is measured between 17^3 and 33^3 (benchmarks/RESULTS.md): at 9^3 the wave is too coarse
    for the pressure sensor, which then switches some D2 on."""
    coarse = cube_errors(tmp_path, sizes[0], formulation, scheme, kappa4)
    fine = cube_errors(tmp_path, sizes[1], formulation, scheme, kappa4)
    assert [round(e["phase"], 3) for e in coarse] == [0.125, 0.375]
    for a, b in zip(coarse, fine):
        for key in ("e_v", "e_P"):
            order = math.log(a[key] / b[key], 2)
            assert order >= 1.8, (formulation, key, a, b)
            assert b[key] < 1e-2
