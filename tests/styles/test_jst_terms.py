"""The JST terms of fix pfsph/integrate (docs/theory.md (30)-(38), (17)-(18), §5): both vanish on rigid and
affine motion; the angular-momentum projection holds the angular momentum; the bending column
gives the same trajectory on 1, 2 and 4 ranks."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import EXAMPLES, run_lmp
from pfsph.io import error_lines, read_thermo

from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR

N = 7
DX = 0.1


def block(lmp, fix):
    lo, hi = -0.5 * DX, (N - 0.5) * DX
    lmp.commands_string(f"""
units si
boundary f f f
atom_modify map array
atom_modify sort 0 0
lattice sc {DX}
region box block {lo - 1} {hi + 1} {lo - 1} {hi + 1} {lo - 1} {hi + 1} units box
region b block {lo} {hi} {lo} {hi} {lo} {hi} units box
create_box 1 box
create_atoms 1 region b
mass 1 {1000 * DX**3}
pair_style pfsph
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
compute e all pfsph/global
fix step all pfsph/integrate {fix}
run 0 post no
""")
    n = lmp.extract_global("nlocal")
    return n, lmp.numpy.extract_atom("x")[:n].copy()


def forces_for(lmp, n, F, v):
    Fv = lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)
    Fv[:n] = F.reshape(n, 9)
    lmp.numpy.extract_atom("v")[:n] = v
    lmp.command("run 0 post no")
    return np.array(lmp.numpy.extract_atom("f")[:n])


def rotation(theta, axis):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


@pytest.mark.parametrize("fix", ["kappa4 0.125 kappa2 0", "kappa4 0.125 kappa2 1"])
def test_jst_vanishes_on_a_rigidly_rotated_spinning_body(lmp, fix):
    """F = R (a rotated body) and v = omega x (x - c) + V: the JST terms exert nothing (D4 is
    exact for linear fields; the D2 sensor reads the zero pressure of a rotation). P(R) = 0 for
    the neo-Hookean material, so f is the JST force alone; compare with the same body under a
    random velocity."""
    n, X = block(lmp, fix + " angmom no")
    R = rotation(0.7, [1, 2, 3])
    x = (X - X.mean(0)) @ R.T
    lmp.numpy.extract_atom("x")[:n] = x
    omega, V = np.array([3.0, -1.0, 2.0]), np.array([0.5, 0.2, -0.1])
    f_rigid = forces_for(lmp, n, np.tile(R, (n, 1, 1)), np.cross(omega, x) + V)
    rng = np.random.default_rng(5)
    f_rand = forces_for(lmp, n, np.tile(R, (n, 1, 1)), rng.normal(size=(n, 3)))
    assert np.abs(f_rand).max() > 0
    assert np.abs(f_rigid).max() < 1e-11 * np.abs(f_rand).max()


def test_d2_spares_the_rigid_rotation_of_a_rough_body(lmp):
    """With a rough pressure field (F = I + 2 % noise) and the switch forced on, D2 acts on the
    velocity less its local rigid rotation: a spin gets a small fraction of the D2 force that a
    random velocity field of the same size gets (the uncompensated positive-weight Laplacian
    would damp the spin at the free surfaces as hard as noise)."""
    n, X = block(lmp, "kappa4 0 kappa2 1 sensor 1e-9 angmom no")
    rng = np.random.default_rng(7)
    F = np.eye(3) + 0.02 * rng.normal(size=(n, 3, 3))
    spin = np.cross([0.0, 0.0, 5.0], X - X.mean(0))
    noise = rng.normal(size=(n, 3))
    noise *= np.linalg.norm(spin) / np.linalg.norm(noise)

    def d2(v):
        lmp.command("fix step all pfsph/integrate kappa4 0 kappa2 1 sensor 1e-9 angmom no")
        f_on = forces_for(lmp, n, F, v)
        lmp.command("fix step all pfsph/integrate kappa4 0 kappa2 0 angmom no")
        return f_on - forces_for(lmp, n, F, v)

    d_spin, d_noise = d2(spin), d2(noise)
    assert np.linalg.norm(d_noise) > 0
    assert np.linalg.norm(d_spin) < 0.1 * np.linalg.norm(d_noise)


def test_d2_is_off_for_affine_motion(lmp):
    """A uniform F (affine motion) has a uniform pressure: the sensor is 0 and D2 exerts nothing
    although the velocity field is a non-rigid linear field; D4 is zero on it too."""
    n, X = block(lmp, "kappa2 1 angmom no")
    A = np.array([[0.02, 0.01, 0.0], [0.0, -0.01, 0.005], [0.003, 0.0, 0.01]])
    L = np.array([[1.0, 0.5, 0.0], [0.2, -0.4, 0.1], [0.0, 0.3, 0.6]])
    F = np.tile(np.eye(3) + A, (n, 1, 1))
    f_aff = forces_for(lmp, n, F, X @ L.T)
    f_static = forces_for(lmp, n, F, np.zeros((n, 3)))
    # the stress of a uniform F acts on the free faces only: the same with and without motion
    assert np.abs(f_aff - f_static).max() < 1e-11 * np.abs(f_static).max()
    lmp.command("compute th all pfsph/atom sensor")
    lmp.command("run 0 post no")
    assert np.abs(lmp.numpy.extract_compute("th", LMP_STYLE_ATOM, 1)[:n]).max() == 0.0


def test_d2_dissipates_and_conserves_momentum(lmp):
    """With the switch forced on and a random velocity: sum f = 0 (linear momentum) and
    sum v . f_D2 < 0 for the D2 part alone (the difference of runs with and without it)."""
    n, X = block(lmp, "kappa4 0 kappa2 1 sensor 1e-9 angmom no")
    rng = np.random.default_rng(11)
    F = np.eye(3) + 0.02 * rng.normal(size=(n, 3, 3))
    v = rng.normal(size=(n, 3))
    f_on = forces_for(lmp, n, F, v)
    lmp.command("fix step all pfsph/integrate kappa4 0 kappa2 0 angmom no")
    f_off = forces_for(lmp, n, F, v)
    d2 = f_on - f_off
    assert np.abs(d2).max() > 0
    assert np.abs(d2.sum(0)).max() < 1e-12 * np.abs(d2).max() * n
    assert np.sum(v * d2) < 0


@pytest.mark.parametrize("proj,bound", [("yes", 1e-12), ("no", None)])
def test_projection_holds_angular_momentum(lmp, proj, bound):
    """A free, spinning and vibrating block with the default JST: the projection keeps the
    angular momentum to round-off; without it JST and the evolved F change it visibly."""
    n, X = block(lmp, f"angmom {proj}")
    c = X.mean(0)
    v = np.cross([0.0, 0.0, 20.0], X - c) + 0.5 * np.sin(np.pi * (X - X.min(0)) / (N * DX))
    lmp.numpy.extract_atom("v")[:n] = v
    lmp.command("run 0 post no")
    A0 = np.array([lmp.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in (6, 7, 8)])
    lmp.command("run 200")
    A1 = np.array([lmp.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in (6, 7, 8)])
    drift = np.abs(A1 - A0).max() / np.abs(A0).max()
    if bound is not None:
        assert drift < bound, drift
    else:
        assert drift > 1e-8, drift


@pytest.mark.parametrize(
    "hratio,scheme,cfl,kappa4,outcome",
    [
        (1.2, "rk2", 0.3, "0.125", "error"),
        (1.3, "rk2", 0.3, "0.125", "runs"),
        (1.2, "verlet", 0.75, "default", "lowered"),
        (1.3, "verlet", "default", "default", "runs"),
    ],
)
def test_d4_stability_on_the_column(tmp_path, hratio, scheme, cfl, kappa4, outcome):
    """docs/theory.md (56a)-(56c): the D4 damping rate grows as h shrinks (hratio 1.2 against
    1.3), and too much of it is unstable for an explicit step.  A kappa4 the user gives that is
    not stable at the step is an ERROR naming the largest stable cfl; a default kappa4 too strong
    for the user's cfl is lowered to the largest stable value; either way what runs, runs cleanly."""
    rc, out = run_lmp(
        EXAMPLES / "bending" / "in.bending",
        vars={
            "n": 5,
            "hratio": hratio,
            "scheme": scheme,
            "cfl": cfl,
            "kappa4": kappa4,
            "tend": 0.05,
            "dumpfile": "d.dump",
        },
        cwd=tmp_path,
        timeout=300,
    )
    if outcome == "error":
        errs = error_lines(out)
        assert rc != 0 and errs, out[-2000:]
        assert re.search(r"cfl 0\.3 is not stable with scheme rk2 and kappa4 0\.125 .* largest stable cfl is", errs[0])
        return
    assert rc == 0 and not error_lines(out), out[-2000:]
    assert ("default kappa4 lowered" in out) == (outcome == "lowered")
    m = re.search(r"stability: dt omega_max = ([\d.]+), dt D4 rate = ([\d.]+), largest stable cfl ([\d.]+)", out)
    assert m, out[-2000:]
    th = read_thermo(out)[-1]
    assert np.all(th["c_e[10]"] > 0.8)  # min J: nothing inverted


