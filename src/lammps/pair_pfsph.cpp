/* pfsph -- pair_style pfsph, see pair_pfsph.h */
#include "pair_pfsph.h"

#include "fix_pfsph_state.h"
#include "fix_pfsph_symmetry.h"

#include "detectors.h"
#include "evaluation.h"
#include "kernel.h"
#include "material_file.h"
#include "operators.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "fix.h"
#include "modify.h"
#include "neighbor.h"
#include "platform.h"
#include "update.h"
#include "utils.h"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

using namespace LAMMPS_NS;
using pfsph::Mat;
using pfsph::Vec;
namespace layout = pfsph::layout;
using Comm_ = pfsph::layout::Comm;

// an address inside this shared object, to find the folder it was installed in
extern "C" void pfsph_plugin_anchor() {}

namespace {
// a material file: as given, in $LAMMPS_POTENTIALS, or in the potentials folder installed
// beside this plugin (site-packages/pfsph/potentials)
std::string find_material_file(const std::string &name)
{
  if (platform::file_is_readable(name)) return name;
  std::string path = utils::get_potential_file_path(name);
  if (!path.empty()) return path;
  Dl_info info;
  if (dladdr((void *) &pfsph_plugin_anchor, &info) && info.dli_fname) {
    const std::string dir = platform::path_dirname(info.dli_fname);
    for (const std::string &cand :
         {platform::path_join(dir, "potentials"), platform::path_join(platform::path_dirname(dir), "potentials")}) {
      const std::string f = platform::path_join(cand, platform::path_basename(name));
      if (platform::file_is_readable(f)) return f;
    }
  }
  return name;
}

}    // namespace

/* ---------------------------------------------------------------------- */

PairPfsph::PairPfsph(LAMMPS *lmp, bool omp_style) : Pair(lmp), omp_style_(omp_style)
{
  single_enable = 0;
  restartinfo = 0;
  one_coeff = 0;
  manybody_flag = 1;
  no_virial_fdotr_compute = 1;
  centroidstressflag = CENTROID_NOTAVAIL;
  comm_forward = layout::comm_size(Comm_::STRESS, 3, true);
}

PairPfsph::~PairPfsph()
{
  memory->destroy(uvec);
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

/* ----------------------------------------------------------------------
   pair_style pfsph keyword value ...
------------------------------------------------------------------------- */

void PairPfsph::settings(int narg, char **arg)
{
  const std::string units = update->unit_style;
  if (units != "si" && units != "cgs" && units != "micro" && units != "nano" && units != "lj")
    error->all(FLERR,
               "pair_style pfsph: units {} are not a consistent continuum unit system "
               "(stress x volume must be energy); use si, cgs, micro, nano or lj",
               units);
  Settings s;
  int iarg = 0;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "pair_style pfsph " + key, error);
    const std::string val = arg[iarg + 1];
    if (key == "hratio") {
      s.hratio = utils::numeric(FLERR, val, false, lmp);
      if (!(s.hratio > 1.0) || s.hratio > 4.0)
        error->all(FLERR, "pair_style pfsph: hratio must be in (1, 4], got {}", val);
      s.h = 0.0;
    } else if (key == "h") {
      s.h = utils::numeric(FLERR, val, false, lmp);
      if (!(s.h > 0.0)) error->all(FLERR, "pair_style pfsph: h must be > 0, got {}", val);
    } else if (key == "correction") {
      if (val == "mixed") s.correction = MIXED;
      else if (val == "gradient") s.correction = GRADIENT;
      else error->all(FLERR, "pair_style pfsph: correction must be mixed or gradient, got {}", val);
    } else if (key == "formulation") {
      if (val == "pF" || val == "pf") s.formulation = PF;
      else if (val == "disp") s.formulation = DISP;
      else error->all(FLERR, "pair_style pfsph: formulation must be pF or disp, got {}", val);
    } else if (key == "dim") {
      s.dim = utils::inumeric(FLERR, val, false, lmp);
      if (s.dim < 1 || s.dim > 3) error->all(FLERR, "pair_style pfsph: dim must be 1, 2 or 3, got {}", val);
    } else if (key == "stretch") {
      s.stretch = utils::numeric(FLERR, val, false, lmp);
      if (!(s.stretch >= 1.0)) error->all(FLERR, "pair_style pfsph: stretch must be >= 1, got {}", val);
    } else if (key == "store") {
      if (val == "full") s.lean = false;
      else if (val == "lean") s.lean = true;
      else error->all(FLERR, "pair_style pfsph: store must be full or lean, got {}", val);
    } else {
      error->all(FLERR, "pair_style pfsph: unknown keyword {}", key);
    }
    iarg += 2;
  }
  settings_ = s;
  spectrum_ready_ = false;
  dim_ = s.dim ? s.dim : domain->dimension;
  if (dim_ == 3 && domain->dimension != 3) error->all(FLERR, "pair_style pfsph: dim 3 needs 'dimension 3'");
  if (dim_ == 2 && domain->dimension != 2)
    error->all(FLERR, "pair_style pfsph: dim 2 (plane strain) needs 'dimension 2'");
  // the state fix exists from here on, so that dumps and variables defined before the first
  // run can refer to f_PFSPH_STATE; after read_restart it picks up the stored state
  if (!modify->get_fix_by_id("PFSPH_STATE")) modify->add_fix("PFSPH_STATE all PFSPH_STATE");
}

