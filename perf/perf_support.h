#pragma once
/// Shared fixtures of the benchmark suite: the benchmark meshes (generated or
/// real, built once and cached), their files in a private temporary folder,
/// and memory measures. Everything here runs outside the timed regions.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include <hmesh/manifold.h>

namespace hmesh::perf {

/// Mesh ids, the second benchmark argument.
/// kTorus: a generated closed triangle torus, 1400 x 1000 grid = 1.4 M vertices,
///         2.8 M triangles, radially perturbed by a hash noise (no RNG state).
/// kReal:  the largest mesh in HMESH_DATA_DIR (by vertex count), see real_mesh_path().
enum MeshId : int { kTorus = 0, kReal = 1 };

/// Positions and triangle indices as the flat arrays from_triangles takes.
struct TriangleSoup {
  std::vector<double> xyz;
  std::vector<int> tri;
  std::size_t no_vertices() const { return xyz.size() / 3; }
  std::size_t no_faces() const { return tri.size() / 3; }
};

/// The generated torus as arrays (deterministic: same bytes on every run).
TriangleSoup torus_soup(int nu, int nv, double R = 1.0, double r = 0.3, double noise = 0.002);

/// True if the mesh exists here (the real mesh needs the data folder).
bool available(int id);
/// Short name for labels ("torus-2.8M", "gel-bunny-zipper").
std::string name(int id);
/// The cached mesh (built or loaded on first use). Precondition: available(id).
const Manifold& mesh(int id);
/// The cached triangle arrays of mesh(id) (live faces, which are all triangles).
const TriangleSoup& soup(int id);
/// mesh(id) with every other face removed (remove_face on faces 0, 2, 4, ...),
/// not cleaned up: the input of BM_cleanup. Cached.
const Manifold& half_removed(int id);
/// Files holding mesh(id), written once into the temporary folder (the real
/// mesh's OBJ is the data file itself).
const std::string& obj_path(int id);
const std::string& ply_path(int id);
/// A path in the private temporary folder (removed at exit).
std::string temp_path(const std::string& file);

std::string real_mesh_path();
std::uintmax_t file_size(const std::string& path);

/// Bytes held by the arrays of m: capacities x element size, plus one alive
/// byte per allocated edge, vertex and face (private arrays, estimated by
/// their counts). Attributes are not counted (a loaded mesh has none).
std::size_t capacity_bytes(const Manifold& m);
/// Resident set size of the process now, from /proc/self/statm (0 if unknown).
std::size_t resident_bytes();
/// Reset the peak RSS (VmHWM) counter via /proc/self/clear_refs; false if
/// the kernel does not allow it.
bool reset_peak_resident();
/// Peak resident set size (VmHWM from /proc/self/status), 0 if unknown.
std::size_t peak_resident_bytes();
/// Minor page faults of the process so far (getrusage). First touches of
/// fresh memory: on a virtual machine each can cost tens of microseconds, so
/// the benchmarks report faults per iteration next to the time.
std::int64_t minor_faults();

/// The shared armadillo (HMESH_DATA_DIR/meshes/closed/gel-armadillo.obj)
/// Loop-subdivided `loops` times by hmesh, built on first use and cached per
/// loop count (so every benchmark file shares one copy of each).
bool armadillo_available();
const Manifold& armadillo_loop(int loops);

/// A mesh id a benchmark file adds to kTorus and kReal.
struct ExtraMesh {
  int id;
  std::string name;
  std::function<const Manifold&()> get;  // cached; needs the armadillo
};

/// Set the thread count from range(0) and return the mesh of range(1) (one of
/// kTorus, kReal or `extra`), with label and counters set; nullptr after
/// SkipWithError where the mesh is missing or its setup throws.
const Manifold* prepare(benchmark::State& st, std::initializer_list<ExtraMesh> extra = {});

/// Copy ref (untimed) and time op on the copy alone, per iteration (manual
/// time); counters: output vertices and faces, minor faults per iteration;
/// items = input vertices.
template <class Op>
void time_on_copies(benchmark::State& st, const Manifold& ref, Op&& op) {
  std::size_t out_vertices = 0, out_faces = 0;
  std::int64_t faults = 0;
  for (auto _ : st) {
    Manifold m = ref;
    const std::int64_t f0 = minor_faults();
    const auto t0 = std::chrono::steady_clock::now();
    op(m);
    const auto t1 = std::chrono::steady_clock::now();
    faults += minor_faults() - f0;
    benchmark::DoNotOptimize(m.position_array().data());
    benchmark::ClobberMemory();
    out_vertices = m.no_vertices();
    out_faces = m.no_faces();
    st.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  if (st.iterations() > 0)
    st.counters["faults_per_iter"] = static_cast<double>(faults) / static_cast<double>(st.iterations());
  st.counters["out_vertices"] = static_cast<double>(out_vertices);
  st.counters["out_faces"] = static_cast<double>(out_faces);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(ref.no_vertices()));
}

}  // namespace hmesh::perf
