/* pfsph -- fix pfsph/symmetry: a symmetry, skew-symmetry or antisymmetry (clamp) plane
 * realised with mirror-image ghost particles (formulation.md §C4).
 *
 *   fix ID all pfsph/symmetry x|y|z coord [type symmetric|skew|antisymmetric]
 *
 * The plane is normal to the given axis at the given coordinate.  When the bonds are built (at
 * the first run) every particle within the kernel support of the plane gets bonds to the mirror
 * images of its neighbours; an image carries the mirrored reference position and a fixed linear
 * map of its owner's state:
 *   symmetric      v' = R v,  u' = R u,  P' = R P R        (normal component reflected)
 *   skew           v' = -R v, u' = -R u, P' = -R P R       (tangential components reflected)
 *   antisymmetric  v' = -v,   u' = -u,   P' = -P R         (point reflection: a clamp)
 * with R = I - 2 n n.  The skew and antisymmetric maps of P are exact for linear materials.
 * The planes must be defined before the first run (the bonds are built with them) and again,
 * identically, after read_restart: pair pfsph checks this. */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_SYMMETRY_H
#define PFSPH_FIX_PFSPH_SYMMETRY_H

#include "fix.h"

namespace LAMMPS_NS {

class FixPfsphSymmetry : public Fix {
 public:
  enum Type { SYMMETRIC = 0, SKEW = 1, ANTISYMMETRIC = 2 };
  FixPfsphSymmetry(class LAMMPS *, int, char **);
  int setmask() override { return 0; }
  void init() override;

  int axis;          // 0, 1, 2
  double coord;      // plane position along the axis
  int type;          // Type

  // sign applied to component c of an image's velocity/displacement
  double state_sign(int c) const
  {
    if (type == SYMMETRIC) return c == axis ? -1.0 : 1.0;
    if (type == SKEW) return c == axis ? 1.0 : -1.0;
    return -1.0;
  }
};

}    // namespace LAMMPS_NS
#endif
#endif
