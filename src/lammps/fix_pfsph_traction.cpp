/* pfsph -- fix pfsph/traction, see fix_pfsph_traction.h */
#include "fix_pfsph_traction.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "input.h"
#include "modify.h"
#include "utils.h"
#include "variable.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

FixPfsphTraction::FixPfsphTraction(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (narg < 5) utils::missing_cmd_args(FLERR, "fix pfsph/traction", error);
  const std::string kind = arg[3];
  if (kind == "pressure") {
    pressure_ = true;
    nvalues_ = 1;
  } else if (kind != "traction") {
    error->all(FLERR, "fix pfsph/traction: the load must be 'traction tx ty tz' or 'pressure p', got {}", kind);
  }
  if (narg < 4 + nvalues_)
    error->all(FLERR, "fix pfsph/traction: {} needs {}", kind, pressure_ ? "one value p" : "three values tx ty tz");
  if (narg > 4 + nvalues_) error->all(FLERR, "fix pfsph/traction: unknown keyword {}", arg[4 + nvalues_]);
  for (int a = 0; a < nvalues_; a++) {
    const char *s = arg[4 + a];
    if (strncmp(s, "v_", 2) == 0) varname_[a] = s + 2;
    else constant_[a] = utils::numeric(FLERR, s, false, lmp);
  }
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 4;
  global_freq = 1;
  extscalar = 1;
  extvector = 0;
  // a constant load has the potential -f . u, which fix pfsph/integrate checks its work against;
  // a load that changes in time does work that is not the change of that
  energy_global_flag = 1;
  for (int a = 0; a < nvalues_; a++)
    if (!varname_[a].empty()) energy_global_flag = 0;
}

int FixPfsphTraction::setmask()
{
  return POST_FORCE;
}

void FixPfsphTraction::init()
{
  pair_ = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair_) error->all(FLERR, "fix pfsph/traction needs pair_style pfsph");
  state_ = pair_->state();
  for (int a = 0; a < nvalues_; a++) {
    if (varname_[a].empty()) continue;
    ivar_[a] = input->variable->find(varname_[a].c_str());
    if (ivar_[a] < 0) error->all(FLERR, "fix pfsph/traction: variable {} does not exist", varname_[a]);
    if (!input->variable->equalstyle(ivar_[a]))
      error->all(FLERR, "fix pfsph/traction: variable {} must be equal-style", varname_[a]);
  }
  if (modify->get_fix_by_style("^pfsph/integrate").empty())
    error->all(FLERR, "fix pfsph/traction needs fix pfsph/integrate");
}

void FixPfsphTraction::setup(int vflag)
{
  post_force(vflag);
}

// (N A)_a = -V_a sum_b (V_b G_ab - V_b T G_b'a), zero beyond the model's dimension
void FixPfsphTraction::area_vector(const pfsph::BondStreams &b, int i, double *na) const
{
  const int D = pair_->dim();
  for (int c = 0; c < 3; c++) na[c] = 0.0;
  const double *ba = b.A[i], *bb = b.B[i];
  for (int k = 0; k < b.npartner[i]; k++, ba += b.na, bb += b.nb) {
    const double *bk = b.rev ? pfsph::reverse_record(b, i, k, b.plocal[i][k]) : bb;
    for (int c = 0; c < D; c++) na[c] += ba[c] - bk[c];
  }
  const double V = state_->volume()[i];
  for (int c = 0; c < D; c++) na[c] *= -V;
}

