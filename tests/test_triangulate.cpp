// triangulate: only triangles, areas of planar polygons kept, validity on every
// shape and data mesh, GEL parity on counts and areas, forbidden diagonals,
// attributes, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "hmesh/triangulate.h"
#include "support/ear_clip_rule.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
using shapes::ShapeCase;
namespace fs = std::filesystem;

namespace {

bool all_triangles(const Manifold& m) {
  for (FaceID f : m.faces())
    if (m.no_edges(f) != 3) return false;
  return true;
}
std::size_t expected_triangles(const Manifold& m) {
  std::size_t n = 0;
  for (FaceID f : m.faces()) n += static_cast<std::size_t>(m.no_edges(f) - 2);
  return n;
}
// Sum of the (signed, along n) areas of the faces of a planar mesh with normal n.
double signed_area(const Manifold& m, const Vec3& n) {
  double a = 0;
  for (FaceID f : m.faces()) {
    Vec3 s = Vec3::Zero();
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) { s += m.pos(m.source(h)).cross(m.pos(m.vert(h))); });
    a += 0.5 * s.dot(n);
  }
  return a;
}
Manifold polygon(const std::vector<Vec3>& pts) {
  Manifold m;
  m.add_face(pts);
  return m;
}

// Planar test polygons in the xy plane, counter-clockwise.
std::vector<std::vector<Vec3>> planar_polygons() {
  std::vector<std::vector<Vec3>> r;
  r.push_back({{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}});  // L
  {  // star with 7 points
    std::vector<Vec3> s;
    for (int i = 0; i < 14; ++i) {
      const double a = 2 * M_PI * i / 14, rad = i % 2 ? 0.4 : 1.0;
      s.emplace_back(rad * std::cos(a), rad * std::sin(a), 0);
    }
    r.push_back(s);
  }
  // square with collinear midpoints (an 8-gon with four flat corners)
  r.push_back({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {2, 2, 0}, {1, 2, 0}, {0, 2, 0}, {0, 1, 0}});
  {  // comb: teeth pointing up
    std::vector<Vec3> c = {{0, 0, 0}, {9, 0, 0}};
    for (int t = 4; t >= 0; --t) {
      c.emplace_back(2 * t + 1, 3, 0);
      c.emplace_back(2 * t + 0.5, 1, 0);
      c.emplace_back(2 * t, 3, 0);
    }
    r.push_back(c);
  }
  r.push_back({{0, 0, 0}, {1, 0, 0}, {0.2, 0.2, 0}, {0, 1, 0}});  // dart (one reflex corner)
  {  // convex 40-gon
    std::vector<Vec3> s;
    for (int i = 0; i < 40; ++i) s.emplace_back(std::cos(2 * M_PI * i / 40), 0.5 * std::sin(2 * M_PI * i / 40), 0);
    r.push_back(s);
  }
  return r;
}

}  // namespace

class TriangulateShapes : public ::testing::TestWithParam<ShapeCase> {};
TEST_P(TriangulateShapes, OnlyTrianglesValidAreaKept) {
  for (bool clip_ear : {true, false}) {
    Manifold m = GetParam().make();
    const std::size_t want = expected_triangles(m);
    const double a0 = area(m);
    const bool was_closed = closed(m);
    const std::size_t nv = m.no_vertices();
    triangulate(m, clip_ear);
    ASSERT_TRUE(valid(m)) << GetParam().name;
    EXPECT_TRUE(all_triangles(m)) << GetParam().name;
    EXPECT_EQ(m.no_faces(), want) << GetParam().name;
    EXPECT_EQ(m.no_vertices(), nv);
    EXPECT_EQ(closed(m), was_closed);
    // Every shape here has planar faces.
    EXPECT_NEAR(area(m), a0, 1e-12 * std::max(1.0, a0)) << GetParam().name;
  }
}
INSTANTIATE_TEST_SUITE_P(Shapes, TriangulateShapes, ::testing::ValuesIn(shapes::all_shapes()),
                         [](const auto& i) { return i.param.name; });

TEST(Triangulate, PlanarPolygonsKeepTheirAreaAndOrientation) {
  const Vec3 z(0, 0, 1);
  for (const auto& pts : planar_polygons()) {
    Manifold m = polygon(pts);
    const double a0 = signed_area(m, z);
    ASSERT_GT(a0, 0);
    triangulate(m, true);
    ASSERT_TRUE(valid(m));
    EXPECT_TRUE(all_triangles(m));
    EXPECT_EQ(m.no_faces(), pts.size() - 2);
    // Same signed area and no triangle turned over: the triangles tile the polygon.
    EXPECT_NEAR(signed_area(m, z), a0, 1e-12 * a0);
    for (FaceID f : m.faces()) {
      Vec3 s = Vec3::Zero();
      m.for_each_face_halfedge(f, [&](HalfEdgeID h) { s += m.pos(m.source(h)).cross(m.pos(m.vert(h))); });
      EXPECT_GE(s.dot(z), 0) << "a triangle is turned over (" << pts.size() << "-gon)";
    }
    EXPECT_NEAR(area(m), a0, 1e-12 * a0) << pts.size() << "-gon";
  }
}

