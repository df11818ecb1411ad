/* pfsph -- fix pfsph/contact, see fix_pfsph_contact.h */
#include "fix_pfsph_contact.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "neighbor.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <string>

using namespace LAMMPS_NS;
using namespace FixConst;

FixPfsphContact::FixPfsphContact(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  for (int iarg = 3; iarg < narg; iarg += 2) {
    const std::string key = arg[iarg];
    if (key != "stiffness" && key != "distance")
      error->all(FLERR, "fix pfsph/contact: unknown keyword {} (stiffness or distance)", key);
    if (iarg + 1 >= narg) error->all(FLERR, "fix pfsph/contact: {} needs a value", key);
    const std::string val = arg[iarg + 1];
    double x = 0.0;
    try {
      size_t used = 0;
      x = std::stod(val, &used);
      if (used != val.size()) x = -1.0;
    } catch (...) {
      x = -1.0;
    }
    if (!(x > 0.0) || !std::isfinite(x))
      error->all(FLERR, "fix pfsph/contact: {} must be a number > 0, got {}", key, val);
    (key == "stiffness" ? kc_ : distance_) = x;
  }
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 2;
  global_freq = 1;
  extscalar = 1;
  extvector = 0;
  energy_global_flag = 1;    // the contact energy: fix pfsph/integrate checks the fix's work against it
}

int FixPfsphContact::setmask()
{
  return POST_FORCE;
}

void FixPfsphContact::init()
{
  pair_ = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair_) error->all(FLERR, "fix pfsph/contact needs pair_style pfsph");
  if (modify->get_fix_by_style("^pfsph/integrate").empty())
    error->all(FLERR, "fix pfsph/contact needs fix pfsph/integrate");
  state_ = pair_->state();
  const int D = pair_->dim();
  if (D == 1) error->all(FLERR, "fix pfsph/contact: a 1D body (pair_style pfsph dim 1) has no contact");
  // the fastest wave speed (which sets the step) and the lightest material: the frequency
  // sqrt(2 k / m) of a contact of the lightest particles is then about c_max / dx, within the
  // step's stability limit (docs/fix_pfsph_contact.md)
  double rho_min = 0.0;
  for (int t = 1; t <= atom->ntypes; t++) {
    const double r = pair_->material(t).rho0();
    rho_min = t == 1 ? r : std::min(rho_min, r);
  }
  const double dx = pair_->dx();
  d_ = distance_ > 0.0 ? distance_ : dx;
  k_ = kc_ * rho_min * pair_->cmax() * pair_->cmax() * std::pow(dx, D - 2);
  for (auto f : modify->get_fix_by_style("^pfsph/contact$"))
    if (f != this)
      error->all(FLERR, "fix pfsph/contact: fixes {} and {} would both act (twice the stiffness); define one", f->id,
                 id);
  support_ = 2.0 * pair_->h();
  if (d_ >= support_)
    error->all(FLERR,
               "fix pfsph/contact: distance {:.6g} is not below the kernel support 2h = {:.6g}: bonded neighbours "
               "would be taken for contacts",
               d_, support_);
  // (no LAMMPS neighbour list: one within the pair's cutoff holds some 230 neighbours per particle
  // at hratio 1.3, of which only those within d can touch; find_candidates bins by d + skin)
  candidates_epoch_ = -1;
  warn_reneighbouring();
}

// the pairs are found at LAMMPS's reneighbourings: say so when these are not made before a
// particle has moved skin/2 (neigh_modify), once per setting
void FixPfsphContact::warn_reneighbouring()
{
  std::string what;
  if (neighbor->build_once) what = "once yes";
  else if (!neighbor->dist_check || neighbor->every > 1 || neighbor->delay > 0)
    what = fmt::format("every {} delay {} check {}", neighbor->every, neighbor->delay,
                       neighbor->dist_check ? "yes" : "no");
  if (what == warned_neigh_) return;
  warned_neigh_ = what;
  if (what.empty() || comm->me != 0) return;
  if (neighbor->build_once)
    error->warning(FLERR,
                   "fix pfsph/contact: with neigh_modify once yes LAMMPS does not reneighbour during a run, and the "
                   "fix finds its pairs only then: no contact that was not there at the run's start can act; use "
                   "neigh_modify once no every 1 delay 0 check yes");
  else
    error->warning(FLERR,
                   "fix pfsph/contact: neigh_modify {}: the fix finds its pairs when LAMMPS reneighbours, and "
                   "where that waits after a particle moved skin/2 a pair can come within the contact distance "
                   "unseen; its force then starts late and deep, creating energy that the balance books as "
                   "external work (W_ext) and cannot see; use neigh_modify every 1 delay 0 check yes",
                   what);
}

