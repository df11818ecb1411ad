/* pfsph core -- sums that do not depend on the order of their terms, so that global sums are
 * bitwise identical on any number of MPI ranks and threads and after a restart (which reorders
 * particles); docs/theory.md §7.
 *
 * Every double is an integer mantissa m (53 bits) times 2^e, so a sum of doubles is exactly an
 * integer times 2^-1074.  Each quantity is accumulated exactly in a long fixed-point number of
 * 32-bit digits held in 64-bit limbs (kLimbs of them cover every finite double with room for
 * carries), and integer addition does not depend on the order.  The terms of a quantity are taken
 * in chunks: with 2^e <= the chunk's largest |term| < 2^(e+1), every term of at least 2^(e-97) is
 * an integer multiple of 2^L, L = e - 149, below 2^(L+150), and splits exactly into three integer
 * digits of 50 bits (floating-point operations that are exact here, in vector registers: no
 * branch, no table); their three 64-bit sums go into the limbs once per chunk.  The rare smaller
 * terms, and chunks at the ends of the exponent range, go into a 64-bit bin of their binade (their
 * signed mantissa, one integer add), moved into the limbs after the chunk.
 * Across ranks the normalised limbs (carries propagated, every limb but the last in [-2^31, 2^31))
 * are summed as 64-bit integers, in one reduction of limbs() (the caller's; this core has no
 * MPI), and finish() rounds the exact sums to double once, the same way on every rank. */
#ifndef PFSPH_CORE_EXACT_SUM_H
#define PFSPH_CORE_EXACT_SUM_H

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <type_traits>
#include <vector>

// the vector width of the sums' loops (ExactSum::wide_vectors): the widest the build has, or 128 bits
// (not inlined: a caller compiled for other vectors would impose its own width)
#if defined(__x86_64__) || defined(__i386__)
#define PFSPH_SUM_VECTORS_WIDE __attribute__((noinline, target("prefer-vector-width=512")))
#define PFSPH_SUM_VECTORS_NARROW __attribute__((noinline, target("prefer-vector-width=128")))
#else
#define PFSPH_SUM_VECTORS_WIDE
#define PFSPH_SUM_VECTORS_NARROW
#endif

namespace pfsph {

class ExactSum {
 public:
  // bit 0 of the accumulator is 2^-1074 (the smallest subnormal); mantissas are shifted by up to
  // 2046 bits and span 53 + 31 bits, so digits 0 .. 67 are touched; two more take the carries
  static constexpr int kLimbs = 70;
  static constexpr int kDigit = 32;

  explicit ExactSum(int n) : n_(n) {}

  // the sums of nitems records of n_ values (terms[stride * i + k] belongs to quantity k; the
  // stride is n_ unless given, and may be larger to leave values of a record out), computed
  // on nth threads, replacing the previous ones; the buffers are kept between calls, and the
  // result does not depend on how the records are split among the threads
  void add_all(const double *terms, int nitems, int nth, int stride = 0)
  {
    if (stride < n_) stride = n_;
    if (nth < 1) nth = 1;
    if (nth > 1 && nitems < 64 * nth) nth = 1;    // not worth the threads' buffers
    start(nth);
    // thread t of nt takes a contiguous block, as omp's static split would
    auto block = [&](int t, int nt) {
      const int lo = (int) ((int64_t) nitems * t / nt), hi = (int) ((int64_t) nitems * (t + 1) / nt);
      add_into(t, terms + (size_t) stride * lo, 1, stride, hi - lo);
    };
    if (nth == 1) {
      block(0, 1);    // (no parallel region: even with one thread it costs a call into the runtime)
    } else {
#pragma omp parallel num_threads(nth)
      {
#ifdef _OPENMP
        block(omp_get_thread_num(), omp_get_num_threads());
#else
        block(0, 1);
#endif
      }
    }
  }

