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
#include "fix.h"
#include "memory.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

using namespace LAMMPS_NS;

namespace {
// the energy balance E - E0 - W_ext, as a fraction of |E0| + |W_ext|: above kBalanceWarn a
// warning (energy created beyond the bounded error of the schemes), above kBalanceError an error
constexpr double kBalanceWarn = 1.0e-3;
constexpr double kBalanceError = 0.25;
// the force fixes' work beyond the drop of their own energy, as a fraction of the same scale
constexpr double kFixWarn = 0.01;
constexpr int kRestartValues = 16;
// a particle's record in restart files: [count] fx fy fz, the rate of deformation, the base step
// and the step just taken (files before the deformation-rate limit: 4 values)
constexpr int kAtomRestart = 7;
}    // namespace

/* ---------------------------------------------------------------------- */

void FixPfsphIntegrate::accumulate(double weight, double reaction_share)
{
  const double w = weight * update->dt;
  double **v = atom->v;
  const double *vol = state->volume();
  const double *body = settings_.body;
  const double *share = state->energy_shares();    // (nullptr: every particle counts fully)
  double pb = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double m = (share ? share[i] : 1.0) * vol[i] * pair->rho0(atom->type[i]);
    for (int a = 0; a < dim_; a++) pb += m * body[a] * v[i][a];
  }
  book_reaction_work(reaction_share * w);
  const double *pd = pair->dissipation_power();
  works_.body += w * pb;
  works_.proj += w * proj_power_;
  works_.d4 -= w * pd[0];
  works_.d2 -= w * pd[1];
  book_fix_work(w);
}

// the power of the prescribed velocities' reactions, - sum v . f over the prescribed components
// at the current (v, f), times w, into their work
void FixPfsphIntegrate::book_reaction_work(double w)
{
  double pc = 0.0;
  for (auto bc : bcs) pc += bc->reaction_power(atom->v, atom->f, state->energy_shares(), dim_);
  works_.bc += w * pc;
}

// the force fixes' power measured last, times w, into their work (with and without the shares)
void FixPfsphIntegrate::book_fix_work(double w)
{
  works_.fixes += w * fix_power_;
  fix_work_full_ += w * fix_power_full_;
  fix_power_ = fix_power_full_ = 0.0;
}

/* ----------------------------------------------------------------------
   at the end of a step on which LAMMPS wants the virial (thermo press, compute pressure): the
   pair's virial of the end-of-step F (every scheme has it by then)
------------------------------------------------------------------------- */

void FixPfsphIntegrate::end_of_step()
{
  if (update->vflag_global == update->ntimestep) pair->tally_virial();
}

/* ----------------------------------------------------------------------
   the power of the forces LAMMPS's fixes added after the last evaluation (post_force: fix addforce,
   gravity, walls, springs): sum v . (f - f_body), with the body's own projected force kept then,
   times factor
------------------------------------------------------------------------- */

void FixPfsphIntegrate::measure_fix_power(double factor)
{
  fix_power_ = fix_power_full_ = 0.0;
  if (!have_force_fixes_) return;
  double **v = atom->v, **f = atom->f;
  const double *share = state->energy_shares();
  if (!share) {
    for (int i = 0; i < atom->nlocal; i++)
      for (int a = 0; a < dim_; a++) fix_power_ += v[i][a] * (f[i][a] - fkeep[i][a]);
    fix_power_ *= factor;
    fix_power_full_ = fix_power_;
    return;
  }
  // with mirror planes: the balance's power (with the shares) and the fixes' own (without them,
  // as their energies count every particle: check_fix_work)
  for (int i = 0; i < atom->nlocal; i++)
    for (int a = 0; a < dim_; a++) {
      const double p = v[i][a] * (f[i][a] - fkeep[i][a]);
      fix_power_full_ += p;
      fix_power_ += share[i] * p;
    }
  fix_power_ *= factor;
  fix_power_full_ *= factor;
}

