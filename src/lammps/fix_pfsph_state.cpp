/* pfsph -- fix PFSPH_STATE, see fix_pfsph_state.h */
#include "fix_pfsph_state.h"

#include "correction.h"
#include "kernel.h"
#include "layout.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

using namespace LAMMPS_NS;
using namespace FixConst;
namespace layout = pfsph::layout;
using pfsph::Vec;

/* ---------------------------------------------------------------------- */

FixPfsphState::FixPfsphState(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (narg != 3) error->all(FLERR, "fix PFSPH_STATE is internal (created by pair_style pfsph) and takes no arguments");
  if (igroup != 0) error->all(FLERR, "fix PFSPH_STATE must be defined for group all");
  if (std::string(id) != std::string(style))
    error->all(FLERR, "fix PFSPH_STATE is internal: pair_style pfsph creates it with the ID {}, not {}", style, id);
  restart_global = 1;
  restart_peratom = 1;
  wd_header = 1;    // write_data: an error (write_data_header)
  maxexchange_dynamic = 1;
  comm_forward = 0;
  // F is visible to dumps and Python as f_PFSPH_STATE[1..9] (row-major)
  peratom_flag = 1;
  size_peratom_cols = 9;
  peratom_freq = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  // the ghosts' X0, from which derived bond vectors are recomputed (derive_bond_geometry)
  comm_border = 3;
  atom->add_callback(Atom::BORDER);
  for (int i = 0; i < atom->nlocal; i++) init_atom(i);
  update_maxexchange();
}

FixPfsphState::~FixPfsphState()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  atom->delete_callback(id, Atom::BORDER);
  memory->destroy(X0);
  memory->destroy(vol);
  memory->destroy(F);
  memory->destroy(vn);
  memory->destroy(Fn);
  memory->destroy(dF);
  memory->destroy(npartner_);
  memory->destroy(off_);
  memory->destroy(corr);
}

int FixPfsphState::setmask()
{
  return POST_NEIGHBOR | PRE_EXCHANGE;
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::init()
{
  if (!force->pair_match("^pfsph", 0))
    error->all(FLERR, "fix PFSPH_STATE: pair_style pfsph is not defined (it owns this fix)");
  check_count();
  // the correction data of the ghosts, once, at the first run (the bonds' own search finds the
  // neighbours of the reference configuration: find_partners)
  // and, where the store may go without stream B, the ghosts' rows in chunks (communicate_rows)
  comm_forward = built_ ? 3 : std::max(3, layout::correction_size(settings_.dim));
  if (settings_.lean || reverse_b_ || reverse_pending_) comm_forward = std::max(comm_forward, kRowChunk);
  // a ghost cutoff raised for stretched bonds (reach_bonds) holds for every later run, after a
  // comm_modify and after read_restart too (the set-up's comm->setup takes it)
  if (reach_cutoff_ > comm->cutghostuser) comm->cutghostuser = reach_cutoff_;
}

/* ----------------------------------------------------------------------
   before the exchange and the borders of a reneighbouring: the ghost cutoff that reach_bonds
   asked for (Verlet sets the communication up again only when the box changes)
------------------------------------------------------------------------- */

void FixPfsphState::pre_exchange()
{
  if (!(reach_cutoff_ > comm->cutghostuser)) return;
  comm->cutghostuser = reach_cutoff_;
  comm->setup();
}

/* ----------------------------------------------------------------------
   the bond partners are reachable while they are owned or ghosts, and a partner within the ghost
   cutoff of a particle is a ghost: when the longest bond of the body passes kReach of the cutoff,
   the cutoff is raised (at the next reneighbouring) to put it at kReach^2, so that a stretched body
   runs on any number of ranks as on one.  Only with several ranks or a periodic box (otherwise
   every partner is owned); one global reduction per reneighbouring.
------------------------------------------------------------------------- */

void FixPfsphState::reach_bonds()
{
  constexpr double kReach = 0.8;
  const int dim = domain->dimension;    // (a 2D box is periodic in z, without ghosts there)
  const bool periodic = domain->xperiodic || (dim > 1 && domain->yperiodic) || (dim > 2 && domain->zperiodic);
  if (comm->nprocs == 1 && !periodic) return;
  const double *x = atom->nmax > 0 ? atom->x[0] : nullptr;    // (LAMMPS's x is one block)
  double longest = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double *xi = x + 3 * (size_t) i;
    const int *pj = plocal[i];
    double mine = 0.0;
    for (int k = 0; k < npartner_[i]; k++) {
      const double *xj = x + 3 * (size_t) std::max(pj[k], 0);    // (a missing partner: none here)
      const double d0 = xj[0] - xi[0], d1 = xj[1] - xi[1], d2 = xj[2] - xi[2];
      mine = std::max(mine, d0 * d0 + d1 * d1 + d2 * d2);
    }
    longest = std::max(longest, mine);
  }
  double all = 0.0;
  MPI_Allreduce(&longest, &all, 1, MPI_DOUBLE, MPI_MAX, world);
  all = std::sqrt(all);
  const double cut = std::max(comm->get_comm_cutoff(), reach_cutoff_);
  if (all <= kReach * cut) return;
  reach_cutoff_ = all / (kReach * kReach);
  if (comm->me == 0)
    utils::logmesg(
        lmp,
        "pfsph: the longest bond ({:.6g}) passed {:.0f} % of the ghost cutoff ({:.6g}) at step {}; the ghost "
        "cutoff is raised to {:.6g} from the next reneighbouring (as comm_modify cutoff)\n",
        all, 100.0 * kReach, cut, update->ntimestep, reach_cutoff_);
}

