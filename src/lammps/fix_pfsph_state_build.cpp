/* pfsph -- fix PFSPH_STATE: building the reference bonds and their corrected operators, once,
 * at the first run (docs/theory.md (13), (15), (17)-(18), §6).
 *
 * 1. every owned particle's neighbours inside the kernel support, from a cell search over the
 *    owned and ghost particles, each the partner itself or one of its mirror images (a tag and
 *    an image code), sorted by (tag, code) so that the bond order does not depend on the
 *    decomposition;
 * 2. the correction of every owned particle (src/core/correction.h), forwarded to the ghosts;
 * 3. the canonical record of every bond from the two particles' corrections. */
#include "fix_pfsph_state.h"

#include "correction.h"
#include "kernel.h"
#include "layout.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "memory.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

using namespace LAMMPS_NS;
namespace layout = pfsph::layout;
using pfsph::Vec;

namespace {
// how many particle IDs an error message lists
constexpr int kMaxReported = 10;

}    // namespace

/* ---------------------------------------------------------------------- */

void FixPfsphState::build_bonds()
{
  if (settings_.dim == 1) build_bonds_t<1>();
  else if (settings_.dim == 2) build_bonds_t<2>();
  else build_bonds_t<3>();
}

/* ----------------------------------------------------------------------
   a 1D model has every particle on one line along x; every particle lies on the body's side of
   each mirror plane
------------------------------------------------------------------------- */

template <int D> void FixPfsphState::check_geometry() const
{
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  const double h = settings_.h;
  if (D == 1) {
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (int i = 0; i < nlocal; i++)
      for (int a = 0; a < 2; a++) {
        lo[a] = std::min(lo[a], x[i][a + 1]);
        hi[a] = std::max(hi[a], x[i][a + 1]);
      }
    double glo[2], ghi[2];
    MPI_Allreduce(lo, glo, 2, MPI_DOUBLE, MPI_MIN, world);
    MPI_Allreduce(hi, ghi, 2, MPI_DOUBLE, MPI_MAX, world);
    const double yz[2] = {ghi[0] - glo[0], ghi[1] - glo[1]};
    if (yz[0] > 1e-12 * h || (domain->dimension == 3 && yz[1] > 1e-12 * h))
      error->all(FLERR,
                 "pair_style pfsph dim 1: all particles must lie on one line along x "
                 "(their y/z spread is {:.3g}/{:.3g})",
                 yz[0], yz[1]);
  }
  // two planes on one axis: a particle within the support of both would need images reflected
  // twice, which are not made
  const auto &planes = images_.planes();
  for (size_t p = 0; p < planes.size(); p++)
    for (size_t q = p + 1; q < planes.size(); q++)
      if (planes[p].axis == planes[q].axis && std::fabs(planes[p].coord - planes[q].coord) < 2.0 * h)
        error->all(FLERR,
                   "fix pfsph/symmetry: the planes {} = {} and {} = {} are closer than the kernel support 2h = {}: "
                   "particles near both would need images reflected twice, which pfsph does not make",
                   "xyz"[planes[p].axis], planes[p].coord, "xyz"[planes[q].axis], planes[q].coord, 2.0 * h);
  for (auto &pl : images_.planes()) {
    int loc[2] = {0, 0}, glob[2];
    for (int i = 0; i < nlocal; i++) {
      if (x[i][pl.axis] < pl.coord - 1e-9 * h) loc[0]++;
      if (x[i][pl.axis] > pl.coord + 1e-9 * h) loc[1]++;
    }
    MPI_Allreduce(loc, glob, 2, MPI_INT, MPI_SUM, world);
    if (glob[0] && glob[1])
      error->all(FLERR, "fix pfsph/symmetry: particles lie on both sides of the plane {} = {}", "xyz"[pl.axis],
                 pl.coord);
  }
}

/* ----------------------------------------------------------------------
   every owned particle's neighbours inside the support (the partners themselves and their
   mirror images), written into its row of the bond store, sorted by (tag, image code).  The
   search bins the owned and ghost particles into cells of the support's size (a partner's image
   is never closer to a particle than the partner itself: reflections only add to each
   coordinate's distance) and visits the 3^D cells around each particle, twice: to count the
   rows, then to fill them.  No neighbour list and no candidate lists are kept next to the rows
   being built, so the build's peak memory is the store's.
------------------------------------------------------------------------- */

