#pragma once
// Big arrays of the accel component ask for transparent huge pages before
// they are first written: on the virtual machines we run on, each 4 KiB
// first-touch fault costs tens of microseconds, so a 100 MB scene would
// spend most of its build time in the kernel. With THP in "madvise" mode the
// hint turns ~500 faults per MB into one per 2 MB.
#include <sys/mman.h>

#include <cstddef>
#include <cstdint>

namespace hmesh::accel_detail {

/// Fresh storage for n elements of v (old contents dropped), hinted.
template <class V>
void reserve_hinted(V& v, std::size_t n) {
  constexpr std::uintptr_t kPage = std::uintptr_t{1} << 21;
  V fresh;
  fresh.reserve(n);
  const std::size_t bytes = n * sizeof(typename V::value_type);
  if (bytes >= 2 * kPage) {
    const auto p = reinterpret_cast<std::uintptr_t>(fresh.data());
    const std::uintptr_t lo = (p + kPage - 1) & ~(kPage - 1), hi = (p + bytes) & ~(kPage - 1);
    if (hi > lo) ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  }
  v.swap(fresh);
}

/// v.assign(n, value) into hinted storage.
template <class V, class T>
void assign_hinted(V& v, std::size_t n, const T& value) {
  reserve_hinted(v, n);
  v.assign(n, value);
}

/// v.resize(n) (default-constructed elements) into hinted storage.
template <class V>
void resize_hinted(V& v, std::size_t n) {
  reserve_hinted(v, n);
  v.resize(n);
}

}  // namespace hmesh::accel_detail
