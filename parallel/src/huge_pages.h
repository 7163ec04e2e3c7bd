#pragma once
// Large scratch and result arrays get the transparent huge-page hint before
// their first touch: on virtual machines a 4 KiB first-touch page fault costs
// tens of microseconds, more than filling the page.
#include <sys/mman.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "hmesh/pod_vector.h"

#include "../../kernel/src/huge_hint.h"

namespace hmesh::detail {

/// First touch of the bytes [from, to) of v's reserved storage from all
/// threads, one byte per 4 KiB page (a page fault costs far more than
/// writing the page, and faults taken by one thread would serialise a
/// parallel algorithm); the bytes are overwritten when the elements are
/// constructed.
template <class V>
void touch_reserved(V& v, std::size_t from, std::size_t to) {
  char* const base = reinterpret_cast<char*>(v.data());
  constexpr std::size_t kPage = 4096, kChunk = std::size_t{2} << 20;
  const std::size_t first = from / kChunk, last = (to + kChunk - 1) / kChunk;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(first, last, 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t c = r.begin(); c != r.end(); ++c) {
                        const std::size_t end = std::min(to, (c + 1) * kChunk);
                        for (std::size_t b = std::max(from, c * kChunk); b < end; b += kPage)
                          base[b] = 0;
                      }
                    });
}

/// v.reserve(n), with the huge-page hint on the 2 MiB-aligned interior of the
/// storage (before its first touch, where the storage is new).
template <class V>
void reserve_hinted(V& v, std::size_t n) {
  v.reserve(n);
  hint_huge_pages(v.data(), n * sizeof(typename V::value_type));
}

/// v.resize(n), with the huge-page hint on the new storage first; large
/// fresh storage is faulted in by all threads before resize() fills it.
template <class V>
void resize_huge(V& v, std::size_t n) {
  const std::size_t old_bytes = v.size() * sizeof(typename V::value_type);
  const std::size_t bytes = n * sizeof(typename V::value_type);
  const bool fresh = v.capacity() < n;
  reserve_hinted(v, n);
  if (fresh && bytes >= (std::size_t{1} << 20)) touch_reserved(v, old_bytes, bytes);
  v.resize(n);
}

}  // namespace hmesh::detail

