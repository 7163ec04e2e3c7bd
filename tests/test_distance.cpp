// MeshDistance (accel component) against brute-force double-precision
// references: closest distance over every triangle, the generalized winding
// number for inside/outside, and ray casting against every triangle.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <ostream>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "hmesh/io.h"
#include "hmesh/manifold.h"
#include "hmesh/mesh_distance.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

namespace {

using hmesh::Manifold;
using hmesh::MeshDistance;
using hmesh::Vec3;

// ------------------------------------------------------------ references
struct Tri {
  Vec3 a, b, c;
};

// The same fan triangulation as MeshDistance (any triangulation of a planar
// polygon would do for distances; for non-planar ones this keeps them equal).
std::vector<Tri> triangles(const Manifold& m) {
  std::vector<Tri> t;
  for (hmesh::FaceID f : m.faces()) {
    std::vector<Vec3> p;
    m.for_each_face_halfedge(f, [&](hmesh::HalfEdgeID h) { p.push_back(m.pos(m.source(h))); });
    for (std::size_t k = 1; k + 1 < p.size(); ++k) t.push_back({p[0], p[k], p[k + 1]});
  }
  return t;
}

// Distance from p to segment / triangle by minimising over the plane
// projection and the three edges: written independently of the library's
// Voronoi-region code.
double seg_dist2(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  double s = l2 > 0 ? (p - a).dot(ab) / l2 : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  return (p - (a + s * ab)).squaredNorm();
}

double tri_dist2(const Vec3& p, const Tri& t) {
  const Vec3 n = (t.b - t.a).cross(t.c - t.a);
  const double nn = n.squaredNorm();
  if (nn > 0) {
    const double h = (p - t.a).dot(n) / nn;
    const Vec3 q = p - h * n;  // projection onto the plane
    // inside test by signed areas
    const double s0 = (t.b - t.a).cross(q - t.a).dot(n), s1 = (t.c - t.b).cross(q - t.b).dot(n),
                 s2 = (t.a - t.c).cross(q - t.c).dot(n);
    if (s0 >= 0 && s1 >= 0 && s2 >= 0) return h * h * nn;
  }
  return std::min({seg_dist2(p, t.a, t.b), seg_dist2(p, t.b, t.c), seg_dist2(p, t.c, t.a)});
}

double brute_distance(const std::vector<Tri>& ts, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Tri& t : ts) best = std::min(best, tri_dist2(p, t));
  return std::sqrt(best);
}

// Generalized winding number (solid angle sum / 4 pi), Van Oosterom-Strackee.
double winding(const std::vector<Tri>& ts, const Vec3& p) {
  double w = 0;
  for (const Tri& t : ts) {
    const Vec3 a = t.a - p, b = t.b - p, c = t.c - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    w += 2 * std::atan2(num, den);
  }
  return w / (4 * std::numbers::pi);
}

// First hit of the ray p + t d (d unit), t > 0, over every triangle.
std::optional<double> brute_ray(const std::vector<Tri>& ts, const Vec3& p, const Vec3& d) {
  std::optional<double> best;
  for (const Tri& t : ts) {
    const Vec3 e1 = t.b - t.a, e2 = t.c - t.a, pv = d.cross(e2);
    const double det = e1.dot(pv);
    if (std::fabs(det) < 1e-300) continue;
    const Vec3 tv = p - t.a;
    const double u = tv.dot(pv) / det;
    if (u < 0 || u > 1) continue;
    const Vec3 qv = tv.cross(e1);
    const double v = d.dot(qv) / det;
    if (v < 0 || u + v > 1) continue;
    const double s = e2.dot(qv) / det;
    if (s > 0 && (!best || s < *best)) best = s;
  }
  return best;
}

// Deterministic uniform numbers in [0, 1) from a hash (no RNG state).
double hash01(std::uint64_t i, std::uint64_t seed) {
  std::uint64_t x = i * 0x9E3779B97F4A7C15ull + seed * 0xD1B54A32D192ED03ull;
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 31;
  return static_cast<double>(x >> 11) * 0x1p-53;
}

// n ray origins in [-1.5, 1.5]^2 x [-0.5, 0.5] (around shapes::torus) from
// seed and n directions in [-0.5, 0.5]^3 from seed + 1.
void torus_box_rays(std::uint64_t n, std::uint64_t seed, std::vector<Vec3>& pts, std::vector<Vec3>& dirs) {
  for (std::uint64_t i = 0; i < n; ++i) {
    pts.emplace_back(3 * hash01(3 * i, seed) - 1.5, 3 * hash01(3 * i + 1, seed) - 1.5, hash01(3 * i + 2, seed) - 0.5);
    dirs.emplace_back(hash01(3 * i, seed + 1) - 0.5, hash01(3 * i + 1, seed + 1) - 0.5, hash01(3 * i + 2, seed + 1) - 0.5);
  }
}

struct Box {
  Vec3 lo, hi;
  double diag() const { return (hi - lo).norm(); }
};
Box bbox(const std::vector<Tri>& ts) {
  Box b{ts[0].a, ts[0].a};
  for (const Tri& t : ts)
    for (const Vec3* v : {&t.a, &t.b, &t.c}) {
      b.lo = b.lo.cwiseMin(*v);
      b.hi = b.hi.cwiseMax(*v);
    }
  return b;
}

enum class Kind { Box, Near, Vertex, Edge };
struct Sample {
  Vec3 p;
  Kind kind;
};

