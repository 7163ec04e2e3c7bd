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
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include <hmesh/flips.h>
#include <hmesh/io.h>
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

std::string armadillo_path() {
  return std::string(HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj";
}

bool available(int id) {
  if (id != kArmadillo3) return perf::available(id);
  std::error_code ec;
  return std::filesystem::is_regular_file(armadillo_path(), ec);
}

const Manifold& mesh(int id) {
  if (id != kArmadillo3) return perf::mesh(id);
  static std::unique_ptr<Manifold> m;
  if (!m) {
    Manifold a = hmesh::load(armadillo_path());
    for (int i = 0; i < 3; ++i) hmesh::loop_subdivide(a);
    m = std::make_unique<Manifold>(std::move(a));
  }
  return *m;
}

std::string name(int id) { return id == kArmadillo3 ? "armadillo-loop3-1.38M" : perf::name(id); }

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
  std::size_t out_vertices = 0, out_faces = 0;
  for (auto _ : st) {
    Manifold m = *ref;
    const auto t0 = std::chrono::steady_clock::now();
    op(m);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(m.position_array().data());
    benchmark::ClobberMemory();
    out_vertices = m.no_vertices();
    out_faces = m.no_faces();
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  st.counters["out_vertices"] = static_cast<double>(out_vertices);
  st.counters["out_faces"] = static_cast<double>(out_faces);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(ref->no_vertices()));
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
