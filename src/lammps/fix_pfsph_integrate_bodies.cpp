/* pfsph -- fix pfsph/integrate: the bodies of the simulation, for the angular-momentum projection.
 *
 * Particles that no chain of reference bonds joins exert no force on each other (pfsph has no
 * contact), so each such part is a body of its own, with its own linear and angular momentum.
 * The projection keeps them body by body (fix_pfsph_integrate_project.cpp): one projection over
 * all particles would move a body at rest to correct the torque of another.  A body is labelled by
 * the smallest ID among its particles: a union-find over each rank's owned particles and the
 * ghosts their bonds reach, then rounds in which the ghosts take their owners' labels and every
 * part of a rank the smallest label in it, until no label changes on any rank. */
#include "fix_pfsph_integrate.h"

#include "fix_pfsph_state.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "group.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

using namespace LAMMPS_NS;

namespace {
// beyond this many bodies the projection's sums (70 integers per sum and body, in one reduction
// per stage) would cost more than the step
constexpr int kMaxBodies = 1024;
}    // namespace

void FixPfsphIntegrate::find_bodies()
{
  const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
  const tagint *tag = atom->tag;
  label_.assign(std::max(atom->nmax, 1), 0.0);    // (IDs as doubles: exact below 2^53)
  for (int i = 0; i < nlocal; i++) label_[i] = (double) tag[i];
  // the parts of this rank: the owned particles joined through their bonds, to owned partners
  // or to ghosts
  std::vector<int> up(nall);
  std::iota(up.begin(), up.end(), 0);
  auto root = [&up](int i) {
    while (up[i] != i) i = up[i] = up[up[i]];
    return i;
  };
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < state->npartner(i); k++) {
      const int j = atom->map(state->partner(i, k));
      if (j < 0) continue;    // (the partners are present once mapped; the mapping reports the rest)
      const int a = root(i), b = root(j);
      if (a != b) up[std::max(a, b)] = std::min(a, b);
    }
  std::vector<double> least(nall);
  for (;;) {
    comm->forward_comm(this, 1);
    std::fill(least.begin(), least.end(), std::numeric_limits<double>::infinity());
    for (int i = 0; i < nall; i++) {
      double &l = least[root(i)];
      l = std::min(l, label_[i]);
    }
    int changed = 0, any = 0;
    for (int i = 0; i < nlocal; i++) {
      const double l = least[root(i)];
      if (l < label_[i]) label_[i] = l, changed = 1;
    }
    MPI_Allreduce(&changed, &any, 1, MPI_INT, MPI_MAX, world);
    if (!any) break;
  }
  // the labels of all bodies, on every rank
  std::vector<tagint> mine;
  for (int i = 0; i < nlocal; i++) mine.push_back((tagint) label_[i]);
  std::sort(mine.begin(), mine.end());
  mine.erase(std::unique(mine.begin(), mine.end()), mine.end());
  int n = (int) mine.size();
  std::vector<int> counts(comm->nprocs), starts(comm->nprocs, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  for (int r = 1; r < comm->nprocs; r++) starts[r] = starts[r - 1] + counts[r - 1];
  std::vector<tagint> all(starts.back() + counts.back());
  MPI_Allgatherv(mine.data(), n, MPI_LMP_TAGINT, all.data(), counts.data(), starts.data(), MPI_LMP_TAGINT, world);
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  body_ids_ = all;
  grouped_epoch_ = -1;    // (body_ changed: group again)
  nbodies_ = std::max((int) all.size(), 1);
  if (angmom_ && nbodies_ > kMaxBodies)
    error->all(FLERR,
               "fix pfsph/integrate: angmom yes: the particles form {} separate bodies (no chain of bonds joins "
               "them), more than the projection keeps apart ({}); use angmom no",
               nbodies_, kMaxBodies);
  for (int i = 0; i < nlocal; i++)
    body_[i] = (double) (std::lower_bound(body_ids_.begin(), body_ids_.end(), (tagint) label_[i]) - body_ids_.begin());
  const auto contacts = modify->get_fix_by_style("^pfsph/contact$");
  std::string contact =
      contacts.empty() ? std::string("they pass through each other: add fix pfsph/contact (docs/fix_pfsph_contact.md)")
      : contacts[0]->igroup == 0 ? std::string("fix pfsph/contact acts between them")
                                 : fmt::format("fix pfsph/contact acts between the particles of its group {} only",
                                               group->names[contacts[0]->igroup]);
  if (!contacts.empty() && contacts[0]->igroup != 0 && nbodies_ > 1 && nbodies_ <= (1 << 16)) {
    // how many bodies the group reaches into: one alone can touch only itself
    std::vector<int> in(nbodies_, 0), in_all(nbodies_, 0);
    for (int i = 0; i < nlocal; i++)
      if (atom->mask[i] & contacts[0]->groupbit) in[(int) body_[i]] = 1;
    MPI_Allreduce(in.data(), in_all.data(), nbodies_, MPI_INT, MPI_MAX, world);
    const int reached = std::accumulate(in_all.begin(), in_all.end(), 0);
    contact += fmt::format(", which holds particles of {} of the {} bodies{}", reached, nbodies_,
                           reached < 2 ? " (so no contact between bodies acts)" : "");
  }
  // (printed when it changes: the number of bodies, or a contact fix defined between runs)
  const std::string line =
      nbodies_ < 2
          ? std::string()
          : fmt::format("pfsph/integrate: the particles form {} separate bodies (no chain of bonds joins them): "
                        "{}{}\n",
                        nbodies_, angmom_ ? "the projection keeps each one's momentum and angular momentum; " : "",
                        contact);
  if (comm->me == 0 && !line.empty() && line != bodies_line_) utils::logmesg(lmp, line);
  bodies_line_ = line;
}

