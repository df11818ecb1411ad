/* pfsph -- fix PFSPH_STATE (see fix_pfsph_state.h): where the state lives.  The per-atom arrays
 * (grown and copied as LAMMPS moves particles) and the compact bond store: each owned particle's
 * bonds are one row of exactly its own count in the pools, moved by reference in copies, appended
 * by exchange and restart, moved into the holes of departed particles or rewritten in local order
 * at reneighbouring; plus the conversion
 * of a particle's bonds to and from the canonical records of exchange buffers and restart files. */
#include "fix_pfsph_state.h"

#include "layout.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "memory.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

using namespace LAMMPS_NS;
namespace layout = pfsph::layout;

/* ---------------------------------------------------------------------- */

// an empty store for bonds of dimension dim_new, at most maxpartner_new per particle; the image
// codes are stored only with mirror planes (with_codes), else every code is 0
void FixPfsphState::allocate_bonds(int maxpartner_new, int dim_new, bool with_codes)
{
  maxpartner = maxpartner_new;
  dim_ = dim_new;
  nbv = layout::bond_width(dim_);
  na = nb = nc = layout::stream_width(dim_);
  // stream C is stored whole until derive_bond_geometry has checked that its bond vectors can be
  // derived, and stream B until derive_reverse_records has checked that it is the partners'
  // stream A (only without mirror planes)
  derived_c_ = false;
  derive_pending_ = true;
  reverse_b_ = false;
  reverse_pending_ = !with_codes;
  codes_stored_ = with_codes;
  zero_codes_.assign(with_codes ? 0 : std::max(maxpartner, 1), 0);
  for (auto *v : {&pool_A_, &pool_B_, &pool_C_, &ghost_A_}) pfsph::release(*v);
  pfsph::release(pool_tag_);
  pfsph::release(pool_code_);
  pfsph::release(pool_local_);
  pfsph::release(pool_rev_);
  pfsph::release(ghost_tag_);
  pfsph::release(ghost_np_);
  ghost_rows_ = RowsSent();
  pool_used_ = 0;
  for (int i = 0; i < nmax_rows_; i++) {
    npartner_[i] = 0;
    off_[i] = 0;
  }
  bind_rows();
  update_maxexchange();
}

/* ----------------------------------------------------------------------
   the compact bond store
------------------------------------------------------------------------- */

// room for nbonds records in every pool; a reallocation moves the rows, so they are bound again
// (grown by a quarter at a time, reserved exactly: a doubling vector would hold twice the bonds)
void FixPfsphState::reserve_pool(bigint nbonds)
{
  if (nbonds <= (bigint) pool_tag_.size()) return;
  const bigint cap = std::max(nbonds, (bigint) pool_tag_.size() + (bigint) pool_tag_.size() / 4 + 1024);
  auto grow = [cap](auto &v, int width) {
    v.reserve((size_t) cap * width);
    v.resize((size_t) cap * width);
  };
  grow(pool_A_, na);
  grow(pool_B_, nb);
  grow(pool_C_, nc);
  grow(pool_tag_, 1);
  grow(pool_code_, codes_stored_ ? 1 : 0);
  grow(pool_local_, 1);
  grow(pool_rev_, rev_width());
  bind_rows();
}

void FixPfsphState::bind_row(int i)
{
  const size_t o = (size_t) off_[i];
  const bool any = !pool_tag_.empty();
  partner_[i] = any ? &pool_tag_[o] : nullptr;
  pcode_[i] = !any ? nullptr : codes_stored_ ? &pool_code_[o] : zero_codes_.data();
  plocal[i] = any ? &pool_local_[o] : nullptr;
  bondA[i] = any ? &pool_A_[o * na] : nullptr;
  bondB[i] = any && nb ? &pool_B_[o * nb] : nullptr;
  bondC[i] = any && nc ? &pool_C_[o * nc] : nullptr;
}

void FixPfsphState::bind_rows()
{
  for (int i = 0; i < nmax_rows_; i++) bind_row(i);
}

// a new row of np records for particle i at the end of the pools (its old row, if any, becomes
// a hole until the next compaction)
void FixPfsphState::append_row(int i, int np)
{
  reserve_pool(pool_used_ + np);
  off_[i] = pool_used_;
  npartner_[i] = np;
  pool_used_ += np;
  bind_row(i);
}

