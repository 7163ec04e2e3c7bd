// Benchmarks of the parallel component: subdivision (Loop, Catmull-Clark,
// root-3, root-CC, butterfly) and smoothing (Laplacian and Taubin 10
// iterations, anisotropic 1, volume-preserving CC 1, quad regularisation 1).
//
// Arguments are (threads, mesh): threads 1 and 2 (hmesh::set_num_threads);
// mesh 0 = the generated 2.8 M-triangle torus, 1 = the largest real mesh of
// HMESH_DATA_DIR, 2 = the target mesh: the shared armadillo
// Loop-subdivided three times by hmesh (1.38 M vertices, 2.77 M triangles),
// built once and cached; 3 = the armadillo Loop-subdivided twice then
// Catmull-Clark-subdivided once (2.77 M quads), for the quad-only operations. The copy of the input is not timed (manual wall time
// around the operation alone, as BM_cleanup); items = input vertices.
#include <chrono>
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include <hmesh/io.h>
#include <hmesh/manifold.h>
#include <hmesh/smooth.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>

#include "perf_support.h"

namespace {

using hmesh::Manifold;
namespace perf = hmesh::perf;

constexpr int kArmadillo3 = 2;
constexpr int kArmadilloQuads = 3;

std::string armadillo_path() {
  return std::string(HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj";
}

bool available(int id) {
  if (id != kArmadillo3 && id != kArmadilloQuads) return perf::available(id);
  std::error_code ec;
  return std::filesystem::is_regular_file(armadillo_path(), ec);
}

const Manifold& mesh(int id) {
  if (id != kArmadillo3 && id != kArmadilloQuads) return perf::mesh(id);
  static std::unique_ptr<Manifold> m[2];
  const int k = id == kArmadillo3 ? 0 : 1;
  if (!m[k]) {
    Manifold a = hmesh::load(armadillo_path());
    for (int i = 0; i < (k == 0 ? 3 : 2); ++i) hmesh::loop_subdivide(a);
    if (k == 1) hmesh::cc_subdivide(a);
    m[k] = std::make_unique<Manifold>(std::move(a));
  }
  return *m[k];
}

std::string name(int id) {
  if (id == kArmadillo3) return "armadillo-loop3-1.38M";
  if (id == kArmadilloQuads) return "armadillo-loop2-cc1-2.77Mquads";
  return perf::name(id);
}

/// Thread count from range(0), mesh from range(1); skip with a message where
/// the mesh is missing or its setup throws.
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
    st.counters["vertices"] = static_cast<double>(m->no_vertices());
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
  std::size_t out_vertices = 0;
  std::int64_t faults = 0;
  for (auto _ : st) {
    Manifold m = *ref;
    const std::int64_t f0 = perf::minor_faults();
    const auto t0 = std::chrono::steady_clock::now();
    op(m);
    const auto t1 = std::chrono::steady_clock::now();
    faults += perf::minor_faults() - f0;
    benchmark::DoNotOptimize(m.position_array().data());
    benchmark::ClobberMemory();
    out_vertices = m.no_vertices();
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  if (st.iterations() > 0)
    st.counters["faults_per_iter"] = static_cast<double>(faults) / static_cast<double>(st.iterations());
  st.counters["out_vertices"] = static_cast<double>(out_vertices);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(ref->no_vertices()));
}

void BM_loop_subdivide(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::loop_subdivide(m); }); }
void BM_cc_subdivide(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::cc_subdivide(m); }); }
void BM_laplacian_smooth(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::laplacian_smooth(m, 0.5, 10); });
}
void BM_taubin_smooth(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::taubin_smooth(m, 10); }); }
void BM_root3_subdivide(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::root3_subdivide(m); }); }
void BM_rootCC_subdivide(benchmark::State& st) { run(st, [](Manifold& m) { hmesh::rootCC_subdivide(m); }); }
void BM_butterfly_subdivide(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::butterfly_subdivide(m); });
}
void BM_anisotropic_smooth(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::anisotropic_smooth(m, 0.5, 1); });
}
void BM_volume_preserving_cc_smooth(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::volume_preserving_cc_smooth(m, 1); });
}
void BM_regularize_quads(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::regularize_quads(m, 0.5, 0.0, 1); });
}

}  // namespace

// Manual time is wall time (steady_clock).
#define HMESH_PARALLEL_ARGS                                                           \
  ArgsProduct({{1, 2}, {hmesh::perf::kTorus, hmesh::perf::kReal, kArmadillo3}})      \
      ->ArgNames({"threads", "mesh"})                                                 \
      ->Unit(benchmark::kMillisecond)                                                 \
      ->UseManualTime()

BENCHMARK(BM_loop_subdivide)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_cc_subdivide)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_laplacian_smooth)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_taubin_smooth)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_root3_subdivide)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_butterfly_subdivide)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_anisotropic_smooth)->HMESH_PARALLEL_ARGS;
BENCHMARK(BM_rootCC_subdivide)
    ->ArgsProduct({{1, 2}, {hmesh::perf::kReal, kArmadilloQuads}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();
BENCHMARK(BM_volume_preserving_cc_smooth)
    ->ArgsProduct({{1, 2}, {hmesh::perf::kReal, kArmadilloQuads}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();
BENCHMARK(BM_regularize_quads)
    ->ArgsProduct({{1, 2}, {hmesh::perf::kReal, kArmadilloQuads}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();
