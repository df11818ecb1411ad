"""Two bodies on any number of ranks (docs/fix_pfsph_integrate.md, "Several bodies"): the bodies
are found by a union-find over each rank's bonds and rounds of ghost labels, and each body's
projection sums are exact, so a split that cuts through both bodies gives the same bits as one
rank, under the leapfrog and under rk3 (whose last stage's projection keeps each body's angular
momentum exactly)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_lmp
from pfsph.io import error_lines, read_dump

# two 6 x 5 x 5 blocks 0.4 m apart along x, both cut by the split along z (the outermost loop of
# create_atoms, so that the atom IDs are the same on 1 and 2 ranks); the left one spins about z
# and stretches, the right one moves and spins about x
DECK = """units           si
dimension       3
boundary        s s s
atom_modify     map array
processors      1 1 {nz}
lattice         sc 0.1
region          box block -1 16 -1 5 -1 5
create_box      1 box
region          a block 0 5.5 0 4.5 0 4.5
region          b block 9.5 15 0 4.5 0 4.5
create_atoms    1 region a
create_atoms    1 region b
group           a region a
group           b region b
mass            1 1.0
pair_style      pfsph hratio 1.3
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.03 bin
variable        ax atom -6.0*(y-0.2)+1.0*(x-0.25)
variable        ay atom 6.0*(x-0.25)
velocity        a set v_ax v_ay NULL units box
variable        by atom -5.0*(z-0.2)
variable        bz atom 5.0*(y-0.2)
velocity        b set 0.5 v_by v_bz units box
fix             step all pfsph/integrate scheme {scheme}
run             120
write_dump      all custom final.dump id x y z vx vy vz modify sort id format float %.17g
"""


@pytest.mark.mpi
@pytest.mark.parametrize("scheme", ["verlet", "rk3"])
def test_two_bodies_give_the_same_bits_on_1_and_2_ranks(tmp_path, scheme):
    finals = {}
    for nz in (1, 2):
        wd = tmp_path / f"np{nz}"
        wd.mkdir()
        rc, out = run_lmp(DECK.format(nz=nz, scheme=scheme), np=nz, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        assert "the particles form 2 separate bodies" in out
        finals[nz] = read_dump(wd / "final.dump")[0].sorted("id")
    a, b = finals[1], finals[2]
    assert np.ptp(a.col("vy")) > 0.5  # both bodies move and turn
    for c in ["x", "y", "z", "vx", "vy", "vz"]:
        assert np.array_equal(a.col(c), b.col(c)), c


# the two blocks 0.3 m apart, the left one at 3 m/s towards the right one and turning: they meet
# under fix pfsph/contact (its forces summed in the order of the partners' IDs)
CONTACT = (
    DECK.replace("region          b block 9.5 15 0 4.5 0 4.5", "region          b block 8.5 14 0 4.5 0 4.5")
    .replace(
        "velocity        a set v_ax v_ay NULL units box",
        "variable        cx atom 3.0-1.0*(y-0.2)\nvelocity        a set v_cx NULL NULL units box",
    )
    .replace("fix             step all", "fix             touch all pfsph/contact\nfix             step all")
)


@pytest.mark.mpi
@pytest.mark.parametrize("scheme", ["verlet", "rk2", "rk3"])
def test_a_contact_gives_the_same_bits_on_1_and_2_ranks(tmp_path, scheme):
    """(rk2's and rk3's later stages move the particles again: the contact sends the ghosts' new
    positions first; with the positions of the step's start on the ghosts, a helper's 2D blocks
    gained 15 % of their momentum on 2 ranks)"""
    finals = {}
    for nz in (1, 2):
        wd = tmp_path / f"np{nz}"
        wd.mkdir()
        deck = CONTACT.format(nz=nz, scheme=scheme).replace("run             120", "run             150")
        rc, out = run_lmp(deck, np=nz, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        finals[nz] = read_dump(wd / "final.dump")[0].sorted("id")
    a, b = finals[1], finals[2]
    right = a.col("x") > 0.6
    assert a.col("vx")[right].mean() > 0.5  # the right block was struck
    for c in ["x", "y", "z", "vx", "vy", "vz"]:
        assert np.array_equal(a.col(c), b.col(c)), c