/* ----------------------------------------------------------------------
   first run: build the reference partner lists and operators
------------------------------------------------------------------------- */

void FixPfsphState::setup_post_neighbor()
{
  if (!built_) build_bonds();
  post_neighbor();
}

void FixPfsphState::post_neighbor()
{
  if (reverse_b_) order_by_id();
  compact_bonds();
  map_partners();
  if (derive_pending_) derive_bond_geometry();
  if (reverse_pending_) derive_reverse_records();
  if (reverse_b_ && !ghost_rows_current()) communicate_rows(RowComm::RECORDS);
  if (reverse_b_ && !settings_.lean) store_stream_b();
  if (reverse_b_) {
    lean_ran_ = true;
    // (just made lean: the rows move into ID order at the next compaction)
    if (id_order_.size() != (size_t) atom->nlocal) order_by_id();
  } else {
    pfsph::release(id_order_);
  }
}

// without a stream B the rows are kept, and the flux loop goes, in the order of the IDs
// (BondStreams::order): each partner's row is then read front to back
void FixPfsphState::order_by_id()
{
  const tagint *tag = atom->tag;
  id_order_.resize(atom->nlocal);
  for (int i = 0; i < atom->nlocal; i++) id_order_[i] = i;
  std::sort(id_order_.begin(), id_order_.end(), [tag](int a, int b) { return tag[a] < tag[b]; });
}

/* ----------------------------------------------------------------------
   reference volumes V = m / rho0 (docs/theory.md (10))
------------------------------------------------------------------------- */

double FixPfsphState::particle_volume(int i) const
{
  const int t = atom->type[i];
  const double m = atom->rmass_flag ? atom->rmass[i] : atom->mass[t];
  return m / rho0_[t];
}

void FixPfsphState::volume_range(double &vmin, double &vmax)
{
  double lo = 1.0e300, hi = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double v = particle_volume(i);
    if (!(v > 0.0))
      error->one(FLERR, "pair_style pfsph: particle {} has reference volume {} (mass / rho0); set the mass",
                 atom->tag[i], v);
    hi = std::max(hi, v);
    lo = std::min(lo, v);
  }
  double g[2] = {-hi, lo}, gall[2];
  MPI_Allreduce(g, gall, 2, MPI_DOUBLE, MPI_MIN, world);
  vmax = -gall[0];
  vmin = gall[1];
}

void FixPfsphState::lowest_x0(double *lo) const
{
  double mine[3] = {1.0e300, 1.0e300, 1.0e300};
  for (int i = 0; i < atom->nlocal; i++)
    for (int a = 0; a < 3; a++) mine[a] = std::min(mine[a], X0[i][a]);
  MPI_Allreduce(mine, lo, 3, MPI_DOUBLE, MPI_MIN, world);
}

