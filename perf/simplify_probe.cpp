// quadric_simplify probe (issue 4): one call on the shared armadillo
// Loop-subdivided 0-3 times, with the phase statistics of
// parallel/src/simplify_internal.h (collapses, wall and process CPU per step),
// a hash of the output arrays (to compare thread counts and binaries) and,
// with --hausdorff, the sampled symmetric Hausdorff distance of
// tests/test_simplify.cpp (corners plus six fixed barycentric points per
// triangle, nearest triangle through a uniform grid).
//
//   hmesh_simplify_probe [--loops N] [--keep F] [--threads T] [--reps R]
//                        [--hausdorff] [--levels L] [--no-final]
//
// Repetitions after the first show the warm figures (this VM returns freed
// memory to the host after about 2 s; the first call faults it in again).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <hmesh/io.h>
#include <hmesh/manifold.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>

#include "../parallel/src/simplify_internal.h"
#include "../tests/support/hausdorff.h"
#include "probe_hash.h"

using namespace hmesh;

int main(int argc, char** argv) {
  int loops = 3, threads = 1, reps = 1;
  double keep = 0.1;
  bool hausdorff = false;
  detail::SimplifyOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "hmesh_simplify_probe: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--loops") loops = std::atoi(next());
    else if (a == "--keep") keep = std::atof(next());
    else if (a == "--threads") threads = std::atoi(next());
    else if (a == "--reps") reps = std::atoi(next());
    else if (a == "--hausdorff") hausdorff = true;
    else if (a == "--no-final") opt.final_sequential = false;
    else if (a == "--no-ceiling") opt.level_ceiling = false;
    else if (a == "--share") opt.pass_shares = {std::atof(next())};
    else if (a == "--shift") opt.patch_shift = static_cast<std::uint32_t>(std::atoi(next()));
    else if (a == "--levels") {
      // Comma-separated shares, one per merge level ("" for none).
      opt.level_shares.clear();
      std::string l = next();
      for (std::size_t p = 0; p < l.size();) {
        const std::size_t q = l.find(',', p);
        opt.level_shares.push_back(std::atof(l.substr(p, q - p).c_str()));
        p = q == std::string::npos ? l.size() : q + 1;
      }
    }
    else {
      std::fprintf(stderr, "hmesh_simplify_probe: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  const char* dir = std::getenv("HMESH_DATA_DIR");
  const std::string path = std::string(dir ? dir : HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj";
  Manifold base = load(path);
  for (int l = 0; l < loops; ++l) loop_subdivide(base);
  set_num_threads(threads);
  std::printf("armadillo loop%d: %zu vertices, keep %.3f, %d threads\n", loops, base.no_vertices(), keep, threads);
  for (int rep = 0; rep < reps; ++rep) {
    Manifold m = base;
    detail::SimplifyStats st;
    const auto t0 = std::chrono::steady_clock::now();
    detail::quadric_simplify_with(m, keep, 1e-4, 1, opt, &st);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("rep %d: wall %.3f s cpu %.3f s | copy %.3f/%.3f prepare %.3f/%.3f patches %.3f/%.3f "
                "final %.3f/%.3f rounds %.3f/%.3f write %.3f/%.3f (wall/cpu) | patches %zu collapses %zu "
                "final %zu rounds %zu | %zu vertices hash %016llx\n",
                rep, wall, st.cpu_total, st.t_copy, st.cpu_of[0], st.t_prepare, st.cpu_of[1], st.t_patches,
                st.cpu_of[2], st.t_final, st.cpu_of[3], st.t_rounds, st.cpu_of[4], st.t_write_back, st.cpu_of[5],
                st.patches, st.patch_collapses, st.final_collapses, st.round_collapses, m.no_vertices(),
                static_cast<unsigned long long>(perf::array_hash(m)));
    std::printf("  levels %.3f/%.3f s;", st.t_levels, st.cpu_of[6]);
    std::printf("  pops %zu stale %zu outside %zu failed %zu; levels:", st.heap_pops, st.stale_pops, st.outside_pops,
                st.failed_checks);
    for (std::size_t l : st.level_collapses) std::printf(" %zu", l);
    std::printf("\n");
    std::fflush(stdout);
    if (hausdorff && rep == 0) {
      const test::TriangleGrid gb(base), gm(m);
      const double a = test::one_sided(gb, gm), b = test::one_sided(gm, gb);
      std::printf("hausdorff %.4f (original->simplified %.4f, simplified->original %.4f)\n", std::max(a, b), a, b);
    }
  }
  return 0;
}
