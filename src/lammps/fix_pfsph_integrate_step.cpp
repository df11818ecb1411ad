/* pfsph -- fix pfsph/integrate: the deformation-rate limit of the time step (src/core/step_limit.h,
 * docs/theory.md (56d)).  At the end of every step each owned particle's rate of deformation
 * |sym(dF/dt F^-1)| is computed from its F and the F rate of the step (the leapfrog's drift rate,
 * the Runge-Kutta schemes' end-of-step rate); the next step is min(dt_base_, dstrain / the
 * largest, 1.25 times the step just taken), set at its start.  The rates are kept per atom (and
 * in restart files, with the base step and the last step), so that a run continued after
 * another, or from a restart file, takes the step the uninterrupted run would have taken. */

#include "fix_pfsph_integrate.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"
#include "step_limit.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>

using namespace LAMMPS_NS;

namespace {
// the smallest step the limit may ask for, as a share of the base step
constexpr double kLeastStepShare = 0.01;
}    // namespace

// the largest rate of deformation of the body: computed from F and its rate now, or (kept) the
// one of the step this state was kept at (-1 if any particle has none)
double FixPfsphIntegrate::rates(bool kept)
{
  const int n = atom->nlocal;
  double rmax = 0.0;
  if (kept) {
    for (int i = 0; i < n; i++) rmax = std::isnan(rate_[i]) ? INFINITY : std::max(rmax, rate_[i]);
  } else {
    double **F = state->defgrad(), **dF = state->defgrad_rate();
    if (dim_ == 1) rmax = pfsph::deformation_rates<1>(n, F, dF, rate_);
    else if (dim_ == 2) rmax = pfsph::deformation_rates<2>(n, F, dF, rate_);
    else rmax = pfsph::deformation_rates<3>(n, F, dF, rate_);
    rates_step_ = update->ntimestep;
  }
  double all = 0.0;
  MPI_Allreduce(&rmax, &all, 1, MPI_DOUBLE, MPI_MAX, world);
  if (std::isinf(all)) return -1.0;
  rate_max_ = all;
  return all;
}

// the next step, from the largest rate at the end of this one (or at the set-up); the step
// itself changes at the start of the next one (take_limited_step), so that the end-of-step
// evaluation, the output and restart files of this step all have the step just taken, and a
// step too small to take stops the run only if it is to be taken
void FixPfsphIntegrate::limit_step(double rate)
{
  // (update->dt: the step just taken; at a set-up, the step that led to this state: the base
  // step at the first one)
  const double dt = pfsph::limited_step(dt_base_, dstrain_, rate, update->dt);
  if (update->ntimestep > update->beginstep && rate * update->dt > strain_peak_) {
    strain_peak_ = rate * update->dt;
    strain_peak_step_ = update->ntimestep;
  }
  dt_next_ = dt;
}

// the first thing of a step: LAMMPS's time is taken to the end of the previous step with the
// step that led there, then the new step is set.  A change of the leapfrog's step changes its
// shadow term (with the force f^n of this moment), which E0 takes, as at a change between runs
// (count_input_between_runs)
void FixPfsphIntegrate::take_limited_step()
{
  const double dt_old = update->dt, dt = dt_next_ > 0.0 ? dt_next_ : dt_base_;
  // (here, not at the end of the step before: a run that ends there, at its last step or by fix
  // halt, ends without the error)
  if (dt < kLeastStepShare * dt_base_) crushed(rate_max_, dt);
  if (dt < dt_base_) limited_steps_++;
  if (dt_least_step_ < 0 || dt < dt_least_) {
    dt_least_ = dt;
    dt_least_step_ = update->ntimestep;
  }
  if (dt == dt_old) return;
  if (scheme_ == pfsph::scheme::VERLET && have_e0_) {
    const double s_old = shadow_correction();
    const double ds = s_old * ((dt * dt) / (dt_old * dt_old) - 1.0);
    E0_ += ds;
    E_last_ += ds;
    shadow_last_ += ds;
  }
  change_timestep(dt, update->ntimestep - 1);
}

