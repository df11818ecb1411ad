/* pfsph core -- the deformation-rate limit of the time step (docs/theory.md §8, "The step under
 * large deformation").  The Courant step dt = cfl h / c_p is the one of the undeformed material;
 * where a body is deformed fast (a punch's corner, an impact), one step of it can change F by
 * tens of per cent, and the explicit update of F is then no longer a small step.  The limit
 *   dt <= dstrain / max_a |d_a|,   d_a = sym(dF/dt F^-1)_a   (the rate of deformation; Frobenius norm)
 * bounds the strain increment dt |d| of every particle in one step by dstrain, with the rates of
 * the end of the step before; a step grows by at most kStepGrowth over the one before.  A rigid rotation
 * has d = 0 and does not limit the step.  Every value is a function of the particle's own F and
 * dF/dt, and the largest of them is exact: the limit is the same on any number of ranks and
 * threads. */
#ifndef PFSPH_CORE_STEP_LIMIT_H
#define PFSPH_CORE_STEP_LIMIT_H

#include "operators.h"

#include <algorithm>
#include <cmath>

namespace pfsph {

// |sym(dF F^-1)| of one particle (F and dF as rows of 9); 0 where F is not invertible (the stress
// check stops such a run)
template <int D> inline double deformation_rate(const double *F, const double *dF)
{
  const Mat<D> Fi = load_F<D>(F);
  const double J = Fi.determinant();
  if (!(J > 0.0) || !std::isfinite(J)) return 0.0;
  const Mat<D> l = load_F<D>(dF) * Fi.inverse();
  return (0.5 * (l + l.transpose())).norm();
}

// the rates of the owned particles into rate[i]; returns the largest
template <int D> inline double deformation_rates(int n, const double *const *F, const double *const *dF, double *rate)
{
  double rmax = 0.0;
  for (int i = 0; i < n; i++) {
    rate[i] = deformation_rate<D>(F[i], dF[i]);
    rmax = std::max(rmax, rate[i]);
  }
  return rmax;
}

// a step may be at most this factor longer than the one before: the rate at the end of a step
// is one step behind the motion, and where it swings from step to step (a front, an unstable
// contact) a step taken after a low rate would be much too long
constexpr double kStepGrowth = 1.25;

// the next step for the largest rate at the end of the last one (dt_last: that step): the base
// step, or the one that keeps dt |d| at dstrain, and at most kStepGrowth dt_last
inline double limited_step(double dt_base, double dstrain, double rate, double dt_last)
{
  if (!(dstrain > 0.0)) return dt_base;
  double dt = dt_base;
  if (rate > 0.0 && std::isfinite(rate)) dt = std::min(dt, dstrain / rate);
  if (dt_last > 0.0) dt = std::min(dt, kStepGrowth * dt_last);
  return dt;
}

}    // namespace pfsph
#endif
