/* pfsph -- pair_style pfsph, see pair_pfsph.h */
#include "pair_pfsph.h"

#include "fix_pfsph_state.h"
#include "fix_pfsph_symmetry.h"
#include "kernel.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"
#include "platform.h"
#include "utils.h"

#include <dlfcn.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

using namespace LAMMPS_NS;
using pfsph::Mat;

// the particle loops of an evaluation are independent per particle (owner computes, every
// write goes to particle i's own rows), so pair_style pfsph/omp threads them as they stand;
// 'nth' is the thread count of the loop's function (1 for pair_style pfsph).  Chunks of 256
// particles: large enough that a thread's partners stay in its own cache, small enough to even
// out the cost of the bonds D2 acts on (3969-particle column, 2 threads: 1.83x, against 1.7x
// with chunks of 64 or a static split)
#define PFSPH_PARALLEL_FOR _Pragma("omp parallel for schedule(dynamic, 256) num_threads(nth) if (nth > 1)")

// an address inside this shared object, to find the folder it was installed in
extern "C" void pfsph_plugin_anchor() {}

using pfsph::Vec;

namespace {
enum CommMode { COMM_CORR = 1, COMM_PV, COMM_W, COMM_U, COMM_V, COMM_UP };
// reciprocal condition number below which a correction matrix is reported as singular
constexpr double kMinRcond = 1.0e-8;
// smallest singular value accepted for the (dimensionless) moment matrix
constexpr double kMinSingular = 1.0e-6;
// pressure differences below this fraction of the bulk modulus do not trigger the D2 sensor
constexpr double kSensorFloor = 1.0e-12;
// largest dt times the D2 rate (Gershgorin bound) a particle may see: RK2 and leapfrog are
// stable on the negative real axis up to 2, and D2 adds to the hyperbolic part's spectrum
constexpr double kD2MaxStep = 0.75;
const char *const kPlaneTypes[] = {"symmetric", "skew", "antisymmetric"};
// D2 switches below this value are set to 0 (the term is skipped for the bond)
constexpr double kSwitchMin = 1.0e-2;
// software prefetch distance in the bond streams (doubles ahead of the record being read)
constexpr int kPrefetch = 64;
// how many particle IDs an error message lists
constexpr int kMaxReported = 10;
using Row3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
template <int D> using RowMat = Eigen::Matrix<double, D, D, Eigen::RowMajor>;

template <int D> inline Mat<D> load_F(const double *row)
{
  return Eigen::Map<const Row3>(row).topLeftCorner<D, D>();
}
template <int D> inline void store_F(double *row, const Mat<D> &F)
{
  Eigen::Map<Row3>(row).topLeftCorner<D, D>() = F;
}
}    // namespace

/* ---------------------------------------------------------------------- */

PairPfsph::PairPfsph(LAMMPS *lmp) : Pair(lmp)
{
  single_enable = 0;
  restartinfo = 0;
  one_coeff = 0;
  manybody_flag = 1;
  no_virial_fdotr_compute = 1;
  centroidstressflag = CENTROID_NOTAVAIL;
  comm_forward = 17;
  for (int c = 0; c < kCodes; c++) img_valid[c] = 0;
}

PairPfsph::~PairPfsph()
{
  memory->destroy(pv);
  memory->destroy(pw);
  memory->destroy(wf);
  memory->destroy(gvo);
  memory->destroy(uvec);
  memory->destroy(corr);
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
    error->all(FLERR, "pair_style pfsph: units {} are not a consistent continuum unit system "
               "(stress x volume must be energy); use si, cgs, micro, nano or lj", units);
  hratio = 1.3;
  h_user = 0.0;
  correction = MIXED;
  formulation = PF;
  dim_user = 0;
  stretch = 1.5;
  int iarg = 0;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "pair_style pfsph " + key, error);
    const std::string val = arg[iarg + 1];
    if (key == "hratio") {
      hratio = utils::numeric(FLERR, val, false, lmp);
      if (!(hratio > 1.0) || hratio > 4.0)
        error->all(FLERR, "pair_style pfsph: hratio must be in (1, 4], got {}", val);
      h_user = 0.0;
    } else if (key == "h") {
      h_user = utils::numeric(FLERR, val, false, lmp);
      if (!(h_user > 0.0)) error->all(FLERR, "pair_style pfsph: h must be > 0, got {}", val);
    } else if (key == "correction") {
      if (val == "mixed") correction = MIXED;
      else if (val == "gradient") correction = GRADIENT;
      else error->all(FLERR, "pair_style pfsph: correction must be mixed or gradient, got {}", val);
    } else if (key == "formulation") {
      if (val == "pF" || val == "pf") formulation = PF;
      else if (val == "disp") formulation = DISP;
      else error->all(FLERR, "pair_style pfsph: formulation must be pF or disp, got {}", val);
    } else if (key == "dim") {
      dim_user = utils::inumeric(FLERR, val, false, lmp);
      if (dim_user < 1 || dim_user > 3) error->all(FLERR, "pair_style pfsph: dim must be 1, 2 or 3, got {}", val);
    } else if (key == "stretch") {
      stretch = utils::numeric(FLERR, val, false, lmp);
      if (!(stretch >= 1.0)) error->all(FLERR, "pair_style pfsph: stretch must be >= 1, got {}", val);
    } else {
      error->all(FLERR, "pair_style pfsph: unknown keyword {}", key);
    }
    iarg += 2;
  }
  dim = dim_user ? dim_user : domain->dimension;
  // the state fix exists from here on, so that dumps and variables defined before the first
  // run can refer to f_PFSPH_STATE; after read_restart it picks up the stored state
  if (!modify->get_fix_by_id("PFSPH_STATE")) modify->add_fix("PFSPH_STATE all PFSPH_STATE");
  if (dim == 3 && domain->dimension != 3)
    error->all(FLERR, "pair_style pfsph: dim 3 needs 'dimension 3'");
  if (dim == 2 && domain->dimension != 2)
    error->all(FLERR, "pair_style pfsph: dim 2 (plane strain) needs 'dimension 2'");
}

/* ----------------------------------------------------------------------
   a material file: as given, in $LAMMPS_POTENTIALS, or in the potentials folder installed
   beside this plugin (site-packages/pfsph/potentials)
------------------------------------------------------------------------- */