// the owned particles grouped by body, in local order within each (projections of several
// bodies); the particles move only at reneighbouring, which changes the state's bond epoch
void FixPfsphIntegrate::group_by_body()
{
  const int nlocal = atom->nlocal;
  if (grouped_epoch_ == state->bond_epoch() && (int) body_order_.size() == nlocal) return;
  grouped_epoch_ = state->bond_epoch();
  body_start_.assign(nbodies_ + 1, 0);
  for (int i = 0; i < nlocal; i++) body_start_[(int) body_[i] + 1]++;
  for (int b = 0; b < nbodies_; b++) body_start_[b + 1] += body_start_[b];
  body_order_.resize(nlocal);
  std::vector<int> next(body_start_.begin(), body_start_.end() - 1);
  for (int i = 0; i < nlocal; i++) body_order_[next[(int) body_[i]]++] = i;
}

int FixPfsphIntegrate::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  for (int ii = 0; ii < n; ii++) buf[ii] = label_[list[ii]];
  return n;
}

void FixPfsphIntegrate::unpack_forward_comm(int n, int first, double *buf)
{
  for (int ii = 0; ii < n; ii++) label_[first + ii] = buf[ii];
}

// at each step's start, the first step of a run: the particle count, and, after 'run N pre no'
// (which makes no set-up and builds no neighbour list), what a command between runs did on several
// ranks.  If it only sent the ghosts again (write_restart with no particle changing rank), LAMMPS
// reneighbours at this step and the bonds are mapped to the new ghosts.  If particles changed rank
// (balance, or an exchange inside write_restart or displace_atoms), their forces are gone: LAMMPS
// does not carry forces with migrating atoms, so that is an error
void FixPfsphIntegrate::start_step()
{
  const bool set_up = setup_energy_pending_;    // (set by setup(), cleared at the first step after it)
  if (loop_start_ < 0.0) loop_start_ = MPI_Wtime();
  next_reneighbor = -1;
  if (update->firststep == run_first_) return;
  run_first_ = update->firststep;
  state->check_count();
  int stale = state->partners_current() ? 0 : 1, moved = owned_signature() != owned_at_end_, any[2], all[2];
  any[0] = stale, any[1] = moved;
  MPI_Allreduce(any, all, 2, MPI_INT, MPI_MAX, world);
  if (set_up || !all[0]) return;
  if (all[1])
    error->all(FLERR,
               "fix pfsph/integrate: particles changed processors since the last run (balance, or write_restart "
               "or displace_atoms on several ranks), and 'run N pre no' keeps the forces of before, which LAMMPS "
               "does not carry with migrating particles; use 'run N' (pre yes) after such commands");
  next_reneighbor = update->ntimestep;
}

// the owned particles in their local order (an exchange that moved any between the ranks changes it)
uint64_t FixPfsphIntegrate::owned_signature() const
{
  uint64_t h = (uint64_t) atom->nlocal * 0x9E3779B97F4A7C15ULL;
  for (int i = 0; i < atom->nlocal; i++) h = (h ^ (uint64_t) atom->tag[i]) * 0x100000001B3ULL;
  return h;
}