  // the sums built up block by block, each thread with its own accumulator: start(nth), then
  // any number of add_block(cols, ld, n, t) from thread t < nth (quantity k's n values are
  // cols[ld * k + i]), then limbs() or local(); the result does not depend on the blocks, the
  // threads or their order
  void start(int nth)
  {
    nth_ = std::max(nth, 1);
    const size_t w = (size_t) n_ * kLimbs;
    if (acc_.size() < w * nth_) {
      acc_.resize(w * nth_, 0);
      range_.resize((size_t) n_ * nth_);
    }
    if (bins_.size() < (size_t) kBins * nth_) bins_.assign((size_t) kBins * nth_, 0);
    // back to zero where the last sums wrote (the rest is zero already)
    for (size_t q = 0; q < (size_t) n_ * nth_; q++) {
      Range &r = range_[q];
      if (r.lo <= r.hi) std::fill(acc_.begin() + q * kLimbs + r.lo, acc_.begin() + q * kLimbs + r.hi + 1, 0);
      r = Range();
    }
  }
  void add_block(const double *cols, size_t ld, int n, int t) { add_into(t, cols, ld, 1, n); }

  // the local sums only (no communication; the unit tests use it)
  void local(double *out)
  {
    gather_threads();
    for (int k = 0; k < n_; k++) {
      Range &r = range_[k];
      normalise(&acc_[(size_t) k * kLimbs], r);
      out[k] = to_double(&acc_[(size_t) k * kLimbs], r);
    }
  }

  // the normalised local limbs (n() * kLimbs int64), ready to be summed over ranks: with every
  // limb but the last in [-2^31, 2^31), a sum over ranks cannot overflow
  const int64_t *limbs()
  {
    gather_threads();
    for (int k = 0; k < n_; k++) normalise(&acc_[(size_t) k * kLimbs], range_[k]);
    return acc_.data();
  }
  int n() const { return n_; }

  // whether the sums' loops run in the widest vectors the build has (AVX-512 in the x86-64-v4
  // copy, AVX2 in the x86-64-v3 one) or in 128-bit ones; the sums are the same integers either
  // way.  Wide on AMD's cores, where they take half the time or less; narrow on Intel's, whose
  // AVX-512 server cores slowed the whole step when this short loop, every stage, ran wide
  // (benchmarks/RESULTS.md, "Scale").  PFSPH_SUM_VECTORS=wide or narrow overrides the vendor.
  static bool wide_vectors()
  {
    static const bool wide = [] {
      const int asked = vectors_requested(std::getenv("PFSPH_SUM_VECTORS"));
      if (asked >= 0) return asked == 1;
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
      return (bool) __builtin_cpu_is("amd");
#else
      return false;
#endif
    }();
    return wide;
  }
  // what a value of PFSPH_SUM_VECTORS asks for, in any case: 1 wide, 0 narrow, -1 the vendor's
  // choice (unset, empty or auto), -2 not a value (the vendor's choice too; the plugin warns)
  static int vectors_requested(const char *want)
  {
    if (!want || !*want) return -1;
    auto is = [want](const char *word) {
      size_t k = 0;
      for (; want[k] && word[k]; k++)
        if (std::tolower((unsigned char) want[k]) != word[k]) return false;
      return !want[k] && !word[k];
    };
    if (is("auto")) return -1;
    if (is("wide")) return 1;
    if (is("narrow")) return 0;
    return -2;
  }
  size_t size() const { return (size_t) n_ * kLimbs; }

  // the doubles of limb sums over ranks (n() * kLimbs int64, modified), identical on every rank
  void finish(int64_t *summed, double *out) const
  {
    for (int k = 0; k < n_; k++) {
      int64_t *a = &summed[(size_t) k * kLimbs];
      Range r;
      if (!nonzero_range(a, r.lo, r.hi)) {
        out[k] = 0.0;
        continue;
      }
      normalise(a, r);
      out[k] = to_double(a, r);
    }
  }

