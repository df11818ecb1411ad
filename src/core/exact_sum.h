/* pfsph core -- sums that do not depend on the order of their terms, so that global sums are
 * bitwise identical on any number of MPI ranks and threads and after a restart (which reorders
 * particles); docs/theory.md §7.
 *
 * Every double is an integer mantissa m (53 bits) times 2^e, so a sum of doubles is exactly an
 * integer times 2^-1074.  Each quantity is accumulated exactly in a long fixed-point number of
 * 32-bit digits held in 64-bit limbs (kLimbs of them cover every finite double with room for
 * carries): adding a term touches three limbs, and integer addition does not depend on the order.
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

  // the sums of nitems records of n_ values (terms[n_ * i + k] belongs to quantity k), computed
  // on nth threads, replacing the previous ones; the buffers are kept between calls, and the
  // result does not depend on how the records are split among the threads
  void add_all(const double *terms, int nitems, int nth)
  {
    const size_t w = (size_t) n_ * kLimbs;
    if (nth < 1) nth = 1;
    if (acc_.size() < w * nth) acc_.resize(w * nth);
    std::fill(acc_.begin(), acc_.begin() + w * nth, 0);
#pragma omp parallel num_threads(nth) if (nth > 1)
    {
#ifdef _OPENMP
      int64_t *mine = &acc_[w * omp_get_thread_num()];
#else
      int64_t *mine = acc_.data();
#endif
#pragma omp for schedule(static)
      for (int i = 0; i < nitems; i++)
        for (int k = 0; k < n_; k++) deposit(&mine[(size_t) k * kLimbs], terms[(size_t) n_ * i + k]);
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
  int n_;
  std::vector<int64_t> acc_;    // nth slices of n_ kLimbs limbs; slice 0 holds the sums

  // a finite double into its three limbs (each change below 2^32 in magnitude: 2^31 terms per
  // limb before a 64-bit limb could overflow, far more than any rank holds)
  static void deposit(int64_t *a, double y)
  {
    uint64_t bits;
    std::memcpy(&bits, &y, sizeof(bits));
    const int biased = (int) ((bits >> 52) & 0x7ff);
    uint64_t mant = bits & ((UINT64_C(1) << 52) - 1);
    if (biased == 0x7ff) return;    // inf/nan never reach here (J and forces are checked)
    int pos;                        // y = +- mant 2^(pos - 1074)
    if (biased == 0) {
      if (mant == 0) return;
      pos = 0;
    } else {
      mant |= UINT64_C(1) << 52;
      pos = biased - 1;
    }
    const int limb = pos / kDigit;
    const unsigned __int128 v = (unsigned __int128) mant << (pos % kDigit);
    const int64_t d0 = (int64_t) (uint64_t) (v & 0xffffffffu);
    const int64_t d1 = (int64_t) (uint64_t) ((v >> 32) & 0xffffffffu);
    const int64_t d2 = (int64_t) (uint64_t) (v >> 64);
    if (bits >> 63) {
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
