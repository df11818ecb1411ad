/* pfsph core -- one evaluation of the right-hand side of the p-F system over plain arrays:
 *   1. stress pass:  P, pressure (and strain energy) of every owned particle        (docs/theory.md (59))
 *   2. first pass:   w = rho0 L v, the pressure sensor and switch, grad v and W F    (docs/theory.md (30)-(31),
 * (33)-(35))
 *   3. flux pass:    f = V (flux + D4 + D2 + rho0 b), dF/dt                         (docs/theory.md (20)-(21), (22))
 * The caller (pair_style pfsph) fills the partners' copies of the fields between the passes
 * (forward communication of layout::Comm::STRESS after 1, LAPLACIAN after 2).  Each pass is a
 * loop over the owned particles that writes only particle i's rows (owner computes), so it is
 * threaded as it stands: 'nth' OpenMP threads, chunks of 256 particles (large enough that a
 * thread's partners stay in its cache, small enough to even out the bonds D2 acts on).  The hot
 * loops accumulate in plain D-unrolled scalars, which stay in registers. */
#ifndef PFSPH_CORE_EVALUATION_H
#define PFSPH_CORE_EVALUATION_H

#include "flux.h"
#include "jst.h"
#include "layout.h"
#include "material.h"
#include "mirror.h"
#include "operators.h"

#include <algorithm>
#include <cmath>

#define PFSPH_PARALLEL_FOR _Pragma("omp parallel for schedule(dynamic, 256) num_threads(nth) if (nth > 1)")

namespace pfsph {

// software prefetch distance in the bond streams (doubles ahead of the record being read)
constexpr int kPrefetch = 64;
// bonds whose flux records are gathered from the partners' rows at a time (store lean), and the
// prefetch distance in a partner's row (doubles: the next cache line)
constexpr int kGather = 32;
constexpr int kRowAhead = 8;
// the difference sensor is evaluated where the compression share is at least this fraction of the
// threshold (below it theta phi < sensor since theta <= 1: the switch is 0)
constexpr double kPhiMargin = 0.99;

struct Evaluation {
  // the owned particles and their per-atom arrays (rows of 3 / row-major 3x3 F)
  int nlocal = 0;
  int nth = 1;
  const int *type = nullptr;
  const double *vol = nullptr;
  double *const *v = nullptr;
  double *const *F = nullptr;
  double *const *dF = nullptr;
  double *const *f = nullptr;
  const Material *mat = nullptr;    // indexed by type
  BondStreams bonds;
  const MirrorImages *images = nullptr;
  const double *bsum = nullptr;    // layout::kSumStride reference sums per owned particle
  // the flat scratch fields (owned + ghosts), layout::kStride*
  double *pv = nullptr, *pw = nullptr, *wf = nullptr, *gvo = nullptr;
  jst::Coefficients jst;
  const double *body = nullptr;    // body force per unit mass (3)
  double *power = nullptr;         // if given: per owned particle the power v . f of D4 and of D2 (2)
  bool want_dF = true;             // formulation pF: dF/dt is part of the state's rate
  // the leapfrog: the volumetric D4 changes F by dt_vol times its rate after the flux pass (its
  // F rate is not part of the drift); 0 there: no change (the set-up evaluation)
  double dt_vol = 0.0;

  // 1: stress and pressure of the owned particles into pw / pv, with eng[i] = V psi(F) when
  // eng is given; returns the inverted (J <= 0 or non-finite) particles, pmax = max |pressure|
  template <int D> int stress_pass(double *eng, double &pmax) const
  {
    int nbad = 0;
    double pm = 0.0;
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1) reduction(+ : nbad) reduction(max : pm)
    for (int i = 0; i < nlocal; i++) {
      double *pvi = pv + layout::kStrideV * i;
      for (int a = 0; a < 3; a++) pvi[a] = v[i][a];
      const Mat<D> Fi = load_F<D>(F[i]);
      const Material &m = mat[type[i]];
      const double J = Fi.determinant();
      if (!(J > 0.0) || !std::isfinite(J)) {
        nbad++;
        pvi[layout::kSlotPressure] = 0.0;
        continue;
      }
      Eigen::Map<RowMat<D>> Pi(pw + layout::kStrideW * i);
      Pi = m.pk1<D>(Fi);
      pvi[layout::kSlotPressure] = m.pressure<D>(Fi);
      pm = std::max(pm, std::fabs(pvi[layout::kSlotPressure]));
      if (eng) eng[i] = vol[i] * m.energy<D>(Fi);
    }
    pmax = pm;
    return nbad;
  }

