/* jst.h through the evaluation passes: the adjoint D4 vanishes on affine velocity fields,
 * conserves linear momentum exactly and only removes energy (docs/theory.md (32)); the sensor is
 * off on an affine pressure field and on at a jump (docs/theory.md (33)-(35)); D2 conserves
 * linear momentum and leaves a rigid rotation alone (docs/theory.md (36)-(38)). */
#include "body.h"
#include "check.h"

#include <random>

namespace {
// F = I everywhere: P = 0, so f = V (D4 + D2)
template <int D> void random_velocity(testbody::Fields<D> &fl, std::mt19937 &rng)
{
  std::normal_distribution<double> n01;
  for (int i = 0; i < fl.body->n; i++)
    for (int a = 0; a < D; a++) fl.v[i][a] = n01(rng);
}

template <int D> void check_d4(std::array<int, 3> n)
{
  std::mt19937 rng(21);
  auto b = testbody::lattice<D>(n, 0.1);
  testbody::Fields<D> fl(b, testbody::neohookean(D));
  random_velocity<D>(fl, rng);
  fl.evaluate(0.125);
  double total[3] = {0, 0, 0}, scale = 0.0, power = 0.0;
  for (int i = 0; i < b.n; i++)
    for (int a = 0; a < D; a++) {
      total[a] += fl.f[i][a];
      scale += std::fabs(fl.f[i][a]);
      power += fl.v[i][a] * fl.f[i][a];
    }
  CHECK(scale > 0.0);
  for (int a = 0; a < D; a++) CHECK_MSG(std::fabs(total[a]) < 1e-13 * scale, "dim " << D << ": sum f " << total[a]);
  CHECK_MSG(power < 0.0, "dim " << D << ": D4 power " << power);
  // an affine velocity field is not damped
  pfsph::Mat<D> A = pfsph::Mat<D>::Identity() * 0.3;
  A(0, D - 1) += 1.1;
  for (int i = 0; i < b.n; i++) {
    const pfsph::Vec<D> v = A * b.pos(i) + pfsph::Vec<D>::Constant(2.0);
    for (int a = 0; a < D; a++) fl.v[i][a] = v[a];
  }
  fl.evaluate(0.125);
  double worst = 0.0;
  for (int i = 0; i < b.n; i++)
    for (int a = 0; a < D; a++) worst = std::max(worst, std::fabs(fl.f[i][a]));
  CHECK_MSG(worst < 1e-9 * scale / b.n, "dim " << D << ": D4 of an affine field " << worst);
}
}    // namespace

TEST(jst_d4_conserves_momentum_removes_energy_spares_affine_motion)
{
  check_d4<1>({12, 1, 1});
  check_d4<2>({7, 6, 1});
  check_d4<3>({5, 4, 4});
}

namespace {
// a 2D block whose left half is compressed isotropically (J = s^2) and right half not
testbody::Fields<2> jump(testbody::Body<2> &b, double s)
{
  testbody::Fields<2> fl(b, testbody::neohookean(2));
  for (int i = 0; i < b.n; i++)
    if (b.X[i][0] < 0.35) fl.F[i][0] = fl.F[i][4] = s;
  return fl;
}
}    // namespace

TEST(jst_sensor_off_on_affine_pressure_on_at_a_jump)
{
  auto b = testbody::lattice<2>({8, 6, 1}, 0.1);
  // J affine in X: the pressure -kappa (J - 1) is linear, which the corrected Laplacian is exact for
  testbody::Fields<2> smooth(b, testbody::neohookean(2));
  for (int i = 0; i < b.n; i++) smooth.F[i][0] = 1.0 + 0.01 * b.X[i][0] - 0.02 * b.X[i][1];
  smooth.evaluate(0.0, 1.0);
  for (int i = 0; i < b.n; i++) CHECK(smooth.pw[pfsph::layout::kStrideW * i + pfsph::layout::kSlotSwitch] == 0.0);
  // a pressure jump between x = 0.3 and 0.4 switches D2 fully on beside it, not far from it
  auto fl = jump(b, 0.99);
  fl.evaluate(0.0, 1.0);
  for (int i = 0; i < b.n; i++) {
    const double sw = fl.pw[pfsph::layout::kStrideW * i + pfsph::layout::kSlotSwitch];
    const double x = b.X[i][0];
    if (x > 0.25 && x < 0.45) CHECK_MSG(sw == 1.0, "x = " << x << ": switch " << sw);
    if (x < 0.05 || x > 0.65) CHECK_MSG(sw == 0.0, "x = " << x << ": switch " << sw);
  }
}