void FixPfsphContact::post_run()
{
  // LAMMPS's count of builds made later than its rule allowed (every, delay): pairs may have been
  // missed (docs/fix_pfsph_contact.md)
  const bigint late = neighbor->ndanger - danger_at_setup_;
  const bool rule = neighbor->every == 1 && neighbor->delay == 0 && neighbor->dist_check;
  if (late > 0 && comm->me == 0)
    error->warning(FLERR,
                   "fix pfsph/contact: LAMMPS made {} dangerous neighbour builds in this run (a particle had moved "
                   "more than skin/2 before one): contacts may have been missed; {}",
                   late,
                   rule ? "particles move more than skin/2 in one step: use a larger neighbor skin"
                        : "use neigh_modify every 1 delay 0 check yes");
}

void FixPfsphContact::setup(int vflag)
{
  candidates_epoch_ = -1;
  danger_at_setup_ = neighbor->ndanger;
  post_force(vflag);
}

/* ----------------------------------------------------------------------
   at each reneighbouring (the state's bond epoch): the pairs of the group closer than d + skin
   whose reference distance is at least 2h, each particle's partners in ID order.  LAMMPS
   reneighbours before any particle has moved skin/2 from its position then, so no other pair can
   come within d before the next one (the guarantee of LAMMPS's own lists, with d for the cutoff).
   Bins of at least d + skin over the owned and ghost particles of the group; a ghost shell of
   2h + skin holds every partner (local)
------------------------------------------------------------------------- */

void FixPfsphContact::find_candidates()
{
  candidates_epoch_ = state_->bond_epoch();
  const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
  double **x = atom->x, **X0 = state_->x0();
  const int *mask = atom->mask;
  const tagint *tag = atom->tag;
  const int D = pair_->dim();
  const bool periodic = domain->xperiodic || domain->yperiodic || domain->zperiodic;
  const double reach = d_ + neighbor->skin, reach2 = reach * reach, s2 = support_ * support_;
  cand_first_.assign(1, 0);
  cand_i_.clear();
  cand_j_.clear();
  double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {0.0, 0.0, 0.0};
  int members = 0;
  for (int i = 0; i < nall; i++) {
    if (!(mask[i] & groupbit)) continue;
    for (int a = 0; a < D; a++) {
      lo[a] = members ? std::min(lo[a], x[i][a]) : x[i][a];
      hi[a] = members ? std::max(hi[a], x[i][a]) : x[i][a];
    }
    members++;
  }
  if (members < 2) return;
  // bins no smaller than the reach, and no more of them than about twice the particles (a sparse
  // scene in a wide box): a particle's partners are then in its own and the adjacent bins
  double size = reach;
  long nbin[3] = {1, 1, 1};
  for (;;) {
    double total = 1.0;
    for (int a = 0; a < D; a++) total *= 1.0 + std::floor((hi[a] - lo[a]) / size);
    if (total <= 2.0 * members + 27.0) break;
    size *= 1.25;
  }
  for (int a = 0; a < D; a++) nbin[a] = 1 + (long) ((hi[a] - lo[a]) / size);
  auto bin_of = [&](const double *xi, long c[3]) {
    for (int a = 0; a < 3; a++) c[a] = a < D ? std::min(nbin[a] - 1, (long) ((xi[a] - lo[a]) / size)) : 0;
  };
  bin_head_.assign(nbin[0] * nbin[1] * nbin[2], -1);
  bin_next_.assign(nall, -1);
  long c[3];
  for (int i = nall - 1; i >= 0; i--) {
    if (!(mask[i] & groupbit)) continue;
    bin_of(x[i], c);
    const long b = (c[2] * nbin[1] + c[1]) * nbin[0] + c[0];
    bin_next_[i] = bin_head_[b];
    bin_head_[b] = i;
  }
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    touching_.clear();
    bin_of(x[i], c);
    long n[3];
    for (n[2] = std::max(0L, c[2] - 1); n[2] <= std::min(nbin[2] - 1, c[2] + 1); n[2]++)
      for (n[1] = std::max(0L, c[1] - 1); n[1] <= std::min(nbin[1] - 1, c[1] + 1); n[1]++)
        for (n[0] = std::max(0L, c[0] - 1); n[0] <= std::min(nbin[0] - 1, c[0] + 1); n[0]++)
          for (int j = bin_head_[(n[2] * nbin[1] + n[1]) * nbin[0] + n[0]]; j >= 0; j = bin_next_[j]) {
            if (j == i) continue;
            double r2 = 0.0;
            for (int a = 0; a < D; a++) r2 += (x[i][a] - x[j][a]) * (x[i][a] - x[j][a]);
            if (r2 >= reach2) continue;
            // joined by a bond (reference distance below the support): the body's own business
            double dX[3] = {X0[i][0] - X0[j][0], X0[i][1] - X0[j][1], X0[i][2] - X0[j][2]};
            if (periodic) domain->minimum_image_big(FLERR, dX);
            double R2 = 0.0;
            for (int a = 0; a < D; a++) R2 += dX[a] * dX[a];
            if (R2 < s2) continue;
            touching_.emplace_back(tag[j], j);
          }
    if (touching_.empty()) continue;
    // in the order of the partners' IDs, whatever order the particles have on this rank
    std::sort(touching_.begin(), touching_.end());
    cand_i_.push_back(i);
    for (const auto &t : touching_) cand_j_.push_back(t.second);
    cand_first_.push_back((int) cand_j_.size());
  }
}