/* ----------------------------------------------------------------------
   pair_coeff I J model|file FILE [keyword value ...]
------------------------------------------------------------------------- */

void PairPfsph::coeff(int narg, char **arg)
{
  if (narg < 3) utils::missing_cmd_args(FLERR, "pair_coeff (pfsph)", error);
  if (!allocated) {
    allocated = 1;
    const int n = atom->ntypes;
    memory->create(setflag, n + 1, n + 1, "pair:setflag");
    memory->create(cutsq, n + 1, n + 1, "pair:cutsq");
    for (int i = 0; i <= n; i++)
      for (int j = 0; j <= n; j++) setflag[i][j] = 0;
    mat_.assign(n + 1, pfsph::Material());
    have_mat_.assign(n + 1, 0);
  }
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  pfsph::MaterialSpec spec;
  int iarg = 2;
  if (strcmp(arg[2], "file") == 0) {
    if (narg < 4) utils::missing_cmd_args(FLERR, "pair_coeff (pfsph) file", error);
    const std::string fname = find_material_file(arg[3]);
    std::ifstream in(fname);
    if (!in)
      error->all(FLERR,
                 "pair_coeff (pfsph): cannot open material file {} (looked in the current "
                 "folder, $LAMMPS_POTENTIALS and the pfsph package's potentials folder)",
                 arg[3]);
    try {
      spec = pfsph::parse_material_file(in, fname, update->unit_style);
    } catch (std::exception &e) {
      error->all(FLERR, "pair_coeff (pfsph): {}", e.what());
    }
    iarg = 4;
  } else {
    spec.model = arg[2];
    if (!pfsph::Material::is_model(spec.model))
      error->all(FLERR,
                 "pair_coeff (pfsph): expected a material model (linear or neohookean) or "
                 "'file FILE' after the types, got {}",
                 spec.model);
    iarg = 3;
  }
  if ((narg - iarg) % 2) error->all(FLERR, "pair_coeff (pfsph): keyword {} has no value", arg[narg - 1]);
  for (; iarg < narg; iarg += 2) {
    const std::string key = arg[iarg];
    if (key == "model") {
      spec.model = arg[iarg + 1];
      continue;
    }
    if (!pfsph::Material::is_parameter(key))
      error->all(FLERR, "pair_coeff (pfsph): unknown keyword {} (rho, E, nu, mu, kappa, file)", key);
    spec.par[key] = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
  }
  if (spec.model.empty()) error->all(FLERR, "pair_coeff (pfsph): no material model (linear or neohookean)");

  pfsph::Material m;
  try {
    m = pfsph::Material(spec.model, spec.par, dim_ ? dim_ : domain->dimension);
  } catch (std::exception &e) {
    error->all(FLERR, "pair_coeff (pfsph): {}", e.what());
  }
  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    if (i < jlo || i > jhi) continue;
    mat_[i] = m;
    have_mat_[i] = 1;
    spectrum_ready_ = false;
    setflag[i][i] = 1;
    count++;
  }
  if (count == 0)
    error->all(FLERR, "pair_coeff (pfsph): a material belongs to one type: use I I or * *, got {} {}", arg[0], arg[1]);
}

