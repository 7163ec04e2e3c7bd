// quadric_simplify's placement (parallel/src/quadric_place.h): the solve for
// quadrics with small eigenvalues (Newton's method on the characteristic
// polynomial, a null direction, one 3 x 3 solve) gives the same point and
// error as the eigen-decomposition rule, on quadrics of rank 1, 2 and 3 built
// from planes as the simplifier builds them (flat sheets, creases, cylinders,
// corners, exact repeats of one plane).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "../parallel/src/quadric_place.h"
#include "hmesh/measures.h"
#include "hmesh/simplify.h"
#include "support/shapes.h"

using namespace hmesh;
using hmesh::detail::Quadric;

namespace {

struct Case {
  Quadric q;
  Vec3 p0, p1;
};

/// k planes through points near c with normals n0 + spread1 * N * e1 +
/// spread2 * N * e2 (N standard normal), weights in [0.5, 1.5) x w.
Case make_case(std::mt19937_64& rng, int k, double spread1, double spread2, double scale) {
  std::normal_distribution<double> nd(0, 1);
  std::uniform_real_distribution<double> ud(0.5, 1.5);
  Vec3 n0(nd(rng), nd(rng), nd(rng));
  n0.normalize();
  const Vec3 e1 = n0.cross(Vec3(nd(rng), nd(rng), nd(rng))).normalized();
  const Vec3 e2 = n0.cross(e1);
  const Vec3 c = scale * Vec3(nd(rng), nd(rng), nd(rng));
  Case r;
  for (int i = 0; i < k; ++i) {
    const Vec3 n = (n0 + spread1 * nd(rng) * e1 + spread2 * nd(rng) * e2).normalized();
    const Vec3 at = c + 0.01 * scale * Vec3(nd(rng), nd(rng), nd(rng));
    r.q.add_plane(n, -n.dot(at), ud(rng) * scale * scale);
  }
  r.p0 = c + 0.02 * scale * Vec3(nd(rng), nd(rng), nd(rng));
  r.p1 = c + 0.02 * scale * Vec3(nd(rng), nd(rng), nd(rng));
  return r;
}

/// Ratios of the eigenvalues to the largest, to skip quadrics whose rank under
/// the threshold is a matter of rounding.
bool near_threshold(const Quadric& q, double thresh) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(q.A());
  const Vec3 l = es.eigenvalues();
  if (!(l[2] > 0)) return true;
  for (int i = 0; i < 2; ++i) {
    const double r = l[i] / (thresh * l[2]);
    if (r > 0.9 && r < 1.1) return true;
  }
  // Two nearly equal small eigenvalues: the dropped direction is ill defined.
  if (l[0] < thresh * l[2] && l[1] > thresh * l[2] && l[1] - l[0] < 0.01 * l[1]) return true;
  return false;
}

}  // namespace