  // 2: the first JST pass (needs the partners' v and pressure, layout::Comm::STRESS); D2 says
  // whether the sensor and grad v are wanted (jst.d2()): without them the loop carries only L v
  // With gradient, grad v goes to gvo also without D2 (the leapfrog's F rate).
  template <int D, bool IMG> void first_pass(bool gradient = false) const
  {
    if (!jst.d2())
      gradient ? first_pass_t<D, IMG, false, jst::PEAK, true>() : first_pass_t<D, IMG, false, jst::PEAK, false>();
    else if (jst.form == jst::DIFFERENCE) first_pass_t<D, IMG, true, jst::DIFFERENCE, true>();
    else first_pass_t<D, IMG, true, jst::PEAK, true>();
  }
  template <int D, bool IMG, bool D2, int FORM, bool GV> void first_pass_t() const
  {
    const bool jst4 = jst.d4();
    // the 'difference' sensor sums run in a second loop over the bonds, only where the
    // compression share can switch D2 on (theta <= 1, so theta phi <= sensor where phi is below
    // it: the switch is exactly 0 there, docs/theory.md (35b))
    constexpr bool SENSOR_IN_LOOP = D2 && FORM != jst::DIFFERENCE;
    const double phi_min = kPhiMargin * jst.sensor;
    static const double ones[3] = {1.0, 1.0, 1.0};
    const BondStreams &b = bonds;
    PFSPH_PARALLEL_FOR
    for (int i = 0; i < nlocal; i++) {
      const double *pvi = pv + layout::kStrideV * i;
      double vi[D], lv[D] = {}, gva[D * D] = {};
      for (int a = 0; a < D; a++) vi[a] = pvi[a];
      double num = 0.0, den = 0.0;
      const double pi_i = pvi[layout::kSlotPressure];
      const double *ba = b.A[i];
      const int *pj = b.plocal[i], *pc = b.pcode[i];
      const int np = b.npartner[i];
      for (int k = 0; k < np; k++, ba += b.na) {
        __builtin_prefetch(ba + kPrefetch);
        __builtin_prefetch(pj + k + kPrefetch / 2);
        const int j = pj[k];
        const double *s = IMG ? images->sign(pc[k]) : ones;
        const double *pvj = pv + layout::kStrideV * j;
        const double lab = ba[D];
        double dv[D];
        for (int a = 0; a < D; a++) dv[a] = image_value<IMG>(s, a, pvj[a]) - vi[a];
        if (jst4) jst::laplacian_bond<D>(lv, lab, dv);
        if (GV) gradient_bond<D>(gva, dv, ba);
        if (SENSOR_IN_LOOP) jst::sensor_bond(num, den, lab, partner_pressure<IMG>(pvj, pc[k]));
      }
      const double r0 = mat[type[i]].rho0();
      double *pwi = pw + layout::kStrideW * i;
      for (int a = 0; a < D; a++) pwi[layout::kSlotW + a] = r0 * lv[a];
      if (D2) {
        const double *sums = bsum + (size_t) layout::kSumStride * i;
        const Mat<D> gv = Eigen::Map<const RowMat<D>>(gva);
        if (FORM == jst::DIFFERENCE) {
          const Mat<D> Fi = load_F<D>(F[i]);
          const Mat<D> l = gv * Fi.inverse();
          jst::store_rigid_rotation_of<D>(wf + layout::kStrideF * i, l, Fi);
          const double phi = jst::compression_share<D>(l);
          double theta = 0.0, eps = 0.0, lap_pi = 0.0;
          if (phi >= phi_min) {
            double loc = 0.0;
            const int *pj2 = b.plocal[i], *pc2 = b.pcode[i];
            const double *ba2 = b.A[i];
            for (int k = 0; k < np; k++, ba2 += b.na) {
              const double *pvj = pv + layout::kStrideV * pj2[k];
              jst::sensor_bond_difference(num, den, loc, ba2[D], partner_pressure<IMG>(pvj, pc2[k]), pi_i);
            }
            theta = jst::sensor_theta_difference(num, den, loc, pi_i, sums, mat[type[i]].kappa());
            eps = jst::switch_difference(theta, phi, sums, jst);
            lap_pi = num - pi_i * sums[layout::kSumLap];
          }
          // L pi, for the curvature test of D2's bonds (0 where the sensor was not evaluated);
          // the volumetric D4 writes its own L pi here after this pass
          pwi[layout::kSlotLapPressure] = lap_pi;
          pwi[layout::kSlotTheta] = theta;
          pwi[layout::kSlotCompression] = phi;
          pwi[layout::kSlotSwitch] = eps;
        } else {
          pwi[layout::kSlotSwitch] = jst::sensor_switch(num, den, pi_i, sums, mat[type[i]].kappa(), jst);
          jst::store_rigid_rotation<D>(wf + layout::kStrideF * i, gv, load_F<D>(F[i]));
        }
      }
      if (GV) Eigen::Map<RowMat<D>>(gvo + layout::kStrideF * i) = Eigen::Map<const RowMat<D>>(gva);
    }
  }
  // a partner's pressure as particle a sees it (the image's sign for mirror images)
  template <bool IMG> double partner_pressure(const double *pvj, int code) const
  {
    return image_scalar<IMG>(pvj[layout::kSlotPressure], code);
  }
  // a partner's value of a field with the pressure's mirror symmetry (the pressure, L pi)
  template <bool IMG> double image_scalar(double value, int code) const
  {
    return IMG ? images->pressure_sign(code) * value : value;
  }

