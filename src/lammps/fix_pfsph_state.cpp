/* pfsph -- fix PFSPH_STATE, see fix_pfsph_state.h */
#include "fix_pfsph_state.h"

#include <sys/mman.h>
#include <unistd.h>
#include <cstdint>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "pair_pfsph.h"
#include "update.h"

#include <cmath>
#include <cstring>
#include <string>

using namespace LAMMPS_NS;
using namespace FixConst;

/* ---------------------------------------------------------------------- */

FixPfsphState::FixPfsphState(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
{
  if (narg != 3) error->all(FLERR, "fix PFSPH_STATE is internal (created by pair_style pfsph) and takes no arguments");
  if (igroup != 0) error->all(FLERR, "fix PFSPH_STATE must be defined for group all");
  if (std::string(id) != std::string(style))
    error->all(FLERR, "fix PFSPH_STATE is internal: pair_style pfsph creates it with the ID {}, not {}", style, id);
  restart_global = 1;
  restart_peratom = 1;
  maxexchange_dynamic = 1;
  comm_forward = 0;
  // F is visible to dumps and Python as f_PFSPH_STATE[1..9] (row-major)
  peratom_flag = 1;
  size_peratom_cols = 9;
  peratom_freq = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  for (int i = 0; i < atom->nlocal; i++) init_atom(i);
  update_maxexchange();
}

/* ---------------------------------------------------------------------- */

FixPfsphState::~FixPfsphState()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(X0);
  memory->destroy(vol);
  memory->destroy(F);
  memory->destroy(vn);
  memory->destroy(Fn);
  memory->destroy(dF);
  memory->destroy(npartner);
  memory->destroy(partner);
  memory->destroy(pcode);
  memory->destroy(bondA);
  memory->destroy(bondB);
  memory->destroy(bondC);
  memory->destroy(plocal);
}

/* ---------------------------------------------------------------------- */

int FixPfsphState::setmask()
{
  return POST_NEIGHBOR;
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::init()
{
  if (!force->pair_match("^pfsph", 0))
    error->all(FLERR, "fix PFSPH_STATE: pair_style pfsph is not defined (it owns this fix)");
  if (built && atom->natoms != natoms_built)
    error->all(FLERR,
               "pfsph: the number of particles changed from {} to {} after the reference "
               "configuration was built; particles cannot be added to or removed from a pfsph body",
               natoms_built, atom->natoms);
}

/* ----------------------------------------------------------------------
   first run: the pair style builds the reference partner lists and operators
------------------------------------------------------------------------- */

void FixPfsphState::setup_post_neighbor()
{
  auto pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!built) pair->build_bonds(this);
  map_partners();
}