std::string PairPfsph::find_material_file(const std::string &name)
{
  if (platform::file_is_readable(name)) return name;
  std::string path = utils::get_potential_file_path(name);
  if (!path.empty()) return path;
  Dl_info info;
  if (dladdr((void *) &pfsph_plugin_anchor, &info) && info.dli_fname) {
    const std::string dir = platform::path_dirname(info.dli_fname);
    for (const std::string &cand : {platform::path_join(dir, "potentials"),
                                   platform::path_join(platform::path_dirname(dir), "potentials")}) {
      const std::string f = platform::path_join(cand, platform::path_basename(name));
      if (platform::file_is_readable(f)) return f;
    }
  }
  return name;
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
    mat.assign(n + 1, pfsph::Material());
    have_mat.assign(n + 1, 0);
  }
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  std::string model;
  std::map<std::string, double> par;
  int iarg = 2;
  if (strcmp(arg[2], "file") == 0) {
    if (narg < 4) utils::missing_cmd_args(FLERR, "pair_coeff (pfsph) file", error);
    const std::string fname = find_material_file(arg[3]);
    std::ifstream in(fname);
    if (!in)
      error->all(FLERR, "pair_coeff (pfsph): cannot open material file {} (looked in the current "
                 "folder, $LAMMPS_POTENTIALS and the pfsph package's potentials folder)", arg[3]);
    std::string line;
    bool have_units = false;
    int lineno = 0;
    while (std::getline(in, line)) {
      lineno++;
      auto hash = line.find('#');
      if (hash != std::string::npos) line = line.substr(0, hash);
      std::istringstream ls(line);
      std::string key, val;
      if (!(ls >> key)) continue;
      if (!(ls >> val))
        error->all(FLERR, "pair_coeff (pfsph): {} line {}: keyword {} has no value", fname, lineno, key);
      if (!have_units) {
        if (key != "units")
          error->all(FLERR, "pair_coeff (pfsph): {} must start with 'units <style>', found {}", fname, key);
        if (val != update->unit_style)
          error->all(FLERR, "pair_coeff (pfsph): {} is in units {}, the simulation uses units {}",
                     fname, val, update->unit_style);
        have_units = true;
      } else if (key == "model") {
        model = val;
      } else {
        par[key] = utils::numeric(FLERR, val, false, lmp);
      }
    }
    if (!have_units) error->all(FLERR, "pair_coeff (pfsph): {} has no 'units' line", fname);
    iarg = 4;
  } else {
    model = arg[2];
    if (!pfsph::Material::is_model(model))
      error->all(FLERR, "pair_coeff (pfsph): expected a material model (linear or neohookean) or "
                 "'file FILE' after the types, got {}", model);
    iarg = 3;
  }
  if ((narg - iarg) % 2)
    error->all(FLERR, "pair_coeff (pfsph): keyword {} has no value", arg[narg - 1]);
  for (; iarg < narg; iarg += 2) {
    const std::string key = arg[iarg];
    if (key == "model") {
      model = arg[iarg + 1];
      continue;
    }
    if (key != "rho" && key != "E" && key != "nu" && key != "mu" && key != "kappa")
      error->all(FLERR, "pair_coeff (pfsph): unknown keyword {} (rho, E, nu, mu, kappa, file)", key);
    par[key] = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
  }
  if (model.empty()) error->all(FLERR, "pair_coeff (pfsph): no material model (linear or neohookean)");
  for (auto &kv : par)
    if (kv.first != "rho" && kv.first != "E" && kv.first != "nu" && kv.first != "mu" && kv.first != "kappa")
      error->all(FLERR, "pair_coeff (pfsph): unknown material keyword {}", kv.first);

  pfsph::Material m;
  try {
    m = pfsph::Material(model, par, dim ? dim : domain->dimension);
  } catch (std::exception &e) {
    error->all(FLERR, "pair_coeff (pfsph): {}", e.what());
  }
  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    if (i < jlo || i > jhi) continue;
    mat[i] = m;
    have_mat[i] = 1;
    setflag[i][i] = 1;
    count++;
  }
  if (count == 0)
    error->all(FLERR, "pair_coeff (pfsph): a material belongs to one type: use I I or * *, got {} {}", arg[0], arg[1]);
}

/* ---------------------------------------------------------------------- */

void PairPfsph::init_style()
{
  if (!atom->tag_enable) error->all(FLERR, "pair_style pfsph needs atom IDs (atom_modify id yes)");
  if (atom->map_style == Atom::MAP_NONE)
    error->all(FLERR, "pair_style pfsph needs an atom map: add 'atom_modify map array' (or hash) "
               "before the box is created");
  if (strstr(update->integrate_style, "respa"))
    error->all(FLERR, "pair_style pfsph does not support run_style {}; use run_style verlet", update->integrate_style);

  // pfsph/omp: as many threads as 'package omp' (which -sf omp issues) gave LAMMPS
  nthreads = omp_style ? std::max(1, comm->nthreads) : 1;
#ifndef PFSPH_HAVE_OPENMP
  if (omp_style && nthreads > 1) {
    if (comm->me == 0)
      error->warning(FLERR, "pair_style pfsph/omp: this build of the plugin has no OpenMP; running on 1 thread");
    nthreads = 1;
  }
#endif
  if (omp_style && comm->me == 0)
    utils::logmesg(lmp, "pair pfsph/omp: {} OpenMP thread(s) per MPI rank\n", nthreads);

  // the state fix: created on first use; after read_restart it picks up the stored state
  state = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
  if (!state) state = dynamic_cast<FixPfsphState *>(modify->add_fix("PFSPH_STATE all PFSPH_STATE"));
  if (!state) error->all(FLERR, "pair_style pfsph: could not create fix PFSPH_STATE");
  if (state->built && state->dim != dim)
    error->all(FLERR, "pair_style pfsph: the bonds were built for dim {}, the pair style now says dim {}",
               state->dim, dim);

  // particle spacing from the reference volumes V = m / rho0
  const int nlocal = atom->nlocal;
  double vmax = 0.0, vmin = 1.0e300;
  for (int i = 0; i < nlocal; i++) {
    const double v = particle_volume(i);
    if (!(v > 0.0))
      error->one(FLERR, "pair_style pfsph: particle {} has reference volume {} (mass / rho0); set the mass",
                 atom->tag[i], v);
    vmax = std::max(vmax, v);
    vmin = std::min(vmin, v);
  }
  double g[2] = {-vmax, vmin}, gall[2];
  MPI_Allreduce(g, gall, 2, MPI_DOUBLE, MPI_MIN, world);
  if (atom->natoms == 0) error->all(FLERR, "pair_style pfsph: there are no particles");
  dx = std::pow(-gall[0], 1.0 / dim);
  hmin = std::pow(gall[1], 1.0 / dim);
  h = h_user > 0.0 ? h_user : hratio * dx;
  if (state->built && std::fabs(h - state->h_built) > 1.0e-12 * state->h_built)
    error->all(FLERR, "pair_style pfsph: h = {} differs from the h = {} the bonds were built with; "
               "hratio and h cannot change after the first run", h, state->h_built);
  cmax = 0.0;
  for (int t = 1; t <= atom->ntypes; t++)
    if (have_mat[t]) cmax = std::max(cmax, mat[t].cp());

  // mirror planes: the bonds of a built body carry image codes of the planes they were built
  // with, so the planes must be the same ones (also after read_restart)
  planes.clear();
  for (auto f : modify->get_fix_by_style("^pfsph/symmetry$")) {
    auto s = dynamic_cast<FixPfsphSymmetry *>(f);
    if (s->axis >= dim)
      error->all(FLERR, "fix {} pfsph/symmetry: a plane normal to {} does not exist in a dim {} model",
                 f->id, "xyz"[s->axis], dim);
    planes.push_back({s->axis, s->coord, s->type});
  }
  std::sort(planes.begin(), planes.end(), [](const Plane &a, const Plane &b) {
    return a.axis != b.axis ? a.axis < b.axis : a.coord < b.coord;
  });
  if (state->built) {
    bool same = planes.size() == state->planes.size();
    for (size_t p = 0; same && p < planes.size(); p++)
      same = planes[p].axis == (int) state->planes[p][0] && planes[p].coord == state->planes[p][1] &&
          planes[p].type == (int) state->planes[p][2];
    if (!same) {
      std::string was, now;
      for (auto &p : state->planes)
        was += fmt::format(" {}={:g}({})", "xyz"[(int) p[0]], p[1], kPlaneTypes[(int) p[2]]);
      for (auto &p : planes) now += fmt::format(" {}={:g}({})", "xyz"[p.axis], p.coord, kPlaneTypes[p.type]);
      error->all(FLERR, "fix pfsph/symmetry: the reference bonds were built with the mirror planes [{} ] "
                 "but the planes now are [{} ]; define the same fix pfsph/symmetry planes before the "
                 "first run and again after read_restart", was, now);
    }
  }
  setup_images();

  comm_forward = std::max(dim * dim + 2 * dim + 2, dim * dim + dim + 1);
  comm_forward = std::max(comm_forward, dim + 1 + dim * dim);
  neighbor->add_request(this, NeighConst::REQ_FULL | NeighConst::REQ_OCCASIONAL);
}