/* ----------------------------------------------------------------------
   the settings of the build; the bonds of a built body carry image codes of the planes they
   were built with and operators of its h, so these cannot change (also after read_restart)
------------------------------------------------------------------------- */

void FixPfsphState::configure(const BuildSettings &s)
{
  pfsph::MirrorImages img;
  try {
    img = pfsph::MirrorImages(s.planes);
  } catch (std::exception &e) {
    error->all(FLERR, "fix pfsph/symmetry: {}", e.what());
  }
  BuildSettings sorted = s;
  sorted.planes = img.planes();
  check_configuration(sorted);
  settings_ = sorted;
  images_ = img;
  // (a change of the store between runs: to lean after a check, to full from the partners' rows,
  // both at the next partner mapping)
  if (s.lean && !reverse_b_) reverse_pending_ = true;
}

void FixPfsphState::check_configuration(const BuildSettings &s) const
{
  if (!built_) return;
  if (dim_ != s.dim)
    error->all(FLERR, "pair_style pfsph: the bonds were built for dim {}, the pair style now says dim {}", dim_, s.dim);
  if (std::fabs(s.h - h_built) > 1.0e-12 * h_built) {
    check_masses();    // (a changed mass changes the spacing, and so h: name the mass)
    error->all(FLERR,
               "pair_style pfsph: h = {:.10g} differs from the h = {:.10g} the bonds were built with; "
               "hratio and h cannot change after the first run",
               s.h, h_built);
  }
  bool same = s.planes.size() == planes_built.size();
  for (size_t p = 0; same && p < s.planes.size(); p++)
    same = s.planes[p].axis == planes_built[p].axis && s.planes[p].coord == planes_built[p].coord &&
           s.planes[p].type == planes_built[p].type;
  if (!same) {
    auto describe = [](const std::vector<pfsph::Plane> &planes) {
      std::string out;
      for (auto &p : planes) out += fmt::format(" {}={:g}({})", "xyz"[p.axis], p.coord, pfsph::kPlaneTypeNames[p.type]);
      return out;
    };
    error->all(FLERR,
               "fix pfsph/symmetry: the reference bonds were built with the mirror planes [{} ] "
               "but the planes now are [{} ]; define the same fix pfsph/symmetry planes before the "
               "first run and again after read_restart",
               describe(planes_built), describe(s.planes));
  }
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::map_partners()
{
  if (!built_) return;
  bond_epoch_++;
  mapped_ = {atom->nlocal, atom->nghost, border_epoch_};
  const int nlocal = atom->nlocal;
  const tagint *tag = atom->tag;
  int nmissing = 0;
  tagint bad_i = 0, bad_j = 0;
  for (int i = 0; i < nlocal; i++) {
    for (int k = 0; k < npartner_[i]; k++) {
      int j = atom->map(partner_[i][k]);
      if (j < 0) {
        if (nmissing++ == 0) {
          bad_i = tag[i];
          bad_j = partner_[i][k];
        }
        plocal[i][k] = -1;
        continue;
      }
      // closest_image only where the partner has more than one copy here (periodic images):
      // with one copy it would return j, after loading both positions
      plocal[i][k] = atom->sametag[j] >= 0 ? domain->closest_image(i, j) : j;
    }
  }
  // and, in the same reduction, each particle's first bond within 2h of it in the reference
  // configuration (renumbered atom IDs would rewire the bonds here, also inside 'run N pre no',
  // whose set-up checks no bond: check_body)
  tagint far_ids[2] = {0, 0};
  double far = 0.0;
  long counts[2] = {nmissing, far_bonds(true, far_ids, far)}, totals[2] = {0, 0};
  MPI_Allreduce(counts, totals, 2, MPI_LONG, MPI_SUM, world);
  if (totals[1] && !totals[0]) report_far_bonds(totals[1], counts[1] > 0, far_ids, far);
  const int nall = (int) totals[0];
  if (!nall) reach_bonds();
  if (nall) {
    // report the first missing bond of the lowest rank that has one, on every rank
    int mine = nmissing ? comm->me : comm->nprocs, first = 0;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, world);
    tagint pair[2] = {bad_i, bad_j};
    MPI_Bcast(pair, 2, MPI_LMP_TAGINT, first, world);
    // particles that crossed a fixed ('f') boundary were dropped at this reneighbouring: LAMMPS
    // has not counted them yet (its lost-atoms check comes at the next thermo output)
    bigint here = nlocal, now = 0;
    MPI_Allreduce(&here, &now, 1, MPI_LMP_BIGINT, MPI_SUM, world);
    if (now < atom->natoms) {
      // the fixed face the lost particles crossed: the one towards which the particles that lost
      // partners lie, from the body's centroid (sums over the owned particles: those particles,
      // and all)
      double mine_sums[8] = {}, sums[8] = {};
      for (int i = 0; i < nlocal; i++) {
        bool lost = false;
        for (int k = 0; k < npartner_[i] && !lost; k++) lost = plocal[i][k] < 0;
        for (int a = 0; a < 3; a++) {
          mine_sums[a] += atom->x[i][a];
          if (lost) mine_sums[4 + a] += atom->x[i][a];
        }
        mine_sums[3] += 1.0;
        if (lost) mine_sums[7] += 1.0;
      }
      MPI_Allreduce(mine_sums, sums, 8, MPI_DOUBLE, MPI_SUM, world);
      int face = -1;
      double most = 0.0;
      for (int d = 0; d < domain->dimension; d++) {
        const double offset = sums[4 + d] / sums[7] - sums[d] / sums[3];
        for (int side = 0; side < 2; side++) {
          if (domain->boundary[d][side] != 1) continue;    // 1: fixed ('f')
          const double toward = (side ? offset : -offset) / (domain->boxhi[d] - domain->boxlo[d]);
          if (toward > most) face = 2 * d + side, most = toward;
        }
      }
      const std::string where = face < 0 ? std::string()
                                         : fmt::format(", which crossed the {} {} face of the box ({} = {:.6g})",
                                                       face % 2 ? "upper" : "lower", "xyz"[face / 2], "xyz"[face / 2],
                                                       face % 2 ? domain->boxhi[face / 2] : domain->boxlo[face / 2]);
      error->all(FLERR,
                 "pfsph: {} particle(s) left the simulation box by step {} (LAMMPS drops atoms that "
                 "cross a fixed boundary 'f'), and {} bond partner(s) are gone with them: particle "
                 "{} lost its partner {}{}. Use a shrink-wrapped boundary ('s' or 'm') or a box "
                 "that holds the body's whole motion",
                 atom->natoms - now, update->ntimestep, nall, pair[0], pair[1], where);
    }
    if (atom->natoms < natoms_built)
      error->all(FLERR,
                 "pfsph: {} particle(s) were removed from the body by step {} (delete_atoms, fix evaporate), "
                 "and {} bond partner(s) are gone with them: particle {} lost its partner {}; particles cannot "
                 "be removed from a pfsph body",
                 natoms_built - atom->natoms, update->ntimestep, nall, pair[0], pair[1]);
    error->all(FLERR,
               "pfsph: {} bond partner(s) missing at step {}: particle {} lost its partner {}. "
               "The partner is farther away than the ghost cutoff ({:.6g}), which follows the "
               "longest bond only from one reneighbouring to the next; increase it with "
               "'comm_modify cutoff <length>' or the pair_style keyword 'stretch', reneighbour "
               "more often, or check whether the body has broken apart{}",
               nall, update->ntimestep, pair[0], pair[1], comm->get_comm_cutoff(),
               update->setupflag ? "; at a set-up, after commands between runs: were the atoms renumbered "
                                   "(reset_atoms id, or delete_atoms with its default compress yes, even when it "
                                   "deletes none: a bond names its partner by ID), or particles deleted (and others "
                                   "created in their place)? Neither can be done to a pfsph body"
                                 : "");
  }
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::unwrapped(int i, double *xu) const
{
  domain->unmap(atom->x[i], atom->image[i], xu);
}

void FixPfsphState::displacement(int i, double *u) const
{
  double xu[3];
  domain->unmap(atom->x[i], atom->image[i], xu);
  for (int a = 0; a < 3; a++) u[a] = xu[a] - X0[i][a];
}

// a particle lies on a plane when its reference position is within plane_tolerance() of it
// (find_partners gives it no image there); the shares change only with the particles' order,
// that is at a reneighbouring (bond_epoch_) or with the number of owned particles
const double *FixPfsphState::energy_shares()
{
  if (!images_.any()) return nullptr;
  const int nlocal = atom->nlocal;
  if (share_epoch_ == bond_epoch_ && share_n_ == nlocal) return share_.data();
  const double tol = plane_tolerance();
  share_.resize(std::max(nlocal, 1));
  for (int i = 0; i < nlocal; i++)
    share_[i] = settings_.dim == 1   ? images_.energy_share<1>(X0[i], tol)
                : settings_.dim == 2 ? images_.energy_share<2>(X0[i], tol)
                                     : images_.energy_share<3>(X0[i], tol);
  share_epoch_ = bond_epoch_;
  share_n_ = nlocal;
  return share_.data();
}

// a bond across which the unwrapped reference positions jump by a box length: the body is
// connected across a periodic boundary (it wraps around the box, or straddles a face with image
// flags that do not follow it), so that the unwrapped positions are not a continuous body and
// rigid rotations do not exist.  Collective; the ghosts' X0 come by forward communication.
bool FixPfsphState::bonded_across_periodic_boundary()
{
  int loc = 0, all = 0;
  if (built_ && (domain->xperiodic || domain->yperiodic || domain->zperiodic)) {
    forward_x0();
    const int periodic[3] = {domain->xperiodic, domain->yperiodic, domain->zperiodic};
    double **x = atom->x;
    const int nlocal = atom->nlocal;
    for (int i = 0; i < nlocal && !loc; i++)
      for (int k = 0; k < npartner_[i] && !loc; k++) {
        // (an owned partner too: once the body has moved, the bond whose reference positions are
        // a box length apart can join two particles that are both owned here)
        const int j = plocal[i][k];
        if (j < 0 || pcode_[i][k] != 0) continue;
        for (int a = 0; a < 3; a++)
          if (periodic[a] && std::fabs((X0[j][a] - X0[i][a]) - (x[j][a] - x[i][a])) > 0.5 * domain->prd[a]) loc = 1;
      }
  }
  MPI_Allreduce(&loc, &all, 1, MPI_INT, MPI_MAX, world);
  return all != 0;
}

void FixPfsphState::init_atom(int i)
{
  unwrapped(i, X0[i]);
  for (int a = 0; a < 3; a++) vn[i][a] = 0.0;
  vol[i] = 0.0;
  for (int a = 0; a < 9; a++) {
    F[i][a] = (a % 4 == 0) ? 1.0 : 0.0;
    Fn[i][a] = F[i][a];
    dF[i][a] = 0.0;
  }
  npartner_[i] = 0;
}

/* ----------------------------------------------------------------------
   a particle created after this fix exists starts undeformed at its position
------------------------------------------------------------------------- */

void FixPfsphState::set_arrays(int i)
{
  init_atom(i);
}

/* ----------------------------------------------------------------------
   what exchange and restart records both carry first: X0 vol F
------------------------------------------------------------------------- */

int FixPfsphState::pack_reference(int i, double *buf) const
{
  int m = 0;
  for (int a = 0; a < 3; a++) buf[m++] = X0[i][a];
  buf[m++] = vol[i];
  for (int a = 0; a < 9; a++) buf[m++] = F[i][a];
  return m;
}

int FixPfsphState::unpack_reference(int i, const double *buf)
{
  int m = 0;
  for (int a = 0; a < 3; a++) X0[i][a] = buf[m++];
  vol[i] = buf[m++];
  for (int a = 0; a < 9; a++) F[i][a] = buf[m++];
  return m;
}

/* ----------------------------------------------------------------------
   exchange record: X0 vol F vn Fn, then the bonds
------------------------------------------------------------------------- */

int FixPfsphState::pack_exchange(int i, double *buf)
{
  int m = pack_reference(i, buf);
  for (int a = 0; a < 3; a++) buf[m++] = vn[i][a];
  for (int a = 0; a < 9; a++) buf[m++] = Fn[i][a];
  return m + pack_bonds(i, &buf[m], false);
}

int FixPfsphState::unpack_exchange(int nlocal, double *buf)
{
  int m = unpack_reference(nlocal, buf);
  for (int a = 0; a < 3; a++) vn[nlocal][a] = buf[m++];
  for (int a = 0; a < 9; a++) Fn[nlocal][a] = buf[m++];
  m += unpack_bonds(nlocal, &buf[m], false);
  for (int a = 0; a < 9; a++) dF[nlocal][a] = 0.0;
  return m;
}

/* ----------------------------------------------------------------------
   restart record per particle: [count] X0 vol F, then the bonds
   (vn, Fn and dF are stage scratch: a restart is written between steps)
------------------------------------------------------------------------- */

int FixPfsphState::pack_restart(int i, double *buf)
{
  int m = 1;
  m += pack_reference(i, &buf[m]);
  m += pack_bonds(i, &buf[m], true);
  // other fixes skip this record by its leading count
  buf[0] = m;
  return m;
}

void FixPfsphState::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  const int count = static_cast<int>(extra[nlocal][m]);
  const int start = m;
  m++;
  const double *buf = extra[nlocal];
  m += unpack_reference(nlocal, &buf[m]);
  m += unpack_bonds(nlocal, &buf[m], true);
  if (m - start != count)
    error->one(FLERR, "fix PFSPH_STATE: corrupt restart record of particle {} ({} values, expected {})",
               atom->tag[nlocal], m - start, count);
  for (int a = 0; a < 3; a++) vn[nlocal][a] = atom->v[nlocal][a];
  for (int a = 0; a < 9; a++) {
    Fn[nlocal][a] = F[nlocal][a];
    dF[nlocal][a] = 0.0;
  }
}

