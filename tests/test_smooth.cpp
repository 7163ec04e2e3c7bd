// laplacian_smooth and taubin_smooth: argument checks, odd inputs, volume
// behaviour on the armadillo, determinism across thread counts, GEL parity.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/smooth.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
using test::all_finite;
using test::rel_err;
namespace fs = std::filesystem;

namespace {
}  // namespace

TEST(Smooth, RejectsBadArguments) {
  Manifold m = shapes::icosphere(1);
  const Manifold ref = m;
  EXPECT_THROW(laplacian_smooth(m, std::numeric_limits<double>::quiet_NaN()), InvalidArgument);
  EXPECT_THROW(laplacian_smooth(m, std::numeric_limits<double>::infinity()), InvalidArgument);
  EXPECT_THROW(laplacian_smooth(m, 0.5, -1), InvalidArgument);
  EXPECT_THROW(taubin_smooth(m, -1), InvalidArgument);
  EXPECT_TRUE(test::same_arrays(m, ref));
}

TEST(Smooth, ZeroIterationsAndEmptyMeshAreNoOps) {
  Manifold m = shapes::icosphere(1);
  const Manifold ref = m;
  laplacian_smooth(m, 0.5, 0);
  taubin_smooth(m, 0);
  EXPECT_TRUE(test::same_arrays(m, ref));
  Manifold e = shapes::empty();
  laplacian_smooth(e);
  taubin_smooth(e, 3);
  EXPECT_EQ(e.no_vertices(), 0u);
}

TEST(Smooth, TinyMeshesAndIsolatedVerticesStayFinite) {
  for (auto make : {shapes::tetrahedron, shapes::single_triangle, shapes::with_isolated_vertex,
                    shapes::bowtie, shapes::single_quad}) {
    Manifold m = make();
    laplacian_smooth(m, 0.5, 3);
    EXPECT_TRUE(all_finite(m));
    taubin_smooth(m, 3);
    EXPECT_TRUE(all_finite(m));
    EXPECT_TRUE(valid(m));
  }
  Manifold f = shapes::fan(3);
  laplacian_smooth(f, 0.5, 5);
  taubin_smooth(f, 5);
  EXPECT_TRUE(all_finite(f));
  // The isolated vertex keeps its position exactly.
  Manifold iso = shapes::with_isolated_vertex();
  std::vector<Vec3> before = iso.position_array();
  laplacian_smooth(iso, 0.5, 2);
  for (VertexID v : iso.vertices())
    if (!iso.out(v).valid()) {
      EXPECT_EQ(iso.pos(v), before[v.index()]);
    }
}

TEST(Smooth, LaplacianMovesToTheUmbrellaCentre) {
  Manifold m = shapes::fan(6);
  VertexID centre;
  for (VertexID v : m.vertices())
    if (!m.is_vertex_at_boundary(v)) centre = v;
  ASSERT_TRUE(centre.valid());
  Vec3 mean = Vec3::Zero();
  int n = 0;
  m.for_each_outgoing(centre, [&](HalfEdgeID h) { mean += m.pos(m.vert(h)); ++n; });
  mean /= n;
  const Vec3 expect = m.pos(centre) + 1.0 * (mean - m.pos(centre));
  laplacian_smooth(m, 1.0, 1);
  EXPECT_LT((m.pos(centre) - expect).norm(), 1e-12);
}

TEST(Smooth, SphereShrinksUnderLaplacianNotMuchUnderTaubin) {
  Manifold a = shapes::icosphere(3), b = a;
  const double v0 = volume(a);
  laplacian_smooth(a, 0.5, 10);
  taubin_smooth(b, 10);
  EXPECT_LT(volume(a), 0.99 * v0);
  EXPECT_LT(rel_err(volume(b), v0), 0.01);
}

