// from_points: exact predicates (checked against integer arithmetic) and the
// Delaunay property (empty circles) on grids, random points, duplicates and
// collinear runs; counts by Euler's formula; axes; errors; determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "hmesh/delaunay.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {

// Counter-based hash in [0, 1): reproducible "random" numbers.
double hash01(std::uint64_t i, std::uint64_t seed = 1) {
  std::uint64_t x = i * 0x9E3779B97F4A7C15ull + seed * 0xBF58476D1CE4E5B9ull;
  x ^= x >> 31;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 29;
  return static_cast<double>(x >> 11) * 0x1p-53;
}

struct Check {
  std::size_t triangles = 0, boundary_vertices = 0, used_vertices = 0;
};

// Valid mesh; every triangle counter-clockwise in (u, v); no used point strictly
// inside any circumcircle; Euler's count T = 2 n - 2 - b for the used points.
Check check_delaunay(const Manifold& m, const std::vector<std::array<double, 2>>& uv) {
  Check c;
  EXPECT_TRUE(valid(m));
  std::vector<std::uint32_t> used;
  for (VertexID v : m.vertices())
    if (m.out(v).valid()) {
      used.push_back(v.index());
      if (m.is_vertex_at_boundary(v)) ++c.boundary_vertices;
    }
  c.used_vertices = used.size();
  for (FaceID f : m.faces()) {
    ++c.triangles;
    const auto vs = m.circulate_face(f, 'v');
    EXPECT_EQ(vs.size(), 3u);
    const double* a = uv[vs[0]].data();
    const double* b = uv[vs[1]].data();
    const double* d = uv[vs[2]].data();
    EXPECT_GT(orient2d_sign(a, b, d), 0) << "triangle " << f.index() << " is not counter-clockwise";
    for (std::uint32_t v : used) {
      if (v == vs[0] || v == vs[1] || v == vs[2]) continue;
      if (incircle_sign(a, b, d, uv[v].data()) > 0) {
        ADD_FAILURE() << "point " << v << " inside the circumcircle of triangle " << f.index();
        return c;
      }
    }
  }
  if (c.triangles > 0) {
    EXPECT_EQ(c.triangles + 2 + c.boundary_vertices, 2 * c.used_vertices);
  }
  return c;
}

std::vector<std::array<double, 2>> xy(const std::vector<Vec3>& p) {
  std::vector<std::array<double, 2>> r;
  for (const Vec3& q : p) r.push_back({q.x(), q.y()});
  return r;
}

__extension__ typedef __int128 Int128;  // exact reference arithmetic (GCC/Clang)
int sgn(Int128 x) { return x > 0 ? 1 : x < 0 ? -1 : 0; }

}  // namespace

TEST(Predicates, OrientMatchesExactIntegerArithmetic) {
  // Coordinates i * 2^-30 with |i| < 2^50 are exact doubles; the determinant
  // in integers fits in 128 bits. Near-collinear triples stress the filter.
  const double s = 0x1p-30;
  int zeros = 0;
  for (std::uint64_t k = 0; k < 20000; ++k) {
    auto rnd = [&](int j) { return static_cast<std::int64_t>((hash01(4 * k + j) - 0.5) * 0x1p49); };
    const std::int64_t ax = rnd(0), ay = rnd(1), bx = rnd(2), by = rnd(3);
    // c on the line a-b (exactly when t divides), then nudged by -1, 0 or 1.
    const std::int64_t t = static_cast<std::int64_t>(k % 7) - 3;
    const std::int64_t cx = ax + t * ((bx - ax) / 8), cy = ay + t * ((by - ay) / 8) +
                                                         static_cast<std::int64_t>(k % 3) - 1;
    const Int128 det = static_cast<Int128>(ax - cx) * (by - cy) -
                         static_cast<Int128>(ay - cy) * (bx - cx);
    const double a[2] = {ax * s, ay * s}, b[2] = {bx * s, by * s}, c[2] = {cx * s, cy * s};
    ASSERT_EQ(orient2d_sign(a, b, c), sgn(det)) << k;
    ASSERT_EQ(orient2d_sign(b, a, c), -sgn(det)) << k;
    zeros += det == 0;
  }
  EXPECT_GT(zeros, 100);  // exactly collinear cases were exercised
}