  /* The volumetric D4 (docs/theory.md (32b)), when jst.dj(): two loops of its own, so that the
   * passes above and below are the same code without it.
   *   volumetric_first (after the first pass, from the same pressure; before the stress pass of
   *     the leapfrog, which overwrites it):  q_a = (L pi)_a into pw[kSlotLapPressure], which
   *     goes to the ghosts with w (layout::Comm::LAPLACIAN)
   *   volumetric_flux (after the flux pass):  dJ/dt = cj (L* q)_a as the F rate (dJ/dt / (D J)) F,
   *     added to dF/dt (rk2, rk3; the set-up) or, with dt_vol > 0 (the leapfrog's step), to F,
   *     when eng[i] (if given) becomes the strain energy of the new F, so that the step's energy
   *     is that of its end state; its power V P : dF/dt is added to D4's */
  template <int D, bool IMG> void volumetric_first() const
  {
    const BondStreams &b = bonds;
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
    for (int i = 0; i < nlocal; i++) {
      const double pi_i = pv[layout::kStrideV * i + layout::kSlotPressure];
      const double *ba = b.A[i];
      const int *pj = b.plocal[i], *pc = b.pcode[i];
      double q = 0.0;
      for (int k = 0; k < b.npartner[i]; k++, ba += b.na)
        q += ba[D] * (partner_pressure<IMG>(pv + layout::kStrideV * pj[k], pc[k]) - pi_i);
      pw[layout::kStrideW * i + layout::kSlotLapPressure] = q;
    }
  }
  template <int D, bool IMG> void volumetric_flux(double *eng = nullptr) const
  {
    const BondStreams &b = bonds;
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
    for (int i = 0; i < nlocal; i++) {
      const int *pj = b.plocal[i], *pc = b.pcode[i];
      const double *pwi = pw + layout::kStrideW * i;
      double lq = 0.0;    // sum_b V_b Lambda_b'a q_b'
      for (int k = 0; k < b.npartner[i]; k++) {
        const double lba = b.rev ? reverse_record(b, i, k, pj[k])[D] : b.B[i][(size_t) k * b.nb + D];
        lq += lba * image_scalar<IMG>(pw[layout::kStrideW * pj[k] + layout::kSlotLapPressure], pc[k]);
      }
      const double s_a = bsum[(size_t) layout::kSumStride * i + layout::kSumLap];
      const double rate = jst.cj * (lq - s_a * pwi[layout::kSlotLapPressure]);
      const Mat<D> Fi = load_F<D>(F[i]);
      const Mat<D> dFj = (rate / (D * Fi.determinant())) * Fi;
      if (power) power[2 * i] += vol[i] * (Eigen::Map<const RowMat<D>>(pwi).array() * dFj.array()).sum();
      if (want_dF) store_F<D>(dF[i], load_F<D>(dF[i]) + dFj);
      else if (dt_vol > 0.0) {
        const Mat<D> Fn = Fi + dt_vol * dFj;
        store_F<D>(F[i], Fn);
        if (eng) eng[i] = vol[i] * mat[type[i]].energy<D>(Fn);
      }
    }
  }

  // the hydrostatic pressure of the owned particles from their current F, and their velocity,
  // into pv (the leapfrog's first pass reads them before the stress pass)
  template <int D> void pressure_and_velocity() const
  {
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
    for (int i = 0; i < nlocal; i++) {
      double *pvi = pv + layout::kStrideV * i;
      for (int a = 0; a < 3; a++) pvi[a] = v[i][a];
      const Mat<D> Fi = load_F<D>(F[i]);
      const double J = Fi.determinant();
      pvi[layout::kSlotPressure] = (J > 0.0 && std::isfinite(J)) ? mat[type[i]].pressure<D>(Fi) : 0.0;
    }
  }

