"""The LAMMPS-free core (kernel.h, material.h) through its C API pfsphcore.so (ctypes).

Kernel (docs/theory.md (7)-(9)): the Wendland C2 kernel integrates to one in 1D/2D/3D, vanishes
at and beyond its support 2h, and its (1/r) dW/dr and Laplacian agree with finite differences
of W taken in Cartesian coordinates.
Materials (§7): P = dpsi/dF by finite differences for the linear and the neo-Hookean model in
1D/2D/3D, P(I) = 0 and psi(I) = 0, P(R) = 0 for a rotation with neo-Hookean, the small-strain
tangent of neo-Hookean equals linear elasticity, and c_p = sqrt((lambda + 2 mu)/rho)
(1D linear rod: sqrt(E/rho)), including the numbers of the table in §7.4.
"""

import numpy as np
import pytest

from _physics_helpers import kernel_eval, lame, material_eval, rotation

DIMS = [1, 2, 3]
HS = [0.013, 0.7, 2.5]


# ---------------------------------------------------------------- kernel


def _radial_integral(dim, h, npts=40):
    """int W dV over the support, Gauss-Legendre on [0, 2h] (W is a polynomial in r)"""
    t, w = np.polynomial.legendre.leggauss(npts)
    r = h * (t + 1.0)  # [0, 2h]
    wr = h * w
    W = np.array([kernel_eval(dim, h, ri)[0] for ri in r])
    shell = {1: 2.0 * np.ones_like(r), 2: 2.0 * np.pi * r, 3: 4.0 * np.pi * r**2}[dim]
    return float(np.sum(wr * shell * W))


@pytest.mark.parametrize("h", HS)
@pytest.mark.parametrize("dim", DIMS)
def test_kernel_normalised(dim, h):
    assert abs(_radial_integral(dim, h) - 1.0) <= 1e-13


@pytest.mark.parametrize("dim", DIMS)
def test_kernel_normalised_cartesian_quadrature(dim):
    """independent of the radial formula: a tensor-product midpoint rule on a fine grid"""
    h = 0.5
    m = {1: 4001, 2: 201, 3: 61}[dim]
    s = np.linspace(-2 * h, 2 * h, m + 1)
    c = 0.5 * (s[1:] + s[:-1])
    d = s[1] - s[0]
    grids = np.meshgrid(*([c] * dim), indexing="ij")
    r = np.sqrt(sum(g**2 for g in grids)).ravel()
    W = np.array([kernel_eval(dim, h, ri)[0] for ri in r])
    total = W.sum() * d**dim
    tol = {1: 1e-12, 2: 1e-9, 3: 2e-8}[dim]  # midpoint-rule error (measured 3e-14, 1.3e-10, 3.9e-9)
    assert abs(total - 1.0) <= tol


@pytest.mark.parametrize("dim", DIMS)
def test_kernel_support_and_smoothness(dim):
    h = 0.7
    for r in [2 * h, 2 * h * (1 + 1e-12), 3 * h, 100 * h]:
        assert kernel_eval(dim, h, r) == (0.0, 0.0, 0.0)
    # W, W' and W'' go to zero continuously at the support edge (C2 kernel)
    w, dw_r, lap = kernel_eval(dim, h, 2 * h * (1 - 1e-4))
    w0 = kernel_eval(dim, h, 0.0)[0]
    assert 0.0 < w <= 1e-12 * w0
    assert abs(dw_r * 2 * h) <= 1e-6 * w0 / h
    assert abs(lap) <= 1e-6 * w0 / h**2
    # monotone decreasing, positive, finite (1/r) dW/dr at r = 0
    rs = np.linspace(0, 2 * h, 200, endpoint=False)
    W = np.array([kernel_eval(dim, h, r)[0] for r in rs])
    assert np.all(W > 0) and np.all(np.diff(W) < 0)
    alpha = {1: 3 / (4 * h), 2: 7 / (4 * np.pi * h**2), 3: 21 / (16 * np.pi * h**3)}[dim]
    assert w0 == pytest.approx(alpha, rel=1e-14)
    assert kernel_eval(dim, h, 0.0)[1] == pytest.approx(-5 * alpha / h**2, rel=1e-14)


def _W_at(dim, h, X):
    return kernel_eval(dim, h, float(np.linalg.norm(X)))[0]


