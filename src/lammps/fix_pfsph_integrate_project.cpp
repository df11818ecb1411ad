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
  if (projection_sums.n() != nsum) projection_sums = pfsph::ExactSum(nsum);
  const int nth = pair->nthreads();
  // the lever arms from the unwrapped positions (a body moving across a periodic face stays whole)
  // (only the body's own axes: a 2D box is always periodic in z)
  const bool periodic = domain->xperiodic || (D > 1 && domain->yperiodic) || (D > 2 && domain->zperiodic);
  const int *type = atom->type;
  // without a body force the terms need no mass (fused(-m, 0, f) is f for m = 0 as for any m),
  // except rk3's last stage, whose torque target is the momentum's
  const bool has_body = body[0] != 0.0 || body[1] != 0.0 || body[2] != 0.0;
  const double *rho0 = pair->rho0_by_type().data();
  double **vst = vstage;
  double **lv = lever;
  // the terms of particles i0 .. i0 + nb - 1 into the block's columns, one loop for each kind of
  // lever arm (P: unwrapped positions, MODE: AT_X, RK2_END or RK3_LAST), so that none of these
  // tests, nor the call that unwraps, sits in the loops that do not need it
  auto fill = [=](auto p_c, auto mode_c, int i0, int nb, double *cols) {
    constexpr bool P = decltype(p_c)::value;
    constexpr int MODE = decltype(mode_c)::value;
    for (int j = 0; j < nb; j++) {
      const int i = i0 + j;
      const double m = (has_body || MODE == RK3_LAST) ? vol[i] * rho0[type[i]] : 0.0;
      if constexpr (D == 1) {    // the force only, in every mode (no lever arm: the torque has no meaning)
        cols[j] = pr::fused(-m, body[0], f[i][0]);    // terms_at's, for dim 1
      } else {
        double xu[3];
        if constexpr (P) state->unwrapped(i, xu);
        const double *xi = P ? xu : x[i];
        double term[pr::kTerms];
        if constexpr (MODE == RK3_LAST)
          pr::rk3_last_stage_terms(D, vol[i], m, xi, v[i], vn[i], vst[i], f[i], body, 2.0 * half_dt, lv[i], term);
        else pr::particle_terms(D, vol[i], m, xi, v[i], vn[i], f[i], body, MODE == RK2_END, half_dt, lv[i], term);
        for (int k = 0; k < nsum; k++) cols[kBlock * k + j] = term[k + 1];
      }
    }
  };
  using yes = std::true_type;
  using no = std::false_type;
  using at_x = std::integral_constant<int, AT_X>;
  using rk2_end = std::integral_constant<int, RK2_END>;
  using rk3_last = std::integral_constant<int, RK3_LAST>;
  pfsph::ExactSum &sums_of = projection_sums;
  sums_of.start(nth);
  over_particles(nlocal, nth, [=, &sums_of](int t, int lo, int hi) {
    double cols[nsum * kBlock];    // this block's terms, one column per sum
    for (int b0 = lo; b0 < hi; b0 += kBlock) {
      const int nb = std::min(kBlock, hi - b0);
      if (periodic) {
        if (mode == RK3_LAST) fill(yes(), rk3_last(), b0, nb, cols);
        else if (mode == RK2_END) fill(yes(), rk2_end(), b0, nb, cols);
        else fill(yes(), at_x(), b0, nb, cols);
      } else {
        if (mode == RK3_LAST) fill(no(), rk3_last(), b0, nb, cols);
        else if (mode == RK2_END) fill(no(), rk2_end(), b0, nb, cols);
        else fill(no(), at_x(), b0, nb, cols);
      }
      sums_of.add_block(cols, kBlock, nb, t);
    }
  });
  if (!have_volume_sum_) {
    pfsph::ExactSum vsum(1);
    vsum.add_all(vol, nlocal, nth);
    int64_t all_limbs[pfsph::ExactSum::kLimbs];
    MPI_Allreduce(vsum.limbs(), all_limbs, pfsph::ExactSum::kLimbs, MPI_INT64_T, MPI_SUM, world);
    vsum.finish(all_limbs, &volume_sum_);
    have_volume_sum_ = true;
  }
  const int64_t *limbs = projection_sums.limbs();
  limb_sums.resize(projection_sums.size());
  MPI_Allreduce(limbs, limb_sums.data(), (int) limb_sums.size(), MPI_INT64_T, MPI_SUM, world);
  double sums[pr::kTerms] = {};
  sums[0] = volume_sum_;
  projection_sums.finish(limb_sums.data(), sums + 1);
  Eigen::Vector3d lam, beta;
  pr::solve(D, sums, lam, beta);
  // the work rate of the correction (a diagnostic of the energy balance; threads may change
  // its last bits, never the trajectory)
  double tp_few[8] = {};    // (no allocation per call for the usual thread counts)
  std::vector<double> tp_many(nth > 8 ? nth : 0, 0.0);
  double *tp = nth > 8 ? tp_many.data() : tp_few;
  // (in 1D, correct()'s lambda x xhat + beta with the lever arm (x, 0, 0) and lambda = 0 is one
  // number for all particles)
  const double zero[3] = {0.0, 0.0, 0.0};
  const double c1d = pr::fused(lam[1], zero[2], -pr::rounded(lam[2] * zero[1])) + beta[0];
  over_particles(nlocal, nth, [=](int t, int lo, int hi) {
    // the correction of one particle, returning its power v . (its change of f)
    auto one = [&](int i) {
      double *fi = f[i];
      const double before[3] = {fi[0], fi[1], fi[2]};
      if constexpr (D == 1) fi[0] = pr::fused(vol[i], c1d, fi[0]);
      else pr::correct(D, vol[i], lv[i], lam, beta, fi);
      const double *vi = v[i];
      double q = vi[0] * (fi[0] - before[0]);
      for (int a = 1; a < D; a++) q += vi[a] * (fi[a] - before[a]);
      return q;
    };
    // the power in two partial sums (pairs of particles): one sum carried through every
    // particle would make the loop wait on its additions
    double p0 = 0.0, p1 = 0.0;
    int i = lo;
    for (; i + 1 < hi; i += 2) {
      p0 += one(i);
      p1 += one(i + 1);
    }
    if (i < hi) p0 += one(i);
    tp[t] = p0 + p1;
  });
  double p = 0.0;
  for (int t = 0; t < std::max(nth, 1); t++) p += tp[t];
  proj_power_ = p;
}

template void FixPfsphIntegrate::project_t<1>(int);
template void FixPfsphIntegrate::project_t<2>(int);
template void FixPfsphIntegrate::project_t<3>(int);
