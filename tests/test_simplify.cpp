// quadric_simplify and refine_edges: validity on every shape and shared mesh,
// refine_edges against split_edge() one by one,
// counts at keep_fraction, boundaries kept, no turned faces, a sampled
// symmetric Hausdorff distance on the armadillo, GEL parity at 50%,
// determinism for 1 and 2 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../kernel/src/loops.h"
#include "../parallel/src/simplify_internal.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/parallel_operations.h"
#include "hmesh/simplify.h"
#include "hmesh/threads.h"
#include "support/hausdorff.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
using test::one_sided;
using test::TriangleGrid;
namespace fs = std::filesystem;

namespace {

double diagonal(const Manifold& m) {
  const auto [lo, hi] = bbox(m);
  return (hi - lo).norm();
}

std::size_t expected_vertices(std::size_t n, double keep) {
  const double dn = static_cast<double>(n);
  return n - static_cast<std::size_t>(dn - keep * dn);
}

}  // namespace

TEST(Simplify, RejectsBadArguments) {
  Manifold m = shapes::icosphere(2);
  const Manifold ref = m;
  EXPECT_THROW(quadric_simplify(m, -0.1), InvalidArgument);
  EXPECT_THROW(quadric_simplify(m, 1.5), InvalidArgument);
  EXPECT_THROW(quadric_simplify(m, std::nan("")), InvalidArgument);
  EXPECT_THROW(quadric_simplify(m, 0.5, -1), InvalidArgument);
  EXPECT_THROW(quadric_simplify(m, 0.5, std::numeric_limits<double>::infinity()), InvalidArgument);
  EXPECT_THROW(quadric_simplify(m, 0.5, 1e-4, std::nan("")), InvalidArgument);
  EXPECT_THROW(refine_edges(m, std::nan("")), InvalidArgument);
  EXPECT_TRUE(test::same_arrays(m, ref));
  quadric_simplify(m, 1.0);
  EXPECT_TRUE(test::same_arrays(m, ref));
  Manifold e = shapes::empty();
  quadric_simplify(e, 0.1);
  EXPECT_EQ(refine_edges(e, 0.1), 0);
}