/* ---------------------------------------------------------------------- */

double PairPfsph::init_one(int i, int j)
{
  if (!have_mat[i] || !have_mat[j])
    error->all(FLERR, "pair_coeff (pfsph): no material for atom type {}", have_mat[i] ? j : i);
  // the ghost cutoff covers bonds stretched up to 'stretch' times the kernel support
  return 2.0 * h * stretch;
}

void PairPfsph::init_list(int /*id*/, NeighList *ptr)
{
  list = ptr;
}

double PairPfsph::particle_volume(int i) const
{
  const int t = atom->type[i];
  const double m = atom->rmass_flag ? atom->rmass[i] : atom->mass[t];
  return m / mat[t].rho0();
}

/* ----------------------------------------------------------------------
   mirror-image tables from the planes of fix pfsph/symmetry
------------------------------------------------------------------------- */

void PairPfsph::setup_images()
{
  // at most two planes per axis, ordered by coordinate
  std::vector<int> on_axis[3];
  for (int p = 0; p < (int) planes.size(); p++) on_axis[planes[p].axis].push_back(p);
  for (int k = 0; k < 3; k++) {
    if (on_axis[k].size() > 2)
      error->all(FLERR, "fix pfsph/symmetry: at most two planes per axis, got {} on axis {}",
                 on_axis[k].size(), "xyz"[k]);
    std::sort(on_axis[k].begin(), on_axis[k].end(),
              [&](int a, int b) { return planes[a].coord < planes[b].coord; });
    if (on_axis[k].size() == 2 && planes[on_axis[k][0]].coord == planes[on_axis[k][1]].coord)
      error->all(FLERR, "fix pfsph/symmetry: two planes at the same position on axis {}", "xyz"[k]);
  }
  for (int code = 0; code < kCodes; code++) {
    img_valid[code] = 1;
    img_psign[code] = 1.0;
    int c = code;
    for (int k = 0; k < 3; k++) {
      img_sign[code][k] = 1.0;
      img_geom[code][k] = 1.0;
      img_off[code][k] = 0.0;
    }
    for (int k = 0; k < 3; k++) {
      const int choice = c % 3;
      c /= 3;
      if (choice == 0) continue;
      if (choice > (int) on_axis[k].size()) {
        img_valid[code] = 0;
        continue;
      }
      const Plane &pl = planes[on_axis[k][choice - 1]];
      img_geom[code][k] = -1.0;
      img_off[code][k] = 2.0 * pl.coord;
      // the image's hydrostatic pressure: antisymmetric across a skew plane
      if (pl.type == FixPfsphSymmetry::SKEW) img_psign[code] = -img_psign[code];
      for (int a = 0; a < 3; a++) {
        double s;
        if (pl.type == FixPfsphSymmetry::SYMMETRIC) s = (a == k) ? -1.0 : 1.0;
        else if (pl.type == FixPfsphSymmetry::SKEW) s = (a == k) ? 1.0 : -1.0;
        else s = -1.0;
        img_sign[code][a] *= s;
      }
    }
  }
}

/* ---------------------------------------------------------------------- */

void PairPfsph::grow_scratch()
{
  if (atom->nmax <= nmax_scratch) return;
  nmax_scratch = atom->nmax;
  memory->destroy(pv);
  memory->destroy(pw);
  memory->destroy(wf);
  memory->destroy(gvo);
  memory->destroy(uvec);
  // zero-filled: the slots a dimension or a setting leaves unused are read as zeros
  pv = (double *) memory->smalloc(sizeof(double) * kStrideV * nmax_scratch, "pfsph:pv");
  pw = (double *) memory->smalloc(sizeof(double) * kStrideW * nmax_scratch, "pfsph:pw");
  wf = (double *) memory->smalloc(sizeof(double) * kStrideF * nmax_scratch, "pfsph:wf");
  gvo = (double *) memory->smalloc(sizeof(double) * kStrideF * nmax_scratch, "pfsph:gvo");
  std::fill(pv, pv + kStrideV * nmax_scratch, 0.0);
  std::fill(pw, pw + kStrideW * nmax_scratch, 0.0);
  std::fill(wf, wf + kStrideF * nmax_scratch, 0.0);
  std::fill(gvo, gvo + kStrideF * nmax_scratch, 0.0);
  memory->create(uvec, nmax_scratch, 3, "pfsph:uvec");
}

/* ---------------------------------------------------------------------- */

void PairPfsph::particle_error(const std::string &what, tagint id)
{
  error->one(FLERR, "pair pfsph: particle {}: {}", id, what);
  throw;    // not reached
}

/* ----------------------------------------------------------------------
   build the reference partner lists and the corrected operators (once)
------------------------------------------------------------------------- */

void PairPfsph::build_bonds(FixPfsphState *st)
{
  state = st;
  if (dim == 1) build_bonds_t<1>();
  else if (dim == 2) build_bonds_t<2>();
  else build_bonds_t<3>();
}

