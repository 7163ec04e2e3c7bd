// Navigation, circulation, queries, add_face, merge_with and argument checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "support/shapes.h"

using namespace hmesh;

TEST(Navigation, OppositeIsXorOne) {
  Manifold m = shapes::icosphere(1);
  for (HalfEdgeID h : m.halfedges()) {
    EXPECT_EQ(m.opposite_halfedge(h).index(), h.index() ^ 1u);
    EXPECT_EQ(m.next_halfedge(m.prev_halfedge(h)), h);
    EXPECT_EQ(m.incident_vertex(m.opposite_halfedge(h)), m.source(h));
    EXPECT_EQ(m.incident_face(h), m.incident_face(m.next_halfedge(h)));
  }
}

TEST(Navigation, CirculateVertexCounterClockwise) {
  Manifold m = shapes::fan(6);  // centre 0, rim 1..6 counter-clockwise around +z
  const auto vs = m.circulate_vertex(VertexID{0}, 'v');
  ASSERT_EQ(vs.size(), 6u);
  // Counter-clockwise seen from +z: each next neighbour is at a larger angle.
  for (std::size_t i = 0; i + 1 < vs.size(); ++i) {
    const int a = int(vs[i]), b = int(vs[i + 1]);
    EXPECT_EQ((a % 6) + 1, b) << i;
  }
  EXPECT_EQ(m.circulate_vertex(VertexID{0}, 'f').size(), 6u);
  EXPECT_EQ(m.circulate_vertex(VertexID{0}, 'h').size(), 6u);
  // A rim vertex: 3 neighbours, 2 faces (the hole is skipped).
  EXPECT_EQ(m.circulate_vertex(VertexID{1}, 'v').size(), 3u);
  EXPECT_EQ(m.circulate_vertex(VertexID{1}, 'f').size(), 2u);
  EXPECT_THROW(m.circulate_vertex(VertexID{0}, 'x'), InvalidArgument);
}

TEST(Navigation, CirculateFace) {
  Manifold m = shapes::cube();
  for (FaceID f : m.faces()) {
    EXPECT_EQ(m.circulate_face(f, 'v').size(), 4u);
    auto nb = m.circulate_face(f, 'f');
    EXPECT_EQ(nb.size(), 4u);
    EXPECT_EQ(std::find(nb.begin(), nb.end(), f.index()), nb.end());
  }
  Manifold g = shapes::grid(2, 1);
  EXPECT_EQ(g.circulate_face(FaceID{0}, 'f'), std::vector<std::uint32_t>{1});
}

TEST(Navigation, InvalidIdsThrow) {
  Manifold m = shapes::tetrahedron();
  EXPECT_THROW(m.next_halfedge(HalfEdgeID{999}), InvalidArgument);
  EXPECT_THROW(m.next_halfedge(HalfEdgeID{}), InvalidArgument);
  EXPECT_THROW(m.valency(VertexID{4}), InvalidArgument);
  EXPECT_THROW(m.area(FaceID{4}), InvalidArgument);
  EXPECT_THROW(m.circulate_face(FaceID{}, 'v'), InvalidArgument);
  EXPECT_FALSE(m.vertex_in_use(VertexID{4}));
  EXPECT_FALSE(m.face_in_use(FaceID{}));
  EXPECT_FALSE(m.halfedge_in_use(HalfEdgeID{12}));
  EXPECT_TRUE(m.halfedge_in_use(HalfEdgeID{11}));
}

TEST(Queries, FaceMeasures) {
  Manifold m = shapes::single_quad();
  const FaceID f{0};
  EXPECT_DOUBLE_EQ(m.area(f), 1.0);
  EXPECT_DOUBLE_EQ(m.perimeter(f), 4.0);
  EXPECT_EQ(m.no_edges(f), 4);
  EXPECT_TRUE(m.face_normal(f).isApprox(Vec3(0, 0, 1)));
  EXPECT_TRUE(m.centre(f).isApprox(Vec3(0.5, 0.5, 0)));
}