/* ----------------------------------------------------------------------
   the mirror planes of fix pfsph/symmetry
------------------------------------------------------------------------- */

std::vector<pfsph::Plane> PairPfsph::symmetry_planes()
{
  std::vector<pfsph::Plane> planes;
  for (auto f : modify->get_fix_by_style("^pfsph/symmetry$")) {
    const pfsph::Plane p = dynamic_cast<FixPfsphSymmetry *>(f)->plane();
    if (p.axis >= dim_)
      error->all(FLERR, "fix {} pfsph/symmetry: a plane normal to {} does not exist in a dim {} model", f->id,
                 "xyz"[p.axis], dim_);
    planes.push_back(p);
  }
  return planes;
}

/* ---------------------------------------------------------------------- */

void PairPfsph::init_style()
{
  if (!atom->tag_enable) error->all(FLERR, "pair_style pfsph needs atom IDs (atom_modify id yes)");
  if (atom->map_style == Atom::MAP_NONE)
    error->all(FLERR, "pair_style pfsph needs an atom map: add 'atom_modify map array' (or hash) "
                      "before the box is created");
  if (update->whichflag == 2)
    error->all(FLERR, "pair_style pfsph does not support minimize: its forces (with the dissipation and the "
                      "evolved F of formulation pF) are not the gradient of an energy; to reach a static state, "
                      "run dynamics with fix viscous (or fix langevin) until the body is at rest");
  if (strstr(update->integrate_style, "respa"))
    error->all(FLERR, "pair_style pfsph does not support run_style {}; use run_style verlet", update->integrate_style);
  // every particle is a pfsph particle, and its force the body's own: fix pfsph/integrate would
  // take another style's forces as the body's internal ones (the projection cancels their net force
  // and torque on each body, the energy balance misses their work)
  check_commands();
  if (force->pair != this)
    error->all(FLERR,
               "pair_style pfsph cannot be a sub-style of pair_style {}: fix pfsph/integrate would take the "
               "other styles' forces as the body's own; use pair_style pfsph alone, fix pfsph/contact for "
               "contact between bodies, and LAMMPS's force fixes (fix wall/region, fix addforce, ...) for "
               "external loads (docs/lammps_commands.md)",
               force->pair_style);

  // pfsph/omp: as many threads as 'package omp' (which -sf omp issues) gave LAMMPS
  nthreads_ = omp_style_ ? std::max(1, comm->nthreads) : 1;
#ifndef PFSPH_HAVE_OPENMP
  if (omp_style_ && nthreads_ > 1) {
    if (comm->me == 0)
      error->warning(FLERR, "pair_style pfsph/omp: this build of the plugin has no OpenMP; running on 1 thread");
    nthreads_ = 1;
  }
#endif
  if (omp_style_ && comm->me == 0) utils::logmesg(lmp, "pair pfsph/omp: {} OpenMP thread(s) per MPI rank\n", nthreads_);
  // which copy of the plugin runs (pfsphplugin.cpp): the last bits of a trajectory depend on it
  if (comm->me == 0 && !isa_logged_) utils::logmesg(lmp, "pair pfsph: {} build\n", pfsph_isa_name);
  isa_logged_ = true;

  // formulation pF evolves F in fix pfsph/integrate: another integrator would move the particles
  // while F stays the identity (disp computes F from the positions and may run without it)
  if (settings_.formulation == PF && modify->get_fix_by_style("^pfsph/integrate").empty())
    for (auto f : modify->get_fix_list())
      if (f->time_integrate)
        error->all(FLERR,
                   "pair_style pfsph formulation pF needs fix pfsph/integrate, which evolves F: fix {} ({}) "
                   "would move the particles while F stays the identity",
                   f->id, f->style);
  state_ = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
  if (!state_) error->all(FLERR, "pair_style pfsph: fix PFSPH_STATE is missing; issue pair_style pfsph again");
  if (atom->natoms == 0) error->all(FLERR, "pair_style pfsph: there are no particles");

  // reference volumes V = m / rho0, the particle spacing from them, and h
  rho0_.assign(atom->ntypes + 1, 0.0);
  cmax_ = kmax_ = 0.0;
  for (int t = 1; t <= atom->ntypes; t++) {
    rho0_[t] = mat_[t].rho0();
    if (have_mat_[t]) {
      cmax_ = std::max(cmax_, mat_[t].cp());
      kmax_ = std::max(kmax_, mat_[t].pressure_modulus(dim_));
    }
  }
  state_->set_reference_density(rho0_);
  double vmin, vmax;
  state_->volume_range(vmin, vmax);
  dx_ = std::pow(vmax, 1.0 / dim_);
  hmin_ = std::pow(vmin, 1.0 / dim_);
  h_ = settings_.h > 0.0 ? settings_.h : settings_.hratio * dx_;
  // LAMMPS rebuilds the ghosts whenever a particle has moved skin/2; the bonds need no rebuild, so a
  // skin of a fraction of the spacing keeps rebuilds rare (the default skin of units si is 1 mm)
  if (neighbor->skin < 0.1 * dx_ && !neighbor->build_once && !warned_skin_ && comm->me == 0) {
    warned_skin_ = true;
    error->warning(FLERR,
                   "pair pfsph: the neighbor skin {:.3g} is {:.2g} of the particle spacing {:.4g}: LAMMPS rebuilds the "
                   "neighbour lists whenever a particle has moved skin/2, so nearly every step; use 'neighbor {:.4g} "
                   "bin' (half the spacing)",
                   neighbor->skin, neighbor->skin / dx_, dx_, 0.5 * dx_);
  }

  // what the bonds are built with; for a built body it must be what they were built with
  state_->configure({dim_, h_, settings_.correction == MIXED, symmetry_planes(), settings_.lean});

  comm_forward = layout::comm_size(Comm_::STRESS, dim_, true, true);
  comm_forward = std::max(comm_forward, layout::comm_size(Comm_::STRESS_LAPLACIAN, dim_, true, true));
}