// Random points in the box grown by 10%, near the surface (off a random
// triangle point along its normal by +-1e-3 and +-1e-6 of the diagonal),
// exactly on vertices and on edge points.
std::vector<Sample> samples(const std::vector<Tri>& ts, int n_box, int n_near, int n_on, std::uint64_t seed) {
  const Box b = bbox(ts);
  const Vec3 ext = b.hi - b.lo;
  std::vector<Sample> s;
  std::uint64_t k = 0;
  for (int i = 0; i < n_box; ++i, k += 3) {
    const Vec3 u(hash01(k, seed), hash01(k + 1, seed), hash01(k + 2, seed));
    s.push_back({b.lo - 0.1 * ext + 1.2 * ext.cwiseProduct(u), Kind::Box});
  }
  for (int i = 0; i < n_near; ++i, k += 4) {
    const Tri& t = ts[static_cast<std::size_t>(hash01(k, seed) * static_cast<double>(ts.size()))];
    double u = hash01(k + 1, seed), v = hash01(k + 2, seed);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Vec3 n = (t.b - t.a).cross(t.c - t.a).normalized();
    const double off = (i % 2 ? 1e-3 : 1e-6) * b.diag() * (i % 4 < 2 ? 1 : -1);
    s.push_back({t.a + u * (t.b - t.a) + v * (t.c - t.a) + off * n, Kind::Near});
  }
  for (int i = 0; i < n_on; ++i, k += 2) {
    const Tri& t = ts[static_cast<std::size_t>(hash01(k, seed) * static_cast<double>(ts.size()))];
    if (i % 2) s.push_back({t.b, Kind::Vertex});
    else s.push_back({t.a + hash01(k + 1, seed) * (t.c - t.a), Kind::Edge});
  }
  return s;
}

std::vector<Vec3> points_of(const std::vector<Sample>& s) {
  std::vector<Vec3> p;
  for (const Sample& x : s) p.push_back(x.p);
  return p;
}

// ------------------------------------------------------------ real meshes
struct Case {
  const char* path;
  bool closed;  // closed and without self-intersections: signs are defined
};
const Case kMeshes[] = {
    {"meshes/closed/pmp-sphere_low.off", true},   {"meshes/closed/igl-decimated-knight.off", true},
    {"meshes/closed/pmp-fandisk.off", true},      {"meshes/closed/gel-wolf.obj", true},
    {"meshes/genus/gel-torus.obj", true},         {"meshes/genus/igl-3holes.off", true},
    {"meshes/genus/gel-solids-torus-quads.obj", true},  // quads: fan-triangulated inside
    {"meshes/boundary/gel-bunny-1hole.obj", false}, {"meshes/boundary/pmp-hemisphere.off", false},
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.path; }

class OnRealMesh : public ::testing::TestWithParam<Case> {};

TEST_P(OnRealMesh, DistanceMatchesBruteForce) {
  HMESH_REQUIRE_DATA();
  const Manifold m = hmesh::load(hmesh::test::data_path(GetParam().path));
  const MeshDistance md(m);
  const auto ts = triangles(m);
  ASSERT_EQ(md.no_triangles(), ts.size());
  const double diag = bbox(ts).diag();
  EXPECT_NEAR(md.bbox_diagonal(), diag, 1e-12 * diag);
  const auto s = samples(ts, 300, 200, 100, 7);
  const auto pts = points_of(s);
  const std::vector<double> d = md.signed_distance(pts);
  ASSERT_EQ(d.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double ref = brute_distance(ts, pts[i]);
    EXPECT_LE(std::fabs(std::fabs(d[i]) - ref), 1e-7 * diag)
        << GetParam().path << " point " << i << " kind " << static_cast<int>(s[i].kind);
    if (s[i].kind == Kind::Vertex || s[i].kind == Kind::Edge) { EXPECT_LE(std::fabs(d[i]), 1e-12 * diag); }
    // The single-point call gives the same bits.
    if (i % 25 == 0) { EXPECT_EQ(md.signed_distance(pts[i]), d[i]) << i; }
  }
}

TEST_P(OnRealMesh, SignsAgreeWithWindingNumberAndRays) {
  HMESH_REQUIRE_DATA();
  if (!GetParam().closed) GTEST_SKIP() << "open mesh: see OpenMeshes tests";
  const Manifold m = hmesh::load(hmesh::test::data_path(GetParam().path));
  const MeshDistance md(m);
  const auto ts = triangles(m);
  const double diag = bbox(ts).diag();
  const auto s = samples(ts, 400, 200, 0, 11);
  const auto pts = points_of(s);
  const std::vector<double> d = md.signed_distance(pts);
  const std::vector<int> in = md.ray_inside_test(pts);
  const std::vector<int> in5 = md.ray_inside_test(pts, 5);
  int inside_count = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double w = winding(ts, pts[i]);
    ASSERT_LT(std::min(std::fabs(w), std::fabs(w - 1)), 1e-3) << "reference not clean at " << i;
    const bool inside = w > 0.5;
    inside_count += inside;
    EXPECT_EQ(d[i] < 0, inside) << GetParam().path << " point " << i << " d=" << d[i] / diag;
    EXPECT_EQ(in[i], inside ? 1 : 0) << GetParam().path << " point " << i;
    EXPECT_EQ(in5[i], inside ? 1 : 0) << GetParam().path << " point " << i;
    if (i % 40 == 0) { EXPECT_EQ(md.ray_inside_test(pts[i]), in[i]) << i; }
  }
  EXPECT_GT(inside_count, 0);  // the sample really tests both sides
  EXPECT_LT(inside_count, static_cast<int>(pts.size()));
}

