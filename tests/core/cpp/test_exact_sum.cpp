/* exact_sum.h: the sums equal the correctly rounded exact sums of an independent reference
 * (error-free two-sum expansions, as Python's math.fsum), whatever the order of the terms or the
 * split into parts (docs/theory.md §7); limbs summed across parts as ranks would be give the
 * same doubles. */
#include "check.h"
#include "exact_sum.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace {
// the correctly rounded sum (Shewchuk's partials with the half-way correction of fsum)
double reference_sum(const std::vector<double> &x)
{
  std::vector<double> partials;
  for (double y : x) {
    size_t k = 0;
    for (double p : partials) {
      if (std::fabs(y) < std::fabs(p)) std::swap(y, p);
      const double hi = y + p;
      const double lo = p - (hi - y);
      if (lo != 0.0) partials[k++] = lo;
      y = hi;
    }
    partials.resize(k);
    partials.push_back(y);
  }
  if (partials.empty()) return 0.0;
  int n = partials.size() - 1;
  double hi = partials[n], lo = 0.0;
  while (n > 0) {
    const double y = partials[--n];
    const double s = hi + y;
    lo = y - (s - hi);
    hi = s;
    if (lo != 0.0) break;
  }
  if (n > 0 && ((lo < 0 && partials[n - 1] < 0) || (lo > 0 && partials[n - 1] > 0))) {
    const double y = lo * 2.0, s = hi + y;
    if (y == s - hi) hi = s;
  }
  return hi;
}

double exact(const std::vector<double> &x)
{
  pfsph::ExactSum s(1);
  s.add_all(x.data(), (int) x.size(), 1);
  double out = 0.0;
  s.local(&out);
  return out;
}

std::vector<double> nasty(std::mt19937 &rng, int n)
{
  // values over 600 binades with heavy cancellation, subnormals and exact opposites
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> e(-300, 300);
  std::vector<double> x;
  for (int i = 0; i < n; i++) {
    const double y = std::ldexp(u(rng), e(rng));
    x.push_back(y);
    if (i % 7 == 0) x.push_back(-y);
  }
  x.push_back(1e308);
  x.push_back(-1e308);
  x.push_back(4.9e-324);
  x.push_back(1.0);
  x.push_back(std::ldexp(1.0, -60));
  return x;
}
}    // namespace

TEST(exact_sum_equals_the_correctly_rounded_sum)
{
  std::mt19937 rng(17);
  for (int trial = 0; trial < 200; trial++) {
    const auto x = nasty(rng, 1 + trial * 3);
    const double r = reference_sum(x), s = exact(x);
    CHECK_MSG(s == r, "trial " << trial << ": " << s << " vs " << r);
  }
  CHECK(exact({}) == 0.0);
  CHECK(exact({0.1, 0.2, -0.3}) == reference_sum({0.1, 0.2, -0.3}));
  CHECK(exact({1e16, 1.0, -1e16}) == 1.0);
}

TEST(exact_sum_independent_of_order_and_split)
{
  std::mt19937 rng(23);
  auto x = nasty(rng, 5000);
  const double first = exact(x);
  for (int k = 0; k < 5; k++) {
    std::shuffle(x.begin(), x.end(), rng);
    CHECK(exact(x) == first);
  }
  // four parts summed as four ranks would: normalised limbs added as integers
  const int n = x.size(), q = n / 4;
  pfsph::ExactSum part(1);
  std::vector<int64_t> total;
  for (int r = 0; r < 4; r++) {
    const int lo = r * q, hi = r == 3 ? n : (r + 1) * q;
    part.add_all(&x[lo], hi - lo, 1);
    const int64_t *l = part.limbs();
    if (total.empty()) total.assign(l, l + part.size());
    else
      for (size_t k = 0; k < part.size(); k++) total[k] += l[k];
  }
  double out = 0.0;
  part.finish(total.data(), &out);
  CHECK(out == first);
}

TEST(exact_sum_several_quantities)
{
  // records of 3 values: quantity k sums terms[3 i + k]
  std::vector<double> terms;
  std::vector<double> cols[3];
  std::mt19937 rng(2);
  std::normal_distribution<double> n01;
  for (int i = 0; i < 1000; i++)
    for (int k = 0; k < 3; k++) {
      const double y = std::ldexp(n01(rng), 10 * k - 10);
      terms.push_back(y);
      cols[k].push_back(y);
    }
  pfsph::ExactSum s(3);
  s.add_all(terms.data(), 1000, 1);
  double out[3];
  s.local(out);
  for (int k = 0; k < 3; k++) CHECK(out[k] == reference_sum(cols[k]));
}

TEST(exact_sum_many_terms_in_one_binade)
{
  // 10^5 terms of the same binade with the largest mantissa pile up in one bin: the bins must
  // move into the limbs before they overflow (every 512 records), on one thread and on four
  const double big = std::nextafter(2.0, 0.0);    // (2^53 - 1) 2^-52
  std::vector<double> x(100000, big);
  for (size_t i = 0; i < x.size(); i += 3) x[i] = -std::ldexp(big, 1000);
  x.push_back(std::ldexp(big, 1023));    // the largest finite double
  x.push_back(-std::ldexp(big, 1023));
  const double r = reference_sum(x);
  CHECK_MSG(exact(x) == r, exact(x) << " vs " << r);
  pfsph::ExactSum s(1);
  s.add_all(x.data(), (int) x.size(), 4);
  double out = 0.0;
  s.local(&out);
  CHECK(out == r);
}

