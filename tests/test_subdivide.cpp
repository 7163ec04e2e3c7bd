// Loop and Catmull-Clark subdivision: counts, validity, closedness, limit
// shapes, boundary rules, attributes, determinism and GEL parity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include <nlohmann/json.hpp>

#include "../kernel/src/loops.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
using test::all_degree;
using test::all_finite;
using test::corners;
using test::rel_err;
using shapes::ShapeCase;
namespace fs = std::filesystem;

namespace {
// (max - min) / mean distance of the vertices from their centroid.
double radius_spread(const Manifold& m) {
  Vec3 c = Vec3::Zero();
  for (VertexID v : m.vertices()) c += m.pos(v);
  c /= static_cast<double>(m.no_vertices());
  double lo = 1e300, hi = 0, sum = 0;
  for (VertexID v : m.vertices()) {
    const double r = (m.pos(v) - c).norm();
    lo = std::min(lo, r);
    hi = std::max(hi, r);
    sum += r;
  }
  return (hi - lo) / (sum / static_cast<double>(m.no_vertices()));
}
std::vector<fs::path> closed_meshes() {
  std::vector<fs::path> r;
  if (test::data_dir().empty()) return r;
  const fs::path d = test::data_path("meshes/closed");
  if (!fs::is_directory(d)) return r;
  for (const auto& e : fs::directory_iterator(d)) r.push_back(e.path());
  std::sort(r.begin(), r.end());
  return r;
}
}  // namespace

class OnEveryTriangleMesh : public ::testing::TestWithParam<ShapeCase> {};
TEST_P(OnEveryTriangleMesh, LoopSubdivideCountsAndValidity) {
  Manifold m = GetParam().make();
  m.cleanup();
  const std::size_t v = m.no_vertices(), e = m.no_edges(), f = m.no_faces();
  const bool was_closed = closed(m);
  Manifold s = m;
  loop_subdivide(m);
  EXPECT_EQ(m.no_vertices(), v + e);
  EXPECT_EQ(m.no_faces(), 4 * f);
  EXPECT_EQ(m.no_edges(), 2 * e + 3 * f);
  ASSERT_TRUE(valid(m)) << GetParam().name;
  EXPECT_EQ(closed(m), was_closed);
  EXPECT_TRUE(all_finite(m));
  // loop_split + loop_smooth is the same step.
  loop_split(s);
  ASSERT_TRUE(valid(s));
  loop_smooth(s);
  EXPECT_TRUE(test::same_bytes(s.next_array(), m.next_array()));
  ASSERT_EQ(s.no_allocated_vertices(), m.no_allocated_vertices());
  for (VertexID x : m.vertices()) EXPECT_LT((s.pos(x) - m.pos(x)).norm(), 1e-12);
}
INSTANTIATE_TEST_SUITE_P(Shapes, OnEveryTriangleMesh, ::testing::ValuesIn(shapes::triangle_shapes()),
                         [](const auto& i) { return i.param.name; });

class OnEveryMesh : public ::testing::TestWithParam<ShapeCase> {};
TEST_P(OnEveryMesh, CatmullClarkCountsAndValidity) {
  Manifold m = GetParam().make();
  m.cleanup();
  const std::size_t v = m.no_vertices(), e = m.no_edges(), f = m.no_faces(), c = corners(m);
  const bool was_closed = closed(m);
  Manifold s = m;
  cc_subdivide(m);
  EXPECT_EQ(m.no_vertices(), v + e + f);
  EXPECT_EQ(m.no_faces(), c);
  EXPECT_EQ(m.no_edges(), 2 * e + c);
  ASSERT_TRUE(valid(m)) << GetParam().name;
  EXPECT_EQ(closed(m), was_closed);
  EXPECT_TRUE(all_finite(m));
  for (FaceID x : m.faces()) EXPECT_EQ(m.no_edges(x), 4);
  cc_split(s);
  ASSERT_TRUE(valid(s));
  EXPECT_TRUE(test::same_bytes(s.next_array(), m.next_array()));
  cc_smooth(s);  // cc_subdivide computes the same step in one pass
  ASSERT_EQ(s.no_allocated_vertices(), m.no_allocated_vertices());
  for (VertexID x : m.vertices()) EXPECT_LT((s.pos(x) - m.pos(x)).norm(), 1e-12);
  cc_smooth(s, 2);
  EXPECT_TRUE(all_finite(s));
  EXPECT_TRUE(valid(s));
}
INSTANTIATE_TEST_SUITE_P(Shapes, OnEveryMesh, ::testing::ValuesIn(shapes::nonempty_shapes()),
                         [](const auto& i) { return i.param.name; });

