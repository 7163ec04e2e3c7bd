// quadric_simplify's patch phase (parallel/src/simplify_internal.h): no
// collapse reaches across a patch border, results are bit-identical for 1, 2
// and 3 threads on meshes with many patches (closed and with boundaries), a
// mesh of a single patch, and the target count with the phases combined.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include "../parallel/src/simplify_internal.h"
#include "hmesh/measures.h"
#include "hmesh/simplify.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {

std::size_t expected_vertices(std::size_t n, double keep) {
  const double dn = static_cast<double>(n);
  return n - static_cast<std::size_t>(dn - keep * dn);
}

/// An open, curved sheet: a triangle grid with a bump field, so costs differ.
Manifold bumpy_sheet(int nx, int ny) {
  Manifold m = shapes::triangle_grid(nx, ny);
  for (VertexID v : m.vertices()) {
    Vec3& p = m.pos(v);
    p[2] = 0.7 * std::sin(0.37 * p[0]) * std::cos(0.23 * p[1]) + 0.1 * std::sin(1.3 * p[0] + 0.7 * p[1]);
  }
  return m;
}

/// A closed mesh with a varied surface: an icosphere with radial bumps.
Manifold bumpy_sphere(int subdivisions) {
  Manifold m = shapes::icosphere(subdivisions);
  for (VertexID v : m.vertices()) {
    Vec3& p = m.pos(v);
    p *= 1 + 0.15 * std::sin(5 * p[0]) * std::sin(4 * p[1] + 1) * std::cos(3 * p[2]);
  }
  return m;
}

detail::SimplifyOptions patch_only(std::uint32_t shift) {
  detail::SimplifyOptions o;
  o.patch_shift = shift;
  o.pass_shares = {0.9};
  o.level_shares = {};
  o.final_sequential = false;
  o.rounds = false;
  return o;
}

struct Edge {
  std::uint32_t a, b;
  Vec3 pa, pb;
};

/// The edges whose ends lie in different patches, with their positions.
std::vector<Edge> border_edges(const Manifold& m, const std::vector<std::uint32_t>& patch_of) {
  std::vector<Edge> r;
  for (VertexID v : m.vertices())
    m.for_each_outgoing(v, [&](HalfEdgeID h) {
      const VertexID w = m.vert(h);
      if (v.index() < w.index() && patch_of[v.index()] != patch_of[w.index()])
        r.push_back({v.index(), w.index(), m.pos(v), m.pos(w)});
    });
  return r;
}

bool adjacent(const Manifold& m, std::uint32_t a, std::uint32_t b) {
  bool found = false;
  m.for_each_outgoing(VertexID{a}, [&](HalfEdgeID h) { found = found || m.vert(h).index() == b; });
  return found;
}

/// Run the patch phase alone (with `levels` merge levels to the ceiling) and
/// check that every edge across a border of the top level's patches is still
/// there, with both ends alive and unmoved.
void expect_borders_untouched(const Manifold& base, std::uint32_t shift, std::uint32_t levels = 0) {
  Manifold m = base;
  detail::SimplifyStats st;
  st.want_patch_of = true;
  detail::SimplifyOptions o = patch_only(shift);
  o.level_shares.assign(levels, 1.0);
  detail::quadric_simplify_with(m, 0.1, 1e-4, 1, o, &st);
  ASSERT_EQ(st.level_collapses.size(), levels);
  for (std::size_t l : st.level_collapses) EXPECT_GT(l, 0u);
  for (std::uint32_t& p : st.patch_of)
    if (p != Manifold::kNone) p >>= levels;
  ASSERT_TRUE(valid(m));
  ASSERT_EQ(st.patch_of.size(), base.no_allocated_vertices());
  EXPECT_GT(st.patches, 4u);
  std::printf("[ patch phase ] %zu vertices, %zu patches: %zu collapses\n", base.no_vertices(), st.patches,
              st.patch_collapses);
  EXPECT_GT(st.patch_collapses, base.no_vertices() / 5);
  EXPECT_LT(st.patch_collapses, base.no_vertices() - expected_vertices(base.no_vertices(), 0.1) + 1);
  EXPECT_EQ(st.round_collapses, 0u);
  EXPECT_EQ(m.no_vertices(), base.no_vertices() - st.patch_collapses);
  const auto edges = border_edges(base, st.patch_of);
  ASSERT_GT(edges.size(), 10u);
  std::size_t broken = 0;
  for (const Edge& e : edges) {
    const bool ok = m.vertex_in_use(VertexID{e.a}) && m.vertex_in_use(VertexID{e.b}) &&
                    m.pos(VertexID{e.a}) == e.pa && m.pos(VertexID{e.b}) == e.pb && adjacent(m, e.a, e.b);
    if (!ok) ++broken;
  }
  EXPECT_EQ(broken, 0u) << "of " << edges.size() << " border edges";
}

}  // namespace

