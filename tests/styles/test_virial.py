"""LAMMPS's pressure (thermo press, pxx ..., compute pressure) reads the pair's virial.  For a
continuum body the virial of the internal forces is sum_a x_a (x) f_a = -sum_a V_a P_a F_a^T (the
Kirchhoff stress over the reference volume), which pair pfsph tallies from the end-of-step F on
the steps that ask for it; the kinetic part is LAMMPS's own sum m v v."""

from __future__ import annotations

import numpy as np
import pytest

from lammps import lammps


def _stretched_block(dim: int, scheme: str):
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    region = "block 0 0.4 0 0.3 0 0.2" if dim == 3 else "block 0 0.4 0 0.3 -0.05 0.05"
    lmp.commands_string(f"""
units si
dimension {dim}
boundary s s {"s" if dim == 3 else "p"}
atom_modify map array
lattice {"sc" if dim == 3 else "sq"} 0.05
region body {region} units box
create_box 1 body
create_atoms 1 region body
mass 1 {1000 * 0.05**dim}
pair_style pfsph
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
neighbor 0.02 bin
fix step all pfsph/integrate scheme {scheme}
compute s all pfsph/atom vol Pxx Pxy Pxz Pyx Pyy Pyz Fxx Fxy Fxz Fyx Fyy Fyz
thermo_style custom step pxx pyy pxy
run 0 post no
""")
    n = lmp.extract_global("nlocal")
    x = lmp.numpy.extract_atom("x")
    x[:n, 0] *= 1.02
    x[:n, 1] *= 0.99
    lmp.command("pfsph/set all F positions")
    return lmp, n


def _expected(lmp, n, dim):
    """(pxx, pyy, pxy) from the particles: (sum m v v - sum V P F^T) / box volume, and the virial."""
    V, *PF = np.array(lmp.numpy.extract_compute("s", 1, 2))[:n].T
    P, F = np.array(PF[:6]).T.reshape(n, 2, 3), np.array(PF[6:]).T.reshape(n, 2, 3)  # rows x and y
    tau = np.einsum("iak,ibk->iab", P, F)  # P F^T for the rows x, y (the z columns are zero in 2D)
    w = -np.array([np.sum(V * tau[:, 0, 0]), np.sum(V * tau[:, 1, 1]), np.sum(V * tau[:, 0, 1])])
    v = np.array(lmp.numpy.extract_atom("v")[:n])
    m = 1000 * 0.05**dim
    ke = m * np.array([np.sum(v[:, 0] ** 2), np.sum(v[:, 1] ** 2), np.sum(v[:, 0] * v[:, 1])])
    lo, hi = lmp.extract_box()[:2]
    L = np.array(hi) - np.array(lo)
    return (ke + w) / (L[0] * L[1] * (L[2] if dim == 3 else 1.0)), w


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_pressure_is_the_kirchhoff_virial_of_the_body(dim, scheme):
    """A block stretched 2 % along x and squeezed 1 % along y (F uniform), then let go: at the
    set-up and after 7 steps (moving), thermo pxx, pyy, pxy equal (sum m v v - sum V P F^T) / V_box
    to round-off; at the set-up the stretch gives a negative pxx (tension).  (Before, the pair
    tallied no virial and pxx was the kinetic part alone.)"""
    lmp, n = _stretched_block(dim, scheme)
    for steps in (0, 7):
        lmp.command(f"run {steps} post no")
        want, w = _expected(lmp, n, dim)
        got = np.array([lmp.get_thermo(k) for k in ("pxx", "pyy", "pxy")])
        scale = np.abs(want).max()
        assert np.abs(got - want).max() <= 1e-10 * scale, (steps, got, want)
        if steps == 0:
            assert w[0] < 0.0 and got[0] < 0.0  # tension along x
    lmp.close()
