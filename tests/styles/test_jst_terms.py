"""The JST terms of fix pfsph/integrate (docs/theory.md (30)-(38), (17)-(18), §5): both vanish on rigid and
affine motion; the angular-momentum projection holds the angular momentum; the bending column
gives the same trajectory on 1, 2 and 4 ranks."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import EXAMPLES, run_lmp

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
    "hratio,kappa4,warned,lowered",
    [(1.2, "0.125", True, False), (1.3, "default", False, False), (1.2, "default", False, True)],
)
def test_d4_rate_bound(tmp_path, hratio, kappa4, warned, lowered):
    """kappa4 = 1/8 is stable on the columns at hratio 1.3 (D4 rate bound 5.7) but not at 1.2
    (bound 8.0, J < 0 after 56 steps): a kappa4 the user gives is kept with a warning naming a
    safe value; the default is lowered to the safe bound, and the column then runs."""
    rc, out = run_lmp(
        EXAMPLES / "bending" / "in.bending",
        vars={"hratio": hratio, "kappa4": kappa4, "tend": 0.002 if warned else 0.03, "dumpfile": "d.dump"},
        cwd=tmp_path,
        timeout=300,
    )
    assert rc == 0, out[-2000:]
    lines = [ln for ln in out.splitlines() if ln.startswith("WARNING") and "D4 rate bound" in ln]
    assert bool(lines) == warned, out[-2000:]
    if warned:
        assert "use kappa4 0.06" in lines[0]
    assert ("default kappa4 lowered" in out) == lowered
