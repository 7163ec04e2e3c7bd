// The floor under triangulate's growth: what first-touching the memory it adds
// costs on this machine, with nothing else done.
//
// triangulate of bench_repair's mesh 1 (the armadillo Loop-subdivided three
// times, then Catmull-Clark once: 8 302 080 quads) cuts every quad once, and
// each cut adds 38 bytes to the mesh's arrays: 2 halfedges in each of the four
// halfedge arrays (next, prev, vert, face: 32 bytes), one face in f_last
// (4 bytes) and one alive byte for the new edge and one for the new face.
// BM_first_touch_growth allocates that many bytes with the hints
// triangulate's growth uses (detail::reserve_hinted: the huge-page hint on the
// interior) and faults them in from all threads (detail::touch_reserved, one
// write per 4 KiB page), then frees them. Nothing is copied or filled.
//
// Arguments: threads (1, 2) and pause: 0 = back to back, so every iteration
// after the first gets back the pages the previous one freed a moment ago (the
// cheap case), 1 = an untimed 6 s sleep before each iteration, long enough for
// the hypervisor's free page reporting to take freed memory back, so the pages
// are fresh to the guest again (the expensive case). Not in the smoke set.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include <hmesh/threads.h>

#include "../parallel/src/huge_pages.h"

namespace {

constexpr std::size_t kCuts = 8302080;      // quads of bench_repair's mesh 1
constexpr std::size_t kBytesPerCut = 38;    // see above
constexpr std::size_t kBytes = kCuts * kBytesPerCut;

void BM_first_touch_growth(benchmark::State& st) {
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  const bool pause = st.range(1) != 0;
  for (auto _ : st) {
    if (pause) std::this_thread::sleep_for(std::chrono::seconds(6));
    std::vector<std::uint32_t> v;
    const auto t0 = std::chrono::steady_clock::now();
    hmesh::detail::reserve_hinted(v, kBytes / sizeof(std::uint32_t));
    hmesh::detail::touch_reserved(v, 0, kBytes / sizeof(std::uint32_t) * sizeof(std::uint32_t));
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(v.data());
    benchmark::ClobberMemory();
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  st.counters["threads"] = hmesh::num_threads();
  st.counters["MiB"] = static_cast<double>(kBytes) / (1 << 20);
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations() * kBytes));
}

}  // namespace

BENCHMARK(BM_first_touch_growth)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "pause"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(3);
