/* pfsph -- command pfsph/set, see command_pfsph_set.h */
#include "command_pfsph_set.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "input.h"
#include "memory.h"
#include "modify.h"
#include "utils.h"
#include "variable.h"

#include <cstring>
#include <string>

using namespace LAMMPS_NS;

void PfsphSet::command(int narg, char **arg)
{
  if (narg < 3) utils::missing_cmd_args(FLERR, "pfsph/set", error);
  const int igroup = group->find(arg[0]);
  if (igroup < 0) error->all(FLERR, "pfsph/set: group {} does not exist", arg[0]);
  const int groupbit = group->bitmask[igroup];
  auto pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  auto state = pair ? pair->state() : nullptr;
  if (!state || !state->built())
    error->all(FLERR, "pfsph/set: the pfsph reference configuration does not exist yet; "
                      "define pair_style pfsph and do 'run 0' first");
  double **F = state->defgrad();
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const char *xyz = "xyz";
  for (int iarg = 1; iarg < narg; iarg += 2) {
    if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, std::string("pfsph/set ") + arg[iarg], error);
    const std::string key = arg[iarg], val = arg[iarg + 1];
    if (key == "F") {
      if (val != "positions") error->all(FLERR, "pfsph/set: F takes 'positions', got {}", val);
      // the whole body: the gradient needs every partner's displacement
      double **Fold;
      memory->create(Fold, nlocal > 0 ? nlocal : 1, 9, "pfsph/set:F");
      for (int i = 0; i < nlocal; i++)
        for (int a = 0; a < 9; a++) Fold[i][a] = F[i][a];
      pair->defgrad_from_positions();
      for (int i = 0; i < nlocal; i++)
        if (!(mask[i] & groupbit))
          for (int a = 0; a < 9; a++) F[i][a] = Fold[i][a];
      memory->destroy(Fold);
      continue;
    }
    if (key.size() != 3 || key[0] != 'F' || !strchr(xyz, key[1]) || !strchr(xyz, key[2]))
      error->all(FLERR, "pfsph/set: unknown keyword {} (Fxx ... Fzz or F positions)", key);
    const int r = strchr(xyz, key[1]) - xyz, col = strchr(xyz, key[2]) - xyz;
    if (r >= pair->dim() || col >= pair->dim())
      error->all(FLERR, "pfsph/set: {} is outside a dim {} model (F is {}x{})", key, pair->dim(), pair->dim(),
                 pair->dim());
    const int c = 3 * r + col;
    if (utils::strmatch(val, "^v_")) {
      const int ivar = input->variable->find(val.c_str() + 2);
      if (ivar < 0) error->all(FLERR, "pfsph/set: variable {} does not exist", val.substr(2));
      if (!input->variable->atomstyle(ivar))
        error->all(FLERR, "pfsph/set: variable {} must be atom-style", val.substr(2));
      double *values;
      memory->create(values, nlocal > 0 ? nlocal : 1, "pfsph/set:values");
      input->variable->compute_atom(ivar, igroup, values, 1, 0);
      for (int i = 0; i < nlocal; i++)
        if (mask[i] & groupbit) F[i][c] = values[i];
      memory->destroy(values);
    } else {
      const double value = utils::numeric(FLERR, val, false, lmp);
      for (int i = 0; i < nlocal; i++)
        if (mask[i] & groupbit) F[i][c] = value;
    }
  }
}
