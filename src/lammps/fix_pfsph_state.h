/* pfsph -- fix PFSPH_STATE: the per-particle state of the method and its reference bonds
 * (internal, created by pair_style pfsph).  The LAMMPS plugin loader cannot register atom
 * styles, so the state that must travel with a particle lives here and implements the whole
 * migration contract of a fix: grow, copy, exchange (variable-length bond lists), restart and
 * memory usage.  Like LAMMPS's peridynamics partner fix it builds its bonds itself, once, at the
 * first run, from a cell search of its own and the settings pair_style pfsph gives it.
 *
 * Per particle:
 *   X0[3]   reference position          vol     reference volume V = m / rho0
 *   F[9]    deformation gradient, row-major F[i][3*a+b] (2D keeps F33 = 1, 1D uses F11)
 *   vn[3], Fn[9]                        the U^n backup of the Runge-Kutta schemes
 *   dF[9]   dF/dt of the last evaluation (not migrated: consumed before any exchange)
 *   npartner, partner[k] (tag), pcode[k] (mirror-image code, 0 = the particle itself),
 *   the bond records in three streams (src/core/layout.h), and plocal[k], the local index of
 *   partner k (rebuilt at every reneighbouring, not migrated), all in one compact store of
 *   rows (owned particles only, no padding; see the members below) */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_STATE_H
#define PFSPH_FIX_PFSPH_STATE_H

#include "fix.h"

#include "huge_pages.h"
#include "mirror.h"
#include "operators.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace LAMMPS_NS {

class FixPfsphState : public Fix {
 public:
  // what the reference bonds are built with (pair_style pfsph gives it in its init_style)
  struct BuildSettings {
    int dim;
    double h;                            // smoothing length: support 2h
    bool mixed;                          // mixed kernel and gradient correction, else gradient only
    std::vector<pfsph::Plane> planes;    // mirror planes
    bool lean = false;                   // store lean: no stream B where it is the partners' stream A
  };

  FixPfsphState(class LAMMPS *, int, char **);
  ~FixPfsphState() override;
  int setmask() override;
  void init() override;
  void setup_post_neighbor() override;
  void post_neighbor() override;
  void pre_exchange() override;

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
  void write_data_header(FILE *, int) override;
  void restart(char *) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_border(int, int *, double *) override;
  int unpack_border(int, int, double *) override;
  double memory_usage() override;

  // reference densities by type: the volumes are V = m / rho0 from then on
  void set_reference_density(const std::vector<double> &rho0_by_type) { rho0_ = rho0_by_type; }
  double particle_volume(int i) const;
  // smallest and largest reference volume of all particles (an error names a particle with V <= 0)
  void volume_range(double &vmin, double &vmax);
  // the body's lowest reference coordinate on each axis (collective): the origin of its
  // reference lattice indices (X0 - lo) / dx
  void lowest_x0(double *lo) const;
  // the settings of the build; once built, they must be the ones the bonds were built with
  void configure(const BuildSettings &s);

  bool built() const { return built_; }
  bool partners_current() const;
  // at every set-up (collective): the particles, their IDs and masses are those the bonds were
  // built for, else an error names the command that changed them (fix_pfsph_state_check.cpp)
  void check_body();
  void check_count() const;
  void check_masses() const;
  int dim() const { return dim_; }
  // incremented whenever the partners' local indices are remapped (reneighbouring, build)
  long bond_epoch() const { return bond_epoch_; }
  long build_epoch() const { return build_epoch_; }
  const pfsph::MirrorImages &images() const { return images_; }
  pfsph::BondStreams bonds() const;
  int npartner(int i) const { return npartner_[i]; }
  tagint partner(int i, int k) const { return partner_[i][k]; }
  int image_code(int i, int k) const { return pcode_[i][k]; }
  // the largest |pressure| of the run so far (the scale of the D2 pressure sensor; restarted)
  double pressure_peak() const { return pressure_peak_; }
  // the time step fix pfsph/integrate set last (0: none): a fix pfsph/integrate defined again
  // tells it from a timestep the user gave (this fix outlives the integrator)
  struct IntegratorStep {
    double dt = 0.0, base = 0.0;    // the step set last and the step without the limit
    bool user = false;              // the base is a timestep the user gave (no cfl)
  };
  const IntegratorStep &integrator_step() const { return integrator_step_; }
  void set_integrator_step(const IntegratorStep &s) { integrator_step_ = s; }
  void raise_pressure_peak(double p) { pressure_peak_ = std::max(pressure_peak_, p); }

