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
      error->all(FLERR, "compute pfsph/atom: unknown keyword {}", k);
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
  state = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
}

void ComputePfsphAtom::compute_peratom()
{
  invoked_peratom = update->ntimestep;
  if (!state) state = dynamic_cast<FixPfsphState *>(modify->get_fix_by_id("PFSPH_STATE"));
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
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const int D = pair->dim;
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
  using Row3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  for (int i = 0; i < nlocal; i++) {
    double *out = size_peratom_cols ? arr[i] : &vec[i];
    if (!(mask[i] & groupbit)) {
      for (size_t c = 0; c < cols.size(); c++) out[c] = 0.0;
      continue;
    }
    const pfsph::Material &m = pair->material(atom->type[i]);
    const Row3 F3 = Eigen::Map<const Row3>(state->F[i]);
    // stresses of the model dimension, embedded in 3x3
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero(), sigma = Eigen::Matrix3d::Zero();
    double J = 1.0, psi = 0.0, press = 0.0;
    if (D == 1) {
      const Eigen::Matrix<double, 1, 1> F1 = F3.topLeftCorner<1, 1>();
      J = F1(0, 0);
      P(0, 0) = m.pk1<1>(F1)(0, 0);
      psi = m.energy<1>(F1);
      press = m.pressure<1>(F1);
      if (m.model() == pfsph::Material::NEOHOOKEAN) {
        const Eigen::Matrix3d F = F3;
        P = m.pk1<3>(F);
      }
    } else if (D == 2) {
      const Eigen::Matrix2d F2 = F3.topLeftCorner<2, 2>();
      J = F2.determinant();
      const Eigen::Matrix3d F = F3;
      P = m.pk1<3>(F);    // plane strain: the 3D stress of the embedded F, with sigma_33
      psi = m.energy<2>(F2);
      press = m.pressure<2>(F2);
    } else {
      const Eigen::Matrix3d F = F3;
      J = F.determinant();
      P = m.pk1<3>(F);
      psi = m.energy<3>(F);
      press = m.pressure<3>(F);
    }
    const Eigen::Matrix3d F = F3;
    sigma = (J > 0.0) ? Eigen::Matrix3d(P * F.transpose() / J) : Eigen::Matrix3d::Zero();
    const Eigen::Matrix3d dev = sigma - sigma.trace() / 3.0 * Eigen::Matrix3d::Identity();
    const double vm = std::sqrt(1.5 * dev.squaredNorm());
    for (size_t c = 0; c < cols.size(); c++) {
      const Column &col = cols[c];
      double val = 0.0;
      switch (col.kind) {
        case PRESSURE: val = press; break;
        case JAC: val = J; break;
        case VONMISES: val = vm; break;
        case ENERGY: val = psi; break;
        case VOL: val = state->vol[i]; break;
        case DISP: val = atom->x[i][col.index] - state->X0[i][col.index]; break;
        case REF: val = state->X0[i][col.index]; break;
        case FCOMP: val = state->F[i][col.index]; break;
        case PCOMP: val = P(col.index / 3, col.index % 3); break;
        case NPARTNER: val = state->npartner[i]; break;
        case HOURGLASS: val = det[i][1]; break;
        case PSMOOTH: val = det[i][0]; break;
        case SENSOR: val = pair->switch_of(i); break;
        case BONDHASH: {
          // order-sensitive hash of the (partner tag, image code) list, exact in a double
          uint64_t hsh = 1469598103934665603ULL;
          for (int k = 0; k < state->npartner[i]; k++) {
            hsh = (hsh ^ (uint64_t) state->partner[i][k]) * 1099511628211ULL;
            hsh = (hsh ^ (uint64_t) state->pcode[i][k]) * 1099511628211ULL;
          }
          val = (double) (hsh >> 11);
          break;
        }
      }
      out[c] = val;
    }
  }
}

double ComputePfsphAtom::memory_usage()
{
  return (double) nmax * std::max<size_t>(1, cols.size()) * sizeof(double);
}
