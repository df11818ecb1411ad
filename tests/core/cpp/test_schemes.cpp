/* schemes.h: on a harmonic oscillator the stage updates give TVD-RK2 its amplification
 * sqrt(1 + y^4/4) per step on the imaginary axis (docs/theory.md (54)) and SSP-RK3
 * sqrt(1 - y^4/12 + y^6/36); RK2 and leapfrog converge at second order, RK3 at third; x, v and F
 * follow the same combination. */
#include "check.h"
#include "schemes.h"

#include <cmath>
#include <vector>

namespace sc = pfsph::scheme;

namespace {
// one particle of mass 1 on a spring k = omega^2, 1D; F carries dF/dt = v (so F - x is constant)
struct Oscillator {
  double omega;
  double x[3] = {1.0, 0, 0}, v[3] = {0, 0, 0}, f[3] = {0, 0, 0}, vn[3] = {0, 0, 0}, v1[3] = {0, 0, 0};
  double F[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, dF[9] = {}, Fn[9] = {};
  double vol = 1.0, rho0[2] = {0.0, 1.0};
  int type = 1;
  double *px = x, *pv = v, *pf = f, *pvn = vn, *pv1 = v1, *pF = F, *pdF = dF, *pFn = Fn;

  sc::Arrays arrays()
  {
    sc::Arrays a;
    a.n = 1;
    a.dim = 1;
    a.x = &px;
    a.v = &pv;
    a.f = &pf;
    a.F = &pF;
    a.dF = &pdF;
    a.vn = &pvn;
    a.Fn = &pFn;
    a.v1 = &pv1;
    a.vol = &vol;
    a.type = &type;
    a.rho0 = rho0;
    return a;
  }
  void rate()
  {
    f[0] = -omega * omega * x[0];
    dF[0] = v[0];
  }
  void step(int scheme, double dt)
  {
    const sc::Arrays a = arrays();
    if (scheme == sc::VERLET) {
      sc::kick(a, dt);
      sc::drift(a, dt);
      dF[0] = v[0];    // the rate of F from the kicked velocities, as pair pfsph's defgrad_rate
      sc::drift_F(a, dt);
      rate();
      sc::kick(a, dt);
      return;
    }
    sc::first_stage(a, dt);
    rate();
    if (scheme == sc::RK2) {
      sc::rk2_final(a, dt);
    } else {
      sc::rk3_second(a, dt);
      rate();
      sc::rk3_final(a, dt);
    }
    rate();
  }
  double energy() const { return 0.5 * (v[0] * v[0] + omega * omega * x[0] * x[0]); }
};

double error_at(int scheme, double omega, int nsteps, double T)
{
  Oscillator o{omega};
  o.rate();
  for (int k = 0; k < nsteps; k++) o.step(scheme, T / nsteps);
  // F - x stays at its initial value 0: the same combination advances both
  if (std::fabs((o.F[0] - 1.0) - (o.x[0] - 1.0)) > 1e-12) return -1.0;
  return std::hypot(o.x[0] - std::cos(omega * T), o.v[0] + omega * std::sin(omega * T));
}
}    // namespace

TEST(schemes_amplification_on_the_imaginary_axis)
{
  for (double y : {0.1, 0.35, 0.5, 1.0}) {
    Oscillator rk2{y}, rk3{y};
    rk2.rate();
    rk3.rate();
    const double e0 = rk2.energy();
    rk2.step(sc::RK2, 1.0);
    rk3.step(sc::RK3, 1.0);
    CHECK_NEAR(rk2.energy() / e0, 1.0 + std::pow(y, 4) / 4.0, 1e-14);
    CHECK_NEAR(rk3.energy() / e0, 1.0 - std::pow(y, 4) / 12.0 + std::pow(y, 6) / 36.0, 1e-14);
  }
}

TEST(schemes_orders_of_convergence)
{
  const double omega = 2.0, T = 3.0;
  struct Want {
    int scheme;
    double order;
  };
  for (Want w : {Want{sc::RK2, 2.0}, Want{sc::RK3, 3.0}, Want{sc::VERLET, 2.0}}) {
    const double e1 = error_at(w.scheme, omega, 200, T), e2 = error_at(w.scheme, omega, 400, T);
    CHECK(e1 > 0.0 && e2 > 0.0);
    const double order = std::log2(e1 / e2);
    CHECK_MSG(std::fabs(order - w.order) < 0.1, sc::kNames[w.scheme] << ": order " << order);
  }
}

TEST(schemes_leapfrog_energy_bounded)
{
  Oscillator o{1.0};
  o.rate();
  const double e0 = o.energy();
  double worst = 0.0;
  for (int k = 0; k < 20000; k++) {
    o.step(sc::VERLET, 0.1);
    worst = std::max(worst, std::fabs(o.energy() / e0 - 1.0));
  }
  // symplectic: the energy error stays O(dt^2) for ever (no drift)
  CHECK_MSG(worst < 0.01, "largest energy error " << worst);
}

TEST(schemes_stability_regions)
{
  // the undamped limits on the imaginary axis: leapfrog 2, SSP-RK3 sqrt(3), TVD-RK2 none
  CHECK(sc::stable(sc::VERLET, 1.999, 0.0, 0.0) && !sc::stable(sc::VERLET, 2.001, 0.0, 0.0));
  CHECK(sc::stable(sc::RK3, 1.731, 0.0, 0.0) && !sc::stable(sc::RK3, 1.733, 0.0, 0.0));
  CHECK(!sc::stable(sc::RK2, 0.1, 0.0, 0.0));
  // the damping limits on the real axis: 2 for TVD-RK2 and the leapfrog, 2.51 for SSP-RK3
  CHECK(sc::stable(sc::RK2, 0.0, 1.999, 0.0) && !sc::stable(sc::RK2, 0.0, 2.001, 0.0));
  CHECK(sc::stable(sc::RK3, 0.0, 2.5, 0.0) && !sc::stable(sc::RK3, 0.0, 2.52, 0.0));
  CHECK(sc::stable(sc::VERLET, 0.0, 1.0, 0.99) && !sc::stable(sc::VERLET, 0.0, 1.0, 1.01));
  // the fastest waves feel a share of the strongest D4: it shifts the leapfrog's wave limit a little
  CHECK(sc::stable(sc::VERLET, 1.9, 0.1, 0.0) && !sc::stable(sc::VERLET, 1.99, 1.0, 0.0));
  // TVD-RK2's waves need D4: |A|^2 = 1 + y^4/4 - 2 x, and the fastest waves feel kTopCoupling of x4
  const double y = 0.6, need = std::pow(y, 4) / (8.0 * sc::kTopCoupling);
  CHECK(sc::stable(sc::RK2, y, 1.5 * need, 0.0));
  CHECK(!sc::stable(sc::RK2, y, 0.5 * need, 0.0));
  // the largest stable cfl for a fastest wave y1 per unit cfl: 2 / y1 for the leapfrog
  CHECK_NEAR(sc::max_stable_cfl(sc::VERLET, 2.31, 0.0, 0.0), 2.0 / 2.31, 1e-9);
  CHECK(sc::max_stable_cfl(sc::VERLET, 2.31, 1.0, 0.0) < 2.0 / 2.31);
  CHECK_NEAR(sc::max_stable_cfl(sc::RK3, 2.31, 0.0, 0.0), std::sqrt(3.0) / 2.31, 1e-9);
  // TVD-RK2 without D4 is stable at no cfl; with D4 at some, and not beyond the real-axis limit
  CHECK(sc::max_stable_cfl(sc::RK2, 2.31, 0.0, 0.0) == 0.0);
  const double a = sc::max_stable_cfl(sc::RK2, 2.31, 5.0, 0.0);
  CHECK(a > 0.2 && a * 5.0 <= 2.0 + 1e-9 && sc::stable(sc::RK2, a * 2.31, a * 5.0, 0.0));
  // the measured limits of the bending column (y1 = 2.38, D4 rate per unit kappa4 40.5)
  const double verlet = sc::max_stable_cfl(sc::VERLET, 2.38, 40.5 / 32, 0.0);
  const double rk3 = sc::max_stable_cfl(sc::RK3, 2.38, 40.5 / 32, 0.0);
  const double rk2 = sc::max_stable_cfl(sc::RK2, 2.38, 40.5 / 8, 0.0);
  CHECK_MSG(verlet > 0.78 && verlet < 0.82, verlet);
  CHECK_MSG(rk3 > 0.83 && rk3 < 0.9, rk3);
  CHECK_MSG(rk2 > 0.37 && rk2 < 0.40, rk2);
  CHECK(sc::kDefaultCfl[sc::VERLET] < 2.0 / 2.31);
}