  // the leapfrog drift of F with the rate of the drifted velocities of the first pass:
  // dF/dt = grad v, F += dt dF/dt (owned)
  template <int D> void drift_F(double dt) const
  {
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
    for (int i = 0; i < nlocal; i++) {
      for (int a = 0; a < 9; a++) dF[i][a] = 0.0;
      store_F<D>(dF[i], Mat<D>(Eigen::Map<const RowMat<D>>(gvo + layout::kStrideF * i)));
      for (int a = 0; a < 9; a++) F[i][a] += dt * dF[i][a];
    }
  }

  // 3: fluxes, F rate, the adjoint D4 and the switched D2 (needs the partners' w, switch and
  // W F, layout::Comm::LAPLACIAN); stream B for every bond, A only for the F rate without D2 (the
  // first pass has grad v then), C only for the bonds D2 acts on
  template <int D, bool IMG> void flux_pass() const
  {
    // (a store without stream B has no mirror images: BondStreams::rev)
    if constexpr (!IMG) {
      if (bonds.rev) {
        if (want_dF && !jst.d2()) flux_pass_t<D, false, true, true>();
        else flux_pass_t<D, false, false, true>();
        return;
      }
    }
    if (want_dF && !jst.d2()) flux_pass_t<D, IMG, true, false>();
    else flux_pass_t<D, IMG, false, false>();
  }
  // SUM_DF: dF/dt summed in this loop (formulation pF without D2); otherwise the loop carries no
  // F-rate accumulators (with D2 the first pass has grad v).  REV: the store has no stream B
  // (each bond's record is read from the partner's row, the particles in the order of their IDs)
  template <int D, bool IMG, bool SUM_DF, bool REV> void flux_pass_t() const
  {
    const bool jst2 = jst.d2();
    const int *order = REV ? bonds.order : nullptr;
    PFSPH_PARALLEL_FOR
    for (int ii = 0; ii < nlocal; ii++) {
      const int i = order ? order[ii] : ii;
      // D2 acts on a bond when either end has a switch; a particle with none on any of its
      // bonds takes the loop without the D2 terms (which would add exact zeros)
      if (jst2 && d2_acts_at(i)) flux_particle<D, IMG, SUM_DF, true, REV>(i);
      else flux_particle<D, IMG, SUM_DF, false, REV>(i);
    }
  }
  bool d2_acts_at(int i) const
  {
    if (pw[layout::kStrideW * i + layout::kSlotSwitch] > 0.0) return true;
    const int *pj = bonds.plocal[i];
    const int np = bonds.npartner[i];
    for (int k = 0; k < np; k++)
      if (pw[layout::kStrideW * pj[k] + layout::kSlotSwitch] > 0.0) return true;
    return false;
  }
  template <int D, bool IMG, bool SUM_DF, bool D2, bool REV> void flux_particle(int i) const
  {
    const bool jst4 = jst.d4(), jst2 = D2;
    const bool sum_dF = SUM_DF;
    static const double ones[3] = {1.0, 1.0, 1.0};
    const BondStreams &b = bonds;
    const double *pvi = pv + layout::kStrideV * i, *pwi = pw + layout::kStrideW * i;
    const double *sums = bsum + (size_t) layout::kSumStride * i;
    double vi[D], R[D] = {}, d4[D] = {}, d2[D] = {}, dFa[D * D] = {};
    double wdx[D] = {};    // sum_b wgt_ab (X_b' - X_a): W F_a enters once, after the loop
    for (int a = 0; a < D; a++) vi[a] = pvi[a];
    const double theta_i = jst2 ? pwi[layout::kSlotSwitch] : 0.0;
    // the 'difference' form gates each bond by the curvature of pi at its two ends
    const bool curvature_test = jst2 && jst.form == jst::DIFFERENCE;
    const double lap_i = curvature_test ? pwi[layout::kSlotLapPressure] : 0.0;
    const double rho_i = mat[type[i]].rho0();
    const double *ba = b.A[i], *bb = b.B[i];
    const int *pj = b.plocal[i], *pc = b.pcode[i];
    const int np = b.npartner[i];
    // (without a stream B, each bond's record is the partner's record of its bond back, in the
    // partner's row: gathered kGather bonds at a time before they are used, so that the loads
    // of a block are in flight together)
    double gathered[kGather * (D + 1)];
    for (int k = 0; k < np; k++, ba += b.na, bb += b.nb) {
      const int j = pj[k];
      const double *bk = bb;
      if constexpr (REV) {
        const int kb = k % kGather;
        if (kb == 0)
          for (int g = k; g < std::min(np, k + kGather); g++) {
            const double *r = reverse_record(b, i, g, pj[g]);
            // (the partner's row is read in the order of its partners' IDs as the loop goes on:
            // its next cache line is wanted by one of the next particles)
            __builtin_prefetch(r + kRowAhead);
            for (int a = 0; a <= D; a++) gathered[(g - k) * (D + 1) + a] = r[a];
          }
        bk = gathered + kb * (D + 1);
      } else {
        __builtin_prefetch(bb + kPrefetch);
      }
      __builtin_prefetch(pj + k + kPrefetch / 2);
      const double *s = IMG ? images->sign(pc[k]) : ones;
      const double *pwj = pw + layout::kStrideW * j;
      flux::stress_bond<D, IMG>(R, pwj, bk, s);
      if (sum_dF) flux::defgrad_bond<D, IMG>(dFa, pv + layout::kStrideV * j, vi, ba, s);
      if (jst4) jst::d4_bond<D, IMG>(d4, bk[D], pwj + layout::kSlotW, s);
      if (jst2) {
        // switched by the larger sensor of the pair: antisymmetric in a, b, so it conserves
        // linear momentum
        double eps = std::max(theta_i, pwj[layout::kSlotSwitch]);
        if (eps > 0.0 && curvature_test)
          eps *= jst::curvature_gate(lap_i, image_scalar<IMG>(pwj[layout::kSlotLapPressure], pc[k]));
        if (eps > 0.0) {
          const double *t = IMG ? images->geom(pc[k]) : ones;
          double ctmp[D + 1];
          const double *bc = bond_c<D>(b, *images, i, k, ctmp);
          const double wgt = eps * bc[0] * 0.5 * (rho_i + mat[type[j]].rho0());
          jst::d2_bond<D, IMG>(d2, wdx, wgt, pv + layout::kStrideV * j, wf + layout::kStrideF * j, bc + 1, vi, s, t);
        }
      }
    }
    Vec<D> Rv, sigma, wi;
    for (int a = 0; a < D; a++) {
      Rv[a] = R[a];
      sigma[a] = sums[layout::kSumGrad + a];
      wi[a] = jst4 ? pwi[layout::kSlotW + a] : 0.0;
    }
    flux::add_self_flux<D>(Rv, pwi, sigma);
    const double Vi = vol[i];
    double p4 = 0.0, p2 = 0.0;    // the power v . f of D4 and D2 (docs/theory.md (32), (38))
    if (jst4) {
      const Vec<D> r4 = jst::d4_of<D>(jst, d4, sums[layout::kSumLap], wi);
      Rv -= r4;
      for (int a = 0; a < D; a++) p4 -= vi[a] * r4[a];
    }
    if (jst2) {
      const Vec<D> r2 = jst::d2_of<D>(jst, d2, wf + layout::kStrideF * i, wdx);
      Rv += r2;
      for (int a = 0; a < D; a++) p2 += vi[a] * r2[a];
    }
    if (power) {
      power[2 * i] = Vi * p4;
      power[2 * i + 1] = Vi * p2;
    }
    for (int a = 0; a < D; a++) f[i][a] = Vi * (Rv[a] + rho_i * body[a]);
    for (int a = D; a < 3; a++) f[i][a] = 0.0;
    if (want_dF) {
      for (int a = 0; a < 9; a++) dF[i][a] = 0.0;
      if (jst.d2()) store_F<D>(dF[i], Mat<D>(Eigen::Map<const RowMat<D>>(gvo + layout::kStrideF * i)));
      else store_F<D>(dF[i], Mat<D>(Eigen::Map<const RowMat<D>>(dFa)));
    }
  }
};

// the per-particle sums of reference constants over the bonds (layout::kSum*), kSumStride each
template <int D> void bond_sums(int nlocal, const BondStreams &b, double *out_all, int nth)
{
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    const double *ba = b.A[i], *bc = b.C[i];
    double *out = out_all + (size_t) layout::kSumStride * i;
    for (int k = 0; k < b.npartner[i]; k++, ba += b.na, bc += b.nc) {
      for (int a = 0; a < D; a++) out[layout::kSumGrad + a] += ba[a];
      out[layout::kSumLap] += ba[D];
      out[layout::kSumAbsLap] += std::fabs(ba[D]);
      out[layout::kSumD2] += bc[0];
    }
  }
}

}    // namespace pfsph
#endif