void FixPfsphState::post_neighbor()
{
  map_partners();
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::map_partners()
{
  if (!built) return;
  bond_epoch++;
  const int nlocal = atom->nlocal;
  const tagint *tag = atom->tag;
  int nmissing = 0;
  tagint bad_i = 0, bad_j = 0;
  for (int i = 0; i < nlocal; i++) {
    for (int k = 0; k < npartner[i]; k++) {
      int j = atom->map(partner[i][k]);
      if (j < 0) {
        if (nmissing++ == 0) {
          bad_i = tag[i];
          bad_j = partner[i][k];
        }
        plocal[i][k] = -1;
        continue;
      }
      plocal[i][k] = domain->closest_image(i, j);
    }
  }
  int nall = 0;
  MPI_Allreduce(&nmissing, &nall, 1, MPI_INT, MPI_SUM, world);
  if (nall) {
    // report the first missing bond of the lowest rank that has one, on every rank
    int mine = nmissing ? comm->me : comm->nprocs, first = 0;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, world);
    tagint pair[2] = {bad_i, bad_j};
    MPI_Bcast(pair, 2, MPI_LMP_TAGINT, first, world);
    error->all(FLERR,
               "pfsph: {} bond partner(s) missing at step {}: particle {} lost its partner {}. "
               "The partner is farther away than the ghost cutoff ({:.6g}); increase it with "
               "'comm_modify cutoff <length>' or the pair_style keyword 'stretch', or check "
               "whether the body has broken apart",
               nall, update->ntimestep, pair[0], pair[1], comm->get_comm_cutoff());
  }
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::init_atom(int i)
{
  double **x = atom->x;
  for (int a = 0; a < 3; a++) {
    X0[i][a] = x[i][a];
    vn[i][a] = 0.0;
  }
  vol[i] = 0.0;
  for (int a = 0; a < 9; a++) {
    F[i][a] = (a % 4 == 0) ? 1.0 : 0.0;
    Fn[i][a] = F[i][a];
    dF[i][a] = 0.0;
  }
  npartner[i] = 0;
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::allocate_bonds(int maxpartner_new, int dim_new)
{
  memory->destroy(partner);
  memory->destroy(pcode);
  memory->destroy(bondA);
  memory->destroy(bondB);
  memory->destroy(bondC);
  memory->destroy(plocal);
  partner = nullptr;
  pcode = nullptr;
  bondA = bondB = bondC = nullptr;
  plocal = nullptr;
  maxpartner = maxpartner_new;
  dim = dim_new;
  nbv = bond_width(dim);
  na = dim + 1;
  nb = dim + 1;
  nc = dim + 1;
  grow_arrays(atom->nmax);
  update_maxexchange();
}

void FixPfsphState::update_maxexchange()
{
  maxexchange = kAtomValues + 1 + maxpartner * (2 + nbv);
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
  memory->grow(npartner, nmax, "pfsph:npartner");
  if (maxpartner > 0) {
    memory->grow(partner, nmax, maxpartner, "pfsph:partner");
    memory->grow(pcode, nmax, maxpartner, "pfsph:pcode");
    memory->grow(bondA, nmax, maxpartner * na, "pfsph:bondA");
    memory->grow(bondB, nmax, maxpartner * nb, "pfsph:bondB");
    memory->grow(bondC, nmax, maxpartner * nc, "pfsph:bondC");
    if (nmax > 0) {
      advise_huge_pages(bondA[0], (size_t) nmax * maxpartner * na * sizeof(double));
      advise_huge_pages(bondB[0], (size_t) nmax * maxpartner * nb * sizeof(double));
      advise_huge_pages(bondC[0], (size_t) nmax * maxpartner * nc * sizeof(double));
    }
    memory->grow(plocal, nmax, maxpartner, "pfsph:plocal");
  }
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
  npartner[j] = npartner[i];
  const int np = npartner[i];
  if (np > 0) {
    memcpy(partner[j], partner[i], np * sizeof(tagint));
    memcpy(pcode[j], pcode[i], np * sizeof(int));
    memcpy(plocal[j], plocal[i], np * sizeof(int));
    memcpy(bondA[j], bondA[i], (size_t) np * na * sizeof(double));
    memcpy(bondB[j], bondB[i], (size_t) np * nb * sizeof(double));
    memcpy(bondC[j], bondC[i], (size_t) np * nc * sizeof(double));
  }
}

/* ----------------------------------------------------------------------
   one bond in the canonical order of bond_width() <-> the three storage blocks
------------------------------------------------------------------------- */

void FixPfsphState::get_bond(int i, int k, double *c) const
{
  const int D = dim;
  const double *a = &bondA[i][k * na], *b = &bondB[i][k * nb], *x = &bondC[i][k * nc];
  for (int d = 0; d < D; d++) {
    c[d] = a[d];
    c[D + d] = b[d];
    c[2 * D + 3 + d] = x[1 + d];
  }
  c[2 * D] = a[D];
  c[2 * D + 1] = b[D];
  c[2 * D + 2] = x[0];
}

void FixPfsphState::set_bond(int i, int k, const double *c)
{
  const int D = dim;
  double *a = &bondA[i][k * na], *b = &bondB[i][k * nb], *x = &bondC[i][k * nc];
  for (int d = 0; d < D; d++) {
    a[d] = c[d];
    b[d] = c[D + d];
    x[1 + d] = c[2 * D + 3 + d];
  }
  a[D] = c[2 * D];
  b[D] = c[2 * D + 1];
  x[0] = c[2 * D + 2];
}

/* ----------------------------------------------------------------------
   a particle created after this fix exists starts undeformed at its position
------------------------------------------------------------------------- */

void FixPfsphState::set_arrays(int i)
{
  init_atom(i);
}

/* ---------------------------------------------------------------------- */

int FixPfsphState::pack_exchange(int i, double *buf)
{
  int m = 0;
  for (int a = 0; a < 3; a++) buf[m++] = X0[i][a];
  buf[m++] = vol[i];
  for (int a = 0; a < 9; a++) buf[m++] = F[i][a];
  for (int a = 0; a < 3; a++) buf[m++] = vn[i][a];
  for (int a = 0; a < 9; a++) buf[m++] = Fn[i][a];
  const int np = npartner[i];
  buf[m++] = ubuf(np).d;
  for (int k = 0; k < np; k++) {
    buf[m++] = ubuf(partner[i][k]).d;
    buf[m++] = ubuf(pcode[i][k]).d;
    get_bond(i, k, &buf[m]);
    m += nbv;
  }
  return m;
}

/* ---------------------------------------------------------------------- */

int FixPfsphState::unpack_exchange(int nlocal, double *buf)
{
  int m = 0;
  for (int a = 0; a < 3; a++) X0[nlocal][a] = buf[m++];
  vol[nlocal] = buf[m++];
  for (int a = 0; a < 9; a++) F[nlocal][a] = buf[m++];
  for (int a = 0; a < 3; a++) vn[nlocal][a] = buf[m++];
  for (int a = 0; a < 9; a++) Fn[nlocal][a] = buf[m++];
  const int np = (int) ubuf(buf[m++]).i;
  npartner[nlocal] = np;
  for (int k = 0; k < np; k++) {
    partner[nlocal][k] = (tagint) ubuf(buf[m++]).i;
    pcode[nlocal][k] = (int) ubuf(buf[m++]).i;
    set_bond(nlocal, k, &buf[m]);
    m += nbv;
    plocal[nlocal][k] = -1;
  }
  for (int a = 0; a < 9; a++) dF[nlocal][a] = 0.0;
  return m;
}

/* ----------------------------------------------------------------------
   restart record per particle: [count] X0 vol F npartner {tag code bond...}
   (vn, Fn and dF are stage scratch: a restart is written between steps)
------------------------------------------------------------------------- */

int FixPfsphState::pack_restart(int i, double *buf)
{
  int m = 1;
  for (int a = 0; a < 3; a++) buf[m++] = X0[i][a];
  buf[m++] = vol[i];
  for (int a = 0; a < 9; a++) buf[m++] = F[i][a];
  const int np = npartner[i];
  buf[m++] = ubuf(np).d;
  for (int k = 0; k < np; k++) {
    buf[m++] = ubuf(partner[i][k]).d;
    buf[m++] = ubuf(pcode[i][k]).d;
    get_bond(i, k, &buf[m]);
    m += nbv;
  }
  // other fixes skip this record by its leading count
  buf[0] = m;
  return m;
}

/* ---------------------------------------------------------------------- */

void FixPfsphState::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  const int count = static_cast<int>(extra[nlocal][m]);
  const int start = m;
  m++;
  double *buf = extra[nlocal];
  for (int a = 0; a < 3; a++) X0[nlocal][a] = buf[m++];
  vol[nlocal] = buf[m++];
  for (int a = 0; a < 9; a++) F[nlocal][a] = buf[m++];
  const int np = (int) ubuf(buf[m++]).i;
  if (np > maxpartner)
    error->one(FLERR, "fix PFSPH_STATE: restart record of particle {} has {} partners, more than "
               "the {} of the restart header", atom->tag[nlocal], np, maxpartner);
  npartner[nlocal] = np;
  for (int k = 0; k < np; k++) {
    partner[nlocal][k] = (tagint) ubuf(buf[m++]).i;
    pcode[nlocal][k] = (int) ubuf(buf[m++]).i;
    set_bond(nlocal, k, &buf[m]);
    m += nbv;
    plocal[nlocal][k] = -1;
  }
  if (m - start != count)
    error->one(FLERR, "fix PFSPH_STATE: corrupt restart record of particle {} ({} values, expected {})",
               atom->tag[nlocal], m - start, count);
  for (int a = 0; a < 3; a++) vn[nlocal][a] = atom->v[nlocal][a];
  for (int a = 0; a < 9; a++) {
    Fn[nlocal][a] = F[nlocal][a];
    dF[nlocal][a] = 0.0;
  }
}

/* ---------------------------------------------------------------------- */

int FixPfsphState::size_restart(int i)
{
  return 1 + 3 + 1 + 9 + 1 + npartner[i] * (2 + nbv);
}

int FixPfsphState::maxsize_restart()
{
  return 1 + 3 + 1 + 9 + 1 + maxpartner * (2 + nbv);
}

/* ----------------------------------------------------------------------
   global restart record: what the bonds were built with
------------------------------------------------------------------------- */

void FixPfsphState::write_restart(FILE *fp)
{
  std::vector<double> list = {(double) built, (double) dim, (double) maxpartner, (double) nbv, h_built,
                              (double) natoms_built, pressure_peak, (double) planes.size()};
  for (auto &p : planes) list.insert(list.end(), p.begin(), p.end());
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
  allocate_bonds(maxp, dim_r > 0 ? dim_r : 3);
  built = (int) list[0];
  h_built = list[4];
  natoms_built = (bigint) list[5];
  pressure_peak = list[6];
  planes.clear();
  const int nplanes = (int) list[7];
  for (int p = 0; p < nplanes; p++) planes.push_back({list[8 + 3 * p], list[9 + 3 * p], list[10 + 3 * p]});
  if (nbv != (int) list[3] && built)
    error->all(FLERR, "fix PFSPH_STATE: restart file has {} values per bond, expected {}",
               (int) list[3], nbv);
  for (int i = 0; i < atom->nlocal; i++) npartner[i] = 0;
}

/* ---------------------------------------------------------------------- */

double FixPfsphState::memory_usage()
{
  const double nmax = atom->nmax;
  double bytes = nmax * (3 + 1 + 9 + 3 + 9 + 9) * sizeof(double);
  bytes += nmax * sizeof(int);
  bytes += nmax * maxpartner * (sizeof(tagint) + 2 * sizeof(int) + nbv * sizeof(double));
  return bytes;
}