template <int D> void PairPfsph::build_bonds_t()
{
  const pfsph::WendlandC2 kernel(D, h);
  const double support = kernel.support();
  const double support_sq = support * support;
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  double **x = atom->x;
  const tagint *tag = atom->tag;

  if (dim == 1) {
    // a 1D model: every particle on one line along x
    double yz[2] = {0, 0}, lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (int i = 0; i < nlocal; i++)
      for (int a = 0; a < 2; a++) {
        lo[a] = std::min(lo[a], x[i][a + 1]);
        hi[a] = std::max(hi[a], x[i][a + 1]);
      }
    double glo[2], ghi[2];
    MPI_Allreduce(lo, glo, 2, MPI_DOUBLE, MPI_MIN, world);
    MPI_Allreduce(hi, ghi, 2, MPI_DOUBLE, MPI_MAX, world);
    for (int a = 0; a < 2; a++) yz[a] = ghi[a] - glo[a];
    if (yz[0] > 1e-12 * h || (domain->dimension == 3 && yz[1] > 1e-12 * h))
      error->all(FLERR, "pair_style pfsph dim 1: all particles must lie on one line along x "
                 "(their y/z spread is {:.3g}/{:.3g})", yz[0], yz[1]);
  }
  // every particle must lie on the body's side of each mirror plane
  for (auto &pl : planes) {
    int below = 0, above = 0;
    for (int i = 0; i < nlocal; i++) {
      if (x[i][pl.axis] < pl.coord - 1e-9 * h) below++;
      if (x[i][pl.axis] > pl.coord + 1e-9 * h) above++;
    }
    int loc[2] = {below, above}, glob[2];
    MPI_Allreduce(loc, glob, 2, MPI_INT, MPI_SUM, world);
    if (glob[0] && glob[1])
      error->all(FLERR, "fix pfsph/symmetry: particles lie on both sides of the plane {} = {}",
                 "xyz"[pl.axis], pl.coord);
  }

  neighbor->build_one(list);
  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  // reference state of the owned particles
  for (int i = 0; i < nlocal; i++) {
    for (int a = 0; a < 3; a++) state->X0[i][a] = x[i][a];
    state->vol[i] = particle_volume(i);
  }

  // candidate bonds (partner local index, image code), within the support in the reference
  auto image_pos = [&](int j, int code) {
    Vec<D> X;
    for (int a = 0; a < D; a++) X[a] = img_geom[code][a] * x[j][a] + img_off[code][a];
    return X;
  };
  auto pos = [&](int i) {
    Vec<D> X;
    for (int a = 0; a < D; a++) X[a] = x[i][a];
    return X;
  };
  auto on_reflected_plane = [&](int j, int code) {
    for (int a = 0; a < D; a++)
      if (img_geom[code][a] < 0.0 && std::fabs(img_geom[code][a] * x[j][a] + img_off[code][a] - x[j][a]) < 1.0e-10 * h)
        return true;
    return false;
  };
  std::vector<int> valid_codes;
  for (int c = 0; c < kCodes; c++) {
    if (!img_valid[c]) continue;
    // codes that reflect an axis beyond the model's dimension are meaningless
    int cc = c, ok = 1;
    for (int k = 0; k < 3; k++, cc /= 3)
      if (cc % 3 && k >= D) ok = 0;
    if (ok) valid_codes.push_back(c);
  }
  struct Cand {
    tagint tag;
    int code;
    int j;
  };
  std::vector<std::vector<Cand>> cand(nlocal);
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const Vec<D> Xi = pos(i);
    std::vector<int> js(firstneigh[i], firstneigh[i] + numneigh[i]);
    js.push_back(i);
    for (int jraw : js) {
      const int j = jraw & NEIGHMASK;
      for (int code : valid_codes) {
        if (j == i && code == 0) continue;
        const Vec<D> Xj = image_pos(j, code);
        const double rsq = (Xj - Xi).squaredNorm();
        if (rsq >= support_sq) continue;
        // a particle on a plane is its own image there: a code that reflects it across a
        // plane it lies on duplicates the code without that reflection
        if (code != 0 && on_reflected_plane(j, code)) continue;
        cand[i].push_back({tag[j], code, j});
      }
    }
    std::sort(cand[i].begin(), cand[i].end(), [](const Cand &a, const Cand &b) {
      return a.tag != b.tag ? a.tag < b.tag : a.code < b.code;
    });
    for (size_t k = 1; k < cand[i].size(); k++)
      if (cand[i][k].tag == cand[i][k - 1].tag && cand[i][k].code == cand[i][k - 1].code)
        error->one(FLERR, "pair pfsph: particle {} sees particle {} twice inside the kernel support; "
                   "the periodic box is smaller than twice the support 2h = {}", tag[i], cand[i][k].tag, support);
  }
  int maxp = 0;
  bigint nbonds = 0, nimages = 0;
  for (int i = 0; i < nlocal; i++) {
    maxp = std::max(maxp, (int) cand[i].size());
    nbonds += cand[i].size();
    for (auto &c : cand[i]) nimages += (c.code != 0);
  }
  int maxall = 0;
  MPI_Allreduce(&maxp, &maxall, 1, MPI_INT, MPI_MAX, world);
  state->allocate_bonds(std::max(maxall, 1), D);

  // per-particle correction data: L (D*D), gamma = grad S / S (D), S, beta (D), gammaL
  const int ncorr = D * D + 2 * D + 2;
  memory->destroy(corr);
  memory->create(corr, std::max(nall, 1), ncorr, "pfsph:corr");
  std::vector<tagint> singular;
  const int mixed = (correction == MIXED);

  for (int i = 0; i < nlocal; i++) {
    const Vec<D> Xi = pos(i);
    const double Vi = state->vol[i];
    // Shepard sum and its gradient (self term included)
    double S = Vi * kernel.eval(0.0).w;
    Vec<D> gradS = Vec<D>::Zero();
    for (auto &c : cand[i]) {
      const Vec<D> r = Xi - image_pos(c.j, c.code);
      const auto k = kernel.eval(r.norm());
      const double Vj = particle_volume(c.j);
      S += Vj * k.w;
      gradS += Vj * k.dw_r * r;
    }
    const Vec<D> gam = mixed ? Vec<D>(gradS / S) : Vec<D>::Zero();
    const double Sdiv = mixed ? S : 1.0;
    Mat<D> M = Mat<D>::Zero();
    for (auto &c : cand[i]) {
      const Vec<D> Xj = image_pos(c.j, c.code);
      const Vec<D> r = Xi - Xj;
      const auto k = kernel.eval(r.norm());
      const Vec<D> gbar = (k.dw_r * r - k.w * gam) / Sdiv;
      M += particle_volume(c.j) * gbar * (Xj - Xi).transpose();
    }
    // M is dimensionless (the identity on a full lattice): guard its smallest singular value
    double smin, smax;
    if (D == 1) {
      smin = smax = std::fabs(M(0, 0));
    } else {
      Eigen::JacobiSVD<Mat<D>> svd(M);
      smax = svd.singularValues()[0];
      smin = svd.singularValues()[D - 1];
    }
    Mat<D> L = Mat<D>::Zero();
    if (!(smin > kMinRcond * smax) || !(smin > kMinSingular) || !std::isfinite(smax)) singular.push_back(tag[i]);
    else L = M.inverse();
    // corrected Laplacian data (formulation.md §4.3)
    Vec<D> beta = Vec<D>::Zero(), q = Vec<D>::Zero();
    for (auto &c : cand[i]) {
      const Vec<D> Xj = image_pos(c.j, c.code);
      const Vec<D> r = Xi - Xj;
      const auto k = kernel.eval(r.norm());
      const double Vj = particle_volume(c.j);
      const Vec<D> G = L * ((k.dw_r * r - k.w * gam) / Sdiv);
      beta += Vj * k.lap * (Xj - Xi);
      q += Vj * 0.5 * r.squaredNorm() * G;
    }
    double gL = 0.0;
    for (auto &c : cand[i]) {
      const Vec<D> Xj = image_pos(c.j, c.code);
      const Vec<D> r = Xi - Xj;
      const auto k = kernel.eval(r.norm());
      gL += particle_volume(c.j) * k.lap * (0.5 * r.squaredNorm() - q.dot(Xj - Xi));
    }
    gL /= D;
    if (!(std::fabs(gL) > 0.0) || !std::isfinite(gL)) {
      if (singular.empty() || singular.back() != tag[i]) singular.push_back(tag[i]);
      gL = 1.0;
    }
    double *row = corr[i];
    int m = 0;
    for (int a = 0; a < D; a++)
      for (int b = 0; b < D; b++) row[m++] = L(a, b);
    for (int a = 0; a < D; a++) row[m++] = gam[a];
    row[m++] = Sdiv;
    for (int a = 0; a < D; a++) row[m++] = beta[a];
    row[m++] = gL;
  }

  // report singular or ill-conditioned corrections with particle IDs
  int nsing = singular.size(), nsing_all = 0;
  MPI_Allreduce(&nsing, &nsing_all, 1, MPI_INT, MPI_SUM, world);
  if (nsing_all) {
    std::vector<tagint> mine(kMaxReported, 0);
    for (int k = 0; k < std::min(nsing, kMaxReported); k++) mine[k] = singular[k];
    std::vector<tagint> all(kMaxReported * comm->nprocs);
    MPI_Allgather(mine.data(), kMaxReported, MPI_LMP_TAGINT, all.data(), kMaxReported, MPI_LMP_TAGINT, world);
    std::string ids;
    int listed = 0;
    for (auto t : all)
      if (t && listed < kMaxReported) {
        ids += fmt::format(" {}", t);
        listed++;
      }
    error->all(FLERR, "pair pfsph: the kernel-correction matrix is singular or ill-conditioned "
               "(rcond < {:g} or sigma_min < {:g}) at {} particle(s), IDs:{}{}. These particles have too few neighbours "
               "inside the kernel support 2h = {:g}: increase hratio, or check for isolated particles",
               kMinRcond, kMinSingular, nsing_all, ids, nsing_all > listed ? " ..." : "", support);
  }

  comm_mode = COMM_CORR;
  comm->forward_comm(this, ncorr);

  // per-bond operators, pre-multiplied by the partner volume
  auto unpack = [&](int j, Mat<D> &L, Vec<D> &gam, double &Sd, Vec<D> &beta, double &gL) {
    const double *row = corr[j];
    int m = 0;
    for (int a = 0; a < D; a++)
      for (int b = 0; b < D; b++) L(a, b) = row[m++];
    for (int a = 0; a < D; a++) gam[a] = row[m++];
    Sd = row[m++];
    for (int a = 0; a < D; a++) beta[a] = row[m++];
    gL = row[m++];
  };
  for (int i = 0; i < nlocal; i++) {
    const Vec<D> Xi = pos(i);
    Mat<D> Li, Lj;
    Vec<D> gi, gj, bi, bj;
    double Si, Sj, gLi, gLj;
    unpack(i, Li, gi, Si, bi, gLi);
    state->npartner[i] = cand[i].size();
    for (size_t k = 0; k < cand[i].size(); k++) {
      const auto &c = cand[i][k];
      unpack(c.j, Lj, gj, Sj, bj, gLj);
      const Vec<D> Xj = image_pos(c.j, c.code);
      const Vec<D> r = Xi - Xj;
      const auto kv = kernel.eval(r.norm());
      const double Vj = particle_volume(c.j);
      // G_ab: b's kernel at a
      const Vec<D> Gab = Li * ((kv.dw_r * r - kv.w * gi) / Si);
      // G_b'a mapped back by T: the image's data is T (.) of its owner's, T^2 = I
      Vec<D> Tr;
      for (int a = 0; a < D; a++) Tr[a] = img_geom[c.code][a] * (-r[a]);    // T (X_b' - X_a)
      const Vec<D> TGba = Lj * ((kv.dw_r * Tr - kv.w * gj) / Sj);
      const double lam_ab = (kv.lap - bi.dot(Gab)) / gLi;
      const double lam_ba = (kv.lap - bj.dot(TGba)) / gLj;
      double b[FixPfsphState::bond_width(3)];
      for (int a = 0; a < D; a++) {
        b[a] = Vj * Gab[a];
        b[D + a] = Vj * TGba[a];
      }
      b[2 * D] = Vj * lam_ab;
      b[2 * D + 1] = Vj * lam_ba;
      b[2 * D + 2] = Vj * 2.0 * std::fabs(kv.dw_r);
      for (int a = 0; a < D; a++) b[2 * D + 3 + a] = -r[a];    // X_b' - X_a
      state->set_bond(i, k, b);
      state->partner[i][k] = c.tag;
      state->pcode[i][k] = c.code;
      state->plocal[i][k] = c.j;
    }
  }
  memory->destroy(corr);
  corr = nullptr;

  state->built = 1;
  state->bond_epoch++;
  state->planes.clear();
  for (auto &pl : planes) state->planes.push_back({(double) pl.axis, pl.coord, (double) pl.type});
  state->h_built = h;
  state->natoms_built = atom->natoms;
  bigint loc[2] = {nbonds, nimages}, glob[2];
  MPI_Allreduce(loc, glob, 2, MPI_LMP_BIGINT, MPI_SUM, world);
  if (comm->me == 0)
    utils::logmesg(lmp, "pfsph: reference bonds built: dim {}, h = {:.6g} (support {:.6g}), {} bonds, "
                   "{:.2f} per particle (max {}), {} to mirror images, {} correction\n",
                   D, h, support, glob[0], (double) glob[0] / atom->natoms, maxall, glob[1],
                   correction == MIXED ? "mixed" : "gradient");
}