/* ---------------------------------------------------------------------- */

double PairPfsph::init_one(int i, int j)
{
  if (!have_mat_[i] || !have_mat_[j])
    error->all(FLERR, "pair_coeff (pfsph): no material for atom type {}", have_mat_[i] ? j : i);
  // the ghost cutoff covers bonds stretched up to 'stretch' times the kernel support
  return 2.0 * h_ * settings_.stretch;
}

/* ---------------------------------------------------------------------- */

void PairPfsph::set_body_force(const double *g)
{
  for (int a = 0; a < 3; a++) body_[a] = g[a];
}

double PairPfsph::switch_of(int i) const
{
  return (pw && dissipation_.kappa2 > 0.0) ? pw[layout::kStrideW * i + layout::kSlotSwitch] : 0.0;
}

double PairPfsph::theta_of(int i, int slot) const
{
  const bool have = pw && dissipation_.kappa2 > 0.0 && dissipation_.form == pfsph::jst::DIFFERENCE;
  return have ? pw[layout::kStrideW * i + slot] : 0.0;
}

/* ---------------------------------------------------------------------- */

void PairPfsph::grow_scratch()
{
  if (atom->nmax <= nmax_scratch) return;
  nmax_scratch = atom->nmax;
  for (auto *mem : {&pv_mem, &pw_mem, &wf_mem, &gvo_mem}) pfsph::release(*mem);
  memory->destroy(uvec);
  // zero-filled: the slots a dimension or a setting leaves unused are read as zeros.  The
  // flux loop reads the partners' pv, pw and wf out of order: huge pages where the kernel gives
  // them (huge_pages.h; gvo, read in order, is allocated the same way)
  auto zeros = [&](pfsph::BigVector<double> &mem, int stride, const char *name) {
    const size_t n = (size_t) stride * nmax_scratch;
    try {
      mem.resize(n);
    } catch (const std::bad_alloc &) {
      error->one(FLERR, "Failed to allocate {} bytes for array {}", n * sizeof(double), name);
    }
    return mem.data();
  };
  pv = zeros(pv_mem, layout::kStrideV, "pfsph:pv");
  pw = zeros(pw_mem, layout::kStrideW, "pfsph:pw");
  wf = zeros(wf_mem, layout::kStrideF, "pfsph:wf");
  gvo = zeros(gvo_mem, layout::kStrideF, "pfsph:gvo");
  memory->create(uvec, nmax_scratch, 3, "pfsph:uvec");
}