// after a reneighbouring.  Where a row sits changes no value, only what a reneighbouring costs:
// an exchange across a sub-domain face (a lattice plane on the face sends a layer back and forth)
// leaves the rows of the particles that left as holes and appends those that arrived.  Those
// rows move into the holes where they fit (fill_holes: a copy of the moved rows only); the whole
// store is rewritten in local order, back to back and cut to size (rewrite_rows: a copy of
// every pool into fresh memory) only when the holes exceed 1/kHoleFraction of the bonds or more
// than half of the rows are out of local order (after a LAMMPS atom sort).  Nothing moves when
// the rows are in order already.
void FixPfsphState::compact_bonds()
{
  const int nlocal = atom->nlocal;
  bigint live = 0;
  int breaks = 0;
  if (rows_in_order(live, breaks) && live == pool_used_ && (bigint) pool_tag_.size() == live) return;
  if (2 * breaks <= nlocal && fill_holes()) {
    rows_in_order(live, breaks);
    if (2 * breaks <= nlocal && (pool_used_ - live) * kHoleFraction <= live) return;
  }
  rewrite_rows(live);
}

// the owned rows' bond count (live) and how many of them do not start where the previous one
// ends (breaks); true if none
bool FixPfsphState::rows_in_order(bigint &live, int &breaks) const
{
  live = 0;
  breaks = 0;
  bigint end_prev = 0;
  const bool by_id = reverse_b_ && id_order_.size() == (size_t) atom->nlocal;
  for (int ii = 0; ii < atom->nlocal; ii++) {
    const int i = by_id ? id_order_[ii] : ii;
    if (npartner_[i] == 0) continue;
    if (off_[i] != end_prev) breaks++;
    end_prev = off_[i] + npartner_[i];
    live += npartner_[i];
  }
  return breaks == 0;
}

// the rows at the end of the pools, last first, into the lowest hole before them that holds
// them, while one does; then the pools end at the last row.  False, with nothing moved, if two
// owned particles share a row (no LAMMPS command leaves them so; a rewrite copies both).
bool FixPfsphState::fill_holes()
{
  struct Span {
    bigint off, n;
    int i;
  };
  std::vector<Span> rows;
  for (int i = 0; i < atom->nlocal; i++)
    if (npartner_[i] > 0) rows.push_back({off_[i], npartner_[i], i});
  std::sort(rows.begin(), rows.end(), [](const Span &a, const Span &b) { return a.off < b.off; });
  std::vector<Span> holes;
  bigint end = 0;
  for (auto &r : rows) {
    if (r.off < end) return false;
    if (r.off > end) holes.push_back({end, r.off - end, -1});
    end = r.off + r.n;
  }
  auto move = [](auto &pool, int width, bigint from, bigint to, bigint n) {
    std::copy(pool.begin() + (size_t) from * width, pool.begin() + (size_t) (from + n) * width,
              pool.begin() + (size_t) to * width);
  };
  for (auto r = rows.rbegin(); r != rows.rend(); ++r) {
    auto h = std::find_if(holes.begin(), holes.end(), [&](const Span &g) { return g.n >= r->n && g.off < r->off; });
    if (h == holes.end()) break;
    move(pool_A_, na, r->off, h->off, r->n);
    move(pool_B_, nb, r->off, h->off, r->n);
    move(pool_C_, nc, r->off, h->off, r->n);
    move(pool_tag_, 1, r->off, h->off, r->n);
    move(pool_code_, codes_stored_ ? 1 : 0, r->off, h->off, r->n);
    move(pool_local_, 1, r->off, h->off, r->n);
    move(pool_rev_, rev_width(), r->off, h->off, r->n);
    off_[r->i] = h->off;
    bind_row(r->i);
    h->off += r->n;
    h->n -= r->n;
  }
  pool_used_ = 0;
  for (auto &r : rows) pool_used_ = std::max(pool_used_, off_[r.i] + r.n);
  return true;
}

