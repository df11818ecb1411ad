/* pfsph -- compute pfsph/global: totals for thermo output.
 *
 *   compute ID group pfsph/global
 *
 *   compute ID group pfsph/global detectors no    (elements [11]-[14] NaN, no bond pass)
 *
 * Global vector of 21: [1] kinetic energy sum 1/2 m v^2, [2] strain energy sum V psi(F),
 * [3] total energy, [4-6] linear momentum sum m v, [7-9] angular momentum sum m x cross v
 * (about the origin), [10] min J = det F, and the detectors of docs/theory.md (66)-(69):
 * [11] eta_p = |p - S(p)|_V / |p - pbar|_V, the pressure roughness against its Shepard average
 *      S(p)_a = sum_b V_b p_b W_ab / sum_b V_b W_ab (time-average it: the normaliser passes near
 *      zero at turning points),
 * [12] c_N = |sum V (p - pbar) s| / sum V |p - pbar|, s = (-1)^(i+j+k) of the reference lattice
 *      index counted from the body's lowest reference coordinate
 *      (the chequerboard fraction), [13] the mean hourglass error |F X_ab - x_ab| / |X_ab|,
 * [14] |p - S(p)|_V / max |p|, the roughness with a fixed normaliser;
 * the energy balance of the whole body since the first run (docs/theory.md (27)):
 * [15] W_ext, the work of the body force and the prescribed velocities, [16] the energy removed
 * by D4, [17] by D2, [18] the work of the angular-momentum projection, [19] E (+ [21]) - E0 -
 * W_ext: the energy the numerics removed (< 0) or created (> 0), [20] E0, E (+ [21]) at the first
 * run's setup, [21] the leapfrog's shadow term of the kinetic energy (0 under rk2 and rk3). */
#ifdef COMPUTE_CLASS
#else
#ifndef PFSPH_COMPUTE_PFSPH_GLOBAL_H
#define PFSPH_COMPUTE_PFSPH_GLOBAL_H

#include "compute.h"

namespace LAMMPS_NS {

class ComputePfsphGlobal : public Compute {
 public:
  ComputePfsphGlobal(class LAMMPS *, int, char **);
  ~ComputePfsphGlobal() override;
  void init() override;
  void compute_vector() override;

 private:
  class PairPfsph *pair = nullptr;
  class FixPfsphState *state = nullptr;
  class FixPfsphIntegrate *integrate = nullptr;
  double **det = nullptr;
  int nmax = 0;
  bool detectors_ = true;    // keyword detectors: elements [11]-[14] (a bond pass per evaluation)
  void totals(double *sum, double &minJ, int bits);    // over the particles in the groups of bits
  void detector_elements(int nlocal);
};

}    // namespace LAMMPS_NS
#endif
#endif
