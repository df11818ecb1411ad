"""Discrete identities of the corrected-SPH operators (docs/theory.md §3, (20)-(21), (30)-(38), (15), (19), (26), (27), (32)),
checked on small free lattice blocks inside an in-process LAMMPS.

* the corrected gradient is exact for linear fields at every particle, corners included,
  for both corrections, in 1D / 2D / 3D (F of an affine map x = A X + c is A);
* a rigid rotation x = R X + c gives F = R, P = 0 and f = 0 (neo-Hookean);
* the JST term D4 = -kappa4 c_p hmin^3 L*(rho0 L v) vanishes on affine velocity fields, and on
  random ones it conserves linear momentum (sum_a V_a D4_a = 0) and only removes energy
  (sum_a V_a v_a . D4_a < 0); with F = I the stress is zero so atom->f = V D4;
* the pairwise momentum flux conserves linear momentum for any F, and under formulation disp
  (P from the position-based F) it also exerts no net torque;
* the plugin's F from positions, momentum flux (M1) and D4 agree with an independent dense NumPy
  implementation of docs/theory.md (7)-(9), (11)-(14), (20)-(21), (17)-(18), §5 and §C2 (catches wrong scalings such as
  h in place of hmin, or c_p, which the identities above cannot see).
"""

import numpy as np
import pytest

from _physics_helpers import (
    DX,
    E_MOD,
    LINEAR,
    NEOHOOKEAN,
    RHO,
    F_view,
    atom_view,
    cp_of,
    dims_block,
    make_block,
    peratom,
    ref_flux_force,
    ref_jst_force,
    ref_neohookean_pk1,
    ref_operators,
    rotation,
)

# (model dimension, box dimension for the 1D line, particles per edge)
CASES = {
    "1d-in-2d-box": (1, 2, 12),
    "1d-in-3d-box": (1, 3, 12),
    "2d": (2, 2, 8),
    "3d": (3, 3, 6),
}
CORRECTIONS = ["mixed", "gradient"]
GRAD_TOL = 1e-10


def _block(case, corr, material=NEOHOOKEAN, extra="", formulation="pF", pair_opts="", vol2=None):
    dim, boxd, n = CASES[case]
    lmp = make_block(
        dim,
        n,
        material=material,
        box1d_dim=boxd,
        vol2=vol2,
        pair_opts=f"correction {corr} formulation {formulation} {pair_opts}",
        extra=extra + "\nrun 0\n",
    )
    return lmp, dim, n


def _corner_mask(X, n):
    """particles at a corner of the block (every coordinate at a face)"""
    lo, hi = 0.0, (n - 1) * DX
    at_face = (np.abs(X - lo) < 1e-9) | (np.abs(X - hi) < 1e-9)
    return at_face.all(axis=1)


def _affine(dim, rng):
    A = np.eye(dim) + 0.3 * rng.normal(size=(dim, dim))
    assert np.linalg.det(A) > 0.2
    return A, rng.normal(size=dim)


def _check_F_equals(lmp, dim, A, X, n, label):
    F9 = np.array(F_view(lmp))
    F = dims_block(F9, dim)
    err = np.abs(F - A).max(axis=(1, 2)) / np.abs(A).max()
    corners = _corner_mask(X, n)
    assert corners.sum() == 2**dim
    assert err.max() <= GRAD_TOL, (
        f"{label}: corrected gradient of an affine map not exact: max rel err {err.max():.3e} "
        f"(corners {err[corners].max():.3e}) at particle index {int(err.argmax())}"
    )
    # the out-of-plane part of F stays the identity
    F3 = F9.reshape(-1, 3, 3)
    rest = F3.copy()
    rest[:, :dim, :dim] = np.eye(dim)
    assert np.abs(rest - np.eye(3)).max() <= 1e-14


@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_gradient_of_affine_map_exact_via_pfsph_set(case, corr):
    rng = np.random.default_rng(11)
    lmp, dim, n = _block(case, corr)
    try:
        x = atom_view(lmp, "x")
        X = x[:, :dim].copy()
        A, c = _affine(dim, rng)
        x[:, :dim] = X @ A.T + c
        lmp.command("pfsph/set all F positions")
        _check_F_equals(lmp, dim, A, X, n, f"{case}/{corr} pfsph/set")
    finally:
        lmp.close()


