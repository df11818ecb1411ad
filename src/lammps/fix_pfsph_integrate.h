/* pfsph -- fix pfsph/integrate: time integration of (p, F, x) inside run_style verlet.
 *
 *   fix ID all pfsph/integrate [scheme rk2|rk3|verlet] [cfl X] [kappa4 X|default]
 *                              [kappa2 X|default] [sensor X|default] [angmom yes|no]
 *                              [body gx gy gz]
 * (body: a body force per unit mass, e.g. gravity, added to every evaluation)
 *
 * rk2    TVD-RK2 (Heun), the seed's scheme (formulation.md §5); two evaluations per step
 * rk3    SSP-RK3; three evaluations per step; stable without dissipation
 * verlet leapfrog / velocity Verlet (kick-drift-kick, F drifted with x); one evaluation per
 *        step: the classical baseline's integrator
 * The energy-stable fourth-order JST dissipation D4 = -kappa4 c_p hmin^3 L*(rho0 L v)
 * (formulation.md §C2) is on by default for formulation pF.
 *
 * One step of rk2 (design.md §4): initial_integrate saves U^n and makes U* = U^n + dt R(U^n)
 * with the R(U^n) held from the end of the previous step; verlet's pair->compute() gives R(U*);
 * final_integrate makes U^{n+1} = (U^n + U* + dt R(U*))/2 and evaluates R(U^{n+1}) itself. */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_INTEGRATE_H
#define PFSPH_FIX_PFSPH_INTEGRATE_H

#include "fix.h"

#include "exact_sum.h"

#include <vector>

namespace LAMMPS_NS {

class FixPfsphIntegrate : public Fix {
 public:
  enum Scheme { RK2 = 0, RK3 = 1, VERLET = 2 };

  FixPfsphIntegrate(class LAMMPS *, int, char **);
  ~FixPfsphIntegrate() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void initial_integrate(int) override;
  void final_integrate() override;
  void reset_dt() override;
  double compute_scalar() override;
  double compute_vector(int) override;

  int scheme = RK2;
  double cfl = 0.3;
  double kappa4 = 0.0;
  double kappa2 = 0.0;
  double sensor = 0.015;   // D2 switch eps = min(1, (theta / sensor)^2), kSensorDefault
  int angmom = 0;
  double dt_stable = 0.0;     // the cfl time step
  double body[3] = {0.0, 0.0, 0.0};

 private:
  class PairPfsph *pair = nullptr;
  class FixPfsphState *state = nullptr;
  std::vector<class FixPfsphVelocity *> bcs;
  int cfl_set = 0, kappa4_set = 0, kappa2_set = 0, dt_mode_cfl = -1, angmom_user = -1;
  double **lever = nullptr;    // lever arms of the last projection
  int nmax_lever = 0;
  static constexpr int kProjectionTerms = 16;
  std::vector<double> terms;   // the projection's per-particle terms
  pfsph::ExactSum projection_sums{kProjectionTerms};    // their exact global sums
  void project(bool end_of_step);
  int dim = 3;
  double **vstage = nullptr;   // rk3: the stage-1 velocity, within one final_integrate
  int nmax_stage = 0;

  void apply_bc();
  void evaluate_end_of_step();
  static double max_cfl(int scheme);
};

}    // namespace LAMMPS_NS
#endif
#endif