TEST(SimplifyPatches, BorderEdgesAreNeverCollapsedInThePatchPhaseClosed) {
  expect_borders_untouched(bumpy_sphere(6), 10);  // 40962 vertices, 40 patches
}

TEST(SimplifyPatches, BorderEdgesAreNeverCollapsedInThePatchPhaseOpen) {
  Manifold g = bumpy_sheet(160, 120);  // 19481 vertices
  expect_borders_untouched(g, 11);
}

TEST(SimplifyPatches, MergeLevelsNeverCollapseAcrossTheirOwnBorders) {
  // Patches of 512 ids (80 of them), merged twice: the borders of the
  // 2048-id patches stay, the ones inside them are worked.
  expect_borders_untouched(bumpy_sphere(6), 9, 2);
  Manifold g = bumpy_sheet(160, 120);
  expect_borders_untouched(g, 11, 1);
}

TEST(SimplifyPatches, MergeLevelsWorkTheBordersBelowTheCeiling) {
  // The levels take collapses the patches had to leave (their borders); with
  // the ceiling they take fewer than without it, which lets them go on to
  // (nearly: the top level's borders stay) their share.
  const Manifold base = bumpy_sphere(6);
  std::size_t with_ceiling = 0, without = 0;
  for (const bool ceiling : {true, false}) {
    Manifold m = base;
    detail::SimplifyOptions o = patch_only(9);
    o.level_shares = {0.95, 0.95, 0.95};
    o.level_ceiling = ceiling;
    detail::SimplifyStats st;
    detail::quadric_simplify_with(m, 0.1, 1e-4, 1, o, &st);
    ASSERT_TRUE(valid(m));
    EXPECT_TRUE(closed(m));
    ASSERT_EQ(st.level_collapses.size(), 3u);
    std::size_t levels = 0;
    for (std::size_t l : st.level_collapses) levels += l;
    EXPECT_GT(levels, 0u);
    (ceiling ? with_ceiling : without) = st.patch_collapses;
  }
  const std::size_t work = base.no_vertices() - expected_vertices(base.no_vertices(), 0.1);
  EXPECT_LE(without, static_cast<std::size_t>(0.95 * static_cast<double>(work)));
  EXPECT_GT(without, static_cast<std::size_t>(0.94 * static_cast<double>(work)));
  EXPECT_LT(with_ceiling, without);
}

TEST(SimplifyPatches, PatchPhaseIsIdenticalForOneTwoAndThreeThreads) {
  for (const bool open : {false, true}) {
    const Manifold base = open ? bumpy_sheet(120, 90) : bumpy_sphere(6);
    detail::SimplifyOptions no_levels, levels_to_the_end;
    no_levels.level_shares = {};
    levels_to_the_end.level_shares = {1, 1, 1};
    for (const detail::SimplifyOptions& o :
         {patch_only(10), detail::SimplifyOptions{}, no_levels, levels_to_the_end}) {
      detail::SimplifyOptions opt = o;
      opt.patch_shift = open ? 9 : 10;
      Manifold a = base, b = base, c = base;
      detail::SimplifyStats sa, sb, sc;
      with_threads(1, [&] { detail::quadric_simplify_with(a, 0.1, 1e-4, 1, opt, &sa); });
      with_threads(2, [&] { detail::quadric_simplify_with(b, 0.1, 1e-4, 1, opt, &sb); });
      with_threads(3, [&] { detail::quadric_simplify_with(c, 0.1, 1e-4, 1, opt, &sc); });
      EXPECT_GT(sa.patches, 4u);
      EXPECT_TRUE(test::same_arrays(a, b)) << "open " << open;
      EXPECT_TRUE(test::same_arrays(a, c)) << "open " << open;
      EXPECT_EQ(sa.patch_collapses, sb.patch_collapses);
      EXPECT_EQ(sa.patch_collapses, sc.patch_collapses);
      ASSERT_TRUE(valid(a));
    }
  }
}

