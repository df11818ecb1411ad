/* pfsph -- fix pfsph/velocity, see fix_pfsph_velocity.h */
#include "fix_pfsph_velocity.h"

#include "atom.h"
#include "error.h"
#include "input.h"
#include "modify.h"
#include "utils.h"
#include "update.h"
#include "variable.h"

#include <cstring>

using namespace LAMMPS_NS;

FixPfsphVelocity::FixPfsphVelocity(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (narg < 6) utils::missing_cmd_args(FLERR, "fix pfsph/velocity", error);
  if (narg > 6) error->all(FLERR, "fix pfsph/velocity: unknown keyword {}", arg[6]);
  for (int a = 0; a < 3; a++) {
    const char *s = arg[3 + a];
    value[a] = 0.0;
    ivar[a] = -1;
    if (strcmp(s, "NULL") == 0) {
      mode[a] = FREE;
    } else if (strncmp(s, "v_", 2) == 0) {
      mode[a] = EQUAL;
      varname[a] = s + 2;
    } else {
      mode[a] = CONSTANT;
      value[a] = utils::numeric(FLERR, s, false, lmp);
    }
  }
}

void FixPfsphVelocity::init()
{
  for (int a = 0; a < 3; a++) {
    if (mode[a] != EQUAL) continue;
    ivar[a] = input->variable->find(varname[a].c_str());
    if (ivar[a] < 0) error->all(FLERR, "fix pfsph/velocity: variable {} does not exist", varname[a]);
    if (!input->variable->equalstyle(ivar[a]))
      error->all(FLERR, "fix pfsph/velocity: variable {} must be equal-style", varname[a]);
  }
  if (modify->get_fix_by_style("^pfsph/integrate").empty())
    error->all(FLERR, "fix pfsph/velocity needs fix pfsph/integrate, which applies it");
}

void FixPfsphVelocity::prepare(double time_shift)
{
  // 'time' in a variable is atime + (ntimestep - atimestep) dt: shifted for the evaluation only
  const double atime = update->atime;
  update->atime += time_shift;
  for (int a = 0; a < 3; a++)
    if (mode[a] == EQUAL) value[a] = input->variable->compute_equal(ivar[a]);
  update->atime = atime;
}

void FixPfsphVelocity::apply(double **v, int dim)
{
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    for (int a = 0; a < dim; a++)
      if (mode[a] != FREE) v[i][a] = value[a];
  }
}

double FixPfsphVelocity::reaction_power(double **v, double **f, const double *share, int dim) const
{
  const int *mask = atom->mask;
  double p = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double s = share ? share[i] : 1.0;
    for (int a = 0; a < dim; a++)
      if (mode[a] != FREE) p -= s * v[i][a] * f[i][a];
  }
  return p;
}

double FixPfsphVelocity::prescribed_ke(double **v, const double *vol, const double *rho0, const double *share,
                                       int dim) const
{
  const int *mask = atom->mask;
  const int *type = atom->type;
  double ke = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double m = (share ? share[i] : 1.0) * vol[i] * rho0[type[i]];
    for (int a = 0; a < dim; a++)
      if (mode[a] != FREE) ke += 0.5 * m * v[i][a] * v[i][a];
  }
  return ke;
}

bool FixPfsphVelocity::prescribes(int i, int a) const
{
  return (atom->mask[i] & groupbit) && mode[a] != FREE;
}
