/* pfsph core -- constitutive models (docs/theory.md §9).
 *
 * Each material derives its constants once (mu, lambda, kappa and the
 * p-wave speed c_p) and returns the first Piola-Kirchhoff stress P(F) and the stored energy
 * density psi(F) in D = 1, 2 (plane strain) or 3 dimensions.
 *   linear      P = lambda tr(eps) I + 2 mu eps,  eps = sym(F - I)   (1D: P = E (F - 1))
 *   neohookean  P = mu J^{-2/3} (F - (F:F)/3 F^{-T}) + kappa (J - 1) H,  H = J F^{-T}
 *               psi = kappa/2 (J - 1)^2 + mu/2 (J^{-2/3} F:F - 3)
 * In 2D and 1D the neo-Hookean F is embedded in 3D with F33 = 1 (and F22 = 1 in 1D), so F:F
 * carries the +1 (+2) of the out-of-plane directions. */
#ifndef PFSPH_CORE_MATERIAL_H
#define PFSPH_CORE_MATERIAL_H

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>

namespace pfsph {

template <int D> using Mat = Eigen::Matrix<double, D, D>;
template <int D> using Vec = Eigen::Matrix<double, D, 1>;

class Material {
 public:
  enum Model { LINEAR = 0, NEOHOOKEAN = 1 };

  Material() = default;

  // build from a model name and a map of parameters {E, nu, rho} or {mu, kappa, rho};
  // throws std::invalid_argument naming the bad keyword or value
  Material(const std::string &model, const std::map<std::string, double> &par, int dim) : dim_(dim)
  {
    if (model == "linear") model_ = LINEAR;
    else if (model == "neohookean") model_ = NEOHOOKEAN;
    else throw std::invalid_argument("unknown material model '" + model + "' (linear or neohookean)");
    auto get = [&](const char *k) { return par.count(k) ? par.at(k) : NAN; };
    rho0_ = get("rho");
    if (std::isnan(rho0_)) throw std::invalid_argument("rho (the reference density) is missing");
    if (!(rho0_ > 0.0)) throw std::invalid_argument("rho must be > 0, got " + num(rho0_));
    const double E = get("E"), nu = get("nu"), mu = get("mu"), kappa = get("kappa");
    const bool have_E = !std::isnan(E), have_mu = !std::isnan(mu);
    if (have_E && have_mu) throw std::invalid_argument("give either E nu or mu kappa, not both");
    if (have_E) {
      if (!(E > 0.0)) throw std::invalid_argument("E must be > 0, got " + num(E));
      if (std::isnan(nu)) {
        if (!(model_ == LINEAR && dim == 1)) throw std::invalid_argument("nu is missing");
        E_ = E;
        nu_ = 0.0;
      } else {
        if (!(nu > -1.0 && nu < 0.5)) throw std::invalid_argument("nu must be in (-1, 0.5), got " + num(nu));
        E_ = E;
        nu_ = nu;
      }
      mu_ = E_ / (2.0 * (1.0 + nu_));
      kappa_ = E_ / (3.0 * (1.0 - 2.0 * nu_));
    } else if (have_mu) {
      if (!(mu > 0.0)) throw std::invalid_argument("mu must be > 0, got " + num(mu));
      if (!(kappa > 0.0)) throw std::invalid_argument("kappa must be > 0, got " + num(kappa));
      mu_ = mu;
      kappa_ = kappa;
      E_ = 9.0 * kappa_ * mu_ / (3.0 * kappa_ + mu_);
      nu_ = (3.0 * kappa_ - 2.0 * mu_) / (2.0 * (3.0 * kappa_ + mu_));
    } else {
      throw std::invalid_argument("elastic constants missing: give E and nu, or mu and kappa");
    }
    if (!std::isnan(nu) && !have_E) throw std::invalid_argument("nu needs E");
    if (!std::isnan(kappa) && !have_mu) throw std::invalid_argument("kappa needs mu");
    lambda_ = kappa_ - 2.0 * mu_ / 3.0;
    // 1D linear: the uniaxial rod, P = E (F - 1); otherwise the p-wave modulus lambda + 2 mu
    modulus_ = (model_ == LINEAR && dim == 1) ? E_ : lambda_ + 2.0 * mu_;
    cp_ = std::sqrt(modulus_ / rho0_);
  }

