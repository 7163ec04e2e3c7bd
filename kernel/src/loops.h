#pragma once
// When the kernel's loops go parallel. A oneTBB loop whose range splits
// spawns tasks, which wakes a sleeping worker thread; on a small mesh that
// wake-up, the worker's spinning afterwards and the cache lines moving
// between cores cost more than the share of the work the worker takes (the
// batch pipeline on the 3.5 k-vertex bunny, 20.9 k halfedges: load, two
// operations and save took about 40 % longer with two oneTBB threads than
// with one). So every loop of the loaders, writers, builder and kernel
// operations asks here first, and below kSerialBelow elements runs its body
// once over the whole range on the calling thread, without entering oneTBB.
//
// The bodies handed to these helpers compute each element on its own (or
// per chunk of a partition that does not depend on the thread count), so the
// results are the same bits either way, for any thread count.
#include <algorithm>
#include <cstddef>
#include <iterator>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

namespace hmesh::detail {

/// Loops over fewer elements than this run on the calling thread. At this
/// size one pass of a typical kernel loop (a few ns per element) takes some
/// tens of microseconds, about what waking a second thread and moving the
/// data to its core costs on the 2-vCPU test machine (see the README's batch
/// paragraph of 15 December, batch6, for the measurements).
inline constexpr std::size_t kSerialBelow = std::size_t{1} << 15;

/// True when a loop over `work` elements should run on the calling thread.
constexpr bool run_serially(std::size_t work) { return work < kSerialBelow; }

/// body(r) over [0, n): one call with the whole range on the calling thread
/// when n is small, else tbb::parallel_for over blocks of at least `grain`.
template <class I, class Body>
void for_range(I n, std::size_t grain, const Body& body) {
  if (n == 0) return;
  if (run_serially(static_cast<std::size_t>(n))) {
    body(tbb::blocked_range<I>(I{0}, n));
    return;
  }
  tbb::parallel_for(tbb::blocked_range<I>(I{0}, n, grain), body);
}

/// f(i) for i in [0, n) where the n pieces (chunks, buckets, blocks) hold
/// `work` elements together: in order on the calling thread when that is
/// small or there is only one piece, else one task per piece.
template <class F>
void for_each_piece(std::size_t n, std::size_t work, const F& f) {
  if (n <= 1 || run_serially(work)) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  tbb::parallel_for(std::size_t{0}, n, f);
}

/// tbb::parallel_reduce over [0, n) for order-independent reductions
/// (counts, flags, minima); one body call on the calling thread when small.
template <class I, class T, class Body, class Join>
T reduce_range(I n, std::size_t grain, T identity, const Body& body, const Join& join) {
  if (run_serially(static_cast<std::size_t>(n))) return body(tbb::blocked_range<I>(I{0}, n), identity);
  return tbb::parallel_reduce(tbb::blocked_range<I>(I{0}, n, grain), identity, body, join);
}

/// Sort [first, last) by less: std::sort on the calling thread when short,
/// else tbb::parallel_sort. Only for total orders (no two elements equivalent),
/// where every sort gives the same sequence.
template <class It, class Less>
void sort_range(It first, It last, const Less& less) {
  if (run_serially(static_cast<std::size_t>(std::distance(first, last))))
    std::sort(first, last, less);
  else
    tbb::parallel_sort(first, last, less);
}

/// The functions one after another on the calling thread when `work` is
/// small, else side by side (tbb::parallel_invoke).
template <class... F>
void invoke(std::size_t work, const F&... f) {
  if (run_serially(work)) {
    (f(), ...);
    return;
  }
  tbb::parallel_invoke(f...);
}

/// Tests only: while a KeepParallel lives on a thread, one_thread_below()
/// called there runs its function as it is, so that the tests' small meshes
/// still go through the parallel code they compare across thread counts.
inline thread_local int t_keep_parallel = 0;
struct KeepParallel {
  KeepParallel() { ++t_keep_parallel; }
  ~KeepParallel() { --t_keep_parallel; }
  KeepParallel(const KeepParallel&) = delete;
  KeepParallel& operator=(const KeepParallel&) = delete;
};

/// f() with oneTBB narrowed to the calling thread (an arena of one slot)
/// when the mesh has fewer than `below` allocated halfedges: for the
/// operations whose loops are, on such a mesh, too short for a second thread
/// to pay for its wake-ups, spinning and the cache lines moving to it, even
/// where single loops pass kSerialBelow. The operations give the same bits
/// for any thread count, so this changes only the time. Exceptions pass
/// through to the caller.
template <class F>
void one_thread_below(std::size_t halfedges, std::size_t below, const F& f) {
  if (halfedges >= below || t_keep_parallel != 0 || tbb::this_task_arena::max_concurrency() <= 1) {
    f();
    return;
  }
  tbb::task_arena arena(1);
  arena.execute(f);
}

}  // namespace hmesh::detail
