/* pfsph core -- the explicit time schemes of (p, F, x) (docs/theory.md (50)-(52)).  Each stage
 * update is a loop over the owned particles with U = (v, F, x), R = (f / m, dF/dt, v):
 *   rk2 (TVD-RK2, Heun; the seed paper's scheme)         two evaluations per step
 *     U1 = U^n + dt R(U^n);  U^{n+1} = (U^n + U1 + dt R(U1)) / 2
 *   rk3 (SSP-RK3, Shu-Osher)                             three evaluations per step
 *     U1 = U^n + dt R(U^n);  U2 = 3/4 U^n + 1/4 (U1 + dt R(U1));  U^{n+1} = 1/3 U^n + 2/3 (U2 + dt R(U2))
 *   verlet (leapfrog, kick-drift-kick)                   one evaluation per step
 *     v += dt/2 f/m;  x += dt v;  F += dt dF/dt(v);  [evaluate];  v += dt/2 f/m
 * Positions follow the same combinations with R^x = v; written in terms of the current stage's
 * positions they are the update lines below (x1 = x^n + dt v^n, and so on).  The floating-point
 * order of every update is fixed: results are reproducible bit for bit. */
#ifndef PFSPH_CORE_SCHEMES_H
#define PFSPH_CORE_SCHEMES_H

#include <algorithm>
#include <cmath>
#include <complex>

#define PFSPH_STAGE_LOOP _Pragma("omp parallel for schedule(static) num_threads(nth) if (nth > 1)")

namespace pfsph {
namespace scheme {

  enum Kind { RK2 = 0, RK3 = 1, VERLET = 2 };
  constexpr const char *kNames[] = {"rk2", "rk3", "verlet"};
  // the default Courant number dt c_p / h of each scheme (docs/theory.md (53)); the largest stable
  // one is computed for each body (max_stable_cfl)
  constexpr double kDefaultCfl[] = {0.3, 0.5, 0.75};

  /* Stability (docs/theory.md §8).  A mode of the semi-discrete system has a wave part y = dt omega
   * and a damping part x = dt gamma.  One step multiplies it by
   *   rk2     |1 + z + z^2/2|,   rk3  |1 + z + z^2/2 + z^3/6|,   z = -x + i y
   *   verlet  the spectral radius of [[1, 1], [-y^2, 1 - x - y^2]] (kick-drift-kick, the damping
   *           evaluated at the half-step velocity)
   * With y the fastest wave, x4 the strongest D4 damping and x2 the strongest D2 damping of the
   * body, two families of modes must be stable:
   *   1. waves of relative wavenumber s in (0, 1]: y s with the damping x4 s^4 c(s) + x2 s^2, where
   *      the smooth waves feel D4 fully and the fastest waves only a share kTopCoupling of its
   *      strongest rate, c(s) = 1 - (1 - kTopCoupling) s^8 (the fastest wave and the most damped
   *      mode are different modes of these operators); the long waves give TVD-RK2's minimum D4
   *      (docs/theory.md (55));
   *   2. the most damped mode, on the real axis: x4 + x2 inside the scheme's real interval.
   * kTopCoupling was measured: with it the limits match the bending column's (3969 and 625
   * particles, 0.2 s: leapfrog 0.80-0.82, SSP-RK3 0.85-0.90, TVD-RK2 with kappa4 1/8 0.37-0.40). */
  constexpr double kTopCoupling = 0.14;

  inline double amplification(int kind, double x, double y)
  {
    if (kind == VERLET) {
      // tr^2 - 4 det written as (x + y^2)^2 - 4 y^2, without the cancellation at small x and y
      const double tr = 2.0 - x - y * y, det = 1.0 - x, disc = (x + y * y) * (x + y * y) - 4.0 * y * y;
      if (disc >= 0.0)
        return std::max(std::fabs(0.5 * (tr + std::sqrt(disc))), std::fabs(0.5 * (tr - std::sqrt(disc))));
      return std::sqrt(det);
    }
    const std::complex<double> z(-x, y);
    std::complex<double> a = 1.0 + z + 0.5 * z * z;
    if (kind == RK3) a += z * z * z / 6.0;
    return std::abs(a);
  }

  // every mode stable for the fastest wave y, the strongest D4 damping x4 and D2 damping x2
  inline bool stable(int kind, double y, double x4, double x2)
  {
    constexpr double kTol = 1e-12;
    if (amplification(kind, x4 + x2, 0.0) > 1.0 + kTol) return false;
    constexpr int kModes = 400;
    for (int k = 1; k <= kModes; k++) {
      const double s = (double) k / kModes, s2 = s * s, s4 = s2 * s2;
      const double c = 1.0 - (1.0 - kTopCoupling) * s4 * s4;
      if (amplification(kind, x4 * s4 * c + x2 * s2, y * s) > 1.0 + kTol) return false;
    }
    return true;
  }

