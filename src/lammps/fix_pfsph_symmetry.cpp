/* pfsph -- fix pfsph/symmetry, see fix_pfsph_symmetry.h */
#include "fix_pfsph_symmetry.h"

#include "domain.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "utils.h"

#include <cstring>

using namespace LAMMPS_NS;

FixPfsphSymmetry::FixPfsphSymmetry(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (narg < 5) utils::missing_cmd_args(FLERR, "fix pfsph/symmetry", error);
  if (igroup != 0)
    error->all(FLERR, "fix pfsph/symmetry: mirror images are built for the whole body; use group all, not {}", arg[1]);
  const std::string ax = arg[3];
  int &axis = plane_.axis;
  if (ax == "x") axis = 0;
  else if (ax == "y") axis = 1;
  else if (ax == "z") axis = 2;
  else error->all(FLERR, "fix pfsph/symmetry: axis must be x, y or z, got {}", ax);
  if (axis >= domain->dimension)
    error->all(FLERR, "fix pfsph/symmetry: axis {} does not exist in a {}D simulation", ax, domain->dimension);
  plane_.coord = utils::numeric(FLERR, arg[4], false, lmp);
  // a type that existed once and was removed: named in its own error, not a value of the keyword
  static const std::string kRemovedType = "antisymmetric";
  int &type = plane_.type;
  type = pfsph::SYMMETRIC;
  int iarg = 5;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "type") == 0) {
      if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/symmetry type", error);
      const std::string t = arg[iarg + 1];
      if (t == "symmetric") type = pfsph::SYMMETRIC;
      else if (t == "skew") type = pfsph::SKEW;
      else if (t == kRemovedType)
        error->all(FLERR, "fix pfsph/symmetry: type antisymmetric was removed: its image stress -P R is not the "
                          "stress of the image's deformation (docs/theory.md (43)); hold a face with fix "
                          "pfsph/velocity 0 0 0, or use type symmetric or skew");
      else error->all(FLERR, "fix pfsph/symmetry: type must be symmetric or skew, got {}", t);
      iarg += 2;
    } else {
      error->all(FLERR, "fix pfsph/symmetry: unknown keyword {}", arg[iarg]);
    }
  }
  if (domain->periodicity[plane_.axis])
    error->all(FLERR, "fix pfsph/symmetry: the box is periodic along {}; a mirror plane needs a non-periodic boundary",
               ax);
}

void FixPfsphSymmetry::init()
{
  // pair pfsph compares the planes with the ones the bonds were built with
  if (!force->pair_match("^pfsph", 0)) error->all(FLERR, "fix pfsph/symmetry needs pair_style pfsph");
}
