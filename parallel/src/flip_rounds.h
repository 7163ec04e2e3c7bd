#pragma once
// Helpers shared by the round-based parallel edits (edge flips, quadric
// simplification): counter-based random numbers, sortable keys and a
// lock-free minimum, thread-local lists.
#include <atomic>
#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

#include <tbb/enumerable_thread_specific.h>

namespace hmesh::detail {

inline constexpr std::uint64_t kNoKey = ~std::uint64_t{0};

/// splitmix64 finaliser: a good 64-bit mix of x.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
/// Counter-based hash of (stream, a, b): the same inputs give the same bits on
/// every run and thread.
inline std::uint64_t hash3(std::uint64_t stream, std::uint64_t a, std::uint64_t b) {
  return mix64(mix64(mix64(stream) ^ a) ^ b);
}
/// Uniform in [0, 1) from a hash.
inline double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// Order-preserving map of a float to uint32 (smaller float, smaller value).
inline std::uint32_t sortable(float f) {
  std::uint32_t u = std::bit_cast<std::uint32_t>(f);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}
/// Key: cost in the high half, id in the low half, so ties go to the lower id.
inline std::uint64_t make_key(double cost, std::uint32_t id) {
  return (static_cast<std::uint64_t>(sortable(static_cast<float>(cost))) << 32) | id;
}

inline void atomic_min(std::uint64_t& slot, std::uint64_t k) {
  std::atomic_ref<std::uint64_t> r(slot);
  std::uint64_t cur = r.load(std::memory_order_relaxed);
  while (k < cur && !r.compare_exchange_weak(cur, k, std::memory_order_relaxed)) {
  }
}
inline void atomic_store(std::uint64_t& slot, std::uint64_t k) {
  std::atomic_ref<std::uint64_t>(slot).store(k, std::memory_order_relaxed);
}
/// Set flag to 1; true if this call changed it (the caller "claims" it).
inline bool claim(std::uint8_t& flag) {
  std::atomic_ref<std::uint8_t> r(flag);
  if (r.load(std::memory_order_relaxed)) return false;
  return r.exchange(1, std::memory_order_relaxed) == 0;
}

/// Per-thread vectors, flattened afterwards. The order of the flattened list
/// depends on scheduling; callers use it only as a set.
template <class T>
class ThreadLists {
 public:
  std::vector<T>& local() { return lists_.local(); }
  void flatten_into(std::vector<T>& out) {
    for (auto& l : lists_) {
      out.insert(out.end(), l.begin(), l.end());
      l.clear();
    }
  }

 private:
  tbb::enumerable_thread_specific<std::vector<T>> lists_;
};

}  // namespace hmesh::detail