void PairPfsph::require_bonds(const char *what)
{
  if (!state_ || !state_->built())
    error->all(FLERR, "pair pfsph: the reference bonds are not built yet ({} needs them; do 'run 0' first)", what);
  grow_scratch();
}

/* ----------------------------------------------------------------------
   verlet calls this once per step; the integrator calls evaluate() itself
------------------------------------------------------------------------- */

void PairPfsph::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  // (LAMMPS's per-atom tallies would stay zero: say so instead of giving zeros)
  if (eflag_atom || vflag_atom || cvflag_atom)
    error->all(FLERR, "pair pfsph tallies no per-atom {} (compute {}/atom would read zeros); use {}",
               eflag_atom ? "energy" : "virial", eflag_atom ? "pe" : "stress",
               eflag_atom ? "compute pfsph/atom energy vol (a particle's energy is V psi)"
                          : "compute pfsph/atom Pxx ... Pzz pressure (the first Piola-Kirchhoff stress)");
  if (update->setupflag && state_) state_->check_body();
  evaluate(eflag_global && (update->setupflag || energy_in_compute_));
}

void PairPfsph::evaluate(bool energy)
{
  require_bonds("an evaluation");
  const bool img = state_->images().any();
  const double drift = drift_dt_;
  drift_dt_ = 0.0;
  if (drift > 0.0) {
    if (dim_ == 1) img ? evaluate_leapfrog_t<1, true>(energy, drift) : evaluate_leapfrog_t<1, false>(energy, drift);
    else if (dim_ == 2)
      img ? evaluate_leapfrog_t<2, true>(energy, drift) : evaluate_leapfrog_t<2, false>(energy, drift);
    else img ? evaluate_leapfrog_t<3, true>(energy, drift) : evaluate_leapfrog_t<3, false>(energy, drift);
    return;
  }
  if (dim_ == 1) img ? evaluate_t<1, true>(energy) : evaluate_t<1, false>(energy);
  else if (dim_ == 2) img ? evaluate_t<2, true>(energy) : evaluate_t<2, false>(energy);
  else img ? evaluate_t<3, true>(energy) : evaluate_t<3, false>(energy);
}

/* ----------------------------------------------------------------------
   plain views of the arrays of one evaluation (docs/theory.md (20)-(21))
------------------------------------------------------------------------- */

pfsph::Evaluation PairPfsph::evaluation() const
{
  pfsph::Evaluation ev;
  ev.nlocal = atom->nlocal;
  ev.nth = nthreads_;
  ev.type = atom->type;
  ev.vol = state_->volume();
  ev.v = atom->v;
  ev.F = state_->defgrad();
  ev.dF = state_->defgrad_rate();
  ev.f = atom->f;
  ev.mat = mat_.data();
  ev.bonds = state_->bonds();
  ev.images = &state_->images();
  ev.bsum = bsum.data();
  ev.pv = pv;
  ev.pw = pw;
  ev.wf = wf;
  ev.gvo = gvo;
  ev.body = body_;
  ev.want_dF = (settings_.formulation == PF);
  ev.power = power_.data();
  return ev;
}