namespace hmesh::detail {

/// v = n copies of x, with the huge-page hint before the first touch (a
/// std::vector's resize() has written zeros already; a PodVector's has not).
template <class V, class T>
void assign_huge(V& v, std::size_t n, const T& x) {
  using E = typename V::value_type;
  v.clear();
  resize_huge(v, n);
  if (std::is_same_v<V, PodVector<E>> || !(x == E{})) std::fill(v.begin(), v.end(), x);
}

/// Grow v to n elements (n >= v.size(), new ones = fill) into new storage that
/// reuses v's pages: the new tail (fresh memory in any case) is faulted in
/// from all threads, then the old values are appended 2 MiB at a time, and
/// each 2 MiB-aligned stretch of the old storage that has been copied is given
/// back to the kernel at once (madvise MADV_DONTNEED), so the next pages the
/// copy touches can be those. On virtual machines a page the guest used a
/// moment ago faults several times faster than a fresh one, so this needs
/// fresh memory only for the growth itself, not for a whole second copy.
/// The first 2 MiB of the old storage (where the allocator keeps its
/// bookkeeping) is left alone and freed with the rest at the end.
template <class V>
void grow_copying(V& v, std::size_t n, typename V::value_type fill = {}) {
  using T = typename V::value_type;
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  constexpr std::size_t kStep = kHuge / sizeof(T);
  V w;
  reserve_hinted(w, n);
  const std::size_t old_n = v.size();
  touch_reserved(w, old_n * sizeof(T), n * sizeof(T));
  const auto base = reinterpret_cast<std::uintptr_t>(v.data());
  std::uintptr_t released = (base & ~(kHuge - 1)) + kHuge;  // first page kept
  for (std::size_t i = 0; i < old_n; i += kStep) {
    const std::size_t e = std::min(old_n, i + kStep);
    w.insert(w.end(), v.begin() + static_cast<std::ptrdiff_t>(i), v.begin() + static_cast<std::ptrdiff_t>(e));
    const std::uintptr_t done = (base + e * sizeof(T)) & ~(kHuge - 1);
    if (done > released) {
      ::madvise(reinterpret_cast<void*>(released), done - released, MADV_DONTNEED);
      released = done;
    }
  }
  V().swap(v);
  w.resize(n, fill);
  v.swap(w);
}

/// Move the `bytes` (a multiple of 2 MiB) at src into the mapping at dst,
/// both 2 MiB-aligned anonymous memory of PageAllocator: the kernel moves
/// the pages (mremap), which needs no copy and no zeroing of fresh pages.
/// MREMAP_DONTUNMAP leaves src mapped (empty), so that no other mapping can
/// take its place before its owner unmaps it. One call when src is one
/// mapping; else (src was itself partly moved into) 2 MiB at a time, each
/// copied where the kernel refuses to move it.
inline void move_pages(void* dst, void* src, std::size_t bytes) {
  constexpr std::size_t kHuge = std::size_t{2} << 20;
  constexpr int kFlags = MREMAP_MAYMOVE | MREMAP_FIXED | MREMAP_DONTUNMAP;
  if (bytes == 0 || ::mremap(src, bytes, bytes, kFlags, dst) != MAP_FAILED) return;
  for (std::size_t off = 0; off < bytes; off += kHuge) {
    char* d = static_cast<char*>(dst) + off;
    char* s = static_cast<char*>(src) + off;
    if (::mremap(s, kHuge, kHuge, kFlags, d) == MAP_FAILED) std::memcpy(d, s, kHuge);
  }
}

/// Grow a PodVector whose old and new storage PageAllocator maps itself:
/// the whole 2 MiB pages of the old values are moved into the new storage
/// (move_pages), the rest (under 2 MiB) is copied. False (and v unchanged)
/// otherwise. With fill null the new elements are left unset (their pages
/// are faulted in, from all threads, either way).
template <class T>
bool grow_by_moving_pages(PodVector<T>& v, std::size_t n, const T* fill) {
  constexpr std::size_t kHuge = std::size_t{2} << 20;
  if (!PageAllocator<T>::mapped(v.capacity()) || !PageAllocator<T>::mapped(n) || n < v.size()) return false;
  PodVector<T> w;
  w.reserve(n);  // 2 MiB-aligned, as v's storage
  const std::size_t old_n = v.size(), bytes = old_n * sizeof(T), moved = bytes & ~(kHuge - 1);
  move_pages(w.data(), v.data(), moved);
  std::memcpy(reinterpret_cast<char*>(w.data()) + moved, reinterpret_cast<const char*>(v.data()) + moved,
              bytes - moved);
  w.resize(old_n);  // no writes: PodVector leaves new elements as they are
  touch_reserved(w, bytes, n * sizeof(T));
  PodVector<T>().swap(v);
  if (fill)
    w.resize(n, *fill);
  else
    w.resize(n);
  v.swap(w);
  return true;
}

/// Grow v to n elements, the new ones = fill: by moving pages where v is a
/// large PodVector (grow_by_moving_pages), else by grow_copying().
template <class V>
void grow_huge(V& v, std::size_t n, typename V::value_type fill = {}) {
  using T = typename V::value_type;
  if constexpr (std::is_same_v<V, PodVector<T>>) {
    if (grow_by_moving_pages(v, n, &fill)) return;
  }
  grow_copying(v, n, fill);
}

/// grow_huge() of a PodVector whose new elements the caller writes all of:
/// where the pages are moved, they are not filled first.
template <class T>
void grow_unset(PodVector<T>& v, std::size_t n) {
  if (!grow_by_moving_pages(v, n, static_cast<const T*>(nullptr))) grow_copying(v, n);
}

}  // namespace hmesh::detail
