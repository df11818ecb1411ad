/* pfsph -- fix pfsph/integrate: time integration of (p, F, x) inside run_style verlet.
 *
 *   fix ID all pfsph/integrate [scheme rk2|rk3|verlet] [cfl X] [kappa4 X|default]
 *                              [kappa2 X|default] [kappaj X|default] [sensor X|default]
 *                              [sensor_form peak|difference] [angmom yes|no] [dstrain X|none|default]
 *                              [body gx gy gz]
 * (body: a body force per unit mass, e.g. gravity, added to every evaluation; dstrain: the largest
 * strain increment of one step, dt |sym(dF/dt F^-1)| <= X, src/core/step_limit.h)
 *
 * The stage updates are the core's (src/core/schemes.h, docs/theory.md (50)-(52)):
 * rk2    TVD-RK2 (Heun), the seed's scheme; two evaluations per step
 * rk3    SSP-RK3; three evaluations per step; stable without dissipation
 * verlet leapfrog / velocity Verlet (kick-drift-kick, F drifted with x); one evaluation per
 *        step: the classical baseline's integrator
 * The energy-stable fourth-order JST dissipation D4 = -kappa4 c_p hmin^3 L*(rho0 L v)
 * (docs/theory.md (30)-(31)) is on by default for formulation pF (kappaj adds the same operator on J,
 * off by default, (32b)), and the angular-momentum projection
 * (src/core/projection.h) for pF bodies of objective materials without mirror planes.
 *
 * One step of rk2: initial_integrate saves U^n and makes U1 = U^n + dt R(U^n) with the R(U^n)
 * held from the end of the previous step; verlet's pair->compute() gives R(U1), pre_reverse
 * projects it and LAMMPS's force fixes add theirs (post_force); final_integrate makes
 * U^{n+1} = (U^n + U1 + dt R(U1))/2 and evaluates R(U^{n+1}) itself, with the projection and the
 * force fixes in the same order: every stage of every scheme sees the force fixes. */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_INTEGRATE_H
#define PFSPH_FIX_PFSPH_INTEGRATE_H

#include "fix.h"