int FixPfsphState::size_restart(int i)
{
  return layout::kAtomRestart + npartner_[i] * (layout::kBondHeader + nbv);
}

int FixPfsphState::maxsize_restart()
{
  return layout::kAtomRestart + maxpartner * (layout::kBondHeader + nbv);
}

/* ----------------------------------------------------------------------
   global restart record: what the bonds were built with
------------------------------------------------------------------------- */

// a data file cannot hold the reference state (X0, F, the bonds): read_data would take the
// deformed positions as the reference.  write_data calls this on rank 0 only, before the box.
void FixPfsphState::write_data_header(FILE * /*fp*/, int /*m*/)
{
  // before the first run there is no reference state yet: the positions are all there is
  if (!built_) return;
  error->one(FLERR, "write_data cannot store the pfsph reference state (X0, F and the bonds; read_data would take the "
                    "deformed positions as the reference): use write_restart and read_restart to continue a run");
}

void FixPfsphState::write_restart(FILE *fp)
{
  // (the plane count is stored as -(count + 1) since the raised ghost cutoff follows the planes;
  // files before it have the count itself and end with the planes)
  std::vector<double> list = {
      (double) built_, (double) dim_,         (double) maxpartner, (double) nbv,
      h_built,         (double) natoms_built, pressure_peak_,      -(double) planes_built.size() - 1.0};
  for (auto &p : planes_built) list.insert(list.end(), {(double) p.axis, p.coord, (double) p.type});
  list.push_back(reach_cutoff_);
  if (comm->me == 0) {
    int size = list.size() * sizeof(double);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list.data(), sizeof(double), list.size(), fp);
  }
}

