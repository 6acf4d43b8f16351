#pragma once
// A large vector reserved so that the kernel backs it with 2 MiB pages where it can
// (madvise MADV_HUGEPAGE, before the first touch): a 10^6-sample copy is 24 MB, 6000 page
// faults of 4 KiB otherwise, a tenth of a CSV calibration's CPU. Only a hint: where the
// kernel declines, or off Linux, the vector is an ordinary reserved one.
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace imucal::detail {

template <class T>
void reserve_in_huge_pages(std::vector<T>* v, std::size_t n) {
  v->reserve(n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const std::uintptr_t lo = reinterpret_cast<std::uintptr_t>(v->data()), hi = lo + n * sizeof(T);
  const std::uintptr_t first = (lo + kHuge - 1) & ~(kHuge - 1), last = hi & ~(kHuge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#endif
}

}  // namespace imucal::detail