TEST(Triangulate, PlanarPolygonInAnyPlane) {
  // The L-shape rotated out of the xy plane.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Vec3> pts = planar_polygons()[0];
  for (Vec3& p : pts) p = R * p + Vec3(5, -2, 1);
  Manifold m = polygon(pts);
  const double a0 = area(m);
  triangulate(m);
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(all_triangles(m));
  EXPECT_NEAR(area(m), a0, 1e-12 * a0);
}

TEST(Triangulate, ShortestEdgeTakesTheShortDiagonal) {
  // A kite: diagonal 1-3 (length 1) is shorter than 0-2 (length 3).
  Manifold m = polygon({{0, 0, 0}, {1.5, -0.5, 0}, {3, 0, 0}, {1.5, 0.5, 0}});
  triangulate(m, false);
  ASSERT_TRUE(valid(m));
  ASSERT_EQ(m.no_faces(), 2u);
  EXPECT_TRUE(m.connected(VertexID{1}, VertexID{3}));
  EXPECT_FALSE(m.connected(VertexID{0}, VertexID{2}));
}

TEST(Triangulate, EarClipPrefersWellShapedTriangles) {
  // Same kite: cutting at 1-3 gives two fat triangles, 0-2 two slivers.
  Manifold m = polygon({{0, 0, 0}, {1.5, -0.5, 0}, {3, 0, 0}, {1.5, 0.5, 0}});
  triangulate(m, true);
  EXPECT_TRUE(m.connected(VertexID{1}, VertexID{3}));
}

TEST(Triangulate, QuadsFollowTheEarClippingRule) {
  // Separate quads (every diagonal may be inserted): hashed corners in a cube
  // (non-planar, often not convex), nearly planar ones, darts, repeated and
  // collinear corners, rectangles (equal scores), and coordinates so large
  // that the shape scores are NaN or so small that they are all 0. Each must get the rule's diagonal.
  Manifold m;
  std::uint64_t k = 0;
  auto u = [&] { return test::hash01(k++); };
  for (int q = 0; q < 4000; ++q) {
    std::array<Vec3, 4> p;
    for (Vec3& x : p) x = Vec3(u(), u(), u());
    switch (q % 8) {
      case 1:  // nearly planar square
        p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
        for (Vec3& x : p) x += 0.05 * Vec3(u(), u(), 0.1 * u());
        break;
      case 2:  // dart: one corner pulled inside
        p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.2 + 0.3 * u(), 0.2 + 0.3 * u(), 0), Vec3(0, 1, 0)};
        break;
      case 3: p[2] = p[1]; break;                          // repeated corner
      case 4: for (int i = 0; i < 4; ++i) p[i] = p[0] + (u() + i) * (p[1] - p[0]); break;  // collinear
      case 5: for (Vec3& x : p) x *= 1e160; break;         // squared lengths overflow
      case 6: for (Vec3& x : p) x *= 1e-170; break;        // squared lengths underflow
      case 7: {  // rectangle with integer corners: four equal scores (ties by order)
        const Vec3 o(std::floor(10 * u()), std::floor(10 * u()), std::floor(10 * u()));
        const double w = 1 + std::floor(5 * u()), h = 1 + std::floor(5 * u());
        p = {o, o + Vec3(w, 0, 0), o + Vec3(w, h, 0), o + Vec3(0, h, 0)};
        break;
      }
      default: break;
    }
    m.add_face(p);
  }
  std::vector<std::array<VertexID, 4>> corners;
  std::vector<int> want;
  for (FaceID f : m.faces()) {
    std::array<VertexID, 4> c;
    std::array<Vec3, 4> p;
    int i = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      c[i] = m.source(h);
      p[i] = m.pos(c[i]);
      ++i;
    });
    ASSERT_EQ(i, 4);
    corners.push_back(c);
    want.push_back(test::ear_clip_quad_rule(p));
  }
  triangulate(m, true);
  ASSERT_TRUE(valid(m));
  EXPECT_EQ(m.no_faces(), 2 * corners.size());
  int first_diagonal = 0;
  for (std::size_t q = 0; q < corners.size(); ++q) {
    const auto& c = corners[q];
    ASSERT_GE(want[q], 0);
    EXPECT_EQ(m.connected(c[0], c[2]), want[q] == 0) << "quad " << q;
    EXPECT_EQ(m.connected(c[1], c[3]), want[q] == 1) << "quad " << q;
    first_diagonal += want[q] == 0;
  }
  EXPECT_GT(first_diagonal, 100);  // both diagonals occur
  EXPECT_LT(first_diagonal, 3900);
}

