"""LAMMPS commands that change the particles after the bonds are built (docs/lammps_commands.md).
A pfsph bond names its partner by atom ID and carries each particle's reference volume V = m/rho0,
so renumbering the atoms, removing particles or changing a mass would rewire the bonds or make
pfsph's masses differ from LAMMPS's.  Each is an error that names the command; a command that
changes nothing (delete_atoms with compress no that deletes no particle) changes no bit."""

import numpy as np
import pytest

from _physics_helpers import block_commands, make_block, new_lmp


def _block():
    """a free 2D 8 x 8 block, stretching and spinning, after a first run of 20 steps (LAMMPS
    sorts the atoms spatially every step, so the local order is not the ID order)"""
    lmp = make_block(2, 8, extra="\natom_modify sort 1 0.05\nfix step all pfsph/integrate\n")
    lmp.commands_string(
        """variable vx atom 0.5*(x-0.35)-2.0*(y-0.35)
variable vy atom 2.0*(x-0.35)
velocity all set v_vx v_vy 0 units box
run 20
"""
    )
    return lmp


def _state(lmp):
    """positions and velocities by atom ID"""
    return np.array(lmp.gather_atoms("x", 1, 3)).reshape(-1, 3), np.array(lmp.gather_atoms("v", 1, 3)).reshape(-1, 3)


@pytest.mark.parametrize(
    "commands,message",
    [
        # renumbering: the bonds would join the wrong particles
        ("reset_atoms id sort yes", r"bond\(s\) join particles farther apart in the reference configuration"),
        # inside 'run N pre no', whose set-up maps nothing: at its first reneighbouring
        ("reset_atoms id\nrun 300 pre no", r"at least \d+ bond\(s\) join particles farther apart"),
        # compress yes renumbers even when nothing is deleted
        ("delete_atoms overlap 0.001 all all", r"the atom IDs changed since the bonds were built"),
        # a mass (or a density) of a built body
        ("mass 1 0.2", r"the mass of 64 particle\(s\) is not V rho0 .* 0.02 times its V"),
        # removing particles, also before 'run N pre no', which skips init and the neighbour build
        (
            "region cut block INF 0.15 INF INF INF INF units box\ndelete_atoms region cut compress no\nrun 2 pre no",
            r"the number of particles changed from 64 to 48",
        ),
        (
            "region all block INF INF INF INF INF INF units box\nfix gone all evaporate 5 1 all 4711",
            r"particle\(s\) were removed from the body by step \d+ \(delete_atoms, fix evaporate\)",
        ),
        # one deleted and another created: the count is the same, a partner is gone
        (
            "region cut block INF 0.05 INF 0.05 INF INF units box\ndelete_atoms region cut compress no\n"
            "create_atoms 1 single 0.0 0.0 0.0 units box",
            r"bond partner\(s\) missing .* were the atoms renumbered .* or particles deleted \(and others created in their place\)\?",
        ),
        # formulation pF: positions moved without F
        (
            "change_box all boundary f f p\nfix grow all deform 1 x scale 1.2",
            r"fix grow \(deform\) moves the particles with the box .* without their F",
        ),
    ],
    ids=[
        "reset-ids",
        "reset-ids-pre-no",
        "delete-none-compress",
        "mass",
        "delete-pre-no",
        "evaporate",
        "delete-create",
        "deform",
    ],
)
def test_commands_that_change_the_particles_are_errors(commands, message):
    lmp = _block()
    try:
        with pytest.raises(Exception, match=message):
            lmp.commands_string(commands + "\nrun 20\n")
    finally:
        lmp.close()


def test_a_deletion_that_deletes_and_renumbers_nothing_changes_no_bit():
    ref = _block()
    other = _block()
    try:
        ref.command("run 30")
        other.command("delete_atoms overlap 0.001 all all compress no")
        assert other.get_natoms() == 64
        other.command("run 30")
        (x0, v0), (x, v) = _state(ref), _state(other)
        assert np.array_equal(x, x0) and np.array_equal(v, v0)
    finally:
        ref.close()
        other.close()


def test_rerun_under_pF_is_an_error(tmp_path):
    lmp = _block()
    try:
        dump = tmp_path / "frames.dump"
        lmp.command(f"dump d all custom 10 {dump} id x y vx vy")
        lmp.command("run 20")
        lmp.command("undump d")
        with pytest.raises(Exception, match=r"formulation pF cannot rerun a dump"):
            lmp.command(f"rerun {dump} dump x y vx vy")
    finally:
        lmp.close()


def test_neigh_modify_exclude_is_a_warning(tmp_path):
    log = tmp_path / "log.lammps"
    lmp = new_lmp(log)
    try:
        lmp.commands_string(
            block_commands(2, 6)
            + "group g id 1:10\nneigh_modify exclude group g all\nfix step all pfsph/integrate\nrun 5\n"
        )
    finally:
        lmp.close()
    assert "WARNING: pair pfsph: neigh_modify exclude has no effect on its bonds" in log.read_text()
