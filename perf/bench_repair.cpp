// Benchmarks of triangulation, repair, face loops and Delaunay triangulation.
//
// Arguments are (threads, mesh) where a mesh applies: threads 1 and 2
// (hmesh::set_num_threads). Meshes, built once and cached:
//   0 = the shared armadillo, Catmull-Clark-subdivided once (130 k quads);
//   1 = the shared armadillo Loop-subdivided three times and then
//       Catmull-Clark-subdivided once (8.3 M quads; the large mesh);
//   2 = the generated 2.8 M-triangle torus (perf_support), for the repair
//       functions, and 3 = the largest real mesh of HMESH_DATA_DIR.
// The copy of the input is not timed (manual wall time around the operation
// alone); items = input faces (points for from_points, which takes 100 k and
// 1 M hashed points in the unit square).
#include <chrono>
#include <cstdint>
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include <hmesh/delaunay.h>
#include <hmesh/face_loops.h>
#include <hmesh/io.h>
#include <hmesh/manifold.h>
#include <hmesh/repair.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>
#include <hmesh/triangulate.h>

#include "perf_support.h"

namespace {

using hmesh::Manifold;
namespace perf = hmesh::perf;

constexpr int kArmaCC = 0, kArmaLoop3CC = 1, kTorus = 2, kReal = 3;

std::string armadillo_path() {
  return std::string(HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj";
}

bool available(int id) {
  if (id == kTorus) return perf::available(perf::kTorus);
  if (id == kReal) return perf::available(perf::kReal);
  std::error_code ec;
  return std::filesystem::is_regular_file(armadillo_path(), ec);
}

const Manifold& mesh(int id) {
  if (id == kTorus) return perf::mesh(perf::kTorus);
  if (id == kReal) return perf::mesh(perf::kReal);
  static std::unique_ptr<Manifold> cache[2];
  if (!cache[id]) {
    Manifold a = hmesh::load(armadillo_path());
    if (id == kArmaLoop3CC)
      for (int i = 0; i < 3; ++i) hmesh::loop_subdivide(a);
    hmesh::cc_subdivide(a);
    cache[id] = std::make_unique<Manifold>(std::move(a));
  }
  return *cache[id];
}

std::string name(int id) {
  switch (id) {
    case kArmaCC: return "armadillo-cc-130k";
    case kArmaLoop3CC: return "armadillo-loop3-cc-8.3M";
    case kTorus: return perf::name(perf::kTorus);
    default: return perf::name(perf::kReal);
  }
}

const Manifold* prepare(benchmark::State& st) {
  static std::deque<std::string> messages;  // SkipWithError may keep the pointer
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  const int id = static_cast<int>(st.range(1));
  if (!available(id)) {
    messages.push_back("mesh " + std::to_string(id) + " not available (set HMESH_DATA_DIR)");
    st.SkipWithError(messages.back().c_str());
    return nullptr;
  }
  try {
    const Manifold* m = &mesh(id);
    st.SetLabel(name(id));
    st.counters["threads"] = hmesh::num_threads();
    st.counters["faces"] = static_cast<double>(m->no_faces());
    return m;
  } catch (const std::exception& e) {
    messages.push_back(std::string("setup failed: ") + e.what());
    st.SkipWithError(messages.back().c_str());
    return nullptr;
  }
}

/// Copy the input (untimed), time op on the copy alone.
template <class Op>
void run(benchmark::State& st, Op&& op) {
  const Manifold* ref = prepare(st);
  if (!ref) return;
  std::size_t out_faces = 0;
  for (auto _ : st) {
    Manifold m = *ref;
    const auto t0 = std::chrono::steady_clock::now();
    op(m);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(m.position_array().data());
    benchmark::ClobberMemory();
    out_faces = m.no_faces();
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  st.counters["out_faces"] = static_cast<double>(out_faces);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(ref->no_faces()));
}

void BM_triangulate(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::triangulate(m); }); }
void BM_remove_caps(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::remove_caps(m); }); }
void BM_remove_needles(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::remove_needles(m); }); }
void BM_kill_degenerate_face_loops(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::kill_degenerate_face_loops(m); });
}

/// range(1) points in the unit square (counter-based hash, no RNG state), heights
/// from the hash too.
void BM_from_points(benchmark::State& st) {
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  const auto n = static_cast<std::size_t>(st.range(1));
  std::vector<hmesh::Vec3> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto h = [](std::uint64_t x) {
      x = x * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
      x ^= x >> 31;
      x *= 0x94D049BB133111EBull;
      x ^= x >> 29;
      return static_cast<double>(x >> 11) * 0x1p-53;
    };
    p[i] = hmesh::Vec3(h(3 * i), h(3 * i + 1), 0.1 * h(3 * i + 2));
  }
  std::size_t faces = 0;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    Manifold m = hmesh::from_points(p);
    const auto t1 = std::chrono::steady_clock::now();
    faces = m.no_faces();
    benchmark::DoNotOptimize(m.position_array().data());
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  st.counters["out_faces"] = static_cast<double>(faces);
  st.counters["threads"] = hmesh::num_threads();
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
}

}  // namespace

#define HMESH_REPAIR_ARGS(...)                                  \
  ArgsProduct({{1, 2}, {__VA_ARGS__}})                          \
      ->ArgNames({"threads", "mesh"})                           \
      ->Unit(benchmark::kMillisecond)                           \
      ->UseManualTime()

BENCHMARK(BM_triangulate)->HMESH_REPAIR_ARGS(kArmaCC, kArmaLoop3CC);
BENCHMARK(BM_remove_caps)->HMESH_REPAIR_ARGS(kTorus, kReal);
BENCHMARK(BM_remove_needles)->HMESH_REPAIR_ARGS(kTorus, kReal);
BENCHMARK(BM_kill_degenerate_face_loops)->HMESH_REPAIR_ARGS(kArmaCC);
BENCHMARK(BM_from_points)
    ->ArgsProduct({{1, 2}, {100000, 1000000}})
    ->ArgNames({"threads", "points"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();
