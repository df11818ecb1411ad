"""Small helpers shared by the physics tests (core/test_kernel_material, core/test_exact_sum,
styles/test_identities, styles/test_conservation): building small pfsph bodies in an in-process
LAMMPS and reading the per-particle state back as numpy arrays; ctypes access to the LAMMPS-free
core library; an independent dense NumPy reference of the operators.  The lammps module is
imported only by the helpers that build a LAMMPS instance, so that the core tests need no LAMMPS.

Every body is a lattice block with spacing ``DX`` and reference volume V = DX^d (mass = rho0 V):
  dim 3   ``dimension 3``, boundary s s s, an n^3 block
  dim 2   ``dimension 2``, boundary s s p, an n^2 block (plane strain)
  dim 1   ``pair_style pfsph dim 1``: a line of n particles along x inside a 2D (or 3D) box
"""

from __future__ import annotations

import ctypes

import numpy as np

import pfsph  # noqa: F401  (preloads libmpi before the lammps module is imported)

DX = 0.1
RHO = 1000.0
E_MOD = 1.0e6
NU = 0.3
NEOHOOKEAN = f"neohookean rho {RHO:g} E {E_MOD:g} nu {NU:g}"
LINEAR = f"linear rho {RHO:g} E {E_MOD:g} nu {NU:g}"


def lame(E=E_MOD, nu=NU):
    mu = E / (2.0 * (1.0 + nu))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return lam, mu


def cp_of(E=E_MOD, nu=NU, rho=RHO):
    lam, mu = lame(E, nu)
    return np.sqrt((lam + 2.0 * mu) / rho)


def new_lmp(log=None):
    """an in-process LAMMPS instance without screen output; its log goes to ``log`` (a path) or nowhere"""
    from lammps import lammps

    return lammps(cmdargs=["-log", str(log) if log is not None else "none", "-screen", "none", "-nocite"])


def block_commands(dim, n, material=NEOHOOKEAN, pair_opts="", box1d_dim=2, dx=DX, vol2=None):
    """The commands that create an n (x n (x n)) block of pfsph particles with spacing dx.
    With vol2, about half of the particles (random) get type 2 with reference volume vol2 dx^d
    (same material): non-uniform volumes, so that dx = max V^(1/d) and hmin = min V^(1/d) differ."""
    m = n - 1
    vol = dx**dim
    if dim == 3:
        head = f"""
dimension 3
boundary s s s
atom_modify map array sort 0 0.0
lattice sc {dx}
region box block 0 {m} 0 {m} 0 {m}
create_box 1 box
create_atoms 1 region box
"""
    elif dim == 2:
        head = f"""
dimension 2
boundary s s p
atom_modify map array sort 0 0.0
lattice sq {dx}
region box block 0 {m} 0 {m} -0.5 0.5
create_box 1 box
create_atoms 1 region box
"""
    elif dim == 1:
        if box1d_dim == 2:
            head = f"""
dimension 2
boundary s f p
atom_modify map array sort 0 0.0
lattice sq {dx}
region box block -0.5 {m + 0.5} -1 1 -0.5 0.5
region line block -0.5 {m + 0.5} -0.25 0.25 -0.5 0.5
create_box 1 box
create_atoms 1 region line
"""
        else:
            head = f"""
dimension 3
boundary s f f
atom_modify map array sort 0 0.0
lattice sc {dx}
region box block -0.5 {m + 0.5} -1 1 -1 1
region line block -0.5 {m + 0.5} -0.25 0.25 -0.25 0.25
create_box 1 box
create_atoms 1 region line
"""
        pair_opts = f"dim 1 {pair_opts}"
    else:
        raise ValueError(dim)
    types = ""
    if vol2 is not None:
        head = head.replace("create_box 1 box", "create_box 2 box")
        types = f"mass 2 {RHO * vol * vol2!r}\nset group all type/fraction 2 0.5 4711\n"
    return f"""
units si
{head}
mass 1 {RHO * vol!r}
{types}pair_style pfsph {pair_opts}
pair_coeff * * {material}
neighbor {0.5 * dx} bin
"""


