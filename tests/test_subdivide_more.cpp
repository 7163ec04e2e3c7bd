// root3_subdivide, rootCC_subdivide, butterfly_subdivide,
// volume_preserving_cc_smooth, anisotropic_smooth and regularize_quads:
// counts, validity, the schemes' defining properties, odd inputs, determinism
// and GEL parity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "../kernel/src/loops.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/smooth.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
using shapes::ShapeCase;
using test::all_degree;
using test::all_finite;
using test::corners;
using test::rel_err;
namespace fs = std::filesystem;

namespace {

int valence(const Manifold& m, VertexID v) {
  int n = 0;
  m.for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
  return n;
}
// Edges with a face on both sides, those faces different.
std::size_t interior_edges(const Manifold& m) {
  std::size_t n = 0;
  for (HalfEdgeID h : m.halfedges())
    if ((h.index() & 1u) == 0 && m.face(h).valid() && m.face(m.opp(h)).valid() &&
        m.face(h) != m.face(m.opp(h)))
      ++n;
  return n;
}
std::vector<fs::path> meshes_in(const char* dir) {
  std::vector<fs::path> r;
  if (test::data_dir().empty()) return r;
  const fs::path d = test::data_path(dir);
  if (!fs::is_directory(d)) return r;
  for (const auto& e : fs::directory_iterator(d)) r.push_back(e.path());
  std::sort(r.begin(), r.end());
  return r;
}
// Mean and spread of the distances of the vertices from the origin.
std::pair<double, double> radius_stats(const Manifold& m) {
  double lo = 1e300, hi = 0, sum = 0;
  for (VertexID v : m.vertices()) {
    const double r = m.pos(v).norm();
    lo = std::min(lo, r);
    hi = std::max(hi, r);
    sum += r;
  }
  const double mean = sum / static_cast<double>(m.no_vertices());
  return {mean, (hi - lo) / mean};
}
double mean_abs_radius_error(const Manifold& m) {
  double s = 0;
  for (VertexID v : m.vertices()) s += std::abs(m.pos(v).norm() - 1.0);
  return s / static_cast<double>(m.no_vertices());
}
// Random offsets along the radial direction of a unit sphere mesh.
void add_radial_noise(Manifold& m, double amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amp, amp);
  for (VertexID v : m.vertices()) m.pos(v) *= 1.0 + u(rng);
}
}  // namespace

// --- root-3 -------------------------------------------------------------------

class Root3OnEveryMesh : public ::testing::TestWithParam<ShapeCase> {};
TEST_P(Root3OnEveryMesh, CountsValidityAndTriangles) {
  Manifold m = GetParam().make();
  m.cleanup();
  const std::size_t v = m.no_vertices(), e = m.no_edges(), f = m.no_faces(), c = corners(m);
  const bool was_closed = closed(m);
  root3_subdivide(m);
  EXPECT_EQ(m.no_vertices(), v + f);
  EXPECT_EQ(m.no_faces(), c);
  EXPECT_EQ(m.no_edges(), e + c);
  ASSERT_TRUE(valid(m)) << GetParam().name;
  EXPECT_EQ(closed(m), was_closed);
  EXPECT_TRUE(all_degree(m, 3));
  EXPECT_TRUE(all_finite(m));
}
INSTANTIATE_TEST_SUITE_P(Shapes, Root3OnEveryMesh, ::testing::ValuesIn(shapes::nonempty_shapes()),
                         [](const auto& i) { return i.param.name; });

TEST(Root3, OldEdgesAreFlippedOntoTheFacePoints) {
  // On a closed triangle mesh every face point ends with valence 6 (3 spokes,
  // 3 flipped edges) and every old vertex keeps its valence.
  Manifold m = shapes::icosphere(2);
  std::vector<int> before;
  for (VertexID v : m.vertices()) before.push_back(valence(m, v));
  const std::size_t nv = m.no_vertices();
  root3_subdivide(m);
  for (VertexID v : m.vertices()) {
    if (v.index() < nv)
      EXPECT_EQ(valence(m, v), before[v.index()]);
    else
      EXPECT_EQ(valence(m, v), 6);
  }
  // Two steps of root-3 trisect: 9x the faces.
  Manifold t = shapes::icosahedron();
  root3_subdivide(t);
  root3_subdivide(t);
  EXPECT_EQ(t.no_faces(), 180u);
  EXPECT_TRUE(valid(t));
}