/* ----------------------------------------------------------------------
   verlet calls this once per step; the integrator calls evaluate() itself
------------------------------------------------------------------------- */

void PairPfsph::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  evaluate(eflag_global && (update->setupflag || energy_in_compute));
}

/* ---------------------------------------------------------------------- */

void PairPfsph::evaluate(bool energy)
{
  if (!state || !state->built) error->all(FLERR, "pair pfsph: evaluated before the reference bonds were built");
  grow_scratch();
  const bool img = !planes.empty();
  if (dim == 1) img ? evaluate_t<1, true>(energy) : evaluate_t<1, false>(energy);
  else if (dim == 2) img ? evaluate_t<2, true>(energy) : evaluate_t<2, false>(energy);
  else img ? evaluate_t<3, true>(energy) : evaluate_t<3, false>(energy);
}

/* ----------------------------------------------------------------------
   Gershgorin bound of the adjoint Laplacian pair L* L: max_a (sum_b |Lambda_ab| V_b + |s_a|)
   times max_a (sum_b |Lambda_ba| V_b + |s_a|), the largest rate of D4 per unit c4
------------------------------------------------------------------------- */

double PairPfsph::laplacian_bound()
{
  const int D = dim;
  double r[2] = {0.0, 0.0};
  for (int i = 0; i < atom->nlocal; i++) {
    double row = 0.0, col = 0.0, s = 0.0;
    const double *ba = state->bondA[i], *bb = state->bondB[i];
    for (int k = 0; k < state->npartner[i]; k++, ba += state->na, bb += state->nb) {
      row += std::fabs(ba[D]);
      col += std::fabs(bb[D]);
      s += ba[D];
    }
    r[0] = std::max(r[0], row + std::fabs(s));
    r[1] = std::max(r[1], col + std::fabs(s));
  }
  double all[2];
  MPI_Allreduce(r, all, 2, MPI_DOUBLE, MPI_MAX, world);
  return all[0] * all[1];
}

/* ----------------------------------------------------------------------
   per-particle sums over the bonds that depend on the reference configuration only:
   sum_b V_b G_ab (D), sum_b V_b Lambda_ab, sum_b V_b |Lambda_ab|, sum_b V_b 2 |W'| / r;
   recomputed when the state fix has remapped the partners (local order changes only then)
------------------------------------------------------------------------- */

template <int D> void PairPfsph::update_bond_sums()
{
  const int nlocal = atom->nlocal;
  if (sums_epoch == state->bond_epoch && sums_nlocal == nlocal) return;
  sums_epoch = state->bond_epoch;
  sums_nlocal = nlocal;
  bsum.assign((size_t) kSumStride * std::max(nlocal, 1), 0.0);
  const int na = state->na;
  const int nth = nthreads;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    const double *ba = state->bondA[i], *bc = state->bondC[i];
    double *out = &bsum[(size_t) kSumStride * i];
    for (int k = 0; k < state->npartner[i]; k++, ba += na, bc += state->nc) {
      for (int a = 0; a < D; a++) out[a] += ba[a];
      out[3] += ba[D];
      out[4] += std::fabs(ba[D]);
      out[5] += bc[0];
    }
  }
}

/* ----------------------------------------------------------------------
   the right-hand side (formulation.md §0, M1, §4.2, §C2)
   IMG: the model has mirror planes (bonds to images carry sign and reflection data)
   The partners' per-particle data live in flat arrays, in the order each pass reads them:
   pv (v, pressure) for the first pass, pw (P, w = rho0 L v, D2 switch) for the main loop.
------------------------------------------------------------------------- */