TEST_P(OnRealMesh, IntersectMatchesBruteForceRays) {
  HMESH_REQUIRE_DATA();
  const Manifold m = hmesh::load(hmesh::test::data_path(GetParam().path));
  const MeshDistance md(m);
  const auto ts = triangles(m);
  const Box b = bbox(ts);
  const double diag = b.diag();
  const Vec3 mid = 0.5 * (b.lo + b.hi);
  std::vector<Vec3> o, dir;
  for (int i = 0; i < 300; ++i) {
    const std::uint64_t k = 10 * static_cast<std::uint64_t>(i);
    const Vec3 u(hash01(k, 3), hash01(k + 1, 3), hash01(k + 2, 3));
    o.push_back(b.lo + (b.hi - b.lo).cwiseProduct(u));
    // half aimed at the centre (mostly hits), half random (some misses)
    Vec3 d(hash01(k + 3, 3) - 0.5, hash01(k + 4, 3) - 0.5, hash01(k + 5, 3) - 0.5);
    if (i % 2) d = mid - o.back() + 0.1 * diag * d;
    dir.push_back(d * (1 + 3 * hash01(k + 6, 3)));  // not unit length
  }
  const auto hits = md.intersect(o, dir);
  int n_hits = 0;
  for (std::size_t i = 0; i < o.size(); ++i) {
    const auto ref = brute_ray(ts, o[i], dir[i].normalized());
    ASSERT_EQ(hits[i].has_value(), ref.has_value()) << GetParam().path << " ray " << i;
    if (ref) {
      ++n_hits;
      EXPECT_NEAR(*hits[i], *ref, 1e-7 * diag) << GetParam().path << " ray " << i;
      const auto one = md.intersect(o[i], dir[i]);
      ASSERT_TRUE(one.has_value());
      EXPECT_EQ(*one, *hits[i]);
    }
  }
  EXPECT_GT(n_hits, 100);
}

INSTANTIATE_TEST_SUITE_P(Meshes, OnRealMesh, ::testing::ValuesIn(kMeshes), [](const auto& info) {
  std::string n = info.param.path;
  n = n.substr(n.rfind('/') + 1);
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

// ------------------------------------------------------------ generated shapes
TEST(MeshDistance, UnitCubeExactValues) {
  const MeshDistance md(hmesh::shapes::cube());  // quads in [0,1]^3
  EXPECT_EQ(md.no_triangles(), 12u);
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 0.5)), -0.5);
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 3.0)), 2.0);
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(2, 2, 0.5)), std::sqrt(2.0));   // closest: an edge
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(2, 2, 2)), std::sqrt(3.0));     // closest: a vertex
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.1, 0.2, 0.3)), -0.1);
  EXPECT_EQ(md.signed_distance(Vec3(1, 1, 1)), 0.0);
  EXPECT_EQ(md.ray_inside_test(Vec3(0.5, 0.5, 0.5)), 1);
  EXPECT_EQ(md.ray_inside_test(Vec3(1.5, 0.5, 0.5)), 0);
  // the cube centre: every ray leaves through a face, but the diagonals of
  // the quads (fan triangulation) lie in the way of some directions
  EXPECT_EQ(md.ray_inside_test(Vec3(0.5, 0.5, 0.5), 64), 1);
  const auto t = md.intersect(Vec3(0.5, 0.5, -1), Vec3(0, 0, 2));
  ASSERT_TRUE(t.has_value());
  EXPECT_DOUBLE_EQ(*t, 1.0);
  // through a vertex and along a diagonal: still one answer
  const auto tv = md.intersect(Vec3(-1, -1, -1), Vec3(1, 1, 1));
  ASSERT_TRUE(tv.has_value());
  EXPECT_NEAR(*tv, std::sqrt(3.0), 1e-6);
  EXPECT_FALSE(md.intersect(Vec3(0.5, 0.5, -1), Vec3(0, 0, -1)).has_value());
  EXPECT_FALSE(md.intersect(Vec3(5, 5, 5), Vec3(1, 0, 0)).has_value());
}

TEST(MeshDistance, UpperIsHonoured) {
  const MeshDistance md(hmesh::shapes::cube());
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 3.0), 1.0), 1.0);   // beyond: +upper
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 3.0), 2.5), 2.0);   // within: exact
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 0.5), 0.25), -0.25);  // inside: -upper
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 3.0), 2.0), 2.0);   // at upper: exact
  const std::vector<Vec3> pts = {{0.5, 0.5, 3}, {0.5, 0.5, 0.5}, {0.5, 0.5, 1.1}};
  const auto d = md.signed_distance(pts, 0.3);
  EXPECT_DOUBLE_EQ(d[0], 0.3);
  EXPECT_DOUBLE_EQ(d[1], -0.3);
  EXPECT_NEAR(d[2], 0.1, 1e-15);
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 3.0), std::numeric_limits<double>::infinity()), 2.0);
}

