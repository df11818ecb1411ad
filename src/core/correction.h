/* pfsph core -- the corrected kernel operators, computed once in the reference configuration.
 *
 * For a particle a with the neighbours b inside the support (each the partner itself or a
 * mirror image, with its reference position X_b and volume V_b):
 *   mixed correction (docs/theory.md (11)-(13)): S_a = sum_b V_b W_ab (self included),
 *     gamma_a = grad S_a / S_a, gbar_ab = (grad W_ab - W_ab gamma_a) / S_a;
 *   gradient-only correction: gamma_a = 0, S_a = 1.
 *   L_a = [sum_b V_b gbar_ab (x) (X_b - X_a)]^-1,   G_ab = L_a gbar_ab                (docs/theory.md (13), (15))
 *   corrected Laplacian (docs/theory.md (17)-(18)): beta_a = sum_b V_b lap W_ab (X_b - X_a),
 *     q_a = sum_b V_b |X_ab|^2/2 G_ab,
 *     gamma_L = (1/D) sum_b V_b lap W_ab (|X_ab|^2/2 - q_a . (X_b - X_a)),
 *     Lambda_ab = (lap W_ab - beta_a . G_ab) / gamma_L
 * The moment matrix is dimensionless (the identity on a full lattice); it is accepted only when
 * its smallest singular value passes both guards below, and a failure is reported, never zeroed
 * silently. */
#ifndef PFSPH_CORE_CORRECTION_H
#define PFSPH_CORE_CORRECTION_H

#include "kernel.h"
#include "layout.h"
#include "material.h"
#include "operators.h"

#include <Eigen/Dense>

#include <cmath>
#include <vector>

