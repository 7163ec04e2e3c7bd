#pragma once
// Large scratch and result arrays get the transparent huge-page hint before
// their first touch: on virtual machines a 4 KiB first-touch page fault costs
// tens of microseconds, more than filling the page.
#include <sys/mman.h>

#include <cstddef>
#include <algorithm>
#include <cstdint>

namespace hmesh::detail {

/// v.resize(n), with the huge-page hint on the new storage first.
template <class V>
void resize_huge(V& v, std::size_t n) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  v.reserve(n);
  const std::size_t bytes = n * sizeof(typename V::value_type);
  if (bytes >= 2 * kHuge) {
    const auto p = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t lo = (p + kHuge - 1) & ~(kHuge - 1), hi = (p + bytes) & ~(kHuge - 1);
    if (hi > lo) ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  }
  v.resize(n);
}

}  // namespace hmesh::detail

namespace hmesh::detail {

/// v = n copies of x, with the huge-page hint before the first touch.
template <class V, class T>
void assign_huge(V& v, std::size_t n, const T& x) {
  v.clear();
  resize_huge(v, n);
  if (!(x == typename V::value_type{})) std::fill(v.begin(), v.end(), x);
}

}  // namespace hmesh::detail
