/* pfsph -- compute pfsph/global: totals for thermo output.
 *
 *   compute ID group pfsph/global
 *
 * Global vector of 10: [1] kinetic energy sum 1/2 m v^2, [2] strain energy sum V psi(F),
 * [3] total energy, [4-6] linear momentum sum m v, [7-9] angular momentum sum m x cross v
 * (about the origin), [10] min J = det F. */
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
};

}    // namespace LAMMPS_NS
#endif
#endif