// the rows of the owned particles back to back in local order, the holes squeezed out, the pools
// cut to what is used; one pool at a time, so that the extra memory is that of the largest pool
void FixPfsphState::rewrite_rows(bigint live)
{
  const int nlocal = atom->nlocal;
  // (in the order of the IDs without a stream B: post_neighbor)
  const bool by_id = reverse_b_ && id_order_.size() == (size_t) nlocal;
  auto squeeze = [&](auto &pool, int width) {
    std::remove_reference_t<decltype(pool)> packed;
    packed.reserve((size_t) live * width);
    for (int ii = 0; ii < nlocal; ii++) {
      const int i = by_id ? id_order_[ii] : ii;
      packed.insert(packed.end(), pool.begin() + (size_t) off_[i] * width,
                    pool.begin() + ((size_t) off_[i] + npartner_[i]) * width);
    }
    pool.swap(packed);
  };
  squeeze(pool_A_, na);
  squeeze(pool_B_, nb);
  squeeze(pool_C_, nc);
  squeeze(pool_tag_, 1);
  squeeze(pool_code_, codes_stored_ ? 1 : 0);
  squeeze(pool_local_, 1);
  squeeze(pool_rev_, rev_width());
  bigint o = 0;
  for (int ii = 0; ii < nlocal; ii++) {
    const int i = by_id ? id_order_[ii] : ii;
    off_[i] = o;
    o += npartner_[i];
  }
  for (int i = nlocal; i < nmax_rows_; i++) {
    npartner_[i] = 0;
    off_[i] = 0;
  }
  pool_used_ = live;
  bind_rows();
}

void FixPfsphState::update_maxexchange()
{
  maxexchange = layout::kAtomExchange + 1 + maxpartner * (layout::kBondHeader + exchange_bond_width());
}

// the values of a bond in an exchange buffer: the canonical record, without its reference bond
// vector (its last dim values) when that is derived; without stream B, the stream A record, the
// D2 weight and the position of the bond back (both ends of an exchange are in the same mode)
int FixPfsphState::exchange_bond_width() const
{
  if (reverse_b_) return na + 2;
  return derived_c_ ? nbv - dim_ : nbv;
}

pfsph::BondStreams FixPfsphState::bonds() const
{
  pfsph::BondStreams b;
  b.npartner = npartner_;
  b.plocal = plocal.data();
  b.pcode = pcode_.data();
  b.A = bondA.data();
  b.B = bondB.data();
  b.C = bondC.data();
  b.X0 = X0;
  b.na = na;
  b.nb = nb;
  b.nc = nc;
  if (reverse_b_) {
    b.rev = pool_rev_.data();
    b.off = off_;
    b.ghostA = ghost_A_.data();
    b.gstride = (size_t) maxpartner * na;
    b.nlocal = atom->nlocal;
    if (id_order_.size() == (size_t) atom->nlocal) b.order = id_order_.data();
  }
  return b;
}

/* ----------------------------------------------------------------------
   the reference bond vectors derived from the reference positions: after a build or a restart
   read (at the next partner mapping), every stored X_b' - X_a is compared with the one
   bond_vector gives from X0 of the particle and of its partner (the ghosts' X0 by forward
   communication here, and with every new set of ghosts later: pack_border).  If every bond of
   every rank agrees to the bit, stream C keeps the D2 weight only and the vectors are recomputed
   where they are read (the D2 terms, the detectors, restart files); otherwise (a body bonded
   across a periodic boundary, whose ghosts' X0 are those of their owners) it stays whole.
   Collective.
------------------------------------------------------------------------- */

