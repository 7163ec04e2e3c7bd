// The measures' serial fast path (small meshes, one thread) and the fused
// area_and_volume give exactly the bits of the parallel, one-measure versions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <filesystem>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include "../kernel/src/loops.h"
#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "hmesh/io.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A face's vector area, written out as the kernel does: a triangle's from
// its edge vectors at the target of last(f), any other face's by Newell's sum
// from last(f).
Vec3 face_vector_area(const Manifold& m, FaceID f) {
  std::vector<Vec3> p;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { p.push_back(m.pos(m.vert(h))); });
  if (p.size() == 3) return 0.5 * (p[1] - p[0]).cross(p[2] - p[0]);
  Vec3 n = Vec3::Zero();
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { n += m.pos(m.source(h)).cross(m.pos(m.vert(h))); });
  return 0.5 * n;
}

// The area summed by oneTBB's deterministic reduce itself (grain 4096, the
// kernel's), on two threads: what the serial path must reproduce.
double tbb_area(const Manifold& m) {
  using R = tbb::blocked_range<std::size_t>;
  double s = 0;
  with_threads(2, [&] {
    s = tbb::parallel_deterministic_reduce(
        R(0, m.no_allocated_faces(), 4096), 0.0,
        [&](const R& r, double acc) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const FaceID f{static_cast<std::uint32_t>(i)};
            if (m.face_in_use(f)) acc += face_vector_area(m, f).norm();
          }
          return acc;
        },
        [](double a, double b) { return a + b; });
  });
  return s;
}

std::vector<Manifold> meshes() {
  std::vector<Manifold> v;
  for (int k = 0; k <= 6; ++k) v.push_back(shapes::icosphere(k));  // 20 .. 81920 faces
  v.push_back(shapes::torus(97, 61, 1.0, 0.37));                      // 5917 quads
  v.push_back(shapes::triangle_grid(91, 45));                          // 8190 triangles, open
  v.push_back(shapes::triangle_grid(128, 128));                        // 32768, at the threshold
  v.push_back(shapes::grid(3, 2));
  v.push_back(Manifold{});
  Manifold holes = shapes::icosphere(4);  // dead faces in the arrays
  for (std::uint32_t i = 0; i < holes.no_allocated_faces(); i += 7) holes.remove_face(FaceID{i});
  v.push_back(std::move(holes));
  return v;
}

}  // namespace

TEST(MeasuresFast, SerialPathReproducesTbbTree) {
  for (const Manifold& m : meshes()) {
    const double expected = tbb_area(m);
    for (int t : {1, 2}) {
      double a = 0;
      with_threads(t, [&] { a = area(m); });
      EXPECT_TRUE(same_bits(a, expected)) << m.no_faces() << " faces, " << t << " threads: " << a
                                          << " vs " << expected;
    }
  }
}

TEST(MeasuresFast, AreaAndVolumeSameBits) {
  for (const Manifold& m : meshes()) {
    for (int t : {1, 2, 3}) {
      with_threads(t, [&] {
        const auto [a, v] = area_and_volume(m);
        EXPECT_TRUE(same_bits(a, area(m))) << m.no_faces() << " faces, " << t << " threads";
        EXPECT_TRUE(same_bits(v, volume(m))) << m.no_faces() << " faces, " << t << " threads";
      });
    }
  }
  const auto [a, v] = area_and_volume(shapes::cube());
  EXPECT_NEAR(a, 6.0, 1e-12);
  EXPECT_NEAR(v, 1.0, 1e-12);
}

TEST(MeasuresFast, ChecksSameForAnyThreadCount) {
  for (const Manifold& m : meshes()) {
    bool v1 = false, v2 = false, c1 = false, c2 = false;
    std::pair<Vec3, Vec3> b1, b2;
    double e1 = 0, e2 = 0, vol1 = 0, vol2 = 0;
    with_threads(1, [&] { v1 = valid(m); c1 = closed(m); b1 = bbox(m); e1 = average_edge_length(m); vol1 = volume(m); });
    with_threads(2, [&] { v2 = valid(m); c2 = closed(m); b2 = bbox(m); e2 = average_edge_length(m); vol2 = volume(m); });
    EXPECT_EQ(v1, v2);
    EXPECT_EQ(c1, c2);
    EXPECT_EQ(c1, count_boundary_curves(m) == 0);
    EXPECT_EQ(b1, b2);
    EXPECT_TRUE(same_bits(e1, e2));
    EXPECT_TRUE(same_bits(vol1, vol2));
  }
}

