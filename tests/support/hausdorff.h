#pragma once
// Sampled symmetric Hausdorff distance between two meshes, for tests and
// probes (header-only, no test framework): the exact closest point on each
// triangle, the nearest triangle through a uniform grid, and the corners plus
// six fixed barycentric points of every triangle as samples.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh::test {

struct Tri {
  Vec3 a, b, c;
};

/// Closest point to p on triangle abc (Ericson, Real-Time Collision
/// Detection, 5.1.5: Voronoi regions of the corners and edges).
inline Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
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

/// Triangles of a mesh in a uniform grid, for nearest-triangle queries.
class TriangleGrid {
 public:
  explicit TriangleGrid(const Manifold& m) {
    for (FaceID f : m.faces()) {
      std::vector<Vec3> p;
      m.for_each_face_halfedge(f, [&](HalfEdgeID h) { p.push_back(m.pos(m.vert(h))); });
      for (std::size_t i = 1; i + 1 < p.size(); ++i) {
        tris_.push_back({p[0], p[i], p[i + 1]});
        face_.push_back(f);
      }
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
  /// Distance from p to the mesh; face gets the nearest triangle's face.
  double distance(const Vec3& p, FaceID* face = nullptr) const {
    const auto c = index(p);
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t bt = 0;
    const int rmax = std::max({n_[0], n_[1], n_[2]});
    for (int r = 0; r <= rmax; ++r) {
      // Everything within r cells is searched: stop once the best beats it.
      for (int x = c[0] - r; x <= c[0] + r; ++x)
        for (int y = c[1] - r; y <= c[1] + r; ++y)
          for (int z = c[2] - r; z <= c[2] + r; ++z) {
            if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) continue;
            if (x < 0 || y < 0 || z < 0 || x >= n_[0] || y >= n_[1] || z >= n_[2]) continue;
            for (std::uint32_t t : cells_[flat(x, y, z)]) {
              const double d = (closest_on_triangle(p, tris_[t].a, tris_[t].b, tris_[t].c) - p).norm();
              if (d < best) {
                best = d;
                bt = t;
              }
            }
          }
      if (best <= r * cell_) break;
    }
    if (face) *face = face_[bt];
    return best;
  }
  const std::vector<Tri>& tris() const { return tris_; }

 private:
  std::array<int, 3> index(const Vec3& p) const {
    std::array<int, 3> r{};
    for (int i = 0; i < 3; ++i)
      r[i] = std::clamp(static_cast<int>(std::floor((p[i] - lo_[i]) / cell_)), 0, n_[i] - 1);
    return r;
  }
  std::size_t flat(int x, int y, int z) const {
    return (static_cast<std::size_t>(x) * n_[1] + y) * n_[2] + z;
  }
  std::vector<Tri> tris_;
  std::vector<FaceID> face_;
  std::vector<std::vector<std::uint32_t>> cells_;
  Vec3 lo_;
  double cell_ = 1;
  std::array<int, 3> n_{1, 1, 1};
};

/// Sample points on the triangles of g: corners plus `per_tri` fixed
/// barycentric points per triangle.
inline std::vector<Vec3> samples(const TriangleGrid& g) {
  static const double bary[][3] = {{1. / 3, 1. / 3, 1. / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2},
                                   {0.2, 0.2, 0.6},          {0.5, 0.5, 0},   {0, 0.5, 0.5}};
  std::vector<Vec3> r;
  for (const Tri& t : g.tris()) {
    r.push_back(t.a);
    for (const auto& w : bary) r.push_back(w[0] * t.a + w[1] * t.b + w[2] * t.c);
  }
  return r;
}

/// Sampled one-sided Hausdorff distance from the surface of a to b.
inline double one_sided(const TriangleGrid& a, const TriangleGrid& b) {
  double h = 0;
  for (const Vec3& p : samples(a)) h = std::max(h, b.distance(p));
  return h;
}

}  // namespace hmesh::test
