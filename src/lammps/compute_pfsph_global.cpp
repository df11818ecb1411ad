/* pfsph -- compute pfsph/global, see compute_pfsph_global.h */
#include "compute_pfsph_global.h"

#include "fix_pfsph_integrate.h"
#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "detectors.h"

#include "atom.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

using namespace LAMMPS_NS;

ComputePfsphGlobal::ComputePfsphGlobal(LAMMPS *lmp, int narg, char **arg) : Compute(lmp, narg, arg)
{
  for (int iarg = 3; iarg < narg; iarg += 2) {
    const std::string key = arg[iarg];
    if (key != "detectors") error->all(FLERR, "compute pfsph/global: unknown keyword {}", key);
    if (iarg + 1 >= narg) error->all(FLERR, "compute pfsph/global: {} needs a value (yes or no)", key);
    const std::string val = arg[iarg + 1];
    if (val == "yes") detectors_ = true;
    else if (val == "no") detectors_ = false;
    else error->all(FLERR, "compute pfsph/global: detectors must be yes or no, got {}", val);
  }
  vector_flag = 1;
  size_vector = 21;
  extvector = 0;
  vector = new double[size_vector];
}

ComputePfsphGlobal::~ComputePfsphGlobal()
{
  delete[] vector;
  memory->destroy(det);
}

void ComputePfsphGlobal::init()
{
  pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair) error->all(FLERR, "compute pfsph/global needs pair_style pfsph");
  state = pair->state();
  auto fixes = modify->get_fix_by_style("^pfsph/integrate$");
  integrate = fixes.empty() ? nullptr : dynamic_cast<FixPfsphIntegrate *>(fixes[0]);
}

/* ----------------------------------------------------------------------
   energies, momenta and min J: [0] kinetic, [1] strain, [3-5] linear, [6-8] angular momentum
------------------------------------------------------------------------- */

void ComputePfsphGlobal::totals(double *sum, double &minJ, int bits)
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const int *type = atom->type;
  double **x = atom->x;
  double **v = atom->v;
  double **F = state->defgrad();
  const double *vol = state->volume();
  const double *share = state->energy_shares();    // (mirror planes: the energies' shares)
  const int D = pair->dim();
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & bits)) continue;
    const pfsph::Material &m = pair->material(type[i]);
    const double V = vol[i] > 0.0 ? vol[i] : state->particle_volume(i);
    const double mass = V * m.rho0();
    Eigen::Vector3d vi(v[i][0], v[i][1], v[i][2]), xi(x[i][0], x[i][1], x[i][2]);
    for (int a = D; a < 3; a++) vi[a] = 0.0;
    const double s = share ? share[i] : 1.0;
    sum[0] += 0.5 * (s * mass) * vi.squaredNorm();
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> F3(F[i]);
    double J, psi;
    if (D == 1) {
      J = F3(0, 0);
      psi = m.energy<1>(F3.topLeftCorner<1, 1>());
    } else if (D == 2) {
      J = F3.topLeftCorner<2, 2>().determinant();
      psi = m.energy<2>(F3.topLeftCorner<2, 2>());
    } else {
      J = F3.determinant();
      psi = m.energy<3>(F3);
    }
    sum[1] += (s * V) * psi;
    const Eigen::Vector3d p = mass * vi;
    const Eigen::Vector3d L = xi.cross(p);
    for (int a = 0; a < 3; a++) {
      sum[2 + a] += p[a];
      sum[5 + a] += L[a];
    }
    minJ = std::min(minJ, J);
  }
}

void ComputePfsphGlobal::compute_vector()
{
  invoked_vector = update->ntimestep;
  if (!state) state = pair->state();
  const int nlocal = atom->nlocal;
  double sum[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  double minJ = 1.0e300;
  totals(sum, minJ, groupbit);
  double all[9];
  MPI_Allreduce(sum, all, 8, MPI_DOUBLE, MPI_SUM, world);
  double minall;
  MPI_Allreduce(&minJ, &minall, 1, MPI_DOUBLE, MPI_MIN, world);
  vector[0] = all[0];
  vector[1] = all[1];
  vector[2] = all[0] + all[1];
  for (int a = 0; a < 6; a++) vector[3 + a] = all[2 + a];
  vector[9] = minall;

  // pressure-oscillation and hourglass detectors (docs/theory.md (66)-(69)): one pass over the
  // bonds, skipped with 'detectors no' (their elements are then NaN)
  if (detectors_) detector_elements(nlocal);
  else
    for (int k = 10; k < 14; k++) vector[k] = std::numeric_limits<double>::quiet_NaN();

  // the energy balance of the whole body since the first run (fix pfsph/integrate)
  // (without the fix every element of it is 0)
  double b[8] = {0.0, 0.0, 0.0, 0.0, 0.0, vector[2], 0.0, 0.0};
  if (integrate) integrate->balance(b);
  vector[14] = b[0] + b[1] + b[7];    // W_ext: body force, prescribed velocities, force fixes, input between runs
  vector[15] = b[3];                  // energy removed by D4
  vector[16] = b[4];                  // energy removed by D2
  vector[17] = b[2];                  // work of the angular-momentum projection
  // the balance is the whole body's: for a group, with the energy of all particles
  double E = vector[2];
  if (integrate && igroup != 0) {
    double whole[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, two[2], unused = 1.0e300;
    totals(whole, unused, 1);    // (group all's bit)
    MPI_Allreduce(whole, two, 2, MPI_DOUBLE, MPI_SUM, world);
    E = two[0] + two[1];
  }
  vector[18] = E + b[6] - b[5] - vector[14];    // E (+ shadow) - E0 - W_ext: < 0 removed, > 0 created
  vector[19] = integrate ? b[5] : 0.0;          // E0: E (+ shadow) at the first run's setup
  vector[20] = b[6];                            // the leapfrog's shadow term (0 for rk2, rk3)
}

// elements [11]-[14]: the detectors' bond pass and their global sums
void ComputePfsphGlobal::detector_elements(int nlocal)
{
  if (atom->nmax > nmax) {
    nmax = atom->nmax;
    memory->destroy(det);
    memory->create(det, nmax, 3, "pfsph/global:det");
  }
  pair->detectors(det);
  namespace dt = pfsph::detectors;
  dt::Sums s;
  const double *vol = state->volume();
  dt::first_sums(nlocal, atom->mask, groupbit, vol, det, s);
  double a1[3], pmaxall;
  MPI_Allreduce(s.first, a1, 3, MPI_DOUBLE, MPI_SUM, world);
  MPI_Allreduce(&s.pmax, &pmaxall, 1, MPI_DOUBLE, MPI_MAX, world);
  const double pbar = a1[0] > 0.0 ? a1[1] / a1[0] : 0.0;
  // lattice indices counted from the body's lowest reference coordinate
  double lo[3];
  state->lowest_x0(lo);
  dt::second_sums(nlocal, pair->dim(), atom->mask, groupbit, vol, det, state->x0(), lo, pair->dx(), pbar, s);
  double a2[4];
  MPI_Allreduce(s.second, a2, 4, MPI_DOUBLE, MPI_SUM, world);
  dt::finish(a1, pmaxall, a2, vector + 10);
}
