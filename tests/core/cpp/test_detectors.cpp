/* detectors.h: the Shepard average reproduces a constant pressure (eta_p = 0); a chequerboard
 * pressure has c_N = 1; affine motion has no hourglass error while a zig-zag displacement has
 * one (docs/theory.md (66)-(69)). */
#include "body.h"
#include "check.h"
#include "detectors.h"

namespace dt = pfsph::detectors;

namespace {
struct Detected {
  testbody::Rows out;
  double eta, cN, hg, rough;
};

// the detectors of a 3D block with displacement u and pressure p per particle (F = I + A)
Detected detect(testbody::Body<3> &b, const testbody::Rows &u, const std::vector<double> &p, const pfsph::Mat<3> &A)
{
  testbody::Rows F(b.n, 9), uu = u;
  std::vector<double> pv((size_t) b.n * pfsph::layout::kStrideV, 0.0);
  for (int i = 0; i < b.n; i++) {
    pfsph::store_F<3>(F[i], pfsph::Mat<3>::Identity() + A);
    pv[pfsph::layout::kStrideV * i + pfsph::layout::kSlotPressure] = p[i];
  }
  Detected d;
  d.out = testbody::Rows(b.n, 3);
  dt::per_particle<3>(b.n, pfsph::WendlandC2(3, b.h), b.streams(), b.img, b.V.data(), F.p(), uu.p(), pv.data(),
                      d.out.p(), 1);
  std::vector<int> mask(b.n, 1);
  dt::Sums s;
  dt::first_sums(b.n, mask.data(), 1, b.V.data(), d.out.p(), s);
  const double pbar = s.first[1] / s.first[0];
  const double lo[3] = {0.0, 0.0, 0.0};
  dt::second_sums(b.n, 3, mask.data(), 1, b.V.data(), d.out.p(), b.X.p(), lo, b.dx, pbar, s);
  double res[4];
  dt::finish(s.first, s.pmax, s.second, res);
  d.eta = res[0];
  d.cN = res[1];
  d.hg = res[2];
  d.rough = res[3];
  return d;
}
}    // namespace

TEST(detectors_constant_pressure_and_affine_motion)
{
  auto b = testbody::lattice<3>({5, 5, 4}, 0.1);
  pfsph::Mat<3> A;
  A << 0.01, 0.02, 0.0, -0.01, 0.0, 0.03, 0.0, 0.01, -0.02;
  testbody::Rows u(b.n, 3);
  for (int i = 0; i < b.n; i++) {
    const pfsph::Vec<3> ui = A * b.pos(i);
    for (int a = 0; a < 3; a++) u[i][a] = ui[a];
  }
  // p + a tiny linear part, so that p - pbar is not zero
  std::vector<double> p(b.n);
  for (int i = 0; i < b.n; i++) p[i] = 7.0;
  const Detected d = detect(b, u, p, A);
  for (int i = 0; i < b.n; i++) CHECK_NEAR(d.out[i][0], 7.0, 1e-13);
  CHECK(d.eta == 0.0 && d.rough < 1e-14);
  CHECK_MSG(d.hg < 1e-14, "hourglass error of affine motion " << d.hg);
}

TEST(detectors_chequerboard_and_hourglass)
{
  auto b = testbody::lattice<3>({6, 6, 6}, 0.1);
  std::vector<double> p(b.n);
  testbody::Rows u(b.n, 3);
  for (int i = 0; i < b.n; i++) {
    const double s = dt::lattice_parity(3, b.X[i], std::array<double, 3>{0, 0, 0}.data(), b.dx);
    p[i] = 100.0 * s;
    u[i][0] = 1e-3 * s;    // a zig-zag the corrected gradient cannot see
  }
  const Detected d = detect(b, u, p, pfsph::Mat<3>::Zero());
  CHECK_NEAR(d.cN, 1.0, 1e-12);
  CHECK(d.eta > 0.5);    // the Shepard average smooths the chequerboard away
  CHECK(d.hg > 1e-3);
}