TEST(SimplifyPatches, DefaultPatchesAreIdenticalForOneTwoAndThreeThreads) {
  // Three patches of the default size, through the public function.
  const Manifold base = bumpy_sphere(6);
  Manifold a = base, b = base, c = base;
  with_threads(1, [&] { quadric_simplify(a, 0.1); });
  with_threads(2, [&] { quadric_simplify(b, 0.1); });
  with_threads(3, [&] { quadric_simplify(c, 0.1); });
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_TRUE(test::same_arrays(a, c));
  ASSERT_TRUE(valid(a));
  EXPECT_TRUE(closed(a));
  EXPECT_EQ(a.no_vertices(), expected_vertices(base.no_vertices(), 0.1));
}

/// Every raw array, alive flag and live count of a and b the same.
bool same_mesh(const Manifold& a, const Manifold& b) {
  if (!test::same_arrays(a, b) || a.no_vertices() != b.no_vertices() || a.no_edges() != b.no_edges() ||
      a.no_faces() != b.no_faces())
    return false;
  for (std::uint32_t i = 0; i < a.no_allocated_vertices(); ++i)
    if (a.vertex_in_use(VertexID{i}) != b.vertex_in_use(VertexID{i})) return false;
  for (std::uint32_t i = 0; i < a.no_allocated_edges(); ++i)
    if (a.edge_in_use(EdgeID{i}) != b.edge_in_use(EdgeID{i})) return false;
  for (std::uint32_t i = 0; i < a.no_allocated_faces(); ++i)
    if (a.face_in_use(FaceID{i}) != b.face_in_use(FaceID{i})) return false;
  return true;
}

TEST(SimplifyPatches, EdgeListsAndOverlappedWriteBackChangeNothing) {
  // The merge levels' and final pass's edges from the bucketed list of live
  // edges against ring walks, and the write-back beside the final pass
  // against all of it afterwards: identical meshes, for closed and open
  // inputs, with dead elements in the input (a first simplification leaves
  // them), with and without levels, at 1 and 2 threads.
  for (const bool open : {false, true}) {
    Manifold base = open ? bumpy_sheet(120, 90) : bumpy_sphere(6);
    quadric_simplify(base, 0.6);
    ASSERT_LT(base.no_vertices(), base.no_allocated_vertices());
    detail::SimplifyOptions no_levels;
    no_levels.level_shares = {};
    for (detail::SimplifyOptions opt : {detail::SimplifyOptions{}, no_levels}) {
      opt.patch_shift = open ? 9 : 10;
      for (const int threads : {1, 2}) {
        Manifold ref = base;
        detail::SimplifyOptions plain = opt;
        plain.edge_lists = false;
        plain.overlap_write_back = false;
        with_threads(threads, [&] { detail::quadric_simplify_with(ref, 0.2, 1e-4, 1, plain, nullptr); });
        ASSERT_TRUE(valid(ref));
        for (const bool lists : {false, true})
          for (const bool overlap : {false, true}) {
            Manifold m = base;
            detail::SimplifyOptions o = opt;
            o.edge_lists = lists;
            o.overlap_write_back = overlap;
            detail::SimplifyStats st;
            with_threads(threads, [&] { detail::quadric_simplify_with(m, 0.2, 1e-4, 1, o, &st); });
            EXPECT_GT(st.final_collapses, 0u);
            EXPECT_TRUE(same_mesh(m, ref)) << "open " << open << " lists " << lists << " overlap " << overlap
                                           << " threads " << threads;
          }
      }
    }
  }
}

