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

namespace pfsph {
namespace projection {

  // the per-particle terms of the sums: [0] V, [1-3] V xhat, [4-9] the upper triangle of
  // V (|xhat|^2 I - xhat xhat), [10-12] f - m b, [13-15] xhat x (f - m b)
  constexpr int kTerms = 16;
  constexpr int kUpper[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

  // the terms of one particle (mass m, volume V) and its lever arm (3, zero beyond dim);
  // the lever arm is x, or x + half_dt (v - vn) with end_of_step
  inline void particle_terms(int dim, double V, double m, const double *x, const double *v, const double *vn,
                             const double *f, const double *body, bool end_of_step, double half_dt, double *lever,
                             double *term)
  {
    Eigen::Vector3d xh(0.0, 0.0, 0.0), fi(0.0, 0.0, 0.0);
    for (int a = 0; a < dim; a++) {
      xh[a] = x[a] + (end_of_step ? half_dt * (v[a] - vn[a]) : 0.0);
      fi[a] = f[a] - m * body[a];
    }
    for (int a = 0; a < 3; a++) lever[a] = xh[a];
    const Eigen::Matrix3d K = V * (xh.squaredNorm() * Eigen::Matrix3d::Identity() - xh * xh.transpose());
    const Eigen::Vector3d t = xh.cross(fi);
    term[0] = V;
    for (int a = 0; a < 3; a++) {
      term[1 + a] = V * xh[a];
      term[10 + a] = fi[a];
      term[13 + a] = t[a];
      for (int b = a; b < 3; b++) term[4 + kUpper[a][b]] = K(a, b);
    }
  }

  // the multipliers from the global sums of the terms
  inline void solve(int dim, const double *all, Eigen::Vector3d &lam, Eigen::Vector3d &beta)
  {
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

  // f_a += V_a (lambda x xhat_a + beta) for the first dim components
  inline void correct(int dim, double V, const double *lever, const Eigen::Vector3d &lam, const Eigen::Vector3d &beta,
                      double *f)
  {
    const Eigen::Vector3d xh(lever[0], lever[1], lever[2]);
    const Eigen::Vector3d corr = lam.cross(xh) + beta;
    for (int a = 0; a < dim; a++) f[a] += V * corr[a];
  }

}    // namespace projection
}    // namespace pfsph
#endif
