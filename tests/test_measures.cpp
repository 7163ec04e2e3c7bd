// Whole-mesh measures against analytic values, and their determinism.
#include <gtest/gtest.h>

#include <cmath>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/shapes.h"

using namespace hmesh;

TEST(Measures, UnitCube) {
  for (Manifold m : {shapes::cube(), shapes::cube_triangles()}) {
    EXPECT_TRUE(closed(m));
    EXPECT_NEAR(area(m), 6.0, 1e-12);
    EXPECT_NEAR(volume(m), 1.0, 1e-12);
    const auto [lo, hi] = bbox(m);
    EXPECT_EQ(lo, Vec3(0, 0, 0));
    EXPECT_EQ(hi, Vec3(1, 1, 1));
    const auto [c, r] = bsphere(m);
    EXPECT_NEAR(r, std::sqrt(3.0) / 2, 1e-9);
    EXPECT_NEAR((c - Vec3(0.5, 0.5, 0.5)).norm(), 0, 1e-9);
  }
}

TEST(Measures, CubeEdgeLengths) {
  Manifold m = shapes::cube();
  EXPECT_DOUBLE_EQ(average_edge_length(m), 1.0);
  EXPECT_DOUBLE_EQ(median_edge_length(m), 1.0);
  Manifold t = shapes::cube_triangles();  // 12 unit edges, 6 diagonals
  EXPECT_NEAR(average_edge_length(t), (12 + 6 * std::sqrt(2.0)) / 18, 1e-12);
  EXPECT_DOUBLE_EQ(median_edge_length(t), 1.0);
}

TEST(Measures, IcosphereApproachesSphere) {
  Manifold m = shapes::icosphere(5);
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(area(m), 4 * pi, 4 * pi * 2e-3);
  EXPECT_NEAR(volume(m), 4 * pi / 3, 4 * pi / 3 * 3e-3);
  const auto [c, r] = bsphere(m);
  EXPECT_LE(r, 1.0 * 1.05);  // close to the minimal sphere, not the box's
  for (VertexID v : m.vertices()) EXPECT_LE((m.pos(v) - c).norm(), r * (1 + 1e-12));
}

TEST(Measures, BsphereContainsEveryVertexOfSkewedMesh) {
  Manifold m = shapes::torus(30, 10, 3.0, 0.5);
  for (VertexID v : m.vertices()) m.pos(v).x() *= 3;
  const auto [c, r] = bsphere(m);
  for (VertexID v : m.vertices()) EXPECT_LE((m.pos(v) - c).norm(), r * (1 + 1e-12));
  const auto [lo, hi] = bbox(m);
  EXPECT_LT(r, 0.5 * (hi - lo).norm());  // tighter than the box's sphere
}

TEST(Measures, TorusGenusOne) {
  Manifold m = shapes::torus(64, 32);
  const long chi = long(m.no_vertices()) - long(m.no_edges()) + long(m.no_faces());
  EXPECT_EQ(chi, 0);
  EXPECT_EQ(connected_components(m), 1u);
  EXPECT_EQ(count_boundary_curves(m), 0u);
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(volume(m), 2 * pi * pi * 1.0 * 0.09, 2 * pi * pi * 0.09 * 0.015);
}

TEST(Measures, ComponentsAndBoundaries) {
  Manifold m = shapes::grid(3, 2);
  m.merge_with(shapes::tetrahedron());
  m.merge_with(shapes::fan(5));
  std::vector<std::uint32_t> labels;
  EXPECT_EQ(connected_components(m, &labels), 3u);
  EXPECT_EQ(labels[0], 0u);
  EXPECT_EQ(labels[6], 1u);
  EXPECT_EQ(labels[10], 2u);
  EXPECT_EQ(count_boundary_curves(m), 2u);
  EXPECT_FALSE(closed(m));
  EXPECT_TRUE(valid(m));
}

TEST(Measures, EmptyMesh) {
  Manifold m;
  EXPECT_TRUE(valid(m));
  EXPECT_TRUE(closed(m));
  EXPECT_EQ(area(m), 0.0);
  EXPECT_EQ(volume(m), 0.0);
  EXPECT_EQ(average_edge_length(m), 0.0);
  EXPECT_EQ(median_edge_length(m), 0.0);
  EXPECT_EQ(connected_components(m), 0u);
  EXPECT_EQ(bsphere(m).second, 0.0);
}

TEST(Measures, SameForAnyThreadCount) {
  Manifold m = shapes::icosphere(6);
  double a1 = 0, a2 = 0, v1 = 0, v2 = 0, e1 = 0, e2 = 0;
  with_threads(1, [&] { a1 = area(m); v1 = volume(m); e1 = average_edge_length(m); });
  with_threads(2, [&] { a2 = area(m); v2 = volume(m); e2 = average_edge_length(m); });
  EXPECT_EQ(std::memcmp(&a1, &a2, sizeof a1), 0);
  EXPECT_EQ(std::memcmp(&v1, &v2, sizeof v1), 0);
  EXPECT_EQ(std::memcmp(&e1, &e2, sizeof e1), 0);
}

TEST(Valid, DetectsCorruption) {
  const Manifold good = shapes::cube();
  ASSERT_TRUE(valid(good));
  {
    Manifold m = good;  // next/prev no longer inverse
    m.link(HalfEdgeID{0}, HalfEdgeID{4});
    EXPECT_FALSE(valid(m));
  }
  {
    Manifold m = good;  // vertex pointing at a halfedge that does not leave it
    m.set_out(VertexID{0}, HalfEdgeID{m.out(VertexID{1})});
    EXPECT_FALSE(valid(m));
  }
  {
    Manifold m = good;  // face of a halfedge changed
    m.set_face(HalfEdgeID{0}, FaceID{3});
    EXPECT_FALSE(valid(m));
  }
  {
    Manifold m = good;  // killed face still referenced
    m.kill_face(FaceID{2});
    EXPECT_FALSE(valid(m));
  }
  {
    Manifold m = shapes::grid(2, 2);  // out() of a boundary vertex not on the boundary
    for (VertexID v : m.vertices()) {
      if (m.valency(v) != 3) continue;
      HalfEdgeID h = m.out(v);
      m.set_out(v, Manifold::opp(m.prev(h)));
      break;
    }
    EXPECT_FALSE(valid(m));
  }
}