TEST(jst_d2_conserves_momentum_and_spares_rigid_rotation)
{
  std::mt19937 rng(5);
  auto b = testbody::lattice<2>({8, 6, 1}, 0.1);
  auto off = jump(b, 0.99), on = jump(b, 0.99);
  random_velocity<2>(off, rng);
  on.v = off.v;
  off.evaluate(0.0, 0.0);
  on.evaluate(0.0, 1.0);
  double total[2] = {0, 0}, scale = 0.0;
  for (int i = 0; i < b.n; i++)
    for (int a = 0; a < 2; a++) {
      total[a] += on.f[i][a] - off.f[i][a];
      scale += std::fabs(on.f[i][a] - off.f[i][a]);
    }
  CHECK(scale > 0.0);
  for (int a = 0; a < 2; a++) CHECK_MSG(std::fabs(total[a]) < 1e-13 * scale, "sum D2 " << total[a]);
  // v = omega x X: D2 (the velocity less its local rigid rotation W F X) is zero
  for (int i = 0; i < b.n; i++) {
    on.v[i][0] = off.v[i][0] = -3.0 * b.X[i][1];
    on.v[i][1] = off.v[i][1] = 3.0 * b.X[i][0];
  }
  off.evaluate(0.0, 0.0);
  on.evaluate(0.0, 1.0);
  double worst = 0.0;
  for (int i = 0; i < b.n; i++)
    for (int a = 0; a < 2; a++) worst = std::max(worst, std::fabs(on.f[i][a] - off.f[i][a]));
  CHECK_MSG(worst < 1e-10 * scale / b.n, "D2 of a rigid rotation " << worst);
}

TEST(jst_d2_cap_and_coefficients)
{
  // the switch is capped so that dt times the D2 rate bound stays at kD2MaxStep
  const double sums[pfsph::layout::kSumStride] = {0, 0, 0, 0.0, 1.0, 2.0, 0, 0};
  pfsph::jst::Settings js;
  js.kappa2 = 1.0;
  js.sensor = 0.015;
  auto c = pfsph::jst::coefficients(js, 100.0, 0.1, 1e-3, 0.0);
  CHECK_NEAR(c.c2, 10.0, 1e-12);
  CHECK_NEAR(c.z2, 0.02, 1e-15);
  // theta = |num| / den = 1: the switch (1 / 0.015)^2 is capped at 1 when z2 sum = 0.04 <= 0.75
  CHECK(pfsph::jst::sensor_switch(1.0, 1.0, 0.0, sums, 1.0, c) == 1.0);
  c.z2 = 1.5;    // dt rate bound 3: the cap is 0.75 / 3
  CHECK_NEAR(pfsph::jst::sensor_switch(1.0, 1.0, 0.0, sums, 1.0, c), 0.25, 1e-15);
  // below kSwitchMin the switch is exactly zero
  c.z2 = 0.0;
  CHECK(pfsph::jst::sensor_switch(0.0014, 1.0, 0.0, sums, 1.0, c) == 0.0);
  CHECK(pfsph::jst::sensor_switch(0.0016, 1.0, 0.0, sums, 1.0, c) > pfsph::jst::kSwitchMin);
}

TEST(jst_laplacian_bound_dominates_the_d4_rate)
{
  // the Gershgorin bound times c4 bounds |D4 v| / |v| for a chequerboard velocity
  auto b = testbody::lattice<2>({8, 8, 1}, 0.1);
  testbody::Fields<2> fl(b, testbody::neohookean(2));
  for (int i = 0; i < b.n; i++) {
    const long parity = std::lround(b.X[i][0] / 0.1) + std::lround(b.X[i][1] / 0.1);
    fl.v[i][0] = (parity & 1) ? -1.0 : 1.0;
  }
  fl.evaluate(1.0);
  double r[2] = {0, 0};
  const auto s = b.streams();
  for (int i = 0; i < b.n; i++) pfsph::jst::laplacian_bound_bonds<2>(i, s, r);
  const double c4 = 1.0 * fl.mat[1].cp() * std::pow(0.1, 3);
  double rate = 0.0;
  for (int i = 0; i < b.n; i++) rate = std::max(rate, std::fabs(fl.f[i][0]) / (b.V[i] * 1000.0));
  CHECK(rate > 0.0);
  CHECK_MSG(rate <= c4 * r[0] * r[1], "D4 rate " << rate << " above the bound " << c4 * r[0] * r[1]);
}

