"""Periodic boxes (docs/lammps_commands.md, "Periodic boxes"): displacements, the outputs that
use them (dx dy dz, the hourglass error c_e[13]), disp's F and the projection's lever arms come
from the unwrapped positions (image flags), so that a body moving across a periodic face stays
whole; a body connected across a periodic boundary has no rigid rotations, and there the
projection is off with a message (angmom yes is an error)."""

from __future__ import annotations

import numpy as np
import pytest

from _physics_helpers import RHO, atom_view, cp_of, lame, new_lmp, order_by_tag

from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR


def _global(lmp, cid, n):
    return np.array([lmp.extract_compute(cid, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in range(n)])


@pytest.mark.parametrize("formulation", ["pF", "disp"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_rigid_translation_across_a_periodic_face(formulation, axis):
    """A free 4^3 block in a 1 m box periodic along one axis, moving at 1 m/s along it for 400
    steps (1.06 m: it crosses the face): no strain energy, F = I, and dx dy dz are the travelled
    distance on every particle (before: disp stopped with J < 0 at the face, pF's projection
    saw the block in two pieces)."""
    bnd = ["s", "s", "s"]
    bnd[axis] = "p"
    vel = [0.0, 0.0, 0.0]
    vel[axis] = 1.0 if axis != 1 else -1.0
    lmp = new_lmp()
    lmp.commands_string(f"""
units si
dimension 3
boundary {" ".join(bnd)}
atom_modify map array
lattice sc 0.1
region box block -5 5 -5 5 -5 5
create_box 1 box
region body block -2 1 -2 1 -2 1
create_atoms 1 region body
mass 1 1.0
pair_style pfsph formulation {formulation}
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
neighbor 0.05 bin
fix step all pfsph/integrate
compute e all pfsph/global
compute a all pfsph/atom dx dy dz
thermo_style custom step c_e[1] c_e[2] c_e[13]
velocity all set {vel[0]} {vel[1]} {vel[2]} units box
run 400
""")
    e = _global(lmp, "e", 13)
    d = np.array(lmp.numpy.extract_compute("a", LMP_STYLE_ATOM, LMP_TYPE_ARRAY))
    F = np.array(lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY))
    img = np.array(lmp.numpy.extract_atom("image"))
    travelled = 400 * lmp.extract_global("dt")
    lmp.close()
    assert travelled > 1.0 and np.any(img != 0)  # every particle crossed the face
    assert abs(e[1]) <= 1e-12 * e[0]  # strain energy: round-off of the kinetic 32 J
    assert abs(e[12]) <= 1e-12  # hourglass error
    assert np.abs(F - np.eye(3).ravel()).max() <= 1e-13
    expected = np.zeros(3)
    expected[axis] = travelled * np.sign(vel[axis])
    assert np.abs(d - expected).max() <= 1e-12


def _wave(dim, nx, extra="", amp=1.0e-4, ny=6):
    """A standing wave filling a periodic box of length 1 (1D: a p-wave on a line, dim 1; 3D: a
    shear wave v_y = V0 sin(kx)), run for half a period; returns the RMS velocity error against
    V0 sin(kx) cos(wt), relative to V0, and the log."""
    dx = 1.0 / nx
    if dim == 1:
        head = f"""dimension 2
boundary p f p
lattice sq {dx} origin 0.5 0.5 0
region box block 0 {nx} -1 1 -0.5 0.5
create_box 1 box
region line block 0 {nx} -0.1 0.6 -0.5 0.5
create_atoms 1 region line
mass 1 {RHO * dx!r}
pair_style pfsph dim 1
"""
    else:
        head = f"""dimension 3
boundary p p p
lattice sc {dx} origin 0.5 0.5 0.5
region box block 0 {nx} 0 {ny} 0 {ny}
create_box 1 box
create_atoms 1 box
mass 1 {RHO * dx**3!r}
pair_style pfsph
"""
    lmp = new_lmp()
    lmp.command("log wave.log")
    lmp.commands_string(
        "units si\natom_modify map array\n"
        + head
        + f"pair_coeff * * neohookean rho {RHO} E 1e6 nu 0.3\nneighbor {0.5 * dx!r} bin\n"
        + f"fix step all pfsph/integrate {extra}\nrun 0 post no\n"
    )
    k = 2.0 * np.pi
    c = cp_of() if dim == 1 else np.sqrt(lame()[1] / RHO)
    comp = 0 if dim == 1 else 1
    V0 = amp * c
    x = np.array(atom_view(lmp, "x"))[:, 0]
    v = atom_view(lmp, "v")
    v[:, comp] = V0 * np.sin(k * x)
    dt = lmp.extract_global("dt")
    nsteps = int(round(np.pi / (c * k) / dt))
    lmp.command(f"run {nsteps} post no")
    ve = V0 * np.sin(k * x) * np.cos(c * k * nsteps * dt)
    err = np.sqrt(np.mean((np.array(atom_view(lmp, "v"))[:, comp] - ve) ** 2)) / V0
    lmp.close()
    return err


def test_periodic_shear_wave_with_the_default_settings(tmp_path, monkeypatch):
    """A shear wave filling a periodic 3D box with pF's defaults: the body is connected across the
    boundary, so the projection is off (logged), and the wave follows the exact solution: RMS
    error 3.0e-3 and 1.9e-3 of V0 at 12 and 24 particles per wavelength (before: the projection
    stopped the wave and built up strain energy)."""
    monkeypatch.chdir(tmp_path)
    errs = [_wave(3, n) for n in (12, 24)]
    log = (tmp_path / "wave.log").read_text()
    assert "connected across a periodic boundary: no angular-momentum projection" in log
    assert errs[0] <= 0.006 and errs[1] <= 0.004 and errs[1] < errs[0], errs


def test_periodic_p_wave_in_1d_converges(tmp_path, monkeypatch):
    """A p-wave on a periodic line (dim 1) without D2 (whose sensor fires on smooth compression,
    docs/choosing_settings.md): RMS errors 1.1e-2, 1.9e-3, 4.0e-5 of V0 at 16, 32, 64 particles
    per wavelength."""
    monkeypatch.chdir(tmp_path)
    errs = [_wave(1, n, "kappa2 0") for n in (16, 32)]
    assert errs[1] <= 0.003 and np.log2(errs[0] / errs[1]) >= 2.0, errs


def test_angmom_yes_on_a_periodically_connected_body_is_an_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(Exception) as exc:
        _wave(3, 12, "angmom yes")
    assert "angmom yes: the body is connected across a periodic boundary" in str(exc.value)


def test_a_periodically_connected_body_stays_without_the_projection_in_later_runs():
    """A struck bar filling a box periodic along x and drifting along it: after the first run
    particles have crossed the face, and the bond whose reference positions are a box length
    apart can join two particles owned by the same rank. The second run must still see that the
    body is connected across the boundary (before: it switched the projection back on), so that
    300 steps in one run and in two runs of 150 give the same velocities to the bit.  The positions
    agree to round-off only: LAMMPS re-wraps the particles that crossed the face at the second
    run's set-up, and x - L + dt v is not x + dt v - L in the last bit (the forces of the Total
    Lagrangian scheme do not depend on x, so v is not affected)."""
    deck = """
units si
dimension 3
boundary p f f
atom_modify map array
lattice sc 0.1
region box block 0 16 -1 4 -1 4
create_box 1 box
region bar block 0 15.99 0 3.5 0 3.5
create_atoms 1 region bar
mass 1 1.0
pair_style pfsph hratio 1.3
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
neighbor 0.03 bin
neigh_modify every 1 delay 0 check yes
region left block INF 0.05 INF INF INF INF units box
group left region left
velocity all set 1.5 0 0 units box
velocity left set -1.5 0 0 units box
fix step all pfsph/integrate
"""
    states = []
    for runs in (["run 300"], ["run 150", "run 150"]):
        lmp = new_lmp()
        lmp.commands_string(deck)
        for r in runs:
            lmp.command(r)
        order = order_by_tag(lmp)
        states.append(np.hstack([np.array(atom_view(lmp, "x"))[order], np.array(atom_view(lmp, "v"))[order]]))
        img = np.array(lmp.numpy.extract_atom("image"))[order]
        lmp.close()
    assert np.any(img != 0)  # particles crossed the face
    assert np.array_equal(states[0][:, 3:], states[1][:, 3:])
    dx = states[0][:, :3] - states[1][:, :3]
    dx[:, 0] -= 1.6 * np.round(dx[:, 0] / 1.6)  # the box length along x
    assert np.abs(dx).max() < 1e-12


def test_a_body_in_a_tight_periodic_box_gets_the_hint_about_its_image(tmp_path):
    """A data file whose box ends at the outer particles, read with LAMMPS's default periodic
    boundary: each face meets the opposite one's image closer than the spacing.  The volume
    check's warning names that cause as well as the masses (a new user's trial read it as a mass
    problem)."""
    from conftest import run_lmp

    n, dx = 10, 0.1
    rows = [
        f"{1 + i * n * n + j * n + k} 1 {i * dx} {j * dx} {k * dx}"
        for i in range(n)
        for j in range(n)
        for k in range(n)
    ]
    hi = (n - 1) * dx + 1e-9
    (tmp_path / "body.data").write_text(
        f"body\n\n{n**3} atoms\n1 atom types\n\n0 {hi} xlo xhi\n0 {hi} ylo yhi\n0 {hi} zlo zhi\n\n"
        f"Masses\n\n1 {RHO * dx**3}\n\nAtoms # atomic\n\n" + "\n".join(rows) + "\n"
    )
    deck = (
        "units si\natom_modify map array\nread_data body.data\npair_style pfsph hratio 1.3\n"
        f"pair_coeff * * neohookean rho {RHO} E 17e6 nu 0.45\nneighbor 0.1 bin\n"
        "fix step all pfsph/integrate\nrun 0\n"
    )
    rc, out = run_lmp(deck, cwd=tmp_path)
    assert rc == 0, out[-2000:]
    assert "the particle volumes m / rho0 do not match" in out, out[-2000:]
    assert "the body meets its own image across a face: use boundary s" in out, out[-2000:]
    # with the free faces the body is a plain block: no warning at all
    rc, out = run_lmp(deck.replace("read_data", "boundary s s s\nread_data"), cwd=tmp_path)
    assert rc == 0 and "do not match" not in out, out[-2000:]