 private:
  // a bin per binade: bin p holds mantissas of weight 2^(p - 1074); 2046 of them hold every
  // finite double, bin 2046 takes inf/nan (ignored, as by deposit)
  static constexpr int kBins = 2048;
  static constexpr int kBlock = 64;                       // bins per bit of the touched mask (32 bits cover them)
  static constexpr int kChunk = 1024;                     // values per chunk: |bin| <= 1024 (2^53 - 1) < 2^63
  static constexpr double kMagic = 6755399441055744.0;    // 1.5 2^52

  // the limbs of one accumulator that may be nonzero, lo .. hi (none: lo > hi)
  struct Range {
    int lo = kLimbs, hi = -1;
    void add(int l0, int l1)
    {
      lo = std::min(lo, l0);
      hi = std::max(hi, l1);
    }
  };

  int n_;
  int nth_ = 1;                  // the accumulators in use (start), added up by gather_threads
  std::vector<int64_t> acc_;     // nth slices of n_ kLimbs limbs; slice 0 holds the sums
  std::vector<Range> range_;     // where each of them may be nonzero (its deposits, its carries)
  std::vector<int64_t> bins_;    // nth sets of bins (scratch), zero between chunks

  // n items into thread t's accumulator: quantity k's value of item i is x[ld * k + step * i];
  // the loops in the vectors wide_vectors() chooses (the same sums either way)
  void add_into(int t, const double *x, size_t ld, size_t step, int n)
  {
    int64_t *mine = &acc_[(size_t) n_ * kLimbs * t];
    int64_t *bins = &bins_[(size_t) kBins * t];
    Range *r = &range_[(size_t) n_ * t];
    if (wide_vectors()) add_into_wide(mine, r, bins, x, ld, step, n, n_);
    else add_into_narrow(mine, r, bins, x, ld, step, n, n_);
  }
  PFSPH_SUM_VECTORS_WIDE static void add_into_wide(int64_t *mine, Range *r, int64_t *bins, const double *x, size_t ld,
                                                   size_t step, int n, int nq)
  {
    for (int k = 0; k < nq; k++) add_quantity(x + ld * k, step, n, mine + (size_t) k * kLimbs, r[k], bins);
  }
  PFSPH_SUM_VECTORS_NARROW static void add_into_narrow(int64_t *mine, Range *r, int64_t *bins, const double *x,
                                                       size_t ld, size_t step, int n, int nq)
  {
    for (int k = 0; k < nq; k++) add_quantity(x + ld * k, step, n, mine + (size_t) k * kLimbs, r[k], bins);
  }

  // the threads' accumulators added into the first
  void gather_threads()
  {
    const size_t w = (size_t) n_ * kLimbs;
    for (int t = 1; t < nth_; t++)
      for (int k = 0; k < n_; k++) {
        const Range &r = range_[(size_t) n_ * t + k];
        for (int l = r.lo; l <= r.hi; l++) acc_[(size_t) k * kLimbs + l] += acc_[w * t + (size_t) k * kLimbs + l];
        if (r.lo <= r.hi) range_[k].add(r.lo, r.hi);
      }
    nth_ = 1;
  }

  // the n values x[step * i] of one quantity into its limbs a, chunk by chunk (bins: scratch,
  // zero before and after); inlined into both kinds of vector code
  [[gnu::always_inline]] static inline void add_quantity(const double *x, size_t step, int n, int64_t *a, Range &r,
                                                         int64_t *bins)
  {
    for (int c0 = 0; c0 < n; c0 += kChunk) {
      const int c = std::min(n - c0, kChunk);
      if (step == 1) chunk(x + c0, std::integral_constant<size_t, 1>(), c, a, r, bins);
      else chunk(x + step * c0, step, c, a, r, bins);
    }
  }

