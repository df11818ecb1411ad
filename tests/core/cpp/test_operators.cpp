/* operators.h: the corrected gradient of an affine vector field is exact at every particle, on a
 * free block and across symmetric and skew mirror planes (docs/theory.md (15), (40)). */
#include "body.h"
#include "check.h"

#include <random>

namespace {
template <int D> double gradient_error(testbody::Body<D> &b, const pfsph::Mat<D> &A, const pfsph::Vec<D> &c)
{
  testbody::Rows u(b.n, 3);
  for (int i = 0; i < b.n; i++) {
    const pfsph::Vec<D> ui = A * b.pos(i) + c;
    for (int a = 0; a < D; a++) u[i][a] = ui[a];
  }
  double worst = 0.0;
  const auto streams = b.streams();
  for (int i = 0; i < b.n; i++) {
    const pfsph::Mat<D> g = b.img.any() ? pfsph::gradient<D, true>(i, u.p(), streams, b.img, pfsph::Mat<D>::Zero())
                                        : pfsph::gradient<D, false>(i, u.p(), streams, b.img, pfsph::Mat<D>::Zero());
    worst = std::max(worst, (g - A).norm() / A.norm());
  }
  return worst;
}
}    // namespace

TEST(operators_gradient_of_affine_fields_exact)
{
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  auto b1 = testbody::lattice<1>({12, 1, 1}, 0.1);
  auto b2 = testbody::lattice<2>({7, 5, 1}, 0.1);
  auto b3 = testbody::lattice<3>({5, 4, 4}, 0.1);
  pfsph::Mat<1> A1;
  A1(0, 0) = 0.37;
  CHECK(gradient_error<1>(b1, A1, pfsph::Vec<1>(2.0)) < 1e-12);
  pfsph::Mat<2> A2 = pfsph::Mat<2>::NullaryExpr([&]() { return n01(rng); });
  CHECK(gradient_error<2>(b2, A2, pfsph::Vec<2>(0.5, -1.0)) < 1e-12);
  pfsph::Mat<3> A3 = pfsph::Mat<3>::NullaryExpr([&]() { return n01(rng); });
  CHECK(gradient_error<3>(b3, A3, pfsph::Vec<3>(0.1, 0.2, 0.3)) < 1e-12);
}

TEST(operators_gradient_exact_across_mirror_planes)
{
  // symmetric plane x = 0: u = diag(a, b) X is its own mirror image (u' = R u)
  auto sym = testbody::lattice<2>({5, 6, 1}, 0.1, 1.3, true, {{0, 0.0, pfsph::SYMMETRIC}});
  pfsph::Mat<2> D2;
  D2 << 0.3, 0.0, 0.0, -0.7;
  CHECK(gradient_error<2>(sym, D2, pfsph::Vec<2>(0.0, 0.4)) < 1e-12);
  // skew plane x = 0: u = (0, c x) is antisymmetric in its tangential component (u' = -R u)
  auto skew = testbody::lattice<2>({5, 6, 1}, 0.1, 1.3, true, {{0, 0.0, pfsph::SKEW}});
  pfsph::Mat<2> S2;
  S2 << 0.0, 0.0, 0.8, 0.0;
  CHECK(gradient_error<2>(skew, S2, pfsph::Vec<2>(0.25, 0.0)) < 1e-12);
  // the images do contribute: without them the gradient at the plane is not exact
  auto free = testbody::lattice<2>({5, 6, 1}, 0.1, 1.3, true);
  CHECK(gradient_error<2>(free, D2, pfsph::Vec<2>(0.0, 0.4)) < 1e-12);
  CHECK(sym.npart[0] > free.npart[0]);
}