TEST(Root3, LimitApproachesASphereAndBoundaryStays) {
  Manifold m = shapes::icosahedron();
  for (int i = 0; i < 6; ++i) root3_subdivide(m);
  ASSERT_TRUE(valid(m));
  EXPECT_EQ(m.no_faces(), 20u * 729u);
  EXPECT_LT(radius_stats(m).second, 0.03);
  // Open grid far from the origin: boundary vertices keep their place (GEL's
  // rule would drag them), interior stays in the plane and inside the square.
  Manifold g = shapes::triangle_grid(4, 4);
  for (VertexID v : g.vertices()) g.pos(v) += Vec3(10, 20, 0);
  std::vector<Vec3> rim;
  for (VertexID v : g.vertices())
    if (g.is_vertex_at_boundary(v)) rim.push_back(g.pos(v));
  root3_subdivide(g);
  ASSERT_TRUE(valid(g));
  std::size_t k = 0;
  for (VertexID v : g.vertices()) {
    const Vec3& p = g.pos(v);
    EXPECT_NEAR(p.z(), 0.0, 1e-12);
    EXPECT_GE(p.x(), 10 - 1e-12);
    EXPECT_LE(p.x(), 14 + 1e-12);
    if (v.index() < 25 && g.is_vertex_at_boundary(v)) {
      EXPECT_EQ(p, rim[k++]);
    }
  }
  EXPECT_EQ(k, rim.size());
}

TEST(Root3, VertexAttributesAreCarried) {
  Manifold m = shapes::grid(3, 2);
  auto x = m.add_vertex_attribute<double>("x");
  for (VertexID v : m.vertices()) x[v] = m.pos(v).x();
  const std::size_t nv = m.no_vertices();
  const Manifold before = m;
  root3_subdivide(m);
  auto x2 = m.vertex_attribute<double>("x");
  ASSERT_TRUE(x2);
  for (VertexID v : m.vertices()) {
    if (v.index() < nv)
      EXPECT_EQ(x2[v], before.pos(v).x());
    else
      EXPECT_NEAR(x2[v], m.pos(v).x(), 1e-12);  // face points sit at the centroids
  }
}

// --- root-CC ------------------------------------------------------------------

class RootCCOnEveryMesh : public ::testing::TestWithParam<ShapeCase> {};
TEST_P(RootCCOnEveryMesh, CountsAndValidity) {
  Manifold m = GetParam().make();
  m.cleanup();
  const std::size_t v = m.no_vertices(), e = m.no_edges(), f = m.no_faces(), c = corners(m);
  const std::size_t ie = interior_edges(m);
  const bool was_closed = closed(m);
  rootCC_subdivide(m);
  EXPECT_EQ(m.no_vertices(), v + f);
  // One quad per interior edge, one triangle per face side of the others.
  EXPECT_EQ(m.no_faces(), ie + (c - 2 * ie));
  EXPECT_EQ(m.no_edges(), (e - ie) + c);
  ASSERT_TRUE(valid(m)) << GetParam().name;
  EXPECT_EQ(closed(m), was_closed);
  if (was_closed) {
    EXPECT_TRUE(all_degree(m, 4));
  }
  EXPECT_TRUE(all_finite(m));
}
INSTANTIATE_TEST_SUITE_P(Shapes, RootCCOnEveryMesh, ::testing::ValuesIn(shapes::nonempty_shapes()),
                         [](const auto& i) { return i.param.name; });

TEST(RootCC, TwoStepsOnACubeApproachASphere) {
  Manifold m = shapes::cube();
  for (VertexID v : m.vertices()) m.pos(v) -= Vec3(0.5, 0.5, 0.5);
  for (int i = 0; i < 8; ++i) rootCC_subdivide(m);
  ASSERT_TRUE(valid(m));
  EXPECT_TRUE(all_degree(m, 4));
  EXPECT_EQ(m.no_faces(), 6u * 256u);  // 2 steps = one quad split in 4
  EXPECT_LT(radius_stats(m).second, 0.12);
}

