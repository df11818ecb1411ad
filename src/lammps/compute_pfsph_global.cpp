/* pfsph -- compute pfsph/global, see compute_pfsph_global.h */
#include "compute_pfsph_global.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

using namespace LAMMPS_NS;

ComputePfsphGlobal::ComputePfsphGlobal(LAMMPS *lmp, int narg, char **arg) : Compute(lmp, narg, arg)
{
  if (narg != 3) error->all(FLERR, "compute pfsph/global: unknown keyword {}", arg[3]);
  vector_flag = 1;
  size_vector = 14;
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
  state = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
}

void ComputePfsphGlobal::compute_vector()
{
  invoked_vector = update->ntimestep;
  if (!state) state = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const int *type = atom->type;
  double **x = atom->x;
  double **v = atom->v;
  const int D = pair->dim;
  double sum[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  double minJ = 1.0e300;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const pfsph::Material &m = pair->material(type[i]);
    const double V = state->vol[i] > 0.0 ? state->vol[i] : pair->particle_volume(i);
    const double mass = V * m.rho0();
    Eigen::Vector3d vi(v[i][0], v[i][1], v[i][2]), xi(x[i][0], x[i][1], x[i][2]);
    for (int a = D; a < 3; a++) vi[a] = 0.0;
    sum[0] += 0.5 * mass * vi.squaredNorm();
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> F3(state->F[i]);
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
    sum[1] += V * psi;
    const Eigen::Vector3d p = mass * vi;
    const Eigen::Vector3d L = xi.cross(p);
    for (int a = 0; a < 3; a++) {
      sum[2 + a] += p[a];
      sum[5 + a] += L[a];
    }
    minJ = std::min(minJ, J);
  }
  double all[9];
  MPI_Allreduce(sum, all, 8, MPI_DOUBLE, MPI_SUM, world);
  double minall;
  MPI_Allreduce(&minJ, &minall, 1, MPI_DOUBLE, MPI_MIN, world);
  vector[0] = all[0];
  vector[1] = all[1];
  vector[2] = all[0] + all[1];
  for (int a = 0; a < 6; a++) vector[3 + a] = all[2 + a];
  vector[9] = minall;

  // pressure-oscillation and hourglass detectors (formulation.md §10)
  if (atom->nmax > nmax) {
    nmax = atom->nmax;
    memory->destroy(det);
    memory->create(det, nmax, 3, "pfsph/global:det");
  }
  pair->detectors(det);
  // pass 1: V, V p, V hg, max |p|;  pass 2: V (p - S p)^2, V (p - pbar)^2, V |p - pbar|,
  // V (p - pbar) s
  double s1[3] = {0.0, 0.0, 0.0}, pmax = 0.0;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double V = state->vol[i];
    s1[0] += V;
    s1[1] += V * det[i][2];
    s1[2] += V * det[i][1];
    pmax = std::max(pmax, std::fabs(det[i][2]));
  }
  double a1[3], pmaxall;
  MPI_Allreduce(s1, a1, 3, MPI_DOUBLE, MPI_SUM, world);
  MPI_Allreduce(&pmax, &pmaxall, 1, MPI_DOUBLE, MPI_MAX, world);
  const double pbar = a1[0] > 0.0 ? a1[1] / a1[0] : 0.0;
  double s2[4] = {0.0, 0.0, 0.0, 0.0};
  const double dx = pair->dx;
  // lattice indices counted from the body's lowest reference coordinate
  double lo[3] = {1e300, 1e300, 1e300}, loall[3];
  for (int i = 0; i < nlocal; i++)
    for (int a = 0; a < 3; a++) lo[a] = std::min(lo[a], state->X0[i][a]);
  MPI_Allreduce(lo, loall, 3, MPI_DOUBLE, MPI_MIN, world);
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double V = state->vol[i];
    const double p = det[i][2];
    s2[0] += V * (p - det[i][0]) * (p - det[i][0]);
    s2[1] += V * (p - pbar) * (p - pbar);
    s2[2] += V * std::fabs(p - pbar);
    long parity = 0;
    for (int a = 0; a < D; a++) parity += std::lround((state->X0[i][a] - loall[a]) / dx);
    s2[3] += V * (p - pbar) * ((parity & 1) ? -1.0 : 1.0);
  }
  double a2[4];
  MPI_Allreduce(s2, a2, 4, MPI_DOUBLE, MPI_SUM, world);
  vector[10] = a2[1] > 0.0 ? std::sqrt(a2[0] / a2[1]) : 0.0;                    // eta_p
  vector[11] = a2[2] > 0.0 ? std::fabs(a2[3]) / a2[2] : 0.0;                    // c_N
  vector[12] = a1[0] > 0.0 ? a1[2] / a1[0] : 0.0;                               // hourglass
  vector[13] = (pmaxall > 0.0 && a1[0] > 0.0) ? std::sqrt(a2[0] / a1[0]) / pmaxall : 0.0;
}
