// Face loops: extrude_faces + kill_face_loop round trip, degenerate loops,
// attributes, argument checks, validity on every data mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "hmesh/face_loops.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
namespace fs = std::filesystem;

namespace {

// A closed quad cube with 4 x 4 quads per side.
Manifold cube4() {
  Manifold m = shapes::cube();
  cc_subdivide(m);
  cc_subdivide(m);
  return m;
}

std::vector<Vec3> sorted_positions(const Manifold& m) {
  std::vector<Vec3> p;
  for (VertexID v : m.vertices()) p.push_back(m.pos(v));
  std::sort(p.begin(), p.end(), [](const Vec3& a, const Vec3& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  return p;
}

bool same_positions(const Manifold& a, const Manifold& b) {
  const auto pa = sorted_positions(a), pb = sorted_positions(b);
  if (pa.size() != pb.size()) return false;
  for (std::size_t i = 0; i < pa.size(); ++i)
    if ((pa[i] - pb[i]).norm() > 1e-12) return false;
  return true;
}

bool all_quads(const Manifold& m) {
  for (FaceID f : m.faces())
    if (m.no_edges(f) != 4) return false;
  return true;
}

}  // namespace

TEST(ExtrudeFaces, OneFaceGetsARingOfFourQuads) {
  Manifold m = cube4();
  const std::size_t nv = m.no_vertices(), nf = m.no_faces(), ne = m.no_edges();
  const FaceID f{5};
  const std::vector<FaceID> ring = extrude_faces(m, std::vector<FaceID>{f});
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(all_quads(m));
  ASSERT_EQ(ring.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(ring[i], FaceID{static_cast<std::uint32_t>(nf + i)});
  EXPECT_EQ(m.no_vertices(), nv + 4);
  EXPECT_EQ(m.no_faces(), nf + 4);
  EXPECT_EQ(m.no_edges(), ne + 8);
  for (FaceID g : ring) EXPECT_NEAR(m.area(g), 0, 1e-15);  // zero width until moved
  // The extruded face is now surrounded by the new quads only.
  for (std::uint32_t g : m.circulate_face(f, 'f'))
    EXPECT_TRUE(std::find(ring.begin(), ring.end(), FaceID{g}) != ring.end());
}

TEST(FaceLoops, ExtrudeThenKillRoundTrips) {
  for (int which = 0; which < 2; ++which) {
    Manifold m = which == 0 ? cube4() : shapes::torus(12, 8);
    const Manifold before = m;
    // A region without inner vertices: two adjacent faces.
    std::vector<FaceID> set = {FaceID{0}};
    for (std::uint32_t g : m.circulate_face(FaceID{0}, 'f')) {
      set.push_back(FaceID{g});
      break;
    }
    const auto ring = extrude_faces(m, set);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(ring.size(), 6u);
    EXPECT_EQ(m.no_faces(), before.no_faces() + 6);
    ASSERT_TRUE(kill_face_loop(m));
    ASSERT_TRUE(valid(m));
    EXPECT_TRUE(closed(m));
    EXPECT_TRUE(all_quads(m));
    EXPECT_EQ(m.no_vertices(), before.no_vertices());
    EXPECT_EQ(m.no_faces(), before.no_faces());
    EXPECT_EQ(m.no_edges(), before.no_edges());
    EXPECT_TRUE(same_positions(m, before));
    EXPECT_NEAR(area(m), area(before), 1e-12);
  }
}

TEST(FaceLoops, KillFaceLoopShrinksAQuadMesh) {
  Manifold m = cube4();
  ASSERT_TRUE(kill_face_loop(m));
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(closed(m));
  EXPECT_TRUE(all_quads(m));
  EXPECT_EQ(m.no_faces(), 96u - 16u);  // one belt of 16 quads around the cube
  // No usable loop: a triangle mesh, a grid (every strip reaches the boundary).
  Manifold t = shapes::icosphere(1), g = shapes::grid(3, 3);
  const Manifold t0 = t, g0 = g;
  EXPECT_FALSE(kill_face_loop(t));
  EXPECT_FALSE(kill_face_loop(g));
  EXPECT_TRUE(test::same_arrays(t, t0));
  EXPECT_TRUE(test::same_arrays(g, g0));
}

TEST(FaceLoops, KillDegenerateRemovesZeroWidthLoops) {
  Manifold m = shapes::torus(16, 10);
  const Manifold before = m;
  EXPECT_EQ(kill_degenerate_face_loops(m), 0u);  // nothing degenerate
  EXPECT_EQ(m.no_faces(), before.no_faces());
  extrude_faces(m, std::vector<FaceID>{FaceID{3}, FaceID{4}});
  extrude_faces(m, std::vector<FaceID>{FaceID{70}});
  ASSERT_EQ(m.no_faces(), before.no_faces() + 6 + 4);
  EXPECT_EQ(kill_degenerate_face_loops(m), 2u);
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(closed(m));
  EXPECT_EQ(m.no_faces(), before.no_faces());
  EXPECT_EQ(m.no_vertices(), before.no_vertices());
  EXPECT_TRUE(same_positions(m, before));
  EXPECT_THROW(kill_degenerate_face_loops(m, -1), InvalidArgument);
}

TEST(FaceLoops, ExtrudeKeepsAttributesAndChecksIds) {
  Manifold m = shapes::torus(8, 6);
  auto w = m.add_vertex_attribute<double>("w", -1);
  auto lab = m.add_face_attribute<int>("label", -1);
  for (VertexID v : m.vertices()) w[v] = v.index();
  for (FaceID f : m.faces()) lab[f] = static_cast<int>(f.index());
  const std::size_t nv = m.no_vertices(), nf = m.no_faces();
  const auto ring = extrude_faces(m, std::vector<FaceID>{FaceID{2}});
  auto w2 = m.vertex_attribute<double>("w");
  auto l2 = m.face_attribute<int>("label");
  ASSERT_TRUE(w2 && l2);
  for (std::uint32_t v = 0; v < nv; ++v) EXPECT_EQ(w2[VertexID{v}], v);
  // A duplicated vertex carries its original's value (and sits at its place).
  for (std::uint32_t v = static_cast<std::uint32_t>(nv); v < m.no_allocated_vertices(); ++v) {
    const auto orig = static_cast<std::uint32_t>(w2[VertexID{v}]);
    EXPECT_EQ(m.pos(VertexID{v}), m.pos(VertexID{orig}));
  }
  for (std::uint32_t f = 0; f < nf; ++f) EXPECT_EQ(l2[FaceID{f}], static_cast<int>(f));
  for (FaceID f : ring) EXPECT_EQ(l2[f], -1);
  EXPECT_THROW(extrude_faces(m, std::vector<FaceID>{FaceID{100000}}), InvalidArgument);
  EXPECT_TRUE(extrude_faces(m, std::vector<FaceID>{}).empty());
}

TEST(FaceLoops, EveryDataMeshStaysValid) {
  HMESH_REQUIRE_DATA();
  const std::vector<fs::path> files = test::data_files();
  ASSERT_FALSE(files.empty());
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    Manifold m = load(file.string());
    const bool was_closed = closed(m);
    const std::size_t nf = m.no_faces();
    const auto ring = extrude_faces(m, std::vector<FaceID>{FaceID{0}});
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(m.no_faces(), nf + ring.size());
    EXPECT_EQ(closed(m), was_closed);
    kill_degenerate_face_loops(m);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(closed(m), was_closed);
    kill_face_loop(m);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(closed(m), was_closed);
  }
}

TEST(FaceLoops, SameResultWithOneAndTwoThreads) {
  Manifold base = shapes::torus(20, 12);
  Manifold a = base, b = base;
  with_threads(1, [&] {
    extrude_faces(a, std::vector<FaceID>{FaceID{7}, FaceID{8}});
    kill_face_loop(a);
  });
  with_threads(2, [&] {
    extrude_faces(b, std::vector<FaceID>{FaceID{7}, FaceID{8}});
    kill_face_loop(b);
  });
  EXPECT_TRUE(test::same_arrays(a, b));
}