@pytest.mark.parametrize("dim", DIMS)
def test_kernel_gradient_and_laplacian_match_finite_differences(dim):
    rng = np.random.default_rng(3)
    h = 0.8
    for _ in range(40):
        X = rng.normal(size=dim)
        X *= rng.uniform(0.05, 1.95) * h / np.linalg.norm(X)
        w, dw_r, lap = kernel_eval(dim, h, float(np.linalg.norm(X)))
        grad = dw_r * X
        # central differences in Cartesian coordinates (the Laplacian Richardson-extrapolated)
        dg = 1e-5 * h
        dl = 2e-3 * h
        g_fd = np.zeros(dim)
        l1 = l2 = 0.0
        for k in range(dim):
            e = np.zeros(dim)
            e[k] = 1.0
            g_fd[k] = (_W_at(dim, h, X + dg * e) - _W_at(dim, h, X - dg * e)) / (2 * dg)
            l1 += (_W_at(dim, h, X + dl * e) - 2 * w + _W_at(dim, h, X - dl * e)) / dl**2
            l2 += (_W_at(dim, h, X + 0.5 * dl * e) - 2 * w + _W_at(dim, h, X - 0.5 * dl * e)) / (0.5 * dl) ** 2
        l_fd = (4 * l2 - l1) / 3
        gscale = 5 * kernel_eval(dim, h, 0.0)[0] / h  # ~ max |W'|
        lscale = 5 * kernel_eval(dim, h, 0.0)[0] / h**2  # ~ max |lap W|
        assert np.abs(grad - g_fd).max() <= 1e-9 * gscale, (X, grad, g_fd)
        assert abs(lap - l_fd) <= 1e-8 * lscale, (X, lap, l_fd)


@pytest.mark.parametrize("dim", DIMS)
def test_kernel_radial_derivatives_match_finite_differences(dim):
    """dW/dr = r (1/r dW/dr) and lap = W'' + (d-1) W'/r, with W', W'' by 1D differences"""
    h = 1.1
    for q in np.linspace(0.05, 1.95, 39):
        r = q * h
        w, dw_r, lap = kernel_eval(dim, h, r)

        def diffs(d, r=r, w=w):
            wp, wm = kernel_eval(dim, h, r + d)[0], kernel_eval(dim, h, r - d)[0]
            return (wp - wm) / (2 * d), (wp - 2 * w + wm) / d**2

        # Richardson-extrapolated central differences (truncation O(d^4))
        d = 1e-3 * h
        a1, a2 = diffs(d)
        b1, b2 = diffs(0.5 * d)
        w1 = (4 * b1 - a1) / 3
        w2 = (4 * b2 - a2) / 3
        scale = kernel_eval(dim, h, 0.0)[0]
        assert abs(dw_r * r - w1) <= 1e-10 * scale / h, (q, dw_r * r, w1)
        assert abs(lap - (w2 + (dim - 1) * w1 / r)) <= 1e-7 * scale / h**2, (q, lap, w2)


def test_kernel_rejects_bad_arguments():
    import ctypes

    from _physics_helpers import core

    out = (ctypes.c_double * 3)()
    assert core().pfsph_kernel_eval(4, 1.0, 0.5, out) != 0
    assert core().pfsph_kernel_eval(0, 1.0, 0.5, out) != 0
    assert core().pfsph_kernel_eval(3, 0.0, 0.5, out) != 0
    assert core().pfsph_kernel_eval(3, -1.0, 0.5, out) != 0


# ---------------------------------------------------------------- materials

MODELS = ["linear", "neohookean"]
E, NU, RHO = 2.0e7, 0.35, 1200.0


def _psi(model, dim, F):
    return material_eval(model, dim, F, rho=RHO, E=E, nu=NU)[1]


def _random_F(dim, rng, amp):
    F = np.eye(dim) + amp * rng.normal(size=(dim, dim))
    if np.linalg.det(F) <= 0.2:
        F = np.eye(dim) + 0.5 * (F - np.eye(dim))
    return F


@pytest.mark.parametrize("amp", [0.02, 0.3])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("dim", DIMS)
def test_stress_is_energy_derivative(dim, model, amp):
    rng = np.random.default_rng(5 + dim)
    for _ in range(10):
        F = _random_F(dim, rng, amp)
        P, psi, _ = material_eval(model, dim, F, rho=RHO, E=E, nu=NU)
        eps = 1e-6
        P_fd = np.zeros((dim, dim))
        for i in range(dim):
            for j in range(dim):
                dF = np.zeros((dim, dim))
                dF[i, j] = eps
                P_fd[i, j] = (_psi(model, dim, F + dF) - _psi(model, dim, F - dF)) / (2 * eps)
        scale = max(np.abs(P).max(), 1e-3 * E)
        assert np.abs(P - P_fd).max() <= 1e-6 * scale, (F, P, P_fd)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("dim", DIMS)