@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_gradient_of_affine_map_exact_via_formulation_disp(case, corr):
    rng = np.random.default_rng(12)
    lmp, dim, n = _block(case, corr, formulation="disp", extra="compute s all pfsph/atom x0 y0 z0")
    try:
        x = atom_view(lmp, "x")
        X = x[:, :dim].copy()
        A, c = _affine(dim, rng)
        x[:, :dim] = X @ A.T + c
        lmp.command("run 0")
        # compare against the stored reference positions of the plugin
        X0 = peratom(lmp, "s")[:, :dim]
        x = atom_view(lmp, "x")
        assert np.abs(x[:, :dim] - (X0 @ A.T + c)).max() < 1e-12
        _check_F_equals(lmp, dim, A, X0, n, f"{case}/{corr} disp")
    finally:
        lmp.close()


@pytest.mark.parametrize("formulation", ["pF", "disp"])
@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", ["2d", "3d"])
def test_rigid_rotation_gives_zero_stress_and_force(case, corr, formulation):
    rng = np.random.default_rng(13)
    lmp, dim, n = _block(
        case, corr, formulation=formulation, extra="compute s all pfsph/atom Pxx Pxy Pxz Pyx Pyy Pyz Pzx Pzy Pzz J"
    )
    try:
        x = atom_view(lmp, "x")
        X = x[:, :dim].copy()
        R = rotation(dim, rng)
        c = rng.normal(size=dim)
        x[:, :dim] = X @ R.T + c
        if formulation == "pF":
            lmp.command("pfsph/set all F positions")
        lmp.command("run 0")
        F = dims_block(np.array(F_view(lmp)), dim)
        assert np.abs(F - R).max() <= GRAD_TOL
        s = peratom(lmp, "s")
        P = s[:, :9]
        J = s[:, 9]
        assert np.abs(J - 1.0).max() <= 1e-12
        assert np.abs(P).max() <= 1e-10 * E_MOD, f"P under a rigid rotation: {np.abs(P).max():.3e}"
        f = atom_view(lmp, "f")[:, :dim]
        fscale = E_MOD * DX ** (dim - 1)  # |V dp/dt| of a unit strain gradient over dx
        assert np.abs(f).max() <= 1e-10 * fscale, (
            f"force under a rigid rotation: {np.abs(f).max():.3e} (scale {fscale:.3e})"
        )
    finally:
        lmp.close()


def _jst_block(case, corr, kappa4=0.05, **kw):
    return _block(case, corr, extra=f"fix step all pfsph/integrate kappa4 {kappa4}", **kw)


def _forces_for_velocity(lmp, dim, vel):
    v = atom_view(lmp, "v")
    v[:, :] = 0.0
    v[:, :dim] = vel
    lmp.command("run 0")
    return np.array(atom_view(lmp, "f")[:, :dim])


def _affine_velocity(dim, Xc, rng):
    """rigid rotation + uniform translation + linear (symmetric) stretch, |v| = O(1) m/s"""
    c = rng.normal(size=dim)
    if dim == 1:
        return c + 5.0 * Xc
    S = rng.normal(size=(dim, dim))
    S = 0.5 * (S + S.T)
    if dim == 2:
        W = np.array([[0.0, -1.0], [1.0, 0.0]]) * rng.normal()
    else:
        w = rng.normal(size=3)
        W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return c + Xc @ (5.0 * (S + W)).T


@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_jst_vanishes_on_affine_velocity(case, corr):
    rng = np.random.default_rng(14)
    lmp, dim, n = _jst_block(case, corr)
    try:
        X = atom_view(lmp, "x")[:, :dim].copy()
        Xc = X - X.mean(axis=0)
        va = _affine_velocity(dim, Xc, rng)
        fa = _forces_for_velocity(lmp, dim, va)
        vr = rng.normal(size=va.shape) * np.abs(va).max()
        fr = _forces_for_velocity(lmp, dim, vr)
        # F = I throughout: no stress, f is V D4 alone
        assert np.abs(dims_block(np.array(F_view(lmp)), dim) - np.eye(dim)).max() == 0.0
        assert np.abs(fr).max() > 0.0, "kappa4 > 0 but a random velocity field is not damped"
        ratio = np.abs(fa).max() / np.abs(fr).max()
        assert ratio <= 1e-12, f"D4 on an affine velocity field: |f|/|f_random| = {ratio:.3e}"
    finally:
        lmp.close()


