/* mirror.h: the image tables of each plane type, images of images across planes of two axes,
 * the errors; and the mirror-image transforms of the bond operators: a quarter body with two
 * symmetry planes has exactly the bonds and operators G_ab, T G_b'a, Lambda_ab, Lambda_b'a, the
 * D2 weight and the bond vector of the full body (docs/theory.md (39)-(41)). */
#include "body.h"
#include "check.h"

#include <map>

using pfsph::MirrorImages;
using pfsph::Plane;

TEST(mirror_tables_of_each_plane_type)
{
  for (int type : {pfsph::SYMMETRIC, pfsph::SKEW}) {
    const MirrorImages img({{1, 0.25, type}});
    CHECK(img.any());
    const int code = 3;    // across the first plane of axis y
    CHECK(img.valid(code) && !img.valid(6) && !img.valid(1));
    const double *s = img.sign(code), *t = img.geom(code);
    for (int a = 0; a < 3; a++) {
      CHECK(t[a] == (a == 1 ? -1.0 : 1.0));
      const double want = type == pfsph::SYMMETRIC ? (a == 1 ? -1.0 : 1.0) : (a == 1 ? 1.0 : -1.0);
      CHECK(s[a] == want);
    }
    CHECK(img.pressure_sign(code) == (type == pfsph::SKEW ? -1.0 : 1.0));
    // X' = T X + o reflects across y = 0.25, and twice is the identity
    const double x[3] = {0.1, 0.4, -0.3};
    const auto X = img.position<3>(x, code);
    CHECK_NEAR(X[0], 0.1, 0.0);
    CHECK_NEAR(X[1], 0.1, 1e-15);
    CHECK_NEAR(X[2], -0.3, 0.0);
    const double xr[3] = {X[0], X[1], X[2]};
    CHECK_NEAR(img.position<3>(xr, code)[1], 0.4, 1e-15);
    const double on[3] = {0.0, 0.25, 0.0};
    CHECK(img.on_reflected_plane<3>(on, code, 1e-12) && !img.on_reflected_plane<3>(x, code, 1e-12));
  }
}

TEST(mirror_images_of_images_and_codes)
{
  // x: two planes; z: one skew plane
  const MirrorImages img({{2, 1.0, pfsph::SKEW}, {0, 1.0, pfsph::SYMMETRIC}, {0, 0.0, pfsph::SYMMETRIC}});
  // sorted by axis, then coordinate
  CHECK(img.planes()[0].axis == 0 && img.planes()[0].coord == 0.0 && img.planes()[1].coord == 1.0);
  // 3 choices on x, 1 on y, 2 on z
  CHECK(img.codes(3).size() == 6 && img.codes(2).size() == 3 && img.codes(1).size() == 3 && img.codes(3)[0] == 0);
  const int code = 2 + 9 * 1;    // across x = 1 and across z = 1
  CHECK(img.valid(code));
  const double *s = img.sign(code);
  // symmetric in x (-, +, +) times skew in z (-, -, +)
  CHECK(s[0] == 1.0 && s[1] == -1.0 && s[2] == 1.0);
  CHECK(img.pressure_sign(code) == -1.0);
  const double x[3] = {0.8, 0.5, 0.9};
  const auto X = img.position<3>(x, code);
  CHECK_NEAR(X[0], 1.2, 1e-15);
  CHECK_NEAR(X[2], 1.1, 1e-15);
}

TEST(mirror_rejects_bad_plane_sets)
{
  CHECK_THROWS(MirrorImages({{0, 0.0, 0}, {0, 1.0, 0}, {0, 2.0, 0}}), "at most two planes per axis, got 3 on axis x");
  CHECK_THROWS(MirrorImages({{1, 0.5, 0}, {1, 0.5, 1}}), "two planes at the same position on axis y");
}

namespace {
// the full body's bond of particle a to the particle at position P
struct FullBonds {
  testbody::Body<2> &full;
  std::map<std::pair<long, long>, int> at;
  explicit FullBonds(testbody::Body<2> &f) : full(f)
  {
    for (int i = 0; i < f.n; i++) at[key(f.X[i][0], f.X[i][1])] = i;
  }
  std::pair<long, long> key(double x, double y) const
  {
    return {std::lround(x / full.dx * 4), std::lround(y / full.dx * 4)};
  }
  int index(double x, double y) const
  {
    auto it = at.find(key(x, y));
    return it == at.end() ? -1 : it->second;
  }
  int bond(int a, int b) const
  {
    for (int k = 0; k < full.npart[a]; k++)
      if (full.plocal[a][k] == b) return k;
    return -1;
  }
};
}    // namespace

TEST(mirror_bond_operators_equal_the_full_body)
{
  const double dx = 0.1;
  // full body: 9 x 8 particles, symmetric about x = 0 (particles on it) and y = 0 (none on it)
  auto full = testbody::lattice<2>({9, 8, 1}, dx, 1.3, true, {}, {-4 * dx, -3.5 * dx, 0});
  // quarter body: x >= 0, y > 0, symmetry planes at x = 0 and y = 0
  auto quarter = testbody::lattice<2>({5, 4, 1}, dx, 1.3, true,
                                      {{0, 0.0, pfsph::SYMMETRIC}, {1, 0.0, pfsph::SYMMETRIC}}, {0.0, 0.5 * dx, 0});
  const FullBonds fb(full);
  int nimages = 0, nbonds = 0;
  double worst = 0.0;
  for (int a = 0; a < quarter.n; a++) {
    const int af = fb.index(quarter.X[a][0], quarter.X[a][1]);
    CHECK(af >= 0);
    CHECK_MSG(quarter.npart[a] == full.npart[af],
              "particle " << a << ": " << quarter.npart[a] << " bonds, full body " << full.npart[af]);
    for (int k = 0; k < quarter.npart[a]; k++) {
      const int j = quarter.plocal[a][k], code = quarter.pcode[a][k];
      nimages += code != 0;
      nbonds++;
      const auto P = quarter.img.position<2>(quarter.X[j], code);
      const int bf = fb.index(P[0], P[1]);
      const int kf = bf < 0 ? -1 : fb.bond(af, bf);
      CHECK(kf >= 0);
      if (kf < 0) continue;
      const auto q = quarter.record(a, k), f = full.record(af, kf);
      // G_b'a: the quarter body stores T G_b'a; the full body's is b's own bond to a
      const int ka = fb.bond(bf, af);
      CHECK(ka >= 0);
      const auto back = full.record(bf, ka);
      const double *t = quarter.img.geom(code);
      for (int c = 0; c < 2; c++) {
        worst = std::max(worst, std::fabs(q[c] - f[c]) * dx);                  // V G_ab
        worst = std::max(worst, std::fabs(t[c] * q[2 + c] - back[c]) * dx);    // V G_b'a
        worst = std::max(worst, std::fabs(q[7 + c] - f[7 + c]) / dx);          // X_b' - X_a
      }
      worst = std::max(worst, std::fabs(q[4] - f[4]) * dx * dx);       // V Lambda_ab
      worst = std::max(worst, std::fabs(q[5] - back[4]) * dx * dx);    // V Lambda_b'a
      worst = std::max(worst, std::fabs(q[6] - f[6]) * dx * dx);       // V 2|W'|/r
    }
  }
  CHECK(nimages > 20 && nbonds > 200);
  CHECK_MSG(worst < 1e-12, "largest difference (dimensionless) " << worst);
}
