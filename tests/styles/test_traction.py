"""fix pfsph/traction (docs/fix_pfsph_traction.md): a surface load through the boundary flux of
the momentum equation, with the discrete area vectors (N A)_a = -V_a sum_b (V_b G_ab - V_b T G_b'a)
of the reference bonds, which hold a uniform stress state exactly."""

from __future__ import annotations

import numpy as np
import pytest

from _physics_helpers import new_lmp

from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY

RHO, E = 7850.0, 200e9


def _rod(rows, nsteps_frac=0.5, n=200, t=1e6):
    """A steel rod of n particles (dim 1, dx = 0.01, length n dx), a traction t on the last `rows`
    particles from t = 0; run for nsteps_frac of the time the wave needs to cross the rod."""
    dx = 0.01
    lmp = new_lmp()
    lmp.commands_string(f"""
units si
dimension 2
boundary s f p
atom_modify map array
lattice sq {dx} origin 0.5 0.5 0
region box block 0 {n} -1 1 -0.5 0.5
create_box 1 box
region line block 0 {n} -0.1 0.6 -0.5 0.5
create_atoms 1 region line
mass 1 {RHO * dx!r}
pair_style pfsph dim 1
pair_coeff * * linear rho {RHO} E {E} nu 0.0
neighbor {0.5 * dx} bin
region end block {(n - rows) * dx} INF INF INF INF INF units box
group end region end
fix step all pfsph/integrate
fix load end pfsph/traction traction {t} 0 0
compute s all pfsph/atom Pxx
run 0 post no
""")
    c = np.sqrt(E / RHO)
    nsteps = int(round(nsteps_frac * n * dx / c / lmp.extract_global("dt")))
    lmp.command(f"run {nsteps} post no")
    nl = lmp.extract_global("nlocal")
    x = np.array(lmp.numpy.extract_atom("x")[:nl, 0])
    v = np.array(lmp.numpy.extract_atom("v")[:nl, 0])
    P = np.array(lmp.numpy.extract_compute("s", LMP_STYLE_ATOM, 1)[:nl])
    area = lmp.extract_fix("load", 0, 1, 3)
    force = lmp.extract_fix("load", 0, 1, 0)
    lmp.close()
    return x, v, P, area, force, c, n * dx


def test_a_suddenly_loaded_rod_carries_the_exact_stress_wave():
    """A rod pulled at its end by t = 1 MPa from t = 0: behind the front the stress is t and the
    velocity t / (rho c), ahead of it nothing has moved, and the front has travelled c t
    (docs/theory.md (65b)).  The group holds the four end particles, which carry all of the end's
    area: the loaded area is 1 (unit section) to round-off and the total force is t."""
    t = 1e6
    x, v, P, area, force, c, L = _rod(4, 0.5, t=t)
    assert area == pytest.approx(1.0, abs=1e-12)
    assert force == pytest.approx(t, rel=1e-12)
    behind = (x > 0.65 * L) & (x < 0.9 * L)  # past the front's ringing (5 % overshoot right behind it)
    ahead = x < 0.4 * L
    assert np.abs(P[behind] / t - 1.0).max() < 0.03, P[behind] / t
    assert abs(P[behind].mean() / t - 1.0) < 0.005
    assert abs(v[behind].mean() / (t / (RHO * c)) - 1.0) < 0.005
    assert np.abs(P[ahead]).max() < 0.01 * t and np.abs(v[ahead]).max() < 0.01 * t / (RHO * c)
    # the front (half the jump) at L - c t, within two spacings
    front = x[np.argmin(np.abs(P - 0.5 * t))]
    assert abs(front - 0.5 * L) < 0.02, front


def test_a_group_too_shallow_misses_part_of_the_area():
    """Three rows at hratio 1.3 hold 1.0039 of the area (the fourth row's vectors complete it)."""
    *_, area, _, _, _ = _rod(3, 0.05)
    assert area == pytest.approx(1.0039, abs=2e-4)


def _block(n, load, group_region, extra=""):
    dx = 0.1
    lmp = new_lmp()
    lmp.commands_string(f"""
units si
dimension 3
boundary s s s
atom_modify map array
lattice sc {dx} origin 0.5 0.5 0.5
region box block 0 {n * dx} 0 {n * dx} 0 {n * dx} units box
create_box 1 box
create_atoms 1 region box
mass 1 {1000 * dx**3!r}
pair_style pfsph
pair_coeff * * linear rho 1000 E 1e6 nu 0.3
neighbor {0.5 * dx} bin
region load {group_region} units box
group load region load
{extra}
fix step all pfsph/integrate
fix load load pfsph/traction {load}
run 0 post no
""")
    return lmp