TEST(Subdivide, EmptyMesh) {
  Manifold m = shapes::empty();
  loop_subdivide(m);
  cc_subdivide(m);
  cc_smooth(m);
  loop_smooth(m);
  EXPECT_EQ(m.no_vertices(), 0u);
}

TEST(Subdivide, PolygonMeshToLoopThrowsAndLeavesTheMesh) {
  Manifold m = shapes::cube();
  const Manifold ref = m;
  EXPECT_THROW(loop_split(m), InvalidArgument);
  EXPECT_THROW(loop_subdivide(m), InvalidArgument);
  EXPECT_TRUE(test::same_arrays(m, ref));
  EXPECT_THROW(cc_smooth(m, -1), InvalidArgument);
}

TEST(Subdivide, DeadElementsAreCompactedFirst) {
  Manifold m = shapes::icosphere(2);
  ASSERT_TRUE(m.remove_face(FaceID{3}));
  Manifold c = m;
  c.cleanup();
  loop_subdivide(m);
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(m.no_faces(), 4 * c.no_faces());
  Manifold q = shapes::torus(6, 5);
  ASSERT_TRUE(q.remove_face(FaceID{0}));
  cc_subdivide(q);
  EXPECT_TRUE(valid(q));
  EXPECT_FALSE(closed(q));
}

TEST(Subdivide, LimitsApproachASphere) {
  Manifold l = shapes::icosahedron(), c = shapes::cube();
  for (int i = 0; i < 4; ++i) {
    loop_subdivide(l);
    cc_subdivide(c);
    ASSERT_TRUE(valid(l));
    ASSERT_TRUE(valid(c));
  }
  EXPECT_EQ(l.no_faces(), 20u * 256u);
  EXPECT_EQ(c.no_faces(), 6u * 256u);
  const double sl4 = radius_spread(l), sc4 = radius_spread(c);
  // Loop's limit of the icosahedron is within ~1% of a sphere; CC's of the cube ~ 6%.
  EXPECT_LT(sl4, 0.02);
  EXPECT_LT(sc4, 0.1);
  // One more level barely moves the limit.
  Manifold l5 = l;
  loop_subdivide(l5);
  EXPECT_LT(std::abs(radius_spread(l5) - sl4), 0.2 * sl4 + 1e-3);
}

TEST(Subdivide, OpenMeshesKeepTheirBoundary) {
  // A grid far from the origin: GEL's rules would pull the rim towards (0,0,0).
  for (int scheme = 0; scheme < 4; ++scheme) {
    Manifold m = scheme < 2 ? shapes::triangle_grid(4, 3) : shapes::grid(4, 3);
    for (VertexID v : m.vertices()) m.pos(v) += Vec3(10, 20, 0);
    for (int i = 0; i < 2; ++i) {
      switch (scheme) {
        case 0: loop_subdivide(m); break;
        case 1: loop_split(m); loop_smooth(m); break;
        case 2: cc_subdivide(m); break;
        case 3: cc_split(m); cc_smooth(m); break;
      }
    }
    ASSERT_TRUE(valid(m));
    for (VertexID v : m.vertices()) {
      const Vec3& p = m.pos(v);
      EXPECT_GE(p.x(), 10 - 1e-12);
      EXPECT_LE(p.x(), 14 + 1e-12);
      EXPECT_GE(p.y(), 20 - 1e-12);
      EXPECT_LE(p.y(), 23 + 1e-12);
      EXPECT_NEAR(p.z(), 0.0, 1e-12);
      if (m.is_vertex_at_boundary(v)) {
        const double d = std::min({p.x() - 10, 14 - p.x(), p.y() - 20, 23 - p.y()});
        EXPECT_LT(d, 0.2) << "scheme " << scheme;
      }
    }
  }
}

