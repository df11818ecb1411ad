/* kernel.h: the Wendland C2 kernel integrates to one, its derivatives are those of W, it vanishes
 * outside the support, and the Shepard weight recovered from the stored D2 weight is W. */
#include "check.h"
#include "kernel.h"

#include <cmath>

using pfsph::WendlandC2;

namespace {
constexpr double kPi = 3.14159265358979323846;

// integral of W over R^d by the radial rule (midpoint rule in r, 20000 cells)
double integral(int dim, double h)
{
  const WendlandC2 k(dim, h);
  const int n = 20000;
  const double dr = k.support() / n;
  double sum = 0.0;
  for (int i = 0; i < n; i++) {
    const double r = (i + 0.5) * dr;
    const double shell = dim == 1 ? 2.0 : dim == 2 ? 2.0 * kPi * r : 4.0 * kPi * r * r;
    sum += k.eval(r).w * shell * dr;
  }
  return sum;
}
}    // namespace

TEST(kernel_normalised_in_1d_2d_3d)
{
  for (int dim = 1; dim <= 3; dim++)
    for (double h : {0.013, 1.0, 7.5}) CHECK_NEAR(integral(dim, h), 1.0, 1e-8);
}

TEST(kernel_derivatives_match_finite_differences)
{
  for (int dim = 1; dim <= 3; dim++) {
    const WendlandC2 k(dim, 0.3);
    for (double q : {0.05, 0.3, 0.77, 1.0, 1.5, 1.93}) {
      const double r = q * k.h(), e = 1e-5 * k.h();
      const double w1 = (k.eval(r + e).w - k.eval(r - e).w) / (2 * e);
      const double w2 = (k.eval(r + e).w - 2 * k.eval(r).w + k.eval(r - e).w) / (e * e);
      const auto v = k.eval(r);
      const double scale = std::fabs(k.eval(0.0).w) / (k.h() * k.h());
      // (1/r) dW/dr times r is dW/dr; the Laplacian is W'' + (d - 1) W' / r
      CHECK_NEAR(v.dw_r * r, w1, 1e-7 * scale * k.h());
      CHECK_NEAR(v.lap, w2 + (dim - 1) * w1 / r, 1e-4 * scale);
    }
  }
}

TEST(kernel_vanishes_outside_the_support)
{
  const WendlandC2 k(3, 0.5);
  CHECK_NEAR(k.support(), 1.0, 0.0);
  for (double r : {1.0, 1.2, 5.0}) {
    const auto v = k.eval(r);
    CHECK(v.w == 0.0 && v.dw_r == 0.0 && v.lap == 0.0);
  }
  // W and W' are continuous at the edge of the support
  CHECK_NEAR(k.eval(1.0 - 1e-9).w, 0.0, 1e-30);
}

TEST(kernel_w_from_d2_recovers_w)
{
  for (int dim = 1; dim <= 3; dim++) {
    const WendlandC2 k(dim, 0.2);
    for (double q : {0.1, 0.6, 1.3, 1.99}) {
      const double r = q * k.h();
      const auto v = k.eval(r);
      CHECK_NEAR(k.w_from_d2(2.0 * std::fabs(v.dw_r), r), v.w, 1e-13 * k.eval(0.0).w);
    }
  }
}

TEST(kernel_rejects_bad_arguments)
{
  CHECK_THROWS(WendlandC2(4, 1.0), "dim must be 1, 2 or 3");
  CHECK_THROWS(WendlandC2(3, 0.0), "h must be > 0");
}