def test_the_total_traction_on_a_face_is_the_traction_times_its_area():
    """A traction (0, 0, 2 kPa) on the top face of an 8^3 block (cells of 0.1 m: the face is
    0.64 m^2), the group four rows deep: the loaded area is the face's to round-off (the corrected
    operators' discrete divergence theorem; a 6^3 block, whose faces' supports overlap, gets
    1.067 of it), so the total force is the integral of t over the face, and the body's momentum
    changes by exactly that force times the time."""
    lmp = _block(8, "traction 0 0 2000", "block INF INF INF INF 0.4 INF")
    area = lmp.extract_fix("load", 0, 1, 3)
    fz = lmp.extract_fix("load", 0, 1, 2)
    assert area == pytest.approx(0.64, rel=1e-12)
    assert fz == pytest.approx(2000 * 0.64, rel=1e-12)
    lmp.command("run 100 post no")
    dt = lmp.extract_global("dt")
    v = np.array(lmp.numpy.extract_atom("v")[: lmp.extract_global("nlocal")])
    lmp.close()
    pz = 1000 * 0.1**3 * v[:, 2].sum()
    assert pz == pytest.approx(fz * 100 * dt, rel=1e-10)


def test_a_block_under_uniform_pressure_settles_to_the_static_strain():
    """Pressure p = 10 kPa on every particle of a free 5^3 linear block (group all: the interior
    particles have no area), damped by fix viscous: it settles to the uniform state F = (1 - p/(3K)) I
    of the linear law, which the area vectors hold exactly."""
    p, E_, nu = 1e4, 1e6, 0.3
    K = E_ / (3 * (1 - 2 * nu))
    lmp = _block(5, f"pressure {p}", "block INF INF INF INF INF INF", extra="fix damp all viscous 2.0")
    lmp.command("run 3000 post no")
    F = np.array(lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY))
    v = np.array(lmp.numpy.extract_atom("v")[: lmp.extract_global("nlocal")])
    lmp.close()
    lam = 1 - p / (3 * K)
    assert np.abs(v).max() < 1e-6
    assert np.abs(F - lam * np.eye(3).ravel()).max() < 1e-4 * (1 - lam), np.abs(F - lam * np.eye(3).ravel()).max()


def test_a_ramped_pressure_is_left_out_of_the_force_fixes_energy_check(tmp_path, monkeypatch):
    """A load given by a variable does work that is not the change of -f.u: the integrator's
    check of the force fixes' work against their energy leaves it out (no warning), while the
    constant load of the same size stays in it (and passes)."""
    monkeypatch.chdir(tmp_path)
    for load in ("pressure v_ramp", "pressure 1e4"):
        lmp = _block(
            5, load, "block INF INF INF INF INF INF", extra="variable ramp equal 1e4*(time/0.005)/(1+time/0.005)"
        )
        lmp.command("log run.log")
        lmp.command("run 400 post no")
        lmp.close()
        log = (tmp_path / "run.log").read_text()
        assert "WARNING" not in log and "ERROR" not in log, log[-2000:]


def test_a_traction_on_a_closed_body_is_an_error_and_a_shallow_group_a_warning(tmp_path, monkeypatch):
    """A traction needs one face: on the whole body the area vectors sum to round-off and the fix
    stops (before: it took the normal from the round-off and spun the body up); a group one row
    deep is named with the factor by which its load is too large."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(Exception, match="the group has no boundary area"):
        _block(8, "traction 0 0 2000", "block INF INF INF INF INF INF")
    *_, area, _, _, _ = _rod(1, 0.02)
    assert area == pytest.approx(1.399, abs=2e-3)  # the end particle's own area vector


def test_the_shallow_group_warning_names_the_factor(tmp_path):
    from conftest import run_lmp

    deck = """
units si
dimension 2
boundary s f p
atom_modify map array
lattice sq 0.01 origin 0.5 0.5 0
region box block 0 50 -1 1 -0.5 0.5
create_box 1 box
region line block 0 50 -0.1 0.6 -0.5 0.5
create_atoms 1 region line
mass 1 78.5
pair_style pfsph dim 1
pair_coeff * * linear rho 7850 E 200e9 nu 0.0
neighbor 0.005 bin
region end block 0.49 INF INF INF INF INF units box
group end region end
fix step all pfsph/integrate
fix load end pfsph/traction traction 1e6 0 0
run 0
"""
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-2000:]
    assert "the group is too shallow" in out and "1.394 times too large" in out, out[-2000:]
