"""The failure detectors of compute pfsph/global (docs/theory.md (66)-(69)) see what they are for."""

from __future__ import annotations

import numpy as np

from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR

N = 8


def block(lmp, origin):
    dx = 0.1
    lo = origin - 0.5 * dx
    hi = origin + (N - 0.5) * dx
    lmp.commands_string(f"""
units si
boundary f f f
atom_modify map array
atom_modify sort 0 0
lattice sc {dx} origin 0 0 0
region box block {lo - 0.5} {hi + 0.5} {lo - 0.5} {hi + 0.5} {lo - 0.5} {hi + 0.5} units box
region b block {lo} {hi} {lo} {hi} {lo} {hi} units box
create_box 1 box
create_atoms 1 region b
mass 1 {1000 * dx**3}
pair_style pfsph
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
compute e all pfsph/global
fix step all pfsph/integrate
run 0 post no
""")
    n = lmp.extract_global("nlocal")
    return n, lmp.numpy.extract_atom("x")[:n].copy()


def detectors(lmp):
    lmp.command("run 0 post no")
    return np.array([lmp.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in range(14)])


def test_chequerboard_reads_one_wherever_the_lattice_sits(lmp):
    """A pure chequerboard of J (so of the pressure) gives c_N = 1 and eta_p near its maximum,
    whether the lattice sites sit on multiples of dx or are shifted by half a spacing."""
    values = []
    for origin in (0.0, 0.05):
        lmp.command("clear")
        n, X = block(lmp, origin)
        idx = np.rint((X - X.min(axis=0)) / 0.1).astype(int).sum(axis=1)
        s = np.where(idx % 2, -1.0, 1.0)
        F = lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)
        Fa = np.tile(np.eye(3).ravel(), (n, 1))
        Fa[:, 0] = 1.0 + 1e-3 * s + 2e-3  # a uniform part that c_N must not count
        F[:n] = Fa
        values.append(detectors(lmp))
    for d in values:
        assert d[11] > 0.999, d[11]
        assert d[10] > 0.5, d[10]


def test_smooth_pressure_reads_small(lmp):
    """A smooth (linear) pressure field is neither rough nor chequered."""
    n, X = block(lmp, 0.0)
    F = lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)
    Fa = np.tile(np.eye(3).ravel(), (n, 1))
    Fa[:, 0] = 1.0 + 1e-3 * X[:, 0]
    F[:n] = Fa
    d = detectors(lmp)
    assert d[11] < 0.05, d[11]
    assert d[10] < 0.3, d[10]


def test_detectors_no_skips_only_the_detectors(lmp):
    """`detectors no`: elements 11-14 are NaN, every other element is the full compute's, bit for
    bit (a body set moving with a velocity field that strains it, after some steps)."""
    block(lmp, 0.0)
    lmp.commands_string("""
compute light all pfsph/global detectors no
variable vx atom 2.0*(z-0.35)
variable vz atom 1.0*(x-0.35)
velocity all set v_vx 0 v_vz
run 20 post no
""")
    full = np.array([lmp.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in range(19)])
    light = np.array([lmp.extract_compute("light", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in range(19)])
    det = slice(10, 14)
    assert np.all(np.isfinite(full)) and np.any(full[det] != 0.0)
    assert np.all(np.isnan(light[det]))
    keep = np.r_[0:10, 14:19]
    assert np.array_equal(full[keep], light[keep])
    assert full[0] > 0.0  # it moves
