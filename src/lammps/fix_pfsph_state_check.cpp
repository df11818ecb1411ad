/* pfsph -- fix PFSPH_STATE: the checks at every set-up that the particles are still the ones the
 * bonds were built for.  The bonds name their partners by atom ID and carry each particle's
 * reference volume V = m / rho0, so LAMMPS commands between runs that renumber the atoms
 * (reset_atoms id; delete_atoms, whose compress yes renumbers the rest even when it deletes
 * none), add or remove particles, or change a mass or a density would rewire the bonds or make
 * pfsph's masses differ from LAMMPS's, silently.  check_body runs before each set-up's evaluation;
 * 'run N pre no' makes no set-up, and there the mapping's quick test (map_partners, far_bonds) and
 * fix pfsph/integrate's first step (start_step) stand in (docs/lammps_commands.md). */

#include "fix_pfsph_state.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "update.h"

#include <algorithm>
#include <cmath>

using namespace LAMMPS_NS;

void FixPfsphState::check_count() const
{
  if (built_ && atom->natoms != natoms_built)
    error->all(FLERR,
               "pfsph: the number of particles changed from {} to {} after the reference configuration was "
               "built; particles cannot be added to or removed from a pfsph body (docs/lammps_commands.md)",
               natoms_built, atom->natoms);
}

void FixPfsphState::check_body()
{
  if (!built_) return;
  check_masses();    // (the count: init, which comes before every set-up)
  // every bond within the kernel support of the reference configuration, once after each mapping
  // of the partners by ID (which is where renumbered IDs would rewire the bonds: a set-up of
  // 'run N pre no' maps nothing, its local indices still point at the old partners); the first
  // of the lowest rank that has one reports
  if (checked_epoch_ == bond_epoch_) return;
  checked_epoch_ = bond_epoch_;
  tagint first[2] = {0, 0};
  double far = 0.0;
  const long bad = far_bonds(false, first, far);
  long all = 0;
  MPI_Allreduce(&bad, &all, 1, MPI_LONG, MPI_SUM, world);
  if (all) report_far_bonds(all, bad > 0, first, far);
}

// the owned particles' bonds (or only each one's first: the mapping's quick test during a run)
// whose partners are farther than 2h from them in the reference configuration, with the first
// of them (local)
long FixPfsphState::far_bonds(bool first_only, tagint *first, double &far) const
{
  const bool periodic = domain->xperiodic || domain->yperiodic || domain->zperiodic;
  const double reach2 = std::pow(2.0 * h_built * (1.0 + 1.0e-9), 2);
  long bad = 0;
  for (int i = 0; i < atom->nlocal; i++)
    for (int k = 0; k < (first_only ? std::min(npartner_[i], 1) : npartner_[i]); k++) {
      const int j = plocal[i][k];
      if (j < 0) continue;    // (missing partners are map_partners' report)
      double dX[3] = {0.0, 0.0, 0.0};
      if (dim_ == 1) pfsph::derived_bond_vector<1>(images_, X0[i], X0[j], pcode_[i][k], dX);
      else if (dim_ == 2) pfsph::derived_bond_vector<2>(images_, X0[i], X0[j], pcode_[i][k], dX);
      else pfsph::derived_bond_vector<3>(images_, X0[i], X0[j], pcode_[i][k], dX);
      // a bond across a periodic face: its partner's X0 is the owner's, a box length away, and the
      // box may have changed since the build (fix deform): not a test of the IDs, left out
      bool across = false;
      for (int a = 0; periodic && a < dim_; a++)
        across = across || (domain->periodicity[a] && std::fabs(dX[a]) > 0.5 * domain->prd[a]);
      if (across) continue;
      const double R2 = dX[0] * dX[0] + dX[1] * dX[1] + dX[2] * dX[2];
      if (!(R2 <= reach2) && bad++ == 0) first[0] = atom->tag[i], first[1] = partner_[i][k], far = std::sqrt(R2);
    }
  return bad;
}

// the error for bonds that far_bonds found (all: their global count; mine: this rank has one)
void FixPfsphState::report_far_bonds(long all, bool mine, tagint *first, double far) const
{
  report_first(mine, first, far);
  error->all(FLERR,
             "pfsph: {}{} bond(s) join particles farther apart in the reference configuration than the kernel "
             "support 2h = {:.6g} (particle {} and its partner {}, {:.6g} apart): the atom IDs changed since the "
             "bonds were built, and a bond names its partner by ID (reset_atoms id renumbers; so does "
             "delete_atoms with its default compress yes, even when it deletes none: use compress no, and "
             "particles cannot be removed from a pfsph body)",
             update->setupflag ? "" : "at least ", all, 2.0 * h_built, first[0], first[1], far);
}

// the IDs and the number of the first offender, on every rank, from the lowest rank that has one
void FixPfsphState::report_first(bool mine, tagint *ids, double &value) const
{
  int me = mine ? comm->me : comm->nprocs, root = 0;
  MPI_Allreduce(&me, &root, 1, MPI_INT, MPI_MIN, world);
  MPI_Bcast(ids, 2, MPI_LMP_TAGINT, root, world);
  MPI_Bcast(&value, 1, MPI_DOUBLE, root, world);
}

// every particle's mass is m = V rho0 of its reference volume (also before the h check of a new
// init: a changed mass changes the spacing, and so h, and the mass is what the user changed)
void FixPfsphState::check_masses() const
{
  if (!built_) return;
  long bad = 0, all = 0;
  tagint first[2] = {0, 0};
  double ratio = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double v = particle_volume(i);
    if (!(std::fabs(v - vol[i]) <= 1.0e-12 * vol[i]) && bad++ == 0) first[0] = atom->tag[i], ratio = v / vol[i];
  }
  MPI_Allreduce(&bad, &all, 1, MPI_LONG, MPI_SUM, world);
  if (!all) return;
  report_first(bad > 0, first, ratio);
  error->all(FLERR,
             "pfsph: the mass of {} particle(s) is not V rho0 of their reference volume V and their material's "
             "density (particle {}: m / rho0 is {:.6g} times its V): a mass or a density changed since the bonds "
             "were built (mass, set mass, pair_coeff rho, set type); V is part of the bonds, so keep m = V rho0",
             all, first[0], ratio);
}
