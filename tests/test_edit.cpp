// Topology edits of class Manifold: every test ends with valid(m), and every
// refusal must leave the mesh byte-identical.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "support/shapes.h"
#include "support/test_util.h"

namespace hmesh {
namespace {

using test::same_arrays;

long euler(const Manifold& m) {
  return static_cast<long>(m.no_vertices()) - static_cast<long>(m.no_edges()) +
         static_cast<long>(m.no_faces());
}

bool same_counts(const Manifold& a, const Manifold& b) {
  return a.no_vertices() == b.no_vertices() && a.no_edges() == b.no_edges() &&
         a.no_faces() == b.no_faces() && a.no_allocated_vertices() == b.no_allocated_vertices() &&
         a.no_allocated_halfedges() == b.no_allocated_halfedges() &&
         a.no_allocated_faces() == b.no_allocated_faces();
}

/// Run an edit that must refuse; the mesh must not change at all.
void expect_refused(Manifold& m, const std::function<bool(Manifold&)>& edit) {
  const Manifold before = m;
  EXPECT_FALSE(edit(m));
  EXPECT_TRUE(same_arrays(before, m));
  EXPECT_TRUE(same_counts(before, m));
}

std::vector<HalfEdgeID> boundary_halfedges(const Manifold& m) {
  std::vector<HalfEdgeID> r;
  for (HalfEdgeID h : m.halfedges())
    if (!m.face(h).valid()) r.push_back(h);
  return r;
}

HalfEdgeID interior_halfedge_with_interior_ends(const Manifold& m) {
  for (HalfEdgeID h : m.halfedges())
    if (!m.is_halfedge_at_boundary(h) && !m.is_vertex_at_boundary(m.vert(h)) &&
        !m.is_vertex_at_boundary(m.source(h)))
      return h;
  return HalfEdgeID{};
}

// ----------------------------------------------------------------- bad ids
TEST(EditIds, UnusedIdsThrow) {
  Manifold m = shapes::tetrahedron();
  const HalfEdgeID bad_h{999};
  const VertexID bad_v{999};
  const FaceID bad_f{999};
  EXPECT_THROW(m.flip_edge(bad_h), InvalidArgument);
  EXPECT_THROW(m.precond_flip_edge(bad_h), InvalidArgument);
  EXPECT_THROW(m.collapse_edge(bad_h), InvalidArgument);
  EXPECT_THROW(m.precond_collapse_edge(bad_h), InvalidArgument);
  EXPECT_THROW(m.split_edge(bad_h), InvalidArgument);
  EXPECT_THROW(m.merge_faces(bad_h), InvalidArgument);
  EXPECT_THROW(m.close_hole(bad_h), InvalidArgument);
  EXPECT_THROW(m.remove_edge(bad_h), InvalidArgument);
  EXPECT_THROW(m.stitch_boundary_edges(bad_h, HalfEdgeID{0}), InvalidArgument);
  EXPECT_THROW(m.stitch_boundary_edges(HalfEdgeID{0}, bad_h), InvalidArgument);
  EXPECT_THROW(m.remove_vertex(bad_v), InvalidArgument);
  EXPECT_THROW(m.remove_face(bad_f), InvalidArgument);
  EXPECT_THROW(m.split_face_by_vertex(bad_f), InvalidArgument);
  EXPECT_THROW(m.split_face_by_edge(bad_f, VertexID{0}, VertexID{1}), InvalidArgument);
  EXPECT_THROW(m.split_face_by_edge(FaceID{0}, bad_v, VertexID{1}), InvalidArgument);
  EXPECT_THROW(m.split_edge(HalfEdgeID{}), InvalidArgument);
  // Dead ids too.
  m.remove_face(FaceID{0});
  EXPECT_THROW(m.remove_face(FaceID{0}), InvalidArgument);
  EXPECT_THROW(m.split_face_by_vertex(FaceID{0}), InvalidArgument);
  EXPECT_TRUE(valid(m));
}

// -------------------------------------------------------------------- flip
TEST(FlipEdge, FlipAllFlippableEdgesOfIcosphere) {
  Manifold m = shapes::icosphere(2);
  const auto v = m.no_vertices(), e = m.no_edges(), f = m.no_faces();
  int flipped = 0, refused = 0;
  for (EdgeID ed : m.edges().to_vector()) {
    const HalfEdgeID h = halfedge_of(ed);
    if (m.precond_flip_edge(h)) {
      const VertexID a = m.vert(m.next(h)), b = m.vert(m.next(Manifold::opp(h)));
      ASSERT_TRUE(m.flip_edge(h));
      ++flipped;
      // The edge now joins the two former apexes.
      EXPECT_TRUE((m.vert(h) == b && m.source(h) == a));
      ASSERT_TRUE(valid(m));
    } else {
      expect_refused(m, [&](Manifold& mm) { return mm.flip_edge(h); });
      ++refused;
    }
  }
  EXPECT_GT(flipped, 100);
  EXPECT_GT(refused, 0);
  EXPECT_EQ(m.no_vertices(), v);
  EXPECT_EQ(m.no_edges(), e);
  EXPECT_EQ(m.no_faces(), f);
  for (FaceID fid : m.faces()) EXPECT_EQ(m.no_edges(fid), 3);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(FlipEdge, FlipTwiceRestoresConnectivity) {
  Manifold m = shapes::icosphere(1);
  const HalfEdgeID h = interior_halfedge_with_interior_ends(m);
  const VertexID a = m.source(h), b = m.vert(h);
  ASSERT_TRUE(m.flip_edge(h));
  EXPECT_FALSE(m.connected(a, b));
  ASSERT_TRUE(m.flip_edge(h));
  EXPECT_TRUE(m.connected(a, b));
  EXPECT_TRUE(valid(m));
}

TEST(FlipEdge, Refusals) {
  Manifold tet = shapes::tetrahedron();  // every vertex has valency 3
  for (HalfEdgeID h : tet.halfedges().to_vector())
    expect_refused(tet, [&](Manifold& mm) { return mm.flip_edge(h); });
  Manifold cube = shapes::cube();  // quads
  for (HalfEdgeID h : cube.halfedges().to_vector())
    expect_refused(cube, [&](Manifold& mm) { return mm.flip_edge(h); });
  Manifold grid = shapes::triangle_grid(3, 3);
  for (HalfEdgeID h : boundary_halfedges(grid)) {
    expect_refused(grid, [&](Manifold& mm) { return mm.flip_edge(h); });
    expect_refused(grid, [&](Manifold& mm) { return mm.flip_edge(Manifold::opp(h)); });
  }
  EXPECT_TRUE(valid(tet));
  EXPECT_TRUE(valid(cube));
  EXPECT_TRUE(valid(grid));
}

TEST(FlipEdge, OpenMeshKeepsBoundaryOut) {
  Manifold m = shapes::triangle_grid(4, 4);
  int flipped = 0;
  for (EdgeID ed : m.edges().to_vector())
    if (m.flip_edge(halfedge_of(ed))) {
      ++flipped;
      ASSERT_TRUE(valid(m));
    }
  EXPECT_GT(flipped, 0);
  EXPECT_TRUE(valid(m));
}

// ---------------------------------------------------------------- collapse
TEST(CollapseEdge, KeepsTargetAndAverages) {
  Manifold m = shapes::icosphere(1);
  const HalfEdgeID h = interior_halfedge_with_interior_ends(m);
  const VertexID v0 = m.source(h), v1 = m.vert(h);
  const Vec3 mid = 0.5 * (m.pos(v0) + m.pos(v1));
  const auto v = m.no_vertices(), e = m.no_edges(), f = m.no_faces();
  ASSERT_TRUE(m.collapse_edge(h, true));
  EXPECT_FALSE(m.vertex_in_use(v0));
  EXPECT_TRUE(m.vertex_in_use(v1));
  EXPECT_LT((m.pos(v1) - mid).norm(), 1e-15);
  EXPECT_EQ(m.no_vertices(), v - 1);
  EXPECT_EQ(m.no_edges(), e - 3);
  EXPECT_EQ(m.no_faces(), f - 2);
  EXPECT_TRUE(valid(m));
}

TEST(CollapseEdge, WithoutAveragingTargetStays) {
  Manifold m = shapes::icosphere(1);
  const HalfEdgeID h = interior_halfedge_with_interior_ends(m);
  const VertexID v1 = m.vert(h);
  const Vec3 p = m.pos(v1);
  ASSERT_TRUE(m.collapse_edge(h));
  EXPECT_EQ(m.pos(v1), p);
  EXPECT_TRUE(valid(m));
}

TEST(CollapseEdge, TetrahedronRefused) {
  Manifold m = shapes::tetrahedron();
  for (HalfEdgeID h : m.halfedges().to_vector()) {
    EXPECT_FALSE(m.precond_collapse_edge(h));
    expect_refused(m, [&](Manifold& mm) { return mm.collapse_edge(h); });
  }
  EXPECT_TRUE(valid(m));
}

TEST(CollapseEdge, SingleTriangleRefused) {
  Manifold m = shapes::single_triangle();
  for (HalfEdgeID h : m.halfedges().to_vector())
    expect_refused(m, [&](Manifold& mm) { return mm.collapse_edge(h); });
  EXPECT_TRUE(valid(m));
}

TEST(CollapseEdge, UntilSmallClosed) {
  for (int shape = 0; shape < 3; ++shape) {
    Manifold m = shape == 0 ? shapes::icosphere(2) : shape == 1 ? shapes::octahedron()
                                                                : shapes::cube_triangles();
    const long chi = euler(m);
    bool progress = true;
    while (progress && m.no_vertices() > 4) {
      progress = false;
      for (HalfEdgeID h : m.halfedges().to_vector()) {
        if (!m.halfedge_in_use(h)) continue;
        if (!m.precond_collapse_edge(h)) {
          expect_refused(m, [&](Manifold& mm) { return mm.collapse_edge(h); });
          continue;
        }
        ASSERT_TRUE(m.collapse_edge(h, true));
        ASSERT_TRUE(valid(m));
        ASSERT_EQ(euler(m), chi);
        progress = true;
        break;
      }
    }
    EXPECT_EQ(m.no_vertices(), 4u) << shape;  // a tetrahedron is where it stops
    EXPECT_EQ(m.no_faces(), 4u);
    EXPECT_TRUE(closed(m));
    EXPECT_TRUE(valid(m));
    m.cleanup();
    EXPECT_TRUE(valid(m));
  }
}

TEST(CollapseEdge, OpenMeshesUntilSmall) {
  for (int shape = 0; shape < 3; ++shape) {
    Manifold m = shape == 0 ? shapes::triangle_grid(5, 4) : shape == 1 ? shapes::fan(8)
                                                                      : shapes::grid(4, 3);
    const long chi = euler(m);
    int collapsed = 0;
    bool progress = true;
    while (progress) {
      progress = false;
      for (HalfEdgeID h : m.halfedges().to_vector()) {
        if (!m.halfedge_in_use(h)) continue;
        if (!m.precond_collapse_edge(h)) continue;
        ASSERT_TRUE(m.collapse_edge(h));
        ASSERT_TRUE(valid(m)) << shape << " after " << collapsed;
        ASSERT_EQ(euler(m), chi);
        ++collapsed;
        progress = true;
        break;
      }
    }
    EXPECT_GT(collapsed, 0);
    EXPECT_LE(m.no_vertices(), 4u) << shape;
    EXPECT_FALSE(closed(m));
    EXPECT_TRUE(valid(m));
  }
}

TEST(CollapseEdge, BoundaryCases) {
  // Boundary edge of a triangle grid: allowed, the boundary stays a loop.
  Manifold m = shapes::triangle_grid(3, 3);
  const auto nb = boundary_halfedges(m).size();
  HalfEdgeID hb;
  for (HalfEdgeID h : boundary_halfedges(m))
    if (m.precond_collapse_edge(h)) hb = h;
  ASSERT_TRUE(hb.valid());
  ASSERT_TRUE(m.collapse_edge(hb));
  EXPECT_EQ(boundary_halfedges(m).size(), nb - 1);
  EXPECT_EQ(count_boundary_curves(m), 1u);
  EXPECT_TRUE(valid(m));

  // Interior edge with both end points on the boundary: merging holes, refused.
  Manifold g = shapes::triangle_grid(3, 3);
  int refused = 0;
  for (HalfEdgeID h : g.halfedges().to_vector())
    if (!g.is_halfedge_at_boundary(h) && g.is_vertex_at_boundary(g.vert(h)) &&
        g.is_vertex_at_boundary(g.source(h))) {
      expect_refused(g, [&](Manifold& mm) { return mm.collapse_edge(h); });
      ++refused;
    }
  EXPECT_GT(refused, 0);

  // Interior vertex collapsed onto a boundary vertex: allowed.
  Manifold k = shapes::triangle_grid(3, 3);
  int done = 0;
  for (HalfEdgeID h : k.halfedges().to_vector())
    if (k.halfedge_in_use(h) && !k.is_vertex_at_boundary(k.source(h)) &&
        k.is_vertex_at_boundary(k.vert(h)) && k.collapse_edge(h)) {
      ++done;
      ASSERT_TRUE(valid(k));
    }
  EXPECT_GT(done, 0);
  EXPECT_TRUE(valid(k));
}

TEST(CollapseEdge, QuadsLoseACorner) {
  Manifold m = shapes::grid(3, 3);
  const HalfEdgeID h = interior_halfedge_with_interior_ends(m);
  ASSERT_TRUE(h.valid());
  const FaceID f0 = m.face(h), f1 = m.face(Manifold::opp(h));
  const auto v = m.no_vertices(), e = m.no_edges(), f = m.no_faces();
  ASSERT_TRUE(m.collapse_edge(h));
  EXPECT_EQ(m.no_vertices(), v - 1);
  EXPECT_EQ(m.no_edges(), e - 1);
  EXPECT_EQ(m.no_faces(), f);
  EXPECT_EQ(m.no_edges(f0), 3);
  EXPECT_EQ(m.no_edges(f1), 3);
  EXPECT_TRUE(valid(m));
}

TEST(CollapseEdge, ValencyTwoEndPoint) {
  // split_edge makes a valency-2 vertex between a triangle and a quad-like face;
  // collapsing it away again must give a valid mesh.
  Manifold m = shapes::icosphere(1);
  const HalfEdgeID h = interior_halfedge_with_interior_ends(m);
  const VertexID vn = m.split_edge(h);
  ASSERT_TRUE(valid(m));
  ASSERT_EQ(m.valency(vn), 2);
  const HalfEdgeID hp = m.prev(h);  // vo -> vn
  const HalfEdgeID out_h = h;       // vn -> v
  Manifold a = m, b = m;
  ASSERT_TRUE(a.collapse_edge(out_h));   // vn removed, onto v
  EXPECT_TRUE(valid(a));
  ASSERT_TRUE(b.collapse_edge(Manifold::opp(hp)));  // vn onto vo
  EXPECT_TRUE(valid(b));
  ASSERT_TRUE(m.collapse_edge(hp));  // vo onto vn
  EXPECT_TRUE(valid(m));
}

// ------------------------------------------------------------------- split
TEST(SplitEdge, EveryEdgeOfTetrahedron) {
  Manifold m = shapes::tetrahedron();
  for (EdgeID e : m.edges().to_vector()) {
    const HalfEdgeID h = halfedge_of(e);
    const VertexID a = m.source(h), b = m.vert(h);
    const Vec3 mid = 0.5 * (m.pos(a) + m.pos(b));
    const VertexID vn = m.split_edge(h);
    ASSERT_TRUE(m.vertex_in_use(vn));
    EXPECT_EQ(m.pos(vn), mid);
    EXPECT_EQ(m.vert(m.prev(h)), vn);  // the new halfedge is prev of h
    EXPECT_EQ(m.source(h), vn);
    EXPECT_EQ(m.vert(h), b);
    EXPECT_EQ(m.source(m.prev(h)), a);
    EXPECT_EQ(m.valency(vn), 2);
    ASSERT_TRUE(valid(m));
  }
  EXPECT_EQ(m.no_vertices(), 10u);
  EXPECT_EQ(m.no_edges(), 12u);
  EXPECT_EQ(m.no_faces(), 4u);
  for (FaceID f : m.faces()) EXPECT_EQ(m.no_edges(f), 6);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(SplitEdge, BoundaryEdgesBothDirections) {
  Manifold m = shapes::grid(2, 2);
  const auto bh = boundary_halfedges(m);
  for (std::size_t i = 0; i < bh.size(); ++i) {
    const HalfEdgeID h = i % 2 ? bh[i] : Manifold::opp(bh[i]);
    const VertexID vn = m.split_edge(h);
    EXPECT_TRUE(m.is_vertex_at_boundary(vn));
    EXPECT_FALSE(m.face(m.out(vn)).valid());
    ASSERT_TRUE(valid(m));
  }
  EXPECT_EQ(boundary_halfedges(m).size(), 2 * bh.size());
  EXPECT_TRUE(valid(m));
}

TEST(SplitFace, ByEdge) {
  Manifold m = shapes::cube();
  const FaceID f{0};
  std::vector<VertexID> c;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { c.push_back(m.vert(h)); });
  ASSERT_EQ(c.size(), 4u);
  // Refusals: same vertex, adjacent corners, a vertex not on f.
  VertexID other;
  for (VertexID v : m.vertices())
    if (std::find(c.begin(), c.end(), v) == c.end()) other = v;
  const Manifold before = m;
  EXPECT_FALSE(m.split_face_by_edge(f, c[0], c[0]).valid());
  EXPECT_FALSE(m.split_face_by_edge(f, c[0], c[1]).valid());
  EXPECT_FALSE(m.split_face_by_edge(f, c[1], c[0]).valid());
  EXPECT_FALSE(m.split_face_by_edge(f, c[0], other).valid());
  EXPECT_TRUE(same_arrays(before, m));
  EXPECT_TRUE(same_counts(before, m));

  const FaceID g = m.split_face_by_edge(f, c[0], c[2]);
  ASSERT_TRUE(g.valid());
  EXPECT_EQ(m.no_faces(), 7u);
  EXPECT_EQ(m.no_edges(), 13u);
  EXPECT_EQ(m.no_edges(f), 3);
  EXPECT_EQ(m.no_edges(g), 3);
  // c[0] -> c[1] -> c[2] (ccw from v0 to v1) stays with f.
  std::vector<VertexID> cf;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { cf.push_back(m.vert(h)); });
  EXPECT_NE(std::find(cf.begin(), cf.end(), c[1]), cf.end());
  EXPECT_TRUE(m.connected(c[0], c[2]));
  EXPECT_TRUE(valid(m));
  // Now c[0] and c[2] are joined: a second split is refused.
  EXPECT_FALSE(m.split_face_by_edge(g, c[2], c[0]).valid());
  EXPECT_TRUE(valid(m));
}

TEST(SplitFace, ByEdgeOnPolygon) {
  std::vector<Vec3> hex;
  for (int i = 0; i < 6; ++i) hex.emplace_back(std::cos(i * 1.0471975511965976), std::sin(i * 1.0471975511965976), 0.0);
  Manifold p;
  const FaceID f = p.add_face(hex);
  std::vector<VertexID> c;
  p.for_each_face_halfedge(f, [&](HalfEdgeID h) { c.push_back(p.vert(h)); });
  const FaceID g = p.split_face_by_edge(f, c[1], c[4]);
  ASSERT_TRUE(g.valid());
  EXPECT_EQ(p.no_edges(f), 4);
  EXPECT_EQ(p.no_edges(g), 4);
  EXPECT_TRUE(valid(p));
  const FaceID g2 = p.split_face_by_edge(g, c[4], c[0]);
  ASSERT_TRUE(g2.valid());
  EXPECT_EQ(p.no_faces(), 3u);
  EXPECT_TRUE(valid(p));
}

TEST(SplitFace, ByVertexEveryCubeFace) {
  Manifold m = shapes::cube();
  for (FaceID f : m.faces().to_vector()) {
    const Vec3 c = m.centre(f);
    const VertexID v = m.split_face_by_vertex(f);
    EXPECT_LT((m.pos(v) - c).norm(), 1e-15);
    EXPECT_EQ(m.valency(v), 4);
    EXPECT_FALSE(m.face_in_use(f));
    ASSERT_TRUE(valid(m));
  }
  EXPECT_EQ(m.no_vertices(), 14u);
  EXPECT_EQ(m.no_faces(), 24u);
  EXPECT_EQ(m.no_edges(), 36u);
  EXPECT_NEAR(volume(m), 1.0, 1e-12);
  EXPECT_TRUE(valid(m));
}

TEST(SplitFace, ByVertexOpen) {
  Manifold m = shapes::single_triangle();
  const VertexID v = m.split_face_by_vertex(FaceID{0});
  EXPECT_FALSE(m.is_vertex_at_boundary(v));
  EXPECT_EQ(m.no_faces(), 3u);
  for (VertexID c : m.vertices())
    if (c != v) {
      EXPECT_FALSE(m.face(m.out(c)).valid());
    }
  EXPECT_TRUE(valid(m));
}

// ------------------------------------------------------------ merge faces
TEST(MergeFaces, TwoTrianglesOfCubeGiveQuad) {
  Manifold m = shapes::cube_triangles();
  // The diagonal of the first side: the edge joining faces 0 and 1.
  HalfEdgeID d;
  m.for_each_face_halfedge(FaceID{0}, [&](HalfEdgeID h) {
    if (m.face(Manifold::opp(h)) == FaceID{1}) d = h;
  });
  ASSERT_TRUE(d.valid());
  ASSERT_TRUE(m.merge_faces(d));
  EXPECT_EQ(m.no_faces(), 11u);
  EXPECT_EQ(m.no_edges(), 17u);
  EXPECT_EQ(m.no_edges(FaceID{0}), 4);
  EXPECT_FALSE(m.face_in_use(FaceID{1}));
  EXPECT_TRUE(valid(m));
}

TEST(MergeFaces, Refusals) {
  Manifold g = shapes::grid(2, 2);
  for (HalfEdgeID h : boundary_halfedges(g)) {
    expect_refused(g, [&](Manifold& mm) { return mm.merge_faces(h); });
    expect_refused(g, [&](Manifold& mm) { return mm.merge_faces(Manifold::opp(h)); });
  }
  // Two faces sharing two edges (after a split_edge): refused.
  Manifold m = shapes::cube();
  const HalfEdgeID h{0};
  m.split_edge(h);
  ASSERT_TRUE(valid(m));
  expect_refused(m, [&](Manifold& mm) { return mm.merge_faces(h); });
  expect_refused(m, [&](Manifold& mm) { return mm.merge_faces(mm.prev(h)); });
  EXPECT_TRUE(valid(m));
  EXPECT_TRUE(valid(g));
}

TEST(MergeFaces, AllInteriorEdgesOfGrid) {
  Manifold m = shapes::triangle_grid(4, 4);
  int merged = 0;
  for (EdgeID e : m.edges().to_vector())
    if (m.edge_in_use(e) && m.merge_faces(halfedge_of(e))) {
      ++merged;
      ASSERT_TRUE(valid(m));
    }
  EXPECT_GT(merged, 10);
  EXPECT_TRUE(valid(m));
}

// --------------------------------------------------------------- close hole
TEST(CloseHole, GridBecomesClosed) {
  Manifold m = shapes::grid(3, 3);
  const auto f = m.no_faces();
  const HalfEdgeID h = boundary_halfedges(m).front();
  const FaceID nf = m.close_hole(h);
  ASSERT_TRUE(nf.valid());
  EXPECT_EQ(m.no_edges(nf), 12);
  EXPECT_EQ(m.no_faces(), f + 1);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
  // Not on a hole: returns the face, changes nothing.
  const Manifold before = m;
  EXPECT_EQ(m.close_hole(h), nf);
  EXPECT_TRUE(same_arrays(before, m));
}

TEST(CloseHole, RemoveFaceThenCloseHoleRestoresCounts) {
  Manifold m = shapes::icosphere(1);
  const auto v = m.no_vertices(), e = m.no_edges(), f = m.no_faces();
  const FaceID f0{7};
  const HalfEdgeID h = m.last(f0);
  ASSERT_TRUE(m.remove_face(f0));
  EXPECT_EQ(m.no_vertices(), v);
  EXPECT_EQ(m.no_edges(), e);
  EXPECT_EQ(m.no_faces(), f - 1);
  EXPECT_FALSE(closed(m));
  ASSERT_TRUE(valid(m));
  const FaceID nf = m.close_hole(h);
  EXPECT_TRUE(nf.valid());
  EXPECT_EQ(m.no_faces(), f);
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

// ------------------------------------------------------------------ remove
TEST(RemoveFace, BoundaryFaceLosesItsBoundaryEdgesAndCorner) {
  Manifold m = shapes::grid(2, 2);  // 9 vertices, 12 edges, 4 quads
  FaceID corner;
  for (FaceID f : m.faces()) {
    int nb = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) { nb += !m.face(Manifold::opp(h)).valid(); });
    if (nb == 2 && !corner.valid()) corner = f;
  }
  ASSERT_TRUE(corner.valid());
  ASSERT_TRUE(m.remove_face(corner));
  EXPECT_EQ(m.no_vertices(), 8u);
  EXPECT_EQ(m.no_edges(), 10u);
  EXPECT_EQ(m.no_faces(), 3u);
  EXPECT_TRUE(valid(m));
}

TEST(RemoveFace, PinchedVertexIsKept) {
  // Remove two diagonally opposite quads of a 2x2 grid: the centre vertex
  // touches two holes, which is allowed (as in GEL): no vertex is added.
  Manifold m = shapes::grid(2, 2);
  std::vector<FaceID> corners;
  VertexID centre;
  for (VertexID v : m.vertices())
    if (!m.is_vertex_at_boundary(v)) centre = v;
  ASSERT_TRUE(centre.valid());
  std::vector<FaceID> around;
  for (auto i : m.circulate_vertex(centre, 'f')) around.push_back(FaceID{i});
  ASSERT_EQ(around.size(), 4u);
  ASSERT_TRUE(m.remove_face(around[0]));
  ASSERT_TRUE(valid(m));
  ASSERT_TRUE(m.remove_face(around[2]));
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(m.no_faces(), 2u);
  EXPECT_EQ(m.no_edges(), 8u);
  EXPECT_EQ(m.no_vertices(), 7u);
  EXPECT_EQ(connected_components(m), 2u);
  EXPECT_TRUE(m.is_vertex_at_boundary(centre));
  EXPECT_EQ(m.valency(centre), 4);
}

TEST(RemoveFace, AllFacesOfCube) {
  Manifold m = shapes::cube();
  for (FaceID f : m.faces().to_vector()) {
    ASSERT_TRUE(m.remove_face(f));
    ASSERT_TRUE(valid(m));
  }
  EXPECT_EQ(m.no_vertices(), 0u);
  EXPECT_EQ(m.no_edges(), 0u);
  EXPECT_EQ(m.no_faces(), 0u);
  m.cleanup();
  EXPECT_TRUE(valid(m));
}

TEST(RemoveFace, SingleFaces) {
  for (Manifold m : {shapes::single_triangle(), shapes::single_quad()}) {
    ASSERT_TRUE(m.remove_face(FaceID{0}));
    EXPECT_EQ(m.no_vertices(), 0u);
    EXPECT_EQ(m.no_edges(), 0u);
    EXPECT_TRUE(valid(m));
  }
}

TEST(RemoveVertex, InteriorVertexMakesHole) {
  Manifold m = shapes::icosphere(1);
  const VertexID v{0};
  const int k = m.valency(v);
  const auto nv = m.no_vertices(), ne = m.no_edges(), nf = m.no_faces();
  ASSERT_TRUE(m.remove_vertex(v));
  EXPECT_FALSE(m.vertex_in_use(v));
  EXPECT_EQ(m.no_vertices(), nv - 1);
  EXPECT_EQ(m.no_edges(), ne - k);
  EXPECT_EQ(m.no_faces(), nf - k);
  EXPECT_EQ(boundary_halfedges(m).size(), static_cast<std::size_t>(k));
  EXPECT_TRUE(valid(m));
  ASSERT_TRUE(m.close_hole(boundary_halfedges(m).front()).valid());
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(RemoveVertex, BoundaryAndIsolatedVertices) {
  Manifold m = shapes::grid(3, 3);
  for (VertexID v : m.vertices().to_vector())
    if (m.vertex_in_use(v) && m.is_vertex_at_boundary(v)) {
      ASSERT_TRUE(m.remove_vertex(v));
      ASSERT_TRUE(valid(m));
    }
  EXPECT_TRUE(valid(m));
  Manifold iso = shapes::with_isolated_vertex();
  VertexID lone;
  for (VertexID v : iso.vertices())
    if (!iso.out(v).valid()) lone = v;
  ASSERT_TRUE(lone.valid());
  const auto nv = iso.no_vertices();
  ASSERT_TRUE(iso.remove_vertex(lone));
  EXPECT_EQ(iso.no_vertices(), nv - 1);
  EXPECT_TRUE(valid(iso));
}

TEST(RemoveEdge, RemovesBothFaces) {
  Manifold m = shapes::icosphere(1);
  const auto nv = m.no_vertices(), ne = m.no_edges(), nf = m.no_faces();
  ASSERT_TRUE(m.remove_edge(HalfEdgeID{10}));
  EXPECT_FALSE(m.halfedge_in_use(HalfEdgeID{10}));
  EXPECT_EQ(m.no_vertices(), nv);
  EXPECT_EQ(m.no_edges(), ne - 1);
  EXPECT_EQ(m.no_faces(), nf - 2);
  EXPECT_EQ(boundary_halfedges(m).size(), 4u);
  EXPECT_TRUE(valid(m));
  // A boundary edge: only one face goes.
  Manifold g = shapes::grid(3, 1);
  ASSERT_TRUE(g.remove_edge(boundary_halfedges(g).front()));
  EXPECT_EQ(g.no_faces(), 2u);
  EXPECT_TRUE(valid(g));
}

// ------------------------------------------------------------ stitch (edge)
TEST(StitchBoundaryEdges, TwoTriangles) {
  // Two separate triangles with a geometrically shared edge (1,0,0)-(0,1,0).
  Manifold m;
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0), d(1, 1, 0);
  m.add_face(std::vector<Vec3>{a, b, c});
  m.add_face(std::vector<Vec3>{b, d, c});
  ASSERT_TRUE(valid(m));
  HalfEdgeID h0, h1;
  for (HalfEdgeID h : boundary_halfedges(m)) {
    const Vec3 s = m.pos(m.source(h)), t = m.pos(m.vert(h));
    if (s == c && t == b && m.face(Manifold::opp(h)) == FaceID{0}) h0 = h;
    if (s == b && t == c && m.face(Manifold::opp(h)) == FaceID{1}) h1 = h;
  }
  ASSERT_TRUE(h0.valid() && h1.valid());
  // Refusals first: an edge with itself, an interior halfedge, same face.
  expect_refused(m, [&](Manifold& mm) { return mm.stitch_boundary_edges(h0, h0); });
  expect_refused(m, [&](Manifold& mm) { return mm.stitch_boundary_edges(h0, Manifold::opp(h1)); });
  expect_refused(m, [&](Manifold& mm) { return mm.stitch_boundary_edges(h0, mm.next(h0)); });
  ASSERT_TRUE(m.stitch_boundary_edges(h0, h1));
  EXPECT_EQ(m.no_vertices(), 4u);
  EXPECT_EQ(m.no_edges(), 5u);
  EXPECT_EQ(m.no_faces(), 2u);
  EXPECT_EQ(boundary_halfedges(m).size(), 4u);
  EXPECT_TRUE(valid(m));
}

TEST(StitchBoundaryEdges, ClosingACut) {
  // The four faces of a tetrahedron as separate polygons, stitched pairwise by
  // hand: the last stitches join edges whose end points are already shared.
  Manifold m;
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0), d(0, 0, 1);
  m.add_face(std::vector<Vec3>{a, c, b});
  m.add_face(std::vector<Vec3>{a, b, d});
  m.add_face(std::vector<Vec3>{b, c, d});
  m.add_face(std::vector<Vec3>{a, d, c});
  ASSERT_TRUE(valid(m));
  // Stitch everything pairwise, in id order, until nothing changes.
  bool progress = true;
  while (progress) {
    progress = false;
    for (HalfEdgeID h0 : boundary_halfedges(m))
      for (HalfEdgeID h1 : boundary_halfedges(m)) {
        if (!m.halfedge_in_use(h0) || !m.halfedge_in_use(h1) || m.face(h0).valid() || m.face(h1).valid())
          continue;
        if (m.pos(m.source(h0)) == m.pos(m.vert(h1)) && m.pos(m.vert(h0)) == m.pos(m.source(h1))) {
          const Manifold before = m;
          if (m.stitch_boundary_edges(h0, h1)) {
            progress = true;
            ASSERT_TRUE(valid(m));
          } else {
            ASSERT_TRUE(same_arrays(before, m));
          }
        }
      }
  }
  EXPECT_TRUE(closed(m));
  EXPECT_EQ(m.no_vertices(), 4u);
  EXPECT_EQ(m.no_edges(), 6u);
  EXPECT_TRUE(valid(m));
}

