/* pfsph core -- failure detectors of the discrete solution (docs/theory.md (66)-(69)).
 *
 * Per particle, from the current state:
 *   smoothed pressure  S(pi)_a = sum_b V_b pi_b' W_ab / sum_b V_b W_ab   (the particle included)
 *   hourglass error    mean over bonds of |F_a X_ab - x_ab| / |X_ab|       (Ganzenmueller)
 * Over a group (the sums of rank-local parts, reduced by the caller):
 *   eta_p = |pi - S(pi)|_V / |pi - pibar|_V            pressure roughness
 *   c_N   = |sum V (pi - pibar) s| / sum V |pi - pibar|, s = (-1)^(i+j+k) of the lattice index
 *   rough = |pi - S(pi)|_V / max |pi|                  roughness with a fixed normaliser */
#ifndef PFSPH_CORE_DETECTORS_H
#define PFSPH_CORE_DETECTORS_H

#include "kernel.h"
#include "layout.h"
#include "material.h"
#include "mirror.h"
#include "operators.h"

#include <algorithm>
#include <cmath>

namespace pfsph {
namespace detectors {

  /* out[i] = {smoothed pressure, hourglass error, pressure} of the owned particles, from
   * u = x - X0 and the pressure (slot layout::kSlotPressure of pv) of owned and ghost particles;
   * V_b W_ab comes from the stored D2 weight (WendlandC2::w_from_d2) */
  template <int D> void per_particle(int nlocal, const WendlandC2 &kernel, const BondStreams &b,
                                     const MirrorImages &img, const double *vol, double *const *F, double *const *u,
                                     const double *pv, double *const *out, int nth)
  {
    const double w00 = kernel.eval(0.0).w;
#pragma omp parallel for schedule(dynamic, 256) num_threads(nth) if (nth > 1)
    for (int i = 0; i < nlocal; i++) {
      const Mat<D> Fi = load_F<D>(F[i]);
      double ui[D];
      for (int a = 0; a < D; a++) ui[a] = u[i][a];
      const double w0 = vol[i] * w00;
      const double pi_i = pv[layout::kStrideV * i + layout::kSlotPressure];
      double wsum = w0, psm = w0 * pi_i, hg = 0.0;
      const int *pj = b.plocal[i], *pc = b.pcode[i];
      const int np = b.npartner[i];
      for (int k = 0; k < np; k++) {
        double ctmp[D + 1];
        const double *bx = bond_c<D>(b, img, i, k, ctmp);
        const int j = pj[k];
        const int code = pc[k];
        const double *s = img.sign(code);
        Vec<D> dX, dx;
        for (int a = 0; a < D; a++) {
          dX[a] = bx[1 + a];
          dx[a] = dX[a] + s[a] * u[j][a] - ui[a];
        }
        const double r = dX.norm();
        const double w = kernel.w_from_d2(bx[0], r);
        wsum += w;
        psm += w * img.pressure_sign(code) * pv[layout::kStrideV * j + layout::kSlotPressure];
        hg += (Fi * dX - dx).norm() / r;
      }
      out[i][0] = wsum > 0.0 ? psm / wsum : pi_i;
      out[i][1] = np > 0 ? hg / np : 0.0;
      out[i][2] = pi_i;
    }
  }

  // rank-local sums over a group (mask[i] & groupbit), in two passes around the mean pressure
  struct Sums {
    double first[3] = {0.0, 0.0, 0.0};          // V, V pi, V hg
    double pmax = 0.0;                          // max |pi|
    double second[4] = {0.0, 0.0, 0.0, 0.0};    // V (pi - S pi)^2, V (pi - pibar)^2, V |pi - pibar|, V (pi - pibar) s
  };

  inline void first_sums(int nlocal, const int *mask, int groupbit, const double *vol, double *const *det, Sums &s)
  {
    for (int i = 0; i < nlocal; i++) {
      if (!(mask[i] & groupbit)) continue;
      const double V = vol[i];
      s.first[0] += V;
      s.first[1] += V * det[i][2];
      s.first[2] += V * det[i][1];
      s.pmax = std::max(s.pmax, std::fabs(det[i][2]));
    }
  }

  // the parity s of a particle's lattice index counted from the body's lowest reference coordinate lo
  inline double lattice_parity(int dim, const double *X0, const double *lo, double dx)
  {
    long parity = 0;
    for (int a = 0; a < dim; a++) parity += std::lround((X0[a] - lo[a]) / dx);
    return (parity & 1) ? -1.0 : 1.0;
  }

  inline void second_sums(int nlocal, int dim, const int *mask, int groupbit, const double *vol, double *const *det,
                          double *const *X0, const double *lo, double dx, double pbar, Sums &s)
  {
    for (int i = 0; i < nlocal; i++) {
      if (!(mask[i] & groupbit)) continue;
      const double V = vol[i];
      const double p = det[i][2];
      s.second[0] += V * (p - det[i][0]) * (p - det[i][0]);
      s.second[1] += V * (p - pbar) * (p - pbar);
      s.second[2] += V * std::fabs(p - pbar);
      s.second[3] += V * (p - pbar) * lattice_parity(dim, X0[i], lo, dx);
    }
  }

  // {eta_p, c_N, mean hourglass error, fixed-normaliser roughness} from the global sums
  inline void finish(const double *first, double pmax, const double *second, double *out)
  {
    out[0] = second[1] > 0.0 ? std::sqrt(second[0] / second[1]) : 0.0;
    out[1] = second[2] > 0.0 ? std::fabs(second[3]) / second[2] : 0.0;
    out[2] = first[0] > 0.0 ? first[2] / first[0] : 0.0;
    out[3] = (pmax > 0.0 && first[0] > 0.0) ? std::sqrt(second[0] / first[0]) / pmax : 0.0;
  }

}    // namespace detectors
}    // namespace pfsph
#endif