template <int D, bool IMG> void PairPfsph::evaluate_t(bool energy)
{
  // displacement baseline: F from the current positions
  if (settings_.formulation == DISP) defgrad_positions_t<D>();
  update_bond_sums<D>();
  power_.assign(2 * (size_t) std::max(atom->nlocal, 1), 0.0);
  pfsph::Evaluation ev = evaluation();

  // stress of the owned particles; J <= 0 or a non-finite value stops the run
  if (energy) eng_scratch.assign(std::max(atom->nlocal, 1), 0.0);
  double pmax = 0.0;
  const int nbad = ev.stress_pass<D>(energy ? eng_scratch.data() : nullptr, pmax);
  // the stress check's reduction runs while the stress goes to the ghosts
  start_stress_check(nbad, pmax);
  if (energy) sum_energy();
  forward(Comm_::STRESS);
  const double pressure_scale = finish_stress_check<D>(nbad);
  ev.jst =
      pfsph::jst::coefficients(dissipation_, cmax_, hmin_, update->dt, pressure_scale, volumetric_d4() ? kmax_ : 0.0);
  if (ev.jst.d4() || ev.jst.d2() || ev.jst.dj()) {
    ev.first_pass<D, IMG>();
    if (ev.jst.dj()) ev.volumetric_first<D, IMG>();
    forward(Comm_::LAPLACIAN);
  }
  ev.flux_pass<D, IMG>();
  if (ev.jst.dj()) ev.volumetric_flux<D, IMG>();
  sum_power();
}

// the rank-local strain energy of the particles, summed in local order whatever the thread count
// (a particle on a mirror plane counts with its share, FixPfsphState::energy_shares)
void PairPfsph::sum_energy()
{
  const double *w = state_->energy_shares();
  double eng = 0.0;
  for (int i = 0; i < atom->nlocal; i++) eng += w ? w[i] * eng_scratch[i] : eng_scratch[i];
  eng_vdwl = eng;
}

// the rank-local powers of D4 and D2, summed in local order (with the shares, as the energy)
void PairPfsph::sum_power()
{
  const double *w = state_->energy_shares();
  last_power_[0] = last_power_[1] = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double s = w ? w[i] : 1.0;
    last_power_[0] += s * power_[2 * i];
    last_power_[1] += s * power_[2 * i + 1];
  }
}

/* ----------------------------------------------------------------------
   the leapfrog's evaluation (formulation pF): the first pass runs on the drifted velocities
   before the stress, so that the same loop gives the F rate (grad v) that drifts F, the D4
   Laplacian and the D2 sensor (from the pressure of F before its drift: a sensor one drift
   behind); then F += dt grad v, the stress of the new F and the flux pass.  Two bond passes
   where a separate F-rate pass would make three (docs/theory.md (52)).
------------------------------------------------------------------------- */

