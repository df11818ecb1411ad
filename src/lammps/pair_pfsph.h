/* pfsph -- pair_style pfsph: the right-hand side of the Total Lagrangian p-F CSPH method and of
 * the classical displacement-based TL-CSPH baseline (docs/theory.md (20)-(21), (24)).
 *
 *   pair_style pfsph [hratio X | h X] [correction mixed|gradient] [formulation pF|disp]
 *                    [dim 1|2|3] [stretch X]
 *   pair_coeff I J linear|neohookean [rho R] [E E nu NU | mu MU kappa K]
 *   pair_coeff I J file FILE [model M] [rho R] [E E nu NU | mu MU kappa K]  (inline values win)
 *   pair_style pfsph/omp ... (or -sf omp): the same, its particle loops on OpenMP threads
 *
 * The reference bonds and their operators are built and owned by fix PFSPH_STATE; this style
 * owns the materials and the settings, gathers the state into flat fields, calls the passes of
 * the LAMMPS-free core (src/core/evaluation.h) and forwards the partners' fields between them.
 * The rates land in atom->f (= V dp/dt) and the state's dF. */
#ifdef PAIR_CLASS
#else
#ifndef PFSPH_PAIR_PFSPH_H
#define PFSPH_PAIR_PFSPH_H

#include "pair.h"

#include "huge_pages.h"

#include "jst.h"
#include "layout.h"
#include "material.h"
#include "mirror.h"

#include <string>
#include <vector>

namespace pfsph {
struct Evaluation;
}

// the instruction set this copy of the plugin was built for (pfsphplugin.cpp)
extern const char *pfsph_isa_name;

namespace LAMMPS_NS {

class FixPfsphState;

class PairPfsph : public Pair {
 public:
  enum Formulation { PF = 0, DISP = 1 };
  enum Correction { MIXED = 0, GRADIENT = 1 };

  PairPfsph(class LAMMPS *, bool omp_style = false);
  ~PairPfsph() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  // LAMMPS commands that would give wrong physics silently (pair_pfsph_commands.cpp)
  void check_commands();
  double init_one(int, int) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  double memory_usage() override;
  void *extract(const char *, int &) override;

  // right-hand side of every owned particle into atom->f (= V dp/dt) and the state's dF;
  // with energy = true also the strain energy into eng_vdwl
  void evaluate(bool energy = false);
  // F from the current positions (the disp formulation's F; pfsph/set F positions)
  void defgrad_from_positions();
  // Gershgorin bound of the D4 operator L* L (per unit kappa4 c_p hmin^3)
  double laplacian_bound();
  // per-particle detectors: out[i] = {smoothed pressure, hourglass error, pressure}
  void detectors(double **out);
  // the virial -sum_a V_a P_a F_a^T of the current F (with the mirror-plane shares) into
  // Pair::virial, for LAMMPS's pressure (fix pfsph/integrate on the steps that ask for it)
  void tally_virial();
  // the largest angular frequency of the linearised undamped elastic operator and the largest
  // damping rate of D4 per unit kappa4 (power iterations; docs/theory.md §8)
  struct Spectrum {
    double omega_max = 0.0;
    double d4_rate = 0.0;
  };
  // body[i]: owned particle i's body index in [0, nbodies) (fix pfsph/integrate): each body's
  // estimate is its own, and the largest is returned (nullptr: one body)
  Spectrum spectrum(const double *body = nullptr, int nbodies = 1);
  // the D2 switch and the sensor value of owned particle i at the last evaluation
  double switch_of(int i) const;
  double theta_of(int i, int slot = pfsph::layout::kSlotTheta) const;

  // what the other styles read
  int dim() const { return dim_; }
  int formulation() const { return settings_.formulation; }
  int nthreads() const { return nthreads_; }
  // the halo traffic of this rank since reset_halo(): the pair's forward communications and the
  // values its ghosts received (the scale-out counters of benchmarks/scaling.py); and its global
  // reductions (the stress check, one per evaluation)
  void reset_halo() { halo_calls_ = halo_values_ = reductions_ = 0; }
  bigint halo_calls() const { return halo_calls_; }
  bigint halo_values() const { return halo_values_; }
  bigint reductions() const { return reductions_; }
  double h() const { return h_; }
  double dx() const { return dx_; }
  double hmin() const { return hmin_; }
  double cmax() const { return cmax_; }
  const pfsph::Material &material(int itype) const { return mat_[itype]; }
  double rho0(int itype) const { return mat_[itype].rho0(); }
  const std::vector<double> &rho0_by_type() const { return rho0_; }
  FixPfsphState *state() const { return state_; }

  // the rank-local power v . f of D4 ([0]) and D2 ([1]) at the last evaluation
  const double *dissipation_power() const { return last_power_; }

