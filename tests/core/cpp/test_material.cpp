/* material.h and material_file.h: P = dpsi/dF by finite differences for every model and dimension,
 * zero stress at F = I and for a rigid rotation (neo-Hookean), frame invariance, the elastic
 * constants, the pressure definitions, and the errors that name the bad keyword. */
#include "check.h"
#include "material.h"
#include "material_file.h"

#include <Eigen/Dense>

#include <random>
#include <sstream>

using pfsph::Mat;
using pfsph::Material;

namespace {
Material make(const char *model, int dim, double nu = 0.3)
{
  return Material(model, {{"rho", 1100.0}, {"E", 17e6}, {"nu", nu}}, dim);
}

template <int D> Mat<D> random_F(std::mt19937 &rng, double amp)
{
  std::normal_distribution<double> g(0.0, amp);
  Mat<D> F = Mat<D>::Identity();
  for (int a = 0; a < D; a++)
    for (int b = 0; b < D; b++) F(a, b) += g(rng);
  return F;
}

template <int D> void check_pk1_is_energy_gradient(const Material &m, std::mt19937 &rng)
{
  for (int trial = 0; trial < 5; trial++) {
    const Mat<D> F = random_F<D>(rng, 0.15);
    CHECK(F.determinant() > 0.3);
    const Mat<D> P = m.pk1<D>(F);
    const double e = 1e-6;
    for (int a = 0; a < D; a++)
      for (int b = 0; b < D; b++) {
        Mat<D> Fp = F, Fm = F;
        Fp(a, b) += e;
        Fm(a, b) -= e;
        const double dpsi = (m.energy<D>(Fp) - m.energy<D>(Fm)) / (2 * e);
        CHECK_NEAR(P(a, b), dpsi, 1e-6 * P.norm() + 1e-3);
      }
  }
}
}    // namespace

TEST(material_pk1_is_the_energy_gradient)
{
  std::mt19937 rng(3);
  for (const char *model : {"linear", "neohookean"}) {
    check_pk1_is_energy_gradient<1>(make(model, 1), rng);
    check_pk1_is_energy_gradient<2>(make(model, 2), rng);
    check_pk1_is_energy_gradient<3>(make(model, 3), rng);
  }
}

TEST(material_neohookean_zero_stress_under_rotation_and_frame_invariant)
{
  const Material m = make("neohookean", 3, 0.45);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  CHECK(m.pk1<3>(R).norm() < 1e-12 * m.mu());
  CHECK(std::fabs(m.energy<3>(R)) < 1e-12 * m.mu());
  std::mt19937 rng(5);
  const Mat<3> F = random_F<3>(rng, 0.2);
  // P(R F) = R P(F) and psi(R F) = psi(F)
  CHECK((m.pk1<3>(R * F) - R * m.pk1<3>(F)).norm() < 1e-9 * m.pk1<3>(F).norm());
  CHECK_NEAR(m.energy<3>(R * F), m.energy<3>(F), 1e-9 * std::fabs(m.energy<3>(F)));
}

TEST(material_constants)
{
  const Material m = make("neohookean", 3, 0.45);
  const double E = 17e6, nu = 0.45;
  CHECK_NEAR(m.mu(), E / (2 * (1 + nu)), 1e-6);
  CHECK_NEAR(m.kappa(), E / (3 * (1 - 2 * nu)), 1e-3);
  CHECK_NEAR(m.lambda(), E * nu / ((1 + nu) * (1 - 2 * nu)), 1e-3);
  CHECK_NEAR(m.cp(), std::sqrt((m.lambda() + 2 * m.mu()) / 1100.0), 1e-9);
  // the same material from (mu, kappa)
  const Material k("neohookean", {{"rho", 1100.0}, {"mu", m.mu()}, {"kappa", m.kappa()}}, 3);
  CHECK_NEAR(k.E(), E, 1e-6 * E);
  CHECK_NEAR(k.nu(), nu, 1e-12);
  // the 1D linear rod: P = E (F - 1), c = sqrt(E / rho)
  const Material rod("linear", {{"rho", 8000.0}, {"E", 200e9}}, 1);
  CHECK_NEAR(rod.cp(), 5000.0, 1e-9);
  Mat<1> F;
  F(0, 0) = 1.001;
  CHECK_NEAR(rod.pk1<1>(F)(0, 0), 200e6, 1e-3);
}

