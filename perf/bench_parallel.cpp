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
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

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

const Manifold& armadillo_quads() {
  static std::unique_ptr<Manifold> m;
  if (!m) {
    Manifold a = perf::armadillo_loop(2);
    hmesh::cc_subdivide(a);
    m = std::make_unique<Manifold>(std::move(a));
  }
  return *m;
}

/// Time op on copies of the mesh of range(1) (threads from range(0)).
template <class Op>
void run(benchmark::State& st, Op&& op) {
  const Manifold* ref = perf::prepare(
      st, {{kArmadillo3, "armadillo-loop3-1.38M", []() -> const Manifold& { return perf::armadillo_loop(3); }},
           {kArmadilloQuads, "armadillo-loop2-cc1-2.77Mquads", armadillo_quads}});
  if (ref) perf::time_on_copies(st, *ref, op);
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