  // the largest Courant number at which 'stable' holds, given y, x4 and x2 per unit Courant number
  // (0 if none: TVD-RK2 without enough D4)
  inline double max_stable_cfl(int kind, double y1, double x41, double x21)
  {
    double lo = 0.0, hi = 4.0;
    if (stable(kind, hi * y1, hi * x41, hi * x21)) return hi;
    // the stable set need not start at 0 (RK2 with little D4 is unstable at every cfl): scan
    constexpr int kScan = 400;
    double best = 0.0;
    for (int k = 1; k <= kScan; k++) {
      const double a = hi * k / kScan;
      if (stable(kind, a * y1, a * x41, a * x21)) best = a;
      else if (best > 0.0) break;
    }
    if (best == 0.0) return 0.0;
    lo = best;
    hi = std::min(4.0, best + 4.0 / kScan);
    for (int it = 0; it < 50; it++) {
      const double mid = 0.5 * (lo + hi);
      if (stable(kind, mid * y1, mid * x41, mid * x21)) lo = mid;
      else hi = mid;
    }
    return lo;
  }

  // the owned particles' state and rates (rows of 3 and 9), their masses from vol and rho0(type)
  struct Arrays {
    int n = 0, dim = 3, nth = 1;
    bool pF = true;    // F is a state variable (formulation pF), else it follows from x
    double *const *x = nullptr, *const *v = nullptr, *const *f = nullptr;
    double *const *F = nullptr, *const *dF = nullptr;
    double *const *vn = nullptr, *const *Fn = nullptr;    // U^n
    double *const *v1 = nullptr;                          // rk3: the stage-1 velocity
    const double *vol = nullptr;
    const int *type = nullptr;
    const double *rho0 = nullptr;    // by type
    double mass(int i) const { return vol[i] * rho0[type[i]]; }
  };

  // leapfrog half kick: v += dt/2 f / m
  inline void kick(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++) {
      const double dtm = 0.5 * dt / s.mass(i);
      for (int a = 0; a < s.dim; a++) s.v[i][a] += dtm * s.f[i][a];
    }
  }

  // leapfrog drift of the positions: x += dt v
  inline void drift(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++)
      for (int a = 0; a < s.dim; a++) s.x[i][a] += dt * s.v[i][a];
  }

  // leapfrog drift of F with the rate of the drifted velocities: F += dt dF/dt
  inline void drift_F(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++)
      for (int a = 0; a < 9; a++) s.F[i][a] += dt * s.dF[i][a];
  }

  // rk2 and rk3, first stage: save U^n, U1 = U^n + dt R(U^n)
  inline void first_stage(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++) {
      const double dtm = dt / s.mass(i);
      for (int a = 0; a < s.dim; a++) {
        s.vn[i][a] = s.v[i][a];
        s.x[i][a] += dt * s.v[i][a];
        s.v[i][a] += dtm * s.f[i][a];
      }
      if (s.pF)
        for (int a = 0; a < 9; a++) {
          s.Fn[i][a] = s.F[i][a];
          s.F[i][a] += dt * s.dF[i][a];
        }
    }
  }

  // rk2, second stage: U^{n+1} = (U^n + U1 + dt R(U1)) / 2;  x^{n+1} = x1 + dt/2 (v1 - v^n)
  inline void rk2_final(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++) {
      const double dtm = dt / s.mass(i);
      for (int a = 0; a < s.dim; a++) {
        const double vs = s.v[i][a];
        s.x[i][a] += 0.5 * dt * (vs - s.vn[i][a]);
        s.v[i][a] = 0.5 * (s.vn[i][a] + vs + dtm * s.f[i][a]);
      }
      if (s.pF)
        for (int a = 0; a < 9; a++) s.F[i][a] = 0.5 * (s.Fn[i][a] + s.F[i][a] + dt * s.dF[i][a]);
    }
  }

  // rk3, second stage: U2 = 3/4 U^n + 1/4 (U1 + dt R(U1));  x2 = x1 + dt/4 (v1 - 3 v^n)
  inline void rk3_second(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++) {
      const double dtm = dt / s.mass(i);
      for (int a = 0; a < s.dim; a++) {
        const double v1 = s.v[i][a];
        s.v1[i][a] = v1;
        s.x[i][a] += 0.25 * dt * (v1 - 3.0 * s.vn[i][a]);
        s.v[i][a] = 0.75 * s.vn[i][a] + 0.25 * (v1 + dtm * s.f[i][a]);
      }
      if (s.pF)
        for (int a = 0; a < 9; a++) s.F[i][a] = 0.75 * s.Fn[i][a] + 0.25 * (s.F[i][a] + dt * s.dF[i][a]);
    }
  }

  // rk3, third stage: U^{n+1} = 1/3 U^n + 2/3 (U2 + dt R(U2));  x^{n+1} = x2 - dt (v^n + v1)/12 + 2/3 dt v2
  inline void rk3_final(const Arrays &s, double dt)
  {
    [[maybe_unused]] const int nth = s.nth;
    PFSPH_STAGE_LOOP
    for (int i = 0; i < s.n; i++) {
      const double dtm = dt / s.mass(i);
      for (int a = 0; a < s.dim; a++) {
        const double v2 = s.v[i][a];
        s.x[i][a] += dt * (2.0 * v2 / 3.0 - (s.vn[i][a] + s.v1[i][a]) / 12.0);
        s.v[i][a] = s.vn[i][a] / 3.0 + 2.0 / 3.0 * (v2 + dtm * s.f[i][a]);
      }
      if (s.pF)
        for (int a = 0; a < 9; a++) s.F[i][a] = s.Fn[i][a] / 3.0 + 2.0 / 3.0 * (s.F[i][a] + dt * s.dF[i][a]);
    }
  }

}    // namespace scheme
}    // namespace pfsph
#endif