TEST(SimplifyPlace, SingularSolveMatchesEigenDecomposition) {
  std::mt19937_64 rng(12345);
  const double thresh = 1e-4;
  struct Family {
    const char* name;
    int planes;
    double s1, s2;
  };
  const Family families[] = {
      {"one plane repeated", 6, 0, 0},     {"flat sheet", 6, 1e-3, 1e-3},   {"smooth sheet", 8, 1e-2, 1e-2},
      {"cylinder", 10, 3e-2, 3e-4},        {"crease", 6, 0.5, 1e-4},        {"mild crease", 6, 0.05, 1e-3},
      {"corner", 9, 0.8, 0.8},             {"curved", 8, 0.2, 0.1},         {"single plane", 1, 0, 0},
      {"two planes", 2, 0.3, 0},           {"near threshold", 8, 2e-2, 8e-3}};
  int compared = 0, skipped = 0;
  for (const Family& fam : families)
    for (int i = 0; i < 3000; ++i) {
      const double scale = std::pow(10.0, static_cast<double>(i % 7) - 3.0);
      const Case c = make_case(rng, fam.planes, fam.s1, fam.s2, scale);
      if (near_threshold(c.q, thresh)) {
        ++skipped;
        continue;
      }
      const auto fast = detail::place(c.q, c.p0, c.p1, thresh);
      const auto ref = detail::place(c.q, c.p0, c.p1, thresh, /*exact_eigen=*/true);
      ASSERT_TRUE(fast.x.allFinite()) << fam.name << " " << i;
      const double d = (fast.x - ref.x).norm();
      const double span = (c.p0 - c.p1).norm() + (ref.x - 0.5 * (c.p0 + c.p1)).norm();
      EXPECT_LE(d, 1e-6 * span + 1e-12 * scale) << fam.name << " " << i << ": " << fast.x.transpose() << " vs "
                                               << ref.x.transpose();
      EXPECT_NEAR(fast.err, ref.err, 1e-6 * (ref.err + c.q.weight() * span * span) + 1e-300)
          << fam.name << " " << i;
      ++compared;
    }
  EXPECT_GT(compared, 25000);
  std::printf("compared %d placements, skipped %d near the threshold\n", compared, skipped);
}

TEST(SimplifyPlace, DegenerateQuadricsStayAtTheMidpoint) {
  const Vec3 p0(1, 2, 3), p1(3, 2, 1);
  Quadric zero;
  EXPECT_EQ(detail::place(zero, p0, p1, 1e-4).x, Vec3(2, 2, 2));
  // One plane through the midpoint: no move at all.
  Quadric one;
  one.add_plane(Vec3(0, 0, 1), -2.0, 1.0);
  const auto pl = detail::place(one, p0, p1, 1e-4);
  EXPECT_NEAR((pl.x - Vec3(2, 2, 2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(pl.err, 0.0, 1e-12);
  // One plane off the midpoint: the point moves onto it along its normal.
  Quadric off;
  off.add_plane(Vec3(0, 1, 0), -5.0, 2.0);
  const auto po = detail::place(off, p0, p1, 1e-4);
  EXPECT_NEAR((po.x - Vec3(2, 5, 2)).norm(), 0.0, 1e-12);
  // NaN in the quadric: no crash, and the eigen rule's answer.
  Quadric bad = off;
  bad.a[1] = std::nan("");
  const auto pb = detail::place(bad, p0, p1, 1e-4);
  const auto pr = detail::place(bad, p0, p1, 1e-4, true);
  EXPECT_EQ(pb.x.allFinite(), pr.x.allFinite());
}

// A flat sheet in a plane that is not axis-aligned: every vertex quadric has
// rank 1, and its rounded 2 x 2 minors can sum to a tiny negative number with
// a zero determinant, which the all-directions test of place() must not take
// for a regular quadric (the first test above meets such quadrics; before the
// fix place() divided by the zero determinant there). The whole call keeps
// the sheet flat and every position finite.
TEST(SimplifyPlace, TiltedFlatSheetStaysFiniteAndFlat) {
  Manifold m = shapes::triangle_grid(60, 60);
  const Vec3 n = Vec3(0.3, -0.5, 0.81).normalized();
  const Vec3 e1 = n.cross(Vec3(1, 0, 0)).normalized(), e2 = n.cross(e1);
  const Vec3 o(0.7, -1.3, 2.9);
  for (VertexID v : m.vertices()) {
    const Vec3 p = m.pos(v);
    m.pos(v) = o + 0.37 * p[0] * e1 + 0.41 * p[1] * e2;
  }
  quadric_simplify(m, 0.1);
  ASSERT_TRUE(valid(m));
  EXPECT_LT(m.no_vertices(), 3721u / 5);
  for (VertexID v : m.vertices()) {
    ASSERT_TRUE(m.pos(v).allFinite());
    EXPECT_NEAR((m.pos(v) - o).dot(n), 0.0, 1e-9);
  }
}