def test_reference_state_is_stress_and_energy_free(dim, model):
    P, psi, _ = material_eval(model, dim, np.eye(dim), rho=RHO, E=E, nu=NU)
    assert np.abs(P).max() <= 1e-9 * E
    assert abs(psi) <= 1e-9 * E


@pytest.mark.parametrize("dim", [2, 3])
def test_neohookean_is_frame_invariant(dim):
    rng = np.random.default_rng(7)
    for _ in range(20):
        R = rotation(dim, rng)
        P, psi, _ = material_eval("neohookean", dim, R, rho=RHO, E=E, nu=NU)
        assert np.abs(P).max() <= 1e-9 * E, P
        assert abs(psi) <= 1e-9 * E
        # objectivity: P(RF) = R P(F), psi(RF) = psi(F)
        F = _random_F(dim, rng, 0.2)
        PF, psiF, _ = material_eval("neohookean", dim, F, rho=RHO, E=E, nu=NU)
        PRF, psiRF, _ = material_eval("neohookean", dim, R @ F, rho=RHO, E=E, nu=NU)
        assert np.abs(PRF - R @ PF).max() <= 1e-9 * E
        assert psiRF == pytest.approx(psiF, rel=1e-10, abs=1e-9 * E)


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_model_is_not_frame_invariant(dim):
    """the linear model is small-strain only (§7.2): a finite rotation does stress it"""
    R = rotation(dim, np.random.default_rng(8))
    P, _, _ = material_eval("linear", dim, R, rho=RHO, E=E, nu=NU)
    assert np.abs(P).max() > 1e-3 * E


@pytest.mark.parametrize("dim", [2, 3])
def test_neohookean_small_strain_tangent_is_linear_elasticity(dim):
    rng = np.random.default_rng(9)
    for _ in range(10):
        H = rng.normal(size=(dim, dim))
        t = 1e-6
        Pn = material_eval("neohookean", dim, np.eye(dim) + t * H, rho=RHO, E=E, nu=NU)[0]
        Pl = material_eval("linear", dim, np.eye(dim) + t * H, rho=RHO, E=E, nu=NU)[0]
        # both are lambda tr(eps) I + 2 mu eps + O(t^2)
        lam, mu = lame(E, NU)
        eps = 0.5 * (H + H.T)
        P_exact = t * (lam * np.trace(eps) * np.eye(dim) + 2 * mu * eps)
        assert np.abs(Pl - P_exact).max() <= 1e-9 * np.abs(P_exact).max()
        assert np.abs(Pn - P_exact).max() <= 1e-4 * np.abs(P_exact).max()


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("dim", DIMS)
def test_pwave_speed(dim, model):
    lam, mu = lame(E, NU)
    _, _, cp = material_eval(model, dim, np.eye(dim), rho=RHO, E=E, nu=NU)
    if model == "linear" and dim == 1:
        expected = np.sqrt(E / RHO)  # the uniaxial rod
    else:
        expected = np.sqrt((lam + 2 * mu) / RHO)
    assert cp == pytest.approx(expected, rel=1e-14)


def test_pwave_speed_1d_linear_rod_without_nu():
    P, psi, cp = material_eval("linear", 1, np.array([[1.001]]), rho=8000.0, E=200e9, nu=None)
    assert cp == pytest.approx(5000.0, rel=1e-14)
    assert P[0, 0] == pytest.approx(200e9 * 1e-3, rel=1e-9)
    assert psi == pytest.approx(0.5 * 200e9 * 1e-6, rel=1e-9)


@pytest.mark.parametrize(
    "E_, nu, rho, cp_table",
    [
        (17e6, 0.45, 1100.0, 242.1),  # columns (seed text)
        (17e6, 0.49, 1100.0, 514.3),  # columns (seed captions)
        (17e6, 0.499, 1100.0, 1607.0),  # locking test
        (1e6, 0.4, 1000.0, 46.29),  # punch
        (21e9, 0.3, 7000.0, 2009.6),  # tensile cube
    ],
)
def test_pwave_speed_table(E_, nu, rho, cp_table):
    for dim in (2, 3):
        cp = material_eval("neohookean", dim, np.eye(dim), rho=rho, E=E_, nu=nu)[2]
        assert cp == pytest.approx(cp_table, rel=6e-4)


def test_material_rejects_bad_parameters():
    with pytest.raises(ValueError):
        material_eval("neohookean", 3, np.eye(3), rho=-1.0)
    with pytest.raises(ValueError):
        material_eval("neohookean", 3, np.eye(3), nu=0.5)
    with pytest.raises(ValueError):
        material_eval("neohookean", 3, np.eye(3), nu=None)  # nu is needed except for the 1D rod
