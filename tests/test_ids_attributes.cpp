// Strong ids and typed attributes: growth, lookup, copy, merge.
#include <gtest/gtest.h>

#include <type_traits>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "support/shapes.h"

using namespace hmesh;

static_assert(!std::is_convertible_v<VertexID, FaceID>, "ids must not convert");
static_assert(!std::is_convertible_v<std::uint32_t, VertexID>, "ids are explicit");
static_assert(sizeof(VertexID) == 4);

TEST(Ids, InvalidByDefault) {
  EXPECT_FALSE(VertexID{}.valid());
  EXPECT_TRUE(VertexID{0}.valid());
  EXPECT_EQ(VertexID{7}.index(), 7u);
  EXPECT_LT(FaceID{1}, FaceID{2});
  EXPECT_EQ(edge_of(HalfEdgeID{5}), EdgeID{2});
  EXPECT_EQ(halfedge_of(EdgeID{3}), HalfEdgeID{6});
  EXPECT_EQ(Manifold::opp(HalfEdgeID{6}), HalfEdgeID{7});
  EXPECT_EQ(Manifold::opp(HalfEdgeID{7}), HalfEdgeID{6});
}

TEST(Attributes, SizedToMeshAndGrow) {
  Manifold m = shapes::tetrahedron();
  auto w = m.add_vertex_attribute<double>("weight", 2.5);
  auto fl = m.add_face_attribute<int>("label", -1);
  auto hl = m.add_halfedge_attribute<float>("uv", 0.f);
  auto el = m.add_edge_attribute<std::uint8_t>("sharp", 0);
  EXPECT_EQ(w.size(), 4u);
  EXPECT_EQ(fl.size(), 4u);
  EXPECT_EQ(hl.size(), 12u);
  EXPECT_EQ(el.size(), 6u);
  EXPECT_EQ(w[VertexID{3}], 2.5);
  const std::array<Vec3, 3> tri = {Vec3(5, 0, 0), Vec3(6, 0, 0), Vec3(5, 1, 0)};
  const FaceID f = m.add_face(tri);
  EXPECT_EQ(w.size(), 7u);
  EXPECT_EQ(w[VertexID{6}], 2.5);
  EXPECT_EQ(fl.size(), 5u);
  EXPECT_EQ(fl[f], -1);
  EXPECT_EQ(hl.size(), 18u);
  EXPECT_EQ(el.size(), 9u);
  EXPECT_TRUE(valid(m));
}

TEST(Attributes, LookupByNameAndType) {
  Manifold m = shapes::cube();
  auto a = m.add_vertex_attribute<int>("id");
  for (VertexID v : m.vertices()) a[v] = int(v.index()) * 10;
  auto b = m.vertex_attribute<int>("id");
  ASSERT_TRUE(b);
  EXPECT_EQ(b[VertexID{3}], 30);
  EXPECT_FALSE(m.vertex_attribute<int>("nothing"));
  EXPECT_THROW(m.vertex_attribute<double>("id"), InvalidArgument);
  EXPECT_THROW(m.add_vertex_attribute<int>("id"), InvalidArgument);
  EXPECT_TRUE(m.remove_vertex_attribute("id"));
  EXPECT_FALSE(m.vertex_attribute<int>("id"));
}

TEST(Attributes, CopiedWithMesh) {
  Manifold m = shapes::cube();
  auto a = m.add_vertex_attribute<int>("id");
  a[VertexID{2}] = 42;
  Manifold c = m;
  a[VertexID{2}] = 7;
  EXPECT_EQ(c.vertex_attribute<int>("id")[VertexID{2}], 42);
  EXPECT_EQ(m.vertex_attribute<int>("id")[VertexID{2}], 7);
}

TEST(Attributes, MergeAppendsMatchingOnes) {
  Manifold a = shapes::tetrahedron(), b = shapes::cube();
  auto wa = a.add_vertex_attribute<int>("w", 1);
  auto wb = b.add_vertex_attribute<int>("w", 2);
  auto only_a = a.add_face_attribute<double>("q", 9.0);
  a.merge_with(b);
  EXPECT_EQ(wa.size(), 12u);
  EXPECT_EQ(wa[VertexID{0}], 1);
  EXPECT_EQ(wa[VertexID{4}], 2);
  EXPECT_EQ(only_a.size(), 10u);
  EXPECT_EQ(only_a[FaceID{9}], 9.0);
  EXPECT_TRUE(valid(a));
  (void)wb;
}