// --- butterfly ------------------------------------------------------------------

class ButterflyOnEveryTriangleMesh : public ::testing::TestWithParam<ShapeCase> {};
TEST_P(ButterflyOnEveryTriangleMesh, LoopCountsAndInterpolation) {
  Manifold m = GetParam().make();
  m.cleanup();
  const std::size_t v = m.no_vertices(), e = m.no_edges(), f = m.no_faces();
  const bool was_closed = closed(m);
  const Manifold before = m;
  Manifold split = m;
  butterfly_subdivide(m);
  EXPECT_EQ(m.no_vertices(), v + e);
  EXPECT_EQ(m.no_faces(), 4 * f);
  ASSERT_TRUE(valid(m)) << GetParam().name;
  EXPECT_EQ(closed(m), was_closed);
  EXPECT_TRUE(all_finite(m));
  for (VertexID x : before.vertices()) EXPECT_EQ(m.pos(x), before.pos(x));  // interpolating
  loop_split(split);  // same connectivity as Loop
  EXPECT_TRUE(test::same_bytes(split.next_array(), m.next_array()));
}
INSTANTIATE_TEST_SUITE_P(Shapes, ButterflyOnEveryTriangleMesh,
                         ::testing::ValuesIn(shapes::triangle_shapes()),
                         [](const auto& i) { return i.param.name; });

TEST(Butterfly, ReproducesPlanesAndSmoothsTheIcosahedron) {
  // An affine, regular (valence 6) lattice: every interior edge point is the
  // midpoint, since the ten-point stencil is exact on linear functions; the
  // boundary four-point rule too on evenly spaced boundaries.
  Manifold g = shapes::triangle_grid(6, 6);
  const std::size_t nv = g.no_vertices();
  Manifold mid = g;
  loop_split(mid);
  butterfly_subdivide(g);
  int checked = 0;
  for (VertexID v : g.vertices()) {
    EXPECT_EQ(g.pos(v).z(), 0.0);
    if (v.index() < nv) continue;
    bool regular = true;  // both ends of the old edge interior with valence 6
    g.for_each_outgoing(v, [&](HalfEdgeID h) {
      const VertexID u = g.vert(h);
      if (u.index() < nv && (mid.is_vertex_at_boundary(u) || valence(mid, u) != 6)) regular = false;
    });
    if (g.is_vertex_at_boundary(v)) {  // next to the corners the rim is rounded a little
      EXPECT_GT(g.pos(v).minCoeff(), -0.1);
      EXPECT_LT(g.pos(v).maxCoeff(), 6.1);
      continue;
    }
    if (!regular) continue;
    EXPECT_LT((g.pos(v) - mid.pos(v)).norm(), 1e-12);
    ++checked;
  }
  EXPECT_GT(checked, 20);
  Manifold s = shapes::icosahedron();
  for (int i = 0; i < 4; ++i) butterfly_subdivide(s);
  ASSERT_TRUE(valid(s));
  // Interpolating: the mesh's vertices stay near the unit circumsphere.
  const auto [mean, spread] = radius_stats(s);
  EXPECT_GT(mean, 0.9);
  EXPECT_LT(spread, 0.2);
}

TEST(Butterfly, PolygonsAreRefused) {
  Manifold m = shapes::cube();
  const Manifold ref = m;
  EXPECT_THROW(butterfly_subdivide(m), InvalidArgument);
  EXPECT_TRUE(test::same_arrays(m, ref));
}

// --- volume-preserving CC smoothing ------------------------------------------

