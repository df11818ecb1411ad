/* pfsph -- pair_style pfsph: the per-particle detectors (docs/theory.md (66)-(69)) and the
 * spectral estimates behind the stability limits of fix pfsph/integrate (docs/theory.md §8). */
#include "pair_pfsph.h"

#include "fix_pfsph_state.h"

#include "detectors.h"
#include "evaluation.h"
#include "exact_sum.h"
#include "kernel.h"
#include "operators.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "update.h"

#include <cmath>
#include <cstdint>
#include <cstring>

using namespace LAMMPS_NS;
using pfsph::Mat;
namespace layout = pfsph::layout;
using Comm_ = pfsph::layout::Comm;

/* ----------------------------------------------------------------------
   the internal virial of the body, sum_a x_a (x) f_a = -sum_a V_a J_a sigma_a = -sum_a V_a P_a F_a^T
   (the Kirchhoff stress; a traction-free body's forces have it, docs/pair_pfsph.md), rank-local,
   in LAMMPS's order xx yy zz xy xz yz (a 2D body has none out of its plane: LAMMPS reads xx yy xy)
------------------------------------------------------------------------- */

void PairPfsph::tally_virial()
{
  if (dim_ == 1) tally_virial_t<1>();
  else if (dim_ == 2) tally_virial_t<2>();
  else tally_virial_t<3>();
}

template <int D> void PairPfsph::tally_virial_t()
{
  double **F = state_->defgrad();
  const double *vol = state_->volume();
  const double *share = state_->energy_shares();
  const int *type = atom->type;
  constexpr int kRow[6] = {0, 1, 2, 0, 0, 1}, kCol[6] = {0, 1, 2, 1, 2, 2};
  double w[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < atom->nlocal; i++) {
    const Mat<D> Fi = pfsph::load_F<D>(F[i]);
    if (!(Fi.determinant() > 0.0)) continue;    // (an inverted particle stops the run anyway)
    const Mat<D> tau = mat_[type[i]].pk1<D>(Fi) * Fi.transpose();
    const double s = (share ? share[i] : 1.0) * vol[i];
    for (int k = 0; k < 6; k++)
      if (kRow[k] < D && kCol[k] < D) w[k] -= s * tau(kRow[k], kCol[k]);
  }
  for (int k = 0; k < 6; k++) virial[k] = w[k];
}

/* ----------------------------------------------------------------------
   detectors (docs/theory.md (66)-(69)) of the owned particles, from the current state:
   out[i] = {Shepard average of the pressure, hourglass error, pressure}
------------------------------------------------------------------------- */

void PairPfsph::detectors(double **out)
{
  require_bonds("the detectors");
  // between runs, after a command that moved particles between processors or rebuilt the
  // ghosts, the bonds' partner indices and LAMMPS's ghost lists are those of the last run
  state_->check_count();
  int stale = state_->partners_current() ? 0 : 1, any = 0;
  MPI_Allreduce(&stale, &any, 1, MPI_INT, MPI_MAX, world);
  if (any)
    error->all(FLERR, "pair pfsph: the detectors (compute pfsph/atom hourglass or psmooth, compute pfsph/global "
                      "elements 11-14) need the ghost particles of the current step, and particles were moved "
                      "between processors or the ghosts rebuilt since the last run (displace_atoms, balance, "
                      "change_box, write_restart, ...): do 'run 0 post no' before evaluating them, or give the "
                      "compute 'detectors no'");
  if (dim_ == 1) detectors_t<1>(out);
  else if (dim_ == 2) detectors_t<2>(out);
  else detectors_t<3>(out);
}

template <int D> void PairPfsph::detectors_t(double **out)
{
  const int nlocal = atom->nlocal;
  double **F = state_->defgrad();
  const int nth = nthreads_;
  PFSPH_PARALLEL_FOR
  for (int i = 0; i < nlocal; i++) {
    state_->displacement(i, uvec[i]);
    pv[layout::kStrideV * i + layout::kSlotPressure] = mat_[atom->type[i]].pressure<D>(pfsph::load_F<D>(F[i]));
  }
  forward(Comm_::DISPLACEMENT_PRESSURE);
  pfsph::detectors::per_particle<D>(nlocal, pfsph::WendlandC2(D, h_), state_->bonds(), state_->images(),
                                    state_->volume(), F, uvec, pv, out, nthreads_);
}

/* ----------------------------------------------------------------------
   spectral estimates behind the stability limits (docs/theory.md §8): the largest angular
   frequency of the undamped elastic operator linearised about the reference configuration, and
   the largest damping rate of D4 per unit kappa4.  Power iterations with the mass-weighted
   Rayleigh quotient from a start vector fixed by each particle's reference lattice index,
   (X0 - the body's lowest X0) / dx rounded: not the atom IDs, which create_atoms numbers by the
   decomposition, and not the bits of X0 (40 iterations converge to about 1 %, so a start vector
   that changed with the last bit of a position, as LAMMPS's shift balancer or a translation by
   1e-15 change it, moved the limits by up to 1 % and could flip the choice of kappa4 or dt).
   The global sums are exact, so the numbers are the same on any number of ranks.  Computed once
   (the reference operators are fixed) and again only after the materials change.
------------------------------------------------------------------------- */

