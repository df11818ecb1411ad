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

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;
namespace scheme = pfsph::scheme;

namespace {
// D4 rate bounds (Gershgorin, dt |D4|): above kD4WarnBound a warning, kD4SafeBound suggested
constexpr double kD4WarnBound = 6.0;
constexpr double kD4SafeBound = 4.0;
}    // namespace

/* ---------------------------------------------------------------------- */

FixPfsphIntegrate::FixPfsphIntegrate(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (igroup != 0)
    error->all(FLERR,
               "fix pfsph/integrate: integrates the whole body; use group all, not {} "
               "(hold particles with fix pfsph/velocity)",
               arg[1]);
  time_integrate = 1;
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 4;
  extscalar = 0;
  extvector = 0;
  Settings &s = settings_;
  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/integrate " + key, error);
    const std::string val = arg[iarg + 1];
    if (key == "scheme") {
      if (val == "rk2") s.scheme = scheme::RK2;
      else if (val == "rk3") s.scheme = scheme::RK3;
      else if (val == "verlet") s.scheme = scheme::VERLET;
      else error->all(FLERR, "fix pfsph/integrate: scheme must be rk2, rk3 or verlet, got {}", val);
    } else if (key == "cfl") {
      s.cfl = utils::numeric(FLERR, val, false, lmp);
      if (!(s.cfl > 0.0)) error->all(FLERR, "fix pfsph/integrate: cfl must be > 0, got {}", val);
      s.cfl_set = true;
    } else if (key == "kappa4") {
      if (val == "default") s.kappa4_set = false;
      else parse_coefficient(key, val, s.kappa4, s.kappa4_set);
    } else if (key == "kappa2") {
      if (val == "default") s.kappa2_set = false;
      else parse_coefficient(key, val, s.kappa2, s.kappa2_set);
    } else if (key == "sensor") {
      if (val == "default") {
        s.sensor = pfsph::jst::kSensorDefault;
      } else {
        s.sensor = utils::numeric(FLERR, val, false, lmp);
        if (!(s.sensor > 0.0 && s.sensor <= 1.0))
          error->all(FLERR, "fix pfsph/integrate: sensor must be in (0, 1], got {}", val);
      }
    } else if (key == "angmom") {
      if (val == "yes") s.angmom = 1;
      else if (val == "no") s.angmom = 0;
      else error->all(FLERR, "fix pfsph/integrate: angmom must be yes or no, got {}", val);
    } else if (key == "body") {
      if (iarg + 4 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/integrate body", error);
      for (int a = 0; a < 3; a++) s.body[a] = utils::numeric(FLERR, arg[iarg + 1 + a], false, lmp);
      iarg += 4;
      continue;
    } else {
      error->all(FLERR, "fix pfsph/integrate: unknown keyword {}", key);
    }
    iarg += 2;
  }
  if (s.cfl_set && s.cfl > scheme::kMaxCfl[s.scheme])
    error->all(FLERR, "fix pfsph/integrate: cfl {} is above the stability limit {} of scheme {}", s.cfl,
               scheme::kMaxCfl[s.scheme], scheme::kNames[s.scheme]);
}

