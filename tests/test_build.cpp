// The bulk builder: counts, vertex order, repairs of non-manifold input.
#include <gtest/gtest.h>

#include <random>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {
Manifold polys(const std::vector<double>& v, const std::vector<std::vector<int>>& f,
               BuildReport* r = nullptr) {
  std::vector<int> sizes, idx;
  for (const auto& face : f) {
    sizes.push_back(static_cast<int>(face.size()));
    idx.insert(idx.end(), face.begin(), face.end());
  }
  return Manifold::from_polygons(v, sizes, idx, r);
}
}  // namespace

class OnEveryShape : public ::testing::TestWithParam<shapes::ShapeCase> {};

TEST_P(OnEveryShape, IsValidWithExpectedClosedness) {
  Manifold m = GetParam().make();
  EXPECT_TRUE(valid(m)) << GetParam().name;
  EXPECT_EQ(closed(m), GetParam().closed) << GetParam().name;
  EXPECT_EQ(m.no_halfedges(), 2 * m.no_edges());
}
INSTANTIATE_TEST_SUITE_P(Shapes, OnEveryShape, ::testing::ValuesIn(shapes::all_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Build, TetrahedronCountsAndEuler) {
  Manifold m = shapes::tetrahedron();
  EXPECT_EQ(m.no_vertices(), 4u);
  EXPECT_EQ(m.no_faces(), 4u);
  EXPECT_EQ(m.no_edges(), 6u);
  EXPECT_EQ(int(m.no_vertices()) - int(m.no_edges()) + int(m.no_faces()), 2);
}

TEST(Build, KeepsVertexOrder) {
  const std::vector<double> v = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  Manifold m = Manifold::from_triangles(v, std::vector<int>{0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2});
  ASSERT_EQ(m.no_allocated_vertices(), 4u);
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(m.positions()(i, k), v[3 * i + k]);
}

TEST(Build, FaceLoopsFollowInputOrder) {
  Manifold m = shapes::cube();
  // Face 0 is {0, 3, 2, 1}: circulating it from last() gives the corners in
  // order, starting after the first corner.
  const auto vs = m.circulate_face(FaceID{0}, 'v');
  ASSERT_EQ(vs.size(), 4u);
  EXPECT_EQ(vs, (std::vector<std::uint32_t>{3, 2, 1, 0}));
}

TEST(Build, OutHalfedgeOnBoundary) {
  Manifold m = shapes::grid(3, 3);
  for (VertexID v : m.vertices()) {
    const bool on_rim = [&] {
      const Vec3& p = m.pos(v);
      return p.x() == 0 || p.y() == 0 || p.x() == 3 || p.y() == 3;
    }();
    EXPECT_EQ(m.is_vertex_at_boundary(v), on_rim);
  }
  EXPECT_EQ(count_boundary_curves(m), 1u);
}

TEST(Build, IsolatedVerticesKept) {
  BuildReport r;
  Manifold m = polys({0, 0, 0, 1, 0, 0, 0, 1, 0, 9, 9, 9}, {{0, 1, 2}}, &r);
  EXPECT_EQ(m.no_vertices(), 4u);
  EXPECT_EQ(r.isolated_vertices, 1u);
  EXPECT_FALSE(r.changed());
  EXPECT_FALSE(m.out(VertexID{3}).valid());
  EXPECT_TRUE(valid(m));
}

TEST(Build, DropsDegenerateFaces) {
  BuildReport r;
  Manifold m = polys({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0},
                     {{0, 1, 2}, {1, 1, 3}, {0}, {1, 3}, {1, 3, 3, 2}, {0, 1, 0, 2}}, &r);
  EXPECT_EQ(m.no_faces(), 2u);  // {0,1,2} and {1,3,2}
  EXPECT_EQ(r.dropped_degenerate, 4u);
  EXPECT_EQ(r.merged_repeated_corners, 1u);
  EXPECT_TRUE(r.changed());
  EXPECT_TRUE(valid(m));
}

TEST(Build, ThrowsOnBadIndexAndNaN) {
  const std::vector<double> v = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  EXPECT_THROW(Manifold::from_triangles(v, std::vector<int>{0, 1, 3}), InvalidArgument);
  EXPECT_THROW(Manifold::from_triangles(v, std::vector<int>{0, 1, -1}), InvalidArgument);
  EXPECT_THROW(Manifold::from_triangles(v, std::vector<int>{0, 1}), InvalidArgument);
  std::vector<double> w = v;
  w[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Manifold::from_triangles(w, std::vector<int>{0, 1, 2}), InvalidArgument);
  EXPECT_THROW(Manifold::from_polygons(v, std::vector<int>{4}, std::vector<int>{0, 1, 2}),
               InvalidArgument);
}

TEST(Build, DuplicateFaceDropped) {
  for (bool flipped : {false, true}) {
    BuildReport r;
    Manifold ref = shapes::cube_triangles();
    std::vector<double> v(ref.positions().data(), ref.positions().data() + 24);
    std::vector<std::vector<int>> f = {{0, 3, 2}, {0, 2, 1}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                                       {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
    f.push_back(flipped ? std::vector<int>{0, 2, 3} : std::vector<int>{3, 2, 0});
    Manifold m = polys(v, f, &r);
    EXPECT_EQ(r.dropped_duplicate, 1u);
    EXPECT_EQ(m.no_faces(), 12u);
    EXPECT_EQ(m.no_vertices(), 8u);
    EXPECT_TRUE(closed(m));
    EXPECT_TRUE(valid(m));
  }
}

TEST(Build, InconsistentOrientationFixed) {
  BuildReport r;
  std::vector<std::vector<int>> f = {{0, 3, 2}, {0, 2, 1}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                                     {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {7, 4, 3}};
  Manifold ref = shapes::cube_triangles();
  std::vector<double> v(ref.positions().data(), ref.positions().data() + 24);
  Manifold m = polys(v, f, &r);
  EXPECT_EQ(r.flipped_faces, 1u);
  EXPECT_EQ(m.no_faces(), 12u);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
  EXPECT_NEAR(volume(m), 1.0, 1e-12);  // the majority orientation (outward) wins
}

TEST(Build, BowtieSplit) {
  BuildReport r;
  Manifold m = shapes::bowtie();
  Manifold m2 = polys({0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0}, {{0, 1, 2}, {0, 3, 4}}, &r);
  EXPECT_EQ(r.split_vertices, 1u);
  EXPECT_EQ(m2.no_vertices(), 6u);
  EXPECT_EQ(m2.pos(VertexID{5}), m2.pos(VertexID{0}));
  EXPECT_EQ(count_boundary_curves(m2), 2u);
  EXPECT_EQ(connected_components(m2), 2u);
  EXPECT_TRUE(valid(m2));
}

TEST(Build, TwoTetsSharingVertexSplit) {
  BuildReport r;
  Manifold m = polys({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1},
                     {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2},
                      {0, 5, 4}, {0, 4, 6}, {4, 5, 6}, {0, 6, 5}}, &r);
  EXPECT_EQ(r.split_vertices, 1u);
  EXPECT_EQ(m.no_vertices(), 8u);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(Build, EdgeWithThreeFacesCut) {
  BuildReport r;
  Manifold m = polys({0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1},
                     {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}, &r);
  EXPECT_EQ(r.cut_edges, 1u);
  EXPECT_EQ(m.no_faces(), 3u);
  EXPECT_EQ(r.split_vertices, 2u);
  EXPECT_TRUE(valid(m));
}

TEST(Build, TwoTetsSharingEdge) {
  BuildReport r;
  Manifold m = polys({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1},
                     {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2},
                      {0, 1, 4}, {0, 5, 1}, {1, 5, 4}, {0, 4, 5}}, &r);
  EXPECT_EQ(m.no_faces(), 8u);
  EXPECT_GE(r.cut_edges, 1u);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(Build, MoebiusStripCut) {
  // A strip of 8 quads whose ends are glued with a half twist.
  const int n = 8;
  std::vector<double> v;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * pi * i / n, h = 0.5 * t;
    for (int s : {-1, 1}) {
      const double w = 0.3 * s;
      v.insert(v.end(), {(1 + w * std::cos(h)) * std::cos(t), (1 + w * std::cos(h)) * std::sin(t), w * std::sin(h)});
    }
  }
  std::vector<std::vector<int>> f;
  for (int i = 0; i < n - 1; ++i) f.push_back({2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1});
  f.push_back({2 * (n - 1), 1, 0, 2 * (n - 1) + 1});  // the twist
  BuildReport r;
  Manifold m = polys(v, f, &r);
  EXPECT_EQ(m.no_faces(), std::size_t(n));
  EXPECT_TRUE(valid(m));
  EXPECT_GE(r.cut_edges + r.flipped_faces, 1u);
}

TEST(Build, SameForAnyThreadCount) {
  // Big enough to split into many parallel blocks, with repairs mixed in.
  Manifold ref = shapes::icosphere(5);
  std::vector<double> v(ref.positions().data(), ref.positions().data() + 3 * ref.no_allocated_vertices());
  std::vector<int> t;
  for (FaceID f : ref.faces())
    for (auto x : ref.circulate_face(f, 'v')) t.push_back(int(x));
  std::swap(t[3], t[4]);  // one inconsistently oriented face
  t.insert(t.end(), {t[9], t[10], t[11]});  // one duplicate
  Manifold a, b;
  BuildReport ra, rb;
  with_threads(1, [&] { a = Manifold::from_triangles(v, t, &ra); });
  with_threads(2, [&] { b = Manifold::from_triangles(v, t, &rb); });
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_EQ(ra.summary(), rb.summary());
  EXPECT_TRUE(valid(a));
  EXPECT_TRUE(closed(a));
}

TEST(Build, RandomSoupsAlwaysValid) {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 300; ++trial) {
    const int nv = 3 + int(rng() % 10);
    std::vector<double> v;
    for (int i = 0; i < nv; ++i) v.insert(v.end(), {double(rng() % 5), double(rng() % 5), double(rng() % 5)});
    std::vector<std::vector<int>> f;
    const int nf = 1 + int(rng() % 14);
    for (int i = 0; i < nf; ++i) {
      const int k = 3 + int(rng() % 3);
      std::vector<int> face;
      for (int j = 0; j < k; ++j) face.push_back(int(rng() % nv));
      f.push_back(face);
    }
    BuildReport r;
    Manifold m = polys(v, f, &r);
    ASSERT_TRUE(valid(m)) << "trial " << trial;
    EXPECT_LE(m.no_faces(), f.size());
  }
}