TEST(VolumePreservingCC, KeepsVolumeWhereCcSmoothShrinks) {
  Manifold base = shapes::torus(40, 20);
  const double v0 = volume(base);
  Manifold a = base, b = base;
  volume_preserving_cc_smooth(a, 5);
  cc_smooth(b, 10);  // the same number of sweeps
  ASSERT_TRUE(valid(a));
  const double da = std::abs(volume(a) - v0) / v0, db = std::abs(volume(b) - v0) / v0;
  EXPECT_LT(da, 0.2 * db);
  EXPECT_LT(da, 0.02);
  // Triangle meshes far from the origin do not drift towards it (GEL does).
  Manifold t = shapes::icosphere(3);
  for (VertexID v : t.vertices()) t.pos(v) += Vec3(100, 0, 0);
  volume_preserving_cc_smooth(t, 3);
  Vec3 c = Vec3::Zero();
  for (VertexID v : t.vertices()) c += t.pos(v);
  c /= static_cast<double>(t.no_vertices());
  EXPECT_LT((c - Vec3(100, 0, 0)).norm(), 1e-6);
  EXPECT_THROW(volume_preserving_cc_smooth(t, -1), InvalidArgument);
  Manifold e = shapes::empty();
  volume_preserving_cc_smooth(e, 2);
}

// --- anisotropic smoothing ----------------------------------------------------

TEST(Anisotropic, RejectsBadArgumentsAndHandlesOddInput) {
  Manifold m = shapes::icosphere(1);
  const Manifold ref = m;
  EXPECT_THROW(anisotropic_smooth(m, -1.0, 1), InvalidArgument);
  EXPECT_THROW(anisotropic_smooth(m, std::nan(""), 1), InvalidArgument);
  EXPECT_THROW(anisotropic_smooth(m, 0.5, -1), InvalidArgument);
  EXPECT_TRUE(test::same_arrays(m, ref));
  for (auto make : std::vector<std::function<Manifold()>>{
           shapes::with_isolated_vertex, shapes::single_triangle, shapes::empty,
           [] { return shapes::fan(3); }, shapes::cube}) {
    Manifold x = make();
    anisotropic_smooth(x, 0.5, 3);
    EXPECT_TRUE(all_finite(x));
  }
  // A degenerate face (three collinear corners) does not poison its neighbours.
  Manifold d = shapes::triangle_grid(2, 2);
  d.pos(VertexID{4}) = 0.5 * (d.pos(VertexID{3}) + d.pos(VertexID{5}));
  anisotropic_smooth(d, 0.5, 2);
  EXPECT_TRUE(all_finite(d));
}

/// The filter written out directly: per face, every face sharing a vertex
/// with it once (area * exp(-(k |n_f - n_g|)^2) weights); per vertex, the
/// mean of its faces' corners rotated onto the filtered normals.
std::vector<VertexID> face_corners(const Manifold& m, FaceID f) {
  std::vector<VertexID> vs;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { vs.push_back(m.vert(h)); });
  return vs;
}

void anisotropic_reference(Manifold& m, double sharpness) {
  const double k2 = std::pow(sharpness / (std::numbers::pi / 8.0), 2);
  std::vector<Vec3> an(m.no_allocated_faces(), Vec3::Zero()), un = an, c = an, t = an;
  for (FaceID f : m.faces()) {
    Vec3 s = Vec3::Zero(), cs = Vec3::Zero();
    const std::vector<VertexID> vs = face_corners(m, f);
    for (std::size_t i = 0; i < vs.size(); ++i) {
      s += (m.pos(vs[i]) - m.pos(vs[0])).cross(m.pos(vs[(i + 1) % vs.size()]) - m.pos(vs[0]));
      cs += m.pos(vs[i]);
    }
    an[f.index()] = 0.5 * s;
    un[f.index()] = s.norm() > 0 ? Vec3(s.normalized()) : Vec3::Zero();
    c[f.index()] = cs / double(vs.size());
  }
  for (FaceID f : m.faces()) {
    std::vector<FaceID> near;
    for (VertexID v : face_corners(m, f))
      m.for_each_outgoing(v, [&](HalfEdgeID h) {
        const FaceID g = m.face(h);
        if (g.valid() && g != f && std::find(near.begin(), near.end(), g) == near.end())
          near.push_back(g);
      });
    Vec3 s = an[f.index()];
    for (FaceID g : near)
      s += std::exp(-k2 * (un[f.index()] - un[g.index()]).squaredNorm()) * an[g.index()];
    t[f.index()] = s.norm() > 0 ? Vec3(s.normalized()) : un[f.index()];
  }
  std::vector<Vec3> next(m.no_allocated_vertices());
  for (VertexID v : m.vertices()) {
    const Vec3 q = m.pos(v);
    Vec3 s = Vec3::Zero();
    int n = 0;
    m.for_each_outgoing(v, [&](HalfEdgeID h) {
      const FaceID g = m.face(h);
      if (!g.valid()) return;
      ++n;
      const Vec3 a = un[g.index()], b = t[g.index()];
      if (a.isZero()) {
        s += q;
        return;
      }
      const Vec3 x = q - c[g.index()];
      const double cs = a.dot(b);
      const Vec3 u = a.cross(b);
      s += c[g.index()] + (cs <= -1.0 + 1e-12 ? x : Vec3(cs * x + u.cross(x) + u * (u.dot(x) / (1 + cs))));
    });
    next[v.index()] = n > 0 ? Vec3(s / n) : q;
  }
  for (VertexID v : m.vertices()) m.pos(v) = next[v.index()];
}

