"""Mirror-image planes (fix pfsph/symmetry) are part of the reference bonds: they must be the
same planes whenever the body runs, and they must reproduce a uniform stress state."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import run_lmp
from pfsph.io import error_lines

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


def _body_2d(dx, origin, body, material):
    """The commands that make a 2D plane-strain body (region 'body' x0 x1 y0 y1) of the material
    on a square lattice of spacing dx with the given origin keyword."""
    return f"""
units si
dimension 2
boundary f f p
atom_modify map array sort 0 0
lattice sq {dx} {origin}
region box block -0.6 0.6 -0.2 0.5 -0.5 0.5 units box
region body block {body} -0.5 0.5 units box
create_box 1 box
create_atoms 1 region body
mass 1 {1100 * dx**2!r}
pair_style pfsph
pair_coeff * * {material} rho 1100 E 17e6 nu 0.45
neighbor {dx} bin"""


def _block_2d(x_lo, material, plane, fields, integrator):
    """A 2D plane-strain block x in [x_lo, 0.4], y in [0, 0.3] (particles at cell centres,
    dx = 0.05), with an optional plane at x = 0 and the initial velocity fields(x, y) -> (vx, vy);
    runs 150 steps and returns {(x0, y0) rounded: (x, y, vx, vy)} and the energy D2 removed."""
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, lammps

    dx = 0.05
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(
        _body_2d(dx, "origin 0.5 0.5 0", f"{x_lo} 0.4 0 0.3", material)
        + f"""
{plane}
fix step all pfsph/integrate {integrator}
compute e all pfsph/global
run 0 post no
"""
    )
    n = lmp.extract_global("nlocal")
    x = np.array(lmp.numpy.extract_atom("x")[:n])
    v = lmp.numpy.extract_atom("v")
    v[:n, :2] = fields(x[:, 0], x[:, 1])
    X0 = x[:, :2].copy()
    lmp.command("run 150 post no")
    x = np.array(lmp.numpy.extract_atom("x")[:n])
    v = np.array(lmp.numpy.extract_atom("v")[:n])
    d2 = lmp.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[16]
    lmp.close()
    return {tuple(np.round(X0[i] / dx * 2).astype(int)): (*x[i, :2], *v[i, :2]) for i in range(n)}, d2


@pytest.mark.parametrize(
    "plane_type,material,kappa2",
    [("symmetric", "neohookean", 0.05), ("symmetric", "linear", 0.05), ("skew", "linear", 0.0)],
)
def test_a_half_body_with_a_plane_follows_the_full_body(plane_type, material, kappa2):
    """The right half of a 2D block with a mirror plane at x = 0 against the whole block started
    with the mirrored velocity field, shear included, with D2 on (the peak sensor, which switches
    most of the body) and D4: the same trajectory to round-off (measured 1.3e-13).  A symmetric plane is an
    exact symmetry for any isotropic material; a skew plane for the linear one (for neo-Hookean
    only to first order in F - I, docs/theory.md (43)).  The skew case runs without D2: D2's
    rigid-rotation term is nonlinear in F, so with it a skew half follows the whole body only to
    first order in the strain (test_a_skew_half_with_d2_follows_the_full_body_to_first_order)."""
    L, H, A = 0.4, 0.3, 2.0
    s, c, pi = np.sin, np.cos, np.pi
    if plane_type == "symmetric":  # vx odd in x, vy even in x

        def fields(x, y):
            return np.stack(
                [A * s(pi * x / L) * c(pi * y / H), A * (c(pi * x / L) + 0.5) * s(pi * y / H) + 3 * x**2], 1
            )

    else:  # skew: vx even in x, vy odd in x

        def fields(x, y):
            return np.stack([A * c(pi * x / L) * c(pi * y / H), A * s(pi * x / L) * (1 + y / H) + 5 * x * y], 1)

    # kappa2 0.05: at 0.3 and above D2 reaches its stability cap, which comes from power
    # iterations on each body and differs between the half (with images) and the whole in the
    # third digit (D2 cap 0.638 against 0.637), and the runs then part at 1e-5
    integrator = f"kappa2 {kappa2} sensor_form peak angmom no"
    full, d2_full = _block_2d(-0.4, material, "", fields, integrator)
    half, d2_half = _block_2d(0.0, material, f"fix sym all pfsph/symmetry x 0.0 type {plane_type}", fields, integrator)
    assert len(half) == 48 and len(full) == 96
    if kappa2 > 0.0:
        assert d2_half > 0.0 and d2_full > 0.0  # D2 did act
        assert d2_full == pytest.approx(2.0 * d2_half, rel=1e-9)
    a = np.array([half[k] for k in sorted(half)])
    b = np.array([full[k] for k in sorted(half)])
    moved = np.abs(b[:, :2] - np.array([k for k in sorted(half)]) * 0.025).max()
    assert moved > 1e-3
    assert np.abs(a - b).max() <= 1e-11 * max(1.0, np.abs(b).max()), np.abs(a - b).max()


def test_a_skew_half_with_d2_follows_the_full_body_to_first_order():
    """With D2 on, a skew plane's image is a solution to first order in F - I only (D2 removes the
    rigid rotation W F, nonlinear in F, and F maps affinely across a skew plane): the half body's
    velocity error relative to the amplitude falls with the amplitude, about linearly (measured
    4.0e-3, 5.6e-4 at 2 and 0.2 m/s), while D2 does act."""
    L, H = 0.4, 0.3
    s, c, pi = np.sin, np.cos, np.pi
    errs = []
    for A in (2.0, 0.2):

        def fields(x, y, A=A):
            return np.stack([A * c(pi * x / L) * c(pi * y / H), A * s(pi * x / L) * (1 + y / H) + 2.5 * A * x * y], 1)

        integrator = "kappa2 0.05 sensor_form peak angmom no"
        full, d2_full = _block_2d(-0.4, "linear", "", fields, integrator)
        half, d2_half = _block_2d(0.0, "linear", "fix sym all pfsph/symmetry x 0.0 type skew", fields, integrator)
        assert d2_half > 0.0
        a = np.array([half[k] for k in sorted(half)])
        b = np.array([full[k] for k in sorted(half)])
        errs.append(np.abs(a - b)[:, 2:].max() / A)
    assert errs[0] < 0.01 and errs[1] < errs[0] / 5.0, errs


def _loaded_block_2d(x_lo, plane):
    """A 2D plane-strain block x in [x_lo, 0.4], y in [0, 0.3] with particles on the lattice
    points (dx = 0.05: a column lies on x = 0), clamped at y = 0, its top within |x| <= 0.1
    pushed down at 1 m/s, a body force, `fix addforce` on the particles with |x| <= 0.1 at
    mid-height, a symmetric initial velocity field, D4 and D2 on; 150 leapfrog steps.  Returns
    the positions {(i, j): (x, y)} and compute pfsph/global's elements with thermo evdwl."""
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, lammps

    dx = 0.05
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(
        _body_2d(dx, "", f"{x_lo - 0.01} 0.41 -0.01 0.31", "neohookean")
        + f"""
region base block INF INF INF 0.01 INF INF units box
group base region base
region top block -0.11 0.11 0.29 INF INF INF units box
group top region top
region mid block -0.11 0.11 0.14 0.16 INF INF units box
group mid region mid
{plane}
fix clamp base pfsph/velocity 0 0 NULL
fix punch top pfsph/velocity NULL -1.0 NULL
fix push mid addforce 0.0 -40.0 0.0
fix_modify push energy yes
fix step all pfsph/integrate kappa2 0.05 sensor_form peak angmom no body 0 -9.81 0
compute e all pfsph/global
thermo_style custom step pe c_e[1]
run 0 post no
"""
    )
    n = lmp.extract_global("nlocal")
    x = np.array(lmp.numpy.extract_atom("x")[:n])
    v = lmp.numpy.extract_atom("v")
    L, H = 0.4, 0.3
    v[:n, 0] = 2.0 * np.sin(np.pi * x[:, 0] / L) * np.cos(np.pi * x[:, 1] / H)
    v[:n, 1] = 2.0 * (np.cos(np.pi * x[:, 0] / L) + 0.5) * np.sin(np.pi * x[:, 1] / H)
    keys = [tuple(np.round(x[i, :2] / dx).astype(int)) for i in range(n)]
    lmp.command("run 150 post no")
    pos = np.array(lmp.numpy.extract_atom("x")[:n])
    e = lmp.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    out = {k: e[k - 1] for k in (1, 2, 3, 15, 16, 17, 19)}
    out["evdwl"] = lmp.get_thermo("evdwl")  # the pair's strain energy (pe adds the fix's)
    lmp.close()
    return {keys[i]: pos[i, :2] for i in range(n)}, out