template <int D, bool IMG> void PairPfsph::evaluate_leapfrog_t(bool energy, double dt)
{
  update_bond_sums<D>();
  power_.assign(2 * (size_t) std::max(atom->nlocal, 1), 0.0);
  pfsph::Evaluation ev = evaluation();
  ev.jst = pfsph::jst::coefficients(dissipation_, cmax_, hmin_, update->dt, state_->pressure_peak(),
                                    volumetric_d4() ? kmax_ : 0.0);
  ev.template pressure_and_velocity<D>();
  forward(Comm_::VELOCITY_PRESSURE);
  ev.template first_pass<D, IMG>(true);
  if (ev.jst.dj()) ev.template volumetric_first<D, IMG>();
  ev.template drift_F<D>(dt);
  if (energy) eng_scratch.assign(std::max(atom->nlocal, 1), 0.0);
  double pmax = 0.0;
  const int nbad = ev.template stress_pass<D>(energy ? eng_scratch.data() : nullptr, pmax);
  start_stress_check(nbad, pmax);
  // the stress and the first pass's fields in one communication, with the check's reduction
  forward(ev.jst.d4() || ev.jst.d2() || ev.jst.dj() ? Comm_::STRESS_LAPLACIAN : Comm_::STRESS_ONLY);
  finish_stress_check<D>(nbad);
  ev.want_dF = false;
  ev.dt_vol = dt;
  ev.template flux_pass<D, IMG>();
  // (the volumetric D4 changes F after the flux pass: the energy is that of the changed F, the
  // end of the step)
  if (ev.jst.dj()) ev.template volumetric_flux<D, IMG>(energy ? eng_scratch.data() : nullptr);
  if (energy) sum_energy();
  sum_power();
}

/* ----------------------------------------------------------------------
   after the stress pass: one reduction of the inverted-particle count and the largest
   |pressure| (started here, finished after the next halo exchange, which it overlaps); an
   inverted particle stops the run with its ID.  finish_stress_check returns the D2 sensor's pressure
   scale: the largest |pressure| seen so far in the run (kept by the state fix, restarts
   included), so that a field passing through zero everywhere at once (a standing wave at its
   node) does not look like a jump
------------------------------------------------------------------------- */

void PairPfsph::start_stress_check(int nbad, double pmax)
{
  stress_red_[0] = (double) nbad;
  stress_red_[1] = dissipation_.kappa2 > 0.0 ? pmax : 0.0;
  reductions_++;
  MPI_Iallreduce(stress_red_, stress_redall_, 2, MPI_DOUBLE, MPI_MAX, world, &stress_req_);
}

template <int D> double PairPfsph::finish_stress_check(int nbad)
{
  MPI_Wait(&stress_req_, MPI_STATUS_IGNORE);
  const double *redall = stress_redall_;
  state_->raise_pressure_peak(redall[1]);
  if (redall[0] > 0.0) {
    // the first inverted particle in local order, on the lowest rank that has one
    tagint bad_id = 0;
    double bad_J = 0.0;
    double **F = state_->defgrad();
    for (int i = 0; nbad && i < atom->nlocal; i++) {
      const double J = pfsph::load_F<D>(F[i]).determinant();
      if (!(J > 0.0) || !std::isfinite(J)) {
        bad_id = atom->tag[i];
        bad_J = J;
        break;
      }
    }
    int nbad_all = 0;
    MPI_Allreduce(&nbad, &nbad_all, 1, MPI_INT, MPI_SUM, world);
    int mine = nbad ? comm->me : comm->nprocs, first = 0;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, world);
    double rec[2] = {(double) bad_id, bad_J};
    MPI_Bcast(rec, 2, MPI_DOUBLE, first, world);
    error->all(FLERR,
               "pair pfsph: particle {} has J = det F = {:.6g} at step {} (time {:.6g}); {} "
               "particle(s) are inverted or non-finite. The body is too distorted for this "
               "resolution or the time step is unstable (lower cfl, raise kappa4){}",
               (tagint) rec[0], rec[1], update->ntimestep,
               update->atime + (update->ntimestep - update->atimestep) * update->dt, nbad_all,
               modify->n_post_force_any ? "; LAMMPS force fixes act on the body: a wall or spring too stiff for "
                                          "the step inverts particles too (make it softer or lower cfl)"
                                        : "");
  }
  return state_->pressure_peak();
}

/* ----------------------------------------------------------------------
   per-particle sums over the bonds that depend on the reference configuration only
   (layout::kSum*); a particle's sums depend on its own bond row only, so they are recomputed
   when the bonds were built again or the owned particles are no longer the same ones in the
   same local order (atom sorting, exchange): not at every reneighbouring of a fast body.  The
   local order changes only at a reneighbouring, which remaps the partners (bond_epoch), so the
   owned particles are compared only then, not at every evaluation
------------------------------------------------------------------------- */