  static bool is_model(const std::string &name) { return name == "linear" || name == "neohookean"; }
  // the parameter keywords of a material (pair_coeff line and material files)
  static bool is_parameter(const std::string &key)
  {
    return key == "rho" || key == "E" || key == "nu" || key == "mu" || key == "kappa";
  }
  Model model() const { return model_; }
  double rho0() const { return rho0_; }
  double E() const { return E_; }
  double nu() const { return nu_; }
  double mu() const { return mu_; }
  double lambda() const { return lambda_; }
  double kappa() const { return kappa_; }
  double cp() const { return cp_; }    // small-strain p-wave speed, used for dt and JST
  // -d pressure / dJ at the reference state: the modulus that turns the volumetric D4's pressure
  // field back into one of J (the 1D rod's pressure is -P/3 of its uniaxial stress)
  double pressure_modulus(int dim) const { return (model_ == LINEAR && dim == 1) ? E_ / 3.0 : kappa_; }

  // first Piola-Kirchhoff stress
  template <int D> Mat<D> pk1(const Mat<D> &F) const
  {
    if (model_ == LINEAR) {
      if (D == 1) return E_ * (F - Mat<D>::Identity());
      const Mat<D> eps = 0.5 * (F + F.transpose()) - Mat<D>::Identity();
      return lambda_ * eps.trace() * Mat<D>::Identity() + 2.0 * mu_ * eps;
    }
    const double J = F.determinant();
    const Mat<D> FinvT = F.inverse().transpose();
    const double FF = F.squaredNorm() + (3 - D);    // out-of-plane stretches are 1
    const double Jm23 = std::pow(J, -2.0 / 3.0);
    return mu_ * Jm23 * (F - (FF / 3.0) * FinvT) + kappa_ * (J - 1.0) * J * FinvT;
  }

  // stored energy per unit reference volume
  template <int D> double energy(const Mat<D> &F) const
  {
    if (model_ == LINEAR) {
      if (D == 1) return 0.5 * E_ * (F(0, 0) - 1.0) * (F(0, 0) - 1.0);
      const Mat<D> eps = 0.5 * (F + F.transpose()) - Mat<D>::Identity();
      return 0.5 * lambda_ * eps.trace() * eps.trace() + mu_ * eps.squaredNorm();
    }
    const double J = F.determinant();
    const double FF = F.squaredNorm() + (3 - D);
    return 0.5 * kappa_ * (J - 1.0) * (J - 1.0) + 0.5 * mu_ * (std::pow(J, -2.0 / 3.0) * FF - 3.0);
  }

  // hydrostatic pressure, positive in compression: -tr(sigma)/3 (neo-Hookean: -kappa (J - 1);
  // linear: -kappa tr(eps), which includes the out-of-plane stress of plane strain;
  // the 1D rod: -P/3 of its uniaxial stress)
  template <int D> double pressure(const Mat<D> &F) const
  {
    if (model_ == NEOHOOKEAN) return -kappa_ * (F.determinant() - 1.0);
    if (D == 1) return -E_ * (F(0, 0) - 1.0) / 3.0;
    return -kappa_ * (F.trace() - D);
  }

 private:
  static std::string num(double v)
  {
    char buf[32];
    snprintf(buf, sizeof(buf), "%.9g", v);
    return buf;
  }
  Model model_ = LINEAR;
  int dim_ = 3;
  double rho0_ = 0, E_ = 0, nu_ = 0, mu_ = 0, lambda_ = 0, kappa_ = 0, modulus_ = 0, cp_ = 0;
};

}    // namespace pfsph
#endif
