/* pfsph -- fix pfsph/integrate, see fix_pfsph_integrate.h */
#include "fix_pfsph_integrate.h"

#include "fix_pfsph_state.h"
#include "fix_pfsph_velocity.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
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
// the power iterations' Rayleigh quotient approaches the fastest frequency from below
constexpr double kOmegaMargin = 1.03;
// the limit of the stability model times this is the largest cfl allowed (the model was
// calibrated on the 3D bending column; on the 1D rod it is 5 % optimistic)
constexpr double kStabilitySafety = 0.95;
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
  force_reneighbor = 1;    // (at a run's first step after a command that moved particles: start_step)
  restart_global = 1;
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 7;
  extscalar = 0;
  extvector = 0;
  restart_peratom = 1;
  comm_forward = 1;    // (find_bodies' labels)
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  FixPfsphIntegrate::grow_arrays(atom->nmax);
  Settings &s = settings_;
  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/integrate " + key, error);
    const std::string val = arg[iarg + 1];
    if (key == "scheme") {
      if (val == "default") s.scheme = -1;
      else if (val == "rk2") s.scheme = scheme::RK2;
      else if (val == "rk3") s.scheme = scheme::RK3;
      else if (val == "verlet") s.scheme = scheme::VERLET;
      else error->all(FLERR, "fix pfsph/integrate: scheme must be rk2, rk3, verlet or default, got {}", val);
    } else if (key == "cfl") {
      if (val == "default") {
        s.cfl_set = false;
      } else {
        s.cfl = parse_number(key, val, "a number > 0");
        if (!(s.cfl > 0.0)) error->all(FLERR, "fix pfsph/integrate: cfl must be > 0, got {}", val);
        s.cfl_set = true;
      }
    } else if (key == "kappa4") {
      if (val == "default") s.kappa4_set = false;
      else parse_coefficient(key, val, s.kappa4, s.kappa4_set);
    } else if (key == "kappa2") {
      if (val == "default") s.kappa2_set = false;
      else parse_coefficient(key, val, s.kappa2, s.kappa2_set);
    } else if (key == "kappaj") {
      bool set = false;
      if (val == "default") s.kappaj = 0.0;
      else parse_coefficient(key, val, s.kappaj, set);
    } else if (key == "sensor") {
      s.sensor = val == "default" ? 0.0 : parse_number(key, val, "a number in (0, 1]");
      if (val != "default" && !(s.sensor > 0.0 && s.sensor <= 1.0))
        error->all(FLERR, "fix pfsph/integrate: sensor must be in (0, 1], got {}", val);
    } else if (key == "sensor_form") {
      if (val == "default") s.sensor_form = -1;
      else if (val == "peak") s.sensor_form = pfsph::jst::PEAK;
      else if (val == "difference") s.sensor_form = pfsph::jst::DIFFERENCE;
      else error->all(FLERR, "fix pfsph/integrate: sensor_form must be peak, difference or default, got {}", val);
    } else if (key == "angmom") {
      if (val == "yes") s.angmom = 1;
      else if (val == "no") s.angmom = 0;
      else error->all(FLERR, "fix pfsph/integrate: angmom must be yes or no, got {}", val);
    } else if (key == "dstrain") {
      if (val == "default") {
        s.dstrain_set = false;
      } else if (val == "none") {
        s.dstrain = 0.0;
        s.dstrain_set = true;
      } else {
        s.dstrain = parse_number(key, val, "in (0, 1), none or default");
        if (!(s.dstrain > 0.0 && s.dstrain < 1.0))
          error->all(FLERR, "fix pfsph/integrate: dstrain must be in (0, 1), none or default, got {}", val);
        s.dstrain_set = true;
      }
    } else if (key == "body") {
      if (iarg + 4 > narg) utils::missing_cmd_args(FLERR, "fix pfsph/integrate body", error);
      for (int a = 0; a < 3; a++) s.body[a] = parse_number(key, arg[iarg + 1 + a], "three numbers gx gy gz");
      iarg += 4;
      continue;
    } else {
      error->all(FLERR,
                 "fix pfsph/integrate: unknown keyword {} (keywords: scheme, cfl, kappa4, kappa2, kappaj, "
                 "sensor_form, sensor, angmom, dstrain, body)",
                 key);
    }
    iarg += 2;
  }
  if (s.cfl_set && s.cfl > 4.0)
    error->all(FLERR, "fix pfsph/integrate: cfl {} is above 4, beyond every scheme's stability", s.cfl);
}