TEST(MeasuresFast, ValidDetectsCorruptionOnBothPaths) {
  // icosphere(2) is below the serial threshold, icosphere(6) above it (parallel
  // with two threads, serial with one).
  for (int k : {2, 6}) {
    const Manifold good = shapes::icosphere(k);
    Manifold bad = good;  // next/prev no longer inverse, near the end of the arrays
    const auto last = static_cast<std::uint32_t>(bad.no_allocated_halfedges() - 2);
    bad.link(HalfEdgeID{last}, bad.next(bad.next(HalfEdgeID{last})));
    for (int t : {1, 2}) {
      with_threads(t, [&] {
        EXPECT_TRUE(valid(good)) << k << ", " << t << " threads";
        EXPECT_FALSE(valid(bad)) << k << ", " << t << " threads";
      });
    }
  }
}

// ---------------------------------------------------------------- summarize

namespace {

// summarize(m) against the separate measures, field by field, bit for bit.
void expect_summary_matches(const Manifold& m, const std::string& name) {
  for (int t : {1, 2, 3}) {
    with_threads(t, [&] {
      const MeshSummary s = summarize(m);
      const std::string where = name + ", " + std::to_string(t) + " threads";
      EXPECT_EQ(s.vertices, m.no_vertices()) << where;
      EXPECT_EQ(s.faces, m.no_faces()) << where;
      EXPECT_EQ(s.edges, m.no_edges()) << where;
      EXPECT_EQ(s.halfedges, m.no_halfedges()) << where;
      EXPECT_EQ(s.valid, valid(m)) << where;
      std::size_t used = 0;
      for (VertexID v : m.vertices()) used += m.out(v).valid();
      EXPECT_EQ(s.used_vertices, used) << where;
      const auto [lo, hi] = bbox(m);
      EXPECT_EQ(s.bbox_min, lo) << where;
      EXPECT_EQ(s.bbox_max, hi) << where;
      if (!s.valid) {
        // A broken structure: the walked fields are left at their defaults.
        EXPECT_EQ(s.components, 0u) << where;
        EXPECT_EQ(s.boundary_loops, 0u) << where;
        EXPECT_FALSE(s.closed) << where;
        EXPECT_EQ(s.area, 0.0) << where;
        EXPECT_FALSE(s.volume.has_value()) << where;
        EXPECT_TRUE(s.face_degrees.empty()) << where;
        return;
      }
      EXPECT_EQ(s.components, connected_components(m)) << where;
      EXPECT_EQ(s.boundary_loops, count_boundary_curves(m)) << where;
      EXPECT_EQ(s.closed, closed(m)) << where;
      EXPECT_TRUE(same_bits(s.area, area(m))) << where << ": " << s.area << " vs " << area(m);
      if (closed(m) && m.no_faces() > 0) {
        ASSERT_TRUE(s.volume.has_value()) << where;
        EXPECT_TRUE(same_bits(*s.volume, volume(m))) << where << ": " << *s.volume << " vs " << volume(m);
      } else {
        EXPECT_FALSE(s.volume.has_value()) << where;
      }
      std::vector<std::size_t> degrees;
      for (FaceID f : m.faces()) {
        std::size_t n = 0;
        m.for_each_face_halfedge(f, [&](HalfEdgeID) { ++n; });
        if (n >= degrees.size()) degrees.resize(n + 1, 0);
        ++degrees[n];
      }
      EXPECT_EQ(s.face_degrees, degrees) << where;
    });
  }
}

}  // namespace

