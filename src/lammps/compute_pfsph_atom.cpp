/* pfsph -- compute pfsph/atom, see compute_pfsph_atom.h */
#include "compute_pfsph_atom.h"

#include "fix_pfsph_state.h"
#include "pair_pfsph.h"

#include "atom.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <string>

using namespace LAMMPS_NS;

ComputePfsphAtom::ComputePfsphAtom(LAMMPS *lmp, int narg, char **arg) : Compute(lmp, narg, arg)
{
  if (narg < 4) error->all(FLERR, "compute pfsph/atom: give at least one keyword (pressure J vonmises ...)");
  const char *xyz = "xyz";
  for (int iarg = 3; iarg < narg; iarg++) {
    const std::string k = arg[iarg];
    if (k == "pressure") cols.push_back({PRESSURE, 0});
    else if (k == "J") cols.push_back({JAC, 0});
    else if (k == "vonmises") cols.push_back({VONMISES, 0});
    else if (k == "energy") cols.push_back({ENERGY, 0});
    else if (k == "vol") cols.push_back({VOL, 0});
    else if (k == "npartner") cols.push_back({NPARTNER, 0});
    else if (k == "sensor") cols.push_back({SENSOR, 0});
    else if (k == "theta") cols.push_back({THETA, 0});
    else if (k == "compression") cols.push_back({COMPRESSION, 0});
    else if (k == "hourglass") cols.push_back({HOURGLASS, 0});
    else if (k == "psmooth") cols.push_back({PSMOOTH, 0});
    else if (k == "bondhash") cols.push_back({BONDHASH, 0});
    else if (k.size() == 2 && k[0] == 'd' && std::string(xyz).find(k[1]) != std::string::npos)
      cols.push_back({DISP, (int) std::string(xyz).find(k[1])});
    else if (k.size() == 2 && k[1] == '0' && std::string(xyz).find(k[0]) != std::string::npos)
      cols.push_back({REF, (int) std::string(xyz).find(k[0])});
    else if (k.size() == 3 && (k[0] == 'F' || k[0] == 'P') && std::string(xyz).find(k[1]) != std::string::npos &&
             std::string(xyz).find(k[2]) != std::string::npos) {
      const int idx = 3 * (int) std::string(xyz).find(k[1]) + (int) std::string(xyz).find(k[2]);
      cols.push_back({k[0] == 'F' ? FCOMP : PCOMP, idx});
    } else
      error->all(FLERR,
                 "compute pfsph/atom: unknown keyword {} (pressure J vonmises energy vol dx dy dz x0 y0 z0 Fxx ... "
                 "Fzz Pxx ... Pzz sensor theta compression hourglass psmooth npartner bondhash)",
                 k);
  }
  peratom_flag = 1;
  size_peratom_cols = cols.size() == 1 ? 0 : (int) cols.size();
}

ComputePfsphAtom::~ComputePfsphAtom()
{
  memory->destroy(det);
  memory->destroy(vec);
  memory->destroy(arr);
}

void ComputePfsphAtom::init()
{
  pair = dynamic_cast<PairPfsph *>(force->pair_match("^pfsph", 0));
  if (!pair) error->all(FLERR, "compute pfsph/atom needs pair_style pfsph");
  state = pair->state();
}

namespace {
using Row3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
}

// the stresses and scalars of one particle, of the model dimension embedded in 3x3
struct ComputePfsphAtom::Stress {
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  double J = 1.0, psi = 0.0, pressure = 0.0, vonmises = 0.0;
};

