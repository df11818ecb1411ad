/* pfsph core -- the reference-configuration operators over a particle's stored bonds: the bond
 * streams as plain arrays, and the corrected gradient of a vector field (docs/theory.md (13), (15)):
 *   (grad u)_a = sum_b V_b (u_b' - u_a) (x) G_ab,   u_b' = S u_b for a mirror image
 * It is exact for affine fields at every particle, corners included. */
#ifndef PFSPH_CORE_OPERATORS_H
#define PFSPH_CORE_OPERATORS_H

#include "layout.h"
#include "material.h"
#include "mirror.h"

#include <Eigen/Dense>

#include <cstddef>
#include <cstdint>

namespace pfsph {

template <int D> using RowMat = Eigen::Matrix<double, D, D, Eigen::RowMajor>;
using Row3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

// F (or any D x D block) from / into a row-major 3x3 per-atom row
template <int D> inline Mat<D> load_F(const double *row)
{
  return Eigen::Map<const Row3>(row).topLeftCorner<D, D>();
}
template <int D> inline void store_F(double *row, const Mat<D> &F)
{
  Eigen::Map<Row3>(row).topLeftCorner<D, D>() = F;
}

// the first D components of a per-atom row as a vector
template <int D> inline Vec<D> vec_of(const double *row)
{
  Vec<D> X;
  for (int a = 0; a < D; a++) X[a] = row[a];
  return X;
}

// the bonds of the owned particles: per particle, npartner records in each of three streams
// (layout::split_bond), the partners' local indices and their mirror-image codes
struct BondStreams {
  const int *npartner = nullptr;
  int *const *plocal = nullptr;
  int *const *pcode = nullptr;
  double *const *A = nullptr;    // V_b G_ab, V_b Lambda_ab
  double *const *B = nullptr;    // V_b T G_b'a, V_b Lambda_b'a
  double *const *C = nullptr;    // V_b 2 |W'| / r, X_b' - X_a (nc = D + 1), or V_b 2 |W'| / r only
  // (nc = 1): then X_b' - X_a comes from the reference positions X0 of the owned and ghost
  // particles (rows of 3; bond_c)
  double *const *X0 = nullptr;
  int na = 0, nb = 0, nc = 0;
  // where the store keeps no stream B (nb = 0, rev != nullptr): the record of bond (a, b) in it
  // is, to the bit, the stream A record of b's bond back to a, number rev[off[a] + k] of b's row
  // (reverse_record); the rows of the ghosts are copies of their owners' (ghostA, gstride
  // values per ghost from local index nlocal on)
  const std::uint16_t *rev = nullptr;
  const std::int64_t *off = nullptr;
  const double *ghostA = nullptr;
  std::size_t gstride = 0;
  int nlocal = 0;
  // the owned particles in the order of their IDs (or nullptr: local order), the order of the
  // flux loop without a stream B: each partner's row is then read front to back
  const int *order = nullptr;
};

// the stream B record of bond k of owned particle i with its partner at local index j: stored,
// or the partner's stream A record of its bond back to i (BondStreams::rev)
inline const double *reverse_record(const BondStreams &b, int i, int k, int j)
{
  const std::size_t r = (std::size_t) b.rev[b.off[i] + k] * (std::size_t) b.na;
  return (j < b.nlocal ? b.A[j] : b.ghostA + (std::size_t) (j - b.nlocal) * b.gstride) + r;
}

// the reference bond vector X_b' - X_a from the reference positions of a and of the image b'
// (as the bond build stores it, docs/theory.md (36))
template <int D> inline void bond_vector(const Vec<D> &Xa, const Vec<D> &Xb, double *dX)
{
  const Vec<D> r = Xa - Xb;
  for (int a = 0; a < D; a++) dX[a] = -r[a];
}

// the reference bond vector recomputed from the reference positions Xa of a and Xb of the partner
// b (X' = T X + o for an image, as the build has it; the partner itself, code 0, at its own X0)
template <int D>
inline void derived_bond_vector(const MirrorImages &img, const double *Xa, const double *Xb, int code, double *dX)
{
  bond_vector<D>(vec_of<D>(Xa), code ? img.position<D>(Xb, code) : vec_of<D>(Xb), dX);
}

// stream C of bond k of owned particle i (D + 1 values: V_b 2 |W'| / r, X_b' - X_a): the stored
// record, or, where the store keeps the D2 weight only (nc = 1), the weight and the bond vector
// from the reference positions (derived_bond_vector), written to tmp
template <int D> inline const double *bond_c(const BondStreams &b, const MirrorImages &img, int i, int k, double *tmp)
{
  const double *c = b.C[i] + (size_t) k * b.nc;
  if (b.nc != 1) return c;
  tmp[0] = c[0];
  derived_bond_vector<D>(img, b.X0[i], b.X0[b.plocal[i][k]], b.pcode[i][k], tmp + 1);
  return tmp;
}

// the value of component a of the image: S_a x, or x itself without mirror planes
template <bool IMG> inline double image_value(const double *s, int a, double x)
{
  return IMG ? s[a] * x : x;
}

// one bond's share of a corrected gradient: g[D a + c] += d_a G_c
template <int D> inline void gradient_bond(double *g, const double *d, const double *G)
{
  for (int a = 0; a < D; a++)
    for (int c = 0; c < D; c++) g[D * a + c] += d[a] * G[c];
}

// init + (grad u)_i of the vector field u (rows of 3, owned + ghosts) at owned particle i
template <int D, bool IMG>
Mat<D> gradient(int i, const double *const *u, const BondStreams &b, const MirrorImages &img, const Mat<D> &init)
{
  Vec<D> ui;
  for (int a = 0; a < D; a++) ui[a] = u[i][a];
  Mat<D> g = init;
  const double *G = b.A[i];
  for (int k = 0; k < b.npartner[i]; k++, G += b.na) {
    const int j = b.plocal[i][k];
    const double *s = img.sign(b.pcode[i][k]);
    Vec<D> du, gk;
    for (int a = 0; a < D; a++) {
      du[a] = image_value<IMG>(s, a, u[j][a]) - ui[a];
      gk[a] = G[a];
    }
    g.noalias() += du * gk.transpose();
  }
  return g;
}

}    // namespace pfsph
#endif
