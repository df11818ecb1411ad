"""fix pfsph/traction on any number of ranks (docs/fix_pfsph_traction.md): the face normal of a
traction is the direction of the sum of the group's area vectors, summed exactly, so the load,
and so the trajectory, are the same bits on 1 and 2 ranks and whatever order LAMMPS's atom sort
leaves the particles in (before, the sum of doubles in local order differed at 1e-16 and the
trajectories at 1e-14)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_lmp
from pfsph.io import error_lines, read_dump

# a 12 x 4 x 4 bar pulled along x at its right face, moving; split along z, the outermost loop of
# create_atoms, so that the atom IDs are the same on 1 and 2 ranks
DECK = """units           si
dimension       3
boundary        s s s
atom_modify     map array {sort}
processors      1 1 {nz}
lattice         sc 0.1
region          box block -1 13 -1 4 -1 4
create_box      1 box
region          bar block 0 11.5 0 3.5 0 3.5
create_atoms    1 region bar
mass            1 1.0
pair_style      pfsph hratio 1.3 store {store}
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.03 bin
neigh_modify    every 1 delay 0 check yes
velocity        all set 3 0.5 0 units box
region          right block 0.7 INF INF INF INF INF units box
group           right region right
fix             pull right pfsph/traction traction 5e4 1e4 0
fix             step all pfsph/integrate scheme verlet
run             150
write_dump      all custom final.dump id x y z vx vy vz fx fy fz modify sort id format float %.17g
"""


@pytest.mark.mpi
def test_a_traction_gives_the_same_bits_on_1_and_2_ranks_and_any_atom_sort(tmp_path):
    finals = {}
    for name, nz, sort, store in (
        ("np1", 1, "", "full"),
        ("np2", 2, "", "full"),
        ("np1_nosort", 1, "sort 0 0.0", "full"),
        ("np2_lean", 2, "", "lean"),
    ):
        wd = tmp_path / name
        wd.mkdir()
        rc, out = run_lmp(DECK.format(nz=nz, sort=sort, store=store), np=nz, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), out[-3000:]
        finals[name] = read_dump(wd / "final.dump")[0].sorted("id")
    a = finals["np1"]
    assert np.ptp(a.col("vx")) > 0.0  # the load deformed the bar
    for name, b in finals.items():
        for c in ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"]:
            assert np.array_equal(a.col(c), b.col(c)), (name, c)