// a keyword's number ('what' it takes goes into the error); a dissipation coefficient is >= 0
double FixPfsphIntegrate::parse_number(const std::string &key, const std::string &val, const char *what)
{
  if (!utils::is_double(val)) error->all(FLERR, "fix pfsph/integrate: {} must be {}, got {}", key, what, val);
  return utils::numeric(FLERR, val, false, lmp);
}
void FixPfsphIntegrate::parse_coefficient(const std::string &key, const std::string &val, double &value, bool &set)
{
  value = parse_number(key, val, "a number >= 0");
  if (!(value >= 0.0)) error->all(FLERR, "fix pfsph/integrate: {} must be >= 0, got {}", key, val);
  set = true;
}

FixPfsphIntegrate::~FixPfsphIntegrate()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(vstage);
  memory->destroy(rate_);
  memory->destroy(lever);
  memory->destroy(fkeep);
  memory->destroy(body_);
}

int FixPfsphIntegrate::setmask()
{
  return INITIAL_INTEGRATE | PRE_REVERSE | FINAL_INTEGRATE | END_OF_STEP | POST_RUN;
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::init()
{
  have_volume_sum_ = false;    // taken again at the run's first projection
  if (strcmp(update->integrate_style, "verlet") != 0)
    error->all(FLERR, "fix pfsph/integrate works inside run_style verlet, not {}", update->integrate_style);
  pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair) error->all(FLERR, "fix pfsph/integrate needs pair_style pfsph");
  state = pair->state();
  if (!state) error->all(FLERR, "fix pfsph/integrate: fix PFSPH_STATE is missing");
  for (auto f : modify->get_fix_list())
    if (f->time_integrate && f != this)
      error->all(FLERR,
                 "fix pfsph/integrate: fix {} ({}) also integrates the particles; use exactly one time "
                 "integrator (to prescribe the motion of particles use fix pfsph/velocity, which takes "
                 "constants and variables)",
                 f->id, f->style);
  // the time step is this fix's: a fix that resets it would go behind the bookkeeping and kept force
  for (auto f : modify->get_fix_by_style("^dt/reset"))
    error->all(FLERR,
               "fix pfsph/integrate sets the time step itself; fix {} (dt/reset) cannot be used with it: to "
               "shorten the step where the body deforms fast use the dstrain keyword (docs/fix_pfsph_integrate.md)",
               f->id);
  bcs.clear();
  for (auto f : modify->get_fix_by_style("^pfsph/velocity")) bcs.push_back(dynamic_cast<FixPfsphVelocity *>(f));
  dim_ = pair->dim();
  const Settings &s = settings_;

  const bool pF = (pair->formulation() == PairPfsph::PF);
  scheme_ = s.scheme >= 0 ? s.scheme : pfsph::default_scheme(pF);
  const pfsph::Defaults d = pfsph::defaults(pF, scheme_);
  cfl_ = s.cfl_set ? s.cfl : d.cfl;
  jst_.kappa4 = s.kappa4_set ? s.kappa4 : d.kappa4;
  jst_.kappa2 = s.kappa2_set ? s.kappa2 : d.kappa2;
  jst_.form = s.sensor_form >= 0 ? s.sensor_form : d.sensor_form;
  // without a sensor value: the scheme's default threshold for its own form, else the form's
  jst_.sensor =
      s.sensor > 0.0 ? s.sensor : (jst_.form != d.sensor_form ? pfsph::jst::sensor_default(jst_.form) : d.sensor);
  jst_.d2_cap = pfsph::jst::kD2MaxStep;
  jst_.kappaj = s.kappaj;
  if (!pF && jst_.kappaj > 0.0)
    error->all(FLERR, "fix pfsph/integrate: kappaj needs formulation pF (the displacement baseline has no F of its "
                      "own to change); leave it out or give kappaj 0");
  pair->set_dissipation(jst_);
  // the deformation-rate limit needs the F rate, a state of formulation pF only
  if (!pF && s.dstrain_set && s.dstrain > 0.0)
    error->all(FLERR, "fix pfsph/integrate: dstrain needs formulation pF (the displacement baseline has no F rate); "
                      "leave it out or give dstrain none");
  dstrain_ = s.dstrain_set ? s.dstrain : d.dstrain;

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
  // LAMMPS's force fixes (addforce, gravity, walls, springs, setforce, viscous, ...): they act at
  // every evaluation of every stage, after the projection of the body's own residual
  force_fixes_.clear();
  for (auto f : modify->get_fix_list())
    if (f != this && (f->setmask() & FixConst::POST_FORCE)) force_fixes_.push_back(f);
  have_force_fixes_ = !force_fixes_.empty();
  // with every one's potential energy (walls, springs, gravity) and no periodic axis, their work must match it
  fix_energies_known_ = have_force_fixes_ && !(domain->xperiodic || domain->yperiodic || domain->zperiodic);
  for (auto f : force_fixes_) fix_energies_known_ = fix_energies_known_ && f->energy_global_flag && f->scalar_flag;
  // rk3 keeps the angular momentum exactly when nothing else changes it (docs/theory.md (49b))
  rk3_exact_ = scheme_ == scheme::RK3 && angmom_ && !have_force_fixes_ && bcs.empty() && s.body[0] == 0.0 &&
               s.body[1] == 0.0 && s.body[2] == 0.0;
  pair->set_body_force(s.body);
  pair->set_energy_in_compute(scheme_ == scheme::VERLET);
  set_timestep();
}