TEST(Triangulate, NeverDoublesAnExistingEdge) {
  // A closed "pillow": quad 0123 on top, triangles 021 and 032 below, so the
  // quad's diagonal 0-2 exists already; only 1-3 may be inserted.
  for (bool clip_ear : {true, false}) {
    Manifold m = Manifold::from_polygons(
        std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, std::vector<int>{4, 3, 3},
        std::vector<int>{0, 1, 2, 3, 0, 2, 1, 0, 3, 2});
    ASSERT_TRUE(valid(m));
    triangulate(m, clip_ear);
    ASSERT_TRUE(valid(m));
    EXPECT_TRUE(all_triangles(m));
    EXPECT_EQ(m.no_faces(), 4u);
    EXPECT_TRUE(m.connected(VertexID{1}, VertexID{3}));
    EXPECT_TRUE(closed(m));
  }
}

TEST(Triangulate, DegeneratePolygonsStillBecomeTriangles) {
  // All corners on one line, and a polygon with repeated positions.
  for (const auto& pts : std::vector<std::vector<Vec3>>{
           {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {1.5, 0, 0}},
           {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 1, 0}}}) {
    Manifold m = polygon(pts);
    triangulate(m);
    ASSERT_TRUE(valid(m));
    EXPECT_TRUE(all_triangles(m));
    EXPECT_EQ(m.no_faces(), pts.size() - 2);
    EXPECT_TRUE(test::all_finite(m));
  }
}

TEST(Triangulate, DeadElementsAndEmptyMesh) {
  Manifold e;
  triangulate(e);
  EXPECT_EQ(e.no_faces(), 0u);
  Manifold m = shapes::grid(4, 3);
  m.remove_face(FaceID{5});
  triangulate(m);
  ASSERT_TRUE(valid(m));
  EXPECT_EQ(m.no_faces(), 2u * 11);
  EXPECT_TRUE(all_triangles(m));
}

TEST(Triangulate, KeepsAttributes) {
  Manifold m = shapes::cube();
  auto vw = m.add_vertex_attribute<double>("w", -1.0);
  auto fl = m.add_face_attribute<int>("label", -1);
  auto hl = m.add_halfedge_attribute<std::uint32_t>("h", 7u);
  for (VertexID v : m.vertices()) vw[v] = v.index() * 0.5;
  for (FaceID f : m.faces()) fl[f] = static_cast<int>(f.index()) * 10;
  for (HalfEdgeID h : m.halfedges()) hl[h] = h.index();
  const std::size_t nh = m.no_halfedges();
  std::vector<Vec3> normal(6);
  for (FaceID f : m.faces()) normal[f.index()] = m.face_normal(f);
  triangulate(m);
  ASSERT_TRUE(valid(m));
  auto vw2 = m.vertex_attribute<double>("w");
  auto fl2 = m.face_attribute<int>("label");
  auto hl2 = m.halfedge_attribute<std::uint32_t>("h");
  ASSERT_TRUE(vw2 && fl2 && hl2);
  for (VertexID v : m.vertices()) EXPECT_EQ(vw2[v], v.index() * 0.5);
  // Each triangle carries its quad's label: its normal is that quad's normal.
  for (FaceID f : m.faces()) {
    const int parent = fl2[f] / 10;
    ASSERT_GE(parent, 0);
    EXPECT_NEAR((m.face_normal(f) - normal[parent]).norm(), 0, 1e-12);
  }
  for (HalfEdgeID h : m.halfedges()) EXPECT_EQ(hl2[h], h.index() < nh ? h.index() : 7u);
}

TEST(Triangulate, SameBytesWithOneAndTwoThreads) {
  Manifold base = shapes::torus(60, 40);
  cc_subdivide(base);
  // Make some faces pentagons and hexagons too by merging.
  for (std::uint32_t h = 0; h < base.no_allocated_halfedges(); h += 97)
    if (base.halfedge_in_use(HalfEdgeID{h})) base.merge_faces(HalfEdgeID{h});
  for (bool clip_ear : {true, false}) {
    Manifold a = base, b = base;
    with_threads(1, [&] { triangulate(a, clip_ear); });
    with_threads(2, [&] { triangulate(b, clip_ear); });
    ASSERT_TRUE(valid(a));
    EXPECT_TRUE(all_triangles(a));
    EXPECT_TRUE(test::same_arrays(a, b));
  }
}

