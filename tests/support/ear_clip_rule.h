#pragma once
// GEL's ear-clipping rule on a quad, written out for the triangulate tests
// (test_triangulate, test_triangulate_walks) to check the library's
// vectorised choice against.
#include <array>
#include <cmath>

#include "hmesh/manifold.h"

namespace hmesh::test {

/// The rule a quad is cut by (ear clipping on four corners), spelled out in
/// full as GEL's loop runs it: every corner's level (2 strict ear, 1 other),
/// then the best-shaped strict ear, else the best-shaped corner, ties by corner
/// order. p: the corners from last(f). Returns 0 for the diagonal between
/// corners 0 and 2, 1 for corners 1 and 3.
inline int ear_clip_quad_rule(const std::array<Vec3, 4>& p) {
  const Vec3 n = p[0].cross(p[1]) + p[1].cross(p[2]) + p[2].cross(p[3]) + p[3].cross(p[0]);
  auto orient = [&](int a, int b, int x) { return (p[b] - p[a]).cross(p[x] - p[a]).dot(n); };
  int level[4];
  double score[4];
  for (int i = 0; i < 4; ++i) {
    const int a = (i + 3) % 4, b = (i + 1) % 4, o = (i + 2) % 4;
    const Vec3 e0 = p[i] - p[a], e1 = p[b] - p[i], e2 = p[a] - p[b];
    const double s = e0.squaredNorm() + e1.squaredNorm() + e2.squaredNorm();
    score[i] = s > 0 ? 2.0 * std::sqrt(3.0) * e0.cross(e2).norm() / s : 0.0;
    const bool inside = orient(a, i, o) >= 0 && orient(i, b, o) >= 0 && orient(b, a, o) >= 0;
    level[i] = orient(a, i, b) > 0 && !inside ? 2 : 1;
  }
  for (int want = 2; want >= 1; --want) {
    int cand = -1;
    for (int i = 0; i < 4; ++i)
      if (level[i] == want && (cand < 0 || score[i] > score[cand])) cand = i;
    if (cand >= 0) return 1 - (cand & 1);
  }
  return -1;
}

}  // namespace hmesh::test