TEST(exact_sum_blocks_every_path_and_chunk_boundary)
{
  // chunks of 1024 values take one of four paths: two digits (a narrow range of exponents),
  // three digits with the values below 2^(e-97) in the bins, all in the bins (exponents near
  // the ends of the range), or nothing (all zero); blocks of columns on several thread
  // accumulators give the records' sums
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  std::uniform_int_distribution<int> wide(-120, 120);
  auto draw = [&](int kind) {
    const double y = n01(rng);
    if (kind == 0) return std::ldexp(1.0 + 0.5 * std::fabs(y), 3) * (y < 0 ? -1 : 1);    // one binade
    if (kind == 1) return std::ldexp(y, wide(rng));                                      // 240 binades
    if (kind == 2) return std::ldexp(y, 1010 - 2030 * (int) (std::fabs(y) > 1.0));       // the top end
    if (kind == 3) return std::ldexp(y, -900);                                           // the bottom end
    return kind == 4 ? 0.0 : -0.0;
  };
  for (int n : {1, 1023, 1024, 1025, 3001}) {
    const int q = 6;
    std::vector<double> rec((size_t) q * n), col((size_t) q * n);
    std::vector<std::vector<double>> by(q);
    // (the large values of the wide kinds come in opposite pairs, shuffled: the small ones, which
    // only the lower digits and the bins carry, then decide the sums)
    std::vector<std::vector<double>> gen(q);
    for (int k = 0; k < q; k++) {
      for (int i = 0; i < n; i++) {
        const double y = draw(k);
        const bool pair = (k == 1 || k == 2) && std::fabs(y) > 1e10 && i + 1 < n;
        gen[k].push_back(y);
        if (pair) gen[k].push_back(-y), i++;
      }
      std::shuffle(gen[k].begin(), gen[k].end(), rng);
    }
    for (int i = 0; i < n; i++)
      for (int k = 0; k < q; k++) {
        const double y = gen[k][i];
        rec[(size_t) q * i + k] = y;
        col[(size_t) n * k + i] = y;
        by[k].push_back(y);
      }
    for (int nth : {1, 3}) {
      pfsph::ExactSum a(q), b(q);
      a.add_all(rec.data(), n, nth);
      // the columns in blocks of 100 values, spread over nth thread accumulators
      b.start(nth);
      for (int i0 = 0, blk = 0; i0 < n; i0 += 100, blk++) {
        std::vector<double> part((size_t) q * 100);
        const int nb = std::min(100, n - i0);
        for (int k = 0; k < q; k++)
          for (int j = 0; j < nb; j++) part[(size_t) 100 * k + j] = col[(size_t) n * k + i0 + j];
        b.add_block(part.data(), 100, nb, blk % nth);
      }
      double ra[q], rb[q];
      a.local(ra);
      b.local(rb);
      for (int k = 0; k < q; k++) {
        const double r = reference_sum(by[k]);
        CHECK_MSG(ra[k] == r && rb[k] == r,
                  "n " << n << " nth " << nth << " kind " << k << ": " << ra[k] << " " << rb[k] << " vs " << r);
      }
    }
  }
}

TEST(exact_sum_reused_across_magnitudes_threads_and_signs)
{
  // one accumulator used again and again, as the projection does at every stage: sums of very
  // different sizes and signs in turn, on 3, 1 and 2 thread accumulators, must each equal the
  // reference (start() clears only the limbs the previous sums wrote, and the signed digits
  // carry only across the limbs in use); and parts of opposite sign summed as ranks would
  std::mt19937 rng(41);
  std::normal_distribution<double> n01;
  pfsph::ExactSum s(2), part(2);
  const int exps[] = {-600, 0, 300, -40, 900, -1000, 60};
  for (int round = 0; round < 21; round++) {
    const int e = exps[round % 7], n = 50 + 97 * round, nth = 1 + round % 3;
    std::vector<double> rec(2 * (size_t) n);
    std::vector<double> q0, q1;
    for (int i = 0; i < n; i++) {
      // quantity 0 mostly negative around 2^e, quantity 1 positive and spread over 60 binades
      rec[2 * i] = std::ldexp(-std::fabs(n01(rng)) + 0.1 * n01(rng), e);
      rec[2 * i + 1] = std::ldexp(std::fabs(n01(rng)), e - 30 + (int) (60 * std::fabs(n01(rng))) % 60);
      q0.push_back(rec[2 * i]);
      q1.push_back(rec[2 * i + 1]);
    }
    s.add_all(rec.data(), n, nth);
    double out[2];
    s.local(out);
    CHECK_MSG(out[0] == reference_sum(q0) && out[1] == reference_sum(q1), "round " << round);
    // the records split into three parts with the sign of quantity 0 flipped in the middle one
    std::vector<int64_t> total;
    std::vector<double> r0;
    for (int p = 0; p < 3; p++) {
      const int lo = p * n / 3, hi = (p + 1) * n / 3;
      std::vector<double> chunk(rec.begin() + 2 * lo, rec.begin() + 2 * hi);
      for (int i = 0; i < hi - lo; i++) {
        if (p == 1) chunk[2 * i] = -chunk[2 * i];
        r0.push_back(chunk[2 * i]);
      }
      part.add_all(chunk.data(), hi - lo, nth);
      const int64_t *l = part.limbs();
      if (total.empty()) total.assign(l, l + part.size());
      else
        for (size_t k = 0; k < part.size(); k++) total[k] += l[k];
    }
    part.finish(total.data(), out);
    CHECK_MSG(out[0] == reference_sum(r0) && out[1] == reference_sum(q1), "round " << round << " in parts");
  }
}