void FixPfsphContact::post_force(int /*vflag*/)
{
  energy_ = pairs_ = 0.0;
  closest_ = 1.0;
  if (!state_ || !state_->built()) return;
  // (the ghosts are at this stage's positions: fix pfsph/integrate sends them before its own stages)
  double **x = atom->x, **f = atom->f;
  const int D = pair_->dim();
  const double d2 = d_ * d_;
  if (candidates_epoch_ != state_->bond_epoch()) find_candidates();
  for (size_t c = 0; c < cand_i_.size(); c++) {
    const int i = cand_i_[c];
    double fi[3] = {0.0, 0.0, 0.0};
    for (int k = cand_first_[c]; k < cand_first_[c + 1]; k++) {
      const int j = cand_j_[k];
      double del[3] = {0.0, 0.0, 0.0}, r2 = 0.0;
      for (int a = 0; a < D; a++) {
        del[a] = x[i][a] - x[j][a];
        r2 += del[a] * del[a];
      }
      if (r2 >= d2) continue;
      const double r = std::sqrt(r2), over = d_ - r;
      // (two particles at one point: no direction, no force)
      const double fr = r > 0.0 ? k_ * over / r : 0.0;
      for (int a = 0; a < D; a++) fi[a] += fr * del[a];
      energy_ += 0.25 * k_ * over * over;    // (half of the pair's energy, from each side)
      pairs_ += 0.5;
      closest_ = std::min(closest_, r / d_);
    }
    for (int a = 0; a < D; a++) f[i][a] += fi[a];
  }
}

// the contact energy sum 1/2 k (d - r)^2 over the pairs in contact (global)
double FixPfsphContact::compute_scalar()
{
  double all = 0.0;
  MPI_Allreduce(&energy_, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

// [1] the pairs in contact, [2] the smallest r / d among them (1: none), of the last evaluation
double FixPfsphContact::compute_vector(int n)
{
  double all = 0.0;
  if (n == 0) MPI_Allreduce(&pairs_, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  else MPI_Allreduce(&closest_, &all, 1, MPI_DOUBLE, MPI_MIN, world);
  return all;
}