TEST(Anisotropic, MatchesTheDirectDefinition) {
  // High-valence vertices (an open cone of 12 triangles, a 13-triangle fan),
  // faces with many corners (a prism with 12-gon caps), boundaries, a noisy
  // sphere and quads.
  const auto ring = [](double z, double wobble) {
    std::vector<double> v;
    for (int i = 0; i < 12; ++i) {
      const double a = 2 * std::numbers::pi * i / 12;
      v.insert(v.end(), {std::cos(a), std::sin(a), z + wobble * (i % 3)});
    }
    return v;
  };
  Manifold cone = [&] {
    std::vector<double> v = ring(0, 0.1);
    v.insert(v.end(), {0.0, 0.0, 1.0});
    std::vector<int> sizes(12, 3), idx;
    for (int i = 0; i < 12; ++i) idx.insert(idx.end(), {i, (i + 1) % 12, 12});
    return Manifold::from_polygons(v, sizes, idx);
  }();
  Manifold prism = [&] {
    std::vector<double> v = ring(0, 0.05), top = ring(1, 0.05);
    v.insert(v.end(), top.begin(), top.end());
    std::vector<int> sizes(12, 4), idx;
    for (int i = 0; i < 12; ++i) idx.insert(idx.end(), {i, (i + 1) % 12, 12 + (i + 1) % 12, 12 + i});
    sizes.push_back(12);
    for (int i = 11; i >= 0; --i) idx.push_back(i);
    sizes.push_back(12);
    for (int i = 0; i < 12; ++i) idx.push_back(12 + i);
    return Manifold::from_polygons(v, sizes, idx);
  }();
  ASSERT_TRUE(closed(prism));
  Manifold polygon = [&] {  // a 12-gon with a triangle flap bent up on every other edge
    std::vector<double> v = ring(0, 0.05);
    std::vector<int> sizes{12}, idx;
    for (int i = 0; i < 12; ++i) idx.push_back(i);
    for (int j = 0; j < 6; ++j) {
      const double a = 2 * std::numbers::pi * (2 * j + 0.5) / 12;
      v.insert(v.end(), {1.5 * std::cos(a), 1.5 * std::sin(a), 0.8});
      sizes.push_back(3);
      idx.insert(idx.end(), {2 * j + 1, 2 * j, 12 + j});
    }
    return Manifold::from_polygons(v, sizes, idx);
  }();
  Manifold sphere = shapes::icosphere(3);
  add_radial_noise(sphere, 0.02, 3);
  Manifold torus = shapes::torus(12, 9);
  add_radial_noise(torus, 0.01, 5);
  for (const Manifold* ref : {&cone, &prism, &polygon, &sphere, &torus}) {
    for (Manifold base : {*ref, shapes::fan(13)}) {
      for (double sharpness : {0.0, 0.5, 2.0}) {
        Manifold a = base, b = base;
        anisotropic_smooth(a, sharpness, 1);
        anisotropic_reference(b, sharpness);
        for (VertexID v : a.vertices())
          EXPECT_LT((a.pos(v) - b.pos(v)).norm(), 1e-12) << "sharpness " << sharpness << ", " << base.no_vertices() << " vertices, vertex " << v.index();
      }
    }
  }
}