template <int D> void FixPfsphState::find_partners(double support)
{
  double **x = atom->x;
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
  const std::vector<int> codes = images_.codes(D);
  const double support_sq = support * support;
  const double tol = plane_tolerance();

  // cells of edge >= support over the owned and ghost particles (a linked list per cell)
  double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {0.0, 0.0, 0.0};
  for (int a = 0; a < D; a++) {
    lo[a] = hi[a] = nall ? x[0][a] : 0.0;
    for (int j = 1; j < nall; j++) {
      lo[a] = std::min(lo[a], x[j][a]);
      hi[a] = std::max(hi[a], x[j][a]);
    }
  }
  // (a cell a little wider than the support, so that rounding in cell_of cannot put two particles
  // closer than the support two cells apart)
  bigint ncell[3] = {1, 1, 1};
  for (int a = 0; a < D; a++)
    ncell[a] = std::max<bigint>(1, std::min<bigint>((bigint) ((hi[a] - lo[a]) / (support * (1.0 + 1e-9))), 1 << 20));
  // at most a few cells per particle: a sparse body in a large box gets larger cells
  while (ncell[0] * ncell[1] * ncell[2] > 8 * (bigint) std::max(nall, 1) + 64)
    for (int a = 0; a < D; a++) ncell[a] = std::max<bigint>(1, ncell[a] / 2);
  auto cell_of = [&](const double *xj, int a) {
    const bigint c = (bigint) ((xj[a] - lo[a]) / (hi[a] - lo[a] > 0.0 ? hi[a] - lo[a] : 1.0) * ncell[a]);
    return std::min<bigint>(std::max<bigint>(c, 0), ncell[a] - 1);
  };
  std::vector<int> head((size_t) (ncell[0] * ncell[1] * ncell[2]), -1), next(std::max(nall, 1), -1);
  for (int j = nall - 1; j >= 0; j--) {
    const size_t c = (size_t) ((cell_of(x[j], 2) * ncell[1] + cell_of(x[j], 1)) * ncell[0] + cell_of(x[j], 0));
    next[j] = head[c];
    head[c] = (int) j;
  }

  // visit(i, f): f(j, code) for every partner j and image code inside the support of i
  auto visit = [&](int i, auto &&f) {
    const Vec<D> Xi = pfsph::vec_of<D>(x[i]);
    bigint c0[3] = {0, 0, 0}, c1[3] = {0, 0, 0};
    for (int a = 0; a < D; a++) {
      const bigint c = cell_of(x[i], a);
      c0[a] = std::max<bigint>(c - 1, 0);
      c1[a] = std::min<bigint>(c + 1, ncell[a] - 1);
    }
    for (bigint cz = c0[2]; cz <= c1[2]; cz++)
      for (bigint cy = c0[1]; cy <= c1[1]; cy++)
        for (bigint cx = c0[0]; cx <= c1[0]; cx++)
          for (int j = head[(size_t) ((cz * ncell[1] + cy) * ncell[0] + cx)]; j >= 0; j = next[j])
            for (int code : codes) {
              if (j == i && code == 0) continue;
              if ((images_.position<D>(x[j], code) - Xi).squaredNorm() >= support_sq) continue;
              // a particle on a plane is its own image there: a code that reflects it across a
              // plane it lies on duplicates the code without that reflection
              if (code != 0 && images_.on_reflected_plane<D>(x[j], code, tol)) continue;
              f(j, code);
            }
  };

  // 1. the count of each row, and the store for them.  With it, whether the reference bond
  // vectors can be derived from X0 (derive_bond_geometry): then the store is made without them,
  // so that they never take memory
  std::vector<int> count(std::max(nlocal, 1), 0);
  int same = 1;
  for (int i = 0; i < nlocal; i++)
    visit(i, [&](int j, int code) {
      count[i]++;
      if (!same) return;
      double stored[3], derived[3];
      pfsph::bond_vector<D>(pfsph::vec_of<D>(x[i]), images_.position<D>(x[j], code), stored);
      pfsph::derived_bond_vector<D>(images_, X0[i], X0[j], code, derived);
      same = std::memcmp(stored, derived, D * sizeof(double)) == 0;
    });
  int derive = 0;
  MPI_Allreduce(&same, &derive, 1, MPI_INT, MPI_MIN, world);
  int maxp = 0;
  bigint total = 0;
  for (int i = 0; i < nlocal; i++) {
    maxp = std::max(maxp, count[i]);
    total += count[i];
  }
  int maxall = 0;
  MPI_Allreduce(&maxp, &maxall, 1, MPI_INT, MPI_MAX, world);
  allocate_bonds(std::max(maxall, 1), D, images_.any());
  derive_pending_ = false;    // (decided here)
  if (derive) use_derived_vectors();
  // without mirror planes or bonds across a periodic boundary, stream B is made only if the
  // build finds a record that is not its partner's record back (build_bonds_t)
  if (derive && reverse_pending_ && settings_.lean) nb = 0;
  else lean_refused(LeanObstacle::PLANES_OR_PERIODIC);
  reverse_pending_ = false;
  reserve_pool(total);
  // (without a stream B in the order of the IDs, the order the store keeps then: post_neighbor)
  if (nb == 0) order_by_id();
  for (int ii = 0; ii < nlocal; ii++) {
    const int i = nb == 0 ? id_order_[ii] : ii;
    append_row(i, count[i]);
  }

  // 2. the rows: partner tag, image code and local index, sorted by (tag, code)
  std::vector<Candidate> row;
  for (int i = 0; i < nlocal; i++) {
    row.clear();
    visit(i, [&](int j, int code) { row.push_back({tag[j], code, j}); });
    std::sort(row.begin(), row.end(),
              [](const Candidate &a, const Candidate &b) { return a.tag != b.tag ? a.tag < b.tag : a.code < b.code; });
    for (size_t k = 0; k < row.size(); k++) {
      if (k > 0 && row[k].tag == row[k - 1].tag && row[k].code == row[k - 1].code)
        error->one(FLERR,
                   "pair pfsph: particle {} sees particle {} twice inside the kernel support; "
                   "the periodic box is smaller than twice the support 2h = {:.6g} (it needs a periodic length "
                   "of at least {:.6g})",
                   tag[i], row[k].tag, support, 2.0 * support);
      partner_[i][k] = row[k].tag;
      if (codes_stored_) pcode_[i][k] = row[k].code;
      plocal[i][k] = row[k].j;
    }
  }
}