class SimplifyEveryShape : public ::testing::TestWithParam<shapes::ShapeCase> {};
TEST_P(SimplifyEveryShape, StaysValidAndClosedAndKeepsBoundaries) {
  for (double keep : {0.5, 0.0}) {
    Manifold m = GetParam().make();
    const bool was_closed = closed(m);
    const auto curves = count_boundary_curves(m);
    const auto nv = m.no_vertices();
    quadric_simplify(m, keep);
    ASSERT_TRUE(valid(m)) << GetParam().name << " keep " << keep;
    EXPECT_EQ(closed(m), was_closed) << GetParam().name;
    EXPECT_EQ(count_boundary_curves(m), curves) << GetParam().name;
    EXPECT_GE(m.no_vertices(), expected_vertices(nv, keep)) << GetParam().name;
    EXPECT_TRUE(test::all_finite(m));
  }
}
INSTANTIATE_TEST_SUITE_P(Shapes, SimplifyEveryShape, ::testing::ValuesIn(shapes::all_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Simplify, SphereReachesTheTargetCountAndStaysRound) {
  Manifold m = shapes::icosphere(4);  // 2562 vertices
  const auto nv = m.no_vertices();
  quadric_simplify(m, 0.1);
  ASSERT_TRUE(valid(m));
  EXPECT_EQ(m.no_vertices(), expected_vertices(nv, 0.1));
  EXPECT_EQ(m.no_faces(), 2 * m.no_vertices() - 4);  // closed genus 0
  for (VertexID v : m.vertices()) EXPECT_NEAR(m.pos(v).norm(), 1.0, 0.02);
  EXPECT_TRUE(closed(m));
}

TEST(Simplify, ZeroErrorThresholdKeepsCurvedSurfacesAndFlattensPlanes) {
  Manifold s = shapes::icosphere(3);
  const auto nv = s.no_vertices();
  quadric_simplify(s, 0.1, 1e-4, 0.0);
  EXPECT_EQ(s.no_vertices(), nv);  // every collapse has some error on a sphere
  // A flat grid: interior collapses cost nothing, so they happen; the outline
  // (held by the boundary planes) keeps its corners and straight sides.
  Manifold g = shapes::triangle_grid(10, 10);
  const double a0 = area(g);
  quadric_simplify(g, 0.1, 1e-4, 0.0);
  ASSERT_TRUE(valid(g));
  EXPECT_LT(g.no_vertices(), 121u / 2);
  EXPECT_NEAR(area(g), a0, 1e-9);
  const auto [lo, hi] = bbox(g);
  EXPECT_NEAR(lo[0], 0, 1e-12);
  EXPECT_NEAR(hi[0], 10, 1e-12);
  for (VertexID v : g.vertices()) EXPECT_NEAR(g.pos(v)[2], 0, 1e-12);
}

TEST(Simplify, OpenMeshKeepsItsBoundary) {
  Manifold g = shapes::triangle_grid(12, 8);
  quadric_simplify(g, 0.2);
  ASSERT_TRUE(valid(g));
  EXPECT_EQ(count_boundary_curves(g), 1u);
  // Every boundary vertex stays on the rectangle's outline.
  for (VertexID v : g.vertices()) {
    if (!g.is_vertex_at_boundary(v)) continue;
    const Vec3 p = g.pos(v);
    const double d = std::min({std::abs(p[0]), std::abs(p[0] - 12), std::abs(p[1]), std::abs(p[1] - 8)});
    EXPECT_LT(d, 1e-9) << p.transpose();
  }
}

TEST(Simplify, DeadElementsAreLeftForCleanup) {
  Manifold m = shapes::icosphere(3);
  quadric_simplify(m, 0.5);
  EXPECT_LT(m.no_vertices(), m.no_allocated_vertices());
  m.cleanup();
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(m.no_vertices(), m.no_allocated_vertices());
}

// quadric_simplify works on a renumbered copy of the mesh and writes it back:
// dead elements already present, attributes and the ids of survivors must
// come through unchanged.
TEST(Simplify, MeshWithDeadElementsKeepsIdsAndAttributes) {
  // KeepParallel: the parallel passes on this small mesh too (the public
  // function would run it on one thread, comparing one thread with itself).
  const detail::KeepParallel keep;
  Manifold base = shapes::icosphere(4);
  for (FaceID f : base.faces().to_vector())
    if (base.centre(f).z() > 0.5) base.remove_face(f);
  ASSERT_TRUE(valid(base));
  ASSERT_LT(base.no_vertices(), base.no_allocated_vertices());
  auto tag = base.add_vertex_attribute<std::uint32_t>("tag");
  auto ftag = base.add_face_attribute<std::uint32_t>("ftag");
  for (VertexID v : base.vertices()) tag[v] = 3 * v.index() + 1;
  for (FaceID f : base.faces()) ftag[f] = 5 * f.index() + 2;
  Manifold a = base, b = base;
  with_threads(1, [&] { quadric_simplify(a, 0.5); });
  with_threads(2, [&] { quadric_simplify(b, 0.5); });
  ASSERT_TRUE(valid(a));
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_EQ(a.no_vertices(), expected_vertices(base.no_vertices(), 0.5));
  EXPECT_EQ(count_boundary_curves(a), 1u);
  const auto at = a.vertex_attribute<std::uint32_t>("tag");
  const auto aft = a.face_attribute<std::uint32_t>("ftag");
  for (VertexID v : a.vertices()) {
    EXPECT_TRUE(base.vertex_in_use(v)) << v.index();
    EXPECT_EQ(at[v], 3 * v.index() + 1);
  }
  for (FaceID f : a.faces()) {
    EXPECT_TRUE(base.face_in_use(f)) << f.index();
    EXPECT_EQ(aft[f], 5 * f.index() + 2);
  }
  // Survivors that did not move keep their positions exactly.
  std::size_t same = 0;
  for (VertexID v : a.vertices()) same += a.pos(v) == base.pos(v);
  EXPECT_GT(same, 0u);
  // Again, on the result with its dead elements.
  const std::size_t n1 = a.no_vertices();
  quadric_simplify(a, 0.5);
  ASSERT_TRUE(valid(a));
  EXPECT_EQ(a.no_vertices(), expected_vertices(n1, 0.5));
  a.cleanup();
  EXPECT_TRUE(valid(a));
}

TEST(Determinism, SimplifyIsIdenticalForOneAndTwoThreads) {
  const detail::KeepParallel keep;  // icosphere(5) is below kSimplifyOneThreadBelow
  Manifold base = shapes::icosphere(5);
  Manifold a = base, b = base;
  with_threads(1, [&] { quadric_simplify(a, 0.1); });
  with_threads(2, [&] { quadric_simplify(b, 0.1); });
  EXPECT_TRUE(test::same_arrays(a, b));
  if (!test::data_dir().empty()) {
    Manifold arma = load(test::data_path("meshes/closed/gel-armadillo.obj"));
    Manifold c = arma, d = arma;
    with_threads(1, [&] { quadric_simplify(c, 0.2); });
    with_threads(2, [&] { quadric_simplify(d, 0.2); });
    EXPECT_TRUE(test::same_arrays(c, d));
  }
}

TEST(Determinism, SmallMeshesRunOnOneThreadWithTheSameResult) {
  // Below kSimplifyOneThreadBelow the public function runs on one thread;
  // its result is the parallel passes' at any thread count.
  Manifold base = shapes::icosphere(4);
  ASSERT_LT(base.no_allocated_halfedges(), detail::kSimplifyOneThreadBelow);
  Manifold a = base, b = base, c = base;
  with_threads(2, [&] { quadric_simplify(a, 0.2); });
  with_threads(2, [&] {
    const detail::KeepParallel keep;
    quadric_simplify(b, 0.2);
  });
  with_threads(1, [&] { quadric_simplify(c, 0.2); });
  ASSERT_TRUE(valid(a));
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_TRUE(test::same_arrays(a, c));
  // The argument checks come first, whatever the size.
  Manifold e = base;
  EXPECT_THROW(with_threads(2, [&] { quadric_simplify(e, 2.0); }), InvalidArgument);
}

TEST(RealMeshes, SimplifyKeepsEverySharedMeshValid) {
  HMESH_REQUIRE_DATA();
  const auto files = test::data_files();
  if (files.empty()) GTEST_SKIP() << "no shared meshes";
  for (const auto& f : files) {
    Manifold m;
    try {
      m = load(f.string());
    } catch (const std::exception& e) {
      ADD_FAILURE() << f << ": " << e.what();
      continue;
    }
    const bool was_closed = closed(m);
    const auto curves = count_boundary_curves(m);
    const auto nv = m.no_vertices();
    quadric_simplify(m, 0.3);
    EXPECT_TRUE(valid(m)) << f;
    EXPECT_EQ(closed(m), was_closed) << f;
    EXPECT_EQ(count_boundary_curves(m), curves) << f;
    EXPECT_GE(m.no_vertices(), expected_vertices(nv, 0.3)) << f;
    EXPECT_TRUE(test::all_finite(m)) << f;
  }
}

TEST(RealMeshes, ArmadilloAtTenPercent) {
  HMESH_REQUIRE_DATA();
  const Manifold ref = load(test::data_path("meshes/closed/gel-armadillo.obj"));
  Manifold m = ref;
  quadric_simplify(m, 0.1);
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(closed(m));
  EXPECT_EQ(m.no_vertices(), expected_vertices(ref.no_vertices(), 0.1));
  EXPECT_EQ(m.no_faces(), 2 * m.no_vertices() - 4);
  const TriangleGrid gr(ref), gm(m);
  const double diag = diagonal(ref);
  const double h_rm = one_sided(gr, gm), h_mr = one_sided(gm, gr);
  const double h = std::max(h_rm, h_mr);
  std::printf("[ armadillo 10%% ] %zu -> %zu vertices, %zu faces; sampled symmetric Hausdorff "
              "%.4f (%.3f%% of the bbox diagonal %.2f; original->simplified %.4f, "
              "simplified->original %.4f)\n",
              ref.no_vertices(), m.no_vertices(), m.no_faces(), h, 100 * h / diag, diag, h_rm,
              h_mr);
  RecordProperty("hausdorff", std::to_string(h));
  EXPECT_LT(h, 0.01 * diag);
  // No face turned over: each face's normal agrees with the original surface
  // nearest its centre (up to a few faces on thin parts, fingers and ears,
  // where the nearest original point can lie on the other side).
  std::size_t turned = 0;
  for (FaceID f : m.faces()) {
    FaceID g;
    gr.distance(m.centre(f), &g);
    if (m.face_normal(f).dot(ref.face_normal(g)) <= 0) ++turned;
  }
  EXPECT_LE(turned, m.no_faces() / 200) << turned << " faces turned";
  EXPECT_NEAR(volume(m), volume(ref), 0.01 * volume(ref));
}

TEST(GelParity, QuadricSimplifyAtHalf) {
  HMESH_REQUIRE_DATA();
  const fs::path ref = fs::path(test::data_dir()).parent_path() / "reference" / "gel";
  if (!fs::is_directory(ref)) GTEST_SKIP() << "no shared/reference/gel";
  int compared = 0;
  for (const char* cat : {"closed", "genus"}) {
    if (!fs::is_directory(ref / cat)) continue;
    for (const auto& entry : fs::directory_iterator(ref / cat)) {
      std::ifstream in(entry.path());
      const auto j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded() || !j.contains("quadric_simplify_0.5")) continue;
      const auto& g = j["quadric_simplify_0.5"];
      if (!g.contains("vertices") || j["load"]["max_face_degree"] != 3) continue;
      const std::string name = entry.path().stem().string();  // "<mesh file>"
      const fs::path mesh = fs::path(test::data_path("meshes")) / cat / name;
      if (!fs::is_regular_file(mesh)) continue;
      Manifold m = load(mesh.string());
      if (m.no_vertices() != j["load"]["vertices"].get<std::size_t>()) continue;
      quadric_simplify(m, 0.5);
      ASSERT_TRUE(valid(m)) << name;
      EXPECT_EQ(m.no_vertices(), g["vertices"].get<std::size_t>()) << name;
      EXPECT_EQ(m.no_faces(), g["faces"].get<std::size_t>()) << name;
      EXPECT_LT(test::rel_err(area(m), g["area"].get<double>()), 0.02) << name;
      if (g.contains("volume")) {
        EXPECT_LT(test::rel_err(volume(m), g["volume"].get<double>()), 0.02) << name;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 5);
}

namespace {

// refine_edges as a loop of split_edge() calls in edge order (GEL's rule, and
// hmesh's implementation before the splits ran in parallel).
int refine_one_by_one(Manifold& m, double threshold) {
  std::vector<HalfEdgeID> split;
  for (std::uint32_t e = 0; e < m.no_allocated_edges(); ++e) {
    if (!m.edge_in_use(EdgeID{e})) continue;
    HalfEdgeID h{2 * e};
    if (!m.face(h).valid()) h = Manifold::opp(h);
    if (!m.face(h).valid()) continue;
    if ((m.pos(m.vert(h)) - m.pos(m.source(h))).norm() >= threshold) split.push_back(h);
  }
  for (HalfEdgeID h : split) m.split_edge(h);
  return static_cast<int>(split.size());
}

// refine_edges at 1 and 2 threads against the one-by-one loop: the same
// count, arrays, counts and alive flags.
void expect_refine_matches(const Manifold& base, double threshold, const std::string& what) {
  Manifold ref = base;
  const int n = refine_one_by_one(ref, threshold);
  for (int t : {1, 2}) {
    Manifold m = base;
    int got = -1;
    with_threads(t, [&] { got = refine_edges(m, threshold); });
    EXPECT_EQ(got, n) << what << " threads " << t;
    EXPECT_TRUE(test::same_arrays(m, ref)) << what << " threads " << t;
    EXPECT_EQ(m.no_vertices(), ref.no_vertices()) << what;
    EXPECT_EQ(m.no_edges(), ref.no_edges()) << what;
    EXPECT_EQ(m.no_faces(), ref.no_faces()) << what;
    EXPECT_EQ(m.no_allocated_vertices(), ref.no_allocated_vertices()) << what;
    bool alive_same = true;
    for (std::uint32_t v = 0; v < ref.no_allocated_vertices(); ++v)
      alive_same &= m.vertex_in_use(VertexID{v}) == ref.vertex_in_use(VertexID{v});
    for (std::uint32_t e = 0; e < ref.no_allocated_edges(); ++e)
      alive_same &= m.edge_in_use(EdgeID{e}) == ref.edge_in_use(EdgeID{e});
    EXPECT_TRUE(alive_same) << what;
    if (n > 0) {
      EXPECT_TRUE(valid(m)) << what;
    }
  }
}

}  // namespace

// Above kSerialBelow edges (icosphere(6): 122,880) the splits run in
// parallel blocks; every threshold from "none" to "all" on each mesh.
TEST(RefineEdges, MatchesSplitEdgeOneByOne) {
  const Manifold sphere = shapes::icosphere(6);
  const double med = median_edge_length(sphere);
  for (double t : {-1.0, 0.0, 0.9 * med, med, 1.1 * med, 1e9})
    expect_refine_matches(sphere, t, "icosphere(6) at " + std::to_string(t));
  // Dead elements and boundaries: a cap removed.
  Manifold open = sphere;
  for (FaceID f : open.faces().to_vector())
    if (open.centre(f).z() > 0.6) open.remove_face(f);
  ASSERT_LT(open.no_edges(), open.no_allocated_edges());
  expect_refine_matches(open, med, "open icosphere(6)");
  // Polygons: a quad grid, and a mesh refined twice.
  expect_refine_matches(shapes::grid(200, 200), 0.0, "quad grid");
  for (const auto& c : shapes::all_shapes()) {
    const Manifold small = c.make();
    expect_refine_matches(small, 0.0, c.name);
    if (small.no_edges() > 0) expect_refine_matches(small, median_edge_length(small), c.name);
  }
  Manifold twice = sphere;
  refine_edges(twice, med);
  expect_refine_matches(twice, 0.5 * med, "refined icosphere(6)");
}

TEST(RefineEdges, SharedMeshesMatchSplitEdgeOneByOne) {
  HMESH_REQUIRE_DATA();
  std::size_t compared = 0;
  for (const auto& f : test::data_files()) {
    Manifold m;
    try {
      m = load(f.string());
    } catch (const std::exception&) {
      continue;  // the loaders' tests cover the files that do not load
    }
    if (m.no_edges() == 0) continue;
    expect_refine_matches(m, median_edge_length(m), f.filename().string());
    ++compared;
  }
  EXPECT_GT(compared, 5u);
}

// New halfedges and edges copy the split ones' attributes, new vertices take
// the default, faces keep theirs; as split_edge() does.
TEST(RefineEdges, CarriesAttributesAsSplitEdgeDoes) {
  Manifold base = shapes::icosphere(6);
  auto vt = base.add_vertex_attribute<double>("vt", -1.0);
  auto ht = base.add_halfedge_attribute<std::uint32_t>("ht", 7u);
  auto et = base.add_edge_attribute<Vec3>("et", Vec3(1, 2, 3));
  auto ft = base.add_face_attribute<int>("ft", 4);
  for (VertexID v : base.vertices()) vt[v] = 0.5 * v.index();
  for (HalfEdgeID h : base.halfedges()) ht[h] = 3 * h.index() + 1;
  for (EdgeID e : base.edges()) et[e] = Vec3(e.index(), 0, 1);
  for (FaceID f : base.faces()) ft[f] = static_cast<int>(f.index()) - 5;
  const double med = median_edge_length(base);
  Manifold ref = base, m = base;
  refine_one_by_one(ref, med);
  with_threads(2, [&] { refine_edges(m, med); });
  ASSERT_TRUE(test::same_arrays(m, ref));
  auto same = [](const auto& x, const auto& y) {
    if (x.size() != y.size()) return false;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (!(x.data()[i] == y.data()[i])) return false;
    return true;
  };
  EXPECT_TRUE(same(m.vertex_attribute<double>("vt"), ref.vertex_attribute<double>("vt")));
  EXPECT_TRUE(same(m.halfedge_attribute<std::uint32_t>("ht"), ref.halfedge_attribute<std::uint32_t>("ht")));
  EXPECT_TRUE(same(m.edge_attribute<Vec3>("et"), ref.edge_attribute<Vec3>("et")));
  EXPECT_TRUE(same(m.face_attribute<int>("ft"), ref.face_attribute<int>("ft")));
  EXPECT_EQ(m.vertex_attribute<double>("vt").size(), m.no_allocated_vertices());
  EXPECT_EQ(m.halfedge_attribute<std::uint32_t>("ht").size(), m.no_allocated_halfedges());
}

TEST(RefineEdges, SplitsLongEdgesOnce) {
  Manifold m = shapes::cube_triangles();  // edges 1 (12) and sqrt 2 (6)
  const auto nv = m.no_vertices();
  EXPECT_EQ(refine_edges(m, 1.2), 6);
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(m.no_vertices(), nv + 6);
  int two = 0;
  for (VertexID v : m.vertices()) two += m.valency(v) == 2;
  EXPECT_EQ(two, 6);
  for (FaceID f : m.faces()) EXPECT_EQ(m.no_edges(f), 4);  // each triangle had one diagonal
  EXPECT_EQ(refine_edges(m, 10.0), 0);
  Manifold all = shapes::cube_triangles();
  EXPECT_EQ(refine_edges(all, 0.0), 18);
  EXPECT_TRUE(valid(all));
  // Open mesh: boundary edges split too (they have a face on one side).
  Manifold g = shapes::triangle_grid(2, 2);
  const auto ne = g.no_edges();
  EXPECT_EQ(refine_edges(g, 0.5), static_cast<int>(ne));
  EXPECT_TRUE(valid(g));
  EXPECT_NEAR(area(g), 4.0, 1e-12);
}

TEST(Operations, FlipAndSimplifyOperationsAreRegistered) {
  OperationRegistry reg;
  register_parallel_operations(reg);
  for (const char* name : {"minimize_curvature", "minimize_dihedral_angle", "maximize_min_angle",
                           "optimize_valency", "randomize_mesh", "quadric_simplify",
                           "refine_edges"})
    EXPECT_NE(reg.find(name), nullptr) << name;
  Manifold m = shapes::icosphere(3);
  const auto nv = m.no_vertices();
  reg.run(m, "randomize_mesh:max_iter=2");
  reg.run(m, "maximize_min_angle:dihedral_thresh=0.9");
  reg.run(m, "minimize_dihedral_angle:gamma=2.0,alpha=true");
  reg.run(m, "optimize_valency");
  reg.run(m, "minimize_curvature");
  reg.run(m, "quadric_simplify:keep_fraction=0.5");
  EXPECT_EQ(m.no_vertices(), expected_vertices(nv, 0.5));
  reg.run(m, "refine_edges:threshold=10");
  EXPECT_TRUE(valid(m));
  EXPECT_THROW(reg.run(m, "quadric_simplify"), InvalidArgument);  // keep_fraction required
  EXPECT_THROW(reg.run(m, "quadric_simplify:keep_fraction=2"), InvalidArgument);
}