TEST(material_pressure_definitions)
{
  // neo-Hookean: -kappa (J - 1); linear: -kappa tr(eps) (plane strain included)
  const Material nh = make("neohookean", 3);
  Mat<3> F = Mat<3>::Identity() * 1.01;
  CHECK_NEAR(nh.pressure<3>(F), -nh.kappa() * (F.determinant() - 1.0), 1e-6);
  const Material lin = make("linear", 2);
  Mat<2> F2 = Mat<2>::Identity();
  F2(0, 0) = 1.002;
  F2(1, 1) = 0.999;
  CHECK_NEAR(lin.pressure<2>(F2), -lin.kappa() * 0.001, 1e-6);
  // the 2D linear pressure is -tr(sigma)/3 of the plane-strain stress, sigma_33 included
  const Mat<2> P = lin.pk1<2>(F2);
  const double s33 = lin.lambda() * 0.001;
  CHECK_NEAR(lin.pressure<2>(F2), -(P.trace() + s33) / 3.0, 1e-6);
}

TEST(material_errors_name_the_keyword)
{
  CHECK_THROWS(Material("rubber", {{"rho", 1.0}, {"E", 1.0}, {"nu", 0.3}}, 3), "unknown material model 'rubber'");
  CHECK_THROWS(Material("linear", {{"E", 1.0}, {"nu", 0.3}}, 3), "rho");
  CHECK_THROWS(Material("linear", {{"rho", -1.0}, {"E", 1.0}, {"nu", 0.3}}, 3), "rho must be > 0");
  CHECK_THROWS(Material("linear", {{"rho", 1.0}, {"E", 1.0}, {"nu", 0.5}}, 3), "nu must be in (-1, 0.5)");
  CHECK_THROWS(Material("linear", {{"rho", 1.0}, {"E", 1.0}}, 3), "nu is missing");
  CHECK_THROWS(Material("linear", {{"rho", 1.0}, {"E", 1.0}, {"nu", 0.3}, {"mu", 1.0}}, 3), "not both");
  CHECK_THROWS(Material("linear", {{"rho", 1.0}, {"mu", 1.0}}, 3), "kappa must be > 0");
  CHECK_THROWS(Material("linear", {{"rho", 1.0}}, 3), "elastic constants missing");
  CHECK(Material::is_parameter("kappa") && !Material::is_parameter("units") && !Material::is_parameter("model"));
}

TEST(material_file_parses_and_names_errors)
{
  std::istringstream good("# rubber\nunits si\nmodel neohookean  # the seed's\nrho 1100\nE 17e6\n\nnu 0.45\n");
  const pfsph::MaterialSpec s = pfsph::parse_material_file(good, "rubber.pfsph", "si");
  CHECK(s.model == "neohookean");
  CHECK(s.par.size() == 3 && s.par.at("rho") == 1100.0 && s.par.at("E") == 17e6 && s.par.at("nu") == 0.45);
  auto parse = [](const std::string &text, const std::string &units = "si") {
    std::istringstream in(text);
    return pfsph::parse_material_file(in, "m.pfsph", units);
  };
  CHECK_THROWS(parse("model linear\n"), "must start with 'units <style>', found model");
  CHECK_THROWS(parse("units cgs\n"), "is in units cgs, the simulation uses units si");
  CHECK_THROWS(parse("units si\nrho\n"), "m.pfsph line 2: keyword rho has no value");
  CHECK_THROWS(parse("units si\nrho abc\n"), "line 2: the value of rho must be a floating point number, got 'abc'");
  CHECK_THROWS(parse("units si\nrho 1e3x\n"), "floating point");
  CHECK_THROWS(parse("units si\ncolour red\n"), "line 2: unknown material keyword colour");
  CHECK_THROWS(parse("# nothing\n"), "has no 'units' line");
}