template <int D, bool IMG> void PairPfsph::evaluate_t(bool energy)
{
  const int nlocal = atom->nlocal;
  double **v = atom->v;
  double **f = atom->f;
  const int *type = atom->type;
  const tagint *tag = atom->tag;
  const int *npartner = state->npartner;
  int **plocal = state->plocal;
  int **pcode = state->pcode;
  double **bondA = state->bondA, **bondB = state->bondB, **bondC = state->bondC;
  double **F = state->F;
  double **dF = state->dF;
  const int na = state->na, nb = state->nb, nc = state->nc;
  static const double ones[3] = {1.0, 1.0, 1.0};

  // displacement baseline: F from the current positions
  if (formulation == DISP) defgrad_positions_t<D>();
  update_bond_sums<D>();

  // stress of the owned particles; J <= 0 or a non-finite value stops the run
  const int nth = nthreads;
  if (energy) eng_scratch.assign(std::max(nlocal, 1), 0.0);
  double *eng_i = eng_scratch.data();
  int nbad = 0;
  double pmax = 0.0;
  #pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1) reduction(+ : nbad) reduction(max : pmax)
  for (int i = 0; i < nlocal; i++) {
    double *pvi = pv + kStrideV * i;
    for (int a = 0; a < 3; a++) pvi[a] = v[i][a];
    const Mat<D> Fi = load_F<D>(F[i]);
    const pfsph::Material &m = mat[type[i]];
    const double J = Fi.determinant();
    if (!(J > 0.0) || !std::isfinite(J)) {
      nbad++;
      pvi[3] = 0.0;
      continue;
    }
    Eigen::Map<RowMat<D>> Pi(pw + kStrideW * i);
    Pi = m.pk1<D>(Fi);
    pvi[3] = m.pressure<D>(Fi);
    pmax = std::max(pmax, std::fabs(pvi[3]));
    if (energy) eng_i[i] = state->vol[i] * m.energy<D>(Fi);
  }
  // the first inverted particle in local order (for the message), and the energy summed in
  // local order whatever the thread count
  tagint bad_id = 0;
  double bad_J = 0.0;
  if (nbad)
    for (int i = 0; i < nlocal; i++) {
      const double J = load_F<D>(F[i]).determinant();
      if (!(J > 0.0) || !std::isfinite(J)) {
        bad_id = tag[i];
        bad_J = J;
        break;
      }
    }
  double eng = 0.0;
  if (energy)
    for (int i = 0; i < nlocal; i++) eng += eng_i[i];
  // one reduction: the inverted-particle count and the largest |pressure| (the sensor's scale)
  double red[2] = {(double) nbad, kappa2 > 0.0 ? pmax : 0.0}, redall[2];
  MPI_Allreduce(red, redall, 2, MPI_DOUBLE, MPI_MAX, world);
  // the sensor's pressure scale: the largest |pressure| seen so far in the run (kept by the
  // state fix, restarts included), so that a field passing through zero everywhere at once
  // (a standing wave at its node) does not look like a jump
  state->pressure_peak = std::max(state->pressure_peak, redall[1]);
  const double pressure_scale = state->pressure_peak;
  if (redall[0] > 0.0) {
    int nbad_all = 0;
    MPI_Allreduce(&nbad, &nbad_all, 1, MPI_INT, MPI_SUM, world);
    int mine = nbad ? comm->me : comm->nprocs, first = 0;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, world);
    double rec[2] = {(double) bad_id, bad_J};
    MPI_Bcast(rec, 2, MPI_DOUBLE, first, world);
    error->all(FLERR, "pair pfsph: particle {} has J = det F = {:.6g} at step {} (time {:.6g}); {} "
               "particle(s) are inverted or non-finite. The body is too distorted for this "
               "resolution or the time step is unstable (lower cfl, raise kappa4)",
               (tagint) rec[0], rec[1], update->ntimestep, update->atime + (update->ntimestep - update->atimestep) * update->dt,
               nbad_all);
  }
  if (energy) eng_vdwl = eng;

  const bool jst4 = kappa4 > 0.0;
  const bool jst2 = kappa2 > 0.0;
  const bool want_dF = (formulation == PF);
  comm_mode = COMM_PV;
  comm->forward_comm(this, D * D + D + (jst2 ? 1 : 0));

  // JST, first pass (formulation.md §C2):
  //  w_a = rho0_a (L v)_a with L v = sum_b V_b Lambda_ab (v_b' - v_a)                  (for D4)
  //  the JST pressure sensor theta_a = |L pi|_a / sum_b V_b |Lambda_ab| (|pi_b'| + |pi_a| + pi_max)
  //  (pi_max = max |pi| over the body, as gauge pressure passes through zero): zero for affine
  //  pressure fields (L is exact for them), O(dx^2) where pi is smooth, O(1) at a jump;
  //  and the corrected velocity gradient (= dF/dt), whose linear part D2 leaves alone
  const bool first_pass = jst4 || jst2;
  if (first_pass) {
    PFSPH_PARALLEL_FOR
    for (int i = 0; i < nlocal; i++) {
      const double *pvi = pv + kStrideV * i;
      // plain scalar accumulators (unrolled over D): they stay in registers
      double vi[D], lv[D] = {}, gva[D * D] = {};
      for (int a = 0; a < D; a++) vi[a] = pvi[a];
      double num = 0.0, den = 0.0;
      const double *b = bondA[i];
      const int *pj = plocal[i], *pc = pcode[i];
      const int np = npartner[i];
      for (int k = 0; k < np; k++, b += na) {
        __builtin_prefetch(b + kPrefetch);
        __builtin_prefetch(pj + k + kPrefetch / 2);
        const int j = pj[k];
        const double *s = IMG ? img_sign[pc[k]] : ones;
        const double *pvj = pv + kStrideV * j;
        const double lab = b[D];
        double dv[D];
        for (int a = 0; a < D; a++) dv[a] = (IMG ? s[a] * pvj[a] : pvj[a]) - vi[a];
        if (jst4)
          for (int a = 0; a < D; a++) lv[a] += lab * dv[a];
        if (jst2) {
          for (int a = 0; a < D; a++)
            for (int c = 0; c < D; c++) gva[D * a + c] += dv[a] * b[c];
          const double pi_j = IMG ? img_psign[pc[k]] * pvj[3] : pvj[3];
          num += lab * pi_j;
          den += std::fabs(lab) * std::fabs(pi_j);
        }
      }
      const Mat<D> gv = Eigen::Map<const RowMat<D>>(gva);
      const double r0 = mat[type[i]].rho0();
      double *pwi = pw + kStrideW * i;
      for (int a = 0; a < D; a++) pwi[kSlotW + a] = r0 * lv[a];
      if (jst2) {
        const double *sums = &bsum[(size_t) kSumStride * i];
        const double pi_i = pvi[3];
        // sum_b Lambda_ab (pi_b' - pi_a) and sum_b |Lambda_ab| (|pi_b'| + |pi_a| + pi_max)
        num -= pi_i * sums[3];
        den += (std::fabs(pi_i) + pressure_scale) * sums[4];
        // pressure differences below 1e-12 of the bulk modulus are round-off, not a shock
        const double floor = kSensorFloor * mat[type[i]].kappa() * sums[4];
        const double theta = std::fabs(num) / (den + floor);
        // the switch (theta / sensor)^2, capped at 1: a jump switches D2 fully on, smooth fields
        // (theta = O(dx^2)) leave it at O(dx^4)
        const double q = theta / sensor;
        // never let D2 alone leave the real-axis stability interval of the explicit scheme:
        // dt * kappa2 c hmin eps 2 sum_b V_b w_ab (its Gershgorin bound) stays <= kD2MaxStep
        const double zmax = update->dt * kappa2 * cmax * hmin * 2.0 * sums[5];
        const double cap = zmax > kD2MaxStep ? kD2MaxStep / zmax : 1.0;
        // below kSwitchMin the term would be negligible: skip its cost entirely
        const double sw = std::min(cap, q * q);
        pwi[kSlotSwitch] = sw >= kSwitchMin ? sw : 0.0;
        // the rigid-rotation part of the motion: W F with W = skew(grad v F^-1), the spin of
        // the spatial velocity gradient, mapped back to the reference configuration
        const Mat<D> Fi = load_F<D>(F[i]);
        const Mat<D> l = gv * Fi.inverse();
        Eigen::Map<RowMat<D>>(wf + kStrideF * i) = 0.5 * (l - l.transpose()) * Fi;
        Eigen::Map<RowMat<D>>(gvo + kStrideF * i) = gv;
      }
    }
    comm_mode = COMM_W;
    comm->forward_comm(this, D + (jst2 ? 1 + D * D : 0));
  }
  const double c4 = kappa4 * cmax * hmin * hmin * hmin;
  const double c2 = kappa2 * cmax * hmin;

  // fluxes, F rate, the adjoint D4 (the second JST pass) and the switched D2; block B of the
  // bonds streams, A (G_ab) only for the F rate without D2, C only for bonds D2 acts on
  const bool sum_dF = want_dF && !jst2;    // with D2 on, the first pass has dF/dt already
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    const double *pvi = pv + kStrideV * i, *pwi = pw + kStrideW * i;
    const double *sums = &bsum[(size_t) kSumStride * i];
    // plain scalar accumulators (unrolled over D): they stay in registers
    double vi[D], R[D] = {}, d4[D] = {}, d2[D] = {}, dFa[D * D] = {};
    double wdx[D] = {};    // sum_b wgt_ab (X_b' - X_a): W F_a enters once, after the loop
    for (int a = 0; a < D; a++) vi[a] = pvi[a];
    const double theta_i = jst2 ? pwi[kSlotSwitch] : 0.0;
    const double rho_i = mat[type[i]].rho0();
    const double *ba = bondA[i], *bb = bondB[i], *bc = bondC[i];
    const int *pj = plocal[i], *pc = pcode[i];
    const int np = npartner[i];
    for (int k = 0; k < np; k++, ba += na, bb += nb, bc += nc) {
      __builtin_prefetch(bb + kPrefetch);
      __builtin_prefetch(pj + k + kPrefetch / 2);
      const int j = pj[k];
      const double *s = IMG ? img_sign[pc[k]] : ones;
      const double *pwj = pw + kStrideW * j;
      // image stress P' = S P_b T: the stored T G_b'a takes T, the sign vector takes S
      for (int a = 0; a < D; a++) {
        double pg = 0.0;
        for (int c = 0; c < D; c++) pg += pwj[D * a + c] * bb[c];
        R[a] -= IMG ? s[a] * pg : pg;
      }
      if (sum_dF) {
        const double *pvj = pv + kStrideV * j;
        for (int a = 0; a < D; a++) {
          const double dv = (IMG ? s[a] * pvj[a] : pvj[a]) - vi[a];
          for (int c = 0; c < D; c++) dFa[D * a + c] += dv * ba[c];
        }
      }
      if (jst4) {
        const double lba = bb[D];
        for (int a = 0; a < D; a++) d4[a] += lba * (IMG ? s[a] * pwj[kSlotW + a] : pwj[kSlotW + a]);
      }
      if (jst2) {
        // positive-weight Laplacian of the velocity's deviation from the local rigid rotation
        // W F X (so a spinning body is not damped; affine motion has a uniform pressure and no
        // sensor), switched by the larger sensor of the pair; antisymmetric in a, b, so it
        // conserves linear momentum
        const double eps = std::max(theta_i, pwj[kSlotSwitch]);
        if (eps > 0.0) {
          const double *t = IMG ? img_geom[pc[k]] : ones;
          const double *pvj = pv + kStrideV * j;
          const double *wfj = wf + kStrideF * j;
          const double *dX = bc + 1;
          const double wgt = eps * bc[0] * 0.5 * (rho_i + mat[type[j]].rho0());
          for (int a = 0; a < D; a++) {
            double gj = 0.0;
            for (int c = 0; c < D; c++) gj += wfj[D * a + c] * (IMG ? t[c] * dX[c] : dX[c]);
            d2[a] += wgt * ((IMG ? s[a] * (pvj[a] - 0.5 * gj) : pvj[a] - 0.5 * gj) - vi[a]);
            wdx[a] += wgt * dX[a];
          }
        }
      }
    }
    Vec<D> Rv, sigma, wi;
    for (int a = 0; a < D; a++) {
      Rv[a] = R[a];
      sigma[a] = sums[a];
      wi[a] = jst4 ? pwi[kSlotW + a] : 0.0;
    }
    const double ssum = sums[3];
    Rv.noalias() += Eigen::Map<const RowMat<D>>(pwi) * sigma;
    if (jst4) Rv -= c4 * (Eigen::Map<const Vec<D>>(d4) - ssum * wi);
    if (jst2) Rv += c2 * (Eigen::Map<const Vec<D>>(d2) - 0.5 * Eigen::Map<const RowMat<D>>(wf + kStrideF * i) *
                                                         Eigen::Map<const Vec<D>>(wdx));
    const double Vi = state->vol[i];
    for (int a = 0; a < D; a++) f[i][a] = Vi * (Rv[a] + rho_i * body[a]);
    for (int a = D; a < 3; a++) f[i][a] = 0.0;
    if (want_dF) {
      for (int a = 0; a < 9; a++) dF[i][a] = 0.0;
      if (jst2) store_F<D>(dF[i], Mat<D>(Eigen::Map<const RowMat<D>>(gvo + kStrideF * i)));
      else store_F<D>(dF[i], Mat<D>(Eigen::Map<const RowMat<D>>(dFa)));
    }
  }
}

