// Kernel benchmarks: load, build, validate, compact, save.
//
// Arguments are (threads, mesh): threads 1 and 2 (hmesh::set_num_threads), mesh
// 0 = the generated 2.8 M-triangle torus, mesh 1 = the largest real mesh of
// HMESH_DATA_DIR (skipped with a message where the data folder is absent).
// Setup (generating, loading, writing the input files, copying) runs once,
// outside the timed regions, and is cached across benchmarks. Loads read files
// that were just written, so they measure warm-cache parsing and building,
// not the disk. Wall time; items = faces; bytes = file bytes.
#include <chrono>
#include <deque>
#include <exception>
#include <string>

#include <benchmark/benchmark.h>

#include <hmesh/io.h>
#include <hmesh/manifold.h>
#include <hmesh/measures.h>
#include <hmesh/threads.h>

#include "perf_support.h"

namespace {

using hmesh::Manifold;
namespace perf = hmesh::perf;

/// Set the thread count from the first argument and run the setup f; on a
/// missing mesh or an exception, skip the benchmark with a message and return
/// false (the caller then returns before its loop).
template <class F>
bool prepare(benchmark::State& st, F&& f) {
  // SkipWithError keeps a pointer in some Google Benchmark versions: keep the
  // messages alive for the whole run.
  static std::deque<std::string> messages;
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  const int id = static_cast<int>(st.range(1));
  if (!perf::available(id)) {
    messages.push_back("mesh " + std::to_string(id) + " not available: " + perf::real_mesh_path() +
                       " not found (set HMESH_DATA_DIR)");
    st.SkipWithError(messages.back().c_str());
    return false;
  }
  try {
    f(id);
  } catch (const std::exception& e) {
    messages.push_back(std::string("setup failed: ") + e.what());
    st.SkipWithError(messages.back().c_str());
    return false;
  }
  st.SetLabel(perf::name(id));
  st.counters["threads"] = hmesh::num_threads();
  return true;
}

/// Minor page faults per iteration, counted over the loop (the untimed parts
/// of the loops below only free memory, which does not fault).
class FaultCounter {
 public:
  explicit FaultCounter(benchmark::State& st) : st_(st), f0_(perf::minor_faults()) {}
  ~FaultCounter() {
    if (st_.iterations() > 0)
      st_.counters["faults_per_iter"] =
          static_cast<double>(perf::minor_faults() - f0_) / static_cast<double>(st_.iterations());
  }
 private:
  benchmark::State& st_;
  std::int64_t f0_;
};

void set_mesh_counters(benchmark::State& st, const Manifold& m) {
  st.counters["vertices"] = static_cast<double>(m.no_vertices());
  st.counters["faces"] = static_cast<double>(m.no_faces());
}

/// Body shared by the loaders: load repeatedly; the previous mesh is freed
/// while the timer is paused (freeing is not part of a load).
template <class Load>
void run_load(benchmark::State& st, const std::string& path, Load&& load) {
  Manifold m;
  std::size_t faces = 0;
  FaultCounter faults(st);
  for (auto _ : st) {
    st.PauseTiming();
    m = Manifold();
    st.ResumeTiming();
    m = load(path);
    benchmark::DoNotOptimize(m.next_array().data());
    benchmark::ClobberMemory();
    faces = m.no_faces();
  }
  set_mesh_counters(st, m);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(faces));
  st.SetBytesProcessed(st.iterations() * static_cast<std::int64_t>(perf::file_size(path)));
}

void BM_load_obj(benchmark::State& st) {
  std::string path;
  if (!prepare(st, [&](int id) { path = perf::obj_path(id); })) return;
  run_load(st, path, [](const std::string& p) { return hmesh::obj_load(p); });
}

void BM_load_ply_binary(benchmark::State& st) {
  std::string path;
  if (!prepare(st, [&](int id) { path = perf::ply_path(id); })) return;
  {
    // Memory of a loaded triangle mesh, measured once before the timed loop:
    //  bytes_per_vertex      array capacities x element size (+1 alive byte per
    //                        edge, vertex, face) / vertices: what the mesh holds;
    //  rss_bytes_per_vertex  resident-set growth while the mesh is kept (rough:
    //                        malloc may reuse pages freed earlier);
    //  peak_bytes_per_vertex peak RSS during the load above the RSS before it
    //                        (the loader's temporaries included).
    const std::size_t rss0 = perf::resident_bytes();
    const bool peak_ok = perf::reset_peak_resident();
    Manifold m = hmesh::ply_load(path);
    const std::size_t rss1 = perf::resident_bytes(), peak = perf::peak_resident_bytes();
    const double nv = static_cast<double>(m.no_vertices());
    st.counters["bytes_per_vertex"] = static_cast<double>(perf::capacity_bytes(m)) / nv;
    if (rss0 && rss1 > rss0) st.counters["rss_bytes_per_vertex"] = static_cast<double>(rss1 - rss0) / nv;
    if (peak_ok && peak > rss0) st.counters["peak_bytes_per_vertex"] = static_cast<double>(peak - rss0) / nv;
  }
  run_load(st, path, [](const std::string& p) { return hmesh::ply_load(p); });
}

