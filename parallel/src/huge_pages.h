#pragma once
// Large scratch and result arrays get the transparent huge-page hint before
// their first touch: on virtual machines a 4 KiB first-touch page fault costs
// tens of microseconds, more than filling the page.
#include <sys/mman.h>

#include <cstddef>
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

/// Grow v to n elements (n >= v.size()): the old values are copied into new
/// storage with the huge-page hint, the old storage is freed before the new
/// tail is zeroed, so the tail's first touch can reuse the pages just
/// released (on virtual machines, pages the guest touched recently fault far
/// faster than fresh ones).
template <class V>
void grow_huge(V& v, std::size_t n) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  V w;
  w.reserve(n);
  const std::size_t bytes = n * sizeof(typename V::value_type);
  if (bytes >= 2 * kHuge) {
    const auto p = reinterpret_cast<std::uintptr_t>(w.data());
    const std::uintptr_t lo = (p + kHuge - 1) & ~(kHuge - 1), hi = (p + bytes) & ~(kHuge - 1);
    if (hi > lo) ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  }
  w.insert(w.end(), v.begin(), v.end());
  V().swap(v);
  w.resize(n);
  v.swap(w);
}

}  // namespace hmesh::detail