  // the high 32 bits of |y|: ordered as |y| is, and the biased exponent in bits 20-30
  static inline uint32_t high_abs(double y)
  {
    uint64_t bits;
    std::memcpy(&bits, &y, sizeof(bits));
    return (uint32_t) (bits >> 32) & 0x7fffffffu;
  }
  // 2^k for a normal double (-1022 <= k <= 1023)
  static inline double pow2(int k)
  {
    const uint64_t bits = (uint64_t) (k + 1023) << 52;
    double y;
    std::memcpy(&y, &bits, sizeof(y));
    return y;
  }
  static inline uint64_t bits_of(double y)
  {
    uint64_t bits;
    std::memcpy(&bits, &y, sizeof(bits));
    return bits;
  }

  // one chunk of c <= kChunk values.  With 2^e <= max |y| < 2^(e+1) and L = e - 149, a value with
  // |y| >= 2^(L+52) is an integer Y times 2^L, |Y| < 2^150, and
  //   Y = d2 2^100 + d1 2^50 + d0,  d2 = rint(Y 2^-100), d1 = rint((Y - d2 2^100) 2^-50)
  // with |d2| <= 2^50 and |d1|, |d0| <= 2^49, every step exact in double (a remainder of rounding
  // to a multiple of 2^50 or 2^100 keeps at most the 53 bits of Y).  rint(z) is (z + kMagic) - kMagic
  // for |z| < 2^51 (kMagic = 1.5 2^52, round to nearest), whose bits less kMagic's are the integer,
  // so the digit sums are wrapping sums of bits (exact: each is below kChunk 2^50 < 2^62).
  // Smaller nonzero values go to the bins; so does the whole chunk at the ends of the exponent
  // range (e < -850, e > 1000, inf, nan), where the scales below would leave the normal doubles.
  // When no nonzero value is below 2^(e-47) (the usual case), L = e - 99 and two digits do.
  template <typename Step> [[gnu::always_inline]] static inline void chunk(const double *x, Step step, int c,
                                                                           int64_t *a, Range &r, int64_t *bins)
  {
    // the largest high word of |y|, and the smallest less one of a nonzero value (with bit 0 set
    // when the low word is not zero: a zero wraps to the largest, a tiny subnormal stays nonzero)
    uint32_t top = 0, bottom = UINT32_MAX;
    for (int i = 0; i < c; i++) {
      uint64_t bits;
      std::memcpy(&bits, &x[step * i], sizeof(bits));
      const uint32_t h = ((uint32_t) (bits >> 32) & 0x7fffffffu) | (uint32_t) ((uint32_t) bits != 0);
      top = std::max(top, h);
      bottom = std::min(bottom, h - 1u);
    }
    if (bottom == UINT32_MAX) return;    // all zero
    bottom += 1u;
    const int e = (int) (top >> 20) - 1023;
    if (e < -850 || e > 1000) {
      uint32_t touched = 0;
      for (int i = 0; i < c; i++) bin(bins, touched, x[step * i]);
      flush(bins, touched, a, r);
      return;
    }
    if (e - ((int) (bottom >> 20) - 1023) <= 47) {
      const int L = e - 99;
      const double s1 = pow2(-L - 50), p1 = pow2(L + 50), s0 = pow2(-L);
      uint64_t w1 = 0, w0 = 0;
      for (int i = 0; i < c; i++) {
        const double y = x[step * i];
        const double z1 = y * s1 + kMagic;
        const double r1 = y - (z1 - kMagic) * p1;
        const double z0 = r1 * s0 + kMagic;
        w1 += bits_of(z1);
        w0 += bits_of(z0);
      }
      const uint64_t bias = (uint64_t) c * bits_of(kMagic);
      deposit_at(a, (int64_t) (w0 - bias), L + 1074, r);
      deposit_at(a, (int64_t) (w1 - bias), L + 1074 + 50, r);
      return;
    }
    const int L = e - 149;
    const double thr = pow2(L + 52);
    const double s2 = pow2(-L - 100), p2 = pow2(L + 100);
    const double s1 = pow2(-L - 50), p1 = pow2(L + 50);
    const double s0 = pow2(-L);
    uint64_t w2 = 0, w1 = 0, w0 = 0, small = 0;
    for (int i = 0; i < c; i++) {
      const double y = x[step * i];
      const bool fast = std::fabs(y) >= thr;
      small |= (uint64_t) (!fast && y != 0.0);
      const double yf = fast ? y : 0.0;
      const double z2 = yf * s2 + kMagic;
      const double r2 = yf - (z2 - kMagic) * p2;
      const double z1 = r2 * s1 + kMagic;
      const double r1 = r2 - (z1 - kMagic) * p1;
      const double z0 = r1 * s0 + kMagic;
      w2 += bits_of(z2);
      w1 += bits_of(z1);
      w0 += bits_of(z0);
    }
    const uint64_t bias = (uint64_t) c * bits_of(kMagic);
    const int pos = L + 1074;
    deposit_at(a, (int64_t) (w0 - bias), pos, r);
    deposit_at(a, (int64_t) (w1 - bias), pos + 50, r);
    deposit_at(a, (int64_t) (w2 - bias), pos + 100, r);
    if (small) {
      uint32_t touched = 0;
      for (int i = 0; i < c; i++) {
        const double y = x[step * i];
        if (std::fabs(y) < thr) bin(bins, touched, y);
      }
      flush(bins, touched, a, r);
    }
  }