def test_a_half_body_with_particles_on_the_plane_has_half_the_energies_of_the_whole():
    """A column of particles on a symmetric plane is shared by the half body and its image: the
    energy sums count each of them with 1/2 (docs/fix_pfsph_symmetry.md), so that the half
    body's kinetic and strain energy, external work (body force, prescribed velocities' reactions,
    fix addforce), D4's and D2's energies and the balance are half of the whole body's, which
    runs the same trajectory.  Counted fully, the plane's column added about 1 % of the work
    to the half's balance on the reproducer deck (benchmarks/decks/mirror_balance.in)."""
    full_x, full = _loaded_block_2d(-0.4, "")
    half_x, half = _loaded_block_2d(0.0, "fix sym all pfsph/symmetry x 0.0")
    assert len(full_x) == 17 * 7 and len(half_x) == 9 * 7
    assert sum(1 for k in half_x if k[0] == 0) == 7  # the column on the plane
    a = np.array([half_x[k] for k in sorted(half_x)])
    b = np.array([full_x[k] for k in sorted(half_x)])
    assert np.abs(a - b).max() <= 1e-11  # the same motion
    assert half[16] > 0.0 and half[17] > 0.0 and half[15] > 1.0  # D4, D2 and the loads did act
    scale = abs(full[3]) + abs(full[15])
    for k in (1, 2, 3, 15, 16, 17, "evdwl"):
        assert half[k] == pytest.approx(0.5 * full[k], rel=1e-9), (k, half[k], full[k])
    assert abs(half[19] - 0.5 * full[19]) <= 1e-9 * scale, (half[19], full[19])


