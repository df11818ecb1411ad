/* pfsph -- fix PFSPH_STATE: the per-particle state of the method (internal, created by
 * pair_style pfsph).  The LAMMPS plugin loader cannot register atom styles, so the state that
 * must travel with a particle lives here and implements the whole migration contract of a fix:
 * grow, copy, exchange (variable-length bond lists), restart and memory usage.
 *
 * Per particle:
 *   X0[3]   reference position          vol     reference volume V = m / rho0
 *   F[9]    deformation gradient, row-major F[i][3*a+b] (2D keeps F33 = 1, 1D uses F11)
 *   vn[3], Fn[9]                        the U^n backup of the Runge-Kutta schemes
 *   dF[9]   dF/dt of the last evaluation (not migrated: consumed before any exchange)
 *   npartner, partner[k] (tag), pcode[k] (mirror-image code, 0 = the particle itself),
 *   bondA, bondB, bondC: the reference-configuration operators of the bonds (layout below)
 *   plocal[k] the local index of partner k (rebuilt at every reneighbouring, not migrated) */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_STATE_H
#define PFSPH_FIX_PFSPH_STATE_H

#include "fix.h"

#include <array>
#include <vector>

namespace LAMMPS_NS {

class FixPfsphState : public Fix {
 public:
  // the nbv values of a bond for dimension D:
  //   [0, D)   V_b G_ab            (gradient of b's kernel at a, corrected)
  //   [D, 2D)  V_b T G_b'a         (gradient of a's kernel at b's image, mapped back by T)
  //   2D       V_b Lambda_ab       (corrected Laplacian weight of b at a)
  //   2D+1     V_b Lambda_b'a      (weight of a at b's image, for the adjoint Laplacian)
  //   2D+2     V_b 2 |dW/dr| / r   (positive-weight Laplacian of the shock-capturing D2)
  //   [2D+3, 3D+3)  X_b' - X_a     (the reference bond vector, to the image where there is one)
  static constexpr int bond_width(int dim) { return 3 * dim + 3; }
  // That is the canonical order of one bond (restart files, exchange buffers, get/set_bond).
  // In memory a bond's values are split over three per-atom arrays of maxpartner records each,
  // so that each pass of an evaluation streams one array, particle after particle:
  //   bondA[i][k * na]:   V_b G_ab, V_b Lambda_ab          (first JST pass, F rate)    na = D+1
  //   bondB[i][k * nb]:   V_b T G_b'a, V_b Lambda_b'a      (flux loop)                 nb = D+1
  //   bondC[i][k * nc]:   V_b 2 |dW/dr| / r, X_b' - X_a   (switched D2, detectors)    nc = D+1
  int na = 0, nb = 0, nc = 0;
  // incremented whenever the partners' local indices are remapped (reneighbouring, build)
  long bond_epoch = 0;
  void get_bond(int i, int k, double *canonical) const;
  void set_bond(int i, int k, const double *canonical);

  FixPfsphState(class LAMMPS *, int, char **);
  ~FixPfsphState() override;
  int setmask() override;
  void init() override;
  void setup_post_neighbor() override;
  void post_neighbor() override;

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  double memory_usage() override;

  // (re)allocate the bond arrays for maxpartner bonds per particle, nbv values per bond
  void allocate_bonds(int maxpartner_new, int dim_new);
  // map partner tags to local indices; a missing partner is an error naming both particles
  void map_partners();
  // reference-configuration quantities fixed when the bonds were built
  int built = 0;               // 1 once bonds exist
  int dim = 0;                 // dimension the operators were built for
  int maxpartner = 0;
  int nbv = 0;
  double h_built = 0.0;        // smoothing length the operators were built with
  bigint natoms_built = 0;
  double pressure_peak = 0.0;
  std::vector<std::array<double, 3>> planes;    // mirror planes (axis, coord, type) of the build  // largest |pressure| so far: the scale of the D2 pressure sensor

  double **X0 = nullptr;
  double *vol = nullptr;
  double **F = nullptr;
  double **vn = nullptr;
  double **Fn = nullptr;
  double **dF = nullptr;
  int *npartner = nullptr;
  tagint **partner = nullptr;
  int **pcode = nullptr;
  double **bondA = nullptr;
  double **bondB = nullptr;
  double **bondC = nullptr;
  int **plocal = nullptr;

 private:
  static constexpr int kAtomValues = 3 + 1 + 9 + 3 + 9;    // X0, vol, F, vn, Fn
  void init_atom(int i);
  void update_maxexchange();
  static void advise_huge_pages(void *ptr, size_t bytes);
};

}    // namespace LAMMPS_NS
#endif
#endif