  // y's signed mantissa into the bin of its binade, branch-free: y = +- mant 2^(pos - 1074)
  static inline void bin(int64_t *bins, uint32_t &touched, double y)
  {
    uint64_t bits;
    std::memcpy(&bits, &y, sizeof(bits));
    const uint64_t biased = (bits >> 52) & 0x7ff;
    const uint64_t normal = biased != 0;
    const uint64_t mant = (bits & ((UINT64_C(1) << 52) - 1)) | (normal << 52);
    const uint64_t pos = biased - normal;
    const int64_t sign = -(int64_t) (bits >> 63);
    bins[pos] += ((int64_t) mant ^ sign) - sign;
    touched |= (uint32_t) (mant != 0) << (pos / kBlock);
  }

  // the touched bins into the limbs, and the bins back to zero
  static void flush(int64_t *bins, uint32_t touched, int64_t *a, Range &r)
  {
    for (uint32_t m = touched; m; m &= m - 1) {
      const int blk = __builtin_ctz(m);
      for (int p = blk * kBlock; p < (blk + 1) * kBlock; p++) {
        if (bins[p] == 0) continue;
        if (p < kBins - 2) deposit_at(a, bins[p], p, r);
        bins[p] = 0;
      }
    }
  }

  // a signed integer (|value| < 2^63) of weight 2^(pos - 1074) into its three limbs
  static void deposit_at(int64_t *a, int64_t value, int pos, Range &r)
  {
    const uint64_t mag = value < 0 ? (uint64_t) 0 - (uint64_t) value : (uint64_t) value;
    const int limb = pos / kDigit;
    r.add(limb, limb + 2);
    const unsigned __int128 v = (unsigned __int128) mag << (pos % kDigit);
    const int64_t d0 = (int64_t) (uint64_t) (v & 0xffffffffu);
    const int64_t d1 = (int64_t) (uint64_t) ((v >> 32) & 0xffffffffu);
    const int64_t d2 = (int64_t) (uint64_t) (v >> 64);
    if (value < 0) {
      a[limb] -= d0;
      a[limb + 1] -= d1;
      a[limb + 2] -= d2;
    } else {
      a[limb] += d0;
      a[limb + 1] += d1;
      a[limb + 2] += d2;
    }
  }

