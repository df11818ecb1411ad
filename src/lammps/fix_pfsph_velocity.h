/* pfsph -- fix pfsph/velocity: prescribed velocity (Dirichlet condition on the momentum),
 * applied by fix pfsph/integrate after every Runge-Kutta stage.
 *
 *   fix ID group pfsph/velocity vx vy vz
 *
 * Each component is a number, NULL (free) or v_name of an equal-style variable (evaluated at the
 * end time of the step, and at its half step for the leapfrog's half-step velocity).  0 0 0 clamps the group.  The
 * deformation gradient of a prescribed particle keeps evolving (docs/theory.md (64)). */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_VELOCITY_H
#define PFSPH_FIX_PFSPH_VELOCITY_H

#include "fix.h"

#include <string>

namespace LAMMPS_NS {

class FixPfsphVelocity : public Fix {
 public:
  FixPfsphVelocity(class LAMMPS *, int, char **);
  int setmask() override { return 0; }
  void init() override;
  // evaluate the prescribed values for the current step, at its end time plus time_shift (the
  // leapfrog's half step: -dt/2)
  void prepare(double time_shift = 0.0);
  // overwrite the prescribed components of v for the owned particles of the group
  void apply(double **v, int dim);
  // rank-local: the power of the constraint's reaction, -sum v . f over the prescribed
  // components, and their kinetic energy (masses V rho0(type)), each particle with its share
  // (FixPfsphState::energy_shares; nullptr: all 1)
  double reaction_power(double **v, double **f, const double *share, int dim) const;
  double prescribed_ke(double **v, const double *vol, const double *rho0, const double *share, int dim) const;
  // whether component a of owned particle i is prescribed
  bool prescribes(int i, int a) const;

 private:
  enum { FREE = 0, CONSTANT = 1, EQUAL = 2 };
  int mode[3];
  double value[3];
  std::string varname[3];
  int ivar[3];
};

}    // namespace LAMMPS_NS
#endif
#endif
