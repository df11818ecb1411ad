/* pfsph core -- the angular-momentum projection of the momentum residual (docs/theory.md (44)-(47)).
 *
 *   R~_a = R_a + lambda x xhat_a + beta
 * the V-weighted least change of the residual that gives it the external force and torque (here
 * the body force's; internal forces and JST must exert none).  With the sums over the body
 *   M = sum V,  c = sum V xhat,  K = sum V (|xhat|^2 I - xhat xhat),
 *   dF = -sum (f - m b),  dT = -sum xhat x (f - m b)
 * the multipliers solve (K + [c]x [c]x / M) lambda = dT - [c]x dF / M,  beta = (dF + [c]x lambda) / M;
 * in 2D only lambda_z couples to the in-plane residual, in 1D only beta exists.  The lever arm
 * xhat is the position at which the stage's residual acts (docs/theory.md (48)): x at the start of a step,
 * the end-of-step position x + dt/2 (v - v^n) in the second TVD-RK2 stage. */
#ifndef PFSPH_CORE_PROJECTION_H
#define PFSPH_CORE_PROJECTION_H

#include <Eigen/Dense>

#include <cmath>

namespace pfsph {
namespace projection {

  // the per-particle terms of the sums: [0] V, [1-3] V xhat, [4-9] the upper triangle of
  // V (|xhat|^2 I - xhat xhat), [10-12] f - m b, [13-15] xhat x (f - m b)
  constexpr int kTerms = 16;
  constexpr int kUpper[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

  // the terms solve() reads in dimension dim (the rest are zero there): in 1D M and the force,
  // in 2D M, c_x, c_y, K_zz, the in-plane force and the z torque, in 3D all of them
  constexpr int kUsed1[] = {0, 10};
  constexpr int kUsed2[] = {0, 1, 2, 9, 10, 11, 15};
  constexpr int kUsed3[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  constexpr int used_count(int dim)
  {
    return dim == 1 ? 2 : (dim == 2 ? 7 : kTerms);
  }
  inline const int *used_terms(int dim)
  {
    return dim == 1 ? kUsed1 : (dim == 2 ? kUsed2 : kUsed3);
  }

  // The roundings of these expressions are written out: fused(a, b, c) is a b + c with one
  // rounding where the build has a fused multiply-add (the x86-64-v3 copy; docs/install.md) and
  // with two where it has none, rounded(p) keeps a product rounded before it is added.  So
  // they do not depend on what the compiler makes of the code around them (it contracts a b + c
  // where it can, and where it does depends on inlining); they are the ones the compiler chose
  // when this code was first written, so the trajectories kept their bits.
  [[gnu::always_inline]] inline double fused(double a, double b, double c)
  {
#ifdef __FMA__
    return std::fma(a, b, c);
#else
    return a * b + c;
#endif
  }
  [[gnu::always_inline]] inline double rounded(double p)
  {
    asm("" : "+x"(p));
    return p;
  }

  // x0^2 + x1^2 with both squares rounded before they are added
  [[gnu::always_inline]] inline double pairwise_squares(double x0, double x1)
  {
    return rounded(x0 * x0) + rounded(x1 * x1);
  }

  // the terms of one particle (mass m, volume V) at the lever arm xh (3, zero beyond dim), the
  // used_count(dim) of them that dimension needs, in the order of used_terms(dim); with t_share,
  // the particle's share of a torque target: the projected residual then has the torque sum
  // t_share instead of zero.
  [[gnu::always_inline]] inline void terms_at(int dim, double V, double m, const double *xh, const double *f,
                                              const double *body, const double *t_share, double *term)
  {
    const double x0 = xh[0], x1 = xh[1], x2 = xh[2];
    term[0] = V;
    if (dim == 1) {
      term[1] = fused(-m, body[0], f[0]);
      return;
    }
    if (dim == 2) {
      const double fx = fused(-m, body[0], f[0]), fy = fused(-m, body[1], f[1]);
      const double t = fused(x0, fy, -rounded(x1 * fx));
      term[1] = V * x0;
      term[2] = V * x1;
      term[3] = V * fused(x0, x0, rounded(x1 * x1));
      term[4] = fx;
      term[5] = fy;
      term[6] = t_share ? t - t_share[2] : t;
      return;
    }
    // M, c = V x, K = V (|x|^2 I - x x^T) (its upper triangle), f - m b and x cross (f - m b)
    const double fi[3] = {fused(-m, body[0], f[0]), fused(-m, body[1], f[1]), fused(-m, body[2], f[2])};
    const double n = fused(x2, x2, pairwise_squares(x0, x1));
    const double n0 = rounded(n * 0.0);    // the off-diagonal of |x|^2 I, as the matrix expression has it
    const double t[3] = {fused(x1, fi[2], -rounded(x2 * fi[1])), fused(x2, fi[0], -rounded(x0 * fi[2])),
                         fused(x0, fi[1], -rounded(x1 * fi[0]))};
    term[1] = V * x0;
    term[2] = V * x1;
    term[3] = V * x2;
    term[4] = V * fused(-x0, x0, n);
    term[5] = V * fused(-x0, x1, n0);
    term[6] = V * fused(-x0, x2, n0);
    term[7] = V * fused(-x1, x1, n);
    term[8] = V * fused(-x1, x2, n0);
    term[9] = V * fused(-x2, x2, n);
    for (int a = 0; a < 3; a++) {
      term[10 + a] = fi[a];
      term[13 + a] = t_share ? t[a] - t_share[a] : t[a];
    }
  }

  // the lever arm x + dt/2 (v - v^n) (its third component's product rounded) or x + 0, zero
  // beyond dim
  [[gnu::always_inline]] inline void lever_arm(int dim, const double *x, const double *v, const double *vn,
                                               bool end_of_step, double half_dt, double *xh)
  {
    for (int a = 0; a < 3; a++)
      xh[a] = a >= dim       ? 0.0
              : !end_of_step ? x[a] + 0.0
              : a < 2        ? fused(half_dt, v[a] - vn[a], x[a])
                             : x[a] + rounded(half_dt * (v[a] - vn[a]));
  }

  // the terms of one particle and its lever arm (3, zero beyond dim); the lever arm is x, or
  // x + half_dt (v - vn) with end_of_step
  [[gnu::always_inline]] inline void particle_terms(int dim, double V, double m, const double *x, const double *v,
                                                    const double *vn, const double *f, const double *body,
                                                    bool end_of_step, double half_dt, double *lever, double *term)
  {
    double xh[3];
    lever_arm(dim, x, v, vn, end_of_step, half_dt, xh);
    for (int a = 0; a < 3; a++) lever[a] = xh[a];
    terms_at(dim, V, m, xh, f, body, nullptr, term);
  }

  // rk3's last stage (docs/theory.md (49b)): the residual R(U2) at the end-of-step lever arm
  // x^{n+1} = x2 + dt (2/3 v2 - (v^n + v1)/12), with the torque target that makes the step keep
  // A = sum m x x v exactly: sum x^{n+1} x R(U2) = 3/(2 dt) (A^n - sum m x^{n+1} x (v^n/3 + 2/3 v2)),
  // x^n = x2 - dt (v^n + v1)/4.  Exact when nothing else (body force, force fixes, prescribed
  // velocities) changes A.
  inline void rk3_last_stage_terms(int dim, double V, double m, const double *x2, const double *v2, const double *vn,
                                   const double *v1, const double *f, const double *body, double dt, double *lever,
                                   double *term)
  {
    double xh[3] = {0.0, 0.0, 0.0}, xn[3] = {0.0, 0.0, 0.0}, w[3] = {0.0, 0.0, 0.0}, u[3] = {0.0, 0.0, 0.0};
    for (int a = 0; a < dim; a++) {
      xh[a] = fused(dt, 2.0 * v2[a] / 3.0 - (vn[a] + v1[a]) / 12.0, x2[a]);
      xn[a] = fused(-(0.25 * dt), vn[a] + v1[a], x2[a]);
      u[a] = vn[a];
      w[a] = fused(2.0 / 3.0, v2[a], vn[a] / 3.0);
    }
    for (int a = 0; a < 3; a++) lever[a] = xh[a];
    // xn x u - xh x w (the first two components with the second product fused, the third with
    // the first, as the vectorised Eigen expression had them)
    const double c[3] = {fused(-xn[2], u[1], rounded(xn[1] * u[2])), fused(-xn[0], u[2], rounded(xn[2] * u[0])),
                         fused(xn[0], u[1], -rounded(xn[1] * u[0]))};
    const double d[3] = {fused(-xh[2], w[1], rounded(xh[1] * w[2])), fused(-xh[0], w[2], rounded(xh[2] * w[0])),
                         fused(xh[0], w[1], -rounded(xh[1] * w[0]))};
    const double k = 1.5 * m / dt;    // (the share kept rounded: terms_at subtracts it from the torque)
    const double t_share[3] = {rounded(k * (c[0] - d[0])), rounded(k * (c[1] - d[1])), rounded(k * (c[2] - d[2]))};
    terms_at(dim, V, m, xh, f, body, t_share, term);
  }

  // the multipliers from the global sums of the terms (used_count(dim) of them)
  inline void solve(int dim, const double *sums, Eigen::Vector3d &lam, Eigen::Vector3d &beta)
  {
    double all[kTerms] = {};
    for (int k = 0; k < used_count(dim); k++) all[used_terms(dim)[k]] = sums[k];
    const double M = all[0];
    const Eigen::Vector3d c(all[1], all[2], all[3]);
    const Eigen::Vector3d dF = -Eigen::Vector3d(all[10], all[11], all[12]);
    const Eigen::Vector3d dT = -Eigen::Vector3d(all[13], all[14], all[15]);
    lam = Eigen::Vector3d::Zero();
    if (dim > 1) {
      Eigen::Matrix3d K;
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) K(a, b) = all[4 + kUpper[a][b]];
      Eigen::Matrix3d cx;
      cx << 0, -c[2], c[1], c[2], 0, -c[0], -c[1], c[0], 0;
      // the inertia about the centroid; in 2D only its z block couples to the in-plane residual
      Eigen::Matrix3d A = K + cx * cx / M;
      const Eigen::Vector3d rhs = dT - cx * dF / M;
      if (dim == 2) {
        lam[2] = rhs[2] / A(2, 2);
      } else {
        lam = A.ldlt().solve(rhs);
      }
      beta = (dF + cx * lam) / M;
    } else {
      beta = dF / M;
    }
  }

  // the multipliers as plain numbers, for loops that store through pointers
  struct Multipliers {
    double lam[3] = {0.0, 0.0, 0.0}, beta[3] = {0.0, 0.0, 0.0};
    Multipliers() = default;
    Multipliers(const Eigen::Vector3d &l, const Eigen::Vector3d &b) : lam{l[0], l[1], l[2]}, beta{b[0], b[1], b[2]} {}
  };

  // f_a += V_a (lambda x xhat_a + beta) for the first dim components
  [[gnu::always_inline]] inline void correct(int dim, double V, const double *lever, const Multipliers &m, double *f)
  {
    // lambda x xhat + beta
    const double *x = lever, *lam = m.lam, *beta = m.beta;
    const double corr[3] = {fused(lam[1], x[2], -rounded(lam[2] * x[1])) + beta[0],
                            fused(lam[2], x[0], -rounded(lam[0] * x[2])) + beta[1],
                            fused(lam[0], x[1], -rounded(lam[1] * x[0])) + beta[2]};
    for (int a = 0; a < dim; a++) f[a] = fused(V, corr[a], f[a]);
  }

}    // namespace projection
}    // namespace pfsph
#endif
