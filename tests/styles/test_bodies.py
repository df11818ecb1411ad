"""Separate bodies in one simulation (docs/fix_pfsph_integrate.md, "Angular-momentum projection";
docs/lammps_commands.md).  Particles that no chain of bonds joins exert no force on each other,
so each part keeps its own linear and angular momentum: the projection is made body by body.  A
projection over all particles at once made a block at rest move and turn to correct the torque
of a spinning block half a metre away (3.7e-5 m/s and 2.5e-4 rad/s after 1000 steps)."""

import numpy as np
import pytest

from _physics_helpers import DX, NEOHOOKEAN, RHO, atom_view, new_lmp, order_by_tag


def _two_blocks(dim, extra="", log=None):
    """a 6^dim block at the origin and another one 0.3 m away along x (no bond between them); the
    first spins about its own centre and stretches, the second is at rest"""
    if dim == 3:
        head = """dimension 3
boundary s s s
lattice sc 0.1
region box block 0 13 0 5 0 5
region a block 0 5 0 5 0 5
region b block 8 13 0 5 0 5
"""
    else:
        head = """dimension 2
boundary s s p
lattice sq 0.1
region box block 0 13 0 5 -0.5 0.5
region a block 0 5 0 5 -0.5 0.5
region b block 8 13 0 5 -0.5 0.5
"""
    lmp = new_lmp(log)
    lmp.commands_string(
        f"""units si
atom_modify map array sort 0 0.0
{head}create_box 1 box
create_atoms 1 region a
create_atoms 1 region b
group a region a
group b region b
mass 1 {RHO * DX**dim!r}
pair_style pfsph
pair_coeff * * {NEOHOOKEAN}
neighbor {0.5 * DX} bin
variable vx atom -8.0*(y-0.25)+1.5*(x-0.25)
variable vy atom 8.0*(x-0.25)
velocity a set v_vx v_vy NULL units box
fix step all pfsph/integrate {extra}
compute e all pfsph/global detectors no
run 0
"""
    )
    return lmp


@pytest.mark.parametrize("scheme", ["verlet", "rk2", "rk3"])
@pytest.mark.parametrize("dim", [2, 3])
def test_each_body_keeps_its_own_momenta_and_a_body_at_rest_stays_at_rest(dim, scheme):
    lmp = _two_blocks(dim, f"scheme {scheme}")
    try:
        for g in "ab":
            for a in "xyz":
                lmp.command(f"variable p{a}_{g} equal vcm({g},{a})*mass({g})")
                lmp.command(f"variable l{a}_{g} equal angmom({g},{a})")
        tag_order = order_by_tag(lmp)
        n_a = 36 if dim == 2 else 216

        def state():
            out = {}
            for g in "ab":
                P = np.array([lmp.extract_variable(f"p{a}_{g}") for a in "xyz"])
                L = np.array([lmp.extract_variable(f"l{a}_{g}") for a in "xyz"])
                out[g] = (P, L)
            return out

        s0 = state()
        lmp.command("run 300")
        s1 = state()
        v = np.array(atom_view(lmp, "v"))[tag_order]
        # the block at rest: no force reaches it, so it stays at rest to the bit
        assert np.abs(v[n_a:]).max() == 0.0, np.abs(v[n_a:]).max()
        # the spinning one keeps its momentum and angular momentum (about the origin) to round-off
        P0, L0 = s0["a"]
        P1, L1 = s1["a"]
        scale_L = np.abs(L0).max()
        assert scale_L > 1.0  # (it does spin: the test would say nothing otherwise)
        assert np.abs(L1 - L0).max() <= 1e-11 * scale_L, (L0, L1)
        assert np.abs(P1 - P0).max() <= 1e-11 * (np.abs(L0).max() / 0.5), (P0, P1)
        assert lmp.extract_global("ntimestep") == 300
    finally:
        lmp.close()


def test_the_log_names_the_bodies(tmp_path):
    log = tmp_path / "log.lammps"
    lmp = _two_blocks(3, log=log)
    try:
        lmp.command("run 10")
        lmp.command("run 10")
    finally:
        lmp.close()
    text = log.read_text()
    assert text.count("the particles form 2 separate bodies") == 1  # (once, not at every set-up)
    assert "they pass through each other: add fix pfsph/contact" in text


def test_a_rigid_motion_names_no_step_in_the_strain_line(tmp_path):
    """The end-of-run line of the deformation-rate limit names the step of the largest strain
    increment; a body moving rigidly has none ('step -1' before)."""
    log = tmp_path / "log.lammps"
    lmp = _two_blocks(3, log=log)
    try:
        lmp.command("velocity all set 0.5 0 0 units box")
        lmp.command("run 20")
    finally:
        lmp.close()
    text = log.read_text()
    assert "dstrain 0.2: no step deformed the body; no step was shortened" in text
    assert "(step -1)" not in text
