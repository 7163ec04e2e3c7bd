// Benchmarks of what `hmesh batch` adds per item on small meshes (issue 7):
// summarize(m), the `hmesh info` summary the log holds twice per item (and
// BM_summarize_large: the same on large meshes, below); and what the item's
// own work costs there, loading an OFF file and saving an OBJ file
// (BM_load_small, BM_save_small: the kernel's serial paths below its
// threshold, where a batch of small files spends its time).
//
// Arguments are (threads, mesh): threads 1 and 2 (hmesh::set_num_threads);
// mesh 0 = a generated closed triangle torus of 60 x 58 (3480 vertices, 6960
// triangles, the size of the batch benchmark's bunny), 1 = the shared
// igl-bunny.off (3485 vertices) from HMESH_DATA_DIR, skipped with a message
// where it is absent. Both are below summarize()'s serial threshold, so the
// thread count should not matter. Wall time; items = halfedges.
#include <deque>
#include <exception>
#include <filesystem>
#include <map>
#include <utility>
#include <memory>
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

std::string bunny_path() { return std::string(HMESH_DATA_DIR) + "/meshes/closed/igl-bunny.off"; }

// The benchmark mesh for id, built once; null where the file is absent.
const Manifold* small_mesh(int id) {
  static std::unique_ptr<Manifold> torus, bunny;
  if (id == 0) {
    if (!torus) {
      const perf::TriangleSoup s = perf::torus_soup(60, 58);
      torus = std::make_unique<Manifold>(Manifold::from_triangles(s.xyz, s.tri));
    }
    return torus.get();
  }
  if (!bunny) {
    std::error_code ec;
    if (std::string(HMESH_DATA_DIR).empty() || !std::filesystem::is_regular_file(bunny_path(), ec))
      return nullptr;
    bunny = std::make_unique<Manifold>(hmesh::load(bunny_path()));
  }
  return bunny.get();
}

// The timed loop of both benchmarks: summarize(m) per iteration, then
// counters halfedges and items = halfedges.
void time_summarize(benchmark::State& st, const Manifold& m) {
  bool ok = false;
  for (auto _ : st) {
    const hmesh::MeshSummary s = hmesh::summarize(m);
    ok = s.valid;
    benchmark::DoNotOptimize(s.area);
  }
  if (!ok) st.SkipWithError("summarize() found the benchmark mesh invalid");
  st.counters["halfedges"] = static_cast<double>(m.no_halfedges());
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(m.no_halfedges()));
}

// Shared by the small-mesh benchmarks: threads, the mesh, the label and
// counters, skipping where the bunny is absent; null where skipped.
const Manifold* small_setup(benchmark::State& st) {
  static std::deque<std::string> messages;  // SkipWithError may keep the pointer
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  const Manifold* m = nullptr;
  try {
    m = small_mesh(static_cast<int>(st.range(1)));
  } catch (const std::exception& e) {
    messages.push_back(std::string("setup failed: ") + e.what());
    st.SkipWithError(messages.back().c_str());
    return nullptr;
  }
  if (!m) {
    messages.push_back(bunny_path() + " not found (set HMESH_DATA_DIR)");
    st.SkipWithError(messages.back().c_str());
    return nullptr;
  }
  st.SetLabel(st.range(1) == 0 ? "torus 60x58" : "igl-bunny.off");
  st.counters["threads"] = hmesh::num_threads();
  st.counters["halfedges"] = static_cast<double>(m->no_halfedges());
  return m;
}

void BM_summarize(benchmark::State& st) {
  if (const Manifold* m = small_setup(st)) time_summarize(st, *m);
}

}  // namespace

BENCHMARK(BM_summarize)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

namespace {

// The small mesh `id` as a file of the given extension in the benchmarks'
// temporary folder (the bunny: its own OFF file for ".off"); written once.
const std::string& small_file(int id, const std::string& ext) {
  static std::map<std::pair<int, std::string>, std::string> files;
  auto it = files.find({id, ext});
  if (it != files.end()) return it->second;
  std::string path = id == 1 && ext == ".off" ? bunny_path() : perf::temp_path("small" + std::to_string(id) + ext);
  if (path != bunny_path()) hmesh::save(path, *small_mesh(id));
  return files.emplace(std::make_pair(id, ext), std::move(path)).first->second;
}


void BM_load_small(benchmark::State& st) {
  const Manifold* m = small_setup(st);
  if (!m) return;
  const std::string& path = small_file(static_cast<int>(st.range(1)), ".off");
  for (auto _ : st) {
    Manifold loaded = hmesh::load(path);
    benchmark::DoNotOptimize(loaded.next_array().data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(m->no_faces()));
}

void BM_save_small(benchmark::State& st) {
  const Manifold* m = small_setup(st);
  if (!m) return;
  const std::string path = perf::temp_path("small_out" + std::to_string(st.range(1)) + ".obj");
  for (auto _ : st) hmesh::obj_save(path, *m);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(m->no_faces()));
}

}  // namespace

BENCHMARK(BM_load_small)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
// CPU time, not wall time: each iteration renames its file over the last
// one's, and on a file system mounted with `discard` (this VM's) that waits
// for the disk to discard the old blocks, 0.2-5 ms at random.
BENCHMARK(BM_save_small)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMicrosecond);

namespace {

// summarize() on large meshes: the parallel fused pass (serial with one
// thread). Arguments (threads, mesh): mesh 0 = the generated 2.8 M-triangle
// torus, 1 = the largest shared mesh, 2 = the shared armadillo
// Loop-subdivided twice (692 k triangles). Wall time; items = halfedges.
void BM_summarize_large(benchmark::State& st) {
  const Manifold* m = perf::prepare(
      st, {{2, "armadillo-loop2-692k", []() -> const Manifold& { return perf::armadillo_loop(2); }}});
  if (m) time_summarize(st, *m);
}

}  // namespace

BENCHMARK(BM_summarize_large)
    ->ArgsProduct({{1, 2}, {0, 1, 2}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
