// triangulate probe (issue 4): repeated calls on copies of one mesh, with the
// wall and process CPU time of each call and a hash of the output arrays (to
// compare binaries and thread counts), or, with --data, one hash per data mesh
// and rule.
//
//   hmesh_triangulate_probe [--loops N] [--no-cc] [--file PATH] [--threads T]
//                           [--reps R] [--shortest] [--pause-ms MS]
//   hmesh_triangulate_probe --data [--threads T]
//
// The default mesh is BM_triangulate's mesh 1: the shared armadillo
// Loop-subdivided three times, then Catmull-Clark-subdivided once (8.3 M
// quads). Repetitions after the first show the warm figures (this VM returns
// memory freed more than about 2 s ago to the host); the output of the last
// one is hashed.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <hmesh/io.h>
#include <hmesh/manifold.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>
#include <hmesh/triangulate.h>

#include "probe_hash.h"

using namespace hmesh;
namespace fs = std::filesystem;

namespace {

std::uint64_t hash_of(const Manifold& m) {
  std::uint64_t h = perf::array_hash(m);
  for (std::uint32_t e = 0; e < m.no_allocated_edges(); ++e) h = (h ^ m.edge_in_use(EdgeID{e})) * perf::kFnvPrime;
  for (std::uint32_t f = 0; f < m.no_allocated_faces(); ++f) h = (h ^ m.face_in_use(FaceID{f})) * perf::kFnvPrime;
  h = (h ^ m.no_vertices()) * perf::kFnvPrime;
  h = (h ^ m.no_edges()) * perf::kFnvPrime;
  h = (h ^ m.no_faces()) * perf::kFnvPrime;
  return h;
}

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  int loops = 3, threads = 1, reps = 3, pause_ms = 0;
  bool cc = true, clip_ear = true, data = false;
  std::string file;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "hmesh_triangulate_probe: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--loops") loops = std::atoi(next());
    else if (a == "--no-cc") cc = false;
    else if (a == "--file") file = next();
    else if (a == "--threads") threads = std::atoi(next());
    else if (a == "--reps") reps = std::atoi(next());
    else if (a == "--shortest") clip_ear = false;
    else if (a == "--pause-ms") pause_ms = std::atoi(next());
    else if (a == "--data") data = true;
    else {
      std::fprintf(stderr, "hmesh_triangulate_probe: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  set_num_threads(threads);
  if (data) {
    // Every data mesh, both rules, as given and Catmull-Clark-subdivided once
    // (the second makes quads of every face kind of the first).
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(std::string(HMESH_DATA_DIR) + "/meshes"))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    std::uint64_t all = 1469598103934665603ull;
    for (const fs::path& p : files) {
      Manifold base;
      try {
        base = load(p.string());
      } catch (const std::exception& e) {
        std::printf("%-60s skipped: %s\n", p.filename().c_str(), e.what());
        continue;
      }
      for (int sub = 0; sub < 2; ++sub) {
        if (sub == 1) {
          if (base.no_faces() > 300000) break;
          cc_subdivide(base);
        }
        for (bool ce : {true, false}) {
          Manifold m = base;
          triangulate(m, ce);
          const std::uint64_t h = hash_of(m);
          all = (all ^ h) * perf::kFnvPrime;
          std::printf("%-50s %s %s %016llx\n", p.filename().c_str(), sub ? "cc" : "--", ce ? "ear" : "short",
                      static_cast<unsigned long long>(h));
        }
      }
    }
    std::printf("all %016llx\n", static_cast<unsigned long long>(all));
    return 0;
  }
  Manifold ref;
  if (!file.empty()) {
    ref = load(file);
  } else {
    ref = load(std::string(HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj");
    for (int i = 0; i < loops; ++i) loop_subdivide(ref);
  }
  if (cc) cc_subdivide(ref);
  std::printf("%zu vertices, %zu faces, %d threads, %s\n", ref.no_vertices(), ref.no_faces(), threads,
              clip_ear ? "clip_ear" : "shortest");
  for (int r = 0; r < reps; ++r) {
    Manifold m = ref;
    if (pause_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms));
    const double c0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    triangulate(m, clip_ear);
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = cpu_seconds();
    std::printf("rep %d wall %.3f s cpu %.3f s faces %zu\n", r, std::chrono::duration<double>(t1 - t0).count(),
                c1 - c0, m.no_faces());
    // Hashed after the last call only (hashing takes longer than the call).
    if (r + 1 == reps) std::printf("hash %016llx\n", static_cast<unsigned long long>(hash_of(m)));
  }
  return 0;
}