TEST(MeshDistance, FarAwayPoints) {
  const MeshDistance md(hmesh::shapes::cube());
  // beyond float range: exact all the same (corner (1,1,1) is closest)
  const Vec3 far(1e20, 1e20, 1e20);
  EXPECT_DOUBLE_EQ(md.signed_distance(far), (far - Vec3(1, 1, 1)).norm());
  const std::vector<Vec3> pts = {far, Vec3(-1e25, 0.5, 0.5), Vec3(0.5, 0.5, 0.5)};
  const auto d = md.signed_distance(pts);
  EXPECT_DOUBLE_EQ(d[0], (far - Vec3(1, 1, 1)).norm());
  EXPECT_DOUBLE_EQ(d[1], 1e25);
  EXPECT_DOUBLE_EQ(d[2], -0.5);
  // far points are outside; far ray origins still hit, at the right distance
  EXPECT_EQ(md.ray_inside_test(far), 0);
  EXPECT_EQ(md.ray_inside_test(pts), (std::vector<int>{0, 0, 1}));
  const auto t = md.intersect(Vec3(0.5, 0.5, -1e20), Vec3(0, 0, 1));
  ASSERT_TRUE(t.has_value());
  EXPECT_DOUBLE_EQ(*t, 1e20);
  const auto t2 = md.intersect(Vec3(0.25, 0.75, -1e6), Vec3(0, 0, 3));
  ASSERT_TRUE(t2.has_value());
  EXPECT_NEAR(*t2, 1e6, 1e-9);
  EXPECT_FALSE(md.intersect(Vec3(0.5, 0.5, -1e20), Vec3(0, 1, 0)).has_value());
  EXPECT_FALSE(md.intersect(Vec3(0.5, 0.5, -1e20), Vec3(0, 0, -1)).has_value());
  // mesh coordinates beyond Embree's float range are refused
  Manifold big = hmesh::shapes::tetrahedron();
  big.pos(hmesh::VertexID{1}).x() = 1e30;
  EXPECT_THROW(MeshDistance{big}, hmesh::InvalidArgument);
}

TEST(MeshDistance, IcosphereAgainstAnalyticSphere) {
  // icosphere(4): vertices on the unit sphere, chords below it: the distance
  // from the origin is between the in-radius of the facets and 1.
  const MeshDistance md(hmesh::shapes::icosphere(4));
  const double d0 = md.signed_distance(Vec3::Zero());
  EXPECT_LT(d0, -0.99);
  EXPECT_GE(d0, -1.0);
  EXPECT_NEAR(md.signed_distance(Vec3(0, 0, 5)), 4.0, 1e-2);
}

TEST(MeshDistance, FlatArrayOverloadEqualsVec3Overload) {
  const MeshDistance md(hmesh::shapes::torus(40, 20));
  const std::vector<double> flat = {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.2, 0.3, 0.1, 3.0, 3.0, 3.0};
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {1.2, 0.3, 0.1}, {3, 3, 3}};
  EXPECT_EQ(md.signed_distance(flat), md.signed_distance(pts));
  EXPECT_EQ(md.ray_inside_test(flat), md.ray_inside_test(pts));
  const auto in = md.ray_inside_test(pts);
  EXPECT_EQ(in, (std::vector<int>{0, 1, 1, 0}));  // the hole is outside, the tube inside
  EXPECT_THROW(md.signed_distance(std::vector<double>{1.0, 2.0}), hmesh::InvalidArgument);
}

// ------------------------------------------------------------ open meshes
// Documented behaviour: distances are exact on any mesh; the sign is the side
// of the closest feature's pseudonormal (on a boundary edge, its one face's
// normal); ray_inside_test counts crossings, so a point "inside" an open cup
// seen through the hole by some rays may get either answer.
TEST(OpenMeshes, SignFollowsTheNormalSide) {
  const MeshDistance md(hmesh::shapes::grid(4, 4));  // z = 0 plane patch, normals along +-z
  const double up = md.signed_distance(Vec3(2, 2, 0.5)), down = md.signed_distance(Vec3(2, 2, -0.5));
  EXPECT_DOUBLE_EQ(std::fabs(up), 0.5);
  EXPECT_DOUBLE_EQ(std::fabs(down), 0.5);
  EXPECT_EQ(up > 0, !(down > 0));  // opposite sides, opposite signs
  // beyond the boundary edge x = 4: sign from the boundary face normal
  const double beyond_up = md.signed_distance(Vec3(5, 2, 0.5));
  EXPECT_DOUBLE_EQ(std::fabs(beyond_up), std::sqrt(1.25));
  EXPECT_EQ(beyond_up > 0, up > 0);
  // a single ray crosses a plane patch at most once: far points are outside
  EXPECT_EQ(md.ray_inside_test(Vec3(50, 50, 50)), 0);
}

TEST(OpenMeshes, CubeWithOneFaceRemoved) {
  Manifold m = hmesh::shapes::cube();
  m.remove_face(hmesh::FaceID{0});
  const MeshDistance md(m);
  EXPECT_EQ(md.no_triangles(), 10u);
  // distances still exact everywhere, e.g. the centre is 0.5 from 5 faces
  EXPECT_DOUBLE_EQ(std::fabs(md.signed_distance(Vec3(0.5, 0.5, 0.5))), 0.5);
  // far away: outside by the pseudonormal of the closest vertex and by rays
  EXPECT_GT(md.signed_distance(Vec3(3, -2, 4)), 0);
  EXPECT_EQ(md.ray_inside_test(Vec3(30, -20, 40)), 0);
}