TEST(Triangulate, EveryDataMeshAndGelParity) {
  HMESH_REQUIRE_DATA();
  const auto files = test::data_files();
  ASSERT_FALSE(files.empty());
  int compared = 0;
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    Manifold m = load(file.string());
    const std::size_t want = expected_triangles(m);
    const bool was_closed = closed(m);
    const double a0 = area(m);
    triangulate(m);
    ASSERT_TRUE(valid(m));
    EXPECT_TRUE(all_triangles(m));
    EXPECT_EQ(m.no_faces(), want);
    EXPECT_EQ(closed(m), was_closed);
    // A polygon's Newell area is the length of its vector area, which the sum of
    // the triangles' areas can only exceed (equal for planar polygons).
    EXPECT_GE(area(m), a0 * (1 - 1e-12));
    const fs::path ref = fs::path(test::data_dir()).parent_path() / "reference" / "gel" /
                         file.parent_path().filename() / (file.filename().string() + ".json");
    if (!fs::exists(ref)) continue;
    nlohmann::json j = nlohmann::json::parse(std::ifstream(ref));
    if (!j.contains("triangulate") || !j["triangulate"].contains("faces")) continue;
    const auto& g = j["triangulate"];
    EXPECT_EQ(m.no_vertices(), g["vertices"].get<std::size_t>());
    EXPECT_EQ(m.no_faces(), g["faces"].get<std::size_t>());
    EXPECT_EQ(m.no_edges(), g["edges"].get<std::size_t>());
    EXPECT_EQ(count_boundary_curves(m), g["boundary_curves"].get<std::size_t>());
    EXPECT_LE(test::rel_err(area(m), g["area"].get<double>()), 1e-3);
    ++compared;
  }
  EXPECT_GT(compared, 10);
  std::printf("triangulate: compared with GEL on %d meshes\n", compared);
}

TEST(Triangulate, FaceAttributesOverManyBlocks) {
  // Quads, merged pentagons / hexagons and triangles over many of the 4096-face
  // blocks the passes work in: every triangle must take the label of the face
  // it came from, i.e. all its corners are corners of that face, and every old
  // face must give exactly d - 2 triangles.
  Manifold m = shapes::torus(160, 120);
  for (std::uint32_t h = 0; h < m.no_allocated_halfedges(); h += 61)
    if (m.halfedge_in_use(HalfEdgeID{h})) m.merge_faces(HalfEdgeID{h});
  // Triangles too: split some quads into two triangles by hand.
  int split = 0;
  for (std::uint32_t f = 0; f < m.no_allocated_faces() && split < 500; f += 29)
    if (m.face_in_use(FaceID{f}) && m.no_edges(FaceID{f}) == 4) {
      const HalfEdgeID h = m.last(FaceID{f});
      if (m.split_face_by_edge(FaceID{f}, m.source(h), m.vert(m.next(h))).valid()) ++split;
    }
  ASSERT_GT(split, 100);
  m.cleanup();
  ASSERT_GT(m.no_faces(), 4u * 4096);
  auto label = m.add_face_attribute<int>("label", -1);
  std::vector<std::vector<std::uint32_t>> corners(m.no_allocated_faces());
  std::vector<std::size_t> want(m.no_allocated_faces());
  for (FaceID f : m.faces()) {
    label[f] = static_cast<int>(f.index());
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) { corners[f.index()].push_back(m.vert(h).index()); });
    std::sort(corners[f.index()].begin(), corners[f.index()].end());
    want[f.index()] = corners[f.index()].size() - 2;
  }
  Manifold two = m;
  triangulate(m);
  with_threads(2, [&] { triangulate(two); });
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(all_triangles(m));
  EXPECT_TRUE(test::same_arrays(m, two));
  auto l1 = m.face_attribute<int>("label");
  auto l2 = two.face_attribute<int>("label");
  ASSERT_TRUE(l1 && l2);
  std::vector<std::size_t> got(want.size(), 0);
  for (FaceID f : m.faces()) {
    const int p = l1[f];
    ASSERT_GE(p, 0);
    ASSERT_LT(static_cast<std::size_t>(p), corners.size());
    EXPECT_EQ(l2[f], p);
    ++got[static_cast<std::size_t>(p)];
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      EXPECT_TRUE(std::binary_search(corners[p].begin(), corners[p].end(), m.vert(h).index()))
          << "triangle " << f.index() << " is not inside face " << p;
    });
  }
  EXPECT_EQ(got, want);
}