namespace {
constexpr int kPowerIterations = 40;
// the strain amplitude of the probe deformation: small enough for the linear response
constexpr double kProbeStrain = 1.0e-6;

// a deterministic start value in [-1, 1] from a particle's reference lattice index (X0 - lo) / dx,
// rounded, and a component
double start_value(const double *X0, const double *lo, double dx, int a)
{
  uint64_t x = (uint64_t) (a + 1) * 0xBF58476D1CE4E5B9ULL;
  for (int c = 0; c < 3; c++) {
    const uint64_t k = (uint64_t) std::llround((X0[c] - lo[c]) / dx);
    x = (x ^ k) * 0x9E3779B97F4A7C15ULL;
    x ^= x >> 32;
  }
  x ^= x >> 31;
  x *= 0x94D049BB133111EBULL;
  x ^= x >> 29;
  return (double) (x >> 11) / (double) (1ULL << 52) - 1.0;
}
}    // namespace

PairPfsph::Spectrum PairPfsph::spectrum(const double *body, int nbodies)
{
  require_bonds("the stability estimate");
  if (!body) nbodies = 1;
  if (!spectrum_ready_ || spectrum_bodies_ != nbodies) {
    const bool img = state_->images().any();
    if (dim_ == 1) spectrum_ = img ? spectrum_t<1, true>(body, nbodies) : spectrum_t<1, false>(body, nbodies);
    else if (dim_ == 2) spectrum_ = img ? spectrum_t<2, true>(body, nbodies) : spectrum_t<2, false>(body, nbodies);
    else spectrum_ = img ? spectrum_t<3, true>(body, nbodies) : spectrum_t<3, false>(body, nbodies);
    spectrum_ready_ = true;
    spectrum_bodies_ = nbodies;
  }
  return spectrum_;
}

/* each body's power iteration apart (no bond joins two bodies, so the operators are blocks of
   one body each): its own start vector, normalisation and Rayleigh quotient, so that a body's
   estimate does not depend on the others (a body far away would otherwise move it by mixing into
   the unconverged iterate); the largest over the bodies is the scene's */