TEST(Summarize, MatchesTheSeparateMeasures) {
  for (const auto& c : shapes::all_shapes()) expect_summary_matches(c.make(), c.name);
  int i = 0;
  for (const Manifold& m : meshes()) expect_summary_matches(m, "meshes()[" + std::to_string(i++) + "]");
  // Several components, boundary loops and isolated vertices in one mesh.
  Manifold two = shapes::grid(4, 3);
  const Manifold ball = shapes::icosphere(2);
  for (const auto& c : {shapes::torus(12, 8), shapes::fan(7), shapes::with_isolated_vertex()}) {
    std::vector<Vec3> pts;
    for (FaceID f : c.faces()) {
      pts.clear();
      c.for_each_face_halfedge(f, [&](HalfEdgeID h) { pts.push_back(c.pos(c.vert(h)) + Vec3(9, 0, 0)); });
      two.add_face(pts);
    }
  }
  expect_summary_matches(two, "grid + torus + fan + tetrahedron (add_face)");
  expect_summary_matches(ball, "icosphere(2)");
}

TEST(Summarize, ComponentsAndBoundaryCounts) {
  // Known answers, not only agreement: a torus is one closed component of
  // genus 1, a grid one disk with one boundary loop.
  const MeshSummary t = summarize(shapes::torus(20, 10));
  EXPECT_TRUE(t.valid);
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_TRUE(t.closed);
  ASSERT_EQ(t.face_degrees.size(), 5u);
  EXPECT_EQ(t.face_degrees[4], 200u);
  const MeshSummary g = summarize(shapes::grid(5, 4));
  EXPECT_EQ(g.components, 1u);
  EXPECT_EQ(g.boundary_loops, 1u);
  EXPECT_FALSE(g.closed);
  EXPECT_FALSE(g.volume.has_value());
  EXPECT_DOUBLE_EQ(g.area, 20.0);
  EXPECT_EQ(g.bbox_max, Vec3(5, 4, 0));
  const MeshSummary e = summarize(Manifold{});
  EXPECT_TRUE(e.valid);
  EXPECT_EQ(e.components, 0u);
  EXPECT_EQ(e.area, 0.0);
  EXPECT_TRUE(e.face_degrees.empty());
}

TEST(Summarize, InvalidMeshesFallBackToTheSeparateMeasures) {
  // Each corruption must make valid() false, and summarize() report it with
  // the counts and the box (expect_summary_matches checks the rest stays 0).
  for (int k : {0, 2}) {
    const Manifold good = shapes::icosphere(k);
    {
      Manifold m = good;  // out() of a vertex leaves another vertex
      m.set_out(VertexID{0}, m.out(VertexID{1}));
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "bad out, icosphere " + std::to_string(k));
    }
    {
      Manifold m = good;  // one halfedge claims another face
      m.set_face(HalfEdgeID{0}, FaceID{3});
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "bad face, icosphere " + std::to_string(k));
    }
    {
      Manifold m = good;  // a dead face still referenced by its halfedges
      m.kill_face(FaceID{2});
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "killed face, icosphere " + std::to_string(k));
    }
    {
      Manifold m = good;  // a face's last() on a halfedge of another face
      m.set_last(FaceID{1}, m.last(FaceID{5}));
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "bad last, icosphere " + std::to_string(k));
    }
  }
  Manifold m = shapes::grid(3, 3);  // out() of a boundary vertex not on the boundary
  for (VertexID v : m.vertices()) {
    if (m.valency(v) != 3) continue;
    m.set_out(v, Manifold::opp(m.prev(m.out(v))));
    break;
  }
  ASSERT_FALSE(valid(m));
  expect_summary_matches(m, "interior out() on the boundary");
}