void FixPfsphTraction::post_force(int /*vflag*/)
{
  if (!state_ || !state_->built()) return;
  double load[3];
  for (int a = 0; a < nvalues_; a++) load[a] = ivar_[a] >= 0 ? input->variable->compute_equal(ivar_[a]) : constant_[a];
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  double **f = atom->f;
  // the group's area vectors, and their sum: its direction is the face normal of a traction
  const pfsph::BondStreams bonds = state_->bonds();
  na_.assign(3 * (size_t) std::max(nlocal, 1), 0.0);
  // (summed exactly, so that the normal, and so the load, are the same bits on any number of
  // ranks and in any order of the particles)
  terms_.clear();
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    double *na = &na_[3 * (size_t) i];
    area_vector(bonds, i, na);
    terms_.insert(terms_.end(), {na[0], na[1], na[2], std::sqrt(na[0] * na[0] + na[1] * na[1] + na[2] * na[2])});
  }
  double all[4];
  area_sums_.add_all(terms_.data(), (int) (terms_.size() / 4), 1);
  limbs_.resize(area_sums_.size());
  MPI_Allreduce(area_sums_.limbs(), limbs_.data(), (int) limbs_.size(), MPI_INT64_T, MPI_SUM, world);
  area_sums_.finish(limbs_.data(), all);
  const double amag = std::sqrt(all[0] * all[0] + all[1] * all[1] + all[2] * all[2]);
  area_ = pressure_ ? all[3] : amag;
  // a closed body's (or an interior group's) area vectors sum to round-off: no face, no normal
  if (!pressure_ && !(amag > 1.0e-8 * all[3]))
    error->all(FLERR,
               "fix {} pfsph/traction: the group has no boundary area (its area vectors sum to {:.3g} against {:.3g} "
               "in magnitude): a traction needs the particles within 2h + dx of one flat face, not a closed body",
               id, amag, all[3]);
  if (!pressure_ && !checked_depth_) check_depth(all, amag);
  const double n[3] = {amag > 0.0 ? all[0] / amag : 0.0, amag > 0.0 ? all[1] / amag : 0.0,
                       amag > 0.0 ? all[2] / amag : 0.0};
  double e = 0.0, tot[3] = {0.0, 0.0, 0.0};
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double *na = &na_[3 * (size_t) i];
    double fa[3], u[3];
    if (pressure_) {
      for (int c = 0; c < 3; c++) fa[c] = -load[0] * na[c];
    } else {
      const double share = n[0] * na[0] + n[1] * na[1] + n[2] * na[2];
      for (int c = 0; c < 3; c++) fa[c] = load[c] * share;
    }
    state_->displacement(i, u);
    for (int c = 0; c < 3; c++) {
      f[i][c] += fa[c];
      tot[c] += fa[c];
      e -= fa[c] * u[c];
    }
  }
  double loc2[4] = {tot[0], tot[1], tot[2], e}, all2[4];
  MPI_Allreduce(loc2, all2, 4, MPI_DOUBLE, MPI_SUM, world);
  for (int c = 0; c < 3; c++) total_[c] = all2[c];
  energy_ = all2[3];
}

/* ----------------------------------------------------------------------
   a traction group too shallow leaves out the area vectors of the particles next to it (the
   boundary flux spreads over the rows within 2h + dx of a face): their share along the normal,
   against the group's, is a warning once
------------------------------------------------------------------------- */

void FixPfsphTraction::check_depth(const double *all, double amag)
{
  checked_depth_ = true;
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const pfsph::BondStreams b = state_->bonds();
  double left = 0.0;
  for (int i = 0; i < nlocal; i++) {
    if (mask[i] & groupbit) continue;
    bool next_to_group = false;
    for (int k = 0; k < b.npartner[i] && !next_to_group; k++) next_to_group = (mask[b.plocal[i][k]] & groupbit) != 0;
    if (!next_to_group) continue;
    double na[3];
    area_vector(b, i, na);
    left += (all[0] * na[0] + all[1] * na[1] + all[2] * na[2]) / amag;
  }
  double left_all = 0.0;
  MPI_Allreduce(&left, &left_all, 1, MPI_DOUBLE, MPI_SUM, world);
  if (std::fabs(left_all) > 1.0e-6 * amag && comm->me == 0)
    error->warning(FLERR,
                   "fix {} pfsph/traction: the group is too shallow: the particles next to it carry {:.4g} of area "
                   "along the normal that it leaves out, so the load is {:.4g} times too large; group the particles "
                   "within 2h + dx of the face",
                   id, left_all, amag / (amag + left_all));
}

// the potential energy of the load, -sum f . u (a dead load's; for a load that varies in time
// its work is not the change of this)
double FixPfsphTraction::compute_scalar()
{
  return energy_;
}

// [0-2] the load's total force, [3] the loaded area
double FixPfsphTraction::compute_vector(int n)
{
  return n < 3 ? total_[n] : area_;
}
