/* pfsph -- compute pfsph/atom: per-particle diagnostics.
 *
 *   compute ID group pfsph/atom keyword ...
 *   keywords: pressure J vonmises energy vol dx dy dz x0 y0 z0 npartner bondhash sensor theta
 *             hourglass psmooth
 *             Fxx Fxy Fxz Fyx Fyy Fyz Fzx Fzy Fzz  Pxx Pxy ... Pzz
 *
 * pressure = -tr(sigma)/3 (positive in compression), J = det F, vonmises of the Cauchy stress,
 * energy = strain energy density psi(F), vol = reference volume, dx dy dz = displacement
 * x - X0, x0 y0 z0 = reference position, F.. and P.. = deformation gradient and first
 * Piola-Kirchhoff stress components, npartner = number of reference bonds, bondhash = an
 * order-sensitive hash of the bond list (partner tags and mirror codes) for invariance tests,
 * sensor = the D2 switch eps_a of the last evaluation (0 where D2 is off, kappa2 = 0 gives 0),
 * theta = the value of the 'difference' pressure sensor (0 with the 'peak' form or without D2),
 * hourglass = mean over bonds of |F_a X_ab - x_ab| / |X_ab|, psmooth = the Shepard average
 * of the pressure sum_b V_b p_b W_ab / sum_b V_b W_ab (docs/theory.md (66)-(69)).  One keyword gives a per-atom vector,
 * several an array. */
#ifdef COMPUTE_CLASS
#else
#ifndef PFSPH_COMPUTE_PFSPH_ATOM_H
#define PFSPH_COMPUTE_PFSPH_ATOM_H

#include "compute.h"

#include "material.h"

#include <vector>

namespace LAMMPS_NS {

class ComputePfsphAtom : public Compute {
 public:
  ComputePfsphAtom(class LAMMPS *, int, char **);
  ~ComputePfsphAtom() override;
  void init() override;
  void compute_peratom() override;
  double memory_usage() override;

 private:
  enum Kind {
    PRESSURE,
    JAC,
    VONMISES,
    ENERGY,
    VOL,
    DISP,
    REF,
    FCOMP,
    PCOMP,
    NPARTNER,
    BONDHASH,
    SENSOR,
    THETA,
    COMPRESSION,
    HOURGLASS,
    PSMOOTH
  };
  struct Column {
    Kind kind;
    int index;
  };
  std::vector<Column> cols;
  int nmax = 0;
  double *vec = nullptr;
  double **arr = nullptr;
  double **det = nullptr;    // pair pfsph detectors: smoothed pressure, hourglass error
  int nmax_det = 0;
  class PairPfsph *pair = nullptr;
  class FixPfsphState *state = nullptr;
  struct Stress;
  static Stress stress_of(const pfsph::Material &m, const double *Frow, int D);
  double value(const Column &col, int i, const Stress &st) const;
};

}    // namespace LAMMPS_NS
#endif
#endif
