/* pfsph -- fix pfsph/integrate: the angular-momentum projection (docs/theory.md (44)-(47)).
 *
 *   f_a += V_a (lambda x xhat_a + beta)
 *
 * with sums that do not depend on the order of the particles (exact, so that the trajectory is
 * bitwise the same on any number of ranks and threads) and one MPI_Allreduce per call.  The lever
 * arm xhat is the current x (AT_X), rk2's end-of-step position x + dt/2 (v - v^n) (RK2_END), or
 * rk3's end-of-step position with the torque target that closes its step (RK3_LAST, (49b)); in a
 * periodic box from the unwrapped positions.  Its cost is two passes over the particles: their
 * terms, summed exactly block by block while the block's columns are in the cache
 * (src/core/exact_sum.h), and the correction. */
#include "fix_pfsph_integrate.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "domain.h"
#include "memory.h"
#include "update.h"

#include <algorithm>
#include <type_traits>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace LAMMPS_NS;

void FixPfsphIntegrate::project(int mode)
{
  proj_power_ = 0.0;
  if (!angmom_) return;
  const double t_start = MPI_Wtime();
  proj_calls_++;
  if (dim_ == 1) project_t<1>(mode);
  else if (dim_ == 2) project_t<2>(mode);
  else project_t<3>(mode);
  proj_seconds_ += MPI_Wtime() - t_start;
}

namespace {
// body(t, lo, hi) for thread t of nth over [0, n) in omp's static split, or called directly on one
template <typename Body> void over_particles(int n, int nth, Body body)
{
  if (nth <= 1) {
    body(0, 0, n);
    return;
  }
#pragma omp parallel num_threads(nth)
  {
#ifdef _OPENMP
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
#else
    const int t = 0, nt = 1;
#endif
    body(t, (int) ((int64_t) n * t / nt), (int) ((int64_t) n * (t + 1) / nt));
  }
}
// particles per block of terms: their columns stay in the first-level cache until summed
constexpr int kBlock = 256;
}    // namespace