// the force fixes' work so far (global) without the plane shares, as their energies count it
double FixPfsphIntegrate::fix_work_unshared() const
{
  double all = 0.0;
  if (state->images().any()) {
    MPI_Allreduce(&fix_work_full_, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  } else {
    double w[kWorks];
    sum_works(w);
    all = w[6];
  }
  return all;
}

/* ----------------------------------------------------------------------
   every step, when all force fixes report their potential energy: their work since the set-up
   against the drop of their energy.  A step too large for a stiff wall or spring makes them do
   work they do not account for, which the balance counts as external work and cannot see.
------------------------------------------------------------------------- */

void FixPfsphIntegrate::check_fix_work()
{
  if (!fix_energies_known_) return;
  const double work = fix_work_unshared() - fix_work_ref_, drop = fix_energy_ref_ - fix_energy();
  const double mismatch = work - drop;
  // the scale: E0 and the largest exchange with the fixes so far in the run (not the current one,
  // which passes near zero at the turning points of a bounce)
  fix_scale_ = std::max(fix_scale_, std::max(std::fabs(work), std::fabs(drop)));
  const double scale = std::fabs(E0_) + fix_scale_;
  if (!(scale > 0.0) || mismatch <= kFixWarn * scale) return;
  std::string names, late;
  for (auto f : force_fixes_) names += fmt::format("{}{} ({})", names.empty() ? "" : ", ", f->id, f->style);
  // a contact that LAMMPS's reneighbouring let come within its distance unseen acts late and deep
  const bool waits = neighbor->build_once || !neighbor->dist_check || neighbor->every > 1 || neighbor->delay > 0;
  for (auto f : force_fixes_)
    if (waits && utils::strmatch(f->style, "^pfsph/contact"))
      late = "; or a contact found late: neigh_modify every 1 delay 0 check yes";
  if (mismatch > kBalanceError * scale)
    error->all(FLERR,
               "fix pfsph/integrate: the force fixes {} did {:.4g} more work on the body by step {} than their "
               "energy went down by: the time step is too large for their stiffness (a stiff wall or spring); "
               "lower cfl or make them softer{}",
               names, mismatch, update->ntimestep, late);
  if (!warned_fixes_) {
    warned_fixes_ = true;
    if (comm->me == 0)
      error->warning(FLERR,
                     "fix pfsph/integrate: the force fixes {} did {:.4g} more work by step {} than their energy "
                     "went down by ({:.3g} of |E0| + their largest work): the time step may be too large for their "
                     "stiffness{}",
                     names, mismatch, update->ntimestep, mismatch / scale, late);
  }
}

// the potential energy of the force fixes (each compute_scalar() is global)
double FixPfsphIntegrate::fix_energy()
{
  double e = 0.0;
  for (auto f : force_fixes_) e += f->compute_scalar();
  return e;
}

// the kinetic energy of the prescribed components (global)
double FixPfsphIntegrate::prescribed_ke()
{
  double ke = 0.0, all = 0.0;
  const double *share = state->energy_shares();
  for (auto bc : bcs) ke += bc->prescribed_ke(atom->v, state->volume(), pair->rho0_by_type().data(), share, dim_);
  MPI_Allreduce(&ke, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

// kinetic plus strain energy of the whole body (global), with the strain energy of the last
// evaluation that computed it (the current state on energy steps), plus shadow_correction()
double FixPfsphIntegrate::energy_now(double *shadow)
{
  double **v = atom->v;
  const double *vol = state->volume();
  const double *share = state->energy_shares();
  double e = pair->eng_vdwl;
  for (int i = 0; i < atom->nlocal; i++) {
    const double m = (share ? share[i] : 1.0) * vol[i] * pair->rho0(atom->type[i]);
    for (int a = 0; a < dim_; a++) e += 0.5 * m * v[i][a] * v[i][a];
  }
  double all = 0.0;
  MPI_Allreduce(&e, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  const double s = shadow_correction();
  if (shadow) *shadow = s;
  return all + s;
}

// the leapfrog conserves (exactly, for linear undamped motion) the energy with the kinetic part
// 1/2 m v^{n+1/2} . v^{n-1/2} = 1/2 m (|v^n|^2 - dt^2/4 |f^n/m|^2), not 1/2 m |v^n|^2: the
// difference (global; 0 for the Runge-Kutta schemes), so that the balance does not read the
// leapfrog's bounded energy oscillation as energy created
double FixPfsphIntegrate::shadow_correction()
{
  if (scheme_ != pfsph::scheme::VERLET) return 0.0;
  // the whole force the kick uses, the force fixes' part included (their work is taken at
  // v^(n+1/2), and this term makes it the work at v^(n+1))
  double **f = atom->f;
  const double *vol = state->volume();
  const double *share = state->energy_shares();
  const double dt = update->dt;
  double c = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double m = vol[i] * pair->rho0(atom->type[i]);
    const double s = share ? share[i] : 1.0;
    for (int a = 0; a < dim_; a++) {
      // a prescribed component is not kicked: it has no shadow term
      bool held = false;
      for (auto bc : bcs) held = held || bc->prescribes(i, a);
      if (!held) c -= s * (0.125 * dt * dt * f[i][a] * f[i][a] / m);
    }
  }
  double all = 0.0;
  MPI_Allreduce(&c, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

// the global sums of the works: body, bc, proj, d4, d2, input, fixes
void FixPfsphIntegrate::sum_works(double *all) const
{
  const double loc[kWorks] = {works_.body, works_.bc, works_.proj, works_.d4, works_.d2, works_.input, works_.fixes};
  MPI_Allreduce(loc, all, kWorks, MPI_DOUBLE, MPI_SUM, world);
}

void FixPfsphIntegrate::balance(double *out)
{
  settle_setup_energy();
  double w[kWorks];
  sum_works(w);
  for (int k = 0; k < 5; k++) out[k] = w[k];
  out[1] += prescribed_ke() - KEc0_;
  out[5] = E0_;
  out[6] = shadow_correction();
  out[7] = w[5] + w[6];
}

/* ----------------------------------------------------------------------
   at a setup after the first: a change of the energy since the end of the previous run (at the
   same step: the velocity or set command, displace_atoms, a Python loop writing v) is work done
   on the body from outside the runs, and W_ext counts it (kept on rank 0).  The previous run
   ended on an energy step whenever thermo printed an energy there, which it does by default; if
   it did not, the change is unknown and not counted.
------------------------------------------------------------------------- */

void FixPfsphIntegrate::count_input_between_runs()
{
  double s = 0.0;
  const double e = energy_now(&s);
  if (have_e0_ && step_last_ == update->ntimestep) {
    const double tol = 1.0e-12 * (std::fabs(E_last_) + std::fabs(e));
    // the kinetic and strain energy: changed by a command or by Python, work done on the body
    const double jump = (e - s) - (E_last_ - shadow_last_);
    if (std::fabs(jump) > tol) {
      if (comm->me == 0) {
        works_.input += jump;
        utils::logmesg(lmp, "pfsph/integrate: the energy changed by {:.6g} between runs; counted as external work\n",
                       jump);
      }
    }
    // the leapfrog's shadow term: changed by a new time step, scheme or force, not by any work;
    // E0 takes it, so that the balance E + shadow - E0 - W_ext does not jump
    if (std::fabs(s - shadow_last_) > tol) E0_ += s - shadow_last_;
  }
  E_last_ = e;
  shadow_last_ = s;
  step_last_ = update->ntimestep;
}

/* ----------------------------------------------------------------------
   on energy steps: energy created (E - E0 - W_ext > 0) beyond the schemes' bounded error is a
   warning (once per run), and beyond kBalanceError of the energy scale an error
------------------------------------------------------------------------- */

void FixPfsphIntegrate::check_balance()
{
  if (update->eflag_global != update->ntimestep) return;
  double b[8];
  balance(b);
  const double wext = b[0] + b[1] + b[7];
  const double e = energy_now(&shadow_last_);
  E_last_ = e;
  step_last_ = update->ntimestep;
  const double created = e - E0_ - wext;
  const double scale = std::fabs(E0_) + std::fabs(wext);
  if (!(scale > 0.0)) return;
  // the leapfrog's shadow term is no energy of an unstable run (it grows with |f|^2 and can hide
  // the growth): kinetic and strain energy ten times the scale is an error whatever it says
  if (e - shadow_last_ > 10.0 * scale)
    error->all(FLERR,
               "fix pfsph/integrate: the kinetic and strain energy grew to {:.4g} by step {}, ten times |E0| + "
               "|W_ext|: the run is unstable; lower cfl (docs/choosing_settings.md)",
               e - shadow_last_, update->ntimestep);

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
  settle_setup_energy();
  double all[kWorks];
  sum_works(all);
  // the state the per-atom forces of this file belong to: during a run (restart N) the force of
  // this step and this state; between runs the kept force and the state it was kept with, so
  // that a velocity, set or displace_atoms command since then makes the reading run evaluate the
  // force again, as the next run here would (pack_restart)
  const bool between_runs = update->whichflag == 0;
  const uint64_t restart_hash = between_runs ? fkeep_hash_ : state_hash();
  const double restart_step = between_runs ? (double) fkeep_step_ : (double) update->ntimestep;
  const double list[kRestartValues] = {all[0],
                                       all[1],
                                       all[2],
                                       all[3],
                                       all[4],
                                       E0_,
                                       KEc0_,
                                       (double) have_e0_,
                                       all[5],
                                       E_last_,
                                       (double) step_last_,
                                       restart_step,
                                       (double) (restart_hash >> 32),
                                       (double) (restart_hash & 0xffffffffULL),
                                       all[6],
                                       shadow_last_};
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
  works_.input = root ? list[8] : 0.0;
  E_last_ = list[9];
  step_last_ = (bigint) list[10];
  fkeep_step_ = (bigint) list[11];
  fkeep_hash_ = ((uint64_t) list[12] << 32) | (uint64_t) list[13];
  works_.fixes = root ? list[14] : 0.0;
  shadow_last_ = list[15];
  // the per-atom rates of deformation in the file are those of its step (NaN if none)
  rates_step_ = fkeep_step_;
}

/* ----------------------------------------------------------------------
   the kept leapfrog force, the body's own (without the force fixes' part, which their setup()
   adds again): at the end of a run (post_run) and in restart files (the force of the step the
   file is written at), carried with the atoms when they migrate
------------------------------------------------------------------------- */

void FixPfsphIntegrate::post_run()
{
  settle_setup_energy();
  report_communication();
  report_step_limit();
  // what the projection cost (this rank's own time; the set-up's evaluation is not in the loop)
  if (angmom_ && loop_start_ >= 0.0 && comm->me == 0) {
    const double loop = MPI_Wtime() - loop_start_;
    utils::logmesg(lmp,
                   "pfsph/integrate: the angular-momentum projection took {:.4g} s of the {:.4g} s loop ({:.1f} %; "
                   "its sums in {} vectors)\n",
                   proj_seconds_, loop, loop > 0.0 ? 100.0 * proj_seconds_ / loop : 0.0,
                   pfsph::ExactSum::wide_vectors() ? "wide" : "128-bit");
  }
  // the next run counts afresh, also when it starts with 'pre no' (which skips setup())
  proj_seconds_ = 0.0;
  proj_calls_ = 0;
  loop_start_ = -1.0;
  pair->reset_halo();
  // how often LAMMPS rebuilt the neighbour lists: nearly every step with a skin far below the
  // spacing (pair pfsph warns about the skin at init; this says what it cost)
  const bigint builds = neighbor->ncalls;
  if (update->nsteps >= 20 && builds > update->nsteps / 4 && neighbor->skin < 0.25 * pair->dx() && comm->me == 0)
    error->warning(FLERR,
                   "fix pfsph/integrate: LAMMPS rebuilt the neighbour lists {} times in {} steps with the skin {:.3g} "
                   "({:.2g} of the particle spacing); 'neighbor {:.4g} bin' makes rebuilds rare",
                   builds, update->nsteps, neighbor->skin, neighbor->skin / pair->dx(), 0.5 * pair->dx());
  else if (update->nsteps >= 20 && builds > update->nsteps / 4 && comm->me == 0)
    // a fast body: each rebuild exchanges particles, sends the ghosts again and remaps every bond
    utils::logmesg(
        lmp,
        "pfsph/integrate: LAMMPS rebuilt the neighbour lists {} times in {} steps (skin {:.3g}, {:.2g} of the "
        "particle spacing): the body moves fast; a wider skin set between the set-up run and this one "
        "(the bonds are built already) makes rebuilds rarer for a thicker ghost shell\n",
        builds, update->nsteps, neighbor->skin, neighbor->skin / pair->dx());

  // with force fixes fkeep already holds the body's own force of the last evaluation
  if (!have_force_fixes_) {
    double **f = atom->f;
    for (int i = 0; i < atom->nlocal; i++)
      for (int a = 0; a < 3; a++) fkeep[i][a] = f[i][a];
  }
  fkeep_step_ = update->ntimestep;
  fkeep_hash_ = state_hash();
  owned_at_end_ = owned_signature();
}

// a hash of the bits of (tag, x, v, F) of every particle, independent of their order and of the
// ranks that own them: equal when nothing changed the state between two runs
uint64_t FixPfsphIntegrate::state_hash()
{
  auto mix = [](uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  auto bits = [](double d) {
    uint64_t u;
    std::memcpy(&u, &d, sizeof u);
    return u;
  };
  double **x = atom->x, **v = atom->v, **F = state->defgrad();
  uint64_t sum = 0, all = 0;
  for (int i = 0; i < atom->nlocal; i++) {
    uint64_t h = mix((uint64_t) atom->tag[i]);
    for (int a = 0; a < 3; a++) h = mix(h ^ bits(x[i][a]));
    for (int a = 0; a < 3; a++) h = mix(h ^ bits(v[i][a]));
    for (int a = 0; a < 9; a++) h = mix(h ^ bits(F[i][a]));
    sum += h;
  }
  MPI_Allreduce(&sum, &all, 1, MPI_UINT64_T, MPI_SUM, world);
  return all;
}

// at a setup: the kept force replaces the re-evaluated one when it belongs to this step and the
// state is the one it was kept with (no velocity, set, displace_atoms or Python change since)
bool FixPfsphIntegrate::restore_kept_force()
{
  if (scheme_ != pfsph::scheme::VERLET || fkeep_step_ != update->ntimestep) return false;
  if (state_hash() != fkeep_hash_) {
    // the re-evaluated force takes v for the half-step velocity of its D4, D2 and F rate: the
    // continuation leaves the uninterrupted trajectory by the dissipation's share of one kick
    if (comm->me == 0)
      utils::logmesg(lmp, "pfsph/integrate: x, v or F changed since the last run (a velocity, set, displace_atoms "
                          "or balance command, or Python): the leapfrog force is evaluated again from this state, "
                          "so the run does not continue the previous one bit for bit\n");
    return false;
  }
  double **f = atom->f;
  for (int i = 0; i < atom->nlocal; i++)
    for (int a = 0; a < 3; a++) f[i][a] = fkeep[i][a];
  return true;
}

void FixPfsphIntegrate::grow_arrays(int nmax)
{
  memory->grow(fkeep, nmax, 3, "pfsph/integrate:fkeep");
  memory->grow(rate_, nmax, "pfsph/integrate:rate");
  memory->grow(body_, nmax, "pfsph/integrate:body");
}

void FixPfsphIntegrate::copy_arrays(int i, int j, int /*delflag*/)
{
  for (int a = 0; a < 3; a++) fkeep[j][a] = fkeep[i][a];
  rate_[j] = rate_[i];
  body_[j] = body_[i];
}

int FixPfsphIntegrate::pack_exchange(int i, double *buf)
{
  for (int a = 0; a < 3; a++) buf[a] = fkeep[i][a];
  buf[3] = rate_[i];
  buf[4] = body_[i];
  return 5;
}

int FixPfsphIntegrate::unpack_exchange(int nlocal, double *buf)
{
  for (int a = 0; a < 3; a++) fkeep[nlocal][a] = buf[a];
  rate_[nlocal] = buf[3];
  body_[nlocal] = buf[4];
  return 5;
}

int FixPfsphIntegrate::pack_restart(int i, double *buf)
{
  buf[0] = kAtomRestart;
  // (between runs the kept force: atom->f may be that of no evaluation, after read_restart)
  double **f = have_force_fixes_ || update->whichflag == 0 ? fkeep : atom->f;
  for (int a = 0; a < 3; a++) buf[1 + a] = f[i][a];
  // the particle's rate of deformation at the end of the last step (the leapfrog's is that of
  // its drift, which the set-up's evaluation cannot give again): the deformation-rate limit of
  // the reading run's first step (NaN when no step has computed it)
  buf[4] = rates_step_ == update->ntimestep ? rate_[i] : NAN;
  buf[5] = dt_base_;
  buf[6] = update->dt;
  return kAtomRestart;
}

void FixPfsphIntegrate::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  for (int a = 0; a < 3; a++) fkeep[nlocal][a] = extra[nlocal][m + 1 + a];
  // (files written before the deformation-rate limit carry 4 values)
  const bool limit = extra[nlocal][m] >= kAtomRestart;
  rate_[nlocal] = limit ? extra[nlocal][m + 4] : NAN;
  if (limit) {
    restored_step_[0] = extra[nlocal][m + 5];
    restored_step_[1] = extra[nlocal][m + 6];
  }
}

int FixPfsphIntegrate::size_restart(int /*i*/)
{
  return kAtomRestart;
}

int FixPfsphIntegrate::maxsize_restart()
{
  return kAtomRestart;
}

/* ----------------------------------------------------------------------
   the scale-out counters of the run (benchmarks/scaling.py): per step, the halo values each
   rank's ghosts received from the pair's forward communications (LAMMPS's own exchange of x is
   not in it: 3 more per ghost), their number, the ghosts per rank, and the global reductions
   (the stress check and the projection, whose message is n x 70 64-bit integers)
------------------------------------------------------------------------- */

void FixPfsphIntegrate::report_communication() const
{
  const bigint steps = update->nsteps;
  if (steps <= 0 || loop_start_ < 0.0) return;
  const double mine[3] = {(double) pair->halo_values() / steps, (double) atom->nghost,
                          (double) pair->halo_calls() / steps};
  double lo[3], hi[3], sum[3];
  MPI_Allreduce(mine, lo, 3, MPI_DOUBLE, MPI_MIN, world);
  MPI_Allreduce(mine, hi, 3, MPI_DOUBLE, MPI_MAX, world);
  MPI_Allreduce(mine, sum, 3, MPI_DOUBLE, MPI_SUM, world);
  if (comm->me != 0) return;
  const int nranks = comm->nprocs;
  const double reductions = (double) (pair->reductions() + proj_calls_) / steps;
  const int proj_bytes =
      angmom_ ? nbodies_ * (pfsph::projection::used_count(dim_) - 1) * pfsph::ExactSum::kLimbs * 8 : 0;
  utils::logmesg(lmp,
                 "pfsph/integrate: per step and rank: {:.4g} halo values received ({:.3g} kB; min {:.4g}, max {:.4g}) "
                 "in {:.3g} forward communications, for {:.4g} ghosts (min {:.4g}, max {:.4g}); {:.3g} global "
                 "reductions, {:.3g} of them the projection's ({} bytes each)\n",
                 sum[0] / nranks, 8e-3 * sum[0] / nranks, lo[0], hi[0], sum[2] / nranks, sum[1] / nranks, lo[1], hi[1],
                 reductions, (double) proj_calls_ / steps, proj_bytes);
}
