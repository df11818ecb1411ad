/* flux.h through the evaluation passes: the pairwise momentum flux conserves linear momentum for
 * any F (docs/theory.md (26)); with JST off the semi-discrete energy rate
 * sum_a (v_a . f_a + V_a P_a : dF_a/dt) vanishes (docs/theory.md (27)); the body force enters
 * as V rho0 b; the F rate is the corrected velocity gradient (exact for affine v). */
#include "body.h"
#include "check.h"

#include <random>

namespace {
template <int D> void randomise(testbody::Fields<D> &fl, std::mt19937 &rng, double famp, double vamp)
{
  std::normal_distribution<double> n01;
  for (int i = 0; i < fl.body->n; i++) {
    for (int a = 0; a < D; a++) {
      fl.v[i][a] = vamp * n01(rng);
      for (int b = 0; b < D; b++) fl.F[i][3 * a + b] = (a == b ? 1.0 : 0.0) + famp * n01(rng);
    }
  }
}

template <int D> void check_conservation(std::array<int, 3> n, const pfsph::Material &m)
{
  std::mt19937 rng(11 + D);
  auto b = testbody::lattice<D>(n, 0.1);
  testbody::Fields<D> fl(b, m);
  randomise<D>(fl, rng, 0.05, 1.0);
  CHECK(fl.evaluate(0.0) == 0);
  pfsph::Vec<D> total = pfsph::Vec<D>::Zero();
  double scale = 0.0, power = 0.0, pscale = 0.0;
  for (int i = 0; i < b.n; i++) {
    const Eigen::Map<const pfsph::RowMat<D>> P(&fl.pw[pfsph::layout::kStrideW * i]);
    const pfsph::Mat<D> dF = pfsph::load_F<D>(fl.dF[i]);
    for (int a = 0; a < D; a++) {
      total[a] += fl.f[i][a];
      scale += std::fabs(fl.f[i][a]);
      power += fl.v[i][a] * fl.f[i][a];
      pscale += std::fabs(fl.v[i][a] * fl.f[i][a]);
    }
    const double Pdot = b.V[i] * (P.cwiseProduct(dF)).sum();
    power += Pdot;
    pscale += std::fabs(Pdot);
  }
  CHECK_MSG(total.norm() < 1e-13 * scale, "dim " << D << ": |sum f| " << total.norm() << " of " << scale);
  CHECK_MSG(std::fabs(power) < 1e-12 * pscale, "dim " << D << ": energy rate " << power << " of " << pscale);
}
}    // namespace

TEST(flux_conserves_momentum_and_energy)
{
  for (const auto &m : {testbody::neohookean(1), testbody::linear(1)}) check_conservation<1>({11, 1, 1}, m);
  for (const auto &m : {testbody::neohookean(2), testbody::linear(2)}) check_conservation<2>({6, 5, 1}, m);
  for (const auto &m : {testbody::neohookean(3), testbody::linear(3)}) check_conservation<3>({4, 4, 3}, m);
}

TEST(flux_body_force)
{
  // F = I: no stress; f = V rho0 g
  auto b = testbody::lattice<3>({4, 3, 3}, 0.1);
  testbody::Fields<3> fl(b, testbody::neohookean(3));
  fl.g[2] = -9.81;
  fl.evaluate(0.0);
  for (int i = 0; i < b.n; i++) {
    CHECK(fl.f[i][0] == 0.0 && fl.f[i][1] == 0.0);
    CHECK_NEAR(fl.f[i][2], -9.81 * 1000.0 * b.V[i], 1e-12);
  }
}

TEST(flux_F_rate_is_the_velocity_gradient)
{
  auto b = testbody::lattice<2>({6, 6, 1}, 0.1);
  testbody::Fields<2> fl(b, testbody::neohookean(2));
  pfsph::Mat<2> A;
  A << 0.2, -1.0, 0.5, 0.1;
  for (int i = 0; i < b.n; i++) {
    const pfsph::Vec<2> v = A * b.pos(i);
    fl.v[i][0] = v[0];
    fl.v[i][1] = v[1];
  }
  fl.evaluate(0.0);
  for (int i = 0; i < b.n; i++) {
    CHECK((pfsph::load_F<2>(fl.dF[i]) - A).norm() < 1e-12);
    CHECK(fl.dF[i][8] == 0.0);
  }
  // formulation disp: no F rate is written
  testbody::Fields<2> fd(b, testbody::neohookean(2));
  fd.dF[0][0] = 42.0;
  fd.evaluate(0.0, 0.0, pfsph::jst::kSensorDefault, 0.0, false);
  CHECK(fd.dF[0][0] == 42.0);
}
