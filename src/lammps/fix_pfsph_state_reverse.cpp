/* pfsph -- fix PFSPH_STATE (see fix_pfsph_state.h): the bond store without stream B.  The flux
 * record of bond (a, b), V_b T G_b'a and V_b Lambda_b'a, comes from the same expressions as the
 * first record of b's bond back to a, V_a G_ba and V_a Lambda_ba: in a body without mirror
 * planes and with equal volumes they are the same bits.  Where every bond of the body passes that
 * check (when the bonds are built, and after read_restart), the store keeps, per bond, the
 * position of the bond back in the partner's row instead of the record (2 bytes against
 * 8 (D + 1)), and the evaluation reads the partner's row.  A partner that is a ghost has a copy
 * of its owner's row, sent with every new set of ghosts (communicate_rows). */
#include "fix_pfsph_state.h"

#include "atom.h"
#include "comm.h"
#include "error.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

using namespace LAMMPS_NS;

/* ----------------------------------------------------------------------
   the ghosts' rows, copies of their owners': the partner IDs (TAGS: the count, then maxpartner
   IDs) or the stream A records (RECORDS: maxpartner records of na values), padded with zeros
   to the largest row.  A row is longer than a forward communication may be (comm_forward), so
   it travels in chunks of kRowChunk values, one forward communication each; a ghost that is
   sent on (a ghost of a ghost) has its chunk from the earlier swap of the same communication.
   Collective.
------------------------------------------------------------------------- */

void FixPfsphState::communicate_rows(RowComm what)
{
  const int nghost = atom->nghost;
  const size_t mp = (size_t) maxpartner;
  const size_t width = what == RowComm::TAGS ? 1 + mp : mp * na;
  if (what == RowComm::TAGS) {
    ghost_np_.resize(nghost);
    ghost_tag_.resize(nghost * mp);
  } else {
    ghost_A_.resize(nghost * mp * na);
    // (the store of a run that had more ghosts before is given back when it is twice the need)
    if (ghost_A_.capacity() > 2 * ghost_A_.size() + 4096) ghost_A_.shrink_to_fit();
  }
  comm_rows_ = what;
  for (comm_chunk_ = 0; (size_t) comm_chunk_ * kRowChunk < width; comm_chunk_++) comm->forward_comm(this, kRowChunk);
  comm_rows_ = RowComm::NONE;
  if (what == RowComm::RECORDS) ghost_rows_ = {atom->nlocal, nghost, border_epoch_, build_epoch_};
}

// the stream A records and the partner IDs (with their count) of particle j's row, owned or a
// ghost's copy (the ghost arrays hold maxpartner of each per ghost)
const double *FixPfsphState::records_of(int j) const
{
  const int nlocal = atom->nlocal;
  return j < nlocal ? bondA[j] : &ghost_A_[(size_t) (j - nlocal) * maxpartner * na];
}

const tagint *FixPfsphState::ids_of(int j, int &np) const
{
  const int nlocal = atom->nlocal;
  np = j < nlocal ? npartner_[j] : ghost_np_[j - nlocal];
  return j < nlocal ? partner_[j] : &ghost_tag_[(size_t) (j - nlocal) * maxpartner];
}

// value e of particle j's row (owned: its own, zero beyond its count; a ghost: the copy received)
double FixPfsphState::row_value(int j, int e) const
{
  if (comm_rows_ == RowComm::TAGS) {
    int np = 0;
    const tagint *ids = ids_of(j, np);
    if (e == 0) return np;
    return e - 1 < np ? (double) ids[e - 1] : 0.0;
  }
  return j >= atom->nlocal || e < npartner_[j] * na ? records_of(j)[e] : 0.0;
}

int FixPfsphState::pack_rows(int n, const int *list_, double *buf) const
{
  int m = 0;
  const int e0 = comm_chunk_ * kRowChunk;
  const int width = comm_rows_ == RowComm::TAGS ? 1 + maxpartner : maxpartner * na;
  for (int ii = 0; ii < n; ii++)
    for (int e = e0; e < e0 + kRowChunk; e++) buf[m++] = e < width ? row_value(list_[ii], e) : 0.0;
  return m;
}

void FixPfsphState::unpack_rows(int n, int first, const double *buf)
{
  const int nlocal = atom->nlocal;
  const size_t mp = (size_t) maxpartner;
  const int e0 = comm_chunk_ * kRowChunk;
  const int width = comm_rows_ == RowComm::TAGS ? 1 + maxpartner : maxpartner * na;
  int m = 0;
  for (int i = first; i < first + n; i++) {
    const size_t g = (size_t) (i - nlocal);
    for (int e = e0; e < e0 + kRowChunk; e++, m++) {
      if (e >= width) continue;
      if (comm_rows_ == RowComm::RECORDS) ghost_A_[g * mp * na + e] = buf[m];
      else if (e == 0) ghost_np_[g] = (int) buf[m];
      else ghost_tag_[g * mp + e - 1] = (tagint) buf[m];
    }
  }
}

// the ghosts' rows are those of the current ghosts (sent after the last new set of ghosts)
bool FixPfsphState::ghost_rows_current() const
{
  return ghost_rows_.nlocal == atom->nlocal && ghost_rows_.nghost == atom->nghost &&
         ghost_rows_.border_epoch == border_epoch_ && ghost_rows_.build_epoch == build_epoch_;
}

// the stream B record of bond k of owned particle i, partner at local index j (a copy of it)
const double *FixPfsphState::reverse_of(int i, int k, int j) const
{
  return records_of(j) + (size_t) pool_rev_[off_[i] + k] * na;
}