#include "exact_sum.h"
#include "defaults.h"
#include "jst.h"
#include "projection.h"
#include "schemes.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixPfsphIntegrate : public Fix {
 public:
  FixPfsphIntegrate(class LAMMPS *, int, char **);
  ~FixPfsphIntegrate() override;
  int setmask() override;
  void init() override;
  void setup_pre_reverse(int, int) override;
  void setup(int) override;
  void pre_reverse(int, int) override;
  void initial_integrate(int) override;
  void final_integrate() override;
  void end_of_step() override;
  void reset_dt() override;
  double compute_scalar() override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  void post_run() override;
  // the leapfrog's force of the last step, kept across runs and in restart files (per atom)
  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;    // (find_bodies' labels)
  void unpack_forward_comm(int, int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;

  // the energy balance since the first run (docs/theory.md (27)), global: [0] work of the body
  // force, [1] work of the prescribed velocities, [2] work of the angular-momentum projection,
  // [3] energy removed by D4, [4] energy removed by D2, [5] the energy E0 of the first setup,
  // [6] the leapfrog's shadow correction of the current kinetic energy (0 for rk2, rk3),
  // [7] the energy put in between runs and the work of LAMMPS's force fixes
  void balance(double *out);
  double shadow_correction();

 private:
  // the keywords and their defaults (one place; kappa4 and kappa2 'default' depend on the
  // formulation, see init())
  struct Settings {
    int scheme = -1;    // -1: the default of the formulation
    double cfl = 0.0;
    bool cfl_set = false;
    double kappa4 = 0.0, kappa2 = 0.0;
    bool kappa4_set = false, kappa2_set = false;
    double kappaj = 0.0;     // the volumetric D4 (0: off)
    int sensor_form = -1;    // -1: the default of the scheme
    double sensor = 0.0;     // 0: the default of the form
    int angmom = -1;         // -1: the default of the formulation
    double dstrain = 0.0;    // the deformation-rate limit of the step (0: none)
    bool dstrain_set = false;
    double body[3] = {0.0, 0.0, 0.0};
  };
  Settings settings_;
  pfsph::jst::Settings jst_;              // in use
  int scheme_ = pfsph::scheme::VERLET;    // in use
  double cfl_ = 0.0;                      // in use (the default of the scheme or the keyword)
  double max_cfl_ = 0.0;                  // the largest stable cfl of this body (setup)
  double y1_ = 0.0;                       // dt omega_max per unit cfl
  int angmom_ = 0;
  bool told_periodic_ = false;    // the projection-off message for a periodically connected body was given
  int dim_ = 3;
  int dt_mode_cfl = -1;
  double dt_stable = 0.0;    // the cfl time step

  // the deformation-rate limit of the step (fix_pfsph_integrate_step.cpp): dt = min(dt_base_,
  // dstrain_ / the largest rate of deformation), set at the end of every step for the next
  double dstrain_ = 0.0;      // in use (0: no limit)
  double dt_base_ = 0.0;      // the step without the limit (cfl's, or the user's timestep)
  double *rate_ = nullptr;    // per atom: its rate of deformation at the end of step rates_step_
  bigint rates_step_ = -1;
  double rate_max_ = 0.0;       // the largest of them (global; fix vector [6])
  bigint limited_steps_ = 0;    // steps of this run taken below dt_base_
  double dt_least_ = 0.0;       // the smallest step of this run
  bigint dt_least_step_ = -1;
  double strain_peak_ = 0.0;    // the largest dt |d| of this run's steps
  bigint strain_peak_step_ = -1;
  double dt_next_ = 0.0;                      // the step the limit gives the next step (0: the base step)
  double restored_step_[2] = {-1.0, -1.0};    // read_restart: the base step and the last step
  bool restored_checked_ = false;
  double rates(bool kept);         // the largest rate of the owned particles (global)
  void limit_step(double rate);    // the next step, from the rate at the end of this one
  void take_limited_step();        // at the start of a step: the step limit_step chose
  void limit_step_at_setup(bool kept);
  void take_restored_step();
  void change_timestep(double dt, bigint from);
  [[noreturn]] void crushed(double rate, double dt);
  void report_step_limit();

  class PairPfsph *pair = nullptr;
  class FixPfsphState *state = nullptr;
  std::vector<class FixPfsphVelocity *> bcs;
  double **lever = nullptr;    // lever arms of the last projection
  int nmax_lever = 0;
  double **vstage = nullptr;    // rk3: the stage-1 velocity, within one final_integrate
  int nmax_stage = 0;
  std::vector<pfsph::ExactSum> projection_sums;    // their exact global sums, one set per body
  std::vector<int64_t> limb_sums, limb_send;

  // the energy bookkeeping: rank-local integrals of the powers since the first run, with the
  // quadrature weights of the scheme's stages
  struct Works {
    double body = 0.0, bc = 0.0, proj = 0.0, d4 = 0.0, d2 = 0.0;
    double input = 0.0;    // energy put in between runs (velocity, set, displace_atoms, Python)
    double fixes = 0.0;    // work of LAMMPS's force fixes (addforce, gravity, walls, springs, ...)
  };
  Works works_;
  static constexpr int kWorks = 7;
  void sum_works(double *all) const;
  double proj_power_ = 0.0;            // rank-local power of the last projection's correction
  double proj_seconds_ = 0.0;          // wall time of the projections of this run (logged at its end)
  double loop_start_ = -1.0;           // wall clock at the run's first step
  bigint proj_calls_ = 0;              // projections of this run (its global sums)
  bool have_volume_sum_ = false;       // the exact sums of the volumes, taken at the first projection of a run
  std::vector<double> volume_sums_;    // (per body)
  // the bodies (fix_pfsph_integrate_bodies.cpp): the parts of the particles that no chain of
  // bonds joins, each with its own momentum and angular momentum, which the projection keeps
  // body by body; labelled by the smallest particle ID in each, found at every set-up
  void find_bodies();
  int nbodies_ = 1;
  std::vector<tagint> body_ids_;    // the bodies' labels, ascending (the same on every rank)
  std::string bodies_line_;         // the log line last printed about the bodies (find_bodies)
  bigint run_first_ = -1;           // the first step of the run start_step last saw
  void start_step();
  uint64_t owned_signature() const;
  uint64_t owned_at_end_ = 0;      // owned_signature() at the end of the last run
  double *body_ = nullptr;         // per atom: the index of its body (owned particles; moves with them)
  std::vector<double> label_;      // find_bodies' labels of the owned and ghost particles
  std::vector<int> body_order_;    // the owned particles grouped by body (projections of several)
  std::vector<int> body_start_;    // where each body's particles begin in it (nbodies_ + 1)
  long grouped_epoch_ = -1;        // the state's bond epoch of that grouping (-1: none)
  void group_by_body();
  void report_communication() const;
  double fix_power_ = 0.0;    // rank-local power of the force fixes at the last evaluation
  // the same and its integral without the mirror-plane shares (their own energies count every
  // particle fully), rank-local, since this object was made
  double fix_power_full_ = 0.0, fix_work_full_ = 0.0;
  void measure_fix_power(double factor = 1.0);
  void book_fix_work(double w);
  bool have_e0_ = false;
  double E0_ = 0.0, KEc0_ = 0.0;    // global: the energy and the prescribed kinetic energy at the first setup
  bool warned_ = false;             // the energy-creation warning of this run was given
  bool warned_fixes_ = false;       // the force fixes' work warning of this run was given
  double E_last_ = 0.0;             // global energy at the step step_last_ (an energy step or a setup)
  double shadow_last_ = 0.0;        // its shadow_correction() part
  bigint step_last_ = -1;
  void count_input_between_runs();
  bool setup_energy_pending_ = false;
  void settle_setup_energy();
  // the leapfrog's end-of-step force f^n is a function of v^(n-1/2) (D4, D2, the F drift), not of
  // the state at step n: a run that continues (run after run, read_restart) takes it back
  // instead of re-evaluating, so that it continues the trajectory bit for bit.  With force fixes
  // it holds the body's own (projected) force of every evaluation, which tells their part from it.
  double **fkeep = nullptr;
  bigint fkeep_step_ = -1;     // the step of the kept forces (-1: none)
  uint64_t fkeep_hash_ = 0;    // state_hash() when they were kept
  uint64_t state_hash();
  bool restore_kept_force();
  std::string last_summary_;    // the settings line last printed
  // the stage's powers times weight dt into the works, the prescribed velocities' reaction with
  // reaction_share of that (the leapfrog books its other half after the first kick)
  void accumulate(double weight, double reaction_share = 1.0);
  void book_reaction_work(double w);
  double prescribed_ke();
  double energy_now(double *shadow = nullptr);
  void check_balance();
  void check_fix_work();

  double parse_number(const std::string &key, const std::string &val, const char *what);
  void parse_coefficient(const std::string &key, const std::string &val, double &value, bool &set);
  void apply_bc();
  bool end_of_step_energy() const;
  void evaluate_stage(bool energy, int lever = AT_X);
  bool have_force_fixes_ = false;    // LAMMPS fixes that add forces (post_force) are defined
  std::vector<class Fix *> force_fixes_;
  bool fix_energies_known_ = false;                     // all of them report a potential energy (compute_scalar)
  double fix_work_ref_ = 0.0, fix_energy_ref_ = 0.0;    // at this run's set-up (global)
  double fix_scale_ = 0.0;                              // the largest |work| or |drop| of the run so far
  double fix_energy();
  double fix_work_unshared() const;
  void keep_internal_force();
  // the projection's lever arms: the current positions, rk2's end-of-step position (docs/theory.md
  // (48)), rk3's end-of-step position with the torque target of its exact step ((49b))
  enum { AT_X, RK2_END, RK3_LAST };
  void project(int mode);
  template <int D> void project_t(int mode);
  bool rk3_exact_ = false;
  void set_timestep();
  void check_stability();
  double d2_margin(double alpha, double x4) const;
  pfsph::scheme::Arrays arrays();
};

}    // namespace LAMMPS_NS
#endif
#endif