ComputePfsphAtom::Stress ComputePfsphAtom::stress_of(const pfsph::Material &m, const double *Frow, int D)
{
  Stress s;
  const Row3 F3 = Eigen::Map<const Row3>(Frow);
  const Eigen::Matrix3d F = F3;
  if (D == 1) {
    const Eigen::Matrix<double, 1, 1> F1 = F3.topLeftCorner<1, 1>();
    s.J = F1(0, 0);
    s.P(0, 0) = m.pk1<1>(F1)(0, 0);
    s.psi = m.energy<1>(F1);
    s.pressure = m.pressure<1>(F1);
    if (m.model() == pfsph::Material::NEOHOOKEAN) s.P = m.pk1<3>(F);
  } else if (D == 2) {
    const Eigen::Matrix2d F2 = F3.topLeftCorner<2, 2>();
    s.J = F2.determinant();
    s.P = m.pk1<3>(F);    // plane strain: the 3D stress of the embedded F, with sigma_33
    s.psi = m.energy<2>(F2);
    s.pressure = m.pressure<2>(F2);
  } else {
    s.J = F.determinant();
    s.P = m.pk1<3>(F);
    s.psi = m.energy<3>(F);
    s.pressure = m.pressure<3>(F);
  }
  const Eigen::Matrix3d sigma = (s.J > 0.0) ? Eigen::Matrix3d(s.P * F.transpose() / s.J) : Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d dev = sigma - sigma.trace() / 3.0 * Eigen::Matrix3d::Identity();
  s.vonmises = std::sqrt(1.5 * dev.squaredNorm());
  return s;
}

/* ---------------------------------------------------------------------- */

double ComputePfsphAtom::value(const Column &col, int i, const Stress &st) const
{
  switch (col.kind) {
    case PRESSURE: return st.pressure;
    case JAC: return st.J;
    case VONMISES: return st.vonmises;
    case ENERGY: return st.psi;
    case VOL: return state->volume()[i];
    case DISP: {
      double u[3];
      state->displacement(i, u);
      return u[col.index];
    }
    case REF: return state->x0()[i][col.index];
    case FCOMP: return state->defgrad()[i][col.index];
    case PCOMP: return st.P(col.index / 3, col.index % 3);
    case NPARTNER: return state->npartner(i);
    case HOURGLASS: return det[i][1];
    case PSMOOTH: return det[i][0];
    case SENSOR: return pair->switch_of(i);
    case THETA: return pair->theta_of(i);
    case COMPRESSION: return pair->theta_of(i, pfsph::layout::kSlotCompression);
    case BONDHASH: {
      // order-sensitive hash of the (partner tag, image code) list, exact in a double
      uint64_t hsh = 1469598103934665603ULL;
      for (int k = 0; k < state->npartner(i); k++) {
        hsh = (hsh ^ (uint64_t) state->partner(i, k)) * 1099511628211ULL;
        hsh = (hsh ^ (uint64_t) state->image_code(i, k)) * 1099511628211ULL;
      }
      return (double) (hsh >> 11);
    }
  }
  return 0.0;
}

void ComputePfsphAtom::compute_peratom()
{
  invoked_peratom = update->ntimestep;
  if (!state) state = pair->state();
  if (atom->nmax > nmax) {
    nmax = atom->nmax;
    memory->destroy(vec);
    memory->destroy(arr);
    if (size_peratom_cols == 0) {
      memory->create(vec, nmax, "pfsph/atom:vec");
      vector_atom = vec;
    } else {
      memory->create(arr, nmax, size_peratom_cols, "pfsph/atom:arr");
      array_atom = arr;
    }
  }
  bool need_det = false;
  for (auto &c : cols) need_det |= (c.kind == HOURGLASS || c.kind == PSMOOTH);
  if (need_det) {
    if (atom->nmax > nmax_det) {
      nmax_det = atom->nmax;
      memory->destroy(det);
      memory->create(det, nmax_det, 3, "pfsph/atom:det");
    }
    pair->detectors(det);
  }
  const int *mask = atom->mask;
  for (int i = 0; i < atom->nlocal; i++) {
    double *out = size_peratom_cols ? arr[i] : &vec[i];
    if (!(mask[i] & groupbit)) {
      for (size_t c = 0; c < cols.size(); c++) out[c] = 0.0;
      continue;
    }
    const Stress st = stress_of(pair->material(atom->type[i]), state->defgrad()[i], pair->dim());
    for (size_t c = 0; c < cols.size(); c++) out[c] = value(cols[c], i, st);
  }
}

double ComputePfsphAtom::memory_usage()
{
  return (double) nmax * std::max<size_t>(1, cols.size()) * sizeof(double);
}