/* ----------------------------------------------------------------------
   the position of each bond's way back in its partner's row, into rev (indexed as the pools),
   from the partner IDs of the rows (the ghosts' sent here); with check, also whether each stored
   stream B record equals, to the bit, the partner's stream A record there (NaN, which a restart
   file written without the partner at hand holds, counts as equal: nan_seen).  False on this
   rank if a bond has no way back or a record differs.  Collective (the communication).
------------------------------------------------------------------------- */

bool FixPfsphState::find_reverse(bool check, bool &nan_seen, pfsph::BigVector<std::uint16_t> &rev)
{
  communicate_rows(RowComm::TAGS);
  if (check) communicate_rows(RowComm::RECORDS);
  const int nlocal = atom->nlocal;
  const tagint *tag = atom->tag;
  rev.assign(pool_tag_.size(), 0);
  nan_seen = false;
  bool ok = maxpartner <= std::numeric_limits<std::uint16_t>::max() + 1;
  for (int i = 0; i < nlocal && ok; i++)
    for (int k = 0; k < npartner_[i] && ok; k++) {
      const int j = plocal[i][k];
      if (j < 0) {
        ok = false;
        break;
      }
      int np = 0;
      const tagint *row = ids_of(j, np);
      const tagint *at = std::lower_bound(row, row + np, tag[i]);
      if (at == row + np || *at != tag[i]) {
        ok = false;
        break;
      }
      const int r = (int) (at - row);
      rev[(size_t) off_[i] + k] = (std::uint16_t) r;
      if (!check) continue;
      const double *stored = &bondB[i][k * nb];
      if (std::isnan(stored[0])) {
        nan_seen = true;
        continue;
      }
      ok = std::memcmp(stored, records_of(j) + (size_t) r * na, na * sizeof(double)) == 0;
    }
  pfsph::release(ghost_tag_);
  pfsph::release(ghost_np_);
  return ok;
}

/* ----------------------------------------------------------------------
   after read_restart (at the first partner mapping, once the vectors are derived), and when
   store lean follows a run under store full: the stored stream B records are checked against
   the partners' stream A records, and dropped if every bond of every rank agrees.  Collective.
------------------------------------------------------------------------- */

void FixPfsphState::derive_reverse_records()
{
  reverse_pending_ = false;
  // (also under store full: a file written under store lean without the ghosts at hand holds
  // NaN records, which the partners' rows give; post_neighbor then stores stream B again)
  if (!built_ || reverse_b_) return;
  if (!derived_c_ || codes_stored_) {
    lean_refused(LeanObstacle::PLANES_OR_PERIODIC);
    return;
  }
  bool nan_seen = false;
  pfsph::BigVector<std::uint16_t> rev;
  int flags[2] = {find_reverse(true, nan_seen, rev) ? 1 : 0, nan_seen ? -1 : 0}, all[2];
  MPI_Allreduce(flags, all, 2, MPI_INT, MPI_MIN, world);
  if (!all[0] && all[1] < 0)
    error->all(FLERR, "fix PFSPH_STATE: the restart file leaves bond records to be taken from the partners' rows, "
                      "and here the others do not agree with those rows; write the restart file again after a run, "
                      "or without 'noinit'");
  if (!all[0]) {
    lean_refused(LeanObstacle::RECORDS);
    pfsph::release(ghost_A_);
    ghost_rows_ = RowsSent();
    return;
  }
  pool_rev_.swap(rev);
  pfsph::release(pool_B_);
  nb = 0;
  use_reverse_records();
  bind_rows();
}

// store lean asked for and not taken: why, in the log (nothing under store full)
void FixPfsphState::lean_refused(LeanObstacle why) const
{
  if (!settings_.lean || comm->me != 0) return;
  const char *text = why == LeanObstacle::BOND_COUNT ? "a particle has more than 65536 bonds"
                     : why == LeanObstacle::RECORDS
                         ? "a bond's flux record is not its partner's record of the bond back (particles of different "
                           "volumes)"
                     : codes_stored_ ? "the body has mirror planes"
                                     : "the body is bonded across a periodic boundary";
  utils::logmesg(lmp, "pfsph: store lean keeps the full bond store: {}\n", text);
}

// back to a stored stream B (pair_style pfsph store full after a run with store lean): each
// record from the partner's row.  Collective (the ghosts' rows are current after the mapping).
void FixPfsphState::store_stream_b()
{
  if (!ghost_rows_current()) communicate_rows(RowComm::RECORDS);
  pool_B_.assign(pool_tag_.size() * na, 0.0);
  for (int i = 0; i < atom->nlocal; i++)
    for (int k = 0; k < npartner_[i]; k++) {
      const double *r = reverse_of(i, k, plocal[i][k]);
      std::copy(r, r + na, &pool_B_[((size_t) off_[i] + k) * na]);
    }
  nb = na;
  reverse_b_ = false;
  pfsph::release(pool_rev_);
  pfsph::release(ghost_A_);
  ghost_rows_ = RowsSent();
  bind_rows();
  update_maxexchange();
  // (said only where a run had store lean: after read_restart under store full this is silent)
  if (comm->me == 0 && lean_ran_) utils::logmesg(lmp, "pfsph: the bonds' flux records are stored again (store full)\n");
  lean_ran_ = false;
}

// from now on there is no stream B (pool_rev_ holds the positions of the bonds back)
void FixPfsphState::use_reverse_records()
{
  nb = 0;
  reverse_b_ = true;
  reverse_pending_ = false;
  update_maxexchange();
  if (comm->me == 0 && settings_.lean)
    utils::logmesg(lmp,
                   "pfsph: the flux records of the bonds are read from the partners' rows (store lean: {} bytes per "
                   "bond not stored)\n",
                   (int) (na * sizeof(double) - sizeof(std::uint16_t)));
}