template <int D, bool IMG> PairPfsph::Spectrum PairPfsph::spectrum_t(const double *body, int nbodies)
{
  const int nlocal = atom->nlocal;
  double **F = state_->defgrad();
  double **f = atom->f;
  const double *vol = state_->volume();
  // F and f are kept in the Runge-Kutta backup arrays of the state, which hold nothing between
  // steps (every stage that reads them follows the first stage that writes them) and are free at
  // the set-up that asks for this estimate: no copy of the whole state at its peak memory
  double *keepF = state_->F_backup()[0], *keepf = state_->v_backup()[0];
  if (nlocal) {
    std::copy(F[0], F[0] + 9 * (size_t) nlocal, keepF);
    std::copy(f[0], f[0] + 3 * (size_t) nlocal, keepf);
  }
  std::vector<double> u(3 * (size_t) std::max(nlocal, 1), 0.0), ku(u.size(), 0.0);
  auto mass = [&](int i) { return vol[i] * mat_[atom->type[i]].rho0(); };
  auto body_of = [&](int i) { return body ? (int) body[i] : 0; };
  // the owned particles grouped by body
  std::vector<int> order(nlocal), start(nbodies + 1, 0);
  for (int i = 0; i < nlocal; i++) start[body_of(i) + 1]++;
  for (int b = 0; b < nbodies; b++) start[b + 1] += start[b];
  {
    std::vector<int> at(start.begin(), start.end() - 1);
    for (int i = 0; i < nlocal; i++) order[at[body_of(i)]++] = i;
  }
  std::vector<pfsph::ExactSum> sums(nbodies, pfsph::ExactSum(2));
  std::vector<double> terms(2 * (size_t) std::max(nlocal, 1));
  std::vector<int64_t> mine, all;
  // <u, u>_M and <u, Ku>_M of each body (one reduction for all)
  auto rayleigh = [&](std::vector<double> &uu, std::vector<double> &uku) {
    for (int b = 0; b < nbodies; b++) {
      const int n = start[b + 1] - start[b];
      for (int k = 0; k < n; k++) {
        const int i = order[start[b] + k];
        double x = 0.0, y = 0.0;
        for (int c = 0; c < D; c++) {
          x += mass(i) * u[3 * i + c] * u[3 * i + c];
          y += mass(i) * u[3 * i + c] * ku[3 * i + c];
        }
        terms[2 * k] = x;
        terms[2 * k + 1] = y;
      }
      sums[b].add_all(terms.data(), n, 1);
    }
    const size_t width = sums[0].size();
    mine.resize(width * nbodies);
    all.resize(width * nbodies);
    for (int b = 0; b < nbodies; b++) std::copy(sums[b].limbs(), sums[b].limbs() + width, mine.begin() + width * b);
    MPI_Allreduce(mine.data(), all.data(), (int) all.size(), MPI_INT64_T, MPI_SUM, world);
    uu.resize(nbodies);
    uku.resize(nbodies);
    for (int b = 0; b < nbodies; b++) {
      double out[2];
      sums[b].finish(all.data() + width * b, out);
      uu[b] = out[0];
      uku[b] = out[1];
    }
  };
  pfsph::Evaluation ev = evaluation();
  const double zero[3] = {0.0, 0.0, 0.0};
  ev.body = zero;
  ev.power = nullptr;
  ev.want_dF = false;
  // each body's mass, for a probe displacement of kProbeStrain dx rms
  for (int i = 0; i < nlocal; i++) {
    for (int c = 0; c < D; c++) u[3 * i + c] = 1.0;
  }
  std::vector<double> mtot, uu, uku;
  rayleigh(mtot, uku);
  for (auto &m : mtot) m /= D;
  // each body's origin of the lattice indices of its start vector
  double **X0 = state_->x0();
  std::vector<double> lo(3 * (size_t) nbodies, 1.0e300), lo_all(lo.size());
  for (int i = 0; i < nlocal; i++)
    for (int a = 0; a < 3; a++) lo[3 * body_of(i) + a] = std::min(lo[3 * body_of(i) + a], X0[i][a]);
  MPI_Allreduce(lo.data(), lo_all.data(), (int) lo.size(), MPI_DOUBLE, MPI_MIN, world);
  Spectrum sp;
  for (int op = 0; op < 2; op++) {
    for (int i = 0; i < nlocal; i++)
      for (int c = 0; c < D; c++) u[3 * i + c] = start_value(X0[i], &lo_all[3 * body_of(i)], dx_, c);
    double lambda = 0.0;
    for (int it = 0; it < kPowerIterations; it++) {
      ku.assign(ku.size(), 0.0);
      rayleigh(uu, uku);
      // normalise each body: <u, u>_M = 1
      for (int i = 0; i < nlocal; i++) {
        const double scale = 1.0 / std::sqrt(uu[body_of(i)]);
        for (int c = 0; c < 3; c++) u[3 * i + c] *= scale;
      }
      if (op == 0) {
        // K u = -f / (m eps) for the deformation x = X + eps dx u
        for (int i = 0; i < nlocal; i++) {
          const double eps = kProbeStrain * dx_ * std::sqrt(mtot[body_of(i)]);
          for (int c = 0; c < 3; c++) uvec[i][c] = c < D ? eps * u[3 * i + c] : 0.0;
        }
        forward(Comm_::DISPLACEMENT);
        const pfsph::BondStreams b = state_->bonds();
        for (int i = 0; i < nlocal; i++)
          pfsph::store_F<D>(F[i], pfsph::gradient<D, IMG>(i, uvec, b, state_->images(), Mat<D>::Identity()));
        double pmax;
        ev.jst = pfsph::jst::coefficients(pfsph::jst::Settings{}, cmax_, hmin_, update->dt, 0.0);
        ev.template stress_pass<D>(nullptr, pmax);
        forward(Comm_::STRESS_ONLY);
        ev.template flux_pass<D, IMG>();
        for (int i = 0; i < nlocal; i++) {
          const double eps = kProbeStrain * dx_ * std::sqrt(mtot[body_of(i)]);
          for (int c = 0; c < D; c++) ku[3 * i + c] = -f[i][c] / (mass(i) * eps);
        }
      } else {
        // the D4 rate per unit kappa4: -f / m for the velocity u and no stress
        pfsph::jst::Settings d4;
        d4.kappa4 = 1.0;
        ev.jst = pfsph::jst::coefficients(d4, cmax_, hmin_, update->dt, 0.0);
        for (int i = 0; i < nlocal; i++) {
          for (int c = 0; c < 3; c++) pv[layout::kStrideV * i + c] = c < D ? u[3 * i + c] : 0.0;
          for (int c = 0; c < 9; c++) pw[layout::kStrideW * i + c] = 0.0;
        }
        forward(Comm_::VELOCITY_PRESSURE);
        forward(Comm_::STRESS_ONLY);
        ev.template first_pass<D, IMG>();
        forward(Comm_::LAPLACIAN);
        ev.template flux_pass<D, IMG>();
        for (int i = 0; i < nlocal; i++)
          for (int c = 0; c < D; c++) ku[3 * i + c] = -f[i][c] / mass(i);
      }
      rayleigh(uu, uku);
      lambda = *std::max_element(uku.begin(), uku.end());
      u.swap(ku);
    }
    if (op == 0) sp.omega_max = std::sqrt(std::max(lambda, 0.0));
    else sp.d4_rate = std::max(lambda, 0.0);
  }
  if (nlocal) {
    std::copy(keepF, keepF + 9 * (size_t) nlocal, F[0]);
    std::copy(keepf, keepf + 3 * (size_t) nlocal, f[0]);
  }
  return sp;
}