// ------------------------------------------------------------ errors
TEST(MeshDistanceErrors, EmptyMesh) {
  EXPECT_THROW(MeshDistance{hmesh::shapes::empty()}, hmesh::InvalidArgument);
  Manifold m = hmesh::shapes::tetrahedron();
  for (hmesh::FaceID f : m.faces().to_vector()) m.remove_face(f);
  EXPECT_THROW(MeshDistance{m}, hmesh::InvalidArgument);
}

TEST(MeshDistanceErrors, NonFiniteMeshVertex) {
  Manifold m = hmesh::shapes::tetrahedron();
  m.pos(hmesh::VertexID{0}).x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(MeshDistance{m}, hmesh::InvalidArgument);
}

TEST(MeshDistanceErrors, BadPointsAndArguments) {
  const MeshDistance md(hmesh::shapes::tetrahedron());
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(md.signed_distance(Vec3(nan, 0, 0)), hmesh::InvalidArgument);
  EXPECT_THROW(md.signed_distance(Vec3(inf, 0, 0)), hmesh::InvalidArgument);
  EXPECT_THROW(md.ray_inside_test(Vec3(0, nan, 0)), hmesh::InvalidArgument);
  const std::vector<Vec3> pts = {{0, 0, 0}, {0, 0, nan}};
  try {
    md.signed_distance(pts);
    ADD_FAILURE() << "no throw";
  } catch (const hmesh::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(md.ray_inside_test(pts), hmesh::InvalidArgument);
  EXPECT_THROW(md.signed_distance(Vec3::Zero(), 0.0), hmesh::InvalidArgument);
  EXPECT_THROW(md.signed_distance(Vec3::Zero(), -1.0), hmesh::InvalidArgument);
  EXPECT_THROW(md.signed_distance(Vec3::Zero(), nan), hmesh::InvalidArgument);
  EXPECT_THROW(md.ray_inside_test(Vec3::Zero(), 0), hmesh::InvalidArgument);
  EXPECT_THROW(md.ray_inside_test(Vec3::Zero(), 65), hmesh::InvalidArgument);
  EXPECT_THROW(md.intersect(Vec3::Zero(), Vec3::Zero()), hmesh::InvalidArgument);
  EXPECT_THROW(md.intersect(Vec3::Zero(), Vec3(nan, 1, 0)), hmesh::InvalidArgument);
  EXPECT_THROW(md.intersect(Vec3(nan, 0, 0), Vec3(1, 0, 0)), hmesh::InvalidArgument);
  const std::vector<Vec3> o = {{0, 0, 0}, {1, 1, 1}}, d1 = {{1, 0, 0}};
  EXPECT_THROW(md.intersect(o, d1), hmesh::InvalidArgument);
  const std::vector<Vec3> d2 = {{1, 0, 0}, {0, 0, 0}};
  EXPECT_THROW(md.intersect(o, d2), hmesh::InvalidArgument);
  // empty batches are fine
  EXPECT_TRUE(md.signed_distance(std::vector<Vec3>{}).empty());
  EXPECT_TRUE(md.ray_inside_test(std::vector<Vec3>{}).empty());
}

TEST(MeshDistance, MeshEditsAfterConstructionDoNotMatter) {
  Manifold m = hmesh::shapes::cube();
  MeshDistance md(m);
  m.pos(hmesh::VertexID{0}) += Vec3(10, 10, 10);
  EXPECT_DOUBLE_EQ(md.signed_distance(Vec3(0.5, 0.5, 3.0)), 2.0);
  MeshDistance moved = std::move(md);
  EXPECT_DOUBLE_EQ(moved.signed_distance(Vec3(0.5, 0.5, 3.0)), 2.0);
}

// ------------------------------------------------------------ inside grid
// Two overlapping closed cubes in one mesh: a closed, self-intersecting
// surface. The parity of a ray's crossings is the winding number mod 2 for
// every ray, so the overlap counts as outside (two crossings); the grid of
// labelled cells that ray_inside_test uses on closed meshes must give the
// same answers as the rays.
TEST(InsideGrid, OverlappingCubesFollowCrossingParity) {
  Manifold m = hmesh::shapes::cube_triangles();
  Manifold b = hmesh::shapes::cube_triangles();
  for (hmesh::VertexID v : b.vertices()) b.pos(v) += Vec3(0.5, 0.5, 0.5);
  m.merge_with(b);
  const MeshDistance md(m);
  EXPECT_EQ(md.ray_inside_test(Vec3(0.25, 0.25, 0.25)), 1);
  EXPECT_EQ(md.ray_inside_test(Vec3(0.75, 0.75, 0.75)), 0);
  EXPECT_EQ(md.ray_inside_test(Vec3(1.25, 1.25, 1.25)), 1);
  EXPECT_EQ(md.ray_inside_test(Vec3(1.25, 0.25, 0.25)), 0);
  const auto ts = triangles(m);
  std::vector<Vec3> pts;
  for (std::uint64_t i = 0; i < 3000; ++i)
    pts.emplace_back(1.5 * hash01(3 * i, 21), 1.5 * hash01(3 * i + 1, 21), 1.5 * hash01(3 * i + 2, 21));
  const std::vector<int> in = md.ray_inside_test(pts);
  const std::vector<int> in5 = md.ray_inside_test(pts, 5);
  int checked = 0, odd = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double w = winding(ts, pts[i]);
    const double k = std::round(w);
    if (std::fabs(w - k) > 1e-3) continue;  // too close to a face for the reference
    const int parity = static_cast<int>(std::fabs(k)) % 2;
    ++checked;
    odd += parity;
    EXPECT_EQ(in[i], parity) << "point " << i << " winding " << w;
    EXPECT_EQ(in5[i], parity) << "point " << i;
    if (i % 50 == 0) { EXPECT_EQ(md.ray_inside_test(pts[i]), in[i]) << i; }
  }
  EXPECT_GT(checked, 2900);
  EXPECT_GT(odd, 0);
  EXPECT_LT(odd, checked);
}