/* ----------------------------------------------------------------------
   F_a = I + sum_b V_b (u_b' - u_a) (x) G_ab from the current positions, u = x - X0
   (the displacement baseline's F, formulation.md §8; exact for affine motion)
------------------------------------------------------------------------- */

void PairPfsph::defgrad_from_positions()
{
  if (!state || !state->built) error->all(FLERR, "pair pfsph: the reference bonds are not built yet (run 0 first)");
  grow_scratch();
  if (dim == 1) defgrad_positions_t<1>();
  else if (dim == 2) defgrad_positions_t<2>();
  else defgrad_positions_t<3>();
}

template <int D> void PairPfsph::defgrad_positions_t()
{
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **X0 = state->X0;
  double **F = state->F;
  const int na = state->na;
  for (int i = 0; i < nlocal; i++)
    for (int a = 0; a < 3; a++) uvec[i][a] = x[i][a] - X0[i][a];
  comm_mode = COMM_U;
  comm->forward_comm(this, D);
  const int nth = nthreads;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    Vec<D> ui;
    for (int a = 0; a < D; a++) ui[a] = uvec[i][a];
    Mat<D> Fi = Mat<D>::Identity();
    const double *b = state->bondA[i];
    for (int k = 0; k < state->npartner[i]; k++, b += na) {
      const int j = state->plocal[i][k];
      const double *s = img_sign[state->pcode[i][k]];
      Vec<D> du, g;
      for (int a = 0; a < D; a++) {
        du[a] = s[a] * uvec[j][a] - ui[a];
        g[a] = b[a];
      }
      Fi.noalias() += du * g.transpose();
    }
    store_F<D>(F[i], Fi);
  }
}

/* ----------------------------------------------------------------------
   detectors (formulation.md §10) for the owned particles, from the current state:
   out[i][0] = the Shepard average of the pressure, sum_b V_b pi_b' W_ab / sum_b V_b W_ab with
               the particle itself (formulation.md §10),
   out[i][1] = hourglass error: mean over bonds of |F_a X_ab - x_ab| / |X_ab| (Ganzenmueller),
   out[i][2] = the particle's own pressure
------------------------------------------------------------------------- */

