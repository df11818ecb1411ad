/* pfsph -- a small C interface to the LAMMPS-free core (kernel.h, material.h), loaded by the
 * unit tests through ctypes.  Not used by the plugin itself. */
#include "kernel.h"
#include "material.h"
#include "exact_sum.h"

#include <cstring>
#include <map>
#include <string>

extern "C" {

// W, (1/r) dW/dr and the Laplacian of the Wendland C2 kernel at distance r
__attribute__((visibility("default"))) int pfsph_kernel_eval(int dim, double h, double r, double *out)
{
  try {
    const pfsph::WendlandC2 k(dim, h);
    const auto v = k.eval(r);
    out[0] = v.w;
    out[1] = v.dw_r;
    out[2] = v.lap;
    return 0;
  } catch (...) {
    return 1;
  }
}

// P(F) (row-major 3x3, the top-left dim x dim block used) and psi(F) of a material;
// model 0 linear, 1 neohookean; par = {rho, E, nu}; returns 0 on success
__attribute__((visibility("default"))) int pfsph_material_eval(int model, int dim, const double *par, const double *F,
                                                               double *P, double *psi, double *cp)
{
  try {
    std::map<std::string, double> p{{"rho", par[0]}, {"E", par[1]}, {"nu", par[2]}};
    const pfsph::Material m(model == 0 ? "linear" : "neohookean", p, dim);
    *cp = m.cp();
    std::memset(P, 0, 9 * sizeof(double));
    if (dim == 1) {
      pfsph::Mat<1> f;
      f(0, 0) = F[0];
      P[0] = m.pk1<1>(f)(0, 0);
      *psi = m.energy<1>(f);
    } else if (dim == 2) {
      pfsph::Mat<2> f;
      for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++) f(a, b) = F[3 * a + b];
      const auto Pm = m.pk1<2>(f);
      for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++) P[3 * a + b] = Pm(a, b);
      *psi = m.energy<2>(f);
    } else {
      pfsph::Mat<3> f;
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) f(a, b) = F[3 * a + b];
      const auto Pm = m.pk1<3>(f);
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) P[3 * a + b] = Pm(a, b);
      *psi = m.energy<3>(f);
    }
    return 0;
  } catch (...) {
    return 1;
  }
}

// the exact, order-independent sum of n doubles (the projection's accumulator), on nth threads
__attribute__((visibility("default"))) double pfsph_exact_sum(const double *x, int n, int nth)
{
  pfsph::ExactSum s(1);
  s.add_all(x, n, nth);
  double out = 0.0;
  s.local(&out);
  return out;
}
}
