/* pfsph -- fix pfsph/integrate, see fix_pfsph_integrate.h */
#include "fix_pfsph_integrate.h"

#include "fix_pfsph_state.h"
#include "fix_pfsph_velocity.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;

// the stage updates are per particle: pair_style pfsph/omp threads them too
#define PFSPH_STAGE_LOOP _Pragma("omp parallel for schedule(static) num_threads(nth) if (nth > 1)")
using namespace FixConst;

namespace {
// default dissipation of formulation pF: above the TVD-RK2 stability minimum
// (alpha h/dx)^3/8 = 1/135 of formulation.md §C1 at cfl 0.3, hratio 1.3
constexpr double kKappa4Default = 1.0 / 8.0;
// default shock-capturing D2 of formulation pF (sensor-switched, so smooth fields see none)
constexpr double kKappa2Default = 1.0;
// D2 switch eps = min(1, (theta / sensor)^2); kappa2 and sensor were chosen on the rod
// (overshoot <= 15 % at tip-u RMS <= 1.1 %) and the low-dispersion cube (second order kept)
constexpr double kSensorDefault = 0.015;
// D4 rate bounds (Gershgorin, dt |D4|): above kD4WarnBound a warning, kD4SafeBound suggested
constexpr double kD4WarnBound = 6.0;
constexpr double kD4SafeBound = 4.0;
}

/* ---------------------------------------------------------------------- */

FixPfsphIntegrate::FixPfsphIntegrate(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (igroup != 0)
    error->all(FLERR, "fix pfsph/integrate: integrates the whole body; use group all, not {} "
               "(hold particles with fix pfsph/velocity)", arg[1]);
  time_integrate = 1;
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 4;
  extscalar = 0;
  extvector = 0;
  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/integrate " + key, error);
    const std::string val = arg[iarg + 1];
    if (key == "scheme") {
      if (val == "rk2") scheme = RK2;
      else if (val == "rk3") scheme = RK3;
      else if (val == "verlet") scheme = VERLET;
      else error->all(FLERR, "fix pfsph/integrate: scheme must be rk2, rk3 or verlet, got {}", val);
    } else if (key == "cfl") {
      cfl = utils::numeric(FLERR, val, false, lmp);
      if (!(cfl > 0.0)) error->all(FLERR, "fix pfsph/integrate: cfl must be > 0, got {}", val);
      cfl_set = 1;
    } else if (key == "kappa4") {
      if (val == "default") {
        kappa4_set = 0;
        iarg += 2;
        continue;
      }
      kappa4 = utils::numeric(FLERR, val, false, lmp);
      if (!(kappa4 >= 0.0)) error->all(FLERR, "fix pfsph/integrate: kappa4 must be >= 0, got {}", val);
      kappa4_set = 1;
    } else if (key == "kappa2") {
      if (val == "default") {
        kappa2_set = 0;
        iarg += 2;
        continue;
      }
      kappa2 = utils::numeric(FLERR, val, false, lmp);
      if (!(kappa2 >= 0.0)) error->all(FLERR, "fix pfsph/integrate: kappa2 must be >= 0, got {}", val);
      kappa2_set = 1;
    } else if (key == "sensor") {
      if (val == "default") {
        sensor = kSensorDefault;
        iarg += 2;
        continue;
      }
      sensor = utils::numeric(FLERR, val, false, lmp);
      if (!(sensor > 0.0 && sensor <= 1.0))
        error->all(FLERR, "fix pfsph/integrate: sensor must be in (0, 1], got {}", val);
    } else if (key == "angmom") {
      if (val == "yes") angmom_user = 1;
      else if (val == "no") angmom_user = 0;
      else error->all(FLERR, "fix pfsph/integrate: angmom must be yes or no, got {}", val);
    } else if (key == "body") {
      if (iarg + 4 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/integrate body", error);
      for (int a = 0; a < 3; a++) body[a] = utils::numeric(FLERR, arg[iarg + 1 + a], false, lmp);
      iarg += 4;
      continue;
    } else {
      error->all(FLERR, "fix pfsph/integrate: unknown keyword {}", key);
    }
    iarg += 2;
  }
  if (cfl_set && cfl > max_cfl(scheme))
    error->all(FLERR, "fix pfsph/integrate: cfl {} is above the stability limit {} of scheme {}", cfl,
               max_cfl(scheme), scheme == RK2 ? "rk2" : scheme == RK3 ? "rk3" : "verlet");
}