COLUMN = """
units si
boundary s s s
atom_modify map array
lattice sc 0.25 origin 0 0 0
region column block -0.625 0.625 -0.625 0.625 -0.125 6.125 units box
create_box 1 column
create_atoms 1 region column
mass 1 $(1100*0.25^3)
pair_style pfsph hratio 1.3
pair_coeff * * neohookean rho 1100 E 17e6 nu 0.45
neighbor 0.25 bin
region base block INF INF INF INF INF 0.125 units box
group base region base
velocity all set 10 0 0 units box
fix clamp base pfsph/velocity 0 0 0
compute e all pfsph/global
thermo_style custom step c_e[3] c_e[19]
"""


@pytest.mark.parametrize("scheme", ["rk2", "rk3", "verlet"])
def test_each_scheme_is_stable_at_its_largest_stable_cfl(scheme):
    """docs/theory.md (56a)-(56c): at the largest stable cfl the integrator reports (f_ID[5],
    with each scheme's default dissipation) the small bending column runs 0.2 s with its energy
    balance E (+ the leapfrog's shadow term) - E0 - W_ext never increasing."""
    from lammps import lammps

    def column(cfl):
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.commands_string(COLUMN)
        lmp.command(f"fix step all pfsph/integrate scheme {scheme}" + (f" cfl {cfl!r}" if cfl else ""))
        lmp.command("run 0 post no")
        return lmp

    lmp = column(None)
    largest = lmp.extract_fix("step", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 4)
    lmp.close()
    assert 0.2 < largest < 1.2, largest
    lmp = column(largest)
    assert lmp.extract_fix("step", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 1) == pytest.approx(largest, rel=1e-12)
    every = 5
    nsteps = every * int(round(0.2 / lmp.extract_global("dt") / every))
    lmp.command(f"fix hist all vector {every} c_e[3] c_e[19]")
    lmp.command(f"run {nsteps}")
    rows = [
        [lmp.extract_fix("hist", LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, i, j) for j in range(2)]
        for i in range(nsteps // every + 1)
    ]
    lmp.close()
    E, balance = np.array(rows).T
    assert np.all(np.isfinite(E))
    assert np.diff(balance).max() <= 1e-12 * E[0], np.diff(balance).max() / E[0]
    assert 0.0 < 1.0 - E[-1] / E[0] < 0.3  # removes energy, and not all of it


def test_the_stability_estimate_does_not_depend_on_where_the_body_sits():
    """The largest stable cfl (f_ID[5]) comes from power iterations that converge to about 1 %;
    their start vector is fixed by the particles' lattice indices, so a body moved by an ulp (as
    LAMMPS's shift balancer moves it), by 1e-9 or by a third of a metre gets the same limit, to
    the round-off of its operators.  (With a start vector from the bits of X0 these moved by up
    to 0.9 % and could flip the choice of kappa4 or dt.)"""
    from lammps import lammps

    def largest(shift):
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.commands_string(COLUMN)
        if shift:
            lmp.command(f"displace_atoms all move {shift!r} 0 0 units box")
        lmp.command("fix step all pfsph/integrate")
        lmp.command("run 0 post no")
        out = lmp.extract_fix("step", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 4)
        lmp.close()
        return out

    ref = largest(0.0)
    assert 0.5 < ref < 1.2, ref
    for shift in (1e-16, 1e-15, 1e-9, 0.37):
        assert largest(shift) == pytest.approx(ref, rel=1e-9), shift


def _switches(lmp, what="sensor"):
    lmp.command(f"compute sw all pfsph/atom {what} x0")
    lmp.command("run 0 post no")
    n = lmp.extract_global("nlocal")
    return np.array(lmp.numpy.extract_compute("sw", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:n])


def test_difference_sensor_is_off_on_the_smooth_bending_column():
    """docs/theory.md (35a)-(35b): on the bending column at t = 0.1 s (a smooth field) the default
    'difference' sensor switches D2 on at no more than 5 % of the particles (the paper's 'peak'
    sensor at about half)."""
    from lammps import lammps

    counts = {}
    for form in ("difference", "peak"):
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.commands_string(COLUMN)
        lmp.command(f"fix step all pfsph/integrate sensor_form {form}" + (" kappa2 1" if form == "peak" else ""))
        lmp.command("run 0 post no")
        lmp.command(f"run {int(round(0.1 / lmp.extract_global('dt')))}")
        sw = _switches(lmp)[:, 0]
        lmp.close()
        assert np.all((sw >= 0.0) & (sw <= 1.0))
        counts[form] = np.count_nonzero(sw) / len(sw)
    assert counts["difference"] <= 0.05, counts
    assert counts["peak"] > 4 * counts["difference"], counts


def test_difference_sensor_switches_on_at_the_rod_front(tmp_path, monkeypatch):
    """The rod's velocity front (docs/theory.md (70)-(72)) at t = T/8, half-way along the rod: the
    switch reaches its cap (the stability cap of (56c)) at the front and is 0 ahead of its smeared
    tail and nearly everywhere well behind it (at most 5 % of the particles there).  The cap is
    inversely proportional to kappa2 (dt kappa2 c h eps 2 sum V w <= 0.75), so D2's strength at the
    front, kappa2 times the switch, is what does not depend on kappa2: 0.23 here for 0.3, 1.5 and
    the default 3 alike.  (With the default kappa2 the cap, 0.077, is below the smoothstep of (35b)
    wherever the switch is on; its continuity is checked in tests/core/cpp/test_jst.cpp.)"""
    from lammps import lammps

    monkeypatch.chdir(tmp_path)
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite", "-var", "periods", "0.125"])
    lmp.file(str(EXAMPLES / "rod1d" / "in.rod1d"))
    a = _switches(lmp)
    kappa2 = lmp.extract_fix("step", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 3)  # f_step[4], kappa2 in use
    lmp.close()
    assert kappa2 > 0.0
    sw, X = a[:, 0], a[:, 1]
    front = 0.5  # c T / 8 = L / 2 from the clamp at X = 0
    near = np.abs(X - front) < 0.05
    interior = (X > 0.05) & (X < 0.95)  # the cap is larger at the ends, which have fewer bonds
    assert sw[near].max() == pytest.approx(sw[interior].max(), rel=1e-12)
    assert kappa2 * sw[near].max() > 0.2, (kappa2, sw[near].max())
    behind = (X > 0.05) & (X < front - 0.15)
    ahead = X > front + 0.3
    # behind the front the exact field is uniform, but the front leaves dispersive ripples there:
    # with kappa2 1.5 and sensor 0.1 they switched D2 on at 1 of its 60 particles (X = 0.32, 0.09),
    # with the defaults (kappa2 3, sensor 0.085) at none
    assert np.count_nonzero(sw[behind]) <= 0.05 * np.count_nonzero(behind), (
        X[behind][sw[behind] > 0],
        sw[behind][sw[behind] > 0],
    )
    assert np.all(sw[ahead] == 0.0), (X[ahead][sw[ahead] > 0], sw[ahead][sw[ahead] > 0])


def test_d2_bonds_stay_off_at_a_smooth_pressure_extremum_and_on_at_a_front(tmp_path, monkeypatch):
    """docs/theory.md (35c): the low-dispersion cube at 13^3 (examples/cube_lowdisp, the exact field
    is a smooth standing wave) with the defaults: the particle switch of (35b) is on at its
    pressure extrema, yet the curvature test of the bonds keeps D2 to under 1 % of the energy over
    3T/8 (1.65 % with the defaults of before it, kappa2 1.5 and sensor 0.1, and 2.3 % with kappa2 3 and
    sensor 0.085 but no test).  At the rod's front (examples/rod1d, t = T/8), where the curvature
    changes sign, D2 still takes more than 1 % of the energy and several times D4's share."""
    from lammps import lammps

    monkeypatch.chdir(tmp_path)
    args = ["-log", "none", "-screen", "none", "-nocite"]
    cube = ["-var", "N", "13", "-var", "scheme", "default", "-var", "cfl", "0.75", "-var", "out", "c"]
    lmp = lammps(cmdargs=args + cube)
    lmp.file(str(EXAMPLES / "cube_lowdisp" / "in.cube_lowdisp"))
    e = lmp.numpy.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    energy, d4, d2 = e[2], e[15], e[16]
    lmp.command("compute sw all pfsph/atom sensor")
    lmp.command("run 0 post no")
    n = lmp.extract_global("nlocal")
    switched = np.count_nonzero(lmp.numpy.extract_compute("sw", LMP_STYLE_ATOM, LMP_TYPE_VECTOR)[:n])
    lmp.close()
    e0 = energy + d4 + d2  # no external work: the energy at the start
    assert switched > 0
    assert 0.0 < d2 < 0.01 * e0, (d2 / e0, d4 / e0)

    lmp = lammps(cmdargs=args + ["-var", "periods", "0.125"])
    lmp.file(str(EXAMPLES / "rod1d" / "in.rod1d"))
    e = lmp.numpy.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    energy, d4, d2 = e[2], e[15], e[16]
    lmp.close()
    assert d2 > 0.01 * (energy + d4 + d2) and d2 > 5 * d4, (d2, d4, energy)
