/* -*- c++ -*- ----------------------------------------------------------
   pfsph: memory for the large arrays that the force loop reads out of order, backed by
   transparent huge pages where the kernel gives them on request

   The flux loop reads each partner's per-particle values, and under 'store lean' each partner's
   row, at addresses that jump across the whole array.  With 4 KiB pages nearly every such read
   of a body above a few MB also misses the TLB.  Linux's usual THP setting ('madvise') gives 2 MiB
   pages only to memory that asked for them before it was first touched: an madvise after the
   array has been filled changes nothing until khugepaged gets round to it.  So the memory is
   asked for here, at allocation, before the vector or the caller writes its first value.

   Only the placement in memory changes, never a value: the bits of a run are the same.  Without
   THP (or outside Linux) this is plain malloc.
------------------------------------------------------------------------- */

#ifndef PFSPH_HUGE_PAGES_H
#define PFSPH_HUGE_PAGES_H

#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace pfsph {

// the unit of a transparent huge page on x86-64 and most aarch64 kernels
constexpr std::size_t kHugePage = std::size_t(2) << 20;

// raw memory of at least `bytes`: from 4 MiB up, aligned to and rounded up to whole huge pages
// and advised as such before it is touched; below that, malloc (a huge page would be mostly
// empty).  Freed with std::free.
inline void *huge_page_alloc(std::size_t bytes)
{
  if (bytes < 2 * kHugePage) return std::malloc(bytes ? bytes : 1);
  const std::size_t size = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void *p = std::aligned_alloc(kHugePage, size);
  if (!p) return nullptr;
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  madvise(p, size, MADV_HUGEPAGE);    // a hint: refused where THP is off, which is fine
#endif
  return p;
}

template <class T> struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U> HugePageAllocator(const HugePageAllocator<U> &) {}
  T *allocate(std::size_t n)
  {
    void *p = huge_page_alloc(n * sizeof(T));
    if (!p) throw std::bad_alloc();
    return static_cast<T *>(p);
  }
  void deallocate(T *p, std::size_t) { std::free(p); }
  template <class U> bool operator==(const HugePageAllocator<U> &) const { return true; }
  template <class U> bool operator!=(const HugePageAllocator<U> &) const { return false; }
};

// a vector whose storage is asked for as huge pages (the bond pools, the ghosts' rows)
template <class T> using BigVector = std::vector<T, HugePageAllocator<T>>;

// empty a vector and give its memory back
template <class V> void release(V &v)
{
  V().swap(v);
}

}    // namespace pfsph
#endif