// Corruptions on which the walking measures (area(), connected_components(),
// count_boundary_curves(), a face's halfedge loop) never end or read out of
// range: summarize() is what `hmesh info` reports a broken mesh with, so it
// must return, say invalid and fill only what needs no walk. Small and large
// meshes (serial and parallel passes), 1-3 threads.
TEST(Summarize, BrokenLoopsAndIdsReturnInvalid) {
  for (const Manifold& good : {shapes::icosphere(2), shapes::icosphere(5)}) {
    const std::string size = std::to_string(good.no_vertices()) + " vertices";
    {
      Manifold m = good;  // a face loop runs into another face and never comes back
      const HalfEdgeID h = m.last(FaceID{0});
      m.link(h, m.last(FaceID{7}));
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "next() into another face's loop, " + size);
    }
    {
      Manifold m = good;  // a halfedge's target far out of range
      m.set_vert(m.last(FaceID{3}), VertexID{0x7ffffff0u});
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "vertex id out of range, " + size);
    }
    {
      Manifold m = good;  // a face's last() out of range
      m.set_last(FaceID{4}, HalfEdgeID{0x7ffffff0u});
      ASSERT_FALSE(valid(m));
      expect_summary_matches(m, "last() out of range, " + size);
    }
  }
}

// The serial pass's fan walk checks every link of a halfedge through prev,
// takes a walk without range tests where every prev/vert/face entry is in
// range, and counts boundary halfedges and components in an edge loop. Each
// corruption below breaks one of those conditions; the mesh must come out
// invalid with every other field the separate measures' (a wrong "valid"
// would show up as a mismatch with valid()). The second list breaks the
// face loops or puts ids out of range, on which the walking measures would
// not end: summarize() must still return, with only the unwalked fields.
TEST(Summarize, SerialPassSeesEachCorruption) {
  struct Case {
    std::string name;
    Manifold mesh;
  };
  std::vector<Case> cases, valid_only;
  for (const auto& [what, good] : {std::pair<std::string, Manifold>{"icosphere(2)", shapes::icosphere(2)},
                                   {"triangle grid 9 x 7", shapes::triangle_grid(9, 7)},
                                   {"torus 12 x 8 (quads)", shapes::torus(12, 8)}}) {
    const auto nh = static_cast<std::uint32_t>(good.no_allocated_halfedges());
    const auto nv = static_cast<std::uint32_t>(good.no_allocated_vertices());
    const auto nf = static_cast<std::uint32_t>(good.no_allocated_faces());
    const HalfEdgeID h{nh / 2 + 1};  // some live halfedge, odd
    auto add = [&](std::vector<Case>& to, const std::string& n, auto&& edit) {
      Manifold m = good;
      edit(m);
      to.push_back({n + ", " + what, std::move(m)});
    };
    add(cases, "vertex of a halfedge changed", [&](Manifold& m) { m.set_vert(h, m.vert(m.next(h))); });
    add(cases, "face of one halfedge changed",
        [&](Manifold& m) { m.set_face(h, m.face(m.next(Manifold::opp(h)))); });
    add(cases, "out() out of range", [&](Manifold& m) { m.set_out(m.vert(h), HalfEdgeID{nh + 7}); });
    add(cases, "out() on a halfedge into the vertex", [&](Manifold& m) { m.set_out(m.vert(h), h); });
    add(cases, "edge killed but still linked", [&](Manifold& m) { m.kill_edge(edge_of(h)); });
    add(cases, "vertex killed but still used", [&](Manifold& m) { m.kill_vertex(m.vert(h)); });
    add(cases, "face killed but still used",
        [&](Manifold& m) { m.kill_face(m.face(h).valid() ? m.face(h) : m.face(Manifold::opp(h))); });
    add(cases, "an edge with no face on either side", [&](Manifold& m) {
      m.set_face(h, FaceID{Manifold::kNone});
      m.set_face(Manifold::opp(h), FaceID{Manifold::kNone});
    });
    add(valid_only, "next/prev not inverse", [&](Manifold& m) { m.link(h, m.next(m.next(h))); });
    add(valid_only, "vertex out of range", [&](Manifold& m) { m.set_vert(h, VertexID{nv + 5}); });
    add(valid_only, "face out of range", [&](Manifold& m) { m.set_face(h, FaceID{nf + 5}); });
    add(valid_only, "last() out of range", [&](Manifold& m) { m.set_last(FaceID{3}, HalfEdgeID{nh + 3}); });
    add(valid_only, "a face loop of two halfedges", [&](Manifold& m) { m.link(m.next(h), h); });
  }
  for (const Case& c : cases) {
    ASSERT_FALSE(valid(c.mesh)) << c.name;
    expect_summary_matches(c.mesh, c.name);
  }
  for (const Case& c : valid_only) {
    for (int t : {1, 2}) with_threads(t, [&] { EXPECT_FALSE(valid(c.mesh)) << c.name << ", " << t << " threads"; });
    expect_summary_matches(c.mesh, c.name);
  }
}

