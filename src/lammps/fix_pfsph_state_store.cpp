/* pfsph -- fix PFSPH_STATE (see fix_pfsph_state.h): where the state lives.  The per-atom arrays
 * (grown and copied as LAMMPS moves particles) and the compact bond store: each owned particle's
 * bonds are one row of exactly its own count in the pools, moved by reference in copies, appended
 * by exchange and restart, moved into the holes of departed particles or rewritten in local order
 * at reneighbouring; plus the conversion
 * of a particle's bonds to and from the canonical records of exchange buffers and restart files. */
#include "fix_pfsph_state.h"

#include "layout.h"

#include "atom.h"
#include "error.h"
#include "memory.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

using namespace LAMMPS_NS;
namespace layout = pfsph::layout;

/* ---------------------------------------------------------------------- */

// an empty store for bonds of dimension dim_new, at most maxpartner_new per particle
void FixPfsphState::allocate_bonds(int maxpartner_new, int dim_new)
{
  maxpartner = maxpartner_new;
  dim_ = dim_new;
  nbv = layout::bond_width(dim_);
  na = nb = nc = layout::stream_width(dim_);
  for (auto *v : {&pool_A_, &pool_B_, &pool_C_}) std::vector<double>().swap(*v);
  std::vector<tagint>().swap(pool_tag_);
  std::vector<int>().swap(pool_code_);
  std::vector<int>().swap(pool_local_);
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
  grow(pool_code_, 1);
  grow(pool_local_, 1);
  for (auto *v : {&pool_A_, &pool_B_, &pool_C_}) advise_huge_pages(v->data(), v->size() * sizeof(double));
  bind_rows();
}

void FixPfsphState::bind_row(int i)
{
  const size_t o = (size_t) off_[i];
  const bool any = !pool_tag_.empty();
  partner_[i] = any ? &pool_tag_[o] : nullptr;
  pcode_[i] = any ? &pool_code_[o] : nullptr;
  plocal[i] = any ? &pool_local_[o] : nullptr;
  bondA[i] = any ? &pool_A_[o * na] : nullptr;
  bondB[i] = any ? &pool_B_[o * nb] : nullptr;
  bondC[i] = any ? &pool_C_[o * nc] : nullptr;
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
  for (int i = 0; i < atom->nlocal; i++) {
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
    move(pool_code_, 1, r->off, h->off, r->n);
    move(pool_local_, 1, r->off, h->off, r->n);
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
  auto squeeze = [&](auto &pool, int width) {
    std::remove_reference_t<decltype(pool)> packed;
    packed.reserve((size_t) live * width);
    for (int i = 0; i < nlocal; i++)
      packed.insert(packed.end(), pool.begin() + (size_t) off_[i] * width,
                    pool.begin() + ((size_t) off_[i] + npartner_[i]) * width);
    pool.swap(packed);
  };
  squeeze(pool_A_, na);
  squeeze(pool_B_, nb);
  squeeze(pool_C_, nc);
  for (auto *v : {&pool_A_, &pool_B_, &pool_C_}) advise_huge_pages(v->data(), v->size() * sizeof(double));
  squeeze(pool_tag_, 1);
  squeeze(pool_code_, 1);
  squeeze(pool_local_, 1);
  bigint o = 0;
  for (int i = 0; i < nlocal; i++) {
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
  maxexchange = layout::kAtomExchange + 1 + maxpartner * (layout::kBondHeader + nbv);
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
  b.na = na;
  b.nb = nb;
  b.nc = nc;
  return b;
}

/* ----------------------------------------------------------------------
   the bond arrays are streamed at every evaluation: back them with transparent huge pages where
   the kernel offers them on request (the usual 'madvise' setting), which can save a TLB miss
   per 4 KiB page (no measurable gain on the development VM); without THP support a no-op
------------------------------------------------------------------------- */

void FixPfsphState::advise_huge_pages(void *ptr, size_t bytes)
{
#ifdef MADV_HUGEPAGE
  const auto page = (uintptr_t) sysconf(_SC_PAGESIZE);
  const auto start = ((uintptr_t) ptr + page - 1) / page * page;
  const auto end = ((uintptr_t) ptr + bytes) / page * page;
  if (end > start) madvise((void *) start, end - start, MADV_HUGEPAGE);
#else
  (void) ptr;
  (void) bytes;
#endif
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

void FixPfsphState::get_bond(int i, int k, double *c) const
{
  layout::join_bond(dim_, &bondA[i][k * na], &bondB[i][k * nb], &bondC[i][k * nc], c);
}

void FixPfsphState::set_bond(int i, int k, const double *c)
{
  layout::split_bond(dim_, c, &bondA[i][k * na], &bondB[i][k * nb], &bondC[i][k * nc]);
}

// a particle's bonds, as exchange buffers and restart records carry them:
// npartner, then per bond the partner tag, the image code and the canonical record
int FixPfsphState::pack_bonds(int i, double *buf) const
{
  int m = 0;
  const int np = npartner_[i];
  buf[m++] = ubuf(np).d;
  for (int k = 0; k < np; k++) {
    buf[m++] = ubuf(partner_[i][k]).d;
    buf[m++] = ubuf(pcode_[i][k]).d;
    get_bond(i, k, &buf[m]);
    m += nbv;
  }
  return m;
}

int FixPfsphState::unpack_bonds(int i, const double *buf)
{
  int m = 0;
  const int np = (int) ubuf(buf[m++]).i;
  if (np > maxpartner)
    error->one(FLERR,
               "fix PFSPH_STATE: the record of particle {} has {} partners, more than the {} of the "
               "restart header",
               atom->tag[i], np, maxpartner);
  append_row(i, np);
  for (int k = 0; k < np; k++) {
    partner_[i][k] = (tagint) ubuf(buf[m++]).i;
    pcode_[i][k] = (int) ubuf(buf[m++]).i;
    set_bond(i, k, &buf[m]);
    m += nbv;
    plocal[i][k] = -1;
  }
  return m;
}