void FixPfsphState::restart(char *buf)
{
  auto list = (double *) buf;
  int dim_r = (int) list[1];
  int maxp = (int) list[2];
  planes_built.clear();
  const bool with_reach = list[7] < 0.0;
  const int nplanes = with_reach ? (int) (-list[7]) - 1 : (int) list[7];
  reach_cutoff_ = with_reach ? list[8 + 3 * nplanes] : 0.0;
  for (int p = 0; p < nplanes; p++) {
    planes_built.push_back({(int) list[8 + 3 * p], list[9 + 3 * p], (int) list[10 + 3 * p]});
    if (planes_built.back().type != pfsph::SYMMETRIC && planes_built.back().type != pfsph::SKEW)
      error->all(FLERR, "fix PFSPH_STATE: the restart file's bonds were built with an antisymmetric mirror plane, a "
                        "type that was removed (docs/fix_pfsph_symmetry.md); start the run again from its deck");
  }
  allocate_bonds(maxp, dim_r > 0 ? dim_r : 3, !planes_built.empty());
  build_epoch_++;
  built_ = (int) list[0];
  h_built = list[4];
  natoms_built = (bigint) list[5];
  pressure_peak_ = list[6];
  if (nbv != (int) list[3] && built_)
    error->all(FLERR, "fix PFSPH_STATE: restart file has {} values per bond, expected {}", (int) list[3], nbv);
}