// An open mesh gets no grid: the crossing counts of parallel rays from
// nearby points differ (here: rays through the hole), and so may the votes.
TEST(InsideGrid, OpenMeshStillCastsRays) {
  Manifold m = hmesh::shapes::cube_triangles();
  Manifold closed = m;
  // remove the two triangles of the bottom side (z = 0): two of the first
  // three fixed directions point downwards
  std::vector<hmesh::FaceID> bottom;
  for (hmesh::FaceID f : m.faces()) {
    bool low = true;
    m.for_each_face_halfedge(f, [&](hmesh::HalfEdgeID h) { low = low && m.pos(m.source(h)).z() == 0.0; });
    if (low) bottom.push_back(f);
  }
  ASSERT_EQ(bottom.size(), 2u);
  for (hmesh::FaceID f : bottom) m.remove_face(f);
  const MeshDistance open(m), whole(closed);
  std::vector<Vec3> pts;
  for (std::uint64_t i = 0; i < 500; ++i)
    pts.emplace_back(0.1 + 0.8 * hash01(3 * i, 22), 0.1 + 0.8 * hash01(3 * i + 1, 22), 0.1 + 0.8 * hash01(3 * i + 2, 22));
  const std::vector<int> a = open.ray_inside_test(pts), c = whole.ray_inside_test(pts);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(c[i], 1) << i;
    if (i % 25 == 0) { EXPECT_EQ(open.ray_inside_test(pts[i]), a[i]) << i; }
  }
  // rays escaping through the open bottom make some points "outside"
  EXPECT_LT(std::count(a.begin(), a.end(), 1), static_cast<long>(pts.size()));
}

// ------------------------------------------------------------ closest-point groups
// The closest-point search bounds groups of clusters of triangles; these
// meshes give 1 group with padded lanes, a partial last group, and many
// groups. Points: in the box grown by 50%, near the surface (both sides), on
// vertices and edges, and far outside the box (up to 1e12 diagonals).
struct GroupCase {
  int nu, nv;
};
void PrintTo(const GroupCase& c, std::ostream* os) { *os << "torus " << c.nu << "x" << c.nv; }

class Groups : public ::testing::TestWithParam<GroupCase> {};

TEST_P(Groups, DistancesMatchBruteForceEverywhere) {
  const Manifold m = hmesh::shapes::torus(GetParam().nu, GetParam().nv, 1.0, 0.35);
  const auto ts = triangles(m);
  const Box b = bbox(ts);
  const double diag = b.diag();
  std::vector<Sample> s = samples(ts, 400, 200, 100, 11);
  for (Sample& x : s)  // grow the box part from 10% to 50%
    if (x.kind == Kind::Box) x.p = 0.5 * (b.lo + b.hi) + 1.25 * (x.p - 0.5 * (b.lo + b.hi));
  for (std::uint64_t i = 0; i < 60; ++i) {
    const Vec3 dir =
        Vec3(hash01(3 * i, 12) - 0.5, hash01(3 * i + 1, 12) - 0.5, hash01(3 * i + 2, 12) - 0.5).normalized();
    const double scale = std::pow(10.0, static_cast<double>(i % 13));  // 1 .. 1e12 diagonals
    s.push_back({0.5 * (b.lo + b.hi) + scale * diag * dir, Kind::Box});
  }
  const auto pts = points_of(s);
  std::vector<double> d1, d2;
  hmesh::with_threads(1, [&] { d1 = MeshDistance(m).signed_distance(pts); });
  hmesh::with_threads(2, [&] { d2 = MeshDistance(m).signed_distance(pts); });
  EXPECT_TRUE(hmesh::test::same_bytes(d1, d2));
  const MeshDistance md(m);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double ref = brute_distance(ts, pts[i]);
    EXPECT_LE(std::fabs(std::fabs(d1[i]) - ref), 1e-7 * diag + 1e-13 * ref) << "point " << i;
    if (s[i].kind == Kind::Vertex || s[i].kind == Kind::Edge) { EXPECT_LE(std::fabs(d1[i]), 1e-12 * diag) << i; }
    // signs: the torus is closed, so the winding number decides (points
    // within 1e-6 of the diagonal are left to the near-surface tests)
    if (ref > 1e-5 * diag) { EXPECT_EQ(d1[i] < 0, winding(ts, pts[i]) > 0.5) << "point " << i; }
    if (i % 7 == 0) { EXPECT_EQ(md.signed_distance(pts[i]), d1[i]) << i; }
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, Groups,
                         ::testing::Values(GroupCase{3, 3}, GroupCase{13, 7}, GroupCase{50, 23}, GroupCase{120, 61}),
                         [](const auto& info) {
                           return "torus_" + std::to_string(info.param.nu) + "x" + std::to_string(info.param.nv);
                         });