TEST(Subdivide, StraightBoundaryStaysStraight) {
  Manifold m = shapes::grid(3, 3);
  cc_subdivide(m);
  // Boundary vertices that are not near a corner stay exactly on their line.
  for (VertexID v : m.vertices()) {
    if (!m.is_vertex_at_boundary(v)) continue;
    const Vec3& p = m.pos(v);
    const double d = std::min({std::abs(p.x()), std::abs(3 - p.x()), std::abs(p.y()), std::abs(3 - p.y())});
    const bool near_corner = (std::min(p.x(), 3 - p.x()) < 0.6) && (std::min(p.y(), 3 - p.y()) < 0.6);
    if (!near_corner) {
      EXPECT_LT(d, 1e-12);
    }
  }
}

TEST(Subdivide, TinyMeshesGiveFiniteResults) {
  const std::vector<std::function<Manifold()>> makers = {shapes::tetrahedron, [] { return shapes::fan(3); },
                                                         shapes::single_triangle};
  for (const auto& make : makers) {
    Manifold a = make(), b = make();
    loop_subdivide(a);
    cc_subdivide(b);
    EXPECT_TRUE(all_finite(a));
    EXPECT_TRUE(all_finite(b));
    EXPECT_TRUE(valid(a));
    EXPECT_TRUE(valid(b));
  }
}

TEST(Subdivide, VertexAttributesAreCarried) {
  Manifold m = shapes::grid(3, 2);
  auto x = m.add_vertex_attribute<double>("x");
  auto p = m.add_vertex_attribute<Vec3>("p", Vec3::Zero());
  auto id = m.add_vertex_attribute<int>("id", -1);
  for (VertexID v : m.vertices()) {
    x[v] = m.pos(v).x();
    p[v] = m.pos(v);
    id[v] = static_cast<int>(v.index());
  }
  const std::size_t nv = m.no_vertices();
  cc_split(m);  // positions are linear interpolation too: attributes must agree
  auto x2 = m.vertex_attribute<double>("x");
  auto p2 = m.vertex_attribute<Vec3>("p");
  auto id2 = m.vertex_attribute<int>("id");
  ASSERT_TRUE(x2 && p2 && id2);
  for (VertexID v : m.vertices()) {
    EXPECT_NEAR(x2[v], m.pos(v).x(), 1e-12);
    EXPECT_LT((p2[v] - m.pos(v)).norm(), 1e-12);
    EXPECT_EQ(id2[v], v.index() < nv ? static_cast<int>(v.index()) : -1);
  }
  Manifold t = shapes::icosphere(1);
  t.add_vertex_attribute<float>("u", 1.0f);
  loop_subdivide(t);
  auto u2 = t.vertex_attribute<float>("u");
  ASSERT_TRUE(u2);
  for (VertexID v : t.vertices()) EXPECT_FLOAT_EQ(u2[v], 1.0f);
}

TEST(Determinism, SmallMeshesSubdivideOnOneThreadWithTheSameResult) {
  // Below kSubdivideOneThreadBelow the public subdivisions narrow oneTBB to
  // the calling thread; the same bits as their parallel loops.
  const Manifold tri = shapes::icosphere(4), quad = shapes::torus(60, 40);
  Manifold a = tri, b = tri, c = quad, d = quad;
  with_threads(2, [&] { loop_subdivide(a); cc_subdivide(c); });
  with_threads(2, [&] {
    const detail::KeepParallel keep;
    loop_subdivide(b);
    cc_subdivide(d);
  });
  ASSERT_TRUE(valid(a));
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_TRUE(test::same_arrays(c, d));
}

