/* pfsph -- fix pfsph/traction: a surface load on a group of boundary particles, through the
 * boundary flux of the momentum equation (docs/theory.md (65b)).
 *
 *   fix ID group pfsph/traction traction tx ty tz     (nominal traction: force per unit reference area)
 *   fix ID group pfsph/traction pressure p            (dead pressure on the reference normal)
 *
 * Each value is a number or v_name of an equal-style variable (evaluated at every evaluation).
 * The discrete area vector of particle a, from the reference bonds,
 *   (N A)_a = -V_a sum_b (V_b G_ab - V_b T G_b'a),
 * is what a uniform stress P pulls on: the residual of a uniform state is -P (N A)_a on every
 * particle (zero inside), so the forces P (N A)_a hold it exactly.  pressure p applies
 * -p (N A)_a (P = -p I, any shape); traction t applies t (N . (N A)_a) with N the unit normal of the
 * group's summed area vector (P = t (x) N, one flat face).  The group must hold the particles
 * within the kernel support of the loaded face (three rows at hratio 1.3), where the area
 * vectors live.  A LAMMPS post_force fix: fix pfsph/integrate applies it at every stage. */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_TRACTION_H
#define PFSPH_FIX_PFSPH_TRACTION_H

#include "fix.h"

#include "exact_sum.h"
#include "operators.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixPfsphTraction : public Fix {
 public:
  FixPfsphTraction(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  double compute_scalar() override;
  double compute_vector(int) override;

 private:
  bool pressure_ = false;
  int nvalues_ = 3;
  std::string varname_[3];
  double constant_[3] = {0.0, 0.0, 0.0};
  int ivar_[3] = {-1, -1, -1};
  class PairPfsph *pair_ = nullptr;
  class FixPfsphState *state_ = nullptr;
  double energy_ = 0.0;                  // -sum f . u of the last call (global)
  double total_[3] = {0.0, 0.0, 0.0};    // the load's total force (global)
  double area_ = 0.0;                    // the loaded area: |sum (N A)| (traction) or sum |(N A)| (pressure)
  std::vector<double> na_;          // this call's area vectors of the owned particles (3 each, 0 outside the group)
  std::vector<double> terms_;       // the group's area vectors and their magnitudes (4 each), to be summed
  pfsph::ExactSum area_sums_{4};    // their exact sums (its buffers kept between calls)
  std::vector<int64_t> limbs_;
  void area_vector(const pfsph::BondStreams &b, int i, double *na) const;
  bool checked_depth_ = false;
  void check_depth(const double *all, double amag);
};

}    // namespace LAMMPS_NS
#endif
#endif
