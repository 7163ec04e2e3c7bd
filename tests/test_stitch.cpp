// Gluing and orientation: stitch, merge_coincident_boundary_vertices,
// flip_orientation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "hmesh/io.h"
#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/stitch.h"
#include "support/shapes.h"
#include "support/test_util.h"

namespace hmesh {
namespace {

/// Every face of m as a separate polygon with its own vertices (a soup).
Manifold soup_of(const Manifold& m, double jitter = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  std::vector<double> pos;
  std::vector<int> sizes, idx;
  int k = 0;
  for (FaceID f : m.faces()) {
    int n = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      const Vec3& p = m.pos(m.vert(h));
      for (int c = 0; c < 3; ++c) pos.push_back(p[c] + (jitter > 0 ? u(rng) : 0.0));
      idx.push_back(k++);
      ++n;
    });
    sizes.push_back(n);
  }
  return Manifold::from_polygons(pos, sizes, idx);
}

std::size_t boundary_count(const Manifold& m) {
  std::size_t n = 0;
  for (HalfEdgeID h : m.halfedges()) n += !m.face(h).valid();
  return n;
}

TEST(Stitch, TriangleSoupCubeBecomesClosed) {
  Manifold m = soup_of(shapes::cube_triangles());
  ASSERT_EQ(m.no_vertices(), 36u);
  ASSERT_EQ(m.no_faces(), 12u);
  EXPECT_EQ(stitch(m), 0u);
  EXPECT_TRUE(valid(m));
  m.cleanup();
  EXPECT_EQ(m.no_vertices(), 8u);
  EXPECT_EQ(m.no_edges(), 18u);
  EXPECT_EQ(m.no_faces(), 12u);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
  EXPECT_NEAR(volume(m), 1.0, 1e-12);
}

TEST(Stitch, SoupCubeFile) {
  HMESH_REQUIRE_DATA();
  Manifold m = load(test::data_path("bad/duplicated_vertices_soup_cube.obj"));
  ASSERT_EQ(m.no_faces(), 12u);
  EXPECT_EQ(stitch(m), 0u);
  m.cleanup();
  EXPECT_EQ(m.no_vertices(), 8u);
  EXPECT_EQ(m.no_faces(), 12u);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(Stitch, QuadSoups) {
  // Closed quads (cube, torus) and an open grid: stitching restores the counts.
  for (int s = 0; s < 3; ++s) {
    const Manifold ref = s == 0 ? shapes::cube() : s == 1 ? shapes::torus(8, 6) : shapes::grid(4, 3);
    Manifold m = soup_of(ref);
    const std::size_t left = stitch(m);
    EXPECT_EQ(left, boundary_count(ref)) << s;
    EXPECT_TRUE(valid(m)) << s;
    m.cleanup();
    EXPECT_EQ(m.no_vertices(), ref.no_vertices()) << s;
    EXPECT_EQ(m.no_edges(), ref.no_edges()) << s;
    EXPECT_EQ(m.no_faces(), ref.no_faces()) << s;
    EXPECT_EQ(closed(m), closed(ref)) << s;
    EXPECT_TRUE(valid(m)) << s;
  }
}

TEST(Stitch, IcosphereSoup) {
  const Manifold ref = shapes::icosphere(2);
  Manifold m = soup_of(ref);
  EXPECT_EQ(stitch(m), 0u);
  m.cleanup();
  EXPECT_EQ(m.no_vertices(), ref.no_vertices());
  EXPECT_EQ(m.no_edges(), ref.no_edges());
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(Stitch, WithinRadius) {
  const Manifold ref = shapes::icosphere(1);
  Manifold m = soup_of(ref, 1e-7, 7);
  Manifold exact = m;
  // Nothing coincides exactly: the default radius stitches nothing.
  EXPECT_EQ(stitch(exact), 3 * ref.no_faces());
  EXPECT_TRUE(valid(exact));
  EXPECT_EQ(stitch(m, 1e-5), 0u);
  m.cleanup();
  EXPECT_EQ(m.no_vertices(), ref.no_vertices());
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(Stitch, ClosedMeshUnchangedAndBadRadius) {
  Manifold m = shapes::icosphere(1);
  const Manifold before = m;
  EXPECT_EQ(stitch(m), 0u);
  EXPECT_TRUE(test::same_arrays(before, m));
  EXPECT_THROW(stitch(m, -1.0), InvalidArgument);
  EXPECT_THROW(stitch(m, std::nan("")), InvalidArgument);
  EXPECT_THROW(merge_coincident_boundary_vertices(m, -1.0), InvalidArgument);
  Manifold e = shapes::empty();
  EXPECT_EQ(stitch(e), 0u);
  EXPECT_TRUE(valid(e));
}

TEST(Stitch, RefusesNonManifold) {
  // Three triangles sharing one geometric edge: only two can be glued there.
  Manifold m;
  const Vec3 a(0, 0, 0), b(1, 0, 0);
  m.add_face(std::vector<Vec3>{a, b, Vec3(0.5, 1, 0)});
  m.add_face(std::vector<Vec3>{b, a, Vec3(0.5, -1, 0)});
  m.add_face(std::vector<Vec3>{b, a, Vec3(0.5, 0, 1)});
  const std::size_t left = stitch(m);
  EXPECT_EQ(left, 7u);  // 9 boundary halfedges; one stitch on the shared edge removes 2
  EXPECT_TRUE(valid(m));
}

TEST(MergeCoincidentBoundaryVertices, PairsAreMerged) {
  // Two triangles touching at one corner: the pair merges into one vertex.
  Manifold m;
  m.add_face(std::vector<Vec3>{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)});
  m.add_face(std::vector<Vec3>{Vec3(0, 0, 0), Vec3(-1, 0, 0), Vec3(0, -1, 0)});
  ASSERT_EQ(m.no_vertices(), 6u);
  merge_coincident_boundary_vertices(m);
  EXPECT_EQ(m.no_vertices(), 5u);
  // The merged vertex lies on two holes (a pinch, as in GEL), which valid()
  // accepts.
  EXPECT_TRUE(valid(m));
  VertexID pinch;
  for (VertexID v : m.vertices())
    if (m.pos(v) == Vec3(0, 0, 0)) pinch = v;
  ASSERT_TRUE(pinch.valid());
  EXPECT_EQ(m.valency(pinch), 4);

  // Two triangles sharing a geometric edge: one end merges, the other is
  // refused (the one-rings share the merged vertex); stitch then closes it.
  Manifold d;
  d.add_face(std::vector<Vec3>{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)});
  d.add_face(std::vector<Vec3>{Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)});
  merge_coincident_boundary_vertices(d);
  EXPECT_EQ(d.no_vertices(), 5u);
  EXPECT_EQ(stitch(d), 4u);
  EXPECT_EQ(d.no_vertices(), 4u);
  EXPECT_EQ(d.no_edges(), 5u);
  EXPECT_TRUE(valid(d));
}

