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
  int stale = state_->partners_current() ? 0 : 1, any = 0;
  MPI_Allreduce(&stale, &any, 1, MPI_INT, MPI_MAX, world);
  if (any)
    error->all(FLERR, "pair pfsph: the detectors (compute pfsph/atom hourglass or psmooth, compute pfsph/global "
                      "elements 11-14) need the ghost particles of the current step, and particles were moved "
                      "between processors or the ghosts rebuilt since the last run (displace_atoms, balance, "
                      "change_box, write_restart, ...): do 'run 0 post no' before evaluating them");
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

PairPfsph::Spectrum PairPfsph::spectrum()
{
  require_bonds("the stability estimate");
  if (!spectrum_ready_) {
    const bool img = state_->images().any();
    if (dim_ == 1) spectrum_ = img ? spectrum_t<1, true>() : spectrum_t<1, false>();
    else if (dim_ == 2) spectrum_ = img ? spectrum_t<2, true>() : spectrum_t<2, false>();
    else spectrum_ = img ? spectrum_t<3, true>() : spectrum_t<3, false>();
    spectrum_ready_ = true;
  }
  return spectrum_;
}

template <int D, bool IMG> PairPfsph::Spectrum PairPfsph::spectrum_t()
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
  pfsph::ExactSum sums(2);
  std::vector<double> terms(2 * (size_t) std::max(nlocal, 1));
  // <u, u>_M and <u, Ku>_M over the body
  auto rayleigh = [&](double &uu, double &uku) {
    for (int i = 0; i < nlocal; i++) {
      double a = 0.0, b = 0.0;
      for (int c = 0; c < D; c++) {
        a += mass(i) * u[3 * i + c] * u[3 * i + c];
        b += mass(i) * u[3 * i + c] * ku[3 * i + c];
      }
      terms[2 * i] = a;
      terms[2 * i + 1] = b;
    }
    sums.add_all(terms.data(), nlocal, 1);
    const int64_t *l = sums.limbs();
    std::vector<int64_t> all(sums.size());
    MPI_Allreduce(l, all.data(), (int) all.size(), MPI_INT64_T, MPI_SUM, world);
    double out[2];
    sums.finish(all.data(), out);
    uu = out[0];
    uku = out[1];
  };
  pfsph::Evaluation ev = evaluation();
  const double zero[3] = {0.0, 0.0, 0.0};
  ev.body = zero;
  ev.power = nullptr;
  ev.want_dF = false;
  // the body's mass, for a probe displacement of kProbeStrain dx rms
  for (int i = 0; i < nlocal; i++) {
    for (int c = 0; c < D; c++) u[3 * i + c] = 1.0;
  }
  double mtot, unused;
  rayleigh(mtot, unused);
  mtot /= D;
  // the origin of the lattice indices of the start vector
  double **X0 = state_->x0();
  double lo[3];
  state_->lowest_x0(lo);
  Spectrum sp;
  for (int op = 0; op < 2; op++) {
    for (int i = 0; i < nlocal; i++)
      for (int c = 0; c < D; c++) u[3 * i + c] = start_value(X0[i], lo, dx_, c);
    double lambda = 0.0;
    for (int it = 0; it < kPowerIterations; it++) {
      double uu, uku;
      ku.assign(ku.size(), 0.0);
      rayleigh(uu, uku);
      const double scale = 1.0 / std::sqrt(uu);    // normalise: <u, u>_M = 1
      for (auto &x : u) x *= scale;
      if (op == 0) {
        // K u = -f / (m eps) for the deformation x = X + eps dx u
        const double eps = kProbeStrain * dx_ * std::sqrt(mtot);
        for (int i = 0; i < nlocal; i++)
          for (int c = 0; c < 3; c++) uvec[i][c] = c < D ? eps * u[3 * i + c] : 0.0;
        forward(Comm_::DISPLACEMENT);
        const pfsph::BondStreams b = state_->bonds();
        for (int i = 0; i < nlocal; i++)
          pfsph::store_F<D>(F[i], pfsph::gradient<D, IMG>(i, uvec, b, state_->images(), Mat<D>::Identity()));
        double pmax;
        ev.jst = pfsph::jst::coefficients(pfsph::jst::Settings{}, cmax_, hmin_, update->dt, 0.0);
        ev.template stress_pass<D>(nullptr, pmax);
        forward(Comm_::STRESS_ONLY);
        ev.template flux_pass<D, IMG>();
        for (int i = 0; i < nlocal; i++)
          for (int c = 0; c < D; c++) ku[3 * i + c] = -f[i][c] / (mass(i) * eps);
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
      lambda = uku;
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
