/* pfsph -- fix pfsph/symmetry: a symmetry or skew-symmetry plane
 * realised with mirror-image ghost particles (docs/theory.md §6; the image maps are
 * src/core/mirror.h).
 *
 *   fix ID all pfsph/symmetry x|y|z coord [type symmetric|skew]
 *
 * The plane is normal to the given axis at the given coordinate.  When the bonds are built (at
 * the first run) every particle within the kernel support of the plane gets bonds to the mirror
 * images of its neighbours; an image carries the mirrored reference position and a fixed linear
 * map of its owner's state:
 *   symmetric      v' = R v,  u' = R u,  P' = R P R        (normal component reflected)
 *   skew           v' = -R v, u' = -R u, P' = -R P R       (tangential components reflected)
 * with R = I - 2 n n.  The symmetric map of P is exact for any isotropic material, the skew map
 * for the linear law (to first order in F - I for neo-Hookean).  (The antisymmetric type was
 * removed: its map is not the stress of the image's deformation, docs/theory.md (43).)
 * The planes must be defined before the first run (the bonds are built with them) and again,
 * identically, after read_restart: pair pfsph checks this. */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_SYMMETRY_H
#define PFSPH_FIX_PFSPH_SYMMETRY_H

#include "fix.h"

#include "mirror.h"

namespace LAMMPS_NS {

class FixPfsphSymmetry : public Fix {
 public:
  FixPfsphSymmetry(class LAMMPS *, int, char **);
  int setmask() override { return 0; }
  void init() override;
  // the plane: axis (0, 1, 2), position along it, pfsph::PlaneType
  const pfsph::Plane &plane() const { return plane_; }

 private:
  pfsph::Plane plane_;
};

}    // namespace LAMMPS_NS
#endif
#endif
