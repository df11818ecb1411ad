/* projection.h: after the projection the residual exerts exactly the external force and torque
 * (here the body force's) about the lever arms, in 3D and in 2D (docs/theory.md (44)-(47)); it
 * leaves a residual that already does alone; the terms use the end-of-step lever arm when asked. */
#include "check.h"
#include "exact_sum.h"
#include "projection.h"

#include <random>
#include <vector>

namespace pr = pfsph::projection;

namespace {
struct Cloud {
  int n, dim;
  std::vector<double> x, v, vn, f, V, m, lever, terms;
  double g[3] = {0.3, -9.81, 1.2};
};

Cloud cloud(int n, int dim, unsigned seed)
{
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  Cloud c{n, dim, {}, {}, {}, {}, {}, {}, {}, {}};
  c.x.resize(3 * n);
  c.v.resize(3 * n);
  c.vn.resize(3 * n);
  c.f.resize(3 * n);
  for (int i = 0; i < 3 * n; i++) {
    c.x[i] = 1.0 + n01(rng);
    c.v[i] = n01(rng);
    c.vn[i] = n01(rng);
    c.f[i] = 1e3 * n01(rng);
  }
  for (int i = 0; i < n; i++) {
    c.V.push_back(0.5 + 0.1 * std::fabs(n01(rng)));
    c.m.push_back(1000.0 * c.V.back());
    for (int a = dim; a < 3; a++) c.x[3 * i + a] = c.v[3 * i + a] = c.vn[3 * i + a] = c.f[3 * i + a] = 0.0;
  }
  c.lever.resize(3 * n);
  c.terms.resize(pr::used_count(dim) * n);
  return c;
}

// project the cloud's residual; returns the force and torque errors relative to their scale
void project(Cloud &c, bool end_of_step, double half_dt, double &eforce, double &etorque)
{
  for (int i = 0; i < c.n; i++)
    pr::particle_terms(c.dim, c.V[i], c.m[i], &c.x[3 * i], &c.v[3 * i], &c.vn[3 * i], &c.f[3 * i], c.g, end_of_step,
                       half_dt, &c.lever[3 * i], &c.terms[pr::used_count(c.dim) * i]);
  pfsph::ExactSum sums(pr::used_count(c.dim));
  sums.add_all(c.terms.data(), c.n, 1);
  double all[pr::kTerms];
  sums.local(all);
  Eigen::Vector3d lam, beta;
  pr::solve(c.dim, all, lam, beta);
  for (int i = 0; i < c.n; i++) pr::correct(c.dim, c.V[i], &c.lever[3 * i], pr::Multipliers(lam, beta), &c.f[3 * i]);
  Eigen::Vector3d F(0, 0, 0), T(0, 0, 0), Fe(0, 0, 0), Te(0, 0, 0);
  double scale = 0.0;
  for (int i = 0; i < c.n; i++) {
    const Eigen::Vector3d xh(c.lever[3 * i], c.lever[3 * i + 1], c.lever[3 * i + 2]);
    const Eigen::Vector3d fi(c.f[3 * i], c.f[3 * i + 1], c.f[3 * i + 2]);
    Eigen::Vector3d gi(c.g[0], c.g[1], c.g[2]);
    for (int a = c.dim; a < 3; a++) gi[a] = 0.0;
    F += fi;
    T += xh.cross(fi);
    Fe += c.m[i] * gi;
    Te += xh.cross(c.m[i] * gi);
    scale += fi.norm();
  }
  eforce = (F - Fe).norm() / scale;
  // in 2D only the z torque is constrained
  etorque = (c.dim == 2 ? std::fabs(T[2] - Te[2]) : (T - Te).norm()) / (scale * 3.0);
}
}    // namespace

TEST(projection_restores_the_external_force_and_torque)
{
  for (int dim : {3, 2}) {
    for (bool eos : {false, true}) {
      Cloud c = cloud(50, dim, 3 + dim);
      double ef, et;
      project(c, eos, 0.01, ef, et);
      CHECK_MSG(ef < 1e-14 && et < 1e-14, "dim " << dim << ": force error " << ef << ", torque error " << et);
      if (eos)
        for (int a = 0; a < dim; a++) CHECK_NEAR(c.lever[a], c.x[a] + 0.01 * (c.v[a] - c.vn[a]), 1e-15);
    }
  }
}

TEST(projection_1d_only_the_force)
{
  Cloud c = cloud(20, 1, 9);
  double ef, et;
  project(c, false, 0.0, ef, et);
  CHECK(ef < 1e-14);
}

TEST(projection_leaves_a_balanced_residual_alone)
{
  // f_a = m_a g already exerts the external force and torque: lambda = beta = 0
  Cloud c = cloud(30, 3, 1);
  for (int i = 0; i < c.n; i++)
    for (int a = 0; a < 3; a++) c.f[3 * i + a] = c.m[i] * c.g[a];
  const std::vector<double> before = c.f;
  double ef, et;
  project(c, false, 0.0, ef, et);
  double worst = 0.0;
  for (int i = 0; i < 3 * c.n; i++)
    worst = std::max(worst, std::fabs(c.f[i] - before[i]) / std::fabs(before[i] + 1e-300));
  CHECK_MSG(worst < 1e-10, "largest relative change " << worst);
}

TEST(projection_terms_of_2d_and_1d_are_the_3d_terms_with_the_zero_ones_left_out)
{
  // the 1D and 2D bodies sum only the terms their solve reads: bit for bit the 3D terms of the
  // same particle (its components beyond dim zero), so leaving the others out changes nothing
  for (int dim : {1, 2}) {
    Cloud c = cloud(40, dim, 11 + dim);
    for (int i = 0; i < c.n; i++) {
      const double *xh = &c.x[3 * i];
      double g[3] = {c.g[0], c.g[1], c.g[2]};
      for (int a = dim; a < 3; a++) g[a] = 0.0;
      const double share[3] = {0.0, 0.0, 0.25 * c.f[3 * i]};
      for (const double *ts : {(const double *) nullptr, share}) {
        double full[pr::kTerms], part[pr::kTerms];
        pr::terms_at(3, c.V[i], c.m[i], xh, &c.f[3 * i], g, ts, full);
        pr::terms_at(dim, c.V[i], c.m[i], xh, &c.f[3 * i], g, ts, part);
        for (int k = 0; k < pr::used_count(dim); k++)
          CHECK_MSG(part[k] == full[pr::used_terms(dim)[k]], "dim " << dim << " term " << pr::used_terms(dim)[k]);
      }
    }
  }
}