  // the per-atom state (owned particles), integrated by fix pfsph/integrate.  X0 is the
  // unwrapped reference position (image flags applied), so that u = unwrapped x - X0 holds across
  // periodic boundaries.
  double **x0() const { return X0; }
  void unwrapped(int i, double *xu) const;      // x of owned particle i with its image flags applied
  void displacement(int i, double *u) const;    // unwrapped x - X0 (3)
  bool bonded_across_periodic_boundary();       // global: a bond reaches a periodic image
  // each owned particle's share in the energy and work sums, 1/2 for each mirror plane it lies on
  // (docs/fix_pfsph_symmetry.md), or nullptr without planes (every share 1); valid until the
  // particles are reordered or migrate (recomputed after each reneighbouring)
  const double *energy_shares();
  double *volume() const { return vol; }
  double **defgrad() const { return F; }
  double **defgrad_rate() const { return dF; }
  double **v_backup() const { return vn; }
  double **F_backup() const { return Fn; }

 private:
  BuildSettings settings_{3, 0.0, true, {}, false};
  std::vector<double> rho0_;
  pfsph::MirrorImages images_;
  int built_ = 0;
  int dim_ = 0;    // dimension the operators were built for
  int maxpartner = 0;
  int nbv = 0;                   // values of a canonical bond record
  int na = 0, nb = 0, nc = 0;    // values of a record in the streams A, B, C
  double h_built = 0.0;
  bigint natoms_built = 0;
  double pressure_peak_ = 0.0;
  IntegratorStep integrator_step_;
  std::vector<pfsph::Plane> planes_built;
  long bond_epoch_ = 0;        // changes whenever the partners' local indices may have changed
  long build_epoch_ = 0;       // changes when the bond rows are built or read again
  long checked_epoch_ = -1;    // the bond epoch whose bond lengths check_body checked