// Valid meshes off the common path: dead halfedges whose stale entries are out
// of range (the walk with range tests), a vertex on two holes (its fan has two
// gaps; its faces are joined only through other edges), a double edge (torus
// 2 x 3: each vertex meets one neighbour twice, which valid() rejects),
// triangles between polygons in index order (the face pass pairs triangles
// and must add their terms in face order), and pentagons.
TEST(Summarize, SerialPassOffTheCommonPath) {
  {
    Manifold m = shapes::triangle_grid(6, 5);  // faces at the rim take edges with them
    for (std::uint32_t f : {0u, 1u, 2u, 30u}) ASSERT_TRUE(m.remove_face(FaceID{f}));
    ASSERT_TRUE(valid(m));
    const auto nh = static_cast<std::uint32_t>(m.no_allocated_halfedges());
    bool stale = false;
    for (std::uint32_t i = 0; i < nh; ++i) {
      const HalfEdgeID h{i};
      if (m.halfedge_in_use(h)) continue;
      m.set_vert(h, VertexID{0xfffffff0u});
      m.set_face(h, FaceID{0xfffffff0u});
      stale = true;
    }
    ASSERT_TRUE(stale) << "remove_face left no dead halfedge";
    ASSERT_TRUE(valid(m));
    expect_summary_matches(m, "dead halfedges with out-of-range entries");
  }
  {
    Manifold m = shapes::grid(4, 4);  // quads; remove two that meet at one corner only
    ASSERT_TRUE(m.remove_face(FaceID{5}));   // (1,1)-(2,2)
    ASSERT_TRUE(m.remove_face(FaceID{10}));  // (2,2)-(3,3)
    expect_summary_matches(m, "a vertex on two holes");
  }
  expect_summary_matches(shapes::torus(2, 3), "torus 2 x 3 (double edges)");
  {
    Manifold m;
    std::vector<Vec3> pts;
    for (int i = 0; i < 40; ++i) {
      const int k = 3 + (i % 7 == 2 ? 1 : 0) + (i % 11 == 5 ? 2 : 0);  // mostly triangles
      pts.clear();
      for (int j = 0; j < k; ++j)
        pts.push_back(Vec3(i + std::cos(6.283185307179586 * j / k), 0.3 * i + std::sin(6.283185307179586 * j / k), 0.1 * j * (i % 3)));
      m.add_face(pts);
    }
    ASSERT_TRUE(valid(m));
    expect_summary_matches(m, "triangles between quads and pentagons");
    m.remove_face(FaceID{0});
    m.remove_face(FaceID{17});
    expect_summary_matches(m, "the same with faces removed");
  }
  expect_summary_matches(shapes::single_triangle(), "one triangle");
  expect_summary_matches(shapes::single_quad(), "one quad");
  expect_summary_matches(shapes::bowtie(), "bowtie (repaired)");
  expect_summary_matches(shapes::nonmanifold_edge(), "three triangles on one edge (repaired)");
}