/* ----------------------------------------------------------------------
   the particle volumes V = m / rho0 against the particle positions: the spacing V^(1/D) and the
   distance to the nearest partner agree within a factor of about 1.1 on the usual lattices (sc 1,
   bcc 1.09, fcc and hcp 1.12, hex 1.07, diamond 0.87); a mass for another spacing makes h and
   every sum wrong (a mass 1.6 times too large gives 0.85)
------------------------------------------------------------------------- */

template <int D> void FixPfsphState::check_volumes()
{
  double **x = atom->x;
  double loc[3] = {0.0, 0.0, 0.0}, all[3];
  double close[3] = {0.0, 0.0, 0.0};    // the first particle here with a neighbour on top of it: IDs, distance
  for (int i = 0; i < atom->nlocal; i++) {
    double nn2 = 1e300;
    int near = -1;
    for (int k = 0; k < npartner_[i]; k++) {
      if (pcode_[i][k] != 0) continue;
      const double r2 = (pfsph::vec_of<D>(x[plocal[i][k]]) - pfsph::vec_of<D>(x[i])).squaredNorm();
      if (r2 < nn2) nn2 = r2, near = k;
    }
    if (near < 0) continue;
    const double r = std::sqrt(nn2) / std::pow(vol[i], 1.0 / D);
    loc[0] += r;
    loc[1] += 1.0;
    if (r < 0.25 && loc[2]++ == 0.0)
      close[0] = (double) atom->tag[i], close[1] = (double) partner_[i][near], close[2] = r;
  }
  MPI_Allreduce(loc, all, 3, MPI_DOUBLE, MPI_SUM, world);
  if (!(all[1] > 0.0)) return;
  const double ratio = all[0] / all[1];
  // in a periodic box a body that fills it to its outer particles (a data file's tight box, or
  // the default boundary p p p) meets its own image across the box, closer than the spacing
  const bool periodic = domain->xperiodic || (D > 1 && domain->yperiodic) || (D > 2 && domain->zperiodic);
  // particles on top of each other (overlapping create_atoms regions, duplicated rows of a data
  // file) double the mass there: no lattice has neighbours closer than 0.87 spacings
  if (all[2] > 0.0 && !periodic) {
    int mine = loc[2] > 0.0 ? comm->me : comm->nprocs, first = 0;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, world);
    MPI_Bcast(close, 3, MPI_DOUBLE, first, world);
    error->all(FLERR,
               "pair pfsph: {} particle(s) have a neighbour closer than a quarter of the spacing V^(1/{}): "
               "particles {} and {} are {:.3g} spacings apart. Particles lie on top of each other (two "
               "create_atoms regions that overlap, or duplicated rows of a data file); remove the duplicates",
               (bigint) all[2], D, (tagint) close[0], (tagint) close[1], close[2]);
  }
  if ((ratio < 0.85 || ratio > 1.25) && comm->me == 0)
    error->warning(FLERR,
                   "pair pfsph: the particle volumes m / rho0 do not match the particle positions: the nearest "
                   "particles are {:.3g} times the spacing V^(1/{}) apart on average (about 1 on a lattice); set "
                   "each mass to rho0 dx^{} for a lattice spacing dx{}",
                   ratio, D, D,
                   ratio < 0.85 && periodic
                       ? "; or, in this periodic box, the body meets its own image across a face: use boundary s "
                         "(or f) on the body's free faces, or a box one spacing wider"
                       : "");
}