// ------------------------------------------------------------ bundles
// Batches search 16 consecutive points of their Morton order with one Embree
// query when the points lie close together compared with their distances to
// the surface (and point by point otherwise). Dense clouds make both kinds:
// far outside the box, deep inside the solid, straddling the surface
// (inside, outside and exactly on it), beyond float range; a small `upper`
// cuts some searches short. Every answer must match brute force and the
// single-point call bit for bit, for any thread count.
std::vector<Vec3> cloud(const Vec3& centre, double side, int n, std::uint64_t seed) {
  std::vector<Vec3> c;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::uint64_t>(3 * i);
    c.push_back(centre + side * Vec3(hash01(k, seed) - 0.5, hash01(k + 1, seed) - 0.5, hash01(k + 2, seed) - 0.5));
  }
  return c;
}

TEST(Bundles, DenseCloudsMatchBruteForceAndSinglePointCalls) {
  const Manifold m = hmesh::shapes::torus(60, 30, 1.0, 0.35);  // 3600 triangles, 29 groups
  const auto ts = triangles(m);
  const Box b = bbox(ts);
  const double diag = b.diag();
  const Vec3 mid = 0.5 * (b.lo + b.hi);
  std::vector<Vec3> pts;
  auto add = [&](const std::vector<Vec3>& c) { pts.insert(pts.end(), c.begin(), c.end()); };
  add(cloud(mid + 3 * diag * Vec3(0.6, 0.3, 0.74).normalized(), 0.01 * diag, 1200, 31));  // far outside
  add(cloud(Vec3(0, 1, 0), 0.2, 1200, 32));    // inside the tube (its centre circle has radius 1)
  const Vec3 s = ts[ts.size() / 3].a;          // a vertex: the cloud straddles the surface
  add(cloud(s, 0.03 * diag, 1200, 33));
  for (const Tri& t : ts)                      // exactly on the surface there
    if ((t.a - s).norm() < 0.03 * diag) {
      pts.push_back(t.a);
      pts.push_back(0.5 * (t.a + t.b));
      pts.push_back((t.a + t.b + t.c) / 3.0);
    }
  add(cloud(mid, 1.2 * diag, 600, 34));        // scattered over and around the box
  for (int i = 0; i < 40; ++i)                 // far out, some beyond float range
    pts.push_back(mid + std::pow(10.0, 1 + i % 20) * diag * Vec3(1, 0.5 - 0.025 * i, 0.3).normalized());
  std::vector<double> d1, d2;
  hmesh::with_threads(1, [&] { d1 = MeshDistance(m).signed_distance(pts); });
  hmesh::with_threads(2, [&] { d2 = MeshDistance(m).signed_distance(pts); });
  EXPECT_TRUE(hmesh::test::same_bytes(d1, d2));
  const MeshDistance md(m);
  const double up = 0.05 * diag;
  const std::vector<double> du = md.signed_distance(pts, up);
  ASSERT_EQ(du.size(), pts.size());
  int on_surface = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double ref = brute_distance(ts, pts[i]);
    EXPECT_LE(std::fabs(std::fabs(d1[i]) - ref), 1e-7 * diag + 1e-13 * ref) << "point " << i;
    EXPECT_EQ(md.signed_distance(pts[i]), d1[i]) << "point " << i;
    if (ref < 1e-12 * diag) {
      ++on_surface;
      EXPECT_LE(std::fabs(d1[i]), 1e-12 * diag) << "point " << i;
    }
    if (i % 3 == 0 && ref > 1e-5 * diag && ref < 1e3 * diag) {
      EXPECT_EQ(d1[i] < 0, winding(ts, pts[i]) > 0.5) << "point " << i;
    }
    // upper: exact within it, +-upper beyond it (the sign from the rays)
    EXPECT_EQ(md.signed_distance(pts[i], up), du[i]) << "point " << i;
    if (ref < up * (1 - 1e-9)) {
      EXPECT_EQ(du[i], d1[i]) << "point " << i;
    } else if (ref > up * (1 + 1e-9)) {
      EXPECT_EQ(std::fabs(du[i]), up) << "point " << i;
      if (ref < 1e3 * diag) { EXPECT_EQ(du[i] < 0, winding(ts, pts[i]) > 0.5) << "point " << i; }
    }
  }
  EXPECT_GT(on_surface, 10);
}

// Bundles on a mesh of one group (a tetrahedron), of 113 groups (a torus)
// and with a zero-area triangle (the float pass gives it no interior).
// Batches must equal the single-point calls, the brute force and
// themselves at 1 and 2 threads.
void expect_batch_exact(const Manifold& m, const std::vector<Vec3>& pts) {
  const auto ts = triangles(m);
  const double diag = bbox(ts).diag();
  std::vector<double> d1, d2;
  hmesh::with_threads(1, [&] { d1 = MeshDistance(m).signed_distance(pts); });
  hmesh::with_threads(2, [&] { d2 = MeshDistance(m).signed_distance(pts); });
  EXPECT_TRUE(hmesh::test::same_bytes(d1, d2));
  const MeshDistance md(m);
  ASSERT_EQ(d1.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double ref = brute_distance(ts, pts[i]);
    EXPECT_LE(std::fabs(std::fabs(d1[i]) - ref), 1e-7 * diag + 1e-13 * ref) << "point " << i;
    EXPECT_EQ(md.signed_distance(pts[i]), d1[i]) << "point " << i;
  }
}

