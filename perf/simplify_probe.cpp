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

using namespace hmesh;

namespace {

struct Tri {
  Vec3 a, b, c;
};

// Closest point on a triangle by its Voronoi regions (as in the test).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

class TriangleGrid {
 public:
  explicit TriangleGrid(const Manifold& m) {
    for (FaceID f : m.faces()) {
      std::vector<Vec3> p;
      m.for_each_face_halfedge(f, [&](HalfEdgeID h) { p.push_back(m.pos(m.vert(h))); });
      for (std::size_t i = 1; i + 1 < p.size(); ++i) tris_.push_back({p[0], p[i], p[i + 1]});
    }
    lo_ = Vec3::Constant(std::numeric_limits<double>::infinity());
    Vec3 hi = -lo_;
    for (const Tri& t : tris_)
      for (const Vec3* q : {&t.a, &t.b, &t.c}) {
        lo_ = lo_.cwiseMin(*q);
        hi = hi.cwiseMax(*q);
      }
    const Vec3 ext = hi - lo_;
    const double cells = std::max<double>(1, static_cast<double>(tris_.size()) / 2);
    cell_ = std::cbrt(ext.prod() / cells);
    if (!(cell_ > 0)) cell_ = std::max(ext.maxCoeff(), 1e-9) / 16;
    for (int i = 0; i < 3; ++i) n_[i] = std::max(1, static_cast<int>(std::ceil(ext[i] / cell_)));
    cells_.resize(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2]);
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      const Vec3 mn = tris_[t].a.cwiseMin(tris_[t].b).cwiseMin(tris_[t].c);
      const Vec3 mx = tris_[t].a.cwiseMax(tris_[t].b).cwiseMax(tris_[t].c);
      const auto i0 = index(mn), i1 = index(mx);
      for (int x = i0[0]; x <= i1[0]; ++x)
        for (int y = i0[1]; y <= i1[1]; ++y)
          for (int z = i0[2]; z <= i1[2]; ++z) cells_[flat(x, y, z)].push_back(t);
    }
  }
  double distance(const Vec3& p) const {
    const auto c = index(p);
    double best = std::numeric_limits<double>::infinity();
    const int rmax = std::max({n_[0], n_[1], n_[2]});
    for (int r = 0; r <= rmax; ++r) {
      for (int x = c[0] - r; x <= c[0] + r; ++x)
        for (int y = c[1] - r; y <= c[1] + r; ++y)
          for (int z = c[2] - r; z <= c[2] + r; ++z) {
            if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) continue;
            if (x < 0 || y < 0 || z < 0 || x >= n_[0] || y >= n_[1] || z >= n_[2]) continue;
            for (std::uint32_t t : cells_[flat(x, y, z)])
              best = std::min(best, (closest_on_triangle(p, tris_[t].a, tris_[t].b, tris_[t].c) - p).norm());
          }
      if (best <= r * cell_) break;
    }
    return best;
  }
  /// Sampled one-sided distance from this surface to o.
  double one_sided(const TriangleGrid& o) const {
    static const double bary[][3] = {{1. / 3, 1. / 3, 1. / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2},
                                     {0.2, 0.2, 0.6},          {0.5, 0.5, 0},   {0, 0.5, 0.5}};
    double h = 0;
    for (const Tri& t : tris_) {
      h = std::max(h, o.distance(t.a));
      for (const auto& w : bary) h = std::max(h, o.distance(w[0] * t.a + w[1] * t.b + w[2] * t.c));
    }
    return h;
  }

 private:
  std::array<int, 3> index(const Vec3& p) const {
    std::array<int, 3> r{};
    for (int i = 0; i < 3; ++i)
      r[i] = std::clamp(static_cast<int>(std::floor((p[i] - lo_[i]) / cell_)), 0, n_[i] - 1);
    return r;
  }
  std::size_t flat(int x, int y, int z) const { return (static_cast<std::size_t>(x) * n_[1] + y) * n_[2] + z; }
  std::vector<Tri> tris_;
  std::vector<std::vector<std::uint32_t>> cells_;
  Vec3 lo_;
  double cell_ = 1;
  std::array<int, 3> n_{1, 1, 1};
};

template <class T>
std::uint64_t fnv(std::uint64_t h, const std::vector<T>& v) {
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t i = 0; i < v.size() * sizeof(T); ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::uint64_t hash_of(const Manifold& m) {
  std::uint64_t h = 1469598103934665603ull;
  h = fnv(h, m.next_array());
  h = fnv(h, m.prev_array());
  h = fnv(h, m.vert_array());
  h = fnv(h, m.face_array());
  h = fnv(h, m.out_array());
  h = fnv(h, m.last_array());
  h = fnv(h, m.position_array());
  for (std::uint32_t v = 0; v < m.no_allocated_vertices(); ++v) h = (h ^ m.vertex_in_use(VertexID{v})) * 1099511628211ull;
  return h;
}

}  // namespace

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
                static_cast<unsigned long long>(hash_of(m)));
    std::printf("  levels %.3f/%.3f s;", st.t_levels, st.cpu_of[6]);
    std::printf("  pops %zu stale %zu outside %zu failed %zu; levels:", st.heap_pops, st.stale_pops, st.outside_pops,
                st.failed_checks);
    for (std::size_t l : st.level_collapses) std::printf(" %zu", l);
    std::printf("\n");
    std::fflush(stdout);
    if (hausdorff && rep == 0) {
      const TriangleGrid gb(base), gm(m);
      const double a = gb.one_sided(gm), b = gm.one_sided(gb);
      std::printf("hausdorff %.4f (original->simplified %.4f, simplified->original %.4f)\n", std::max(a, b), a, b);
    }
  }
  return 0;
}
