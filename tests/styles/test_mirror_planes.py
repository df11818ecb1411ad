"""Mirror-image planes (fix pfsph/symmetry) are part of the reference bonds: they must be the
same planes whenever the body runs, and they must reproduce a uniform stress state."""

from __future__ import annotations

import numpy as np
import pytest

from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY

N = 11
DX = 1.0 / (N - 1)
BLOCK = f"""
units si
boundary f f f
atom_modify map array
atom_modify sort 0 0
lattice sc {DX}
region box block -0.4 1.4 -0.4 1.4 -0.4 1.4 units box
region cube block {-0.5 * DX} {1 + 0.5 * DX} {-0.5 * DX} {1 + 0.5 * DX} {-0.5 * DX} {1 + 0.5 * DX} units box
create_box 1 box
create_atoms 1 region cube
mass 1 {1100 * DX**3}
pair_style pfsph
pair_coeff * * linear rho 1100 E 17e6 nu 0.45
neighbor {DX} bin
"""
PLANES = ["fix sx all pfsph/symmetry x 0.0", "fix sy all pfsph/symmetry y 0.0", "fix sz all pfsph/symmetry z 0.0"]


def test_uniform_stress_is_in_equilibrium_next_to_three_symmetry_planes(lmp):
    """A uniform stretch x = (I + A) X is consistent with symmetry planes at 0; the stress is
    uniform, so every particle away from the free faces (at 1) must feel no force — including
    the corner where three planes meet (the images of images must be neither missing nor
    duplicated)."""
    lmp.commands_string(BLOCK + "\n".join(PLANES) + "\nfix step all pfsph/integrate kappa4 0 kappa2 0\nrun 0 post no")
    n = lmp.extract_global("nlocal")
    X = lmp.numpy.extract_atom("x")[:n].copy()
    A = np.diag([0.01, 0.02, 0.03])
    x = lmp.numpy.extract_atom("x")
    x[:n] = X + X @ A.T
    lmp.commands_string("pfsph/set all F positions\nrun 0 post no")
    F = lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:n].reshape(n, 3, 3)
    assert np.abs(F - (np.eye(3) + A)).max() < 1e-13
    f = lmp.numpy.extract_atom("f")[:n]
    # a particle feels a free face through its partners' corrections: two supports 2h away
    far = X.max(axis=1) < 1.0 - 2 * 2.6 * DX - 1e-9
    assert far.sum() >= 8
    scale = np.abs(f).max()  # the free faces carry forces of this size
    assert scale > 0
    assert np.abs(f[far]).max() < 1e-12 * scale


def test_plane_added_after_the_first_run_is_an_error(lmp):
    lmp.commands_string(BLOCK + PLANES[0] + "\nfix step all pfsph/integrate\nrun 0 post no")
    lmp.command(PLANES[1])
    with pytest.raises(
        Exception, match=r"ERROR: fix pfsph/symmetry: the reference bonds were built with the mirror planes"
    ):
        lmp.command("run 0 post no")


def test_plane_missing_after_read_restart_is_an_error(tmp_path):
    from conftest import run_lmp

    first = BLOCK + PLANES[0] + f"\nfix step all pfsph/integrate\nrun 5\nwrite_restart {tmp_path}/r.restart\n"
    rc, out = run_lmp(first, cwd=tmp_path)
    assert rc == 0, out[-2000:]
    second = f"""read_restart {tmp_path}/r.restart
pair_style pfsph
pair_coeff * * linear rho 1100 E 17e6 nu 0.45
fix step all pfsph/integrate
run 5
"""
    rc, out = run_lmp(second, cwd=tmp_path)
    assert rc != 0
    assert any(
        "mirror planes [ x=0(symmetric) ] but the planes now are [ ]" in ln
        for ln in out.splitlines()
        if ln.startswith("ERROR")
    ), out[-2000:]
    rc, out = run_lmp(second.replace("fix step", PLANES[0] + "\nfix step"), cwd=tmp_path)
    assert rc == 0, out[-2000:]


def test_plane_normal_to_a_missing_dimension_is_an_error(lmp):
    lmp.commands_string("""
units si
dimension 2
boundary f f p
atom_modify map array
lattice sq 0.1
region box block -0.5 2 -0.5 0.5 -0.5 0.5 units box
region line block -0.05 1.05 -0.05 0.05 -0.5 0.5 units box
create_box 1 box
create_atoms 1 region line
mass 1 100
pair_style pfsph dim 1
pair_coeff * * linear rho 1000 E 1e6
fix sy all pfsph/symmetry y 0.0
fix step all pfsph/integrate
""")
    with pytest.raises(
        Exception, match=r"ERROR: fix sy pfsph/symmetry: a plane normal to y does not exist in a dim 1 model"
    ):
        lmp.command("run 0")