def make_block(dim, n, material=NEOHOOKEAN, pair_opts="", extra="", box1d_dim=2, dx=DX, vol2=None):
    """A LAMMPS instance holding the block; ``extra`` is appended before anything runs."""
    lmp = new_lmp()
    lmp.commands_string(block_commands(dim, n, material, pair_opts, box1d_dim, dx, vol2) + extra)
    nat = lmp.get_natoms()
    assert nat == n**dim, f"expected {n**dim} particles, got {nat}"
    return lmp


def nlocal(lmp):
    return lmp.extract_global("nlocal")


def atom_view(lmp, name):
    """numpy view (writable) of the owned rows of a per-atom array (x, v, f)."""
    return lmp.numpy.extract_atom(name)[: nlocal(lmp)]


def F_view(lmp):
    """numpy view (writable) of the deformation gradient, row-major 9 columns."""
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY

    return lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[: nlocal(lmp)]


def order_by_tag(lmp):
    tag = lmp.numpy.extract_atom("id")[: nlocal(lmp)]
    return np.argsort(tag)


def global_vector(lmp, cid, size):
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR

    ptr = lmp.extract_compute(cid, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    return np.array([ptr[i] for i in range(size)])


def peratom(lmp, cid):
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY

    return np.array(lmp.numpy.extract_compute(cid, LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[: nlocal(lmp)])


def dims_block(F9, dim):
    """the dim x dim block of row-major 3x3 rows"""
    return F9.reshape(-1, 3, 3)[:, :dim, :dim]


def rotation(dim, rng):
    """a random proper rotation in dim dimensions"""
    if dim == 1:
        return np.eye(1)
    if dim == 2:
        t = rng.uniform(0.3, 2.5)
        return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1.0
    return q


# --- ctypes access to the LAMMPS-free core ------------------------------------------------

_core = None


def core():
    global _core
    if _core is None:
        lib = ctypes.CDLL(str(pfsph.core_path()))
        dp = ctypes.POINTER(ctypes.c_double)
        lib.pfsph_kernel_eval.argtypes = [ctypes.c_int, ctypes.c_double, ctypes.c_double, dp]
        lib.pfsph_kernel_eval.restype = ctypes.c_int
        lib.pfsph_material_eval.argtypes = [ctypes.c_int, ctypes.c_int, dp, dp, dp, dp, dp]
        lib.pfsph_material_eval.restype = ctypes.c_int
        _core = lib
    return _core


def kernel_eval(dim, h, r):
    """(W, (1/r) dW/dr, lap W) of the Wendland C2 kernel"""
    out = (ctypes.c_double * 3)()
    rc = core().pfsph_kernel_eval(dim, h, r, out)
    assert rc == 0
    return out[0], out[1], out[2]


def material_eval(model, dim, F, rho=RHO, E=E_MOD, nu=NU):
    """(P (dim x dim), psi, c_p); model 'linear' or 'neohookean'; nu=None leaves it out"""
    par = (ctypes.c_double * 3)(rho, E, float("nan") if nu is None else nu)
    F3 = np.eye(3)
    F3[:dim, :dim] = np.asarray(F, dtype=float).reshape(dim, dim)
    Fc = (ctypes.c_double * 9)(*F3.ravel())
    P = (ctypes.c_double * 9)()
    psi = ctypes.c_double()
    cp = ctypes.c_double()
    rc = core().pfsph_material_eval(0 if model == "linear" else 1, dim, par, Fc, P, ctypes.byref(psi), ctypes.byref(cp))
    if rc != 0:
        raise ValueError("pfsph_material_eval failed")
    return np.array(P[:]).reshape(3, 3)[:dim, :dim].copy(), psi.value, cp.value


# --- an independent dense NumPy reference of the operators (docs/theory.md (7)-(9), §3, (17)-(18), §5, (30)-(38))


def ref_kernel(dim, h, r):
    """(W, (1/r) dW/dr, lap W) of the Wendland C2 kernel, docs/theory.md (7)-(9), vectorised"""
    alpha = {1: 3.0 / (4.0 * h), 2: 7.0 / (4.0 * np.pi * h**2), 3: 21.0 / (16.0 * np.pi * h**3)}[dim]
    q = r / h
    s = np.where(q < 2.0, 1.0 - 0.5 * q, 0.0)
    W = alpha * s**4 * (2.0 * q + 1.0)
    dw_r = -5.0 * alpha / h**2 * s**3
    lap = -5.0 * alpha / h**2 * s**2 * ((1.0 - 2.0 * q) + (dim - 1) * (1.0 - 0.5 * q))
    return W, dw_r, lap


def ref_operators(X, V, h, mixed=True):
    """dense G[a, b] = corrected grad of b's kernel at a (§3.1/§3.2) and Lam[a, b] (§4.3)"""
    N, dim = X.shape
    R = X[None, :, :] - X[:, None, :]  # R[a, b] = X_b - X_a
    r = np.linalg.norm(R, axis=2)
    W, dw_r, lap = ref_kernel(dim, h, r)
    gradW = dw_r[:, :, None] * (-R)  # grad_X W_b at X_a, (X_a - X_b) dW/dr / r
    VW = V[None, :] * W
    if mixed:
        S = VW.sum(axis=1)  # includes the self term V_a W(0)
        gam = (V[None, :, None] * gradW).sum(axis=1) / S[:, None]
        gbar = (gradW - W[:, :, None] * gam[:, None, :]) / S[:, None, None]
    else:
        gbar = gradW
    M = np.einsum("b,abi,abj->aij", V, gbar, R)
    Linv = np.linalg.inv(M)
    G = np.einsum("aij,abj->abi", Linv, gbar)
    beta = np.einsum("b,ab,abi->ai", V, lap, R)
    qv = np.einsum("b,ab,abi->ai", V, 0.5 * r**2, G)
    gL = np.einsum("b,ab->a", V, lap * (0.5 * r**2 - np.einsum("ai,abi->ab", qv, R))) / dim
    Lam = (lap - np.einsum("ai,abi->ab", beta, G)) / gL[:, None]
    np.fill_diagonal(Lam, 0.0)  # the self term cancels in every use
    return G, Lam


def ref_jst_force(X, V, h, v, rho0, cp, kappa4, mixed=True):
    """f_a = V_a D4_a, D4 = -kappa4 c_p hmin^3 L*(rho0 L v) (§C2)"""
    dim = X.shape[1]
    _, Lam = ref_operators(X, V, h, mixed)
    VL = Lam * V[None, :]
    Lv = VL @ v - VL.sum(axis=1)[:, None] * v
    w = rho0 * Lv
    # (L* w)_a = sum_b V_b Lam_ba w_b - w_a s_a
    Lstar = (Lam.T * V[None, :]) @ w - VL.sum(axis=1)[:, None] * w
    hmin = V.min() ** (1.0 / dim)
    return V[:, None] * (-kappa4 * cp * hmin**3 * Lstar)


def ref_neohookean_pk1(F, dim, E=E_MOD, nu=NU):
    """P of §7.1 with the out-of-plane stretches 1 (F is (N, dim, dim))"""
    mu = E / (2.0 * (1.0 + nu))
    kappa = E / (3.0 * (1.0 - 2.0 * nu))
    J = np.linalg.det(F)
    FinvT = np.transpose(np.linalg.inv(F), (0, 2, 1))
    FF = np.einsum("aij,aij->a", F, F) + (3 - dim)
    Jm23 = J ** (-2.0 / 3.0)
    return (
        mu * Jm23[:, None, None] * (F - (FF / 3.0)[:, None, None] * FinvT)
        + (kappa * (J - 1.0) * J)[:, None, None] * FinvT
    )


def ref_flux_force(X, V, h, P, mixed=True):
    """f_a = V_a sum_b V_b (P_a G_ab - P_b G_ba)   (M1); P is (N, dim, dim)"""
    G, _ = ref_operators(X, V, h, mixed)
    G = G.copy()
    idx = np.arange(len(X))
    G[idx, idx, :] = 0.0  # the self bond cancels between the two terms
    t1 = np.einsum("aij,b,abj->ai", P, V, G)  # P_a sum_b V_b G_ab
    t2 = np.einsum("b,bij,baj->ai", V, P, G)  # sum_b V_b P_b G_ba
    return V[:, None] * (t1 - t2)
