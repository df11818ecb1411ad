/* pfsph core -- the Wendland C2 ("quintic") kernel (docs/theory.md (7)-(9)).
 *
 * With q = r/h and support q in [0, 2),
 *   W(q)    = alpha_d (1 - q/2)^4 (2q + 1),   alpha_1 = 3/(4h), alpha_2 = 7/(4 pi h^2),
 *                                             alpha_3 = 21/(16 pi h^3)
 *   (1/r) dW/dr = -(5 alpha_d / h^2) (1 - q/2)^3                  (finite as r -> 0)
 *   lap W   = -(5 alpha_d / h^2) (1 - q/2)^2 [ (1 - 2q) + (d - 1)(1 - q/2) ]
 * The same quintic formula is used in 1D, 2D and 3D (one code path). */
#ifndef PFSPH_CORE_KERNEL_H
#define PFSPH_CORE_KERNEL_H

#include <cmath>
#include <stdexcept>
#include <string>

namespace pfsph {

struct KernelValue {
  double w;       // W(r)
  double dw_r;    // (1/r) dW/dr, so that grad W = dw_r * (X - X_b)
  double lap;     // Laplacian of W in d dimensions
};

class WendlandC2 {
 public:
  WendlandC2(int dim, double h) : dim_(dim), h_(h)
  {
    if (dim < 1 || dim > 3) throw std::invalid_argument("kernel: dim must be 1, 2 or 3");
    if (!(h > 0.0)) throw std::invalid_argument("kernel: h must be > 0, got " + std::to_string(h));
    constexpr double pi = 3.14159265358979323846;
    if (dim == 1) alpha_ = 3.0 / (4.0 * h);
    else if (dim == 2) alpha_ = 7.0 / (4.0 * pi * h * h);
    else alpha_ = 21.0 / (16.0 * pi * h * h * h);
  }

  double h() const { return h_; }
  int dim() const { return dim_; }
  double support() const { return 2.0 * h_; }

  // W, (1/r) dW/dr and the Laplacian at distance r (zero outside the support)
  KernelValue eval(double r) const
  {
    const double q = r / h_;
    if (q >= 2.0) return {0.0, 0.0, 0.0};
    const double s = 1.0 - 0.5 * q;
    const double s2 = s * s;
    const double c = 5.0 * alpha_ / (h_ * h_);
    KernelValue k;
    k.w = alpha_ * s2 * s2 * (2.0 * q + 1.0);
    k.dw_r = -c * s2 * s;
    k.lap = -c * s2 * ((1.0 - 2.0 * q) + (dim_ - 1) * s);
    return k;
  }

  // W(r) from the stored positive-weight Laplacian weight d2w = 2 |dW/dr| / r of a bond: for
  // this kernel W / (2 |W'| / r) = (1 - q/2) (2q + 1) h^2 / 10, so no kernel evaluation is needed
  double w_from_d2(double d2w, double r) const
  {
    const double q = r / h_;
    return d2w * (1.0 - 0.5 * q) * (2.0 * q + 1.0) * (0.1 * h_ * h_);
  }

 private:
  int dim_;
  double h_;
  double alpha_;
};

}    // namespace pfsph
#endif