TEST(Smooth, ArmadilloVolume) {
  HMESH_REQUIRE_DATA();
  const std::string path = test::data_path("meshes/closed/gel-armadillo.obj");
  if (!fs::exists(path)) GTEST_SKIP() << path << " not found";
  const Manifold ref = load(path);
  const double v0 = volume(ref);
  Manifold t = ref, l = ref;
  taubin_smooth(t, 10);
  laplacian_smooth(l, 0.5, 10);
  EXPECT_LT(rel_err(volume(t), v0), 0.01);
  EXPECT_LT(volume(l), 0.99 * v0);
  EXPECT_TRUE(valid(t));
  EXPECT_TRUE(closed(t));
}

TEST(Determinism, SmoothingIsIdenticalForOneAndTwoThreads) {
  // Level 6 (40 962 vertices) is above the size below which the loops run
  // on the calling thread (kernel/src/loops.h), so two threads really split
  // the work; level 4 stays below it.
  for (const int level : {4, 6}) {
    const Manifold ref = shapes::icosphere(level);
    Manifold a = ref, b = ref, c = ref, d = ref;
    with_threads(1, [&] { laplacian_smooth(a, 0.3, 4); taubin_smooth(c, 5); });
    with_threads(2, [&] { laplacian_smooth(b, 0.3, 4); taubin_smooth(d, 5); });
    EXPECT_TRUE(test::same_arrays(a, b)) << "level " << level;
    EXPECT_TRUE(test::same_arrays(c, d)) << "level " << level;
  }
}

TEST(GelParity, TaubinSmooth10) {
  HMESH_REQUIRE_DATA();
  const fs::path ref = fs::path(test::data_dir()).parent_path() / "reference" / "gel" / "closed";
  if (!fs::is_directory(ref)) GTEST_SKIP() << "no shared/reference/gel/closed";
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(ref)) {
    if (entry.path().extension() != ".json") continue;
    std::ifstream in(entry.path());
    const nlohmann::json j = nlohmann::json::parse(in);
    const nlohmann::json& g = j.at("taubin_smooth_10");
    if (!g.contains("area") || g.at("max_face_degree").get<int>() != 3) continue;
    const std::string rel = j.at("mesh");
    SCOPED_TRACE(rel);
    Manifold m = load(test::data_path("meshes/" + rel));
    taubin_smooth(m, 10);
    EXPECT_EQ(m.no_faces(), g.at("faces").get<std::size_t>());
    EXPECT_LT(rel_err(area(m), g.at("area").get<double>()), 1e-6);
    EXPECT_LT(rel_err(volume(m), g.at("volume").get<double>()), 1e-6);
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

// Big meshes whose neighbours lie far apart in id order (here: after Loop
// subdivision) are swept in a Morton working order; the result must be exactly
// that of the plain sweep in id order, on those and on well-ordered ones.
static void expect_plain_result(const Manifold& ref) {
  Manifold plain = ref;
  std::vector<Vec3> next(plain.no_allocated_vertices());
  for (int i = 0; i < 4; ++i) {
    const double w = (i % 2 == 0) ? 0.5 : -0.52;
    for (VertexID v : plain.vertices()) {
      Vec3 sum = Vec3::Zero();
      int k = 0;
      plain.for_each_outgoing(v, [&](HalfEdgeID h) { sum += plain.pos(plain.vert(h)); ++k; });
      Vec3 q = plain.pos(v);
      if (k > 0) q += w * (sum / static_cast<double>(k) - q);
      next[v.index()] = q;
    }
    plain.swap_positions(next);
  }
  Manifold a = ref, b = ref;
  with_threads(1, [&] { taubin_smooth(a, 2); });
  with_threads(2, [&] { taubin_smooth(b, 2); });
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_TRUE(test::same_bytes(a.position_array(), plain.position_array()));
}

TEST(Smooth, BigMeshesMatchPlainSweepsExactly) {
  Manifold scattered = shapes::icosphere(6);  // 40 962 vertices
  loop_subdivide(scattered);
  loop_subdivide(scattered);  // 655 362 vertices, Loop's id order
  ASSERT_GE(scattered.no_vertices(), 1u << 18);
  expect_plain_result(scattered);
  const Manifold ordered = shapes::torus(640, 420);  // 268 800 vertices
  ASSERT_GE(ordered.no_vertices(), 1u << 18);
  expect_plain_result(ordered);
}