// the step the limit asks for is below kLeastStepShare of the base step: the body is crushed
// (J -> 0) or torn at this resolution, and smaller steps only follow it there; the particle of
// the largest rate is named, and the one of the smallest J (each the smallest tag of a tie)
void FixPfsphIntegrate::crushed(double rate, double dt)
{
  auto jacobian = [&](int i) {
    const double *Fi = state->defgrad()[i];
    return dim_ == 1 ? Fi[0] : dim_ == 2 ? pfsph::load_F<2>(Fi).determinant() : pfsph::load_F<3>(Fi).determinant();
  };
  const int nlocal = atom->nlocal;
  double J_least = 1.0e300, J_least_all = 0.0;
  for (int i = 0; i < nlocal; i++) J_least = std::min(J_least, jacobian(i));
  MPI_Allreduce(&J_least, &J_least_all, 1, MPI_DOUBLE, MPI_MIN, world);
  // the smallest tags of the particles of the largest rate and of the smallest J
  const tagint none = MAXTAGINT;
  tagint tags[2] = {none, none}, tags_all[2];
  for (int i = 0; i < nlocal; i++) {
    if (rate_[i] == rate) tags[0] = std::min(tags[0], atom->tag[i]);
    if (jacobian(i) == J_least_all) tags[1] = std::min(tags[1], atom->tag[i]);
  }
  MPI_Allreduce(tags, tags_all, 2, MPI_LMP_TAGINT, MPI_MIN, world);
  double J_fast = -1.0e300, J_fast_all = 0.0;    // the first one's J, from its owner
  const int owner = tags_all[0] != none ? atom->map(tags_all[0]) : -1;
  if (owner >= 0 && owner < nlocal) J_fast = jacobian(owner);
  MPI_Allreduce(&J_fast, &J_fast_all, 1, MPI_DOUBLE, MPI_MAX, world);
  // (at the start of a step: the state is that of the end of the step before)
  const bigint state_step = update->ntimestep - 1;
  error->all(
      FLERR,
      "fix pfsph/integrate: dstrain {:.3g}: particle {} deforms at the rate {:.4g} /s (J = {:.4g}; the smallest J "
      "is {:.4g}, particle {}) at step {} (time {:.6g}); its step would be {:.4g}, below {:.3g} of the base step "
      "{:.4g}: the body is crushed or torn at this resolution (a finer one goes further), or dstrain is too "
      "small for its motion",
      dstrain_, tags_all[0], rate, J_fast_all, J_least_all, tags_all[1], state_step,
      update->atime + (double) (state_step - update->atimestep) * update->dt, dt, kLeastStepShare, dt_base_);
}

// at a set-up, after its evaluation: the first step of the run.  A state kept from the previous
// run (or read from a restart file at its step) has the rates of that step; otherwise they are
// computed from the set-up's F rate
void FixPfsphIntegrate::limit_step_at_setup(bool kept)
{
  limited_steps_ = 0;
  dt_least_step_ = -1;
  strain_peak_ = 0.0;
  strain_peak_step_ = -1;
  if (!(dstrain_ > 0.0)) return;
  double rate = -1.0;
  if (kept && rates_step_ == update->ntimestep) rate = rates(true);
  if (rate < 0.0) rate = rates(false);
  limit_step(rate);
}

// at the end of a run: how often the limit set the step, and the smallest step
void FixPfsphIntegrate::report_step_limit()
{
  if (!(dstrain_ > 0.0) || comm->me != 0 || update->nsteps <= 0) return;
  // (a rigid motion deforms nothing: no step to name)
  const std::string peak =
      strain_peak_ > 0.0
          ? fmt::format("the largest strain increment of a step was {:.3g} (step {})", strain_peak_, strain_peak_step_)
          : std::string("no step deformed the body");
  if (limited_steps_ == 0) {
    utils::logmesg(lmp, "pfsph/integrate: dstrain {:.3g}: {}; no step was shortened\n", dstrain_, peak);
    return;
  }
  utils::logmesg(lmp,
                 "pfsph/integrate: dstrain {:.3g}: {}; the deformation-rate limit shortened {} of {} steps, the "
                 "smallest to {:.4g} (cfl {:.3g}) at step {}; the base step is {:.4g}\n",
                 dstrain_, peak, limited_steps_, update->nsteps, dt_least_, dt_least_ * pair->cmax() / pair->h(),
                 dt_least_step_, dt_base_);
}