  double **X0 = nullptr;
  std::vector<double> share_;    // energy_shares(), of the particle order of share_epoch_, share_n_
  long share_epoch_ = -1;
  int share_n_ = -1;
  // a particle within this of a mirror plane lies on it (no image there; a share of 1/2)
  double plane_tolerance() const { return 1.0e-10 * settings_.h; }
  double reach_cutoff_ = 0.0;    // the ghost cutoff the stretched bonds asked for (0: none; restarted)
  void reach_bonds();
  bool comm_x0_ = false;    // forward communication: X0 (else the corrections)
  int comm_width_ = 0;
  double *vol = nullptr;
  double **F = nullptr;
  double **vn = nullptr;
  double **Fn = nullptr;
  double **dF = nullptr;
  // the compact bond store: the bonds of owned particle i are the npartner_[i] records from
  // offset off_[i] of the pools (no padding to the largest count, none for ghosts).  Exchange and
  // restart append the rows of arriving particles at the end, leaving holes where particles
  // left; at every reneighbouring the appended rows move into those holes where they fit, and
  // the store is rewritten in local order, back to back, when the holes or the rows out of
  // order grow large (compact_bonds).
  // partner_[i], pcode_[i], plocal[i] and bondA/B/C[i] point at particle i's row.
  int *npartner_ = nullptr;
  bigint *off_ = nullptr;
  bigint pool_used_ = 0;    // records in use (rows and holes)
  pfsph::BigVector<tagint> pool_tag_;
  pfsph::BigVector<int> pool_code_, pool_local_;
  pfsph::BigVector<double> pool_A_, pool_B_, pool_C_;
  int nmax_rows_ = 0;    // per-atom slots with initialised rows
  std::vector<tagint *> partner_;
  std::vector<int *> pcode_;
  std::vector<double *> bondA, bondB, bondC;
  // the particles the partners' local indices were mapped to (map_partners): counts, and
  // border_epoch_ (new ghosts) at that time
  struct Mapped {
    int nlocal = -1, nghost = -1;
    long border_epoch = -1;
  } mapped_;
  long border_epoch_ = 0;
  int pack_x0(int n, const int *list_, double *buf) const;
  int unpack_x0(int n, int first, const double *buf);
  void forward_x0();
  // stream C keeps the D2 weight only, and the reference bond vector is derived from the X0 of
  // the owned and ghost particles (which travel with the ghosts: pack_border), when that gives
  // every stored vector to the bit, as in a body that does not reach across a periodic boundary
  // (derive_bond_geometry, checked after every build and restart read)
  bool derived_c_ = false;
  bool derive_pending_ = false;
  // no stream B (nb = 0): in a body without mirror planes or bonds across a periodic boundary,
  // the record of bond (a, b) in it is, to the bit, b's stream A record of its bond back to a
  // (checked when the bonds are built, and after read_restart).  pool_rev_ then holds, per bond,
  // the position of that bond in b's row, and the ghosts get copies of their owners' stream A
  // rows (ghost_A_) with every new set of ghosts, by forward communication in chunks
  // (communicate_rows; the partner IDs too, ghost_tag_, where the positions are looked up)
  bool reverse_b_ = false;
  bool reverse_pending_ = false;
  bool lean_ran_ = false;       // a run used the lean store
  bool codes_stored_ = true;    // pool_code_ in use (mirror planes); else every code is 0
  std::vector<int> zero_codes_;
  pfsph::BigVector<std::uint16_t> pool_rev_;
  std::vector<int> id_order_;    // the owned particles by ID (set at every partner mapping)
  pfsph::BigVector<double> ghost_A_;
  pfsph::BigVector<tagint> ghost_tag_;
  std::vector<int> ghost_np_;
  struct RowsSent {
    int nlocal = -1, nghost = -1;
    long border_epoch = -1, build_epoch = -1;
  } ghost_rows_;
  enum class RowComm { NONE, TAGS, RECORDS };
  RowComm comm_rows_ = RowComm::NONE;
  int comm_chunk_ = 0;
  static constexpr int kRowChunk = 64;    // values per particle in one forward communication
  int rev_width() const { return reverse_b_ ? 1 : 0; }
  void communicate_rows(RowComm what);
  const double *records_of(int j) const;
  const tagint *ids_of(int j, int &np) const;
  double row_value(int j, int e) const;
  int pack_rows(int n, const int *list_, double *buf) const;
  void unpack_rows(int n, int first, const double *buf);
  bool ghost_rows_current() const;
  bool find_reverse(bool check, bool &nan_seen, pfsph::BigVector<std::uint16_t> &rev);
  void derive_reverse_records();
  void use_reverse_records();
  void store_stream_b();
  // why store lean, asked for, keeps the full store (said in the log by lean_refused)
  enum class LeanObstacle { PLANES_OR_PERIODIC, RECORDS, BOND_COUNT };
  void lean_refused(LeanObstacle why) const;
  void order_by_id();    // id_order_ from the owned particles' IDs
  const double *reverse_of(int i, int k, int j) const;
  void derive_bond_geometry();
  void use_derived_vectors();
  void bond_vector_of(int i, int k, int j, double *dX) const;
  int exchange_bond_width() const;
  std::vector<int *> plocal;
  double **corr = nullptr;    // per-particle correction data during the build (owned + ghosts)

  void init_atom(int i);
  void update_maxexchange();
  void allocate_bonds(int maxpartner_new, int dim_new, bool with_codes);
  void reserve_pool(bigint nbonds);
  void bind_row(int i);
  void bind_rows();
  void append_row(int i, int np);
  void compact_bonds();
  bool rows_in_order(bigint &live, int &breaks) const;
  bool fill_holes();
  void rewrite_rows(bigint live);
  static constexpr int kHoleFraction = 16;    // holes tolerated: 1/16 of the bonds
  void map_partners();
  void report_first(bool mine, tagint *ids, double &value) const;
  long far_bonds(bool first_only, tagint *first, double &far) const;
  void report_far_bonds(long all, bool mine, tagint *first, double far) const;
  int pack_reference(int i, double *buf) const;
  int unpack_reference(int i, const double *buf);
  int pack_bonds(int i, double *buf, bool restart) const;
  int unpack_bonds(int i, const double *buf, bool restart);
  void get_bond(int i, int k, double *canonical) const;
  void set_bond(int i, int k, const double *canonical);
  void check_configuration(const BuildSettings &s) const;
  // a bond candidate: the partner's tag, the image code and the partner's local index
  struct Candidate {
    tagint tag;
    int code;
    int j;
  };
  void build_bonds();
  template <int D> void find_partners(double support);
  template <int D> void check_volumes();
  template <int D> void build_bonds_t();
  template <int D> void check_geometry() const;
  void report_singular(const std::vector<tagint> &singular) const;
};

}    // namespace LAMMPS_NS
#endif
#endif