TEST(Queries, VertexQueries) {
  Manifold m = shapes::octahedron();
  for (VertexID v : m.vertices()) {
    EXPECT_EQ(m.valency(v), 4);
    EXPECT_FALSE(m.is_vertex_at_boundary(v));
    // Angle-weighted normal of a regular octahedron vertex points outwards.
    EXPECT_TRUE(m.vertex_normal(v).isApprox(m.pos(v).normalized(), 1e-12));
  }
  EXPECT_TRUE(m.connected(VertexID{0}, VertexID{2}));
  EXPECT_FALSE(m.connected(VertexID{0}, VertexID{1}));
  for (HalfEdgeID h : m.halfedges()) EXPECT_NEAR(m.edge_length(h), std::sqrt(2.0), 1e-15);
  Manifold g = shapes::grid(2, 2);
  int boundary = 0;
  for (HalfEdgeID h : g.halfedges()) boundary += g.is_halfedge_at_boundary(h);
  EXPECT_EQ(boundary, 16);  // 8 boundary edges, both halfedges count
  Manifold iso = shapes::with_isolated_vertex();
  EXPECT_EQ(iso.valency(VertexID{4}), 0);
  EXPECT_EQ(iso.vertex_normal(VertexID{4}), Vec3::Zero());
  EXPECT_FALSE(iso.is_vertex_at_boundary(VertexID{4}));
}

TEST(Storage, PositionsIsZeroCopyView) {
  Manifold m = shapes::tetrahedron();
  auto p = m.positions();
  EXPECT_EQ(p.rows(), 4);
  EXPECT_EQ(p.cols(), 3);
  p(2, 1) = 7.5;
  EXPECT_EQ(m.pos(VertexID{2}).y(), 7.5);
  EXPECT_EQ(p.data(), m.pos(VertexID{0}).data());
}

TEST(Storage, IdRangesSkipDead) {
  Manifold m = shapes::cube();
  EXPECT_EQ(m.vertices().to_vector().size(), 8u);
  EXPECT_EQ(m.faces().to_vector().size(), 6u);
  EXPECT_EQ(m.halfedges().to_vector().size(), 24u);
  m.kill_face(FaceID{1});
  const auto fs = m.faces().to_vector();
  EXPECT_EQ(fs.size(), 5u);
  EXPECT_EQ(fs[1], FaceID{2});
  EXPECT_EQ(m.no_faces(), 5u);
  EXPECT_EQ(m.no_allocated_faces(), 6u);
}

TEST(Construction, AddFaceMakesIsolatedPolygon) {
  Manifold m;
  const std::array<Vec3, 5> pts = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1.5, 1, 0), Vec3(0.5, 1.5, 0), Vec3(-0.5, 1, 0)};
  const FaceID f = m.add_face(pts);
  EXPECT_EQ(m.no_vertices(), 5u);
  EXPECT_EQ(m.no_edges(f), 5);
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(count_boundary_curves(m), 1u);
  EXPECT_GT(m.face_normal(f).z(), 0.99);
  const std::array<Vec3, 2> two = {Vec3(0, 0, 0), Vec3(1, 0, 0)};
  EXPECT_THROW(m.add_face(two), InvalidArgument);
  const std::array<Vec3, 3> nan = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, std::nan(""), 0)};
  EXPECT_THROW(m.add_face(nan), InvalidArgument);
  EXPECT_EQ(m.no_faces(), 1u);
}

TEST(Construction, MergeWithShiftsIds) {
  Manifold a = shapes::tetrahedron(), b = shapes::cube();
  const double va = volume(a), vb = volume(b);
  a.merge_with(b);
  EXPECT_EQ(a.no_vertices(), 12u);
  EXPECT_EQ(a.no_faces(), 10u);
  EXPECT_EQ(a.no_edges(), 18u);
  EXPECT_TRUE(valid(a));
  EXPECT_NEAR(volume(a), va + vb, 1e-12);
  EXPECT_EQ(connected_components(a), 2u);
  a.merge_with(a);
  EXPECT_EQ(a.no_faces(), 20u);
  EXPECT_TRUE(valid(a));
}

TEST(Construction, CopyIsDeep) {
  Manifold a = shapes::cube();
  Manifold b = a;
  b.pos(VertexID{0}) = Vec3(9, 9, 9);
  EXPECT_EQ(a.pos(VertexID{0}), Vec3(0, 0, 0));
}