@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_jst_conservative_and_dissipative_on_random_velocity(case, corr):
    rng = np.random.default_rng(15)
    lmp, dim, n = _jst_block(case, corr)
    try:
        for trial in range(3):
            vr = rng.normal(size=(n**dim, dim))
            if trial == 2:  # a smooth field plus noise
                X = atom_view(lmp, "x")[:, :dim]
                vr = np.sin(7.0 * X + 1.0) + 0.1 * vr
            fr = _forces_for_velocity(lmp, dim, vr)
            # sum_a V_a D4_a = 0: linear momentum is not changed by the dissipation
            mom = np.abs(fr.sum(axis=0)).max() / np.abs(fr).sum(axis=0).max()
            assert mom <= 1e-13, f"sum V D4 = {fr.sum(axis=0)} (relative {mom:.3e})"
            # sum_a V_a v_a . D4_a <= 0: the dissipation only removes kinetic energy
            power = float((vr * fr).sum())
            scale = float(np.abs(vr * fr).sum())
            assert power < -1e-3 * scale, f"JST power sum v.f = {power:.6e} (scale {scale:.3e}) is not dissipative"
    finally:
        lmp.close()


@pytest.mark.parametrize("material", ["neohookean", "linear"])
@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_momentum_flux_conserves_linear_momentum_for_random_F(case, corr, material):
    rng = np.random.default_rng(16)
    mat = NEOHOOKEAN if material == "neohookean" else LINEAR
    lmp, dim, n = _block(case, corr, material=mat)
    try:
        Fv = F_view(lmp)
        F3 = np.tile(np.eye(3), (len(Fv), 1, 1))
        F3[:, :dim, :dim] += 0.05 * rng.normal(size=(len(Fv), dim, dim))
        Fv[:, :] = F3.reshape(-1, 9)
        lmp.command("run 0")
        # the random F survived the run (pF keeps the evolved F) ...
        assert np.abs(np.array(F_view(lmp)) - F3.reshape(-1, 9)).max() == 0.0
        f = np.array(atom_view(lmp, "f")[:, :dim])
        total = np.abs(f.sum(axis=0)).max()
        scale = np.abs(f).sum(axis=0).max()
        assert scale > 1e-3 * E_MOD * DX ** (dim - 1)
        assert total <= 1e-13 * scale, f"sum_a f_a = {f.sum(axis=0)} (relative {total / scale:.3e})"
    finally:
        lmp.close()


@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", ["2d", "3d"])
def test_disp_flux_exerts_no_net_torque(case, corr):
    """P from the position-based F: sum_a x_a x f_a = -sum_a V_a eps:(P_a F_a^T) = 0."""
    rng = np.random.default_rng(17)
    lmp, dim, n = _block(case, corr, formulation="disp")
    try:
        x = atom_view(lmp, "x")
        X = x[:, :dim].copy()
        R = rotation(dim, rng)
        x[:, :dim] = (X + 0.02 * rng.normal(size=X.shape)) @ R.T + rng.normal(size=dim)
        lmp.command("run 0")
        x = np.array(atom_view(lmp, "x")[:, :dim])
        f = np.array(atom_view(lmp, "f")[:, :dim])
        if dim == 2:
            tq = x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0]
            torque = np.array([tq.sum()])
            scale = np.abs(tq).sum()
        else:
            tq = np.cross(x, f)
            torque = tq.sum(axis=0)
            scale = np.abs(tq).sum(axis=0).max()
        assert scale > 1e-3 * E_MOD * DX**dim
        assert np.abs(f.sum(axis=0)).max() <= 1e-13 * np.abs(f).sum(axis=0).max()
        assert np.abs(torque).max() <= 1e-12 * scale, (
            f"net torque {torque} (relative {np.abs(torque).max() / scale:.3e})"
        )
    finally:
        lmp.close()


