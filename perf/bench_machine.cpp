// What this machine's memory gives a second thread, measured beside the
// algorithms' own benchmarks: the ceiling for their 2-thread speed-ups.
// Most of hmesh's passes are bound by memory (streaming arrays, or gathers
// through the halfedge links), and on a shared virtual machine the second
// vCPU does not always bring a second share of memory bandwidth. Compare an
// algorithm's 1 / 2-thread ratio with these ratios from the same run.
//
// Argument: threads 1 and 2 (hmesh::set_num_threads). The arrays are 256 MiB
// of 32-bit words (far beyond any cache): BM_machine_stream_read sums them in
// order, BM_machine_random_gather sums a[idx[i]] for a fixed pseudo-random
// permutation idx (one dependent-free cache miss per element, like a pass
// that reads each halfedge's neighbours). Items = elements read.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <hmesh/threads.h>

namespace {

constexpr std::size_t kWords = std::size_t{1} << 26;

struct Arrays {
  std::vector<std::uint32_t> a, idx;
  Arrays() : a(kWords), idx(kWords) {
    // An odd multiplier modulo a power of two is a permutation.
    for (std::size_t i = 0; i < kWords; ++i) {
      a[i] = static_cast<std::uint32_t>(i);
      idx[i] = static_cast<std::uint32_t>((i * 2654435761u) & (kWords - 1));
    }
  }
};

const Arrays& arrays() {
  static const Arrays arr;
  return arr;
}

template <class Read>
void run(benchmark::State& st, Read read) {
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  const Arrays& arr = arrays();
  std::uint64_t total = 0;
  for (auto _ : st) {
    total = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, kWords, std::size_t{1} << 16), std::uint64_t{0},
        [&](const tbb::blocked_range<std::size_t>& r, std::uint64_t s) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) s += read(arr, i);
          return s;
        },
        [](std::uint64_t x, std::uint64_t y) { return x + y; });
    benchmark::DoNotOptimize(total);
  }
  // Every element once, in any order: the sum of 0 .. kWords - 1.
  if (total != std::uint64_t{kWords} * (kWords - 1) / 2) st.SkipWithError("wrong sum");
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * kWords));
  st.counters["threads"] = hmesh::num_threads();
}

void BM_machine_stream_read(benchmark::State& st) {
  run(st, [](const Arrays& arr, std::size_t i) { return std::uint64_t{arr.a[i]}; });
}
void BM_machine_random_gather(benchmark::State& st) {
  run(st, [](const Arrays& arr, std::size_t i) { return std::uint64_t{arr.a[arr.idx[i]]}; });
}

}  // namespace

BENCHMARK(BM_machine_stream_read)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_machine_random_gather)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()
    ->Unit(benchmark::kMillisecond);