void FixPfsphState::derive_bond_geometry()
{
  derive_pending_ = false;
  if (!built_ || derived_c_) return;
  forward_x0();
  // (a restart file written in this mode holds NaN where a partner was not at hand: those count
  // as agreeing, and must be recomputed)
  int flags[2] = {1, 0}, all[2];    // every vector agrees; NaN vectors seen (as -1 for MIN)
  double dX[3];
  for (int i = 0; i < atom->nlocal && flags[0]; i++)
    for (int k = 0; k < npartner_[i] && flags[0]; k++) {
      const int j = plocal[i][k];
      if (j < 0) {
        flags[0] = 0;
        break;
      }
      const double *stored = &bondC[i][k * nc + 1];
      if (std::isnan(stored[0])) {
        flags[1] = -1;
        continue;
      }
      bond_vector_of(i, k, j, dX);
      flags[0] = std::memcmp(dX, stored, dim_ * sizeof(double)) == 0;
    }
  MPI_Allreduce(flags, all, 2, MPI_INT, MPI_MIN, world);
  if (!all[0] && all[1] < 0)
    error->all(FLERR, "fix PFSPH_STATE: the restart file leaves reference bond vectors to be recomputed from the "
                      "reference positions, and here they do not agree with the file's others (was the box made "
                      "periodic?); write the restart file again after a run, or without 'noinit'");
  if (!all[0]) return;
  // the weights alone, record by record in place (each moves to a lower or the same index); the
  // pool keeps the others' capacity (reserve_pool grows them together)
  const bigint records = (bigint) pool_tag_.size();
  for (bigint r = 0; r < records; r++) pool_C_[r] = pool_C_[r * nc];
  pool_C_.resize(records);
  pool_C_.shrink_to_fit();
  use_derived_vectors();
  bind_rows();
}

// from now on stream C holds the D2 weights only (the pool is empty or already of that width)
void FixPfsphState::use_derived_vectors()
{
  nc = 1;
  derived_c_ = true;
  derive_pending_ = false;
  update_maxexchange();
  if (comm->me == 0)
    utils::logmesg(lmp,
                   "pfsph: the reference bond vectors are recomputed from the reference positions ({} bytes "
                   "per bond not stored)\n",
                   (int) (dim_ * sizeof(double)));
}

