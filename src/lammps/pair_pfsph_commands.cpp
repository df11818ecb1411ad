/* pfsph -- pair pfsph: LAMMPS commands that would give wrong physics with a pfsph body, silently,
 * named at init (docs/lammps_commands.md, "Does not work").  The body's bonds come from the
 * reference configuration, not from LAMMPS's neighbour lists, and formulation pF evolves F in fix
 * pfsph/integrate from the velocities, so commands that act through those lists or move the
 * positions without F do not do what they say. */

#include "pair_pfsph.h"

#include "comm.h"
#include "error.h"
#include "fix.h"
#include "input.h"
#include "modify.h"
#include "neighbor.h"

#include <cstring>

using namespace LAMMPS_NS;

void PairPfsph::check_commands()
{
  const bool pF = settings_.formulation == PF;
  // rerun replaces the positions from a dump; F of formulation pF is the body's own state, which a
  // dump does not hold: every frame would show the F (strain energy, stress, J) of the state before
  if (pF && input->command && strcmp(input->command, "rerun") == 0)
    error->all(FLERR,
               "pair_style pfsph formulation pF cannot rerun a dump: its F is evolved from the velocities and is "
               "not in the dump, so every frame would show the state before the rerun; use formulation disp "
               "(F from the positions) for rerun, or compute what you need during the run");
  // fix deform remaps the positions (remap x, its default) without F: the body does not feel it
  if (pF)
    for (auto f : modify->get_fix_by_style("^deform"))
      error->all(FLERR,
                 "pair_style pfsph formulation pF: fix {} ({}) moves the particles with the box (remap x) "
                 "without their F, which pF evolves from the velocities: the body would not feel the "
                 "deformation; drive the body with fix pfsph/velocity (docs/fix_pfsph_velocity.md), or use "
                 "formulation disp, whose F comes from the positions",
                 f->id, f->style);
  if ((neighbor->nex_type || neighbor->nex_group || neighbor->nex_mol) && !warned_exclude_ && comm->me == 0) {
    warned_exclude_ = true;
    error->warning(FLERR, "pair pfsph: neigh_modify exclude has no effect on its bonds, which are built from the "
                          "reference configuration (no LAMMPS neighbour list)");
  }
}
