/* layout.h: a canonical bond record survives the split into the three streams and back; each
 * forward communication's size is what its fields hold; the correction record is as long as
 * correction_size. */
#include "body.h"
#include "check.h"

namespace layout = pfsph::layout;

TEST(layout_bond_split_join_roundtrip)
{
  for (int D = 1; D <= 3; D++) {
    std::vector<double> c(layout::bond_width(D)), back(layout::bond_width(D), 0.0);
    for (size_t k = 0; k < c.size(); k++) c[k] = 1.0 + k;
    const int w = layout::stream_width(D);
    std::vector<double> a(w, -1), b(w, -1), x(w, -1);
    layout::split_bond(D, c.data(), a.data(), b.data(), x.data());
    for (int k = 0; k < w; k++) CHECK(a[k] > 0 && b[k] > 0 && x[k] > 0);    // every slot written
    layout::join_bond(D, a.data(), b.data(), x.data(), back.data());
    CHECK(back == c);
    // stream A: G_ab then Lambda_ab; B: T G_b'a then Lambda_b'a; C: D2 weight then X_b' - X_a
    CHECK(a[0] == c[0] && a[D] == c[2 * D] && b[0] == c[D] && b[D] == c[2 * D + 1] && x[0] == c[2 * D + 2] &&
          x[1] == c[2 * D + 3]);
  }
}

TEST(layout_sizes)
{
  for (int D = 1; D <= 3; D++) {
    CHECK(layout::comm_size(layout::Comm::STRESS, D, false) == D * D + D);
    CHECK(layout::comm_size(layout::Comm::STRESS, D, true) == D * D + D + 1);
    CHECK(layout::comm_size(layout::Comm::LAPLACIAN, D, true) == D + 1 + D * D);
    // the leapfrog's merged exchange is the two it replaces
    for (bool d2 : {false, true})
      CHECK(layout::comm_size(layout::Comm::STRESS_LAPLACIAN, D, d2) ==
            layout::comm_size(layout::Comm::STRESS_ONLY, D, d2) + layout::comm_size(layout::Comm::LAPLACIAN, D, d2));
    CHECK(layout::comm_size(layout::Comm::DISPLACEMENT_PRESSURE, D, false) == D + 1);
    // the evaluation fields fit their strides
    CHECK(D * D <= layout::kSlotW && layout::kSlotW + D <= layout::kSlotSwitch &&
          layout::kSlotSwitch < layout::kStrideW && D * D <= layout::kStrideF);
    CHECK(layout::kSumGrad + D <= layout::kSumLap && layout::kSumD2 < layout::kSumStride);
  }
  std::vector<double> row(layout::correction_size(3) + 1, -7.0);
  auto b = testbody::lattice<3>({3, 3, 3}, 0.1);
  b.corr[13].pack(row.data());
  CHECK(row[layout::correction_size(3)] == -7.0 && row[layout::correction_size(3) - 1] != -7.0);
}
