// remove_caps, remove_needles, close_holes: what they fix, validity on every
// data mesh, closedness, relative thresholds, argument checks, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/repair.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
namespace fs = std::filesystem;

namespace {

// Lengths of the boundary loops.
std::vector<int> hole_sizes(const Manifold& m) {
  std::vector<int> r;
  std::vector<std::uint8_t> seen(m.no_allocated_halfedges(), 0);
  for (HalfEdgeID h0 : m.halfedges()) {
    if (m.face(h0).valid() || seen[h0.index()]) continue;
    int n = 0;
    HalfEdgeID h = h0;
    do {
      seen[h.index()] = 1;
      ++n;
      h = m.next(h);
    } while (h != h0);
    r.push_back(n);
  }
  return r;
}

double largest_angle(const Manifold& m, FaceID f) {
  double worst = 0;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
    const Vec3 a = m.pos(m.source(h)) - m.pos(m.vert(h));
    const Vec3 b = m.pos(m.vert(m.next(h))) - m.pos(m.vert(h));
    worst = std::max(worst, std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
  });
  return worst;
}

// Two triangles a b c and b a d; c lies just above the long edge a-b: a cap.
Manifold cap_pair() {
  return Manifold::from_triangles(std::vector<double>{0, 0, 0, 2, 0, 0, 1, 0.02, 0, 1, -1, 0},
                                  std::vector<int>{0, 1, 2, 1, 0, 3});
}

// A triangle grid with interior vertex 'v' moved next to its neighbour 'w'.
Manifold needle_grid(double gap) {
  Manifold m = shapes::triangle_grid(6, 6);
  // Vertex at (3,3) and its neighbour at (4,3) (grid vertices are on integers).
  VertexID v{}, w{};
  for (VertexID x : m.vertices()) {
    if ((m.pos(x) - Vec3(3, 3, 0)).norm() < 1e-9) v = x;
    if ((m.pos(x) - Vec3(4, 3, 0)).norm() < 1e-9) w = x;
  }
  EXPECT_TRUE(v.valid() && w.valid());
  m.pos(v) = m.pos(w) + Vec3(-gap, 0, 0);
  return m;
}

}  // namespace

TEST(RemoveCaps, FlipsTheLongEdgeOfACap) {
  Manifold m = cap_pair();
  ASSERT_GT(largest_angle(m, FaceID{0}), 2.9);
  EXPECT_EQ(remove_caps(m), 1u);
  ASSERT_TRUE(valid(m));
  EXPECT_FALSE(m.connected(VertexID{0}, VertexID{1}));
  EXPECT_TRUE(m.connected(VertexID{2}, VertexID{3}));
  for (FaceID f : m.faces()) EXPECT_LT(largest_angle(m, f), 2.9);
  // The area of the flat pair is unchanged (the cap vertex moved at most onto
  // the edge, in the plane).
  EXPECT_NEAR(area(m), 0.5 * 2 * 1.02, 0.03);
}

TEST(RemoveCaps, LeavesGoodTrianglesAndBoundaryCapsAlone) {
  Manifold m = shapes::icosphere(2);
  const Manifold before = m;
  EXPECT_EQ(remove_caps(m), 0u);
  EXPECT_TRUE(test::same_arrays(m, before));
  // A lone cap triangle: its long edge is on the boundary, nothing to flip.
  Manifold t = Manifold::from_triangles(std::vector<double>{0, 0, 0, 2, 0, 0, 1, 0.02, 0},
                                        std::vector<int>{0, 1, 2});
  EXPECT_EQ(remove_caps(t), 0u);
  EXPECT_TRUE(valid(t));
}

TEST(RemoveCaps, RejectsBadThreshold) {
  Manifold m = cap_pair();
  EXPECT_THROW(remove_caps(m, 0.0), InvalidArgument);
  EXPECT_THROW(remove_caps(m, 4.0), InvalidArgument);
  EXPECT_THROW(remove_caps(m, std::nan("")), InvalidArgument);
  EXPECT_TRUE(valid(m));
}

TEST(RemoveNeedles, CollapsesTheShortEdge) {
  Manifold m = needle_grid(1e-3);
  const std::size_t nv = m.no_vertices();
  EXPECT_EQ(remove_needles(m), 1u);
  ASSERT_TRUE(valid(m));
  EXPECT_EQ(m.no_vertices(), nv - 1);
  const double limit = 0.05 * average_edge_length(needle_grid(1e-3));
  for (HalfEdgeID h : m.halfedges()) EXPECT_GE(m.edge_length(h), limit);
  // Nothing is short: nothing changes; thresh = 0 collapses nothing.
  Manifold g = shapes::triangle_grid(4, 4), g0 = g;
  EXPECT_EQ(remove_needles(g), 0u);
  EXPECT_TRUE(test::same_arrays(g, g0));
  Manifold n0 = needle_grid(1e-3);
  EXPECT_EQ(remove_needles(n0, 0.0), 0u);
}

TEST(RemoveNeedles, ThresholdIsRelativeToTheAverageEdgeLength) {
  // Scaling the mesh scales the threshold: the same edges go.
  for (double s : {1e-3, 1.0, 1e4}) {
    Manifold m = needle_grid(0.04);
    for (VertexID v : m.vertices()) m.pos(v) *= s;
    EXPECT_EQ(remove_needles(m, 0.05), 1u) << s;
    Manifold k = needle_grid(0.04);
    for (VertexID v : k.vertices()) k.pos(v) *= s;
    EXPECT_EQ(remove_needles(k, 0.02), 0u) << s;  // 0.04 > 0.02 * ~1.1
  }
}