  // the first and last nonzero limbs (false when all are zero)
  static bool nonzero_range(const int64_t *a, int &lo, int &hi)
  {
    lo = 0;
    while (lo < kLimbs && a[lo] == 0) lo++;
    if (lo == kLimbs) return false;
    hi = kLimbs - 1;
    while (a[hi] == 0) hi--;
    return true;
  }

  // carries upwards into signed digits: limbs 0 .. kLimbs-2 in [-2^31, 2^31), the last one
  // signed.  Only the limbs r.lo .. r.hi that may be nonzero and the two above them take part (r
  // grows by those): a carry out of limb r.hi is below 2^31 in size, so the limb above keeps it
  // and passes on at most one more.  (Digits in [0, 2^32) would carry a negative number's
  // borrow through every limb to the top.)
  static void normalise(int64_t *a, Range &r)
  {
    if (r.lo > r.hi) return;
    const int end = std::min(r.hi + 2, kLimbs - 1);
    for (int l = r.lo; l < end; l++) {
      const int64_t carry = (a[l] + (INT64_C(1) << (kDigit - 1))) >> kDigit;    // floor (arithmetic shift)
      a[l] -= carry * (INT64_C(1) << kDigit);
      a[l + 1] += carry;
    }
    r.hi = std::max(r.hi, end);
  }

  // the normalised number sum_l a[l] 2^(32 l - 1074), correctly rounded to the nearest double
  // (ties to even) from its leading 96 bits and a sticky bit of the rest; deterministic, so
  // every rank gets the same double.  With signed digits the top nonzero limb carries the sign
  // (the limbs below it add up to less than half of one of its units).
  static double to_double(const int64_t *a, const Range &r)
  {
    // the first and last nonzero limbs within r
    int first = std::max(r.lo, 0), top = std::min(r.hi, kLimbs - 1);
    while (first <= top && a[first] == 0) first++;
    if (first > top) return 0.0;
    while (a[top] == 0) top--;
    const bool negative = a[top] < 0;
    // the magnitude in digits of [0, 2^32): borrows upwards from the first nonzero limb; the
    // top limb stays positive or becomes zero (then the one below it is the top)
    // (the borrows lower the top by one at most, so the leading limbs read below start at top - 3
    // or higher: zero from there up to the first nonzero one)
    int64_t m[kLimbs];
    for (int l = std::max(0, std::min(first, top - 3)); l < first; l++) m[l] = 0;
    for (int l = first; l <= top; l++) m[l] = negative ? -a[l] : a[l];
    for (int l = first; l < top; l++) {
      const int64_t carry = m[l] >> kDigit;
      m[l] -= carry * (INT64_C(1) << kDigit);
      m[l + 1] += carry;
    }
    while (top > first && m[top] == 0) top--;
    const int lo = top >= 2 ? top - 2 : 0;
    unsigned __int128 lead = 0;
    for (int l = top; l >= lo; l--) lead = (lead << kDigit) | (uint64_t) m[l];
    bool sticky = false;
    for (int l = first; l < lo; l++) sticky |= (m[l] != 0);
    const uint64_t high = (uint64_t) (lead >> 64), low = (uint64_t) lead;
    const int bits = high ? 128 - __builtin_clzll(high) : (low ? 64 - __builtin_clzll(low) : 0);
    double v;
    if (bits <= 53) {
      v = std::ldexp((double) low, kDigit * lo - 1074);    // exact (no lower limbs then)
    } else {
      const int shift = bits - 53;
      uint64_t mant = (uint64_t) (lead >> shift);
      const unsigned __int128 rem = lead & ((((unsigned __int128) 1) << shift) - 1);
      const unsigned __int128 half = ((unsigned __int128) 1) << (shift - 1);
      if (rem > half || (rem == half && (sticky || (mant & 1)))) mant++;    // 2^53 stays exact
      v = std::ldexp((double) mant, kDigit * lo - 1074 + shift);
    }
    return negative ? -v : v;
  }
};

}    // namespace pfsph
#endif