FixPfsphIntegrate::~FixPfsphIntegrate()
{
  memory->destroy(vstage);
  memory->destroy(lever);
}

int FixPfsphIntegrate::setmask()
{
  return INITIAL_INTEGRATE | FINAL_INTEGRATE;
}

/* ----------------------------------------------------------------------
   stability limits of dt c_p / h (measured on the rod and the cube, benchmarks/)
------------------------------------------------------------------------- */

double FixPfsphIntegrate::max_cfl(int s)
{
  if (s == RK2) return 0.6;
  if (s == RK3) return 1.0;
  return 1.0;
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::init()
{
  if (strcmp(update->integrate_style, "verlet") != 0)
    error->all(FLERR, "fix pfsph/integrate works inside run_style verlet, not {}", update->integrate_style);
  pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair) error->all(FLERR, "fix pfsph/integrate needs pair_style pfsph");
  state = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
  if (!state) error->all(FLERR, "fix pfsph/integrate: fix PFSPH_STATE is missing");
  int count = 0;
  for (auto f : modify->get_fix_list())
    if (f->time_integrate) {
      count++;
      if (f != this)
        error->all(FLERR, "fix pfsph/integrate: fix {} ({}) also integrates the particles; "
                   "use exactly one time integrator", f->id, f->style);
    }
  (void) count;
  bcs.clear();
  for (auto f : modify->get_fix_by_style("^pfsph/velocity")) bcs.push_back(dynamic_cast<FixPfsphVelocity *>(f));
  dim = pair->dim;

  const bool pF = (pair->formulation == PairPfsph::PF);
  if (!kappa4_set) kappa4 = pF ? kKappa4Default : 0.0;
  if (!kappa2_set) kappa2 = pF ? kKappa2Default : 0.0;
  pair->set_dissipation(kappa2, kappa4, sensor);
  if (scheme == RK2 && kappa4 == 0.0 && kappa2 == 0.0 && comm->me == 0)
    error->warning(FLERR, "fix pfsph/integrate: scheme rk2 without dissipation (kappa4 0, kappa2 0) "
                   "is weakly unstable (formulation.md C1); use scheme verlet or rk3, or kappa4 > 0");

  // angular-momentum projection: needed by pF (JST and the evolved F break the torque balance,
  // formulation.md §C3); mirror planes exert reactions on the body, so there it is not defined
  const bool mirrors = !modify->get_fix_by_style("^pfsph/symmetry").empty();
  if (angmom_user == 1 && mirrors)
    error->all(FLERR, "fix pfsph/integrate: angmom yes cannot be used with fix pfsph/symmetry planes "
               "(their reactions change the body's momentum)");
  // the linear model is not frame-invariant: its stress exerts a net torque of its own, which
  // the projection would fight (and do work against), so it is off by default there
  bool objective = true;
  for (int t = 1; t <= atom->ntypes; t++)
    if (pair->material(t).model() == pfsph::Material::LINEAR) objective = false;
  angmom = (angmom_user >= 0) ? angmom_user : (pF && !mirrors && objective);
  for (int a = 0; a < 3; a++) pair->body[a] = body[a];
  pair->energy_in_compute = (scheme == VERLET);

  // time step: from cfl, unless the user set 'timestep' and no cfl keyword
  dt_stable = cfl * pair->h / pair->cmax;
  if (dt_mode_cfl < 0) dt_mode_cfl = (cfl_set || update->dt_default) ? 1 : 0;
  if (dt_mode_cfl) {
    if (update->dt != dt_stable) {
      update->update_time();
      update->dt = dt_stable;
      update->dt_default = 0;
      if (force->pair) force->pair->reset_dt();
      for (auto f : modify->get_fix_list()) f->reset_dt();
    }
  } else {
    const double alpha = update->dt * pair->cmax / pair->h;
    if (alpha > max_cfl(scheme) && comm->me == 0)
      error->warning(FLERR, "fix pfsph/integrate: timestep {} gives dt c_p / h = {:.3g}, above the "
                     "stability limit {} of this scheme; the largest stable timestep is about {:.4g}",
                     update->dt, alpha, max_cfl(scheme), max_cfl(scheme) * pair->h / pair->cmax);
  }
  if (comm->me == 0)
    utils::logmesg(lmp, "pfsph/integrate: scheme {}, dt = {:.6g} (dt c_p/h = {:.3g}, dt c_p/dx = {:.3g}), "
                   "kappa4 = {:.6g}, kappa2 = {:.6g} (sensor {:.3g}), angmom {}, c_p = {:.6g}, h = {:.6g}\n",
                   scheme == RK2 ? "rk2" : scheme == RK3 ? "rk3" : "verlet", update->dt,
                   update->dt * pair->cmax / pair->h, update->dt * pair->cmax / pair->dx, kappa4,
                   kappa2, sensor, angmom ? "yes" : "no", pair->cmax, pair->h);
}