/* ----------------------------------------------------------------------
   the time step: from cfl (docs/theory.md (53)), unless the user set 'timestep' and no cfl
   keyword; its stability is checked at setup, when the body's spectrum is known
------------------------------------------------------------------------- */

void FixPfsphIntegrate::set_timestep()
{
  const Settings &s = settings_;
  dt_stable = cfl_ * pair->h() / pair->cmax();
  // update->dt is a step a fix pfsph/integrate set (this one in an earlier run, one defined before
  // it, or the run that wrote the restart file read; the state fix, which outlives the integrator,
  // keeps the record): the user's only if that fix had its base from the user, and a step the
  // deformation-rate limit shortened stays for the set-up's evaluation (the last one of that run)
  take_restored_step();
  const FixPfsphState::IntegratorStep prev = state->integrator_step();
  const bool ours = prev.dt > 0.0 && update->dt == prev.dt;
  if (dt_mode_cfl < 0) {
    dt_mode_cfl = (s.cfl_set || update->dt_default || (ours && !prev.user)) ? 1 : 0;
    if (s.cfl_set && !update->dt_default && !ours && update->dt != dt_stable && comm->me == 0)
      error->warning(FLERR, "fix pfsph/integrate: cfl {} overrides the timestep {} given before: dt = {:.6g}", s.cfl,
                     update->dt, dt_stable);
  }
  dt_base_ = dt_mode_cfl ? dt_stable : (ours ? prev.base : update->dt);
  const double dt = (ours && dstrain_ > 0.0 && update->dt < dt_base_) ? update->dt : dt_base_;
  if (update->dt != dt) change_timestep(dt, update->ntimestep);
  update->dt_default = 0;
  state->set_integrator_step({update->dt, dt_base_, dt_mode_cfl == 0});
}

// after read_restart: the writing run's last step (particles' restart records) becomes the state
// fix's record (its base a timestep given, as the file gives it)
void FixPfsphIntegrate::take_restored_step()
{
  // (once per instance, on every rank: a rank may own no particle of the file)
  if (!restored_checked_) {
    restored_checked_ = true;
    double all[2];
    MPI_Allreduce(restored_step_, all, 2, MPI_DOUBLE, MPI_MAX, world);
    if (state->integrator_step().dt == 0.0 && all[1] > 0.0) state->set_integrator_step({all[1], all[0], true});
  }
}

