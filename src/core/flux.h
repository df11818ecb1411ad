/* pfsph core -- the momentum flux and the deformation-gradient rate of the p-F system.
 *
 *   dp_a/dt = sum_b V_b (P_a G_ab - P_b G_b'a) + rho0 b_a   (docs/theory.md (20)-(21))
 *   dF_a/dt = sum_b V_b (v_b' - v_a) (x) G_ab                                        (docs/theory.md (22))
 * With the stored T G_b'a and the image stress P_b' = S P_b T the bond term is
 * -S (P_b (T G_b'a)); the self part P_a sum_b V_b G_ab is added once after the loop (its sum is a
 * reference constant, layout::kSumGrad). */
#ifndef PFSPH_CORE_FLUX_H
#define PFSPH_CORE_FLUX_H

#include "layout.h"
#include "material.h"
#include "operators.h"

namespace pfsph {
namespace flux {

  // one bond's share of the stress flux: R_a -= S_a (P_b T G_b'a)_a
  template <int D, bool IMG> inline void stress_bond(double *R, const double *Pj, const double *TGba, const double *s)
  {
    for (int a = 0; a < D; a++) {
      double pg = 0.0;
      for (int c = 0; c < D; c++) pg += Pj[D * a + c] * TGba[c];
      R[a] -= IMG ? s[a] * pg : pg;
    }
  }

  // one bond's share of dF/dt (the corrected gradient of v): dF_ac += (v_b' - v_a)_a G_ab,c
  template <int D, bool IMG>
  inline void defgrad_bond(double *dF, const double *vj, const double *vi, const double *Gab, const double *s)
  {
    for (int a = 0; a < D; a++) {
      const double dv = image_value<IMG>(s, a, vj[a]) - vi[a];
      for (int c = 0; c < D; c++) dF[D * a + c] += dv * Gab[c];
    }
  }

  // R + P_a sum_b V_b G_ab: the particle's own share of the flux
  template <int D> inline void add_self_flux(Vec<D> &R, const double *Pi, const Vec<D> &sum_grad)
  {
    R.noalias() += Eigen::Map<const RowMat<D>>(Pi) * sum_grad;
  }

}    // namespace flux
}    // namespace pfsph
#endif
