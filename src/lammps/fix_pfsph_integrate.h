/* pfsph -- fix pfsph/integrate: time integration of (p, F, x) inside run_style verlet.
 *
 *   fix ID all pfsph/integrate [scheme rk2|rk3|verlet] [cfl X] [kappa4 X|default]
 *                              [kappa2 X|default] [sensor X|default] [angmom yes|no]
 *                              [body gx gy gz]
 * (body: a body force per unit mass, e.g. gravity, added to every evaluation)
 *
 * The stage updates are the core's (src/core/schemes.h, docs/theory.md (50)-(52)):
 * rk2    TVD-RK2 (Heun), the seed's scheme; two evaluations per step
 * rk3    SSP-RK3; three evaluations per step; stable without dissipation
 * verlet leapfrog / velocity Verlet (kick-drift-kick, F drifted with x); one evaluation per
 *        step: the classical baseline's integrator
 * The energy-stable fourth-order JST dissipation D4 = -kappa4 c_p hmin^3 L*(rho0 L v)
 * (docs/theory.md (30)-(31)) is on by default for formulation pF, and the angular-momentum projection
 * (src/core/projection.h) for pF bodies of objective materials without mirror planes.
 *
 * One step of rk2: initial_integrate saves U^n and makes U1 = U^n + dt R(U^n) with the R(U^n)
 * held from the end of the previous step; verlet's pair->compute() gives R(U1); final_integrate
 * makes U^{n+1} = (U^n + U1 + dt R(U1))/2 and evaluates R(U^{n+1}) itself. */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_INTEGRATE_H
#define PFSPH_FIX_PFSPH_INTEGRATE_H

#include "fix.h"

#include "exact_sum.h"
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
  void setup(int) override;
  void initial_integrate(int) override;
  void final_integrate() override;
  void reset_dt() override;
  double compute_scalar() override;
  double compute_vector(int) override;

 private:
  // the keywords and their defaults (one place; kappa4 and kappa2 'default' depend on the
  // formulation, see init())
  struct Settings {
    int scheme = pfsph::scheme::RK2;
    double cfl = pfsph::scheme::kDefaultCfl;
    bool cfl_set = false;
    double kappa4 = 0.0, kappa2 = 0.0;
    bool kappa4_set = false, kappa2_set = false;
    double sensor = pfsph::jst::kSensorDefault;
    int angmom = -1;    // -1: the default of the formulation
    double body[3] = {0.0, 0.0, 0.0};
  };
  Settings settings_;
  double kappa4_ = 0.0, kappa2_ = 0.0;    // in use
  int angmom_ = 0;
  int dim_ = 3;
  int dt_mode_cfl = -1;
  double dt_stable = 0.0;    // the cfl time step

  class PairPfsph *pair = nullptr;
  class FixPfsphState *state = nullptr;
  std::vector<class FixPfsphVelocity *> bcs;
  double **lever = nullptr;    // lever arms of the last projection
  int nmax_lever = 0;
  double **vstage = nullptr;    // rk3: the stage-1 velocity, within one final_integrate
  int nmax_stage = 0;
  std::vector<double> terms;                                     // the projection's per-particle terms
  pfsph::ExactSum projection_sums{pfsph::projection::kTerms};    // their exact global sums
  std::vector<int64_t> limb_sums;

  void parse_coefficient(const std::string &key, const std::string &val, double &value, bool &set);
  void apply_bc();
  void evaluate_end_of_step();
  void project(bool end_of_step);
  void set_timestep();
  void check_d4_bound();
  pfsph::scheme::Arrays arrays();
};

}    // namespace LAMMPS_NS
#endif
#endif