TEST(Bundles, OneGroupManyGroupsAndAZeroAreaTriangle) {
  {
    const Manifold m = hmesh::shapes::tetrahedron();
    std::vector<Vec3> pts = cloud(Vec3::Zero(), 3.0, 700, 41);
    const std::vector<Vec3> near = cloud(Vec3(0.3, 0.2, 0.1), 0.05, 300, 42);
    pts.insert(pts.end(), near.begin(), near.end());
    expect_batch_exact(m, pts);
  }
  {
    const Manifold m = hmesh::shapes::torus(120, 60, 1.0, 0.3);  // 14.4 k triangles, 113 groups
    std::vector<Vec3> pts;
    for (int c = 0; c < 6; ++c) {  // dense clouds around the tube and one wide scatter
      const double a = 1.1 * c;
      const std::vector<Vec3> k = cloud(Vec3(std::cos(a), std::sin(a), 0.25 * (c % 3 - 1)), 0.4, 80, 50 + c);
      pts.insert(pts.end(), k.begin(), k.end());
    }
    const std::vector<Vec3> w = cloud(Vec3::Zero(), 3.5, 200, 60);
    pts.insert(pts.end(), w.begin(), w.end());
    expect_batch_exact(m, pts);
  }
  {
    // A tetrahedron with edge a-b split at its midpoint m by a zero-area
    // triangle (a, b, m): closed and manifold, one face degenerate.
    const std::vector<Vec3> v = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.5, 0, 0)};
    const std::vector<std::array<int, 3>> f = {{0, 4, 2}, {4, 1, 2}, {0, 1, 4}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
    const Manifold m = Manifold::from_triangles(std::span<const Vec3>(v), std::span<const std::array<int, 3>>(f));
    ASSERT_EQ(m.no_faces(), 6u);
    std::vector<Vec3> pts = cloud(Vec3(0.3, 0.3, 0.3), 2.0, 600, 43);
    const std::vector<Vec3> near = cloud(Vec3(0.5, 0, 0), 0.1, 600, 44);  // around the sliver
    pts.insert(pts.end(), near.begin(), near.end());
    for (int i = 0; i <= 10; ++i) pts.push_back(Vec3(0.1 * i, 0, 0));  // on the split edge
    expect_batch_exact(m, pts);
  }
}

// ------------------------------------------------------------ lazy ray scene
// The triangle BVH for rays is built by the first query that casts one;
// concurrent first queries, and batches started from inside a parallel
// loop, must build it once and agree with a sequential run.
TEST(LazyRayScene, ConcurrentFirstQueriesAgreeWithSequentialOnes) {
  const Manifold m = hmesh::shapes::torus(80, 40);
  std::vector<Vec3> pts, dirs;
  torus_box_rays(3000, 21, pts, dirs);
  const MeshDistance ref(m);
  std::vector<int> in_ref;
  std::vector<std::optional<double>> hit_ref;
  hmesh::with_threads(1, [&] {
    in_ref = ref.ray_inside_test(pts);
    hit_ref = ref.intersect(pts, dirs);
  });
  for (int round = 0; round < 3; ++round) {
    const MeshDistance md(m);
    if (round == 2) (void)md.signed_distance(pts);  // signed distances first: no rays needed
    std::vector<int> in(pts.size());
    std::vector<std::optional<double>> hit(pts.size());
    hmesh::with_threads(2, [&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pts.size(), 16), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          in[i] = md.ray_inside_test(pts[i]);
          hit[i] = md.intersect(pts[i], dirs[i]);
        }
      });
    });
    EXPECT_EQ(in, in_ref) << "round " << round;
    ASSERT_EQ(hit.size(), hit_ref.size());
    for (std::size_t i = 0; i < hit.size(); ++i) {
      ASSERT_EQ(hit[i].has_value(), hit_ref[i].has_value()) << i;
      if (hit[i]) { EXPECT_EQ(*hit[i], *hit_ref[i]) << i; }
    }
  }
  // Batches called from inside a parallel loop on a fresh MeshDistance (the
  // lazy builds run isolated, so a waiting thread cannot re-enter them).
  const MeshDistance md(m);
  std::vector<std::vector<int>> ins(6);
  hmesh::with_threads(2, [&] {
    tbb::parallel_for(std::size_t{0}, ins.size(), [&](std::size_t k) { ins[k] = md.ray_inside_test(pts); });
  });
  for (const auto& v : ins) EXPECT_EQ(v, in_ref);
}

// ------------------------------------------------------------ determinism
TEST(Determinism, OneAndTwoThreadsGiveTheSameBits) {
  const Manifold m = hmesh::shapes::torus(300, 150);
  std::vector<Vec3> pts, dirs;
  torus_box_rays(20000, 5, pts, dirs);
  std::vector<double> d1, d2;
  std::vector<int> i1, i2;
  std::vector<std::optional<double>> h1, h2;
  hmesh::with_threads(1, [&] {
    const MeshDistance md(m);
    d1 = md.signed_distance(pts);
    i1 = md.ray_inside_test(pts);
    h1 = md.intersect(pts, dirs);
  });
  hmesh::with_threads(2, [&] {
    const MeshDistance md(m);
    d2 = md.signed_distance(pts);
    i2 = md.ray_inside_test(pts);
    h2 = md.intersect(pts, dirs);
  });
  EXPECT_TRUE(hmesh::test::same_bytes(d1, d2));
  EXPECT_EQ(i1, i2);
  ASSERT_EQ(h1.size(), h2.size());
  for (std::size_t i = 0; i < h1.size(); ++i) {
    ASSERT_EQ(h1[i].has_value(), h2[i].has_value()) << i;
    if (h1[i]) { EXPECT_EQ(*h1[i], *h2[i]) << i; }
  }
}

}  // namespace