void FixPfsphIntegrate::reset_dt()
{
  if (dt_mode_cfl == 1 && update->dt != dt_stable && comm->me == 0)
    error->warning(FLERR, "fix pfsph/integrate: the timestep was changed to {} by another command", update->dt);
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::apply_bc()
{
  for (auto bc : bcs) bc->apply(atom->v, dim);
}

void FixPfsphIntegrate::evaluate_end_of_step()
{
  pair->evaluate(update->eflag_global == update->ntimestep);
}

/* ----------------------------------------------------------------------
   prescribed velocities at t, then R(U) for the first step
------------------------------------------------------------------------- */

void FixPfsphIntegrate::setup(int /*vflag*/)
{
  // D4 is explicit: warn when its (Gershgorin) rate bound exceeds what was found stable (the
  // default kappa4 gives 5.7 on the 3D columns at hratio 1.3; hratio 1.2 gives 8.0 and fails,
  // kappa4 1/16 there, bound 4.0, runs)
  if (kappa4 > 0.0) {
    double z4 = update->dt * kappa4 * pair->cmax * std::pow(pair->hmin, 3) * pair->laplacian_bound();
    if (!kappa4_set && z4 > kD4WarnBound) {
      // the default is lowered to the safe bound (e.g. hratio 1.2); a kappa4 the user gave is kept
      const double k4 = kappa4 * kD4SafeBound / z4;
      if (comm->me == 0)
        utils::logmesg(lmp, "pfsph/integrate: default kappa4 lowered from {:.4g} to {:.4g} (D4 rate "
                       "bound dt |D4| {:.3g} -> {:.3g})\n", kappa4, k4, z4, kD4SafeBound);
      kappa4 = k4;
      z4 = kD4SafeBound;
      pair->set_dissipation(kappa2, kappa4, sensor);
    }
    if (comm->me == 0) {
      utils::logmesg(lmp, "pfsph/integrate: D4 rate bound dt |D4| = {:.4g}\n", z4);
      if (z4 > kD4WarnBound)
        error->warning(FLERR, "fix pfsph/integrate: kappa4 {:.4g} gives a D4 rate bound dt |D4| = {:.3g} "
                       "above {} (unstable in tests at this size); use kappa4 {:.3g} or less, a larger "
                       "hratio, or a smaller cfl", kappa4, z4, kD4WarnBound, kappa4 * kD4SafeBound / z4);
    }
  }
  for (auto bc : bcs) bc->prepare();
  apply_bc();
  pair->evaluate(true);
  project(false);
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::initial_integrate(int /*vflag*/)
{
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **F = state->F;
  double **dF = state->dF;
  double **vn = state->vn;
  double **Fn = state->Fn;
  const double dt = update->dt;
  const bool pF = (pair->formulation == PairPfsph::PF);
  const int nth = pair->nthreads;
  for (auto bc : bcs) bc->prepare();

  if (scheme == VERLET) {
    PFSPH_STAGE_LOOP
    for (int i = 0; i < nlocal; i++) {
      const double dtm = 0.5 * dt / (state->vol[i] * pair->rho0(atom->type[i]));
      for (int a = 0; a < dim; a++) v[i][a] += dtm * f[i][a];
    }
    apply_bc();
    PFSPH_STAGE_LOOP
    for (int i = 0; i < nlocal; i++)
      for (int a = 0; a < dim; a++) x[i][a] += dt * v[i][a];
    if (pF) {
      pair->defgrad_rate();
      PFSPH_STAGE_LOOP
      for (int i = 0; i < nlocal; i++)
        for (int a = 0; a < 9; a++) F[i][a] += dt * dF[i][a];
    }
    return;
  }

  // rk2 and rk3 share the first stage U1 = U^n + dt R(U^n)
  PFSPH_STAGE_LOOP
  for (int i = 0; i < nlocal; i++) {
    const double dtm = dt / (state->vol[i] * pair->rho0(atom->type[i]));
    for (int a = 0; a < dim; a++) {
      vn[i][a] = v[i][a];
      x[i][a] += dt * v[i][a];
      v[i][a] += dtm * f[i][a];
    }
    if (pF)
      for (int a = 0; a < 9; a++) {
        Fn[i][a] = F[i][a];
        F[i][a] += dt * dF[i][a];
      }
  }
  apply_bc();
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::final_integrate()
{
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **F = state->F;
  double **dF = state->dF;
  double **vn = state->vn;
  double **Fn = state->Fn;
  const double dt = update->dt;
  const bool pF = (pair->formulation == PairPfsph::PF);
  const int nth = pair->nthreads;

  if (scheme == VERLET) {
    project(false);
    PFSPH_STAGE_LOOP
    for (int i = 0; i < nlocal; i++) {
      const double dtm = 0.5 * dt / (state->vol[i] * pair->rho0(atom->type[i]));
      for (int a = 0; a < dim; a++) v[i][a] += dtm * f[i][a];
    }
    apply_bc();
    return;
  }

  if (scheme == RK2) {
    // the stage-2 residual takes the end-of-step lever arm x^{n+1} = x* + dt/2 (v* - v^n)
    project(true);
    // U^{n+1} = (U^n + U* + dt R(U*)) / 2;  x^{n+1} = x* + dt/2 (v* - v^n)
    PFSPH_STAGE_LOOP
    for (int i = 0; i < nlocal; i++) {
      const double dtm = dt / (state->vol[i] * pair->rho0(atom->type[i]));
      for (int a = 0; a < dim; a++) {
        const double vs = v[i][a];
        x[i][a] += 0.5 * dt * (vs - vn[i][a]);
        v[i][a] = 0.5 * (vn[i][a] + vs + dtm * f[i][a]);
      }
      if (pF)
        for (int a = 0; a < 9; a++) F[i][a] = 0.5 * (Fn[i][a] + F[i][a] + dt * dF[i][a]);
    }
    apply_bc();
    evaluate_end_of_step();
    project(false);
    return;
  }

  project(false);

  // rk3: U2 = 3/4 U^n + 1/4 (U1 + dt R(U1))
  if (atom->nmax > nmax_stage) {
    nmax_stage = atom->nmax;
    memory->destroy(vstage);
    memory->create(vstage, nmax_stage, 3, "pfsph:vstage");
  }
  PFSPH_STAGE_LOOP
  for (int i = 0; i < nlocal; i++) {
    const double dtm = dt / (state->vol[i] * pair->rho0(atom->type[i]));
    for (int a = 0; a < dim; a++) {
      const double v1 = v[i][a];
      vstage[i][a] = v1;
      x[i][a] += 0.25 * dt * (v1 - 3.0 * vn[i][a]);
      v[i][a] = 0.75 * vn[i][a] + 0.25 * (v1 + dtm * f[i][a]);
    }
    if (pF)
      for (int a = 0; a < 9; a++) F[i][a] = 0.75 * Fn[i][a] + 0.25 * (F[i][a] + dt * dF[i][a]);
  }
  apply_bc();
  pair->evaluate(false);
  project(false);
  // U^{n+1} = 1/3 U^n + 2/3 (U2 + dt R(U2));  x^{n+1} = x2 - dt (v^n + v1)/12 + 2/3 dt v2
  PFSPH_STAGE_LOOP
  for (int i = 0; i < nlocal; i++) {
    const double dtm = dt / (state->vol[i] * pair->rho0(atom->type[i]));
    for (int a = 0; a < dim; a++) {
      const double v2 = v[i][a];
      x[i][a] += dt * (2.0 * v2 / 3.0 - (vn[i][a] + vstage[i][a]) / 12.0);
      v[i][a] = vn[i][a] / 3.0 + 2.0 / 3.0 * (v2 + dtm * f[i][a]);
    }
    if (pF)
      for (int a = 0; a < 9; a++) F[i][a] = Fn[i][a] / 3.0 + 2.0 / 3.0 * (F[i][a] + dt * dF[i][a]);
  }
  apply_bc();
  evaluate_end_of_step();
  project(false);
}

/* ----------------------------------------------------------------------
   angular-momentum projection (formulation.md §4.5): f_a += V_a (lambda x xhat_a + beta), the
   V-weighted least change that gives the residual the external force and torque (body force
   only: internal forces and JST must exert none).  One MPI_Allreduce.
   With end_of_step the lever arm is x + dt/2 (v - v^n), otherwise the current x.
------------------------------------------------------------------------- */

void FixPfsphIntegrate::project(bool end_of_step)
{
  if (!angmom) return;
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **vn = state->vn;
  const double half_dt = 0.5 * update->dt;
  if (atom->nmax > nmax_lever) {
    nmax_lever = atom->nmax;
    memory->destroy(lever);
    memory->create(lever, nmax_lever, 3, "pfsph:lever");
  }
  // sums: [0] V, [1-3] V xhat, [4-9] V (|x|^2 I - x x) (upper triangle), [10-12] f - m b,
  // [13-15] xhat x (f - m b), order-independent so that the trajectory is bitwise the same on
  // any number of ranks
  constexpr int nt = kProjectionTerms;
  constexpr int upper[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
  double all[nt];
  terms.resize((size_t) nt * std::max(nlocal, 1));
  const int nth = pair->nthreads;
  #pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
  for (int i = 0; i < nlocal; i++) {
    const double V = state->vol[i];
    const double m = V * pair->rho0(atom->type[i]);
    Eigen::Vector3d xh(0.0, 0.0, 0.0), fi(0.0, 0.0, 0.0);
    for (int a = 0; a < dim; a++) {
      xh[a] = x[i][a] + (end_of_step ? half_dt * (v[i][a] - vn[i][a]) : 0.0);
      fi[a] = f[i][a] - m * body[a];
      lever[i][a] = xh[a];
    }
    const Eigen::Matrix3d K = V * (xh.squaredNorm() * Eigen::Matrix3d::Identity() - xh * xh.transpose());
    const Eigen::Vector3d t = xh.cross(fi);
    double *term = &terms[(size_t) nt * i];
    term[0] = V;
    for (int a = 0; a < 3; a++) {
      term[1 + a] = V * xh[a];
      term[10 + a] = fi[a];
      term[13 + a] = t[a];
      for (int b = a; b < 3; b++) term[4 + upper[a][b]] = K(a, b);
    }
  }
  projection_sums.add_all(terms.data(), nlocal, nth);
  projection_sums.reduce(world, all);
  const double M = all[0];
  const Eigen::Vector3d c(all[1], all[2], all[3]);
  const Eigen::Vector3d dF = -Eigen::Vector3d(all[10], all[11], all[12]);
  const Eigen::Vector3d dT = -Eigen::Vector3d(all[13], all[14], all[15]);
  Eigen::Vector3d lam = Eigen::Vector3d::Zero(), beta;
  if (dim > 1) {
    Eigen::Matrix3d K;
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) K(a, b) = all[4 + upper[a][b]];
    Eigen::Matrix3d cx;
    cx << 0, -c[2], c[1], c[2], 0, -c[0], -c[1], c[0], 0;
    // the inertia about the centroid; in 2D only its z block couples to the in-plane residual
    Eigen::Matrix3d A = K + cx * cx / M;
    const Eigen::Vector3d rhs = dT - cx * dF / M;
    if (dim == 2) {
      lam[2] = rhs[2] / A(2, 2);
    } else {
      lam = A.ldlt().solve(rhs);
    }
    beta = (dF + cx * lam) / M;
  } else {
    beta = dF / M;
  }
  #pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
  for (int i = 0; i < nlocal; i++) {
    const double V = state->vol[i];
    const Eigen::Vector3d xh(lever[i][0], lever[i][1], lever[i][2]);
    const Eigen::Vector3d corr = lam.cross(xh) + beta;
    for (int a = 0; a < dim; a++) f[i][a] += V * corr[a];
  }
}

/* ---------------------------------------------------------------------- */

double FixPfsphIntegrate::compute_scalar()
{
  return update->dt;
}

double FixPfsphIntegrate::compute_vector(int n)
{
  if (n == 0) return update->dt;
  if (n == 1) return update->dt * pair->cmax / pair->h;
  if (n == 2) return kappa4;
  return kappa2;
}