TEST(Predicates, InCircleMatchesExactIntegerArithmetic) {
  // |i| < 2^23: the 4th-degree determinant stays below 2^100.
  const double s = 0x1p-20;
  int zeros = 0;
  for (std::uint64_t k = 0; k < 20000; ++k) {
    std::int64_t P[4][2];
    if (k % 2) {  // the corners of an axis-aligned rectangle: exactly cocircular
      const std::int64_t x0 = static_cast<std::int64_t>((hash01(k, 2) - 0.5) * 0x1p22);
      const std::int64_t y0 = static_cast<std::int64_t>((hash01(k, 3) - 0.5) * 0x1p22);
      const std::int64_t w = 1 + static_cast<std::int64_t>(hash01(k, 4) * 0x1p21);
      const std::int64_t h = 1 + static_cast<std::int64_t>(hash01(k, 5) * 0x1p21);
      const std::int64_t nudge = static_cast<std::int64_t>(k % 3) - 1;
      const std::int64_t q[4][2] = {{x0, y0}, {x0 + w, y0}, {x0 + w, y0 + h}, {x0 + nudge, y0 + h}};
      std::copy(&q[0][0], &q[0][0] + 8, &P[0][0]);
    } else {
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 2; ++j)
          P[i][j] = static_cast<std::int64_t>((hash01(8 * k + 2 * i + j, 7) - 0.5) * 0x1p23);
    }
    auto d = [&](int i, int j) { return static_cast<Int128>(P[i][j] - P[3][j]); };
    const Int128 al = d(0, 0) * d(0, 0) + d(0, 1) * d(0, 1);
    const Int128 bl = d(1, 0) * d(1, 0) + d(1, 1) * d(1, 1);
    const Int128 cl = d(2, 0) * d(2, 0) + d(2, 1) * d(2, 1);
    const Int128 det = al * (d(1, 0) * d(2, 1) - d(2, 0) * d(1, 1)) +
                         bl * (d(2, 0) * d(0, 1) - d(0, 0) * d(2, 1)) +
                         cl * (d(0, 0) * d(1, 1) - d(1, 0) * d(0, 1));
    double p[4][2];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 2; ++j) p[i][j] = static_cast<double>(P[i][j]) * s;
    ASSERT_EQ(incircle_sign(p[0], p[1], p[2], p[3]), sgn(det)) << k;
    zeros += det == 0;
  }
  EXPECT_GT(zeros, 1000);
}

TEST(FromPoints, GridIsADelaunayTriangulation) {
  std::vector<Vec3> p;
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 20; ++i) p.emplace_back(i * 0.1, j * 0.1, std::sin(i) * std::cos(j));
  const Manifold m = from_points(p);
  const Check c = check_delaunay(m, xy(p));
  EXPECT_EQ(c.triangles, 2u * 19 * 19);
  EXPECT_EQ(c.used_vertices, 400u);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_EQ(m.pos(VertexID{static_cast<std::uint32_t>(i)}), p[i]);
}

TEST(FromPoints, RandomPoints) {
  std::vector<Vec3> p;
  for (std::uint64_t i = 0; i < 3000; ++i) p.emplace_back(hash01(3 * i), hash01(3 * i + 1), hash01(3 * i + 2));
  const Manifold m = from_points(p);
  const Check c = check_delaunay(m, xy(p));
  EXPECT_EQ(c.used_vertices, 3000u);
  EXPECT_GT(c.triangles, 5900u);
  // Every face normal points up (+z = x cross y).
  for (FaceID f : m.faces()) EXPECT_GT(m.face_normal(f).z(), -1.0);
}

TEST(FromPoints, DuplicatesStayIsolated) {
  std::vector<Vec3> p;
  for (std::uint64_t i = 0; i < 500; ++i) p.emplace_back(hash01(2 * i, 3), hash01(2 * i + 1, 3), 0);
  for (std::uint64_t i = 0; i < 500; i += 7) p.push_back(p[i] + Vec3(0, 0, 1));  // same projection
  p.push_back(p[3]);                                                            // exact copy
  const Manifold m = from_points(p);
  const Check c = check_delaunay(m, xy(p));
  EXPECT_EQ(c.used_vertices, 500u);
  for (std::size_t i = 500; i < p.size(); ++i)
    EXPECT_FALSE(m.out(VertexID{static_cast<std::uint32_t>(i)}).valid()) << i;
  EXPECT_EQ(m.no_vertices(), p.size());
}