TEST(Anisotropic, PlanesAreFixedPoints) {
  Manifold g = shapes::triangle_grid(5, 4);
  const Manifold ref = g;
  anisotropic_smooth(g, 0.5, 3);
  for (VertexID v : g.vertices()) EXPECT_LT((g.pos(v) - ref.pos(v)).norm(), 1e-12);
}

TEST(Anisotropic, RemovesNoiseAndKeepsCreases) {
  // Sphere: noise goes down.
  Manifold s = shapes::icosphere(4);
  add_radial_noise(s, 0.01, 7);
  const double e0 = mean_abs_radius_error(s);
  anisotropic_smooth(s, 0.5, 5);
  ASSERT_TRUE(valid(s));
  EXPECT_LT(mean_abs_radius_error(s), 0.6 * e0);
  // A finely tessellated cube: with high sharpness the corners stay sharper
  // than with the isotropic filter (sharpness 0).
  Manifold c = shapes::cube_triangles();
  for (int i = 0; i < 4; ++i) loop_split(c);
  for (VertexID v : c.vertices()) c.pos(v) -= Vec3(0.5, 0.5, 0.5);
  Manifold iso = c, aniso = c;
  anisotropic_smooth(iso, 0.0, 5);
  anisotropic_smooth(aniso, 1.0, 5);
  auto corner_pull = [](const Manifold& m) {  // how far the cube corners moved in
    double worst = 0;
    for (VertexID v : m.vertices())
      worst = std::max(worst, m.pos(v).cwiseAbs().minCoeff());
    return 0.5 - worst;
  };
  EXPECT_LT(corner_pull(aniso), 0.5 * corner_pull(iso));
}

// --- regularize quads -----------------------------------------------------------

TEST(RegularizeQuads, SquaresAreFixedAndJitterShrinks) {
  Manifold g = shapes::grid(6, 5);
  const Manifold ref = g;
  regularize_quads(g, 0.5, 0.0, 4);
  for (VertexID v : g.vertices()) EXPECT_LT((g.pos(v) - ref.pos(v)).norm(), 1e-12);

  // Jittered interior: the diagonals of the quads get closer to equal.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (VertexID v : g.vertices())
    if (!g.is_vertex_at_boundary(v)) g.pos(v) += Vec3(u(rng), u(rng), 0);
  auto irregularity = [](const Manifold& m) {
    double s = 0;
    for (FaceID f : m.faces()) {
      std::vector<Vec3> p;
      m.for_each_face_halfedge(f, [&](HalfEdgeID h) { p.push_back(m.pos(m.vert(h))); });
      const double a = (p[2] - p[0]).norm(), b = (p[3] - p[1]).norm();
      s += std::abs(a - b) / (a + b);
    }
    return s / static_cast<double>(m.no_faces());
  };
  const double i0 = irregularity(g);
  regularize_quads(g, 0.5, 0.0, 5);
  EXPECT_LT(irregularity(g), 0.7 * i0);
  EXPECT_TRUE(valid(g));
  // Triangles are ignored, vertices in no quad stay; bad arguments throw.
  Manifold t = shapes::icosphere(1);
  const Manifold tref = t;
  regularize_quads(t);
  EXPECT_TRUE(test::same_arrays(t, tref));
  EXPECT_THROW(regularize_quads(t, std::nan(""), 0.0, 1), InvalidArgument);
  EXPECT_THROW(regularize_quads(t, 0.5, 0.0, -2), InvalidArgument);
}

// --- determinism, real meshes, GEL parity -----------------------------------------