/* ----------------------------------------------------------------------
   forward communication of the correction data during the build
------------------------------------------------------------------------- */

int FixPfsphState::pack_forward_comm(int n, int *list_, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  if (comm_x0_) return pack_x0(n, list_, buf);
  if (comm_rows_ != RowComm::NONE) return pack_rows(n, list_, buf);
  int m = 0;
  for (int ii = 0; ii < n; ii++)
    for (int a = 0; a < comm_width_; a++) buf[m++] = corr[list_[ii]][a];
  return m;
}

void FixPfsphState::unpack_forward_comm(int n, int first, double *buf)
{
  if (comm_x0_) {
    unpack_x0(n, first, buf);
    return;
  }
  if (comm_rows_ != RowComm::NONE) {
    unpack_rows(n, first, buf);
    return;
  }
  int m = 0;
  for (int i = first; i < first + n; i++)
    for (int a = 0; a < comm_width_; a++) corr[i][a] = buf[m++];
}

/* ----------------------------------------------------------------------
   the ghosts' reference positions (with every new set of ghosts, and by forward communication
   after a build): derived bond vectors are recomputed from them
------------------------------------------------------------------------- */

int FixPfsphState::pack_border(int n, int *list_, double *buf)
{
  border_epoch_++;    // new ghosts: the partners' local indices are those of the last mapping
  return pack_x0(n, list_, buf);
}

