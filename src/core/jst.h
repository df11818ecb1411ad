/* pfsph core -- Jameson-Schmidt-Turkel dissipation on the momentum (docs/theory.md §5).
 *
 * D4, energy-stable adjoint form (docs/theory.md (30)-(31)):
 *   (L v)_a  = sum_b V_b Lambda_ab (v_b' - v_a),  w_a = rho0_a (L v)_a
 *   D4_a     = -kappa4 c_p hmin^3 (sum_b V_b Lambda_b'a w_b' - s_a w_a),  s_a = sum_b V_b Lambda_ab
 * It vanishes on affine motion, conserves linear momentum exactly and only removes energy.
 * Pressure sensor (docs/theory.md (33)-(35)), from the first pass:
 *   theta_a = |sum_b V_b Lambda_ab (pi_b' - pi_a)| / (sum_b V_b |Lambda_ab| (|pi_b'| + |pi_a| + pi_peak) + floor)
 *   eps_a   = min(cap_a, (theta_a / sensor)^2), set to 0 below kSwitchMin
 * D2, switched positive-weight Laplacian of the motion less its local rigid rotation (docs/theory.md (36)):
 *   D2_a = kappa2 c_p hmin sum_b max(eps_a, eps_b') V_b 2|W'|/r rho0_ab (v_b' - v_a - (W F)_ab X_ab)
 * with W F = skew(grad v F^-1) F, split half and half between the two ends of the bond. */
#ifndef PFSPH_CORE_JST_H
#define PFSPH_CORE_JST_H

#include "layout.h"
#include "material.h"
#include "operators.h"

#include <algorithm>
#include <cmath>

namespace pfsph {
namespace jst {

  // defaults of formulation pF: kappa4 above the TVD-RK2 minimum (alpha h/dx)^3/8 = 1/135 at
  // cfl 0.3, hratio 1.3 (docs/theory.md (54)-(55)); a sensor-switched kappa2, so smooth fields see none
  constexpr double kKappa4Default = 1.0 / 8.0;
  constexpr double kKappa2Default = 1.0;
  // D2 switch eps = min(1, (theta / sensor)^2); kappa2 and sensor were chosen on the rod
  // (overshoot <= 15 % at tip-u RMS <= 1.1 %) and the low-dispersion cube (second order kept)
  constexpr double kSensorDefault = 0.015;
  // pressure differences below this fraction of the bulk modulus do not trigger the sensor
  constexpr double kSensorFloor = 1.0e-12;
  // largest dt times the D2 rate (Gershgorin bound) a particle may see: RK2 and leapfrog are
  // stable on the negative real axis up to 2, and D2 adds to the hyperbolic part's spectrum
  constexpr double kD2MaxStep = 0.75;
  // D2 switches below this value are set to 0 (the term is skipped for the bond)
  constexpr double kSwitchMin = 1.0e-2;

  // the coefficients of one evaluation
  struct Coefficients {
    double kappa4 = 0.0, kappa2 = 0.0, sensor = kSensorDefault;
    double c4 = 0.0;                // kappa4 c_p hmin^3
    double c2 = 0.0;                // kappa2 c_p hmin
    double z2 = 0.0;                // dt kappa2 c_p hmin 2: the D2 rate bound per unit sum V 2|W'|/r
    double pressure_scale = 0.0;    // pi_peak, the largest |pressure| of the run so far
    bool d4() const { return kappa4 > 0.0; }
    bool d2() const { return kappa2 > 0.0; }
  };
  inline Coefficients coefficients(double kappa4, double kappa2, double sensor, double cmax, double hmin, double dt,
                                   double pressure_scale)
  {
    Coefficients c;
    c.kappa4 = kappa4;
    c.kappa2 = kappa2;
    c.sensor = sensor;
    c.c4 = kappa4 * cmax * hmin * hmin * hmin;
    c.c2 = kappa2 * cmax * hmin;
    c.z2 = dt * kappa2 * cmax * hmin * 2.0;
    c.pressure_scale = pressure_scale;
    return c;
  }

  // one bond's share of L v (first pass): lv += V_b Lambda_ab (v_b' - v_a)
  template <int D> inline void laplacian_bond(double *lv, double lab, const double *dv)
  {
    for (int a = 0; a < D; a++) lv[a] += lab * dv[a];
  }

  // one bond's share of the sensor sums: num += V_b Lambda_ab pi_b', den += V_b |Lambda_ab| |pi_b'|
  inline void sensor_bond(double &num, double &den, double lab, double pi_j)
  {
    num += lab * pi_j;
    den += std::fabs(lab) * std::fabs(pi_j);
  }