TEST(SimplifyPatches, PhasesTogetherReachTheTargetAndKeepBoundaries) {
  const Manifold base = bumpy_sheet(120, 90);
  // Boundary vertices stay near the outline of [0, 120] x [0, 90] in x, y
  // (the boundary is curved in z, so its planes let it slide a little): no
  // further than the rounds alone let them (plus a small margin).
  auto outline_distance = [](const Manifold& m) {
    double worst = 0;
    for (VertexID v : m.vertices()) {
      if (!m.is_vertex_at_boundary(v)) continue;
      const Vec3 p = m.pos(v);
      worst = std::max(worst, std::min({std::abs(p[0]), std::abs(p[0] - 120), std::abs(p[1]), std::abs(p[1] - 90)}));
    }
    return worst;
  };
  Manifold r = base;
  detail::SimplifyOptions rounds_only;
  rounds_only.patch_phase = false;
  detail::quadric_simplify_with(r, 0.2, 1e-4, 1, rounds_only, nullptr);
  const double d_rounds = outline_distance(r);
  EXPECT_LT(d_rounds, 0.05);
  for (const bool final_sequential : {true, false}) {
    Manifold m = base;
    detail::SimplifyOptions o;
    o.patch_shift = 10;
    o.final_sequential = final_sequential;  // else the rounds finish
    detail::SimplifyStats st;
    detail::quadric_simplify_with(m, 0.2, 1e-4, 1, o, &st);
    ASSERT_TRUE(valid(m));
    EXPECT_EQ(m.no_vertices(), expected_vertices(base.no_vertices(), 0.2));
    EXPECT_GT(st.patch_collapses, 0u);
    if (!final_sequential) {
      EXPECT_GT(st.round_collapses, 0u);
    }
    EXPECT_EQ(count_boundary_curves(m), 1u);
    EXPECT_LT(outline_distance(m), 2 * d_rounds + 0.01) << "rounds alone: " << d_rounds;
  }
}

TEST(SimplifyPatches, SinglePatchMesh) {
  // 2562 vertices: one patch of the default size, i.e. the plain sequential
  // greedy order, and the same for any thread count.
  const Manifold base = bumpy_sphere(4);
  Manifold a = base, b = base;
  detail::SimplifyStats st;
  with_threads(1, [&] { detail::quadric_simplify_with(a, 0.25, 1e-4, 1, {}, &st); });
  with_threads(2, [&] { quadric_simplify(b, 0.25); });
  EXPECT_EQ(st.patches, 1u);
  EXPECT_TRUE(test::same_arrays(a, b));
  ASSERT_TRUE(valid(a));
  EXPECT_TRUE(closed(a));
  EXPECT_EQ(a.no_vertices(), expected_vertices(base.no_vertices(), 0.25));
  EXPECT_EQ(st.patch_collapses, base.no_vertices() - a.no_vertices());
}

TEST(SimplifyPatches, ErrorThresholdStopsThePatchPhase) {
  // A zero error threshold allows only exact (flat) collapses: the curved
  // sphere keeps every vertex, with or without patches.
  const Manifold base = bumpy_sphere(5);
  Manifold m = base;
  detail::SimplifyOptions o;
  o.patch_shift = 9;
  detail::quadric_simplify_with(m, 0.1, 1e-4, 0, o, nullptr);
  ASSERT_TRUE(valid(m));
  EXPECT_EQ(m.no_vertices(), base.no_vertices());
  // A flat sheet: interior collapses cost nothing, so the patches take them,
  // and the sheet stays flat with its area.
  Manifold g = shapes::triangle_grid(120, 90);
  const double a0 = area(g);
  detail::SimplifyStats st;
  detail::quadric_simplify_with(g, 0.1, 1e-4, 0, o, &st);
  ASSERT_TRUE(valid(g));
  EXPECT_GT(st.patch_collapses, 0u);
  EXPECT_LT(g.no_vertices(), 121u * 91u / 2);
  EXPECT_NEAR(area(g), a0, 1e-6);
  for (VertexID v : g.vertices()) EXPECT_NEAR(g.pos(v)[2], 0, 1e-12);
}

TEST(SimplifyPatches, RejectsBadInternalOptions) {
  Manifold m = shapes::icosphere(2);
  detail::SimplifyOptions o;
  o.patch_shift = 0;
  EXPECT_THROW(detail::quadric_simplify_with(m, 0.5, 1e-4, 1, o, nullptr), InvalidArgument);
  o = {};
  o.pass_shares = {0.5, 1.5};
  EXPECT_THROW(detail::quadric_simplify_with(m, 0.5, 1e-4, 1, o, nullptr), InvalidArgument);
  o = {};
  o.level_shares = {0.5, -0.1};
  EXPECT_THROW(detail::quadric_simplify_with(m, 0.5, 1e-4, 1, o, nullptr), InvalidArgument);
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(m.no_vertices(), shapes::icosphere(2).no_vertices());
}