namespace pfsph {

// reciprocal condition number below which a correction matrix is reported as singular
constexpr double kMinRcond = 1.0e-8;
// smallest singular value accepted for the (dimensionless) moment matrix
constexpr double kMinSingular = 1.0e-6;

// a neighbour inside the support: its reference position (of the image, if it is one) and volume
template <int D> struct Neighbour {
  Vec<D> X;
  double V;
};

// the per-particle correction data; a ghost's copy travels as correction_size(D) doubles
template <int D> struct Correction {
  Mat<D> L = Mat<D>::Zero();
  Vec<D> gamma = Vec<D>::Zero();
  double S = 1.0;
  Vec<D> beta = Vec<D>::Zero();
  double gL = 1.0;
  bool ok = true;    // the moment matrix and gamma_L passed the guards

  void pack(double *row) const
  {
    int m = 0;
    for (int a = 0; a < D; a++)
      for (int b = 0; b < D; b++) row[m++] = L(a, b);
    for (int a = 0; a < D; a++) row[m++] = gamma[a];
    row[m++] = S;
    for (int a = 0; a < D; a++) row[m++] = beta[a];
    row[m++] = gL;
  }
  static Correction unpack(const double *row)
  {
    Correction c;
    int m = 0;
    for (int a = 0; a < D; a++)
      for (int b = 0; b < D; b++) c.L(a, b) = row[m++];
    for (int a = 0; a < D; a++) c.gamma[a] = row[m++];
    c.S = row[m++];
    for (int a = 0; a < D; a++) c.beta[a] = row[m++];
    c.gL = row[m++];
    return c;
  }
};

// the correction of particle a at Xa (volume Va) from its neighbours (self excluded)
template <int D> Correction<D> correct(const WendlandC2 &kernel, const Vec<D> &Xi, double Vi,
                                       const std::vector<Neighbour<D>> &nb, bool mixed)
{
  Correction<D> out;
  // Shepard sum and its gradient (self term included)
  double S = Vi * kernel.eval(0.0).w;
  Vec<D> gradS = Vec<D>::Zero();
  for (const auto &n : nb) {
    const Vec<D> r = Xi - n.X;
    const auto k = kernel.eval(r.norm());
    S += n.V * k.w;
    gradS += n.V * k.dw_r * r;
  }
  const Vec<D> gam = mixed ? Vec<D>(gradS / S) : Vec<D>::Zero();
  const double Sdiv = mixed ? S : 1.0;
  Mat<D> M = Mat<D>::Zero();
  for (const auto &n : nb) {
    const Vec<D> r = Xi - n.X;
    const auto k = kernel.eval(r.norm());
    const Vec<D> gbar = (k.dw_r * r - k.w * gam) / Sdiv;
    M += n.V * gbar * (n.X - Xi).transpose();
  }
  // M is dimensionless (the identity on a full lattice): guard its smallest singular value
  double smin, smax;
  if (D == 1) {
    smin = smax = std::fabs(M(0, 0));
  } else {
    // (GCC 12 sees Eigen's SVD result as maybe uninitialised: a false positive)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    Eigen::JacobiSVD<Mat<D>> svd(M);
    smax = svd.singularValues()[0];
    smin = svd.singularValues()[D - 1];
#pragma GCC diagnostic pop
  }
  Mat<D> L = Mat<D>::Zero();
  if (!(smin > kMinRcond * smax) || !(smin > kMinSingular) || !std::isfinite(smax)) out.ok = false;
  else L = M.inverse();
  // corrected Laplacian data
  Vec<D> beta = Vec<D>::Zero(), q = Vec<D>::Zero();
  for (const auto &n : nb) {
    const Vec<D> r = Xi - n.X;
    const auto k = kernel.eval(r.norm());
    const Vec<D> G = L * ((k.dw_r * r - k.w * gam) / Sdiv);
    beta += n.V * k.lap * (n.X - Xi);
    q += n.V * 0.5 * r.squaredNorm() * G;
  }
  double gL = 0.0;
  for (const auto &n : nb) {
    const Vec<D> r = Xi - n.X;
    const auto k = kernel.eval(r.norm());
    gL += n.V * k.lap * (0.5 * r.squaredNorm() - q.dot(n.X - Xi));
  }
  gL /= D;
  if (!(std::fabs(gL) > 0.0) || !std::isfinite(gL)) {
    out.ok = false;
    gL = 1.0;
  }
  out.L = L;
  out.gamma = gam;
  out.S = Sdiv;
  out.beta = beta;
  out.gL = gL;
  return out;
}

/* The canonical record (layout::bond_width(D) values) of the bond from a (at Xi, correction ci)
 * to the neighbour at Xj (volume Vj) whose owner has correction cj; 'geom' is the image's
 * reflection T (all +1 for the partner itself).  G_b'a is formed from the owner's data with the
 * reflected bond vector and stored mapped back by T (T^2 = I), so that a pass needs only the
 * owner's state and the image's sign vector. */
template <int D> void bond_record(const WendlandC2 &kernel, const Vec<D> &Xi, const Vec<D> &Xj, double Vj,
                                  const double *geom, const Correction<D> &ci, const Correction<D> &cj, double *b)
{
  const Vec<D> r = Xi - Xj;
  const auto kv = kernel.eval(r.norm());
  // G_ab: b's kernel at a
  const Vec<D> Gab = ci.L * ((kv.dw_r * r - kv.w * ci.gamma) / ci.S);
  // G_b'a mapped back by T: the image's data is T (.) of its owner's
  Vec<D> Tr;
  for (int a = 0; a < D; a++) Tr[a] = geom[a] * (-r[a]);    // T (X_b' - X_a)
  const Vec<D> TGba = cj.L * ((kv.dw_r * Tr - kv.w * cj.gamma) / cj.S);
  const double lam_ab = (kv.lap - ci.beta.dot(Gab)) / ci.gL;
  const double lam_ba = (kv.lap - cj.beta.dot(TGba)) / cj.gL;
  for (int a = 0; a < D; a++) {
    b[a] = Vj * Gab[a];
    b[D + a] = Vj * TGba[a];
  }
  b[2 * D] = Vj * lam_ab;
  b[2 * D + 1] = Vj * lam_ba;
  b[2 * D + 2] = Vj * 2.0 * std::fabs(kv.dw_r);
  bond_vector<D>(Xi, Xj, &b[2 * D + 3]);    // X_b' - X_a
}

}    // namespace pfsph
#endif
