/* pfsph -- pair_style pfsph: the forward communications of the partners' fields (the per-ghost
 * values of every mode, layout::comm_size) and the halo counters of benchmarks/scaling.py. */
#include "pair_pfsph.h"

#include "layout.h"

#include "atom.h"
#include "comm.h"

using namespace LAMMPS_NS;
namespace layout = pfsph::layout;
using Comm_ = pfsph::layout::Comm;

namespace {
// the values of a forward communication: per ghost, count values of base[stride j + a]
struct Segment {
  double *base;
  int stride;
  int count;
};

/* ----------------------------------------------------------------------
   forward communication of the partners' fields: each mode's values per ghost, in the order
   and number of layout::comm_size
------------------------------------------------------------------------- */

struct Segments {
  Segment s[6];
  int n;
};
// d2: D2 is on; dj: the volumetric D4 is on (the pressure and L pi go to the ghosts)
Segments segments(Comm_ mode, int D, bool d2, bool dj, double *pv, double *pw, double *wf, double **uvec, double **v)
{
  const int sv = layout::kStrideV, sw = layout::kStrideW, sf = layout::kStrideF;
  const bool pr = d2 || dj;
  switch (mode) {
    case Comm_::STRESS: return {{{pw, sw, D * D}, {pv, sv, D}, {pv + layout::kSlotPressure, sv, 1}}, pr ? 3 : 2};
    case Comm_::LAPLACIAN: {
      Segments out{{{pw + layout::kSlotW, sw, D}, {pw + layout::kSlotSwitch, sw, 1}, {wf, sf, D * D}}, d2 ? 3 : 1};
      if (dj) out.s[out.n++] = {pw + layout::kSlotLapPressure, sw, 1};
      return out;
    }
    case Comm_::DISPLACEMENT: return {{{uvec[0], 3, D}}, 1};
    case Comm_::VELOCITY: return {{{v[0], 3, D}}, 1};
    case Comm_::DISPLACEMENT_PRESSURE: return {{{uvec[0], 3, D}, {pv + layout::kSlotPressure, sv, 1}}, 2};
    case Comm_::VELOCITY_PRESSURE: return {{{pv, sv, D}, {pv + layout::kSlotPressure, sv, 1}}, pr ? 2 : 1};
    case Comm_::STRESS_ONLY: return {{{pw, sw, D * D}}, 1};
    case Comm_::STRESS_LAPLACIAN: {
      // the two exchanges it replaces, one after the other
      Segments out = segments(Comm_::STRESS_ONLY, D, d2, dj, pv, pw, wf, uvec, v);
      const Segments lap = segments(Comm_::LAPLACIAN, D, d2, dj, pv, pw, wf, uvec, v);
      for (int k = 0; k < lap.n; k++) out.s[out.n++] = lap.s[k];
      return out;
    }
    default: return {{}, 0};
  }
}
}    // namespace

void PairPfsph::forward(Comm_ mode)
{
  comm_mode = mode;
  const int width = layout::comm_size(mode, dim_, dissipation_.kappa2 > 0.0, lap_pressure_sent());
  comm->forward_comm(this, width);
  halo_calls_++;
  halo_values_ += (bigint) width * atom->nghost;
}

int PairPfsph::pack_forward_comm(int n, int *list_, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  const Segments segs =
      segments(comm_mode, dim_, dissipation_.kappa2 > 0.0, lap_pressure_sent(), pv, pw, wf, uvec, atom->v);
  int m = 0;
  for (int ii = 0; ii < n; ii++) {
    const int j = list_[ii];
    for (int k = 0; k < segs.n; k++)
      for (int a = 0; a < segs.s[k].count; a++) buf[m++] = segs.s[k].base[(size_t) segs.s[k].stride * j + a];
  }
  return m;
}

void PairPfsph::unpack_forward_comm(int n, int first, double *buf)
{
  const Segments segs =
      segments(comm_mode, dim_, dissipation_.kappa2 > 0.0, lap_pressure_sent(), pv, pw, wf, uvec, atom->v);
  int m = 0;
  for (int i = first; i < first + n; i++)
    for (int k = 0; k < segs.n; k++)
      for (int a = 0; a < segs.s[k].count; a++) segs.s[k].base[(size_t) segs.s[k].stride * i + a] = buf[m++];
}
