/* pfsph core -- sums that do not depend on the order of their terms, so that global sums are
 * bitwise identical on any number of MPI ranks and threads and after a restart (which reorders
 * particles); docs/theory.md §7.
 *
 * Every double is an integer mantissa m (53 bits) times 2^e, so a sum of doubles is exactly an
 * integer times 2^-1074.  Each quantity is accumulated exactly in a long fixed-point number of
 * 32-bit digits held in 64-bit limbs (kLimbs of them cover every finite double with room for
 * carries), and integer addition does not depend on the order.  A term goes first into a 64-bit
 * bin of its binade (its signed mantissa, one integer add); the bins move into the limbs every few
 * hundred records, each touching three limbs.
 * Across ranks the normalised limbs (carries propagated, every limb but the last in [0, 2^32))
 * are summed as 64-bit integers, in one reduction of limbs() (the caller's; this core has no
 * MPI), and finish() rounds the exact sums to double once, the same way on every rank. */
#ifndef PFSPH_CORE_EXACT_SUM_H
#define PFSPH_CORE_EXACT_SUM_H

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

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
  // result does not depend on how the records are split among the threads.
  // Each term is first added, as a signed 53-bit integer mantissa, to a 64-bit bin of its
  // quantity and binade (no shift, no branch); every kFlush records the touched bins are moved
  // into the limbs, before a bin could overflow (kFlush 2^53 < 2^63).
  void add_all(const double *terms, int nitems, int nth, int stride = 0)
  {
    if (stride < n_) stride = n_;
    const size_t w = (size_t) n_ * kLimbs;
    const size_t wb = (size_t) n_ * kStride;
    if (nth < 1) nth = 1;
    if (nth > 1 && nitems < 64 * nth) nth = 1;    // not worth the threads' bins
    if (acc_.size() < w * nth) acc_.resize(w * nth);
    if (bins_.size() < wb * nth) {
      bins_.assign(wb * nth, 0);
      touched_.assign((size_t) n_ * nth, 0);
    }
    std::fill(acc_.begin(), acc_.begin() + w * nth, 0);
#pragma omp parallel num_threads(nth) if (nth > 1)
    {
#ifdef _OPENMP
      const int t = omp_get_thread_num();
      const int nt = omp_get_num_threads();
#else
      const int t = 0, nt = 1;
#endif
      int64_t *mine = &acc_[w * t];
      int64_t *bins = &bins_[wb * t];
      uint32_t *touched = &touched_[(size_t) n_ * t];
      // the same static split as an omp for: contiguous blocks in thread order
      const int lo = (int) ((int64_t) nitems * t / nt), hi = (int) ((int64_t) nitems * (t + 1) / nt);
      for (int start = lo; start < hi; start += kFlush) {
        const int end = std::min(hi, start + kFlush);
        for (int i = start; i < end; i++) {
          const double *rec = &terms[(size_t) stride * i];
          for (int k = 0; k < n_; k++) bin(&bins[(size_t) k * kStride], touched[k], rec[k]);
        }
        for (int k = 0; k < n_; k++) {
          flush(&bins[(size_t) k * kStride], touched[k], &mine[(size_t) k * kLimbs]);
          touched[k] = 0;
        }
      }
    }
    for (int t = 1; t < nth; t++)
      for (size_t l = 0; l < w; l++) acc_[l] += acc_[w * t + l];
  }

  // the local sums only (no communication; the unit tests use it)
  void local(double *out)
  {
    for (int k = 0; k < n_; k++) {
      normalise(&acc_[(size_t) k * kLimbs]);
      out[k] = to_double(&acc_[(size_t) k * kLimbs]);
    }
  }

  // the normalised local limbs (n() * kLimbs int64), ready to be summed over ranks: with every
  // limb but the last in [0, 2^32), a sum over ranks cannot overflow
  const int64_t *limbs()
  {
    for (int k = 0; k < n_; k++) normalise(&acc_[(size_t) k * kLimbs]);
    return acc_.data();
  }
  int n() const { return n_; }
  size_t size() const { return (size_t) n_ * kLimbs; }

  // the doubles of limb sums over ranks (n() * kLimbs int64, modified), identical on every rank
  void finish(int64_t *summed, double *out) const
  {
    for (int k = 0; k < n_; k++) {
      int64_t *a = &summed[(size_t) k * kLimbs];
      normalise(a);
      out[k] = to_double(a);
    }
  }

 private:
  // a bin per binade: bin p holds mantissas of weight 2^(p - 1074); 2046 of them hold every
  // finite double, bin 2046 takes inf/nan (ignored, as by deposit)
  static constexpr int kBins = 2048;
  // the bins of one quantity are kStride apart: not a multiple of 4 KiB, so that the bins the
  // quantities of one record use do not alias in the store buffer (which slows this loop 2x)
  static constexpr int kStride = kBins + 40;
  static constexpr int kBlock = 64;     // bins per bit of the touched mask (32 bits cover them)
  static constexpr int kFlush = 512;    // records between flushes: |bin| <= 512 (2^53 - 1) < 2^62

  int n_;
  std::vector<int64_t> acc_;         // nth slices of n_ kLimbs limbs; slice 0 holds the sums
  std::vector<int64_t> bins_;        // nth slices of n_ sets of bins, zero between calls
  std::vector<uint32_t> touched_;    // nth slices of n_ masks of the blocks of bins in use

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
  static void flush(int64_t *bins, uint32_t touched, int64_t *a)
  {
    for (uint32_t m = touched; m; m &= m - 1) {
      const int blk = __builtin_ctz(m);
      for (int p = blk * kBlock; p < (blk + 1) * kBlock; p++) {
        if (bins[p] == 0) continue;
        if (p < kBins - 2) deposit_at(a, bins[p], p);
        bins[p] = 0;
      }
    }
  }

  // a signed integer (|value| < 2^63) of weight 2^(pos - 1074) into its three limbs
  static void deposit_at(int64_t *a, int64_t value, int pos)
  {
    const uint64_t mag = value < 0 ? (uint64_t) 0 - (uint64_t) value : (uint64_t) value;
    const int limb = pos / kDigit;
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

  // carries upwards: limbs 0 .. kLimbs-2 in [0, 2^32), the last one signed
  static void normalise(int64_t *a)
  {
    for (int l = 0; l < kLimbs - 1; l++) {
      const int64_t carry = a[l] >> kDigit;    // floor division by 2^32 (arithmetic shift)
      a[l] -= carry * (INT64_C(1) << kDigit);
      a[l + 1] += carry;
    }
  }

  // the normalised number sum_l a[l] 2^(32 l - 1074), correctly rounded to the nearest double
  // (ties to even) from its leading 96 bits and a sticky bit of the rest; deterministic, so
  // every rank gets the same double
  static double to_double(const int64_t *a)
  {
    int64_t m[kLimbs];
    const bool negative = a[kLimbs - 1] < 0;
    for (int l = 0; l < kLimbs; l++) m[l] = negative ? -a[l] : a[l];
    if (negative) normalise(m);
    int top = kLimbs - 1;
    while (top > 0 && m[top] == 0) top--;
    const int lo = top >= 2 ? top - 2 : 0;
    unsigned __int128 lead = 0;
    for (int l = top; l >= lo; l--) lead = (lead << kDigit) | (uint64_t) m[l];
    bool sticky = false;
    for (int l = lo - 1; l >= 0; l--) sticky |= (m[l] != 0);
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