// a dissipation coefficient: a number >= 0
void FixPfsphIntegrate::parse_coefficient(const std::string &key, const std::string &val, double &value, bool &set)
{
  value = utils::numeric(FLERR, val, false, lmp);
  if (!(value >= 0.0)) error->all(FLERR, "fix pfsph/integrate: {} must be >= 0, got {}", key, val);
  set = true;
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

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::init()
{
  if (strcmp(update->integrate_style, "verlet") != 0)
    error->all(FLERR, "fix pfsph/integrate works inside run_style verlet, not {}", update->integrate_style);
  pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair) error->all(FLERR, "fix pfsph/integrate needs pair_style pfsph");
  state = pair->state();
  if (!state) error->all(FLERR, "fix pfsph/integrate: fix PFSPH_STATE is missing");
  for (auto f : modify->get_fix_list())
    if (f->time_integrate && f != this)
      error->all(FLERR,
                 "fix pfsph/integrate: fix {} ({}) also integrates the particles; "
                 "use exactly one time integrator",
                 f->id, f->style);
  bcs.clear();
  for (auto f : modify->get_fix_by_style("^pfsph/velocity")) bcs.push_back(dynamic_cast<FixPfsphVelocity *>(f));
  dim_ = pair->dim();
  const Settings &s = settings_;

  const bool pF = (pair->formulation() == PairPfsph::PF);
  kappa4_ = s.kappa4_set ? s.kappa4 : (pF ? pfsph::jst::kKappa4Default : 0.0);
  kappa2_ = s.kappa2_set ? s.kappa2 : (pF ? pfsph::jst::kKappa2Default : 0.0);
  pair->set_dissipation(kappa2_, kappa4_, s.sensor);
  if (s.scheme == scheme::RK2 && kappa4_ == 0.0 && kappa2_ == 0.0 && comm->me == 0)
    error->warning(FLERR, "fix pfsph/integrate: scheme rk2 without dissipation (kappa4 0, kappa2 0) "
                          "is weakly unstable (docs/theory.md (54)-(55)); use scheme verlet or rk3, or kappa4 > 0");

  // angular-momentum projection: needed by pF (JST and the evolved F break the torque balance,
  // docs/theory.md (44)-(47)); mirror planes exert reactions on the body, so there it is not defined
  const bool mirrors = !modify->get_fix_by_style("^pfsph/symmetry").empty();
  if (s.angmom == 1 && mirrors)
    error->all(FLERR, "fix pfsph/integrate: angmom yes cannot be used with fix pfsph/symmetry planes "
                      "(their reactions change the body's momentum)");
  // the linear model is not frame-invariant: its stress exerts a net torque of its own, which
  // the projection would fight (and do work against), so it is off by default there
  bool objective = true;
  for (int t = 1; t <= atom->ntypes; t++)
    if (pair->material(t).model() == pfsph::Material::LINEAR) objective = false;
  angmom_ = (s.angmom >= 0) ? s.angmom : (pF && !mirrors && objective);
  pair->set_body_force(s.body);
  pair->set_energy_in_compute(s.scheme == scheme::VERLET);
  set_timestep();
  if (comm->me == 0)
    utils::logmesg(lmp,
                   "pfsph/integrate: scheme {}, dt = {:.6g} (dt c_p/h = {:.3g}, dt c_p/dx = {:.3g}), "
                   "kappa4 = {:.6g}, kappa2 = {:.6g} (sensor {:.3g}), angmom {}, c_p = {:.6g}, h = {:.6g}\n",
                   scheme::kNames[s.scheme], update->dt, update->dt * pair->cmax() / pair->h(),
                   update->dt * pair->cmax() / pair->dx(), kappa4_, kappa2_, s.sensor, angmom_ ? "yes" : "no",
                   pair->cmax(), pair->h());
}

/* ----------------------------------------------------------------------
   the time step: from cfl (docs/theory.md (53)), unless the user set 'timestep' and no cfl
   keyword; then a timestep above the scheme's limit gives a warning
------------------------------------------------------------------------- */

void FixPfsphIntegrate::set_timestep()
{
  const Settings &s = settings_;
  const double maxcfl = scheme::kMaxCfl[s.scheme];
  dt_stable = s.cfl * pair->h() / pair->cmax();
  if (dt_mode_cfl < 0) dt_mode_cfl = (s.cfl_set || update->dt_default) ? 1 : 0;
  if (dt_mode_cfl) {
    if (update->dt != dt_stable) {
      update->update_time();
      update->dt = dt_stable;
      update->dt_default = 0;
      if (force->pair) force->pair->reset_dt();
      for (auto f : modify->get_fix_list()) f->reset_dt();
    }
  } else {
    const double alpha = update->dt * pair->cmax() / pair->h();
    if (alpha > maxcfl && comm->me == 0)
      error->warning(FLERR,
                     "fix pfsph/integrate: timestep {} gives dt c_p / h = {:.3g}, above the "
                     "stability limit {} of this scheme; the largest stable timestep is about {:.4g}",
                     update->dt, alpha, maxcfl, maxcfl * pair->h() / pair->cmax());
  }
}

