/* correction.h: at every particle of a free block, corners included, the mixed correction gives
 * sum_b V_b G_ab = 0 and sum_b V_b (X_b - X_a) (x) G_ab = I (docs/theory.md (14)); the gradient
 * correction gives the second but not the first; the corrected Laplacian is exact for linear
 * fields and for |X|^2 (docs/theory.md (19)); the guard reports a singular moment matrix. */
#include "body.h"
#include "check.h"

namespace {
// the largest |sum_b V_b G_ab| dx (the self bond included: G_aa = -W(0) L_a gamma_a / S_a) and
// |sum_b V_b (X_b - X_a) (x) G_ab - I| over the particles
template <int D> void check_moments(testbody::Body<D> &b, double &worst_sum, double &worst_id)
{
  worst_sum = worst_id = 0.0;
  const double w0 = pfsph::WendlandC2(D, b.h).eval(0.0).w;
  for (int i = 0; i < b.n; i++) {
    const auto &c = b.corr[i];
    pfsph::Vec<D> sum = b.V[i] * (c.L * (-w0 * c.gamma / c.S));
    pfsph::Mat<D> M = pfsph::Mat<D>::Zero();
    for (int k = 0; k < b.npart[i]; k++) {
      const auto r = b.record(i, k);
      pfsph::Vec<D> G, dX;
      for (int a = 0; a < D; a++) {
        G[a] = r[a];
        dX[a] = r[2 * D + 3 + a];
      }
      sum += G;
      M += dX * G.transpose();
    }
    worst_sum = std::max(worst_sum, sum.norm() * b.dx);
    worst_id = std::max(worst_id, (M - pfsph::Mat<D>::Identity()).norm());
  }
}

template <int D> void check_block(std::array<int, 3> n)
{
  double s, id;
  auto mixed = testbody::lattice<D>(n, 0.1, 1.3, true);
  check_moments<D>(mixed, s, id);
  CHECK_MSG(s < 1e-12, "dim " << D << ": |sum V G| dx = " << s);
  CHECK_MSG(id < 1e-12, "dim " << D << ": |sum V X (x) G - I| = " << id);
  auto grad = testbody::lattice<D>(n, 0.1, 1.3, false);
  check_moments<D>(grad, s, id);
  CHECK_MSG(id < 1e-12, "dim " << D << " gradient correction: |sum V X (x) G - I| = " << id);
  // without the kernel correction sum V G is O(1/dx) at the boundary
  CHECK_MSG(s > 1e-2, "dim " << D << " gradient correction: |sum V G| dx = " << s);
}
}    // namespace

TEST(correction_partition_of_unity_and_linear_completeness)
{
  check_block<1>({10, 1, 1});
  check_block<2>({7, 6, 1});
  check_block<3>({5, 4, 4});
}

namespace {
// max over particles of |L phi - exact| for phi = c + g.X and phi = |X|^2 (L |X|^2 = 2 d)
template <int D> void check_laplacian(std::array<int, 3> n)
{
  auto b = testbody::lattice<D>(n, 0.1, 1.3, true);
  double worst_lin = 0.0, worst_sq = 0.0;
  const pfsph::Vec<D> g = pfsph::Vec<D>::LinSpaced(0.3, 1.7);
  for (int i = 0; i < b.n; i++) {
    double lin = 0.0, sq = 0.0;
    for (int k = 0; k < b.npart[i]; k++) {
      const auto r = b.record(i, k);
      const int j = b.plocal[i][k];
      const double lam = r[2 * D];
      lin += lam * (g.dot(b.pos(j)) - g.dot(b.pos(i)));
      sq += lam * (b.pos(j).squaredNorm() - b.pos(i).squaredNorm());
    }
    worst_lin = std::max(worst_lin, std::fabs(lin));
    worst_sq = std::max(worst_sq, std::fabs(sq - 2.0 * D));
  }
  CHECK_MSG(worst_lin < 1e-9, "dim " << D << ": L of a linear field " << worst_lin);
  CHECK_MSG(worst_sq < 1e-9, "dim " << D << ": L |X|^2 - 2d " << worst_sq);
}
}    // namespace

TEST(correction_laplacian_exact_for_linear_fields_and_the_square_norm)
{
  check_laplacian<1>({10, 1, 1});
  check_laplacian<2>({7, 6, 1});
  check_laplacian<3>({5, 5, 4});
}

TEST(correction_guard_reports_a_singular_moment_matrix)
{
  // three particles on a line in 2D: the moments span one direction only
  const pfsph::WendlandC2 k(2, 0.13);
  std::vector<pfsph::Neighbour<2>> nb = {{pfsph::Vec<2>(0.1, 0.0), 0.01}, {pfsph::Vec<2>(-0.1, 0.0), 0.01}};
  const auto c = pfsph::correct<2>(k, pfsph::Vec<2>(0.0, 0.0), 0.01, nb, true);
  CHECK(!c.ok);
  CHECK(c.L.norm() == 0.0);
  // an isolated particle
  CHECK(!pfsph::correct<2>(k, pfsph::Vec<2>(0.0, 0.0), 0.01, {}, true).ok);
  // a full neighbourhood passes
  auto b = testbody::lattice<2>({5, 5, 1}, 0.1);
  for (auto &ci : b.corr) CHECK(ci.ok);
}

TEST(correction_pack_roundtrip)
{
  auto b = testbody::lattice<3>({4, 4, 4}, 0.1);
  std::vector<double> row(pfsph::layout::correction_size(3), -1.0);
  b.corr[5].pack(row.data());
  const auto c = pfsph::Correction<3>::unpack(row.data());
  CHECK(c.L == b.corr[5].L && c.gamma == b.corr[5].gamma && c.S == b.corr[5].S && c.beta == b.corr[5].beta &&
        c.gL == b.corr[5].gL);
}