// X_b' - X_a of bond k of owned particle i with its partner at local index j (any copy of it:
// every copy has the partner's X0), dim values
void FixPfsphState::bond_vector_of(int i, int k, int j, double *dX) const
{
  const int code = pcode_[i][k];
  if (dim_ == 1) pfsph::derived_bond_vector<1>(images_, X0[i], X0[j], code, dX);
  else if (dim_ == 2) pfsph::derived_bond_vector<2>(images_, X0[i], X0[j], code, dX);
  else pfsph::derived_bond_vector<3>(images_, X0[i], X0[j], code, dX);
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::grow_arrays(int nmax)
{
  memory->grow(X0, nmax, 3, "pfsph:X0");
  memory->grow(vol, nmax, "pfsph:vol");
  memory->grow(F, nmax, 9, "pfsph:F");
  array_atom = F;
  memory->grow(vn, nmax, 3, "pfsph:vn");
  memory->grow(Fn, nmax, 9, "pfsph:Fn");
  memory->grow(dF, nmax, 9, "pfsph:dF");
  memory->grow(npartner_, nmax, "pfsph:npartner");
  memory->grow(off_, nmax, "pfsph:bond_offset");
  partner_.resize(nmax);
  pcode_.resize(nmax);
  plocal.resize(nmax);
  bondA.resize(nmax);
  bondB.resize(nmax);
  bondC.resize(nmax);
  for (int i = nmax_rows_; i < nmax; i++) {
    npartner_[i] = 0;
    off_[i] = 0;
  }
  nmax_rows_ = std::max(nmax_rows_, nmax);
  bind_rows();
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::copy_arrays(int i, int j, int /*delflag*/)
{
  memcpy(X0[j], X0[i], 3 * sizeof(double));
  vol[j] = vol[i];
  memcpy(F[j], F[i], 9 * sizeof(double));
  memcpy(vn[j], vn[i], 3 * sizeof(double));
  memcpy(Fn[j], Fn[i], 9 * sizeof(double));
  memcpy(dF[j], dF[i], 9 * sizeof(double));
  // the row moves with the particle (j's old row, if any, is a hole until the next compaction)
  npartner_[j] = npartner_[i];
  off_[j] = off_[i];
  bind_row(j);
}

/* ----------------------------------------------------------------------
   one bond in the canonical order <-> the three storage streams (layout.h)
------------------------------------------------------------------------- */

// the canonical record of bond k of owned particle i; a derived bond vector comes from the
// partner's copy that the atom map finds (restart files are written after the ghosts were
// rebuilt, when the local indices of the partners may be those of the last reneighbouring)
void FixPfsphState::get_bond(int i, int k, double *c) const
{
  if (!derived_c_) {
    layout::join_bond(dim_, &bondA[i][k * na], &bondB[i][k * nb], &bondC[i][k * nc], c);
    return;
  }
  // (a partner that is not here, after a command that moved particles between ranks and cleared
  // the ghosts, before 'write_restart noinit': NaN, which the reading side recomputes, as it does
  // every derived vector and stream B record; derive_bond_geometry, derive_reverse_records)
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int j = atom->map(partner_[i][k]);
  double x[4], brec[4];
  x[0] = bondC[i][k];
  if (j >= 0) bond_vector_of(i, k, j, x + 1);
  else
    for (int a = 0; a < dim_; a++) x[1 + a] = nan;
  const double *bk = nb ? &bondB[i][k * nb] : brec;
  if (!nb) {
    const double *r = j >= 0 && (j < atom->nlocal || ghost_rows_current()) ? reverse_of(i, k, j) : nullptr;
    for (int a = 0; a < na; a++) brec[a] = r ? r[a] : nan;
  }
  layout::join_bond(dim_, &bondA[i][k * na], bk, x, c);
}

// the canonical record into the streams (without its bond vector when that is derived, and
// without its stream B record where there is no stream B)
void FixPfsphState::set_bond(int i, int k, const double *c)
{
  double x[4], brec[4];
  layout::split_bond(dim_, c, &bondA[i][k * na], nb ? &bondB[i][k * nb] : brec, derived_c_ ? x : &bondC[i][k * nc]);
  if (derived_c_) bondC[i][k] = x[0];
}

// a particle's bonds, as exchange buffers and restart records carry them: npartner, then per
// bond the partner tag, the image code and the canonical record (in an exchange buffer without
// its reference bond vector when that is derived: exchange_bond_width)
int FixPfsphState::pack_bonds(int i, double *buf, bool restart) const
{
  int m = 0;
  const int np = npartner_[i];
  const int width = restart ? nbv : exchange_bond_width();
  buf[m++] = ubuf(np).d;
  for (int k = 0; k < np; k++) {
    buf[m++] = ubuf(partner_[i][k]).d;
    buf[m++] = ubuf(pcode_[i][k]).d;
    if (width == nbv) {
      get_bond(i, k, &buf[m]);
    } else if (reverse_b_) {
      std::copy(&bondA[i][k * na], &bondA[i][k * na] + na, &buf[m]);
      buf[m + na] = bondC[i][k];
      buf[m + na + 1] = pool_rev_[off_[i] + k];
    } else {
      // the canonical record up to its D2 weight (layout.h)
      layout::join_streams_ab(dim_, &bondA[i][k * na], &bondB[i][k * nb], &buf[m]);
      buf[m + width - 1] = bondC[i][k];
    }
    m += width;
  }
  return m;
}

int FixPfsphState::unpack_bonds(int i, const double *buf, bool restart)
{
  int m = 0;
  const int np = (int) ubuf(buf[m++]).i;
  if (np > maxpartner)
    error->one(FLERR,
               "fix PFSPH_STATE: the record of particle {} has {} partners, more than the {} of the "
               "restart header",
               atom->tag[i], np, maxpartner);
  const int width = restart ? nbv : exchange_bond_width();
  double c[layout::bond_width(3)] = {};
  append_row(i, np);
  for (int k = 0; k < np; k++) {
    partner_[i][k] = (tagint) ubuf(buf[m++]).i;
    const int code = (int) ubuf(buf[m++]).i;
    if (codes_stored_) pcode_[i][k] = code;
    else if (code != 0)
      error->one(FLERR,
                 "fix PFSPH_STATE: particle {} has a bond to a mirror image, but the bonds were built "
                 "without mirror planes",
                 atom->tag[i]);
    if (!restart && reverse_b_) {
      std::copy(&buf[m], &buf[m] + na, &bondA[i][k * na]);
      bondC[i][k] = buf[m + na];
      pool_rev_[off_[i] + k] = (std::uint16_t) buf[m + na + 1];
    } else {
      std::copy(&buf[m], &buf[m] + width, c);
      set_bond(i, k, c);
    }
    m += width;
    plocal[i][k] = -1;
  }
  return m;
}