template <int D> void FixPfsphIntegrate::project_t(int mode)
{
  namespace pr = pfsph::projection;
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **vn = state->v_backup();
  const double *vol = state->volume();
  const double half_dt = 0.5 * update->dt;
  const double *body = settings_.body;
  if (D > 1 && atom->nmax > nmax_lever) {    // (a 1D body's correction needs no lever arms)
    nmax_lever = atom->nmax;
    memory->destroy(lever);
    memory->create(lever, nmax_lever, 3, "pfsph:lever");
  }
  // only the sums this dimension's solve reads (a 2D or 1D body pays for 7 or 2, not 16); the
  // body's volume (term 0) does not change, so its sum is taken once per run, and the stage sums
  // the other nsum
  constexpr int nused = pr::used_count(D), nsum = nused - 1;
  const int nb_all = nbodies_;
  if ((int) projection_sums.size() != nb_all || projection_sums[0].n() != nsum)
    projection_sums.assign(nb_all, pfsph::ExactSum(nsum));
  // several bodies: each one's particles in turn (order: their local indices, grouped by body)
  if (nb_all > 1) group_by_body();
  const int *order = nb_all > 1 ? body_order_.data() : nullptr;
  const int nth = pair->nthreads();
  // the lever arms from the unwrapped positions (a body moving across a periodic face stays whole)
  // (only the body's own axes: a 2D box is always periodic in z)
  const bool periodic = domain->xperiodic || (D > 1 && domain->yperiodic) || (D > 2 && domain->zperiodic);
  const int *type = atom->type;
  // without a body force the terms need no mass (fused(-m, 0, f) is f for m = 0 as for any m),
  // except rk3's last stage, whose torque target is the momentum's
  const bool has_body = body[0] != 0.0 || body[1] != 0.0 || body[2] != 0.0;
  const double *rho0 = pair->rho0_by_type().data();
  // the per-atom arrays as flat rows of 3 (LAMMPS allocates them contiguous): no row pointer to
  // load per particle (nullptr on a rank without atoms, whose loops run no iteration)
  auto flat = [nlocal](double **a) { return nlocal > 0 && a ? a[0] : nullptr; };
  const double *xf = flat(x), *vf = flat(v), *vnf = flat(vn), *vstf = flat(vstage);
  double *ff = flat(f), *lvf = flat(lever);
  // the lever arms are stored for the correction only where it cannot compute them again as the
  // terms did, from x, v and v^n (which the projection leaves alone): with periodic faces
  // (unwrapped positions) and in rk3's last stage
  const bool recompute = !periodic && (mode == AT_X || mode == RK2_END);
  // the terms of particles i0 .. i0 + nb - 1 into the block's columns, one loop for each kind of
  // lever arm (P: unwrapped positions, MODE: AT_X, RK2_END or RK3_LAST), so that none of these
  // tests, nor the call that unwraps, sits in the loops that do not need it.  pw gathers what the
  // power of the correction needs: sum V v (D) and sum V xhat x v (the torque's components)
  auto fill = [=](auto p_c, auto mode_c, int i0, int nb, double *cols, double *pw) {
    constexpr bool P = decltype(p_c)::value;
    constexpr int MODE = decltype(mode_c)::value;
    constexpr bool store = P || MODE == RK3_LAST;
    // one particle's terms; s: its power sums, sum V v (0-2) and sum V xhat x v (3-5)
    auto one = [&](int j, double *s) __attribute__((always_inline)) {
      const int i = order ? order[i0 + j] : i0 + j;
      const double m = (has_body || MODE == RK3_LAST) ? vol[i] * rho0[type[i]] : 0.0;
      const double *fi = ff + 3 * i, *vi = vf + 3 * i;
      for (int a = 0; a < D; a++) s[a] += vol[i] * vi[a];
      if constexpr (D == 1) {    // the force only, in every mode (no lever arm: the torque has no meaning)
        cols[j] = pr::fused(-m, body[0], fi[0]);    // terms_at's, for dim 1
      } else {
        double xu[3];
        if constexpr (P) state->unwrapped(i, xu);
        const double *xi = P ? xu : xf + 3 * i;
        double term[pr::kTerms], lv[3];
        if constexpr (MODE == RK3_LAST)
          pr::rk3_last_stage_terms(D, vol[i], m, xi, vi, vnf + 3 * i, vstf + 3 * i, fi, body, 2.0 * half_dt, lv, term);
        else pr::particle_terms(D, vol[i], m, xi, vi, vnf + 3 * i, fi, body, MODE == RK2_END, half_dt, lv, term);
        if constexpr (store)
          for (int a = 0; a < D; a++) lvf[3 * i + a] = lv[a];
        for (int k = 0; k < nsum; k++) cols[kBlock * k + j] = term[k + 1];
        s[5] += vol[i] * (lv[0] * vi[1] - lv[1] * vi[0]);
        if constexpr (D == 3) {
          s[3] += vol[i] * (lv[1] * vi[2] - lv[2] * vi[1]);
          s[4] += vol[i] * (lv[2] * vi[0] - lv[0] * vi[2]);
        }
      }
    };
    // (the power sums of even and odd particles apart: one set carried through every particle
    // would make the loop wait on its additions)
    double even[6] = {}, odd[6] = {};
    int j = 0;
    for (; j + 1 < nb; j += 2) {
      one(j, even);
      one(j + 1, odd);
    }
    if (j < nb) one(j, even);
    for (int k = 0; k < 6; k++) pw[k] += even[k] + odd[k];
  };
  using yes = std::true_type;
  using no = std::false_type;
  using at_x = std::integral_constant<int, AT_X>;
  using rk2_end = std::integral_constant<int, RK2_END>;
  using rk3_last = std::integral_constant<int, RK3_LAST>;
  // each thread's power sums, per body (no allocation for the usual thread counts and one body)
  const int nt1 = std::max(nth, 1), npw = 6 * nt1 * nb_all;
  double pw_few[8 * 6] = {};
  std::vector<double> pw_many(npw > 8 * 6 ? npw : 0, 0.0);
  double *pw_all = npw > 8 * 6 ? pw_many.data() : pw_few;
  // body bi's particles: order[first .. first + count) (all particles in local order for one body)
  auto range = [&](int bi, int &first, int &count) {
    first = order ? body_start_[bi] : 0;
    count = order ? body_start_[bi + 1] - first : nlocal;
  };
  for (int bi = 0; bi < nb_all; bi++) {
    pfsph::ExactSum &sums_of = projection_sums[bi];
    sums_of.start(nth);
    int first, count;
    range(bi, first, count);
    double *pw = pw_all + 6 * nt1 * bi;
    over_particles(count, nth, [=, &sums_of](int t, int lo, int hi) {
      double cols[nsum * kBlock];    // this block's terms, one column per sum
      double *mine = pw + 6 * t;
      for (int b0 = first + lo; b0 < first + hi; b0 += kBlock) {
        const int nb = std::min(kBlock, first + hi - b0);
        if (periodic) {
          if (mode == RK3_LAST) fill(yes(), rk3_last(), b0, nb, cols, mine);
          else if (mode == RK2_END) fill(yes(), rk2_end(), b0, nb, cols, mine);
          else fill(yes(), at_x(), b0, nb, cols, mine);
        } else {
          if (mode == RK3_LAST) fill(no(), rk3_last(), b0, nb, cols, mine);
          else if (mode == RK2_END) fill(no(), rk2_end(), b0, nb, cols, mine);
          else fill(no(), at_x(), b0, nb, cols, mine);
        }
        sums_of.add_block(cols, kBlock, nb, t);
      }
    });
  }
  if (!have_volume_sum_) {
    volume_sums_.assign(nb_all, 0.0);
    std::vector<double> vb;
    for (int bi = 0; bi < nb_all; bi++) {
      int first, count;
      range(bi, first, count);
      const double *vv = vol;
      if (order) {
        vb.resize(count);
        for (int k = 0; k < count; k++) vb[k] = vol[order[first + k]];
        vv = vb.data();
      }
      pfsph::ExactSum vsum(1);
      vsum.add_all(vv, count, nth);
      int64_t all_limbs[pfsph::ExactSum::kLimbs];
      MPI_Allreduce(vsum.limbs(), all_limbs, pfsph::ExactSum::kLimbs, MPI_INT64_T, MPI_SUM, world);
      vsum.finish(all_limbs, &volume_sums_[bi]);
    }
    have_volume_sum_ = true;
  }
  // one reduction for all bodies
  const size_t width = projection_sums[0].size();
  limb_sums.resize(width * nb_all);
  if (nb_all == 1) {
    MPI_Allreduce(projection_sums[0].limbs(), limb_sums.data(), (int) width, MPI_INT64_T, MPI_SUM, world);
  } else {
    limb_send.resize(width * nb_all);
    for (int bi = 0; bi < nb_all; bi++) {
      const int64_t *l = projection_sums[bi].limbs();
      std::copy(l, l + width, limb_send.begin() + width * bi);
    }
    MPI_Allreduce(limb_send.data(), limb_sums.data(), (int) (width * nb_all), MPI_INT64_T, MPI_SUM, world);
  }
  // body by body: its multipliers, the correction of its particles, and the work rate of the
  // correction, sum v . V (lambda x xhat + beta) = beta . sum V v + lambda . sum V xhat x v (a
  // diagnostic of the energy balance: the threads may change its last bits, never the trajectory)
  const bool end_of_step = mode == RK2_END;
  double p = 0.0;
  for (int bi = 0; bi < nb_all; bi++) {
    double sums[pr::kTerms] = {};
    sums[0] = volume_sums_[bi];
    projection_sums[bi].finish(limb_sums.data() + width * bi, sums + 1);
    Eigen::Vector3d lam, beta;
    pr::solve(D, sums, lam, beta);
    // (the multipliers as plain numbers: the loop's stores into f could alias an Eigen vector
    // captured by the closure, which would then be read again for every particle; in 1D,
    // correct()'s lambda x xhat + beta with the lever arm (x, 0, 0) and lambda = 0 is one number)
    const pr::Multipliers mu(lam, beta);
    const double zero[3] = {0.0, 0.0, 0.0};
    const double c = pr::fused(lam[1], zero[2], -pr::rounded(lam[2] * zero[1])) + beta[0];
    int first, count;
    range(bi, first, count);
    over_particles(count, nth, [=](int, int lo, int hi) {
      for (int k = first + lo; k < first + hi; k++) {
        const int i = order ? order[k] : k;
        double *fi = ff + 3 * i;
        if constexpr (D == 1) {
          fi[0] = pr::fused(vol[i], c, fi[0]);
        } else if (recompute) {    // the lever arm of the terms (its third component zero in 2D)
          double xh[3];
          pr::lever_arm(D, xf + 3 * i, vf + 3 * i, vnf + 3 * i, end_of_step, half_dt, xh);
          pr::correct(D, vol[i], xh, mu, fi);
        } else {
          const double *li = lvf + 3 * i;
          const double xh[3] = {li[0], li[1], D == 2 ? 0.0 : li[2]};
          pr::correct(D, vol[i], xh, mu, fi);
        }
      }
    });
    for (int t = 0; t < nt1; t++) {
      const double *mine = pw_all + 6 * (nt1 * bi + t);
      if (D == 1) {
        p += c * mine[0];
      } else {
        for (int a = 0; a < D; a++) p += beta[a] * mine[a];
        for (int a = 0; a < 3; a++) p += lam[a] * mine[3 + a];
      }
    }
  }
  proj_power_ = p;
}

template void FixPfsphIntegrate::project_t<1>(int);
template void FixPfsphIntegrate::project_t<2>(int);
template void FixPfsphIntegrate::project_t<3>(int);
