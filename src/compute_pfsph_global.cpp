/* pfsph -- compute pfsph/global, see compute_pfsph_global.h */
#include "compute_pfsph_global.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "update.h"

#include <Eigen/Dense>
#include <cmath>

using namespace LAMMPS_NS;

ComputePfsphGlobal::ComputePfsphGlobal(LAMMPS *lmp, int narg, char **arg) : Compute(lmp, narg, arg)
{
  if (narg != 3) error->all(FLERR, "compute pfsph/global: unknown keyword {}", arg[3]);
  vector_flag = 1;
  size_vector = 10;
  extvector = 0;
  vector = new double[size_vector];
}

ComputePfsphGlobal::~ComputePfsphGlobal()
{
  delete[] vector;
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
}