TEST(MergeCoincidentBoundaryVertices, ClosedMeshUnchanged) {
  Manifold m = shapes::cube();
  const Manifold before = m;
  merge_coincident_boundary_vertices(m, 0.5);
  EXPECT_TRUE(test::same_arrays(before, m));
}

TEST(FlipOrientation, NormalsAndVolumeFlip) {
  for (int s = 0; s < 4; ++s) {
    const Manifold ref = s == 0   ? shapes::icosphere(2)
                         : s == 1 ? shapes::cube()
                         : s == 2 ? shapes::grid(3, 2)
                                  : shapes::with_isolated_vertex();
    Manifold m = ref;
    flip_orientation(m);
    ASSERT_TRUE(valid(m)) << s;
    for (FaceID f : m.faces()) {
      EXPECT_LT((m.face_normal(f) + ref.face_normal(f)).norm(), 1e-12) << s;
      EXPECT_EQ(m.no_edges(f), ref.no_edges(f));
    }
    for (VertexID v : m.vertices()) {
      EXPECT_EQ(m.valency(v), ref.valency(v));
      EXPECT_EQ(m.is_vertex_at_boundary(v), ref.is_vertex_at_boundary(v));
    }
    if (closed(ref)) {
      EXPECT_NEAR(volume(m), -volume(ref), 1e-12);
    }
    EXPECT_EQ(count_boundary_curves(m), count_boundary_curves(ref));
    flip_orientation(m);
    EXPECT_TRUE(test::same_arrays(m, ref)) << s;
    EXPECT_TRUE(valid(m));
  }
}

TEST(FlipOrientation, AfterEditsWithDeadElements) {
  Manifold m = shapes::icosphere(2);
  for (int i = 0; i < 20; ++i) {
    const HalfEdgeID h{static_cast<std::uint32_t>(7 * i)};
    if (m.halfedge_in_use(h)) m.collapse_edge(h);
  }
  m.remove_face(m.faces().to_vector().front());
  ASSERT_TRUE(valid(m));
  const Manifold ref = m;
  flip_orientation(m);
  EXPECT_TRUE(valid(m));
  flip_orientation(m);
  EXPECT_TRUE(test::same_arrays(m, ref));
}

}  // namespace
}  // namespace hmesh
