// Benchmarks of edge flips, quadric simplification and edge refinement.
//
// Arguments are (threads, mesh) as in bench_parallel.cpp: threads 1 and 2;
// mesh 0 = the generated 2.8 M-triangle torus, 1 = the largest real mesh of
// HMESH_DATA_DIR, 2 = the target: the shared armadillo
// Loop-subdivided three times (1.38 M vertices, 2.77 M triangles), built once.
// The copy of the input is not timed (manual wall time around the operation
// alone); items = input vertices. The targets (2 threads, mesh 2):
// quadric_simplify to 10% <= 2 s, maximize_min_angle <= 0.5 s,
// minimize_dihedral_angle <= 1 s.
#include <chrono>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include <hmesh/flips.h>
#include <hmesh/manifold.h>
#include <hmesh/measures.h>
#include <hmesh/simplify.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>

#include "perf_support.h"

namespace {

using hmesh::Manifold;
namespace perf = hmesh::perf;

constexpr int kArmadillo3 = 2;

const Manifold* prepare(benchmark::State& st) {
  return perf::prepare(
      st, {{kArmadillo3, "armadillo-loop3-1.38M", []() -> const Manifold& { return perf::armadillo_loop(3); }}});
}

/// Time op on copies of the mesh of range(1) (threads from range(0)).
template <class Op>
void run(benchmark::State& st, Op&& op) {
  if (const Manifold* ref = prepare(st)) perf::time_on_copies(st, *ref, op);
}

void BM_quadric_simplify(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::quadric_simplify(m, 0.1); });
}
void BM_maximize_min_angle(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::maximize_min_angle(m); });
}
void BM_minimize_dihedral_angle(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::minimize_dihedral_angle(m); });
}
void BM_minimize_curvature(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::minimize_curvature(m); });
}
void BM_optimize_valency(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::optimize_valency(m); });
}
void BM_randomize_mesh(benchmark::State& st) {
  run(st, [](Manifold& m) { hmesh::randomize_mesh(m, 1); });
}
void BM_refine_edges(benchmark::State& st) {
  // Threshold: the median edge length, so about half the edges split.
  const Manifold* ref = prepare(st);
  if (!ref) return;
  const double t = hmesh::median_edge_length(*ref);
  run(st, [t](Manifold& m) { hmesh::refine_edges(m, t); });
}

}  // namespace

#define HMESH_SIMPLIFY_ARGS                                                           \
  ArgsProduct({{1, 2}, {hmesh::perf::kTorus, hmesh::perf::kReal, kArmadillo3}})      \
      ->ArgNames({"threads", "mesh"})                                                 \
      ->Unit(benchmark::kMillisecond)                                                 \
      ->UseManualTime()

BENCHMARK(BM_quadric_simplify)->HMESH_SIMPLIFY_ARGS;
BENCHMARK(BM_maximize_min_angle)->HMESH_SIMPLIFY_ARGS;
BENCHMARK(BM_minimize_dihedral_angle)->HMESH_SIMPLIFY_ARGS;
BENCHMARK(BM_minimize_curvature)->HMESH_SIMPLIFY_ARGS;
BENCHMARK(BM_optimize_valency)->HMESH_SIMPLIFY_ARGS;
BENCHMARK(BM_randomize_mesh)->HMESH_SIMPLIFY_ARGS;
BENCHMARK(BM_refine_edges)->HMESH_SIMPLIFY_ARGS;
