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
};

// the default scheme of each formulation
inline int default_scheme(bool pF)
{
  (void) pF;
  return scheme::VERLET;
}

inline Defaults defaults(bool pF, int kind)
{
  if (!pF) return {scheme::kDefaultCfl[kind], 0.0, 0.0, jst::DIFFERENCE, jst::kSensorDifferenceDefault};
  switch (kind) {
    case scheme::RK2: return {scheme::kDefaultCfl[kind], 1.0 / 8.0, 1.0, jst::PEAK, jst::kSensorDefault};
    case scheme::RK3:
      return {scheme::kDefaultCfl[kind], 1.0 / 32.0, 0.3, jst::DIFFERENCE, jst::kSensorDifferenceDefault};
    default: return {scheme::kDefaultCfl[kind], 1.0 / 32.0, 0.3, jst::DIFFERENCE, jst::kSensorDifferenceDefault};
  }
}

}    // namespace pfsph
#endif