void PairPfsph::detectors(double **out)
{
  if (!state || !state->built) error->all(FLERR, "pair pfsph: the reference bonds are not built yet");
  grow_scratch();
  if (dim == 1) detectors_t<1>(out);
  else if (dim == 2) detectors_t<2>(out);
  else detectors_t<3>(out);
}

template <int D> void PairPfsph::detectors_t(double **out)
{
  const pfsph::WendlandC2 kernel(D, h);
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **X0 = state->X0;
  const int nth = nthreads;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    for (int a = 0; a < 3; a++) uvec[i][a] = x[i][a] - X0[i][a];
    pv[kStrideV * i + 3] = mat[atom->type[i]].pressure<D>(load_F<D>(state->F[i]));
  }
  comm_mode = COMM_UP;
  comm->forward_comm(this, D + 1);
  // V_b W_ab from the stored V_b 2 |W'| / r: for the Wendland C2 kernel W / (2 |W'| / r) =
  // (1 - q/2) (2q + 1) h^2 / 10, so no kernel evaluation is needed per bond
  const double h2_10 = 0.1 * h * h;
  const double w00 = kernel.eval(0.0).w;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    const Mat<D> Fi = load_F<D>(state->F[i]);
    double ui[D];
    for (int a = 0; a < D; a++) ui[a] = uvec[i][a];
    const double w0 = state->vol[i] * w00;
    const double pi_i = pv[kStrideV * i + 3];
    double wsum = w0, psm = w0 * pi_i, hg = 0.0;
    const double *bx = state->bondC[i];
    const int *pj = state->plocal[i], *pc = state->pcode[i];
    const int np = state->npartner[i];
    for (int k = 0; k < np; k++, bx += state->nc) {
      const int j = pj[k];
      const int code = pc[k];
      const double *s = img_sign[code];
      Vec<D> dX, dx;
      for (int a = 0; a < D; a++) {
        dX[a] = bx[1 + a];
        dx[a] = dX[a] + s[a] * uvec[j][a] - ui[a];
      }
      const double r = dX.norm();
      const double q = r / h;
      const double w = bx[0] * (1.0 - 0.5 * q) * (2.0 * q + 1.0) * h2_10;
      wsum += w;
      psm += w * img_psign[code] * pv[kStrideV * j + 3];
      hg += (Fi * dX - dx).norm() / r;
    }
    out[i][0] = wsum > 0.0 ? psm / wsum : pi_i;
    out[i][1] = np > 0 ? hg / np : 0.0;
    out[i][2] = pi_i;
  }
}

/* ---------------------------------------------------------------------- */

int PairPfsph::pack_forward_comm(int n, int *list_, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  int m = 0;
  const int D = dim;
  for (int ii = 0; ii < n; ii++) {
    const int j = list_[ii];
    if (comm_mode == COMM_CORR) {
      const int nc = D * D + 2 * D + 2;
      for (int a = 0; a < nc; a++) buf[m++] = corr[j][a];
    } else if (comm_mode == COMM_PV) {
      const double *p = pw + kStrideW * j, *q = pv + kStrideV * j;
      for (int a = 0; a < D * D; a++) buf[m++] = p[a];
      for (int a = 0; a < D; a++) buf[m++] = q[a];
      if (kappa2 > 0.0) buf[m++] = q[3];
    } else if (comm_mode == COMM_W) {
      const double *p = pw + kStrideW * j, *q = wf + kStrideF * j;
      for (int a = 0; a < D; a++) buf[m++] = p[kSlotW + a];
      if (kappa2 > 0.0) {
        buf[m++] = p[kSlotSwitch];
        for (int a = 0; a < D * D; a++) buf[m++] = q[a];
      }
    } else if (comm_mode == COMM_U) {
      for (int a = 0; a < D; a++) buf[m++] = uvec[j][a];
    } else if (comm_mode == COMM_V) {
      for (int a = 0; a < D; a++) buf[m++] = atom->v[j][a];
    } else if (comm_mode == COMM_UP) {
      for (int a = 0; a < D; a++) buf[m++] = uvec[j][a];
      buf[m++] = pv[kStrideV * j + 3];
    }
  }
  return m;
}

void PairPfsph::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  const int D = dim;
  const int last = first + n;
  for (int i = first; i < last; i++) {
    if (comm_mode == COMM_CORR) {
      const int nc = D * D + 2 * D + 2;
      for (int a = 0; a < nc; a++) corr[i][a] = buf[m++];
    } else if (comm_mode == COMM_PV) {
      double *p = pw + kStrideW * i, *q = pv + kStrideV * i;
      for (int a = 0; a < D * D; a++) p[a] = buf[m++];
      for (int a = 0; a < D; a++) q[a] = buf[m++];
      if (kappa2 > 0.0) q[3] = buf[m++];
    } else if (comm_mode == COMM_W) {
      double *p = pw + kStrideW * i, *q = wf + kStrideF * i;
      for (int a = 0; a < D; a++) p[kSlotW + a] = buf[m++];
      if (kappa2 > 0.0) {
        p[kSlotSwitch] = buf[m++];
        for (int a = 0; a < D * D; a++) q[a] = buf[m++];
      }
    } else if (comm_mode == COMM_U) {
      for (int a = 0; a < D; a++) uvec[i][a] = buf[m++];
    } else if (comm_mode == COMM_V) {
      for (int a = 0; a < D; a++) atom->v[i][a] = buf[m++];
    } else if (comm_mode == COMM_UP) {
      for (int a = 0; a < D; a++) uvec[i][a] = buf[m++];
      pv[kStrideV * i + 3] = buf[m++];
    }
  }
}

/* ----------------------------------------------------------------------
   dF/dt of the owned particles from the current velocities (leapfrog drift of F)
------------------------------------------------------------------------- */

void PairPfsph::defgrad_rate()
{
  grow_scratch();
  comm_mode = COMM_V;
  comm->forward_comm(this, dim);
  if (dim == 1) defgrad_rate_t<1>();
  else if (dim == 2) defgrad_rate_t<2>();
  else defgrad_rate_t<3>();
}

template <int D> void PairPfsph::defgrad_rate_t()
{
  const int nlocal = atom->nlocal;
  double **v = atom->v;
  const int na = state->na;
  const int nth = nthreads;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    Vec<D> vi;
    for (int a = 0; a < D; a++) vi[a] = v[i][a];
    Mat<D> dFi = Mat<D>::Zero();
    const double *b = state->bondA[i];
    for (int k = 0; k < state->npartner[i]; k++, b += na) {
      const int j = state->plocal[i][k];
      const double *s = img_sign[state->pcode[i][k]];
      Vec<D> dv, g;
      for (int a = 0; a < D; a++) {
        dv[a] = s[a] * v[j][a] - vi[a];
        g[a] = b[a];
      }
      dFi.noalias() += dv * g.transpose();
    }
    for (int a = 0; a < 9; a++) state->dF[i][a] = 0.0;
    store_F<D>(state->dF[i], dFi);
  }
}

/* ---------------------------------------------------------------------- */

double PairPfsph::memory_usage()
{
  return (double) nmax_scratch * (kStrideV + kStrideW + 2 * kStrideF + 3) * sizeof(double) +
         (double) bsum.size() * sizeof(double);
}

void *PairPfsph::extract(const char *str, int &dimout)
{
  dimout = 0;
  if (strcmp(str, "h") == 0) return (void *) &h;
  if (strcmp(str, "cmax") == 0) return (void *) &cmax;
  return nullptr;
}
