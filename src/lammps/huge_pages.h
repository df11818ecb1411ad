/* -*- c++ -*- ----------------------------------------------------------
   pfsph: memory for the large arrays that the force loop reads out of order, backed by
   transparent huge pages where the kernel gives them on request

   The flux loop reads each partner's per-particle values, and under 'store lean' each partner's
   row, at addresses that jump across the whole array.  With 4 KiB pages nearly every such read
   of a body above a few MB also misses the TLB.  Linux's usual THP setting ('madvise') gives 2 MiB
   pages only to memory that asked for them before it was first touched: an madvise after the
   array has been filled changes nothing until khugepaged gets round to it.  So the memory is
   asked for here, at allocation, before the vector writes its first value.  It is mapped for
   itself (mmap), not taken from malloc's heap: glibc serves requests below its (growing) mmap
   threshold from heap memory that may already be faulted in small pages.

   Only the placement in memory changes, never a value: the bits of a run are the same.  Below
   4 MiB, and outside Linux, the memory comes from aligned_alloc, 64-byte aligned (a cache line,
   as LAMMPS's own arrays); a kernel without THP gives the mapping ordinary pages.
------------------------------------------------------------------------- */

#ifndef PFSPH_HUGE_PAGES_H
#define PFSPH_HUGE_PAGES_H

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace pfsph {

// the unit of a transparent huge page on x86-64 (and aarch64 with 4 KiB pages)
constexpr std::size_t kHugePage = std::size_t(2) << 20;
// from this size up an array is mapped in huge pages (a smaller one would leave most of its
// huge page empty)
constexpr std::size_t kHugeFrom = 2 * kHugePage;
constexpr std::size_t kLine = 64;

inline std::size_t round_up(std::size_t bytes, std::size_t unit)
{
  return (bytes + unit - 1) / unit * unit;
}

// raw memory of at least `bytes` (nullptr if there is none); give it back with huge_page_free
// and the same `bytes`
inline void *huge_page_alloc(std::size_t bytes)
{
  if (bytes > SIZE_MAX / 2) return nullptr;
  if (bytes < kHugeFrom) return std::aligned_alloc(kLine, round_up(bytes ? bytes : 1, kLine));
  const std::size_t size = round_up(bytes, kHugePage);
#if defined(__linux__)
  // one huge page more than needed, then the unaligned head and the tail are given back
  void *m = mmap(nullptr, size + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (m == MAP_FAILED) return nullptr;
  const auto at = reinterpret_cast<std::uintptr_t>(m);
  const std::uintptr_t start = round_up(at, kHugePage), end = start + size, mapped_end = at + size + kHugePage;
  if (start > at) munmap(m, start - at);
  if (mapped_end > end) munmap(reinterpret_cast<void *>(end), mapped_end - end);
#if defined(MADV_HUGEPAGE)
  madvise(reinterpret_cast<void *>(start), size, MADV_HUGEPAGE);    // a hint: refused where THP is off
#endif
  return reinterpret_cast<void *>(start);
#else
  return std::aligned_alloc(kHugePage, size);
#endif
}

inline void huge_page_free(void *p, std::size_t bytes)
{
  if (!p) return;
#if defined(__linux__)
  if (bytes >= kHugeFrom) {
    munmap(p, round_up(bytes, kHugePage));
    return;
  }
#endif
  std::free(p);
}

template <class T> struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U> HugePageAllocator(const HugePageAllocator<U> &) {}
  T *allocate(std::size_t n)
  {
    void *p = n <= SIZE_MAX / sizeof(T) ? huge_page_alloc(n * sizeof(T)) : nullptr;
    if (!p) throw std::bad_alloc();
    return static_cast<T *>(p);
  }
  void deallocate(T *p, std::size_t n) { huge_page_free(p, n * sizeof(T)); }
  template <class U> bool operator==(const HugePageAllocator<U> &) const { return true; }
  template <class U> bool operator!=(const HugePageAllocator<U> &) const { return false; }
};

// a vector whose storage is asked for as huge pages (the bond pools, the ghosts' rows, the
// pair style's per-particle values)
template <class T> using BigVector = std::vector<T, HugePageAllocator<T>>;

// empty a vector and give its memory back
template <class V> void release(V &v)
{
  V().swap(v);
}

}    // namespace pfsph
#endif
