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

#define PFSPH_STAGE_LOOP _Pragma("omp parallel for schedule(static) num_threads(nth) if (nth > 1)")

namespace pfsph {
namespace scheme {

  enum Kind { RK2 = 0, RK3 = 1, VERLET = 2 };
  constexpr const char *kNames[] = {"rk2", "rk3", "verlet"};
  // stability limits of dt c_p / h enforced for each scheme (docs/theory.md (53))
  constexpr double kMaxCfl[] = {0.6, 1.0, 1.0};
  constexpr double kDefaultCfl = 0.3;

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
