/* pfsph -- pair_style pfsph: the corrected-kernel operators of the Total Lagrangian p-F CSPH
 * method (formulation.md §3, §4) and the classical displacement-based TL-CSPH baseline (§8).
 *
 *   pair_style pfsph [hratio X | h X] [correction mixed|gradient] [formulation pF|disp]
 *                    [dim 1|2|3] [stretch X]
 *   pair_coeff I J linear|neohookean [rho R] [E E nu NU | mu MU kappa K]
 *   pair_coeff I J file FILE [model M] [rho R] [E E nu NU | mu MU kappa K]  (inline values win)
 *   pair_style pfsph/omp ... (or -sf omp): the same, its particle loops on OpenMP threads
 *
 * Everything geometric is computed once, in the reference configuration, and stored per bond in
 * fix PFSPH_STATE: the corrected kernel gradients G_ab and G_ba and the corrected Laplacian
 * weights Lambda_ab and Lambda_ba (§3.2, §4.3).  An evaluation of the right-hand side is then
 * a pure gather over the stored bonds (owner computes, no reverse communication):
 *   dp_a/dt = sum_b V_b (P_a G_ab - P_b G_ba) - kappa4 c_p hmin^3 (L* (rho0 L v))_a    (M1, §C2)
 *             + kappa2 c_p hmin sum_b V_b eps_ab w_ab rho0_ab (v_b - v_a - (W F)_ab X_ab)
 *                        (switched D2 of the motion less its local rigid rotation, §C2)
 *   dF_a/dt = sum_b V_b (v_b - v_a) (x) G_ab                                            (§4.2)
 * stored as atom->f = V_a dp_a/dt and FixPfsphState::dF. */
#ifdef PAIR_CLASS
#else
#ifndef PFSPH_PAIR_PFSPH_H
#define PFSPH_PAIR_PFSPH_H

#include "pair.h"

#include "material.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixPfsphState;

class PairPfsph : public Pair {
 public:
  enum Formulation { PF = 0, DISP = 1 };
  enum Correction { MIXED = 0, GRADIENT = 1 };

  PairPfsph(class LAMMPS *);
  ~PairPfsph() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  void init_list(int, class NeighList *) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  double memory_usage() override;
  void *extract(const char *, int &) override;

  // called by fix PFSPH_STATE at the first setup: build partner lists and operators
  void build_bonds(FixPfsphState *);
  // right-hand side of every owned particle into atom->f (= V dp/dt) and state->dF;
  // with energy = true also the strain energy into eng_vdwl
  void evaluate(bool energy = false);

  // F from the current positions (the disp formulation's F; pfsph/set F positions)
  void defgrad_from_positions();
  // Gershgorin bound of the D4 operator L* L (per unit kappa4 c_p hmin^3)
  double laplacian_bound();
  // per-particle detectors: out[i] = {smoothed pressure, hourglass error, pressure}
  void detectors(double **out);
  // dF/dt from the current velocities only (the leapfrog drift of F)
  void defgrad_rate();
  // 1 when the state verlet's force call sees is the end-of-step state (leapfrog)
  int energy_in_compute = 1;

  // JST settings, owned by fix pfsph/integrate
  void set_dissipation(double kappa2_in, double kappa4_in, double sensor_in)
  {
    kappa2 = kappa2_in;
    kappa4 = kappa4_in;
    sensor = sensor_in;
  }
  // body force per unit mass (acceleration), owned by fix pfsph/integrate
  double body[3] = {0.0, 0.0, 0.0};

  const pfsph::Material &material(int itype) const { return mat[itype]; }
  double rho0(int itype) const { return mat[itype].rho0(); }
  double particle_volume(int i) const;

  // pair_style pfsph/omp: the particle loops run on the threads of 'package omp' (-sf omp)
  int omp_style = 0;
  int nthreads = 1;            // threads of the particle loops (1 unless omp_style)
  int dim = 0;                 // dimension of the model (1, 2 or 3)
  int formulation = PF;
  int correction = MIXED;
  double h = 0.0;              // smoothing length (support 2h)
  double dx = 0.0;             // particle spacing: max V^(1/dim)
  double hmin = 0.0;           // min V^(1/dim), the JST length scale
  double cmax = 0.0;           // largest p-wave speed of the materials in use
  double kappa4 = 0.0;
  double kappa2 = 0.0;         // shock-capturing D2 (sensor-switched positive-weight Laplacian)
  double sensor = 0.015;       // D2 switch eps = min(1, (theta / sensor)^2)
  // flat per-particle scratch of an evaluation (owned + ghosts), laid out for the pass that
  // reads it from the partners:
  //   pv[kStrideV i]: v (3), hydrostatic pressure                         (first pass)
  //   pw[kStrideW i]: P (D x D row-major), w = rho0 L v at kSlotW, the D2 switch at kSlotSwitch
  //   wf[kStrideF i]: W F, the rigid-rotation part of grad v (D2)     gvo: grad v (owned)
  static constexpr int kStrideV = 4;
  static constexpr int kStrideW = 16;
  static constexpr int kSlotW = 9;
  static constexpr int kSlotSwitch = 12;
  static constexpr int kStrideF = 9;
  static constexpr int kSumStride = 8;    // bsum: sum G_ab (3), sum Lambda, sum |Lambda|, sum w
  double *pv = nullptr;
  double *pw = nullptr;
  double *wf = nullptr;
  double *gvo = nullptr;
  double **uvec = nullptr;     // per-atom displacement x - X0 (disp), owned + ghosts
  // the D2 switch of owned particle i at the last evaluation
  double switch_of(int i) const { return (pw && kappa2 > 0.0) ? pw[kStrideW * i + kSlotSwitch] : 0.0; }

 protected:
  FixPfsphState *state = nullptr;
  class NeighList *list = nullptr;
  std::vector<pfsph::Material> mat;
  std::vector<int> have_mat;
  double hratio = 1.3;
  double h_user = 0.0;
  double stretch = 1.5;
  int dim_user = 0;
  int nmax_scratch = 0;
  int comm_mode = 0;
  double **corr = nullptr;     // per-particle correction data during build_bonds

  // mirror images: code = sum_k choice_k 3^k, choice 0 = none, 1/2 = first/second plane on axis k
  struct Plane {
    int axis;
    double coord;
    int type;
  };
  std::vector<Plane> planes;
  static constexpr int kCodes = 27;
  double img_sign[kCodes][3];     // state sign per component
  double img_geom[kCodes][3];     // reflection sign of the reference position
  double img_off[kCodes][3];      // offset: X' = geom * X + off
  double img_psign[kCodes];       // sign of the image's pressure
  int img_valid[kCodes];
  void setup_images();

  void grow_scratch();
  static std::string find_material_file(const std::string &name);
  template <int D> void build_bonds_t();
  template <int D, bool IMG> void evaluate_t(bool energy);
  template <int D> void update_bond_sums();
  std::vector<double> eng_scratch;    // per-particle strain energy (summed in local order)
  std::vector<double> bsum;    // per owned particle, kSumStride values (reference constants)
  long sums_epoch = -1;
  int sums_nlocal = -1;
  template <int D> void defgrad_rate_t();
  template <int D> void defgrad_positions_t();
  template <int D> void detectors_t(double **out);
  [[noreturn]] void particle_error(const std::string &what, tagint id);
};

}    // namespace LAMMPS_NS
#endif
#endif