# ---------------------------------------------------------------- against a dense reference

REF_TOL = 1e-12
# (hratio, volume ratio of the type-2 particles or None): uniform V; a wider kernel; and a
# random mix of two volumes, where h = hratio * max V^(1/d) while D4 scales with min V^(1/d)
VARIANTS = {"uniform": (1.3, None), "hratio1.7": (1.7, None), "twovolumes": (1.3, 0.7)}


def _ref_block(case, corr, variant, **kw):
    hratio, vol2 = VARIANTS[variant]
    return _block(case, corr, pair_opts=f"hratio {hratio}", vol2=vol2, **kw)


def _reference_setup(lmp, dim, variant):
    hratio, vol2 = VARIANTS[variant]
    X = np.array(atom_view(lmp, "x")[:, :dim])
    typ = np.array(lmp.numpy.extract_atom("type")[: len(X)])
    V = np.where(typ == 2, (vol2 or 1.0) * DX**dim, DX**dim)
    if vol2 is not None:
        assert 0.2 < (typ == 2).mean() < 0.8
    return X, V, hratio * V.max() ** (1.0 / dim)


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_F_from_positions_matches_reference(case, corr, variant):
    rng = np.random.default_rng(21)
    lmp, dim, n = _ref_block(case, corr, variant)
    try:
        X, V, h = _reference_setup(lmp, dim, variant)
        G, _ = ref_operators(X, V, h, mixed=(corr == "mixed"))
        u = 0.01 * rng.normal(size=X.shape)  # a non-affine displacement
        x = atom_view(lmp, "x")
        x[:, :dim] = X + u
        lmp.command("pfsph/set all F positions")
        du = u[None, :, :] - u[:, None, :]  # u_b - u_a
        Fref = np.eye(dim) + np.einsum("b,abi,abj->aij", V, du, G)
        F = dims_block(np.array(F_view(lmp)), dim)
        err = np.abs(F - Fref).max() / np.abs(Fref - np.eye(dim)).max()
        assert err <= REF_TOL, f"F from positions vs reference: {err:.3e}"
    finally:
        lmp.close()


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_momentum_flux_matches_reference(case, corr, variant):
    rng = np.random.default_rng(22)
    lmp, dim, n = _ref_block(case, corr, variant)
    try:
        X, V, h = _reference_setup(lmp, dim, variant)
        Fv = F_view(lmp)
        F3 = np.tile(np.eye(3), (len(X), 1, 1))
        F3[:, :dim, :dim] += 0.05 * rng.normal(size=(len(X), dim, dim))
        Fv[:, :] = F3.reshape(-1, 9)
        lmp.command("run 0")
        f = np.array(atom_view(lmp, "f")[:, :dim])
        fref = ref_flux_force(X, V, h, ref_neohookean_pk1(F3[:, :dim, :dim], dim), mixed=(corr == "mixed"))
        err = np.abs(f - fref).max() / np.abs(fref).max()
        assert err <= REF_TOL, f"momentum flux vs reference (M1): {err:.3e}"
    finally:
        lmp.close()


@pytest.mark.parametrize("kappa4", [0.05, 1.0 / 1024.0])
@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("corr", CORRECTIONS)
@pytest.mark.parametrize("case", list(CASES))
def test_jst_matches_reference(case, corr, variant, kappa4):
    rng = np.random.default_rng(23)
    hratio, vol2 = VARIANTS[variant]
    lmp, dim, n = _jst_block(case, corr, kappa4=kappa4, pair_opts=f"hratio {hratio}", vol2=vol2)
    try:
        X, V, h = _reference_setup(lmp, dim, variant)
        vr = rng.normal(size=X.shape)
        f = _forces_for_velocity(lmp, dim, vr)
        fref = ref_jst_force(X, V, h, vr, RHO, cp_of(), kappa4, mixed=(corr == "mixed"))
        err = np.abs(f - fref).max() / np.abs(fref).max()
        assert err <= REF_TOL, f"D4 vs reference (§C2): {err:.3e}"
    finally:
        lmp.close()