TEST(FromPoints, CollinearRuns) {
  // All exactly on one line (dyadic coordinates): no triangles.
  std::vector<Vec3> line;
  for (int i = 0; i < 50; ++i) line.emplace_back(0.125 * i, 0.375 * i, 0);
  const Manifold l = from_points(line);
  EXPECT_TRUE(valid(l));
  EXPECT_EQ(l.no_faces(), 0u);
  // A square with many points on its sides and on its diagonal, and a random
  // sprinkle inside: hull edges and inner runs are collinear.
  std::vector<Vec3> p;
  for (int i = 0; i <= 40; ++i) {
    const double t = i / 40.0;
    p.emplace_back(t, 0, 0);
    p.emplace_back(t, 1, 0);
    p.emplace_back(0, t, 0);
    p.emplace_back(1, t, 0);
    p.emplace_back(t, t, 0);
    p.emplace_back(t, 0.5, 0);
  }
  for (std::uint64_t i = 0; i < 300; ++i) p.emplace_back(hash01(2 * i, 9), hash01(2 * i + 1, 9), 0);
  const Manifold m = from_points(p);
  const Check c = check_delaunay(m, xy(p));
  EXPECT_GT(c.triangles, 0u);
  // The triangles tile the unit square.
  EXPECT_NEAR(area(m), 1.0, 1e-12);
  // Three points: one triangle; two or fewer: none.
  EXPECT_EQ(from_points(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}).no_faces(), 1u);
  EXPECT_EQ(from_points(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}}).no_faces(), 0u);
  EXPECT_EQ(from_points(std::vector<Vec3>{}).no_vertices(), 0u);
}

TEST(FromPoints, AxesChooseThePlane) {
  // A height field over the y-z plane: xaxis = y, yaxis = z.
  std::vector<Vec3> p;
  for (std::uint64_t i = 0; i < 400; ++i) p.emplace_back(0.1 * hash01(i, 5), hash01(2 * i, 6), hash01(2 * i + 1, 6));
  const Manifold m = from_points(p, Vec3(0, 1, 0), Vec3(0, 0, 1));
  std::vector<std::array<double, 2>> uv;
  for (const Vec3& q : p) uv.push_back({q.y(), q.z()});
  check_delaunay(m, uv);
  for (FaceID f : m.faces()) {
    Vec3 s = Vec3::Zero();
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) { s += m.pos(m.source(h)).cross(m.pos(m.vert(h))); });
    EXPECT_GT(s.x(), 0);  // along y cross z
  }
  // The flat form agrees with the Vec3 form.
  std::vector<double> flat;
  for (const Vec3& q : p) flat.insert(flat.end(), {q.x(), q.y(), q.z()});
  EXPECT_TRUE(test::same_arrays(from_points(std::span<const double>(flat), Vec3(0, 1, 0), Vec3(0, 0, 1)), m));
}

TEST(FromPoints, BadInput) {
  std::vector<Vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_THROW(from_points(p, Vec3(1, 0, 0), Vec3(2, 0, 0)), InvalidArgument);
  EXPECT_THROW(from_points(p, Vec3(0, 0, 0), Vec3(0, 1, 0)), InvalidArgument);
  EXPECT_THROW(from_points(p, Vec3(NAN, 0, 0), Vec3(0, 1, 0)), InvalidArgument);
  p.emplace_back(0, NAN, 0);
  EXPECT_THROW(from_points(p), InvalidArgument);
  EXPECT_THROW(from_points(std::vector<double>{0, 0, 0, 1}), InvalidArgument);
}

TEST(FromPoints, SameBytesWithOneAndTwoThreads) {
  std::vector<Vec3> p;
  for (std::uint64_t i = 0; i < 20000; ++i) p.emplace_back(hash01(2 * i, 11), hash01(2 * i + 1, 11), 0);
  Manifold a, b;
  with_threads(1, [&] { a = from_points(p); });
  with_threads(2, [&] { b = from_points(p); });
  EXPECT_TRUE(valid(a));
  EXPECT_TRUE(test::same_arrays(a, b));
}

TEST(FromPoints, VerticesOfEveryDataMesh) {
  HMESH_REQUIRE_DATA();
  const std::vector<std::filesystem::path> files = test::data_files();
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    const Manifold src = load(file.string());
    std::vector<Vec3> p;
    for (VertexID v : src.vertices()) p.push_back(src.pos(v));
    const Manifold m = from_points(p);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(m.no_vertices(), p.size());
    // The full empty-circle check is quadratic: small meshes only.
    if (p.size() <= 3000) check_delaunay(m, xy(p));
  }
}