// a new step for LAMMPS from step 'from' on (update_time() for that step: the time so far is
// kept), and the styles are told
void FixPfsphIntegrate::change_timestep(double dt, bigint from)
{
  update->atime += (double) (from - update->atimestep) * update->dt;
  update->atimestep = from;
  update->dt = dt;
  state->set_integrator_step({dt, dt_base_, dt_mode_cfl == 0});
  if (force->pair) force->pair->reset_dt();
  for (auto f : modify->get_fix_list()) f->reset_dt();
}

void FixPfsphIntegrate::reset_dt()
{
  // a timestep command between runs, with the step the user's (no cfl): the new base step (a run
  // with 'pre no' has no set-up that would take it)
  const double set = state->integrator_step().dt;
  if (dt_mode_cfl == 0 && update->whichflag == 0 && update->dt != set) {
    dt_base_ = update->dt;
    state->set_integrator_step({dt_base_, dt_base_, true});
    dt_next_ = 0.0;
  }
  if (dt_mode_cfl == 1 && update->dt != dt_stable && update->dt != set && comm->me == 0)
    error->warning(FLERR,
                   "fix pfsph/integrate: the timestep was changed to {} by another command; it is not used: the next "
                   "run takes dt = {:.6g} from cfl again (to use your own, give it before the first run and "
                   "leave out the cfl keyword)",
                   update->dt, dt_stable);
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::apply_bc()
{
  for (auto bc : bcs) bc->apply(atom->v, dim_);
}

// the end-of-step evaluation computes the strain energy on the steps thermo prints it
bool FixPfsphIntegrate::end_of_step_energy() const
{
  return update->eflag_global == update->ntimestep;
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
   stability (docs/theory.md §8): with the body's fastest wave (omega_max) and strongest D4 damping
   (per unit kappa4) from pair pfsph's power iterations, the largest stable cfl of the scheme
   (schemes.h).  A default kappa4 too strong for the step is lowered to the largest stable value;
   a default cfl above the limit is lowered to 0.9 of it; a cfl or timestep the user gave above
   the limit is an error that names the largest stable value.  The D2 cap takes what the stability
   margin leaves.
------------------------------------------------------------------------- */

// the largest dt times the D2 rate bound that keeps the scheme stable at this step
double FixPfsphIntegrate::d2_margin(double alpha, double x4) const
{
  const double y = alpha * y1_;
  double lo = 0.0, hi = pfsph::jst::kD2MaxStep;
  if (pfsph::scheme::stable(scheme_, y, x4, hi)) return hi;
  if (!pfsph::scheme::stable(scheme_, y, x4, 0.0)) return 0.0;
  for (int it = 0; it < 40; it++) {
    const double mid = 0.5 * (lo + hi);
    if (pfsph::scheme::stable(scheme_, y, x4, mid)) lo = mid;
    else hi = mid;
  }
  return 0.9 * lo;
}

void FixPfsphIntegrate::check_stability()
{
  namespace sc = pfsph::scheme;
  const auto sp = pair->spectrum(nbodies_ > 1 ? body_ : nullptr, nbodies_);
  const double hc = pair->h() / pair->cmax();
  y1_ = kOmegaMargin * sp.omega_max * hc;    // per unit cfl
  const double d41 = sp.d4_rate * hc;        // per unit cfl and unit kappa4
  double &k4 = jst_.kappa4;
  // the volumetric D4 damps J with the operator D4 damps v with (docs/theory.md (32b)): the
  // stronger of the two sets the bound
  const double kj = jst_.kappaj;
  auto limit_with = [&](double kappa4, double kappaj) {
    return kStabilitySafety * sc::max_stable_cfl(scheme_, y1_, std::max(kappa4, kappaj) * d41, 0.0);
  };
  auto limit = [&](double kappa4) { return limit_with(kappa4, kj); };
  // (of the base step: the deformation-rate limit only shortens it)
  double alpha = dt_base_ * pair->cmax() / pair->h();
  std::string notes;    // what the check changed, printed with the settings
  max_cfl_ = limit(k4);
  if (alpha > max_cfl_ && !settings_.kappa4_set && k4 > 0.0) {
    // the default D4 is too strong for this step: the largest stable kappa4 below it (as without
    // kappaj, which the user gave: where it is what is too strong, the default cfl is lowered below)
    double lo = 0.0, hi = k4;
    for (int it = 0; it < 50; it++) {
      const double mid = 0.5 * (lo + hi);
      if (limit_with(mid, 0.0) >= alpha) lo = mid;
      else hi = mid;
    }
    if (limit_with(lo, 0.0) >= alpha && lo > 0.0) {
      if (comm->me == 0 && last_summary_.empty() && (settings_.cfl_set || !dt_mode_cfl))
        error->warning(FLERR,
                       "fix pfsph/integrate: the default kappa4 {:.4g} is not stable at the step you gave (dt c_p / h "
                       "= {:.3g}): lowered to {:.4g}; give kappa4, or a smaller cfl or timestep, to choose",
                       k4, alpha, 0.9 * lo);
      notes += fmt::format("pfsph/integrate: default kappa4 lowered from {:.4g} to {:.4g}, the largest "
                           "stable value at cfl {:.3g}\n",
                           k4, 0.9 * lo, alpha);
      k4 = 0.9 * lo;
      max_cfl_ = limit(k4);
    }
  }
  // verlet and rk3 are stable at a small enough step unless D4 damps faster than any step the
  // stability model resolves (a huge D4 rate: usually masses that do not match the spacing)
  if (max_cfl_ == 0.0 && scheme_ != sc::RK2) {
    const double lim0 = limit(0.0);
    if (!settings_.kappa4_set && k4 > 0.0 && lim0 > 0.0) {
      double lo = 0.0, hi = k4;
      for (int it = 0; it < 60; it++) {
        const double mid = 0.5 * (lo + hi);
        if (limit(mid) >= 0.9 * lim0) lo = mid;
        else hi = mid;
      }
      notes += fmt::format("pfsph/integrate: default kappa4 lowered from {:.4g} to {:.4g}: this body's D4 rate "
                           "(dt D4 rate {:.3g} per unit kappa4 at cfl 1) is stable at no step with the default\n",
                           k4, lo, d41);
      if (comm->me == 0 && last_summary_.empty())
        error->warning(FLERR,
                       "fix pfsph/integrate: the default kappa4 {:.4g} is stable at no time step for this body (its D4 "
                       "rate is {:.3g} per unit kappa4 and cfl; check the masses): lowered to {:.4g}",
                       k4, d41, lo);
      k4 = lo;
      max_cfl_ = limit(k4);
    } else {
      error->all(FLERR,
                 "fix pfsph/integrate: no time step is stable with scheme {} and kappa4 {:.4g} for this body (its D4 "
                 "rate is {:.3g} per unit kappa4 and cfl; check the masses, pair pfsph warns when they do not match "
                 "the positions): lower kappa4",
                 sc::kNames[scheme_], k4, d41);
    }
  }
  if (alpha > max_cfl_) {
    if (dt_mode_cfl && !settings_.cfl_set && max_cfl_ > 0.0) {
      const double cfl = 0.9 * max_cfl_;
      const std::string by = kj > k4 ? fmt::format(" with kappaj {:.4g}", kj) : std::string();
      notes += fmt::format("pfsph/integrate: the default cfl {:.3g} is above the stability limit {:.3g} of "
                           "scheme {}{} for this body: dt from cfl {:.3g}\n",
                           alpha, max_cfl_, sc::kNames[scheme_], by, cfl);
      // a kappaj that costs many more steps is worth a warning
      if (kj > k4 && cfl < 0.5 * alpha && comm->me == 0 && last_summary_.empty())
        error->warning(FLERR,
                       "fix pfsph/integrate: kappaj {:.4g} is stable only at cfl {:.3g} here, against the default "
                       "{:.3g}: {:.3g} times the steps; a kappaj at or below kappa4 ({:.4g}) keeps the default step",
                       kj, max_cfl_, alpha, alpha / cfl, k4);
      cfl_ = cfl;
      set_timestep();
      alpha = cfl;
    } else if (max_cfl_ == 0.0) {
      // no step is stable with this kappa4 (TVD-RK2 with too little D4): weakly unstable, allowed
      // for experiments such as the undamped scheme; the energy balance catches a blow-up
      if (comm->me == 0 && last_summary_.empty())
        error->warning(FLERR,
                       "fix pfsph/integrate: scheme {} with kappa4 {:.4g} is weakly unstable at every cfl "
                       "(docs/theory.md (55)); use a larger kappa4{}",
                       sc::kNames[scheme_], k4, ", or scheme verlet or rk3");
    } else {
      const std::string what = dt_mode_cfl ? fmt::format("cfl {:.4g}", alpha)
                                           : fmt::format("timestep {:.4g} (dt c_p / h = {:.4g})", dt_base_, alpha);
      const std::string fix = dt_mode_cfl ? fmt::format("the largest stable cfl is {:.3g}", max_cfl_)
                                          : fmt::format("the largest stable timestep is {:.4g} (cfl {:.3g})",
                                                        dt_base_ * max_cfl_ / alpha, max_cfl_);
      // the other schemes, with the kappa4 they would use, where they are stable at this step
      const bool pF = (pair->formulation() == PairPfsph::PF);
      std::string alt;
      for (int other : {sc::VERLET, sc::RK3, sc::RK2}) {
        if (other == scheme_) continue;
        const double kk = settings_.kappa4_set ? k4 : pfsph::defaults(pF, other).kappa4;
        const double lim = kStabilitySafety * sc::max_stable_cfl(other, y1_, std::max(kk, kj) * d41, 0.0);
        if (lim >= alpha)
          alt += fmt::format("{}scheme {} (largest stable cfl {:.3g})", alt.empty() ? ", or use " : " or ",
                             sc::kNames[other], lim);
      }
      const std::string coef = kj > k4 ? fmt::format("kappaj {:.4g}", kj) : fmt::format("kappa4 {:.4g}", k4);
      error->all(FLERR,
                 "fix pfsph/integrate: {} is not stable with scheme {} and {} for this body: {}; "
                 "lower it{} (docs/choosing_settings.md)",
                 what, sc::kNames[scheme_], coef, fix, alt);
    }
  }
  jst_.d2_cap = d2_margin(alpha, alpha * std::max(k4, kj) * d41);
  pair->set_dissipation(jst_);
  // the settings in force (and what the check changed), printed at the first set-up and on change
  const std::string sensor = fmt::format("sensor {} {:.3g}", pfsph::jst::kSensorFormNames[jst_.form], jst_.sensor);
  const std::string summary =
      notes +
      fmt::format(
          "pfsph/integrate: scheme {}, dt = {:.6g} (dt c_p/h = {:.3g}, dt c_p/dx = {:.3g}), kappa4 = {:.6g}{}, {}"
          "kappa2 = {:.6g} ({}), angmom {}, dstrain {}, c_p = {:.6g}, h = {:.6g}\n"
          "pfsph/integrate: stability: dt omega_max = {:.3g}, dt D4 rate = {:.3g}, largest stable cfl {:.3g}, "
          "D2 cap {:.3g}\n",
          sc::kNames[scheme_], dt_base_, alpha, dt_base_ * pair->cmax() / pair->dx(), k4, k4 > 0.0 ? "" : " (off)",
          jst_.kappaj > 0.0 ? fmt::format("kappaj = {:.6g}, ", jst_.kappaj) : std::string(), jst_.kappa2,
          jst_.kappa2 > 0.0 ? sensor : std::string("off"), angmom_ ? "yes" : "no",
          dstrain_ > 0.0 ? fmt::format("{:.3g}", dstrain_) : std::string("none"), pair->cmax(), pair->h(), alpha * y1_,
          alpha * k4 * d41, max_cfl_, jst_.d2_cap);
  if (comm->me == 0 && summary != last_summary_) utils::logmesg(lmp, summary);
  last_summary_ = summary;
}

/* ----------------------------------------------------------------------
   prescribed velocities at t, then R(U) for the first step
------------------------------------------------------------------------- */

void FixPfsphIntegrate::setup_pre_reverse(int /*eflag*/, int /*vflag*/)
{
  // a body connected across a periodic boundary has no rigid rotations: no angular momentum about
  // a point, no projection
  if (angmom_ && state->bonded_across_periodic_boundary()) {
    if (settings_.angmom == 1)
      error->all(FLERR, "fix pfsph/integrate: angmom yes: the body is connected across a periodic boundary, where "
                        "its angular momentum has no meaning; use angmom no (or a non-periodic boundary)");
    angmom_ = 0;
    if (comm->me == 0 && !told_periodic_)
      utils::logmesg(lmp, "pfsph/integrate: the body is connected across a periodic boundary: no angular-momentum "
                          "projection (angmom no)\n");
    told_periodic_ = true;
  }
  find_bodies();
  check_stability();
  for (auto bc : bcs) bc->prepare();
  apply_bc();
  pair->evaluate(true);
  project(AT_X);
  const bool kept = restore_kept_force();
  keep_internal_force();
  limit_step_at_setup(kept);
  // the force fixes add theirs in their own setup(), which LAMMPS calls after this
}

// the set-up's energy bookkeeping needs the whole force (the leapfrog's shadow term), complete only
// after every force fix's setup(): settled at the first use (a step, the balance, the run's end)
void FixPfsphIntegrate::setup(int vflag)
{
  if (vflag) pair->tally_virial();    // (the set-up's pressure: the state as it is)
  proj_seconds_ = 0.0;
  proj_calls_ = 0;
  loop_start_ = -1.0;
  pair->reset_halo();
  warned_ = false;
  warned_fixes_ = false;
  setup_energy_pending_ = true;
}

void FixPfsphIntegrate::settle_setup_energy()
{
  if (!setup_energy_pending_) return;
  setup_energy_pending_ = false;
  if (fix_energies_known_) {
    fix_work_ref_ = fix_work_unshared();
    fix_energy_ref_ = fix_energy();
    fix_scale_ = 0.0;
  }
  count_input_between_runs();
  if (!have_e0_) {
    E0_ = E_last_;
    KEc0_ = prescribed_ke();
    have_e0_ = true;
  }
}

/* ----------------------------------------------------------------------
   after LAMMPS's evaluation of the step (pair->compute), before the force fixes add theirs: the
   projection of the body's residual; rk2's LAMMPS evaluation is its second stage, whose lever
   arm is the end-of-step position
------------------------------------------------------------------------- */

void FixPfsphIntegrate::pre_reverse(int /*eflag*/, int /*vflag*/)
{
  project(scheme_ == scheme::RK2 ? RK2_END : AT_X);
  keep_internal_force();
}

// an evaluation of the integrator's own (a stage LAMMPS does not ask for): the residual, its
// projection, then the force fixes, as after LAMMPS's evaluation, with the ghosts at this stage's
// positions (LAMMPS sends them once per step; fix pfsph/contact reads them)
void FixPfsphIntegrate::evaluate_stage(bool energy, int lever)
{
  pair->evaluate(energy);
  project(lever);
  keep_internal_force();
  if (!have_force_fixes_) return;
  comm->forward_comm();
  modify->post_force(0);
}

// the body's own force (projected), kept to tell the force fixes' part from it (work, kept force)
void FixPfsphIntegrate::keep_internal_force()
{
  if (!have_force_fixes_) return;
  double **f = atom->f;
  for (int i = 0; i < atom->nlocal; i++)
    for (int a = 0; a < 3; a++) fkeep[i][a] = f[i][a];
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::initial_integrate(int /*vflag*/)
{
  start_step();
  settle_setup_energy();
  if (dstrain_ > 0.0) take_limited_step();
  const double dt = update->dt;
  const scheme::Arrays a = arrays();
  if (scheme_ == scheme::VERLET) {
    // the half-step velocity of a prescribed component is its value at t^(n+1/2): the drift is
    // then the midpoint rule, second order in time (final_integrate sets the value at t^(n+1))
    for (auto bc : bcs) bc->prepare(-0.5 * dt);
    scheme::kick(a, dt);
    apply_bc();
    // the force fixes' work over the step is v^(n+1/2) . (f^n + f^(n+1))/2 dt, the work the
    // leapfrog's shadow energy changes by (exact for a harmonic wall): the f^n half here
    if (have_force_fixes_) {
      measure_fix_power();
      book_fix_work(0.5 * dt);
    }
    // and the prescribed velocities' reaction work the same way, v^(n+1/2) . (f^n + f^(n+1))/2 dt
    // (second order; the f^(n+1) half in final_integrate)
    if (!bcs.empty()) book_reaction_work(0.5 * dt);
    scheme::drift(a, dt);
    // F drifts with the rate of the kicked velocities inside the step's evaluation, which
    // computes that rate in its first bond pass (pair pfsph, evaluate_leapfrog_t)
    if (a.pF) pair->drift_F_in_next_evaluation(dt);
    return;
  }
  for (auto bc : bcs) bc->prepare();
  // rk2 and rk3 share the first stage U1 = U^n + dt R(U^n)
  measure_fix_power();
  accumulate(scheme_ == scheme::RK2 ? 0.5 : 1.0 / 6.0);
  scheme::first_stage(a, dt);
  apply_bc();
}

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::final_integrate()
{
  const double dt = update->dt;
  measure_fix_power(scheme_ == scheme::VERLET ? 0.5 : 1.0);    // (verlet: the f^(n+1) half, initial_integrate)
  if (scheme_ == scheme::VERLET) {
    accumulate(1.0, 0.5);    // the powers at (x^{n+1}, v^{n+1/2}); the reaction's f^(n+1) half
    for (auto bc : bcs) bc->prepare();
    scheme::kick(arrays(), dt);
    apply_bc();
    check_balance();
    check_fix_work();
    if (dstrain_ > 0.0) limit_step(rates(false));
    return;
  }
  if (scheme_ == scheme::RK2) {
    // the stage-2 residual was projected with the end-of-step lever arm x^{n+1} = x1 + dt/2 (v1 - v^n)
    accumulate(0.5);
    scheme::rk2_final(arrays(), dt);
    apply_bc();
    evaluate_stage(end_of_step_energy());
    check_balance();
    check_fix_work();
    if (dstrain_ > 0.0) limit_step(rates(false));
    return;
  }
  accumulate(1.0 / 6.0);
  if (atom->nmax > nmax_stage) {
    nmax_stage = atom->nmax;
    memory->destroy(vstage);
    memory->create(vstage, nmax_stage, 3, "pfsph:vstage");
  }
  scheme::rk3_second(arrays(), dt);
  // the stages' prescribed velocities at the stages' times: U2 is the state at t^n + dt/2
  for (auto bc : bcs) bc->prepare(-0.5 * dt);
  apply_bc();
  evaluate_stage(false, rk3_exact_ ? RK3_LAST : AT_X);
  measure_fix_power();
  accumulate(2.0 / 3.0);
  scheme::rk3_final(arrays(), dt);
  for (auto bc : bcs) bc->prepare();
  apply_bc();
  evaluate_stage(end_of_step_energy());
  check_balance();
  check_fix_work();
  if (dstrain_ > 0.0) limit_step(rates(false));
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
  if (n == 2 || n == 3) return n == 2 ? jst_.kappa4 : jst_.kappa2;
  if (n == 4) return max_cfl_;
  return n == 5 ? rate_max_ : jst_.kappaj;
}