void BM_from_triangles(benchmark::State& st) {
  const perf::TriangleSoup* s = nullptr;
  if (!prepare(st, [&](int id) { s = &perf::soup(id); })) return;
  Manifold m;
  FaultCounter faults(st);
  for (auto _ : st) {
    st.PauseTiming();
    m = Manifold();
    st.ResumeTiming();
    m = Manifold::from_triangles(s->xyz, s->tri);
    benchmark::DoNotOptimize(m.next_array().data());
    benchmark::ClobberMemory();
  }
  set_mesh_counters(st, m);
  st.counters["bytes_per_vertex"] = static_cast<double>(perf::capacity_bytes(m)) / static_cast<double>(m.no_vertices());
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(s->no_faces()));
}

void BM_valid(benchmark::State& st) {
  const Manifold* m = nullptr;
  if (!prepare(st, [&](int id) { m = &perf::mesh(id); })) return;
  bool ok = false;
  FaultCounter faults(st);
  for (auto _ : st) {
    ok = hmesh::valid(*m);
    benchmark::DoNotOptimize(ok);
  }
  if (!ok) st.SkipWithError("valid() returned false on the benchmark mesh");
  set_mesh_counters(st, *m);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(m->no_faces()));
}

/// cleanup() after removing every other face. The copy of the prepared mesh
/// is not timed: manual timing around cleanup() alone (a PauseTiming pair
/// would also work, but the copy is ~100x longer than the pause overhead
/// and the timer state switches add noise to a ~50 ms region).
void BM_cleanup(benchmark::State& st) {
  const Manifold* half = nullptr;
  if (!prepare(st, [&](int id) { half = &perf::half_removed(id); })) return;
  std::int64_t faults = 0;  // in the timed region only (the copy faults too)
  for (auto _ : st) {
    Manifold m = *half;
    const std::int64_t f0 = perf::minor_faults();
    const auto t0 = std::chrono::steady_clock::now();
    hmesh::CleanupMaps maps = m.cleanup();
    const auto t1 = std::chrono::steady_clock::now();
    faults += perf::minor_faults() - f0;
    benchmark::DoNotOptimize(maps.vertex.data());
    benchmark::DoNotOptimize(m.next_array().data());
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  if (st.iterations() > 0)
    st.counters["faults_per_iter"] = static_cast<double>(faults) / static_cast<double>(st.iterations());
  set_mesh_counters(st, *half);
  st.counters["allocated_faces"] = static_cast<double>(half->no_allocated_faces());
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(half->no_allocated_faces()));
}

template <class Save>
void run_save(benchmark::State& st, const std::string& ext, Save&& save) {
  const Manifold* m = nullptr;
  std::string path;
  if (!prepare(st, [&](int id) {
        m = &perf::mesh(id);
        path = perf::temp_path("save-" + perf::name(id) + ext);
      }))
    return;
  FaultCounter faults(st);
  for (auto _ : st) {
    save(path, *m);
    benchmark::ClobberMemory();
  }
  set_mesh_counters(st, *m);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(m->no_faces()));
  st.SetBytesProcessed(st.iterations() * static_cast<std::int64_t>(perf::file_size(path)));
}

void BM_save_ply(benchmark::State& st) {
  run_save(st, ".ply", [](const std::string& p, const Manifold& m) { hmesh::ply_save(p, m, true); });
}

void BM_save_obj(benchmark::State& st) {
  run_save(st, ".obj", [](const std::string& p, const Manifold& m) { hmesh::obj_save(p, m); });
}

}  // namespace

#define HMESH_KERNEL_ARGS                                                  \
  ArgsProduct({{1, 2}, {hmesh::perf::kTorus, hmesh::perf::kReal}})         \
      ->ArgNames({"threads", "mesh"})                                      \
      ->Unit(benchmark::kMillisecond)

BENCHMARK(BM_load_obj)->HMESH_KERNEL_ARGS->UseRealTime();
BENCHMARK(BM_load_ply_binary)->HMESH_KERNEL_ARGS->UseRealTime();
BENCHMARK(BM_from_triangles)->HMESH_KERNEL_ARGS->UseRealTime();
BENCHMARK(BM_valid)->HMESH_KERNEL_ARGS->UseRealTime();
// Manual time is wall time too (steady_clock); Google Benchmark refuses
// UseRealTime together with UseManualTime.
BENCHMARK(BM_cleanup)->HMESH_KERNEL_ARGS->UseManualTime();
BENCHMARK(BM_save_ply)->HMESH_KERNEL_ARGS->UseRealTime();
BENCHMARK(BM_save_obj)->HMESH_KERNEL_ARGS->UseRealTime();

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("hmesh_data_dir", HMESH_DATA_DIR);
  benchmark::AddCustomContext("hmesh_mesh0", "torus 1400x1000 grid, 1.4M vertices, 2.8M triangles, hash noise");
  benchmark::AddCustomContext("hmesh_mesh1", hmesh::perf::real_mesh_path());
  benchmark::AddCustomContext("hmesh_threads_swept", "1,2");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