TEST(Determinism, TheseSchemesAreIdenticalForOneAndTwoThreads) {
  // Both sizes: below the size where the loops run on the calling thread
  // (kernel/src/loops.h) and above it (40 962 and 38 400 vertices).
  // KeepParallel: the small meshes too, which the public subdivisions would
  // otherwise run on one thread (kSubdivideOneThreadBelow).
  const detail::KeepParallel keep;
  for (const bool big : {false, true}) {
    const Manifold tri = shapes::icosphere(big ? 6 : 4), quad = big ? shapes::torus(240, 160) : shapes::torus(60, 40);
    using Op = std::function<void(Manifold&)>;
    const std::vector<std::pair<Op, const Manifold*>> ops = {
        {[](Manifold& m) { root3_subdivide(m); }, &tri},
        {[](Manifold& m) { root3_subdivide(m); }, &quad},
        {[](Manifold& m) { rootCC_subdivide(m); }, &quad},
        {[](Manifold& m) { butterfly_subdivide(m); }, &tri},
        {[](Manifold& m) { volume_preserving_cc_smooth(m, 2); }, &quad},
        {[](Manifold& m) { anisotropic_smooth(m, 0.5, 2); }, &tri},
        {[](Manifold& m) { regularize_quads(m, 0.5, 0.1, 2); }, &quad},
    };
    for (std::size_t i = 0; i < ops.size(); ++i) {
      Manifold a = *ops[i].second, b = *ops[i].second;
      with_threads(1, [&] { ops[i].first(a); });
      with_threads(3, [&] { ops[i].first(b); });
      EXPECT_TRUE(test::same_arrays(a, b)) << "operation " << i << (big ? " (big)" : "");
    }
  }
}

TEST(RealMeshes, EveryMeshStaysValid) {
  std::vector<fs::path> files;
  for (const char* d : {"meshes/closed", "meshes/boundary", "meshes/genus", "meshes/quad_polygon"})
    for (const fs::path& p : meshes_in(d)) files.push_back(p);
  if (files.empty()) GTEST_SKIP() << "no shared meshes";
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const Manifold ref = load(f.string());
    if (ref.no_faces() > 200000) continue;  // the big ones: covered by the closed-mesh test
    const bool was_closed = closed(ref);
    Manifold a = ref, b = ref;
    root3_subdivide(a);
    EXPECT_TRUE(valid(a));
    EXPECT_EQ(closed(a), was_closed);
    rootCC_subdivide(b);
    EXPECT_TRUE(valid(b));
    EXPECT_EQ(closed(b), was_closed);
    if (all_degree(ref, 3)) {
      Manifold c = ref;
      butterfly_subdivide(c);
      EXPECT_TRUE(valid(c));
      EXPECT_TRUE(all_finite(c));
    }
    Manifold d = ref;
    anisotropic_smooth(d, 0.5, 1);
    EXPECT_TRUE(all_finite(d));
    Manifold e = ref;
    regularize_quads(e);
    volume_preserving_cc_smooth(e, 1);
    EXPECT_TRUE(all_finite(e));
  }
}

// GEL's root3_subdivide: same counts on every mesh, same area and volume on
// closed ones (on open ones GEL moves the boundary; we keep it).
TEST(GelParity, Root3Subdivide) {
  HMESH_REQUIRE_DATA();
  const fs::path ref = fs::path(test::data_dir()).parent_path() / "reference" / "gel";
  if (!fs::is_directory(ref)) GTEST_SKIP() << "no shared/reference/gel";
  int checked = 0, closed_checked = 0;
  for (const char* cat : {"closed", "genus", "boundary", "quad_polygon"}) {
    if (!fs::is_directory(ref / cat)) continue;
    for (const auto& entry : fs::directory_iterator(ref / cat)) {
      if (entry.path().extension() != ".json") continue;
      std::ifstream in(entry.path());
      const nlohmann::json j = nlohmann::json::parse(in);
      if (!j.contains("root3_subdivide") || !j.at("root3_subdivide").contains("faces")) continue;
      const nlohmann::json& g = j.at("root3_subdivide");
      const std::string rel = j.at("mesh");
      SCOPED_TRACE(rel);
      Manifold m = load(test::data_path("meshes/" + rel));
      root3_subdivide(m);
      EXPECT_EQ(m.no_vertices(), g.at("vertices").get<std::size_t>());
      EXPECT_EQ(m.no_faces(), g.at("faces").get<std::size_t>());
      EXPECT_EQ(m.no_edges(), g.at("edges").get<std::size_t>());
      ++checked;
      if (g.at("closed").get<bool>() && j.at("load").at("valid").get<bool>()) {
        EXPECT_LT(rel_err(area(m), g.at("area").get<double>()), 1e-6);
        EXPECT_LT(rel_err(volume(m), g.at("volume").get<double>()), 1e-6);
        ++closed_checked;
      }
    }
  }
  EXPECT_GT(checked, 20);
  EXPECT_GT(closed_checked, 10);
}