template <int D> void PairPfsph::update_bond_sums()
{
  if (sums_epoch == state_->bond_epoch()) return;
  sums_epoch = state_->bond_epoch();
  const int nlocal = atom->nlocal;
  const tagint *tag = atom->tag;
  if (sums_build == state_->build_epoch() && sums_tags.size() == (size_t) nlocal &&
      std::equal(tag, tag + nlocal, sums_tags.begin()))
    return;
  sums_build = state_->build_epoch();
  sums_tags.assign(tag, tag + nlocal);
  bsum.assign((size_t) layout::kSumStride * std::max(nlocal, 1), 0.0);
  pfsph::bond_sums<D>(nlocal, state_->bonds(), bsum.data(), nthreads_);
}

/* ----------------------------------------------------------------------
   Gershgorin bound of the adjoint Laplacian pair L* L: the largest rate of D4 per unit c4
------------------------------------------------------------------------- */

double PairPfsph::laplacian_bound()
{
  require_bonds("the D4 bound");
  const pfsph::BondStreams b = state_->bonds();
  double r[2] = {0.0, 0.0};
  for (int i = 0; i < atom->nlocal; i++) {
    if (dim_ == 1) pfsph::jst::laplacian_bound_bonds<1>(i, b, r);
    else if (dim_ == 2) pfsph::jst::laplacian_bound_bonds<2>(i, b, r);
    else pfsph::jst::laplacian_bound_bonds<3>(i, b, r);
  }
  double all[2];
  MPI_Allreduce(r, all, 2, MPI_DOUBLE, MPI_MAX, world);
  return all[0] * all[1];
}

/* ----------------------------------------------------------------------
   F_a = I + sum_b V_b (u_b' - u_a) (x) G_ab from the current positions, u = x - X0
   (the displacement baseline's F, docs/theory.md (24); exact for affine motion)
------------------------------------------------------------------------- */

void PairPfsph::defgrad_from_positions()
{
  require_bonds("F from positions");
  if (dim_ == 1) defgrad_positions_t<1>();
  else if (dim_ == 2) defgrad_positions_t<2>();
  else defgrad_positions_t<3>();
}

template <int D> void PairPfsph::defgrad_positions_t()
{
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) state_->displacement(i, uvec[i]);
  forward(Comm_::DISPLACEMENT);
  const Mat<D> I = Mat<D>::Identity();
  if (state_->images().any()) gradients<D, true>(uvec, I, state_->defgrad(), false);
  else gradients<D, false>(uvec, I, state_->defgrad(), false);
}

// out_i = init + (grad u)_i for every owned particle (rows of 3x3; with zero_rest the entries
// outside the D x D block are set to zero)
template <int D, bool IMG> void PairPfsph::gradients(double *const *u, const Mat<D> &init, double **out, bool zero_rest)
{
  const pfsph::BondStreams b = state_->bonds();
  const pfsph::MirrorImages &img = state_->images();
  const int nlocal = atom->nlocal;
  const int nth = nthreads_;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    const Mat<D> g = pfsph::gradient<D, IMG>(i, u, b, img, init);
    if (zero_rest)
      for (int a = 0; a < 9; a++) out[i][a] = 0.0;
    pfsph::store_F<D>(out[i], g);
  }
}

/* ---------------------------------------------------------------------- */

double PairPfsph::memory_usage()
{
  return (double) nmax_scratch * (layout::kStrideV + layout::kStrideW + 2 * layout::kStrideF + 3) * sizeof(double) +
         (double) bsum.size() * sizeof(double);
}

void *PairPfsph::extract(const char *str, int &dimout)
{
  dimout = 0;
  if (strcmp(str, "h") == 0) return (void *) &h_;
  if (strcmp(str, "cmax") == 0) return (void *) &cmax_;
  return nullptr;
}
