/* pfsph core -- Jameson-Schmidt-Turkel dissipation on the momentum (docs/theory.md §5).
 *
 * D4, energy-stable adjoint form (docs/theory.md (30)-(31)):
 *   (L v)_a  = sum_b V_b Lambda_ab (v_b' - v_a),  w_a = rho0_a (L v)_a
 *   D4_a     = -kappa4 c_p hmin^3 (sum_b V_b Lambda_b'a w_b' - s_a w_a),  s_a = sum_b V_b Lambda_ab
 * It vanishes on affine motion, conserves linear momentum exactly and only removes energy.
 * The volumetric D4 (kappaj, off by default; docs/theory.md (32b)) applies it to J:
 *   dJ_a/dt += kappaj c_p hmin^3 / K (L* (L pi))_a, as the F rate (dJ/dt / (D J)) F (evaluation.h)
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

  // the 'peak' sensor's scale: D2 switch eps = min(1, (theta / sensor)^2) (the defaults of the
  // coefficients per scheme are in defaults.h)
  constexpr double kSensorDefault = 0.015;
  // pressure differences below this fraction of the bulk modulus do not trigger the sensor
  constexpr double kSensorFloor = 1.0e-12;
  // largest dt times the D2 rate (Gershgorin bound) a particle may see, unless the integrator's
  // stability margin (fix pfsph/integrate, schemes.h) is smaller
  constexpr double kD2MaxStep = 0.75;
  // D2 switches below this value are set to 0 (the term is skipped for the bond; 'peak' form)
  constexpr double kSwitchMin = 1.0e-2;

  /* The two forms of the pressure sensor (docs/theory.md (33)-(35)):
   *   peak        theta = |L pi| / sum |Lambda| (|pi_b'| + |pi_a| + pi_peak): the pressure level of
   *               the whole run as the scale; eps = (theta / sensor)^2, cut to 0 below kSwitchMin
   *   difference  theta = |L pi| / (sum |Lambda| |pi_b' - pi_a| + kLocalScale pi_loc sum |Lambda|),
   *               pi_loc = the largest |pi| of the particle and its partners: a normalised second
   *               difference, O(h/l) on a field smooth over a length l, O(1) at a jump; the switch
   *               rises continuously from 0 at theta = sensor to 1 at 2 sensor (smoothstep) */
  enum SensorForm { PEAK = 0, DIFFERENCE = 1 };
  constexpr const char *kSensorFormNames[] = {"peak", "difference"};
  constexpr double kSensorDifferenceDefault = 0.1;
  // the share of the local pressure level in the denominator of the 'difference' sensor: it keeps
  // smooth extrema (where the first differences vanish) below the threshold
  constexpr double kLocalScale = 0.05;
  // the curvature test's width: a bond whose two ends curve alike to within this fraction has its
  // D2 switch reduced (0.5, from benchmarks/dissipation.py; docs/choosing_settings.md)
  constexpr double kCurvatureGate = 0.5;
  inline double sensor_default(int form)
  {
    return form == PEAK ? kSensorDefault : kSensorDifferenceDefault;
  }

  // the dissipation settings fix pfsph/integrate gives pair_style pfsph
  struct Settings {
    double kappa4 = 0.0, kappa2 = 0.0;
    int form = PEAK;
    double sensor = kSensorDefault;
    double d2_cap = kD2MaxStep;    // the largest dt times the D2 rate bound of a particle
    double kappaj = 0.0;           // the volumetric D4 on J (docs/theory.md (32b)); 0: off
  };

  // the coefficients of one evaluation
  struct Coefficients {
    double kappa4 = 0.0, kappa2 = 0.0, sensor = kSensorDefault;
    int form = PEAK;
    double d2_cap = kD2MaxStep;
    double c4 = 0.0;                // kappa4 c_p hmin^3
    double c2 = 0.0;                // kappa2 c_p hmin
    double z2 = 0.0;                // dt kappa2 c_p hmin 2: the D2 rate bound per unit sum V 2|W'|/r
    double pressure_scale = 0.0;    // pi_peak, the largest |pressure| of the run so far
    double cj = 0.0;                // kappaj c_p hmin^3 / kappa_max: the volumetric D4's coefficient
    bool d4() const { return kappa4 > 0.0; }
    bool d2() const { return kappa2 > 0.0; }
    bool dj() const { return cj > 0.0; }
  };
  inline Coefficients coefficients(const Settings &s, double cmax, double hmin, double dt, double pressure_scale,
                                   double kappa_max = 0.0)
  {
    Coefficients c;
    const double kappa4 = s.kappa4, kappa2 = s.kappa2;
    c.kappa4 = kappa4;
    c.kappa2 = kappa2;
    c.sensor = s.sensor;
    c.form = s.form;
    c.d2_cap = s.d2_cap;
    c.c4 = kappa4 * cmax * hmin * hmin * hmin;
    c.c2 = kappa2 * cmax * hmin;
    c.z2 = dt * kappa2 * cmax * hmin * 2.0;
    c.pressure_scale = pressure_scale;
    if (s.kappaj > 0.0 && kappa_max > 0.0) c.cj = s.kappaj * cmax * hmin * hmin * hmin / kappa_max;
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
    const double cap = zmax > c.d2_cap ? c.d2_cap / zmax : 1.0;
    // below kSwitchMin the term would be negligible: skip its cost entirely
    const double sw = std::min(cap, q * q);
    return sw >= kSwitchMin ? sw : 0.0;
  }

  // one bond's share of the 'difference' sensor sums: num += V_b Lambda_ab pi_b',
  // den += V_b |Lambda_ab| |pi_b' - pi_a|, loc = max(loc, |pi_b'|)
  inline void sensor_bond_difference(double &num, double &den, double &loc, double lab, double pi_j, double pi_i)
  {
    num += lab * pi_j;
    den += std::fabs(lab) * std::fabs(pi_j - pi_i);
    loc = std::max(loc, std::fabs(pi_j));
  }

  // the sensor value theta of the 'difference' form
  inline double sensor_theta_difference(double num, double den, double loc, double pi_i, const double *sums,
                                        double kappa_bulk)
  {
    num -= pi_i * sums[layout::kSumLap];
    loc = std::max(loc, std::fabs(pi_i));
    const double floor = kSensorFloor * kappa_bulk * sums[layout::kSumAbsLap];
    return std::fabs(num) / (den + kLocalScale * loc * sums[layout::kSumAbsLap] + floor);
  }

  // the share of compression in the spatial velocity gradient l (Ducros): (div v)^2 /
  // ((div v)^2 + |curl v|^2), 1 for a compression wave, near 0 for shear, bending and rotation
  template <int D> inline double compression_share(const Mat<D> &l)
  {
    const double div = l.trace();
    const double curl2 = 0.5 * (l - l.transpose()).squaredNorm();
    const double d2 = div * div;
    return d2 > 0.0 ? d2 / (d2 + curl2) : 0.0;
  }

  // the D2 switch of the 'difference' form from xi = theta times the compression share: 0 up to
  // xi = sensor, then a smoothstep to 1 at 2 sensor, capped as the peak form's
  inline double switch_difference(double theta, double phi, const double *sums, const Coefficients &c)
  {
    const double t = std::min(1.0, std::max(0.0, theta * phi / c.sensor - 1.0));
    const double zmax = c.z2 * sums[layout::kSumD2];
    const double cap = zmax > c.d2_cap ? c.d2_cap / zmax : 1.0;
    return std::min(cap, t * t * (3.0 - 2.0 * t));
  }

  /* the curvature test of a D2 bond ('difference' form; docs/theory.md (35c)): from the second
   * differences q = L pi at its two ends, with rho = max(0, q_a q_b) / max(q_a^2, q_b^2) (the
   * ratio of the smaller to the larger curvature where both curve the same way, else 0), the bond's
   * switch is multiplied by g = min(1, (1 - rho) / kCurvatureGate). A smooth pressure extremum
   * curves alike at both ends (rho ~ 1: g ~ 0); a jump or a ripple of a few spacings changes the
   * sign or the size of the curvature across a bond (g = 1); an end where the sensor was not
   * evaluated (q = 0) leaves the bond as it was (g = 1). Symmetric in a and b, so the bond's D2
   * stays antisymmetric; g <= 1, so the stability cap still holds. */
  inline double curvature_gate(double qa, double qb)
  {
    const double qq = qa * qb;
    if (qq <= 0.0) return 1.0;
    return std::min(1.0, (1.0 - qq / std::max(qa * qa, qb * qb)) / kCurvatureGate);
  }

  // W F with W = skew(grad v F^-1), the spin of the spatial velocity gradient mapped back to the
  // reference configuration: the rigid-rotation part of the motion that D2 leaves alone
  template <int D> inline void store_rigid_rotation_of(double *wf, const Mat<D> &l, const Mat<D> &F)
  {
    Eigen::Map<RowMat<D>> out(wf);
    out = 0.5 * (l - l.transpose()) * F;
  }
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

  // the JST terms of particle a after its bond loop: D4_a = -c4 (d4 - s_a w_a) (the vector returned
  // is c4 (d4 - s_a w_a), subtracted from R); D2_a = c2 (d2 - (W F)_a wdx / 2)
  template <int D> inline Vec<D> d4_of(const Coefficients &c, const double *d4, double s_a, const Vec<D> &wi)
  {
    return c.c4 * (Eigen::Map<const Vec<D>>(d4) - s_a * wi);
  }
  template <int D> inline Vec<D> d2_of(const Coefficients &c, const double *d2, const double *wf_i, const double *wdx)
  {
    return c.c2 *
           (Eigen::Map<const Vec<D>>(d2) - 0.5 * Eigen::Map<const RowMat<D>>(wf_i) * Eigen::Map<const Vec<D>>(wdx));
  }

  // Gershgorin bounds of the adjoint Laplacian pair over particle i's bonds: (row, column) of
  // max_a (sum_b |Lambda_ab| V_b + |s_a|) and max_a (sum_b |Lambda_ba| V_b + |s_a|)
  template <int D> inline void laplacian_bound_bonds(int i, const BondStreams &b, double *r)
  {
    double row = 0.0, col = 0.0, s = 0.0;
    const double *ba = b.A[i], *bb = b.B[i];
    for (int k = 0; k < b.npartner[i]; k++, ba += b.na, bb += b.nb) {
      row += std::fabs(ba[D]);
      col += std::fabs((b.rev ? reverse_record(b, i, k, b.plocal[i][k]) : bb)[D]);
      s += ba[D];
    }
    r[0] = std::max(r[0], row + std::fabs(s));
    r[1] = std::max(r[1], col + std::fabs(s));
  }

}    // namespace jst
}    // namespace pfsph
#endif