TEST(Determinism, SubdivisionIsIdenticalForOneAndTwoThreads) {
  // Both sizes: below the size where the loops run on the calling thread
  // (kernel/src/loops.h) and above it (40 962 and 38 400 vertices), where two
  // threads really split the work.
  // KeepParallel: the small meshes too, which the public subdivisions would
  // otherwise run on one thread (kSubdivideOneThreadBelow).
  const detail::KeepParallel keep;
  for (const bool big : {false, true}) {
    const Manifold tri = shapes::icosphere(big ? 6 : 4), quad = big ? shapes::torus(240, 160) : shapes::torus(60, 40);
    Manifold a[2] = {tri, tri}, b[2] = {quad, quad}, c[2] = {tri, tri}, d[2] = {tri, tri};
    for (int k = 0; k < 2; ++k)
      with_threads(k + 1, [&] {
        loop_subdivide(a[k]);
        cc_subdivide(b[k]);
        cc_split(c[k]);
        cc_smooth(c[k], 2);
        loop_split(d[k]);
        loop_smooth(d[k]);
      });
    EXPECT_TRUE(test::same_arrays(a[0], a[1])) << "big " << big;
    EXPECT_TRUE(test::same_arrays(b[0], b[1])) << "big " << big;
    EXPECT_TRUE(test::same_arrays(c[0], c[1])) << "big " << big;
    EXPECT_TRUE(test::same_arrays(d[0], d[1])) << "big " << big;
  }
}

TEST(RealMeshes, EveryClosedMeshStaysValidAndClosed) {
  const auto files = closed_meshes();
  if (files.empty()) GTEST_SKIP() << "no shared closed meshes";
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const Manifold ref = load(f.string());
    const std::size_t v = ref.no_vertices(), e = ref.no_edges(), nf = ref.no_faces();
    if (all_degree(ref, 3)) {
      Manifold l = ref;
      loop_subdivide(l);
      EXPECT_EQ(l.no_vertices(), v + e);
      EXPECT_EQ(l.no_faces(), 4 * nf);
      EXPECT_TRUE(valid(l));
      EXPECT_TRUE(closed(l) || !closed(ref));
    }
    Manifold c = ref;
    cc_subdivide(c);
    EXPECT_EQ(c.no_vertices(), v + e + nf);
    EXPECT_TRUE(valid(c));
    EXPECT_TRUE(closed(c) || !closed(ref));
  }
}

// GEL's loop_subdivide is standard Loop with Loop's beta and its cc_subdivide is
// cc_split + GEL's cc_smooth mask; ours compute the same on closed meshes.
TEST(GelParity, LoopAndCatmullClarkOnClosedTriangleMeshes) {
  HMESH_REQUIRE_DATA();
  const fs::path ref = fs::path(test::data_dir()).parent_path() / "reference" / "gel" / "closed";
  if (!fs::is_directory(ref)) GTEST_SKIP() << "no shared/reference/gel/closed";
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(ref)) {
    if (entry.path().extension() != ".json") continue;
    std::ifstream in(entry.path());
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("load").at("max_face_degree").get<int>() != 3) continue;
    const std::string rel = j.at("mesh");
    SCOPED_TRACE(rel);
    const Manifold m0 = load(test::data_path("meshes/" + rel));
    const nlohmann::json& gl = j.at("loop_subdivide");
    if (gl.contains("area")) {
      Manifold m = m0;
      loop_subdivide(m);
      EXPECT_EQ(m.no_vertices(), gl.at("vertices").get<std::size_t>());
      EXPECT_EQ(m.no_faces(), gl.at("faces").get<std::size_t>());
      EXPECT_EQ(m.no_edges(), gl.at("edges").get<std::size_t>());
      EXPECT_LT(rel_err(area(m), gl.at("area").get<double>()), 1e-6);
      EXPECT_LT(rel_err(volume(m), gl.at("volume").get<double>()), 1e-6);
    }
    const nlohmann::json& gc = j.at("cc_subdivide");
    if (gc.contains("area")) {
      Manifold m = m0;
      cc_subdivide(m);
      EXPECT_EQ(m.no_vertices(), gc.at("vertices").get<std::size_t>());
      EXPECT_EQ(m.no_faces(), gc.at("faces").get<std::size_t>());
      EXPECT_EQ(m.no_edges(), gc.at("edges").get<std::size_t>());
      EXPECT_LT(rel_err(area(m), gc.at("area").get<double>()), 1e-6);
      // The quads are not planar: GEL's volume ear-clips each one (one
      // diagonal), ours fans from its centroid, so volumes of the same surface
      // differ by up to ~6e-4 here (test_reference allows 5e-3 for polygons).
      EXPECT_LT(rel_err(volume(m), gc.at("volume").get<double>()), 2e-3);
    }
    ++checked;
  }
  EXPECT_GT(checked, 5);
}