// Meshes above the serial threshold (32768 allocated halfedges): with one
// thread the serial fused pass, with several the parallel one; both must give
// the separate measures' bits.
TEST(Summarize, LargeMeshesTakeTheParallelPass) {
  // KeepParallel: the parallel pass from the kernel's loop threshold on
  // (summarize() alone would keep these sizes serial, kSummarySerialBelow).
  const detail::KeepParallel keep;
  expect_summary_matches(shapes::icosphere(5), "icosphere(5)");
  expect_summary_matches(shapes::torus(200, 110), "torus 200 x 110");
  expect_summary_matches(shapes::triangle_grid(160, 120), "triangle grid 160 x 120");
  // Several components, a vertex of valence 40 (the fan check's sorted
  // path), faces of degree 20 (past the small degree counts), holes and an
  // isolated vertex, in one mesh of more than 32768 halfedges.
  Manifold big = shapes::icosphere(5);
  std::vector<Vec3> pts;
  for (const Manifold& c : {shapes::fan(40), shapes::grid(60, 50), shapes::with_isolated_vertex()}) {
    for (FaceID f : c.faces()) {
      pts.clear();
      c.for_each_face_halfedge(f, [&](HalfEdgeID h) { pts.push_back(c.pos(c.vert(h)) + Vec3(5, 0, 0)); });
      big.add_face(pts);
    }
  }
  for (int k = 0; k < 3; ++k) {
    pts.clear();
    for (int i = 0; i < 20; ++i)
      pts.push_back(Vec3(-5 - 3 * k + std::cos(0.1 * 3.14159265358979 * i), std::sin(0.1 * 3.14159265358979 * i), 0));
    big.add_face(pts);
  }
  big.add_vertex(Vec3(1, 2, 3));
  ASSERT_GT(big.no_allocated_halfedges(), 32768u);
  expect_summary_matches(big, "icosphere(5) + fan(40) + grid + 20-gons + isolated vertices");
  // Corruptions the parallel pass must see (and fall back on).
  const Manifold good = shapes::icosphere(5);
  {
    Manifold m = good;
    m.set_out(VertexID{7}, m.out(VertexID{8}));
    ASSERT_FALSE(valid(m));
    expect_summary_matches(m, "bad out, icosphere(5)");
  }
  {
    Manifold m = good;
    m.set_face(HalfEdgeID{5000}, FaceID{3});
    ASSERT_FALSE(valid(m));
    expect_summary_matches(m, "bad face, icosphere(5)");
  }
  {
    Manifold m = good;
    m.kill_face(FaceID{9000});
    ASSERT_FALSE(valid(m));
    expect_summary_matches(m, "killed face, icosphere(5)");
  }
  {
    Manifold m = good;
    m.set_last(FaceID{100}, m.last(FaceID{20000}));
    ASSERT_FALSE(valid(m));
    expect_summary_matches(m, "bad last, icosphere(5)");
  }
}

// With a NaN coordinate the box depends on the order of the minima; bbox()
// and summarize() build it in one fixed tree, so it is the same bits for any
// thread count and for both.
TEST(Summarize, NanBoxIsTheSameForAnyThreadCount) {
  const detail::KeepParallel keep;  // icosphere(5) through the parallel pass
  for (int n : {2, 5}) {  // serial and parallel sizes
    Manifold m = shapes::icosphere(n);
    m.pos(VertexID{3}) = Vec3(std::numeric_limits<double>::quiet_NaN(), 0.5, -2.0);
    m.pos(VertexID{static_cast<std::uint32_t>(m.no_vertices() - 1)}) = Vec3(-7, std::nan(""), 4);
    std::vector<double> first;
    for (int t : {1, 2, 3}) {
      with_threads(t, [&] {
        const MeshSummary s = summarize(m);
        const auto [lo, hi] = bbox(m);
        const std::vector<double> got = {s.bbox_min.x(), s.bbox_min.y(), s.bbox_min.z(), s.bbox_max.x(),
                                         s.bbox_max.y(), s.bbox_max.z(), lo.x(), lo.y(), lo.z(), hi.x(),
                                         hi.y(), hi.z()};
        for (int i = 0; i < 6; ++i)
          EXPECT_TRUE(same_bits(got[i], got[i + 6])) << "icosphere(" << n << "), " << t << " threads, " << i;
        if (first.empty()) first = got;
        for (std::size_t i = 0; i < got.size(); ++i)
          EXPECT_TRUE(same_bits(got[i], first[i])) << "icosphere(" << n << "), " << t << " threads, " << i;
      });
    }
  }
}

TEST(Summarize, RealMeshes) {
  HMESH_REQUIRE_DATA();
  for (const char* rel : {"meshes/closed/igl-bunny.off", "meshes/closed/pmp-bunny.off"}) {
    const std::string path = test::data_path(rel);
    if (!std::filesystem::exists(path)) continue;
    expect_summary_matches(load(path), rel);
  }
}
