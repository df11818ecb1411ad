/* pfsph core -- the data layout shared by the numerics and the styles: one bond record, the
 * per-particle fields of an evaluation, and the size of every forward communication.
 *
 * No LAMMPS, no MPI.  Every stride and size a style packs or sends comes from here, so that a
 * buffer and the loop that reads it cannot disagree. */
#ifndef PFSPH_CORE_LAYOUT_H
#define PFSPH_CORE_LAYOUT_H

namespace pfsph {
namespace layout {

  /* ---- one bond (a, b') between particle a and partner b, or b's mirror image b' ----------
   * Canonical order of the values of a bond in dimension D (restart files, exchange buffers):
   *   [0, D)       V_b G_ab          corrected gradient of b's kernel (docs/theory.md (13), (15))
   *   [D, 2D)      V_b T G_b'a       a's kernel gradient at the image, mapped back by T (docs/theory.md (41))
   *   2D           V_b Lambda_ab     corrected Laplacian weight of b at a (docs/theory.md (17)-(18))
   *   2D+1         V_b Lambda_b'a    weight of a at the image, for the adjoint D4 (docs/theory.md (30)-(31))
   *   2D+2         V_b 2 |W'| / r    positive-weight Laplacian weight of D2 (docs/theory.md (36))
   *   [2D+3, 3D+3) X_b' - X_a        the reference bond vector                                */
  constexpr int bond_width(int D)
  {
    return 3 * D + 3;
  }

  /* In memory a bond's values are split over three streams, one per pass of an evaluation, each
   * a per-atom array of records of D+1 doubles:
   *   A: V_b G_ab, V_b Lambda_ab            (first JST pass, F rate)
   *   B: V_b T G_b'a, V_b Lambda_b'a        (flux loop)
   *   C: V_b 2 |W'| / r, X_b' - X_a         (switched D2, detectors), or V_b 2 |W'| / r alone
   *      where the state recomputes X_b' - X_a from the reference positions (operators.h bond_c) */
  constexpr int stream_width(int D)
  {
    return D + 1;
  }

  // canonical record -> the three stream records
  inline void split_bond(int D, const double *c, double *a, double *b, double *x)
  {
    for (int d = 0; d < D; d++) {
      a[d] = c[d];
      b[d] = c[D + d];
      x[1 + d] = c[2 * D + 3 + d];
    }
    a[D] = c[2 * D];
    b[D] = c[2 * D + 1];
    x[0] = c[2 * D + 2];
  }

  // the stream A and B records -> the first 2D + 2 values of the canonical record (those it has
  // before the stream C part)
  inline void join_streams_ab(int D, const double *a, const double *b, double *c)
  {
    for (int d = 0; d < D; d++) {
      c[d] = a[d];
      c[D + d] = b[d];
    }
    c[2 * D] = a[D];
    c[2 * D + 1] = b[D];
  }

  // the three stream records -> canonical record
  inline void join_bond(int D, const double *a, const double *b, const double *x, double *c)
  {
    join_streams_ab(D, a, b, c);
    c[2 * D + 2] = x[0];
    for (int d = 0; d < D; d++) c[2 * D + 3 + d] = x[1 + d];
  }

  /* ---- per-particle fields of an evaluation (owned + ghosts), flat, laid out for the pass that
   * reads them from the partners:
   *   pv[kStrideV i]: v (3), hydrostatic pressure                              (first pass)
   *   pw[kStrideW i]: P (D x D row-major), w = rho0 L v at kSlotW, the D2 switch at kSlotSwitch,
   *                   the sensor value at kSlotTheta
   *   wf[kStrideF i]: W F, the rigid-rotation part of grad v (D2);  gvo: grad v (owned)       */
  constexpr int kStrideV = 4;
  constexpr int kSlotPressure = 3;
  constexpr int kStrideW = 16;
  constexpr int kSlotW = 9;
  constexpr int kSlotSwitch = 12;
  constexpr int kSlotTheta = 13;          // the 'difference' sensor's theta (a diagnostic, owned only)
  constexpr int kSlotCompression = 14;    // its compression share (a diagnostic, owned only)
  constexpr int kSlotLapPressure = 15;    // L pi, the volumetric D4's first pass
  constexpr int kStrideF = 9;

  /* ---- per-particle sums of reference constants over the bonds (bsum, kSumStride each):
   *   sum_b V_b G_ab (D slots from kSumGrad), sum_b V_b Lambda_ab, sum_b V_b |Lambda_ab|,
   *   sum_b V_b 2 |W'| / r                                                                    */
  constexpr int kSumStride = 8;
  constexpr int kSumGrad = 0;
  constexpr int kSumLap = 3;
  constexpr int kSumAbsLap = 4;
  constexpr int kSumD2 = 5;

  /* ---- per-atom state of the state fix: what travels with a particle ------------------------
   * X0 (3), V, F (9), and the Runge-Kutta backup v^n (3), F^n (9)                             */
  constexpr int kAtomExchange = 3 + 1 + 9 + 3 + 9;
  // restart record: length word, X0, V, F, bond count; then per bond tag, code, record
  constexpr int kAtomRestart = 1 + 3 + 1 + 9 + 1;
  constexpr int kBondHeader = 2;    // partner tag and mirror code before each bond record

  /* ---- forward communications: what each one sends per ghost ------------------------------ */
  enum class Comm {
    NONE,
    CORRECTION,               // L, gamma, S, beta, gamma_L of the correction         (bond build)
    STRESS,                   // P, v (+ pressure with D2)                             (evaluation)
    LAPLACIAN,                // w = rho0 L v (+ switch and W F with D2)               (evaluation)
    DISPLACEMENT,             // u = x - X0                                            (disp F)
    VELOCITY,                 // v                                                     (leapfrog F)
    DISPLACEMENT_PRESSURE,    // u and pressure                                        (detectors)
    VELOCITY_PRESSURE,        // v (+ pressure with D2)                          (leapfrog, first pass)
    STRESS_ONLY,              // P                                               (leapfrog, flux pass)
    STRESS_LAPLACIAN          // P and w (+ switch and W F with D2)              (leapfrog, flux pass)
  };
  constexpr int correction_size(int D)
  {
    return D * D + 2 * D + 2;
  }
  // d2: D2 is on (the switch and W F go with w); dj: L pi goes with w (the volumetric D4, or the
  // curvature test of the difference sensor's D2);
  // the partners' pressure is sent when either is on
  constexpr int comm_size(Comm c, int D, bool d2, bool dj = false)
  {
    const int pr = (d2 || dj) ? 1 : 0;
    switch (c) {
      case Comm::CORRECTION: return correction_size(D);
      case Comm::STRESS: return D * D + D + pr;
      case Comm::LAPLACIAN: return D + (d2 ? 1 + D * D : 0) + (dj ? 1 : 0);
      case Comm::DISPLACEMENT: return D;
      case Comm::VELOCITY: return D;
      case Comm::DISPLACEMENT_PRESSURE: return D + 1;
      case Comm::VELOCITY_PRESSURE: return D + pr;
      case Comm::STRESS_ONLY: return D * D;
      case Comm::STRESS_LAPLACIAN: return D * D + D + (d2 ? 1 + D * D : 0) + (dj ? 1 : 0);
      default: return 0;
    }
  }

}    // namespace layout
}    // namespace pfsph
#endif