WALL = """
units si
dimension 3
boundary s s f
atom_modify map array
lattice sc 0.1 origin 0.5 0.5 0
region box block ${xlo} 0.35 -0.35 0.35 -1.5 0.7 units box
create_box 1 box
region body block ${xlo} 0.35 -0.35 0.35 -0.05 0.65 units box
create_atoms 1 region body
mass 1 1.0
pair_style pfsph hratio 1.3
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
neighbor 0.05 bin
variable vx atom 0.5*x*(1+y*y)
velocity all set v_vx 0.0 3.0 units box
${plane}
fix step all pfsph/integrate angmom no cfl 0.2
fix w all wall/lj93 zhi 0.7 10.0 0.02 0.05 units box
fix_modify w energy yes
compute e all pfsph/global detectors no
thermo_style custom step c_e[15]
run 300
"""


def test_a_stiff_wall_is_caught_at_the_same_step_with_a_plane(tmp_path):
    """A block flying into a wall too stiff for the step (fix wall/lj93): the check of the force
    fixes' work against their energy stops the whole body and its half (a plane half a spacing
    outside the particles) at the same step, the half with half the excess work.  (The first
    version of the plane shares lost the leapfrog's f^n half of that work with a plane: the half
    warned at the wrong size and ran on to 2.2 times its energy in wall work.)"""
    found = {}
    for name, xlo, plane in (("whole", -0.35, ""), ("half", -0.001, "fix sx all pfsph/symmetry x 0.0")):
        deck = WALL.replace("${xlo}", str(xlo)).replace("${plane}", plane)
        rc, out = run_lmp(deck, cwd=tmp_path, timeout=120)
        errs = " ".join(error_lines(out))
        m = re.search(r"did ([0-9.e+]+) more work on the body by step (\d+)", errs)
        assert rc != 0 and m, (name, errs, out[-2000:])
        found[name] = (float(m.group(1)), int(m.group(2)))
    assert found["half"][1] == found["whole"][1] and found["whole"][1] < 300, found
    assert found["half"][0] == pytest.approx(0.5 * found["whole"][0], rel=1e-3), found
