/* pfsph -- global sums that do not depend on the order of their terms, so that results are
 * bitwise identical on any number of MPI ranks and after a restart (which reorders particles).
 *
 * Each term is scaled by a power of two chosen from the global maximum of its quantity and
 * accumulated exactly as a 128-bit integer; the integer sums are reduced with MPI and converted
 * back once.  The resolution is 2^-(125 - log2 N) of the largest term: about 1e-31 relative at
 * a million particles, far below double round-off.  Two collective calls per sum. */
#ifndef PFSPH_REPRODUCIBLE_SUM_H
#define PFSPH_REPRODUCIBLE_SUM_H

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace pfsph {

class ReproducibleSum {
 public:
  ReproducibleSum(int n, double nterms_global) : n_(n), maxabs_(n, 0.0), scale_(n, 1.0), acc_(n, 0)
  {
    headroom_ = 125 - (int) std::ceil(std::log2(nterms_global + 2.0));
  }

  // first pass: every term of quantity k
  void observe(int k, double v) { maxabs_[k] = std::max(maxabs_[k], std::fabs(v)); }

  // after the first pass, on every rank
  void reduce_scales(MPI_Comm comm)
  {
    std::vector<double> all(n_);
    MPI_Allreduce(maxabs_.data(), all.data(), n_, MPI_DOUBLE, MPI_MAX, comm);
    for (int k = 0; k < n_; k++) {
      int e = 0;
      if (all[k] > 0.0) std::frexp(all[k], &e);
      scale_[k] = std::ldexp(1.0, headroom_ - e);
    }
  }

  // second pass: the same terms again
  void add(int k, double v) { acc_[k] += to_int128(v * scale_[k]); }

  // both passes over nitems records of n_ terms each (terms[n_ * i + k]) on nth threads: the
  // maxima and the integer sums do not depend on how the records are split among threads
  void observe_all(const double *terms, int nitems, int nth)
  {
    #pragma omp parallel num_threads(nth) if (nth > 1)
    {
      std::vector<double> mx(n_, 0.0);
      #pragma omp for schedule(static)
      for (int i = 0; i < nitems; i++)
        for (int k = 0; k < n_; k++) mx[k] = std::max(mx[k], std::fabs(terms[(size_t) n_ * i + k]));
      #pragma omp critical(pfsph_rsum)
      for (int k = 0; k < n_; k++) maxabs_[k] = std::max(maxabs_[k], mx[k]);
    }
  }
  void add_all(const double *terms, int nitems, int nth)
  {
    #pragma omp parallel num_threads(nth) if (nth > 1)
    {
      std::vector<__int128> acc(n_, 0);
      #pragma omp for schedule(static)
      for (int i = 0; i < nitems; i++)
        for (int k = 0; k < n_; k++) acc[k] += to_int128(terms[(size_t) n_ * i + k] * scale_[k]);
      #pragma omp critical(pfsph_rsum)
      for (int k = 0; k < n_; k++) acc_[k] += acc[k];
    }
  }

  // the sums, identical on every rank whatever the order of the terms
  void reduce_sums(MPI_Comm comm, double *out)
  {
    std::vector<__int128> all(n_);
    MPI_Op op;
    MPI_Op_create(&sum_int128, 1, &op);
    MPI_Datatype type;
    MPI_Type_contiguous(sizeof(__int128), MPI_BYTE, &type);
    MPI_Type_commit(&type);
    MPI_Allreduce(acc_.data(), all.data(), n_, type, op, comm);
    MPI_Type_free(&type);
    MPI_Op_free(&op);
    for (int k = 0; k < n_; k++) out[k] = (double) all[k] / scale_[k];
  }

  // y (|y| < 2^126) truncated to an integer, exactly, from its bits: y = m 2^e with the 53-bit
  // integer mantissa m, so the result is m shifted by e (no library conversion, no division)
  static __int128 to_int128(double y)
  {
    uint64_t bits;
    std::memcpy(&bits, &y, sizeof(bits));
    const int biased = (int) ((bits >> 52) & 0x7ff);
    if (biased == 0) return 0;    // zero or subnormal: |y| < 1
    const uint64_t mant = (bits & ((UINT64_C(1) << 52) - 1)) | (UINT64_C(1) << 52);
    const int e = biased - 1075;    // y = mant 2^e
    __int128 r;
    if (e >= 0) r = (__int128) mant << e;
    else if (e > -53) r = (__int128) (mant >> -e);
    else r = 0;
    return (bits >> 63) ? -r : r;
  }

 private:
  static constexpr __int128 two64_int() { return (__int128) 1 << 64; }
  static void sum_int128(void *in, void *inout, int *len, MPI_Datatype *)
  {
    auto a = static_cast<__int128 *>(in);
    auto b = static_cast<__int128 *>(inout);
    for (int i = 0; i < *len; i++) b[i] += a[i];
  }
  int n_;
  int headroom_;
  std::vector<double> maxabs_, scale_;
  std::vector<__int128> acc_;
};

}    // namespace pfsph
#endif
