/* pfsph -- fix pfsph/integrate: the energy bookkeeping (docs/theory.md (27)).
 *
 *   dE/dt = sum_a v_a . (m_a b + f_D4,a + f_D2,a + f_proj,a) - sum_prescribed v . f + d/dt KE_prescribed
 *
 * Each power is taken at a stage's (v, f) and integrated with that stage's weight (rk2 1/2, 1/2;
 * rk3 1/6, 1/6, 2/3; leapfrog at (x^{n+1}, v^{n+1/2})), so that E - E0 - W_ext is the energy
 * the scheme itself removed (negative) or created (positive). */
#include "fix_pfsph_integrate.h"

#include "fix_pfsph_state.h"
#include "fix_pfsph_velocity.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "update.h"

#include <cmath>

using namespace LAMMPS_NS;

namespace {
// the energy balance E - E0 - W_ext, as a fraction of |E0| + |W_ext|: above kBalanceWarn a
// warning (energy created beyond the bounded error of the schemes), above kBalanceError an error
constexpr double kBalanceWarn = 1.0e-3;
constexpr double kBalanceError = 0.25;
constexpr int kRestartValues = 8;
}    // namespace

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::accumulate(double weight)
{
  const double w = weight * update->dt;
  double **v = atom->v, **f = atom->f;
  const double *vol = state->volume();
  const double *body = settings_.body;
  double pb = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double m = vol[i] * pair->rho0(atom->type[i]);
    for (int a = 0; a < dim_; a++) pb += m * body[a] * v[i][a];
  }
  double pc = 0.0;
  for (auto bc : bcs) pc += bc->reaction_power(v, f, dim_);
  const double *pd = pair->dissipation_power();
  works_.body += w * pb;
  works_.bc += w * pc;
  works_.proj += w * proj_power_;
  works_.d4 -= w * pd[0];
  works_.d2 -= w * pd[1];
}

// the kinetic energy of the prescribed components (global)
double FixPfsphIntegrate::prescribed_ke()
{
  double ke = 0.0, all = 0.0;
  for (auto bc : bcs) ke += bc->prescribed_ke(atom->v, state->volume(), pair->rho0_by_type().data(), dim_);
  MPI_Allreduce(&ke, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

// kinetic plus strain energy of the whole body (global), with the strain energy of the last
// evaluation that computed it (the current state on energy steps)
double FixPfsphIntegrate::energy_now()
{
  double **v = atom->v;
  const double *vol = state->volume();
  double e = pair->eng_vdwl;
  for (int i = 0; i < atom->nlocal; i++) {
    const double m = vol[i] * pair->rho0(atom->type[i]);
    for (int a = 0; a < dim_; a++) e += 0.5 * m * v[i][a] * v[i][a];
  }
  double all = 0.0;
  MPI_Allreduce(&e, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

void FixPfsphIntegrate::balance(double *out)
{
  double loc[5] = {works_.body, works_.bc, works_.proj, works_.d4, works_.d2};
  MPI_Allreduce(loc, out, 5, MPI_DOUBLE, MPI_SUM, world);
  out[1] += prescribed_ke() - KEc0_;
  out[5] = E0_;
}

/* ----------------------------------------------------------------------
   on energy steps: energy created (E - E0 - W_ext > 0) beyond the schemes' bounded error is a
   warning (once per run), and beyond kBalanceError of the energy scale an error
------------------------------------------------------------------------- */

void FixPfsphIntegrate::check_balance()
{
  if (update->eflag_global != update->ntimestep) return;
  double b[6];
  balance(b);
  const double wext = b[0] + b[1];
  const double created = energy_now() - E0_ - wext;
  const double scale = std::fabs(E0_) + std::fabs(wext);
  if (!(scale > 0.0)) return;
  if (created > kBalanceError * scale)
    error->all(FLERR,
               "fix pfsph/integrate: the energy grew by {:.4g} beyond the work of the loads by step {} ({:.3g} of "
               "|E0| + |W_ext|): the run is unstable; lower cfl (docs/choosing_settings.md)",
               created, update->ntimestep, created / scale);
  if (created > kBalanceWarn * scale && !warned_) {
    warned_ = true;
    if (comm->me == 0)
      error->warning(FLERR,
                     "fix pfsph/integrate: energy created by step {}: E - E0 - W_ext = {:.4g} ({:.3g} of "
                     "|E0| + |W_ext|); compute pfsph/global reports the balance",
                     update->ntimestep, created, created / scale);
  }
}

/* ----------------------------------------------------------------------
   restart: the energy bookkeeping (global totals, kept on rank 0)
------------------------------------------------------------------------- */

void FixPfsphIntegrate::write_restart(FILE *fp)
{
  double loc[5] = {works_.body, works_.bc, works_.proj, works_.d4, works_.d2}, all[5];
  MPI_Allreduce(loc, all, 5, MPI_DOUBLE, MPI_SUM, world);
  const double list[kRestartValues] = {all[0], all[1], all[2], all[3], all[4], E0_, KEc0_, (double) have_e0_};
  if (comm->me == 0) {
    int size = kRestartValues * sizeof(double);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), kRestartValues, fp);
  }
}

void FixPfsphIntegrate::restart(char *buf)
{
  auto list = (double *) buf;
  const bool root = comm->me == 0;
  works_.body = root ? list[0] : 0.0;
  works_.bc = root ? list[1] : 0.0;
  works_.proj = root ? list[2] : 0.0;
  works_.d4 = root ? list[3] : 0.0;
  works_.d2 = root ? list[4] : 0.0;
  E0_ = list[5];
  KEc0_ = list[6];
  have_e0_ = list[7] != 0.0;
}
