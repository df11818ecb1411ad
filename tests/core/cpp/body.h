/* pfsph core unit tests -- small bodies built with the core alone: a lattice block, its bonds
 * found by a brute-force search (partners and their mirror images inside the support), the
 * corrections and bond records of src/core/correction.h, and the per-particle fields of an
 * evaluation.  Every particle is owned: a partner's index addresses its own rows. */
#ifndef PFSPH_TESTS_BODY_H
#define PFSPH_TESTS_BODY_H

#include "correction.h"
#include "evaluation.h"
#include "kernel.h"
#include "layout.h"
#include "material.h"
#include "mirror.h"
#include "operators.h"

#include <algorithm>
#include <array>
#include <random>
#include <vector>

namespace testbody {

// n rows of w doubles, with the row pointers the core's per-atom arrays are
struct Rows {
  int w = 0;
  std::vector<double> data;
  std::vector<double *> ptr;
  Rows() = default;
  Rows(int n, int w_, double fill = 0.0) : w(w_), data((size_t) n * w_, fill), ptr(n)
  {
    for (int i = 0; i < n; i++) ptr[i] = &data[(size_t) i * w];
  }
  Rows(const Rows &o) : w(o.w), data(o.data), ptr(o.ptr.size())
  {
    for (size_t i = 0; i < ptr.size(); i++) ptr[i] = &data[i * w];
  }
  Rows &operator=(const Rows &o)
  {
    w = o.w;
    data = o.data;
    ptr.resize(o.ptr.size());
    for (size_t i = 0; i < ptr.size(); i++) ptr[i] = &data[i * w];
    return *this;
  }
  double *operator[](int i) { return ptr[i]; }
  const double *operator[](int i) const { return ptr[i]; }
  double *const *p() { return ptr.data(); }
};

template <int D> struct Body {
  int n = 0;
  double dx = 0.0, h = 0.0;
  Rows X;                   // reference positions (rows of 3)
  std::vector<double> V;    // volumes
  pfsph::MirrorImages img;
  std::vector<pfsph::Correction<D>> corr;
  std::vector<int> npart;
  std::vector<std::vector<int>> plocal, pcode;
  std::vector<std::vector<double>> A, B, C;
  std::vector<int *> pl, pc;
  std::vector<double *> Ap, Bp, Cp;

  pfsph::BondStreams streams()
  {
    pfsph::BondStreams b;
    b.npartner = npart.data();
    b.plocal = pl.data();
    b.pcode = pc.data();
    b.A = Ap.data();
    b.B = Bp.data();
    b.C = Cp.data();
    b.na = b.nb = b.nc = pfsph::layout::stream_width(D);
    return b;
  }
  // the canonical record of bond k of particle i
  std::vector<double> record(int i, int k) const
  {
    const int w = pfsph::layout::stream_width(D);
    std::vector<double> c(pfsph::layout::bond_width(D));
    pfsph::layout::join_bond(D, &A[i][k * w], &B[i][k * w], &C[i][k * w], c.data());
    return c;
  }
  pfsph::Vec<D> pos(int i) const { return pfsph::vec_of<D>(X[i]); }
};

// a block of counts[0] x counts[1] x counts[2] particles (the first D counts) at origin + i dx,
// with volume dx^D, h = hratio dx, the given correction and mirror planes
template <int D> Body<D> lattice(std::array<int, 3> counts, double dx, double hratio = 1.3, bool mixed = true,
                                 std::vector<pfsph::Plane> planes = {}, std::array<double, 3> origin = {0.0, 0.0, 0.0})
{
  Body<D> b;
  for (int a = D; a < 3; a++) counts[a] = 1;
  b.n = counts[0] * counts[1] * counts[2];
  b.dx = dx;
  b.h = hratio * dx;
  b.X = Rows(b.n, 3);
  b.V.assign(b.n, std::pow(dx, D));
  int m = 0;
  for (int k = 0; k < counts[2]; k++)
    for (int j = 0; j < counts[1]; j++)
      for (int i = 0; i < counts[0]; i++, m++) {
        const int idx[3] = {i, j, k};
        for (int a = 0; a < 3; a++) b.X[m][a] = a < D ? origin[a] + idx[a] * dx : 0.0;
      }
  b.img = pfsph::MirrorImages(planes);
  const pfsph::WendlandC2 kernel(D, b.h);
  const double s2 = kernel.support() * kernel.support();
  const std::vector<int> codes = b.img.codes(D);
  struct Cand {
    int j, code;
  };
  std::vector<std::vector<Cand>> cand(b.n);
  for (int i = 0; i < b.n; i++) {
    for (int j = 0; j < b.n; j++)
      for (int code : codes) {
        if (j == i && code == 0) continue;
        if ((b.img.template position<D>(b.X[j], code) - b.pos(i)).squaredNorm() >= s2) continue;
        if (code != 0 && b.img.template on_reflected_plane<D>(b.X[j], code, 1e-10 * b.h)) continue;
        cand[i].push_back({j, code});
      }
  }
  b.corr.resize(b.n);
  for (int i = 0; i < b.n; i++) {
    std::vector<pfsph::Neighbour<D>> nb;
    for (auto &c : cand[i]) nb.push_back({b.img.template position<D>(b.X[c.j], c.code), b.V[c.j]});
    b.corr[i] = pfsph::correct<D>(kernel, b.pos(i), b.V[i], nb, mixed);
  }
  const int w = pfsph::layout::stream_width(D);
  b.npart.resize(b.n);
  b.plocal.resize(b.n);
  b.pcode.resize(b.n);
  b.A.resize(b.n);
  b.B.resize(b.n);
  b.C.resize(b.n);
  std::vector<double> rec(pfsph::layout::bond_width(D));
  for (int i = 0; i < b.n; i++) {
    const int np = cand[i].size();
    b.npart[i] = np;
    b.A[i].assign((size_t) std::max(np, 1) * w, 0.0);
    b.B[i] = b.A[i];
    b.C[i] = b.A[i];
    for (int k = 0; k < np; k++) {
      const auto &c = cand[i][k];
      pfsph::bond_record<D>(kernel, b.pos(i), b.img.template position<D>(b.X[c.j], c.code), b.V[c.j],
                            b.img.geom(c.code), b.corr[i], b.corr[c.j], rec.data());
      pfsph::layout::split_bond(D, rec.data(), &b.A[i][k * w], &b.B[i][k * w], &b.C[i][k * w]);
      b.plocal[i].push_back(c.j);
      b.pcode[i].push_back(c.code);
    }
    if (np == 0) {
      b.plocal[i].push_back(0);
      b.pcode[i].push_back(0);
    }
  }
  for (int i = 0; i < b.n; i++) {
    b.pl.push_back(b.plocal[i].data());
    b.pc.push_back(b.pcode[i].data());
    b.Ap.push_back(b.A[i].data());
    b.Bp.push_back(b.B[i].data());
    b.Cp.push_back(b.C[i].data());
  }
  return b;
}

// the fields and settings of one evaluation of a body with one material (type 1)
template <int D> struct Fields {
  Body<D> *body;
  std::vector<pfsph::Material> mat;
  std::vector<int> type;
  Rows v, F, dF, f;
  std::vector<double> pv, pw, wf, gvo, bsum;
  double g[3] = {0.0, 0.0, 0.0};

  Fields(Body<D> &b, const pfsph::Material &m) : body(&b), mat(2, m), type(b.n, 1)
  {
    v = Rows(b.n, 3);
    F = Rows(b.n, 9);
    for (int i = 0; i < b.n; i++) F[i][0] = F[i][4] = F[i][8] = 1.0;
    dF = Rows(b.n, 9);
    f = Rows(b.n, 3);
    pv.assign((size_t) b.n * pfsph::layout::kStrideV, 0.0);
    pw.assign((size_t) b.n * pfsph::layout::kStrideW, 0.0);
    wf.assign((size_t) b.n * pfsph::layout::kStrideF, 0.0);
    gvo.assign((size_t) b.n * pfsph::layout::kStrideF, 0.0);
    bsum.assign((size_t) b.n * pfsph::layout::kSumStride, 0.0);
    pfsph::bond_sums<D>(b.n, b.streams(), bsum.data(), 1);
  }

  // one evaluation with the given JST coefficients (kappa4, kappa2, sensor and its form; c_p = the
  // material's, hmin = dx, dt for the D2 cap); returns the number of inverted particles
  int evaluate(double kappa4, double kappa2 = 0.0, double sensor = pfsph::jst::kSensorDefault, double dt = 0.0,
               bool want_dF = true, int form = pfsph::jst::PEAK)
  {
    pfsph::Evaluation ev;
    ev.nlocal = body->n;
    ev.type = type.data();
    ev.vol = body->V.data();
    ev.v = v.p();
    ev.F = F.p();
    ev.dF = dF.p();
    ev.f = f.p();
    ev.mat = mat.data();
    ev.bonds = body->streams();
    ev.images = &body->img;
    ev.bsum = bsum.data();
    ev.pv = pv.data();
    ev.pw = pw.data();
    ev.wf = wf.data();
    ev.gvo = gvo.data();
    ev.body = g;
    ev.want_dF = want_dF;
    double pmax = 0.0;
    const int nbad = ev.template stress_pass<D>(nullptr, pmax);
    pfsph::jst::Settings js;
    js.kappa4 = kappa4;
    js.kappa2 = kappa2;
    js.sensor = sensor;
    js.form = form;
    ev.jst = pfsph::jst::coefficients(js, mat[1].cp(), body->dx, dt, pmax);
    const bool img = body->img.any();
    if (ev.jst.d4() || ev.jst.d2()) img ? ev.template first_pass<D, true>() : ev.template first_pass<D, false>();
    img ? ev.template flux_pass<D, true>() : ev.template flux_pass<D, false>();
    return nbad;
  }
};

// a neo-Hookean and a linear material of moderate stiffness
inline pfsph::Material neohookean(int dim)
{
  return pfsph::Material("neohookean", {{"rho", 1000.0}, {"E", 1.0e6}, {"nu", 0.3}}, dim);
}
inline pfsph::Material linear(int dim)
{
  return pfsph::Material("linear", {{"rho", 1000.0}, {"E", 1.0e6}, {"nu", 0.3}}, dim);
}

}    // namespace testbody
#endif