/* ---------------------------------------------------------------------- */

template <int D> void FixPfsphState::build_bonds_t()
{
  const pfsph::WendlandC2 kernel(D, settings_.h);
  const double support = kernel.support();
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  double **x = atom->x;
  const tagint *tag = atom->tag;
  const bool mixed = settings_.mixed;
  auto pos = [&](int i) { return pfsph::vec_of<D>(x[i]); };
  check_geometry<D>();

  // reference state of the owned particles, and the ghosts' X0
  for (int i = 0; i < nlocal; i++) {
    unwrapped(i, X0[i]);
    vol[i] = particle_volume(i);
  }
  forward_x0();

  // 1. the bonds inside the support, in the reference configuration, as the rows of the store
  find_partners<D>(support);
  check_volumes<D>();
  const int maxall = maxpartner;
  bigint count[2] = {0, 0};    // bonds, bonds to images
  for (int i = 0; i < nlocal; i++) {
    count[0] += npartner_[i];
    for (int k = 0; k < npartner_[i]; k++) count[1] += (pcode_[i][k] != 0);
  }

  // 2. the correction of every owned particle, then of the ghosts by forward communication
  const int ncorr = layout::correction_size(D);
  memory->destroy(corr);
  memory->create(corr, std::max(nall, 1), ncorr, "pfsph:corr");
  std::vector<tagint> singular;
  std::vector<pfsph::Neighbour<D>> nbrs;
  for (int i = 0; i < nlocal; i++) {
    nbrs.clear();
    for (int k = 0; k < npartner_[i]; k++)
      nbrs.push_back({images_.position<D>(x[plocal[i][k]], pcode_[i][k]), particle_volume(plocal[i][k])});
    const pfsph::Correction<D> ci = pfsph::correct<D>(kernel, pos(i), vol[i], nbrs, mixed);
    if (!ci.ok) singular.push_back(tag[i]);
    ci.pack(corr[i]);
  }
  report_singular(singular);
  comm_width_ = ncorr;
  comm->forward_comm(this, ncorr);

  // 3. per-bond operators, pre-multiplied by the partner volume.  Without a stream B (nb = 0,
  // find_partners), each bond's stream B record is compared with the stream A record of the bond
  // back (computed here from the same values as the partner's owner computes it); if one differs
  // anywhere, stream B is made and the records are written again
  auto write_records = [&](bool compare) {
    double b[layout::bond_width(3)], back[layout::bond_width(3)];
    int same = 1;
    for (int i = 0; i < nlocal; i++) {
      const Vec<D> Xi = pos(i);
      const auto ci = pfsph::Correction<D>::unpack(corr[i]);
      for (int k = 0; k < npartner_[i]; k++) {
        const int j = plocal[i][k], code = pcode_[i][k];
        const auto cj = pfsph::Correction<D>::unpack(corr[j]);
        pfsph::bond_record<D>(kernel, Xi, images_.position<D>(x[j], code), particle_volume(j), images_.geom(code), ci,
                              cj, b);
        set_bond(i, k, b);
        if (!compare || !same) continue;
        pfsph::bond_record<D>(kernel, pos(j), Xi, vol[i], images_.geom(0), cj, ci, back);
        same = std::memcmp(&b[D], &back[0], D * sizeof(double)) == 0 &&
               std::memcmp(&b[2 * D + 1], &back[2 * D], sizeof(double)) == 0;
      }
    }
    return same;
  };
  if (nb == 0) {
    int same = write_records(true), all = 0;
    MPI_Allreduce(&same, &all, 1, MPI_INT, MPI_MIN, world);
    if (!all || maxpartner > std::numeric_limits<std::uint16_t>::max() + 1) {
      lean_refused(all ? LeanObstacle::BOND_COUNT : LeanObstacle::RECORDS);
      nb = na;
      pool_B_.assign(pool_tag_.size() * nb, 0.0);
      bind_rows();
      update_maxexchange();
      write_records(false);
    }
  } else {
    write_records(false);
  }
  memory->destroy(corr);
  corr = nullptr;
  // the positions of the bonds back (after the corrections are gone: the build's peak memory)
  if (nb == 0) {
    bool nan_seen = false;
    pfsph::BigVector<std::uint16_t> rev;
    int found = find_reverse(false, nan_seen, rev) ? 1 : 0, all = 0;
    MPI_Allreduce(&found, &all, 1, MPI_INT, MPI_MIN, world);
    if (!all) error->all(FLERR, "pfsph: internal error: a bond has no bond back in its partner's row");
    pool_rev_.swap(rev);
    use_reverse_records();
  }

  built_ = 1;
  bond_epoch_++;
  build_epoch_++;
  planes_built = images_.planes();
  h_built = settings_.h;
  natoms_built = atom->natoms;
  bigint glob[2];
  MPI_Allreduce(count, glob, 2, MPI_LMP_BIGINT, MPI_SUM, world);
  if (comm->me == 0)
    utils::logmesg(lmp,
                   "pfsph: reference bonds built: dim {}, h = {:.6g} (support {:.6g}), {} bonds, "
                   "{:.2f} per particle (max {}), {} to mirror images, {} correction\n",
                   D, settings_.h, support, glob[0], (double) glob[0] / atom->natoms, maxall, glob[1],
                   mixed ? "mixed" : "gradient");
}

/* ----------------------------------------------------------------------
   singular or ill-conditioned corrections: an error on every rank with particle IDs
------------------------------------------------------------------------- */

void FixPfsphState::report_singular(const std::vector<tagint> &singular) const
{
  int nsing = singular.size(), nsing_all = 0;
  MPI_Allreduce(&nsing, &nsing_all, 1, MPI_INT, MPI_SUM, world);
  if (!nsing_all) return;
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
  error->all(FLERR,
             "pair pfsph: the kernel-correction matrix is singular or ill-conditioned "
             "(rcond < {:g} or sigma_min < {:g}) at {} particle(s), IDs:{}{}. These particles have too few "
             "neighbours inside the kernel support 2h = {:g}: increase hratio, or check for isolated particles",
             pfsph::kMinRcond, pfsph::kMinSingular, nsing_all, ids, nsing_all > listed ? " ..." : "",
             2.0 * settings_.h);
}
