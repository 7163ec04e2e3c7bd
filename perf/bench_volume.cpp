// Benchmarks of the volume component, each next to OpenVDB's own tool on the
// same values in the same binary.
//
// Arguments are (threads, volume): threads 1 and 2 (hmesh::set_num_threads,
// which also limits OpenVDB's oneTBB loops); volume 0 = a dense 256^3 float
// signed distance field of a sphere (radius 0.35 * 255 voxels), for OpenVDB
// converted to a FloatGrid with every voxel active; volume 1 = the narrow-band
// level set (half width 3) of the shared armadillo Loop-subdivided twice by
// hmesh (346 k vertices) at 1/512 of its bounding-box diagonal, made once by
// mesh_to_level_set and cached. Setup is not timed (manual wall time around the
// call alone); the CPU column is the whole process's (all threads), so that
// CPU / wall shows how well the threads were used. BM_mesh_to_level_set makes
// that level set (one iteration: seconds per call).
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <hmesh/io.h>
#include <hmesh/manifold.h>
#include <hmesh/measures.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>
#include <hmesh/volume.h>

#include "../volume/src/vdb_impl.h"

namespace {

using hmesh::Manifold;
using hmesh::VdbGrid;

constexpr int kDenseSphere = 0, kArmadilloLevelSet = 1;
constexpr std::size_t kN = 256;

const std::vector<float>& sphere_values() {
  static const std::vector<float> v = [] {
    std::vector<float> s(kN * kN * kN);
    const double c = 0.5 * double(kN - 1), r = 0.35 * double(kN - 1);
    for (std::size_t z = 0; z < kN; ++z)
      for (std::size_t y = 0; y < kN; ++y)
        for (std::size_t x = 0; x < kN; ++x)
          s[x + kN * (y + kN * z)] = float(
              std::sqrt((double(x) - c) * (double(x) - c) + (double(y) - c) * (double(y) - c) +
                        (double(z) - c) * (double(z) - c)) - r);
    return s;
  }();
  return v;
}

std::string armadillo_path() { return std::string(HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj"; }

const Manifold& armadillo2() {
  static std::unique_ptr<Manifold> m;
  if (!m) {
    Manifold a = hmesh::load(armadillo_path());
    for (int i = 0; i < 2; ++i) hmesh::loop_subdivide(a);
    m = std::make_unique<Manifold>(std::move(a));
  }
  return *m;
}

double armadillo_voxel() {
  const auto [lo, hi] = hmesh::bbox(armadillo2());
  return (hi - lo).norm() / 512.0;
}

const VdbGrid& grid(int id) {
  static std::unique_ptr<VdbGrid> g[2];
  if (!g[id]) {
    if (id == kDenseSphere)
      g[id] = std::make_unique<VdbGrid>(
          VdbGrid::from_dense(hmesh::DenseGridView(sphere_values(), {kN, kN, kN}), 1e3));
    else
      g[id] = std::make_unique<VdbGrid>(hmesh::mesh_to_level_set(armadillo2(), armadillo_voxel(), 3.0));
  }
  return *g[id];
}

bool prepare(benchmark::State& st, int id) {
  static std::deque<std::string> messages;
  hmesh::set_num_threads(static_cast<int>(st.range(0)));
  st.counters["threads"] = hmesh::num_threads();
  std::error_code ec;
  if (id == kArmadilloLevelSet && !std::filesystem::is_regular_file(armadillo_path(), ec)) {
    messages.push_back("armadillo not available (set HMESH_DATA_DIR)");
    st.SkipWithError(messages.back().c_str());
    return false;
  }
  st.SetLabel(id == kDenseSphere ? "dense-sphere-256^3" : "armadillo-loop2-levelset-diag/512");
  return true;
}

template <class Op>
void timed(benchmark::State& st, Op&& op) {
  std::size_t faces = 0;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    faces = op();
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::ClobberMemory();
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  st.counters["out_faces"] = static_cast<double>(faces);
}

void BM_volumetric_isocontour(benchmark::State& st) {
  const int id = static_cast<int>(st.range(1));
  if (!prepare(st, id)) return;
  if (id == kDenseSphere) {
    const hmesh::DenseGridView view(sphere_values(), {kN, kN, kN});
    timed(st, [&] {
      const Manifold m = hmesh::volumetric_isocontour(view, std::nullopt, std::nullopt, 0.0, true, false);
      return m.no_faces();
    });
  } else {
    const VdbGrid& g = grid(id);
    st.counters["leaves"] = static_cast<double>(g.leaf_count());
    timed(st, [&] { return hmesh::volumetric_isocontour(g, 0.0, true, false).no_faces(); });
  }
}

void BM_openvdb_volumeToMesh(benchmark::State& st) {
  const int id = static_cast<int>(st.range(1));
  if (!prepare(st, id)) return;
  const auto& fg = static_cast<const openvdb::FloatGrid&>(*grid(id).impl().grid);
  timed(st, [&] {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(fg, points, tris, quads, 0.0);
    return tris.size() + quads.size();
  });
}

void BM_mesh_to_level_set(benchmark::State& st) {
  if (!prepare(st, kArmadilloLevelSet)) return;
  const Manifold& m = armadillo2();
  const double voxel = armadillo_voxel();
  st.counters["vertices"] = static_cast<double>(m.no_vertices());
  timed(st, [&] { return hmesh::mesh_to_level_set(m, voxel, 3.0).leaf_count(); });
}

}  // namespace

BENCHMARK(BM_volumetric_isocontour)
    ->ArgsProduct({{1, 2}, {kDenseSphere, kArmadilloLevelSet}})
    ->ArgNames({"threads", "volume"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseManualTime();
BENCHMARK(BM_openvdb_volumeToMesh)
    ->ArgsProduct({{1, 2}, {kDenseSphere, kArmadilloLevelSet}})
    ->ArgNames({"threads", "volume"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseManualTime();
BENCHMARK(BM_mesh_to_level_set)
    ->ArgsProduct({{1, 2}, {kArmadilloLevelSet}})
    ->ArgNames({"threads", "volume"})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseManualTime()
    ->Iterations(1);