TEST(RemoveNeedles, AveragePositionsMovesToTheMidpoint) {
  Manifold m = needle_grid(0.02);
  remove_needles(m, 0.05, true);
  ASSERT_TRUE(valid(m));
  bool found = false;
  for (VertexID v : m.vertices()) found |= (m.pos(v) - Vec3(3.99, 3, 0)).norm() < 1e-12;
  EXPECT_TRUE(found);
  Manifold k = needle_grid(0.02);
  remove_needles(k, 0.05, false);
  bool kept = false;  // the interior vertex survives where it was
  for (VertexID v : k.vertices()) kept |= (k.pos(v) - Vec3(3.98, 3, 0)).norm() < 1e-12 ||
                                          (k.pos(v) - Vec3(4, 3, 0)).norm() < 1e-12;
  EXPECT_TRUE(kept);
}

TEST(RemoveNeedles, RejectsBadThreshold) {
  Manifold m = needle_grid(1e-3);
  EXPECT_THROW(remove_needles(m, -1.0), InvalidArgument);
  EXPECT_THROW(remove_needles(m, std::nan("")), InvalidArgument);
  EXPECT_THROW(remove_needles(m, INFINITY), InvalidArgument);
  Manifold e;
  EXPECT_EQ(remove_needles(e), 0u);
}

TEST(CloseHoles, FillsHolesBelowMaxSize) {
  Manifold g = shapes::grid(3, 3);  // one hole of 12 edges
  EXPECT_EQ(close_holes(g, 12), 0u);
  EXPECT_FALSE(closed(g));
  EXPECT_EQ(close_holes(g, 13), 1u);
  ASSERT_TRUE(valid(g));
  EXPECT_TRUE(closed(g));
  EXPECT_EQ(g.no_faces(), 10u);
  EXPECT_THROW(close_holes(g, -1), InvalidArgument);
}

TEST(CloseHoles, EveryBoundaryDataMesh) {
  HMESH_REQUIRE_DATA();
  const auto files = test::data_files("meshes/boundary");
  ASSERT_FALSE(files.empty());
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    for (int max_size : {100, 1 << 30}) {
      Manifold m = load(file.string());
      const std::vector<int> before = hole_sizes(m);
      ASSERT_FALSE(before.empty());
      const std::size_t small = std::count_if(before.begin(), before.end(),
                                              [&](int n) { return n < max_size; });
      const std::size_t faces = m.no_faces();
      EXPECT_EQ(close_holes(m, max_size), small);
      ASSERT_TRUE(valid(m));
      EXPECT_EQ(m.no_faces(), faces + small);
      const std::vector<int> after = hole_sizes(m);
      EXPECT_EQ(after.size(), before.size() - small);
      for (int n : after) EXPECT_GE(n, max_size);
      if (max_size == 1 << 30) {
        EXPECT_TRUE(closed(m));
      }
    }
  }
}

TEST(Repair, EveryDataMeshStaysValidAndClosed) {
  HMESH_REQUIRE_DATA();
  const auto files = test::data_files();
  ASSERT_FALSE(files.empty());
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    Manifold m = load(file.string());
    const bool was_closed = closed(m);
    const std::size_t nf = m.no_faces();
    remove_caps(m);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(closed(m), was_closed);
    EXPECT_EQ(m.no_faces(), nf);
    remove_needles(m);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(closed(m), was_closed);
    close_holes(m);
    ASSERT_TRUE(valid(m));
    if (was_closed) {
      EXPECT_TRUE(closed(m));
    }
  }
}

TEST(Repair, SameBytesWithOneAndTwoThreads) {
  // A noisy sphere has caps and needles to work on.
  Manifold base = shapes::icosphere(4);
  for (VertexID v : base.vertices()) {
    const std::uint32_t i = v.index();
    const double t = ((i * 2654435761u) % 1000) / 1000.0;
    base.pos(v) *= 1.0 + 0.02 * (t - 0.5);
  }
  for (VertexID v : base.vertices()) {
    const std::uint32_t i = v.index();
    const HalfEdgeID h = base.out(v);
    const Vec3 a = base.pos(base.vert(h)), b = base.pos(base.vert(base.next(h)));
    if (i % 37 == 0) base.pos(v) = 0.97 * a + 0.03 * base.pos(v);  // a needle
    if (i % 41 == 0) {                                             // a cap
      const Vec3 mid = 0.5 * (a + b);
      base.pos(v) = mid + 0.02 * (base.pos(v) - mid);
    }
  }
  Manifold a = base, b = base;
  std::size_t na = 0, nb = 0;
  with_threads(1, [&] { na = remove_caps(a) + remove_needles(a); });
  with_threads(2, [&] { nb = remove_caps(b) + remove_needles(b); });
  EXPECT_GT(na, 0u);
  EXPECT_EQ(na, nb);
  ASSERT_TRUE(valid(a));
  EXPECT_TRUE(closed(a));
  EXPECT_TRUE(test::same_arrays(a, b));
}