void FixPfsphIntegrate::reset_dt()
{
  if (dt_mode_cfl == 1 && update->dt != dt_stable && comm->me == 0)
    error->warning(FLERR, "fix pfsph/integrate: the timestep was changed to {} by another command", update->dt);
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::apply_bc()
{
  for (auto bc : bcs) bc->apply(atom->v, dim_);
}

void FixPfsphIntegrate::evaluate_end_of_step()
{
  pair->evaluate(update->eflag_global == update->ntimestep);
}

pfsph::scheme::Arrays FixPfsphIntegrate::arrays()
{
  scheme::Arrays a;
  a.n = atom->nlocal;
  a.dim = dim_;
  a.nth = pair->nthreads();
  a.pF = (pair->formulation() == PairPfsph::PF);
  a.x = atom->x;
  a.v = atom->v;
  a.f = atom->f;
  a.F = state->defgrad();
  a.dF = state->defgrad_rate();
  a.vn = state->v_backup();
  a.Fn = state->F_backup();
  a.v1 = vstage;
  a.vol = state->volume();
  a.type = atom->type;
  a.rho0 = pair->rho0_by_type().data();
  return a;
}

/* ----------------------------------------------------------------------
   D4 is explicit: warn when its (Gershgorin) rate bound exceeds what was found stable (the
   default kappa4 gives 5.7 on the 3D columns at hratio 1.3; hratio 1.2 gives 8.0 and fails,
   kappa4 1/16 there, bound 4.0, runs); the default kappa4 is lowered to the safe bound, a
   kappa4 the user gave is kept
------------------------------------------------------------------------- */

void FixPfsphIntegrate::check_d4_bound()
{
  if (!(kappa4_ > 0.0)) return;
  double z4 = update->dt * kappa4_ * pair->cmax() * std::pow(pair->hmin(), 3) * pair->laplacian_bound();
  if (!settings_.kappa4_set && z4 > kD4WarnBound) {
    const double k4 = kappa4_ * kD4SafeBound / z4;
    if (comm->me == 0)
      utils::logmesg(lmp,
                     "pfsph/integrate: default kappa4 lowered from {:.4g} to {:.4g} (D4 rate "
                     "bound dt |D4| {:.3g} -> {:.3g})\n",
                     kappa4_, k4, z4, kD4SafeBound);
    kappa4_ = k4;
    z4 = kD4SafeBound;
    pair->set_dissipation(kappa2_, kappa4_, settings_.sensor);
  }
  if (comm->me == 0) {
    utils::logmesg(lmp, "pfsph/integrate: D4 rate bound dt |D4| = {:.4g}\n", z4);
    if (z4 > kD4WarnBound)
      error->warning(FLERR,
                     "fix pfsph/integrate: kappa4 {:.4g} gives a D4 rate bound dt |D4| = {:.3g} "
                     "above {} (unstable in tests at this size); use kappa4 {:.3g} or less, a larger "
                     "hratio, or a smaller cfl",
                     kappa4_, z4, kD4WarnBound, kappa4_ * kD4SafeBound / z4);
  }
}

/* ----------------------------------------------------------------------
   prescribed velocities at t, then R(U) for the first step
------------------------------------------------------------------------- */

void FixPfsphIntegrate::setup(int /*vflag*/)
{
  check_d4_bound();
  for (auto bc : bcs) bc->prepare();
  apply_bc();
  pair->evaluate(true);
  project(false);
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::initial_integrate(int /*vflag*/)
{
  const double dt = update->dt;
  for (auto bc : bcs) bc->prepare();
  const scheme::Arrays a = arrays();
  if (settings_.scheme == scheme::VERLET) {
    scheme::kick(a, dt);
    apply_bc();
    scheme::drift(a, dt);
    if (a.pF) {
      pair->defgrad_rate();
      scheme::drift_F(a, dt);
    }
    return;
  }
  // rk2 and rk3 share the first stage U1 = U^n + dt R(U^n)
  scheme::first_stage(a, dt);
  apply_bc();
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::final_integrate()
{
  const double dt = update->dt;
  if (settings_.scheme == scheme::VERLET) {
    project(false);
    scheme::kick(arrays(), dt);
    apply_bc();
    return;
  }
  if (settings_.scheme == scheme::RK2) {
    // the stage-2 residual takes the end-of-step lever arm x^{n+1} = x1 + dt/2 (v1 - v^n)
    project(true);
    scheme::rk2_final(arrays(), dt);
    apply_bc();
    evaluate_end_of_step();
    project(false);
    return;
  }
  project(false);
  if (atom->nmax > nmax_stage) {
    nmax_stage = atom->nmax;
    memory->destroy(vstage);
    memory->create(vstage, nmax_stage, 3, "pfsph:vstage");
  }
  scheme::rk3_second(arrays(), dt);
  apply_bc();
  pair->evaluate(false);
  project(false);
  scheme::rk3_final(arrays(), dt);
  apply_bc();
  evaluate_end_of_step();
  project(false);
}

/* ----------------------------------------------------------------------
   angular-momentum projection (docs/theory.md (44)-(47)): f_a += V_a (lambda x xhat_a +
   beta), with sums that do not depend on the order of the particles (exact, so that the
   trajectory is bitwise the same on any number of ranks and threads) and one MPI_Allreduce.
   With end_of_step the lever arm is x + dt/2 (v - v^n), otherwise the current x.
------------------------------------------------------------------------- */

void FixPfsphIntegrate::project(bool end_of_step)
{
  if (!angmom_) return;
  namespace pr = pfsph::projection;
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **vn = state->v_backup();
  const double *vol = state->volume();
  const double half_dt = 0.5 * update->dt;
  const double *body = settings_.body;
  if (atom->nmax > nmax_lever) {
    nmax_lever = atom->nmax;
    memory->destroy(lever);
    memory->create(lever, nmax_lever, 3, "pfsph:lever");
  }
  terms.resize((size_t) pr::kTerms * std::max(nlocal, 1));
  const int nth = pair->nthreads();
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
  for (int i = 0; i < nlocal; i++) {
    const double m = vol[i] * pair->rho0(atom->type[i]);
    pr::particle_terms(dim_, vol[i], m, x[i], v[i], vn[i], f[i], body, end_of_step, half_dt, lever[i],
                       &terms[(size_t) pr::kTerms * i]);
  }
  projection_sums.add_all(terms.data(), nlocal, nth);
  const int64_t *limbs = projection_sums.limbs();
  limb_sums.resize(projection_sums.size());
  MPI_Allreduce(limbs, limb_sums.data(), (int) limb_sums.size(), MPI_INT64_T, MPI_SUM, world);
  double all[pr::kTerms];
  projection_sums.finish(limb_sums.data(), all);
  Eigen::Vector3d lam, beta;
  pr::solve(dim_, all, lam, beta);
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
  for (int i = 0; i < nlocal; i++) pr::correct(dim_, vol[i], lever[i], lam, beta, f[i]);
}

/* ---------------------------------------------------------------------- */

double FixPfsphIntegrate::compute_scalar()
{
  return update->dt;
}

double FixPfsphIntegrate::compute_vector(int n)
{
  if (n == 0) return update->dt;
  if (n == 1) return update->dt * pair->cmax() / pair->h();
  if (n == 2) return kappa4_;
  return kappa2_;
}
