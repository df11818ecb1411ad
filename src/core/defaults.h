/* pfsph core -- the defaults of fix pfsph/integrate, per formulation and scheme, in one place
 * (chosen from benchmarks/dissipation.py; docs/choosing_settings.md says what they cost and buy). */
#ifndef PFSPH_CORE_DEFAULTS_H
#define PFSPH_CORE_DEFAULTS_H

#include "jst.h"
#include "schemes.h"

namespace pfsph {

struct Defaults {
  double cfl;
  double kappa4, kappa2;
  int sensor_form;
  double sensor;
  double dstrain;    // the deformation-rate limit of the step (0: none; step_limit.h)
};

// the default scheme of each formulation
inline int default_scheme(bool pF)
{
  (void) pF;
  return scheme::VERLET;
}

// D2's coefficient and sensor threshold with the leapfrog: with the curvature test of D2's bonds
// (jst::curvature_gate), kappa2 3 and the threshold 0.085 keep the rod's front overshoot at 6.5-8.7 %
// from 200 to 400 particles and D2 off at the smooth pressure extrema of the 17^3 cube (orders
// >= 1.9), and leave the smooth cases (bending, twisting, spinning) as they were, where the sensor
// keeps D2 off (docs/choosing_settings.md)
constexpr double kLeapfrogKappa2 = 3.0;
constexpr double kLeapfrogSensor = 0.085;
// D2's coefficient with rk3 (its study candidate; not re-tuned with the leapfrog's)
constexpr double kRk3Kappa2 = 0.3;
// the largest strain increment of one step (formulation pF; 0: no deformation-rate limit)
constexpr double kDefaultDstrain = 0.2;

inline Defaults defaults(bool pF, int kind)
{
  if (!pF) return {scheme::kDefaultCfl[kind], 0.0, 0.0, jst::DIFFERENCE, jst::kSensorDifferenceDefault, 0.0};
  switch (kind) {
    case scheme::RK2:
      return {scheme::kDefaultCfl[kind], 1.0 / 8.0, 1.0, jst::PEAK, jst::kSensorDefault, kDefaultDstrain};
    case scheme::RK3:
      return {scheme::kDefaultCfl[kind],     1.0 / 32.0,     kRk3Kappa2, jst::DIFFERENCE,
              jst::kSensorDifferenceDefault, kDefaultDstrain};
    default:
      return {scheme::kDefaultCfl[kind], 1.0 / 32.0,      kLeapfrogKappa2,
              jst::DIFFERENCE,           kLeapfrogSensor, kDefaultDstrain};
  }
}

}    // namespace pfsph
#endif
