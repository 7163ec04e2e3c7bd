#pragma once
// Big arrays of the accel component ask for transparent huge pages before
// they are first written: on the virtual machines we run on, each 4 KiB
// first-touch fault costs tens of microseconds, so a 100 MB scene would
// spend most of its build time in the kernel. With THP in "madvise" mode the
// hint turns ~500 faults per MB into one per 2 MB.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "../../kernel/src/huge_hint.h"
#include "hmesh/pod_vector.h"

namespace hmesh::accel_detail {

using ::hmesh::PodVector;

/// A vector whose resize() leaves trivial elements unwritten (the kernel's
/// PodVector), so resize() does not write the whole array in one thread: the
/// big arrays are first written, and their pages faulted in, by the parallel
/// passes that fill them.
template <class T>
using Buffer = PodVector<T>;

/// Fresh storage for n elements of v (old contents dropped), hinted.
template <class V>
void reserve_hinted(V& v, std::size_t n) {
  V fresh;
  fresh.reserve(n);
  ::hmesh::detail::hint_huge_pages(fresh.data(), n * sizeof(typename V::value_type));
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

/// v[i] = value for every i, in parallel (first touch from every thread).
template <class V, class T>
void fill_parallel(V& v, const T& value) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, v.size(), 65536), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) v[i] = value;
  });
}

}  // namespace hmesh::accel_detail