int FixPfsphState::unpack_border(int n, int first, double *buf)
{
  border_epoch_++;
  return unpack_x0(n, first, buf);
}

// the owners' X0 to their ghosts (collective)
void FixPfsphState::forward_x0()
{
  comm_x0_ = true;
  comm_width_ = 3;
  comm->forward_comm(this, 3);
  comm_x0_ = false;
}

int FixPfsphState::pack_x0(int n, const int *list_, double *buf) const
{
  int m = 0;
  for (int ii = 0; ii < n; ii++)
    for (int a = 0; a < 3; a++) buf[m++] = X0[list_[ii]][a];
  return m;
}

int FixPfsphState::unpack_x0(int n, int first, const double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++)
    for (int a = 0; a < 3; a++) X0[i][a] = buf[m++];
  return m;
}

// true if the partners' local indices still point at the current owned and ghost particles:
// no exchange (which clears the ghosts) or new ghosts since the last mapping, as between runs
// after displace_atoms, balance, change_box or write_restart (local)
bool FixPfsphState::partners_current() const
{
  return mapped_.nlocal == atom->nlocal && mapped_.nghost == atom->nghost && mapped_.border_epoch == border_epoch_;
}

/* ---------------------------------------------------------------------- */

double FixPfsphState::memory_usage()
{
  const double nmax = atom->nmax;
  double bytes = nmax * (3 + 1 + 9 + 3 + 9 + 9) * sizeof(double);
  bytes += nmax * (sizeof(int) + sizeof(bigint) + 6 * sizeof(void *));    // counts, offsets, row pointers
  bytes += (double) pool_tag_.capacity() * sizeof(tagint) + (double) pool_local_.capacity() * sizeof(int);
  bytes += (double) (pool_code_.capacity() + zero_codes_.capacity()) * sizeof(int);
  bytes += (double) pool_rev_.capacity() * sizeof(std::uint16_t);
  bytes += (double) (pool_A_.capacity() + pool_B_.capacity() + pool_C_.capacity()) * sizeof(double);
  bytes += (double) ghost_A_.capacity() * sizeof(double) + (double) id_order_.capacity() * sizeof(int);
  return bytes;
}