  // what fix pfsph/integrate sets: the JST coefficients, the body force per unit mass, and
  // whether the state verlet's force call sees is the end-of-step state (leapfrog)
  void set_dissipation(const pfsph::jst::Settings &s) { dissipation_ = s; }
  // the volumetric D4 acts (formulation pF only: it changes F)
  bool volumetric_d4() const { return dissipation_.kappaj > 0.0 && settings_.formulation == PF && kmax_ > 0.0; }
  // whether the ghosts get L pi (layout::kSlotLapPressure): the volumetric D4's, or the
  // curvature test of the 'difference' sensor's D2
  bool lap_pressure_sent() const
  {
    return volumetric_d4() || (dissipation_.kappa2 > 0.0 && dissipation_.form == pfsph::jst::DIFFERENCE);
  }
  void set_body_force(const double *g);
  void set_energy_in_compute(bool yes) { energy_in_compute_ = yes; }
  // the next evaluation drifts F by dt with the rate of the current velocities first (leapfrog)
  void drift_F_in_next_evaluation(double dt) { drift_dt_ = dt; }

 private:
  // the keywords of pair_style pfsph and their defaults (one place)
  struct Settings {
    double hratio = 1.3;
    double h = 0.0;    // > 0: h given directly
    int correction = MIXED;
    int formulation = PF;
    int dim = 0;             // 0: the box's dimension
    double stretch = 1.5;    // ghost cutoff = stretch x the kernel support
    bool lean = false;       // store lean: each bond's flux record read from the partner's row
  };
  Settings settings_;
  bool omp_style_ = false;
  bool warned_skin_ = false;
  int nthreads_ = 1;
  bool isa_logged_ = false;    // the build line is printed at the first init
  bigint halo_calls_ = 0, halo_values_ = 0, reductions_ = 0;
  int dim_ = 0;
  double h_ = 0.0;       // smoothing length (support 2h)
  double dx_ = 0.0;      // particle spacing: max V^(1/dim)
  double hmin_ = 0.0;    // min V^(1/dim), the JST length scale
  double cmax_ = 0.0;    // largest p-wave speed of the materials in use
  double kmax_ = 0.0;    // largest pressure modulus of the materials in use (the volumetric D4)
  pfsph::jst::Settings dissipation_;
  double body_[3] = {0.0, 0.0, 0.0};
  bool energy_in_compute_ = true;
  double drift_dt_ = 0.0;
  std::vector<pfsph::Material> mat_;
  std::vector<int> have_mat_;
  std::vector<double> rho0_;
  FixPfsphState *state_ = nullptr;

  // flat per-particle fields of an evaluation (owned + ghosts), layout::kStride*
  double *pv = nullptr, *pw = nullptr, *wf = nullptr, *gvo = nullptr;
  pfsph::BigVector<double> pv_mem, pw_mem, wf_mem, gvo_mem;    // their storage (huge_pages.h)
  double **uvec = nullptr;                                     // displacement x - X0, owned + ghosts
  int nmax_scratch = 0;
  std::vector<double> eng_scratch;       // per-particle strain energy (summed in local order)
  mutable std::vector<double> power_;    // per owned particle the power of D4 and D2 (2)
  double last_power_[2] = {0.0, 0.0};    // their rank-local sums at the last evaluation
  std::vector<double> bsum;              // layout::kSumStride reference sums per owned particle
  long sums_epoch = -1;                  // the partner remap the sums were last checked at
  long sums_build = -1;                  // the bond build the sums were taken from
  std::vector<tagint> sums_tags;         // and the owned particles, in local order, they belong to
  pfsph::layout::Comm comm_mode = pfsph::layout::Comm::NONE;

  void grow_scratch();
  void require_bonds(const char *what);
  void forward(pfsph::layout::Comm mode);
  template <int D, bool IMG> void evaluate_t(bool energy);
  template <int D, bool IMG> void evaluate_leapfrog_t(bool energy, double dt);
  void sum_energy();
  void sum_power();
  template <int D> void update_bond_sums();
  // the stress check: its reduction starts after the stress pass and is finished after the next
  // forward communication, so that the two waits for the other ranks are one
  void start_stress_check(int nbad, double pmax);
  template <int D> double finish_stress_check(int nbad);
  double stress_red_[2] = {0.0, 0.0}, stress_redall_[2] = {0.0, 0.0};
  MPI_Request stress_req_ = MPI_REQUEST_NULL;
  pfsph::Evaluation evaluation() const;
  template <int D> void defgrad_positions_t();
  template <int D, bool IMG> void gradients(double *const *u, const pfsph::Mat<D> &init, double **out, bool zero_rest);
  template <int D> void detectors_t(double **out);
  template <int D> void tally_virial_t();
  template <int D, bool IMG> Spectrum spectrum_t(const double *body, int nbodies);
  Spectrum spectrum_;
  bool spectrum_ready_ = false;
  int spectrum_bodies_ = 0;    // the number of bodies of that estimate
  bool warned_exclude_ = false;
  std::vector<pfsph::Plane> symmetry_planes();
};

}    // namespace LAMMPS_NS
#endif
#endif
