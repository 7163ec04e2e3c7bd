// cleanup(): compaction keeps order, returns maps, remaps attributes.
#include <gtest/gtest.h>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

TEST(Cleanup, NoOpOnFreshMesh) {
  Manifold m = shapes::icosphere(2), c = m;
  const CleanupMaps maps = c.cleanup();
  EXPECT_TRUE(test::same_arrays(m, c));
  for (std::size_t i = 0; i < maps.vertex.size(); ++i) EXPECT_EQ(maps.vertex[i], i);
}

TEST(Cleanup, AfterRemovingFacesKeepsOrderAndAttributes) {
  Manifold m = shapes::icosphere(3);
  auto vid = m.add_vertex_attribute<std::uint32_t>("orig_v");
  auto fid = m.add_face_attribute<std::uint32_t>("orig_f");
  auto hid = m.add_halfedge_attribute<std::uint32_t>("orig_h");
  auto eid = m.add_edge_attribute<std::uint32_t>("orig_e");
  for (VertexID v : m.vertices()) vid[v] = v.index();
  for (FaceID f : m.faces()) fid[f] = f.index();
  for (HalfEdgeID h : m.halfedges()) hid[h] = h.index();
  for (EdgeID e : m.edges()) eid[e] = e.index();
  std::vector<Vec3> old_pos = m.position_array();
  // Remove a cap (one hole, so no vertex ends up between two holes).
  for (FaceID f : m.faces().to_vector())
    if (m.centre(f).z() > 0.3) m.remove_face(f);
  ASSERT_TRUE(valid(m));
  ASSERT_EQ(m.no_allocated_vertices(), old_pos.size());
  const std::size_t nv = m.no_vertices(), nf = m.no_faces(), nh = m.no_halfedges();
  const double a = area(m);
  const CleanupMaps maps = m.cleanup();
  EXPECT_EQ(m.no_allocated_vertices(), nv);
  EXPECT_EQ(m.no_allocated_faces(), nf);
  EXPECT_EQ(m.no_allocated_halfedges(), nh);
  EXPECT_TRUE(valid(m));
  EXPECT_DOUBLE_EQ(area(m), a);
  // Survivors keep their relative order, attributes follow them.
  std::uint32_t last = 0;
  bool first = true;
  for (std::size_t o = 0; o < maps.vertex.size(); ++o) {
    const std::uint32_t n = maps.vertex[o];
    if (n == Manifold::kNone) continue;
    if (!first) {
      EXPECT_GT(n, last);
    }
    first = false;
    last = n;
    EXPECT_EQ(vid[VertexID{n}], o);
    EXPECT_EQ(m.pos(VertexID{n}), old_pos[o]);
  }
  for (FaceID f : m.faces()) EXPECT_EQ(maps.face[fid[f]], f.index());
  for (HalfEdgeID h : m.halfedges()) EXPECT_EQ(maps.halfedge[hid[h]], h.index());
  for (EdgeID e : m.edges()) EXPECT_EQ(maps.halfedge[2 * eid[e]], 2 * e.index());
}

TEST(Cleanup, SameForAnyThreadCount) {
  Manifold a = shapes::icosphere(5);
  for (FaceID f : a.faces().to_vector())
    if (f.index() % 2 == 0) a.remove_face(f);
  Manifold b = a;
  with_threads(1, [&] { a.cleanup(); });
  with_threads(2, [&] { b.cleanup(); });
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_TRUE(valid(a));
}