  // the D2 switch of a particle from its sensor sums and reference constants (sums: layout::kSum*)
  inline double sensor_switch(double num, double den, double pi_i, const double *sums, double kappa_bulk,
                              const Coefficients &c)
  {
    // sum_b Lambda_ab (pi_b' - pi_a) and sum_b |Lambda_ab| (|pi_b'| + |pi_a| + pi_max)
    num -= pi_i * sums[layout::kSumLap];
    den += (std::fabs(pi_i) + c.pressure_scale) * sums[layout::kSumAbsLap];
    // pressure differences below 1e-12 of the bulk modulus are round-off, not a shock
    const double floor = kSensorFloor * kappa_bulk * sums[layout::kSumAbsLap];
    const double theta = std::fabs(num) / (den + floor);
    // the switch (theta / sensor)^2, capped at 1: a jump switches D2 fully on, smooth fields
    // (theta = O(dx^2)) leave it at O(dx^4)
    const double q = theta / c.sensor;
    // never let D2 alone leave the real-axis stability interval of the explicit scheme:
    // dt * kappa2 c hmin eps 2 sum_b V_b w_ab (its Gershgorin bound) stays <= kD2MaxStep
    const double zmax = c.z2 * sums[layout::kSumD2];
    const double cap = zmax > kD2MaxStep ? kD2MaxStep / zmax : 1.0;
    // below kSwitchMin the term would be negligible: skip its cost entirely
    const double sw = std::min(cap, q * q);
    return sw >= kSwitchMin ? sw : 0.0;
  }

  // W F with W = skew(grad v F^-1), the spin of the spatial velocity gradient mapped back to the
  // reference configuration: the rigid-rotation part of the motion that D2 leaves alone
  template <int D> inline void store_rigid_rotation(double *wf, const Mat<D> &gv, const Mat<D> &F)
  {
    const Mat<D> l = gv * F.inverse();
    Eigen::Map<RowMat<D>> out(wf);
    out = 0.5 * (l - l.transpose()) * F;
  }

  // one bond's share of the adjoint D4 (flux pass): d4 += V_b Lambda_b'a w_b'
  template <int D, bool IMG> inline void d4_bond(double *d4, double lba, const double *wj, const double *s)
  {
    for (int a = 0; a < D; a++) d4[a] += lba * image_value<IMG>(s, a, wj[a]);
  }

  // one bond's share of D2: d2 += wgt (v_b' - (W F)_b' X_ab / 2 - v_a), wdx += wgt X_ab, where the
  // image of (W F)_b X_ab is S (W F)_b T X_ab; wgt = eps V_b 2|W'|/r rho0_ab
  template <int D, bool IMG> inline void d2_bond(double *d2, double *wdx, double wgt, const double *vj,
                                                 const double *wfj, const double *dX, const double *vi, const double *s,
                                                 const double *t)
  {
    for (int a = 0; a < D; a++) {
      double gj = 0.0;
      for (int c = 0; c < D; c++) gj += wfj[D * a + c] * (IMG ? t[c] * dX[c] : dX[c]);
      d2[a] += wgt * ((IMG ? s[a] * (vj[a] - 0.5 * gj) : vj[a] - 0.5 * gj) - vi[a]);
      wdx[a] += wgt * dX[a];
    }
  }

  // the JST terms of particle a after its bond loop: R -= c4 (d4 - s_a w_a); R += c2 (d2 - (W F)_a wdx / 2)
  template <int D> inline void add_d4(Vec<D> &R, const Coefficients &c, const double *d4, double s_a, const Vec<D> &wi)
  {
    R -= c.c4 * (Eigen::Map<const Vec<D>>(d4) - s_a * wi);
  }
  template <int D>
  inline void add_d2(Vec<D> &R, const Coefficients &c, const double *d2, const double *wf_i, const double *wdx)
  {
    R +=
        c.c2 * (Eigen::Map<const Vec<D>>(d2) - 0.5 * Eigen::Map<const RowMat<D>>(wf_i) * Eigen::Map<const Vec<D>>(wdx));
  }

  // Gershgorin bounds of the adjoint Laplacian pair over particle i's bonds: (row, column) of
  // max_a (sum_b |Lambda_ab| V_b + |s_a|) and max_a (sum_b |Lambda_ba| V_b + |s_a|)
  template <int D> inline void laplacian_bound_bonds(int i, const BondStreams &b, double *r)
  {
    double row = 0.0, col = 0.0, s = 0.0;
    const double *ba = b.A[i], *bb = b.B[i];
    for (int k = 0; k < b.npartner[i]; k++, ba += b.na, bb += b.nb) {
      row += std::fabs(ba[D]);
      col += std::fabs(bb[D]);
      s += ba[D];
    }
    r[0] = std::max(r[0], row + std::fabs(s));
    r[1] = std::max(r[1], col + std::fabs(s));
  }

}    // namespace jst
}    // namespace pfsph
#endif