TEST(jst_difference_sensor_off_on_smooth_fields_on_at_a_compression_jump)
{
  auto b = testbody::lattice<2>({8, 6, 1}, 0.1);
  const int form = pfsph::jst::DIFFERENCE;
  // a smooth pressure field (J affine and then curved) under a compression: no switch anywhere
  testbody::Fields<2> smooth(b, testbody::neohookean(2));
  for (int i = 0; i < b.n; i++) {
    const double x = b.X[i][0], y = b.X[i][1];
    smooth.F[i][0] = 1.0 + 0.01 * x - 0.02 * y + 0.005 * x * x;
    smooth.v[i][0] = -0.3 * x;    // div v < 0: a compression, compression share 1
  }
  smooth.evaluate(0.0, 0.3, 0.1, 0.0, true, form);
  for (int i = 0; i < b.n; i++) CHECK(smooth.pw[pfsph::layout::kStrideW * i + pfsph::layout::kSlotSwitch] == 0.0);
  // a pressure jump between x = 0.3 and 0.4 with the same compression: on beside it, off far away
  auto fl = jump(b, 0.99);
  for (int i = 0; i < b.n; i++) fl.v[i][0] = -0.3 * b.X[i][0];
  fl.evaluate(0.0, 0.3, 0.1, 0.0, true, form);
  int on = 0;
  for (int i = 0; i < b.n; i++) {
    const double sw = fl.pw[pfsph::layout::kStrideW * i + pfsph::layout::kSlotSwitch];
    const double x = b.X[i][0];
    if (x > 0.25 && x < 0.45) on += sw > 0.5;
    if (x < 0.05 || x > 0.65) CHECK_MSG(sw == 0.0, "x = " << x << ": switch " << sw);
  }
  CHECK(on >= 6);
  // the same jump in a pure rotation (no compression): the Ducros share keeps D2 off
  auto rot = jump(b, 0.99);
  for (int i = 0; i < b.n; i++) {
    rot.v[i][0] = -3.0 * b.X[i][1];
    rot.v[i][1] = 3.0 * b.X[i][0];
  }
  rot.evaluate(0.0, 0.3, 0.1, 0.0, true, form);
  for (int i = 0; i < b.n; i++) CHECK(rot.pw[pfsph::layout::kStrideW * i + pfsph::layout::kSlotSwitch] < 1e-12);
}

TEST(jst_difference_switch_is_continuous)
{
  const double sums[pfsph::layout::kSumStride] = {0, 0, 0, 0.0, 1.0, 0.0, 0, 0};
  pfsph::jst::Settings js;
  js.kappa2 = 1.0;
  js.sensor = 0.1;
  js.form = pfsph::jst::DIFFERENCE;
  const auto c = pfsph::jst::coefficients(js, 100.0, 0.1, 0.0, 0.0);
  double last = 0.0, worst = 0.0;
  for (int k = 0; k <= 4000; k++) {
    const double xi = 0.3 * k / 4000;
    const double sw = pfsph::jst::switch_difference(xi, 1.0, sums, c);
    CHECK(sw >= last && sw <= 1.0);
    worst = std::max(worst, sw - last);
    last = sw;
    if (xi <= 0.1) CHECK(sw == 0.0);
    if (xi >= 0.2) CHECK(sw == 1.0);
  }
  CHECK_MSG(worst < 2e-3, "largest step of the switch " << worst);    // no jump anywhere
}

// docs/theory.md (35c): the curvature test of a D2 bond is symmetric, lies in [0, 1], is 1 where
// the curvature changes sign along the bond or one end has none, 0 where both ends curve alike,
// and rises continuously as the two curvatures part
TEST(jst_curvature_test_of_a_bond)
{
  using pfsph::jst::curvature_gate;
  CHECK(curvature_gate(2.0, 2.0) == 0.0);
  CHECK(curvature_gate(-3.0, -3.0) == 0.0);
  CHECK(curvature_gate(1.0, -1.0) == 1.0);
  CHECK(curvature_gate(1.0, 0.0) == 1.0);
  CHECK(curvature_gate(0.0, 0.0) == 1.0);
  // ratio rho = 0.75: g = (1 - 0.75) / kCurvatureGate
  CHECK(std::fabs(curvature_gate(4.0, 3.0) - 0.25 / pfsph::jst::kCurvatureGate) < 1e-15);
  double last = 0.0, worst = 0.0;
  for (int k = 0; k <= 4000; k++) {
    const double q = -1.0 + 3.0 * k / 4000;    // q_b from -1 to 2, q_a = 1
    const double g = curvature_gate(1.0, q);
    CHECK(g >= 0.0 && g <= 1.0);
    CHECK(g == curvature_gate(q, 1.0));
    CHECK(g == curvature_gate(-1.0, -q));    // the mirror image's sign
    if (k > 0) worst = std::max(worst, std::fabs(g - last));
    last = g;
  }
  CHECK_MSG(worst < 2e-3, "largest step of the gate " << worst);
}