// ---------------------------------------------------------- random stress
class EditStress : public ::testing::TestWithParam<unsigned> {};

TEST_P(EditStress, RandomEditsOnIcosphere) {
  Manifold m = shapes::icosphere(3);
  std::mt19937 rng(GetParam());
  auto pick = [&](std::size_t n) { return static_cast<std::uint32_t>(rng() % std::max<std::size_t>(n, 1)); };
  auto rand_h = [&]() -> HalfEdgeID {
    for (int t = 0; t < 1000; ++t) {
      const HalfEdgeID h{pick(m.no_allocated_halfedges())};
      if (m.halfedge_in_use(h)) return h;
    }
    return HalfEdgeID{};
  };
  auto rand_f = [&]() -> FaceID {
    for (int t = 0; t < 1000; ++t) {
      const FaceID f{pick(m.no_allocated_faces())};
      if (m.face_in_use(f)) return f;
    }
    return FaceID{};
  };
  auto rand_v = [&]() -> VertexID {
    for (int t = 0; t < 1000; ++t) {
      const VertexID v{pick(m.no_allocated_vertices())};
      if (m.vertex_in_use(v)) return v;
    }
    return VertexID{};
  };
  int done[16] = {}, refused[16] = {};
  for (int it = 0; it < 2000; ++it) {
    if (m.no_faces() < 50) break;
    const int op = static_cast<int>(rng() % 100);
    const Manifold before = m;
    bool ok = false;
    int kind = 0;
    const HalfEdgeID h = rand_h();
    const FaceID f = rand_f();
    if (!h.valid() || !f.valid()) break;
    if (op < 20) {
      kind = 0;
      ok = m.flip_edge(h);
    } else if (op < 40) {
      kind = 1;
      ok = m.collapse_edge(h, rng() % 2);
    } else if (op < 50) {
      kind = 2;
      ok = m.split_edge(h).valid();
    } else if (op < 58) {
      kind = 3;
      std::vector<VertexID> c;
      m.for_each_face_halfedge(f, [&](HalfEdgeID x) { c.push_back(m.vert(x)); });
      ok = m.split_face_by_edge(f, c[pick(c.size())], c[pick(c.size())]).valid();
    } else if (op < 63) {
      kind = 4;
      ok = m.split_face_by_vertex(f).valid();
    } else if (op < 75) {
      kind = 5;
      ok = m.merge_faces(h);
    } else if (op < 78) {
      kind = 6;
      ok = m.remove_face(f);
    } else if (op < 80) {
      kind = 7;
      const VertexID v = rand_v();
      ok = v.valid() && m.remove_vertex(v);
    } else if (op < 82) {
      kind = 8;
      ok = m.remove_edge(h);
    } else if (op < 92) {
      kind = 9;
      const auto bh = boundary_halfedges(m);
      if (!bh.empty()) ok = m.close_hole(bh[pick(bh.size())]).valid();
    } else {
      kind = 10;
      const auto bh = boundary_halfedges(m);
      if (bh.size() >= 2) {
        // Prefer a nearby pair: a boundary halfedge and another one of its hole.
        const HalfEdgeID h0 = bh[pick(bh.size())];
        HalfEdgeID h1 = h0;
        const int steps = 2 + static_cast<int>(pick(4));
        for (int s = 0; s < steps; ++s) h1 = m.next(h1);
        ok = m.stitch_boundary_edges(h0, h1);
      }
    }
    ASSERT_TRUE(valid(m)) << "iteration " << it << " op kind " << kind << " ok " << ok;
    if (ok) {
      ++done[kind];
    } else {
      ++refused[kind];
      ASSERT_TRUE(same_arrays(before, m) && same_counts(before, m))
            << "refusal changed the mesh: iteration " << it << " kind " << kind;
    }
  }
  int iterations = 0;
  for (int k = 0; k < 11; ++k) iterations += done[k] + refused[k];
  EXPECT_EQ(iterations, 2000);
  for (int k = 0; k < 11; ++k) {
    EXPECT_GT(done[k], 0) << "edit kind " << k << " never succeeded";
  }
  m.cleanup();
  EXPECT_TRUE(valid(m));
}

INSTANTIATE_TEST_SUITE_P(Seeds, EditStress, ::testing::Values(12345u, 1u, 2u, 3u, 4u, 5u));

}  // namespace
}  // namespace hmesh
