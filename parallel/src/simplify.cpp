// Quadric simplification (refine_edges is in refine.cpp).
//
// quadric_simplify runs on a Morton-renumbered copy of the mesh (see the end
// of this comment) in three phases (Simplifier::patch_phase):
//  a. patches of 2^14 consecutive vertex ids, in parallel, each with its own
//     heap and the classic greedy loop, taking only collapses whose
//     whole region lies in the patch, in stages up to a common cost limit,
//     to 93% of the collapses asked for;
//  b. merge levels: patches of 2^15, 2^16, ... ids (two of the level below
//     each, so the border between them is now inside), again in parallel,
//     with one stage whose limit is the largest of phase a (the ceiling):
//     they bring the borders to the cost the insides reached, up to 98% of
//     the collapses; a level that would be one patch is left out;
//  c. the whole mesh as a single patch, sequentially, for the rest: the
//     mesh-wide choice of the last, most expensive collapses (done in
//     patches, it gave clearly larger Hausdorff distances).
// Without the ceiling a level (like a second pass on shifted patches) makes
// part of that last choice inside its patches, under per-patch caps, and the
// Hausdorff distance grows (0.264 -> 0.325 on the armadillo Loop1).
// Phase b replaced the rounds below as the finish: starting from the dense
// borders, the rounds' approximation of the greedy order left a noticeably
// larger Hausdorff distance than the exact greedy order does. The rounds
// remain (SimplifyOptions in simplify_internal.h switches between them) and
// are tested.
//
// Round structure (see simplify.h for the contract):
//  1. every live vertex v holds best[v], the smallest key (cost, edge id) of
//     its incident edges that are not blocked: its proposal; m1[v] is the
//     smallest proposal in v's closed ring, and v leads if best[v] == m1[v];
//  2. a leader's proposal e = (v, w) goes on if m1[w] is not smaller either;
//     these write their key into a per-vertex minimum over their region R(e)
//     (the end points and every corner of a face around them) and are kept
//     only if they are the minimum everywhere in R(e);
//  3. the kept collapses have disjoint regions, so each can be checked (link
//     condition, face turning) and applied by one thread without locks: every
//     face a collapse rewrites has all its corners in its region, and every
//     face it reads contains a vertex of its region. The costs and proposals
//     next to a collapse are refreshed by the same thread right after it;
//  4. elements are marked dead afterwards in one sequential sweep (the live
//     counters are plain integers), then the ring minima and leaders around
//     the changed proposals are refreshed.
// A checked proposal that fails is blocked until a collapse next to one of
// its end points changes the neighbourhood. Every step is a function of the
// mesh alone, never of the schedule, hence bit-identical for any thread count.
// Step 1 is the leader scan: it lowers the region minima and records each
// proposal's region, so that step 2 reads the minima of the recorded vertices
// instead of walking the region again; steps 2 and 3 then run as one pass
// (test, check and apply each proposal in one go) except in the last round,
// which applies only the cheapest still needed.
//
// The rounds are bound by the latency of dependent loads (ring walks), so
// they run on a copy of the mesh whose vertices follow a Morton curve and
// whose edges and faces follow their smallest vertex; the copy is written
// back through the inverse maps at the end (Renumbering, write_back).
#include "hmesh/simplify.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_group.h>

#include "../../kernel/src/loops.h"
#include "flip_rounds.h"
#include "manifold_access.h"
#include "quadric_place.h"
#include "huge_pages.h"
#include "hmesh/errors.h"
#include "simplify_internal.h"

namespace hmesh {
namespace {

using detail::kNoKey;
constexpr std::uint32_t kNone = Manifold::kNone;
constexpr double kBoundaryWeight = 10.0;

using detail::Placement;
using detail::Quadric;
using detail::place;

/// 2 x the vector area of face f, with the corners v0 and v1 moved to x when
/// `moved` (Newell's formula about the first corner).
Vec3 face_area_vector(const Manifold& m, FaceID f, VertexID v0, VertexID v1, const Vec3& x,
                      bool moved) {
  auto p = [&](VertexID v) -> Vec3 { return moved && (v == v0 || v == v1) ? x : m.pos(v); };
  const HalfEdgeID h0 = m.last(f);
  const Vec3 o = p(m.vert(h0));
  Vec3 s = Vec3::Zero();
  HalfEdgeID h = m.next(h0);
  Vec3 prev = p(m.vert(h)) - o;
  for (h = m.next(h); h != h0; h = m.next(h)) {
    const Vec3 cur = p(m.vert(h)) - o;
    s += prev.cross(cur);
    prev = cur;
  }
  return s;
}

/// face_area_vector(m, f, ., ., ., false) for a triangle: the same operations
/// in the same order (about the corner at last(f)), so the same bits.
inline Vec3 triangle_area_vector(const Manifold& m, FaceID f) {
  const HalfEdgeID h0 = m.last(f), h1 = m.next(h0), h2 = m.next(h1);
  const Vec3 o = m.pos(m.vert(h0));
  Vec3 s = Vec3::Zero();
  s += (m.pos(m.vert(h1)) - o).cross(m.pos(m.vert(h2)) - o);
  return s;
}

bool is_triangle(const Manifold& m, HalfEdgeID h) { return m.next(m.next(m.next(h))) == h; }

bool on_hole(const Manifold& m, VertexID v) {
  const HalfEdgeID h = m.out(v);
  return h.valid() && !m.face(h).valid();
}

int valency(const Manifold& m, VertexID v) {
  int n = 0;
  m.for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
  return n;
}

/// Does nothing with the halfedges can_collapse walks.
struct NoVisit {
  void operator()(HalfEdgeID) const {}
};

/// The kernel's precond_collapse_edge (same seven tests, same answers) on
/// small stack arrays; very high valencies go to the kernel's version.
/// `visit` sees every outgoing halfedge of both end points first (the
/// patch loop starts loading what the collapse will need there).
template <class Visit = NoVisit>
bool can_collapse(const Manifold& m, HalfEdgeID h, Visit&& visit = {}) {
  constexpr int K = 48;
  const HalfEdgeID ho = Manifold::opp(h);
  const VertexID v0 = m.source(h), v1 = m.vert(h);
  std::array<std::uint32_t, K> ring0, ring1, faces0, faces1;
  int n0 = 0, n1 = 0, nf0 = 0, nf1 = 0;
  bool overflow = false;
  m.for_each_outgoing(v0, [&](HalfEdgeID x) {
    visit(x);
    if (n0 == K) {
      overflow = true;
      return;
    }
    ring0[n0++] = m.vert(x).index();
    if (x != h) faces0[nf0++] = m.face(x).index();
  });
  m.for_each_outgoing(v1, [&](HalfEdgeID x) {
    visit(x);
    if (n1 == K) {
      overflow = true;
      return;
    }
    ring1[n1++] = m.vert(x).index();
    if (x != ho) faces1[nf1++] = m.face(x).index();
  });
  if (overflow) return m.precond_collapse_edge(h);
  // 7: a face (or hole) in both fans other than the edge's own.
  for (int i = 0; i < nf0; ++i)
    for (int j = 0; j < nf1; ++j)
      if (faces0[i] == faces1[j]) return false;
  // 2, 5: the apex of a triangle on the edge keeps at least two edges.
  const bool tri0 = is_triangle(m, h), tri1 = is_triangle(m, ho);
  std::uint32_t apex0 = kNone, apex1 = kNone;
  if (tri0) {
    apex0 = m.vert(m.next(h)).index();
    if (valency(m, VertexID{apex0}) < 3) return false;
  }
  if (tri1) {
    apex1 = m.vert(m.next(ho)).index();
    if (valency(m, VertexID{apex1}) < 3) return false;
  }
  if (tri0 && tri1 && apex0 == apex1) return false;
  // 3: no other common neighbour.
  for (int i = 0; i < n0; ++i) {
    const std::uint32_t r = ring0[i];
    if ((tri0 && r == apex0) || (tri1 && r == apex1)) continue;
    for (int j = 0; j < n1; ++j)
      if (ring1[j] == r) return false;
  }
  // 4: tetrahedron.
  if (tri0 && tri1 && n0 == 3 && n1 == 3) return false;
  // 6: do not merge holes.
  if (on_hole(m, v0) && on_hole(m, v1) && m.face(h).valid() && m.face(ho).valid()) return false;
  return true;
}

/// can_collapse, and besides (a rule of ours, not the kernel's): a hole of
/// three edges is not closed by collapsing one of them, so boundaries stay.
template <class Visit = NoVisit>
bool can_simplify(const Manifold& m, HalfEdgeID h, Visit&& visit = {}) {
  const HalfEdgeID ho = Manifold::opp(h);
  if (!m.face(h).valid() && is_triangle(m, h)) return false;
  if (!m.face(ho).valid() && is_triangle(m, ho)) return false;
  return can_collapse(m, h, visit);
}

/// No face around v0 or v1 turns by 90 degrees or more, or loses its area,
/// when both move to x (faces that vanish, the triangles on the edge, skipped;
/// faces already without area are not judged).
bool keeps_orientation(const Manifold& m, HalfEdgeID h, const Vec3& x) {
  const VertexID v0 = m.source(h), v1 = m.vert(h);
  const FaceID fa = is_triangle(m, h) ? m.face(h) : InvalidFaceID;
  const FaceID fb = is_triangle(m, Manifold::opp(h)) ? m.face(Manifold::opp(h)) : InvalidFaceID;
  bool ok = true;
  auto check = [&](HalfEdgeID y) {
    const FaceID f = m.face(y);
    if (!ok || !f.valid() || f == fa || f == fb) return;
    const HalfEdgeID yn = m.next(y), ynn = m.next(yn);
    if (m.next(ynn) == y) {
      // Triangle (source(y), vert(y), vert(yn)): straight from its corners.
      const VertexID c[3] = {m.vert(ynn), m.vert(y), m.vert(yn)};
      Vec3 p[3], q[3];
      for (int i = 0; i < 3; ++i) {
        p[i] = m.pos(c[i]);
        q[i] = c[i] == v0 || c[i] == v1 ? x : p[i];
      }
      const Vec3 before = (p[1] - p[0]).cross(p[2] - p[0]);
      if (before.squaredNorm() == 0) return;
      if (!((q[1] - q[0]).cross(q[2] - q[0]).dot(before) > 0)) ok = false;
      return;
    }
    const Vec3 before = face_area_vector(m, f, v0, v1, x, false);
    if (before.squaredNorm() == 0) return;
    const Vec3 after = face_area_vector(m, f, v0, v1, x, true);
    if (!(after.dot(before) > 0)) ok = false;
  };
  m.for_each_outgoing(v0, check);
  m.for_each_outgoing(v1, check);
  return ok;
}

/// Visit every vertex of the region of a collapse of v0-v1: both end points,
/// their neighbours, and all corners of the faces around them (repeats allowed).
template <class F>
void for_region(const Manifold& m, VertexID v0, VertexID v1, bool all_triangles, F&& f) {
  for (VertexID v : {v0, v1}) {
    f(v.index());
    m.for_each_outgoing(v, [&](HalfEdgeID h) {
      f(m.vert(h).index());
      if (!all_triangles && m.face(h).valid() && !is_triangle(m, h))
        for (HalfEdgeID x = m.next(h); x != h; x = m.next(x)) f(m.vert(x).index());
    });
  }
}

/// What one collapse kills (applied in the sequential sweep).
struct Kills {
  std::uint32_t v = kNone;
  std::array<std::uint32_t, 3> e{kNone, kNone, kNone};
  std::array<std::uint32_t, 2> f{kNone, kNone};
  int ne = 0, nf = 0;
  bool has_edge(std::uint32_t e0) const {
    for (int i = 0; i < ne; ++i)
      if (e[i] == e0) return true;
    return false;
  }
  bool edge_killed(HalfEdgeID h) const { return has_edge(h.index() >> 1); }
};

/// The kernel's replace_in_loop / remove_if_two_gon, with the kills recorded.
void replace_in_loop(Manifold& m, HalfEdgeID keep, HalfEdgeID gone) {
  const HalfEdgeID p = m.prev(gone), n = m.next(gone);
  const FaceID f = m.face(gone);
  m.link(p, keep);
  m.link(keep, n);
  m.set_face(keep, f);
  if (f.valid() && m.last(f) == gone) m.set_last(f, keep);
}

void remove_if_two_gon(Manifold& m, HalfEdgeID h, Kills& k) {
  const HalfEdgeID n = m.next(h);
  if (m.next(n) != h) return;
  const FaceID f = m.face(h);
  const VertexID a = m.source(h), b = m.vert(h);
  replace_in_loop(m, h, Manifold::opp(n));
  if (f.valid()) k.f[k.nf++] = f.index();
  k.e[k.ne++] = n.index() >> 1;
  m.set_out(a, h);
  m.set_out(b, Manifold::opp(h));
}

/// The kernel's collapse_edge (removes source(h), keeps vert(h) at x), with
/// the element kills deferred into k. On a mesh without holes (`closed`) no
/// vertex has a boundary halfedge to point at, so the fix_out walks are skipped.
void collapse(Manifold& m, HalfEdgeID h, const Vec3& x, bool closed, Kills& k) {
  const HalfEdgeID ho = Manifold::opp(h);
  const VertexID v0 = m.source(h), v1 = m.vert(h);
  const HalfEdgeID hn = m.next(h), hp = m.prev(h), hon = m.next(ho), hop = m.prev(ho);
  const FaceID f = m.face(h), fo = m.face(ho);
  m.pos(v1) = x;
  // Every halfedge into v0 now goes into v1 (the walk uses prev and opp,
  // which this does not change).
  m.for_each_outgoing(v0, [&](HalfEdgeID y) { m.set_vert(Manifold::opp(y), v1); });
  m.link(hp, hn);
  if (f.valid() && m.last(f) == h) m.set_last(f, hn);
  m.link(hop, hon);
  if (fo.valid() && m.last(fo) == ho) m.set_last(fo, hon);
  m.set_out(v0, HalfEdgeID{});
  k.v = v0.index();
  k.e[k.ne++] = h.index() >> 1;
  m.set_out(v1, hn);
  const VertexID a0 = m.vert(hn), a1 = m.vert(hon);
  remove_if_two_gon(m, hn, k);
  if (!k.edge_killed(hon)) remove_if_two_gon(m, hon, k);
  m.set_out(v1, !k.edge_killed(hn) ? hn : hon);
  if (closed) return;
  m.fix_out(v1);
  m.fix_out(a0);
  m.fix_out(a1);
}

/// A min-heap of edge keys (cost, then edge id) with at most one entry per
/// edge and four children per node; slot[e] is edge e's place in it (kNone
/// when it has none), so a key is changed or removed where it is instead of
/// being pushed again and skipped later as stale. Keys are distinct (each
/// holds its edge id), so pops come in key order as from any min-heap.
struct EdgeHeap {
  std::vector<std::uint64_t>& h;
  std::uint32_t* slot;

  static std::uint32_t edge_of(std::uint64_t k) { return static_cast<std::uint32_t>(k); }
  bool empty() const { return h.empty(); }
  void put(std::size_t i, std::uint64_t k) {
    h[i] = k;
    slot[edge_of(k)] = static_cast<std::uint32_t>(i);
  }
  void up(std::size_t i, std::uint64_t k) {
    while (i > 0) {
      const std::size_t p = (i - 1) / 4;
      if (!(k < h[p])) break;
      put(i, h[p]);
      i = p;
    }
    put(i, k);
  }
  void down(std::size_t i, std::uint64_t k) {
    const std::size_t n = h.size();
    for (;;) {
      const std::size_t c = 4 * i + 1;
      if (c >= n) break;
      const std::size_t end = std::min(c + 4, n);
      std::size_t best = c;
      std::uint64_t bk = h[c];
      for (std::size_t j = c + 1; j < end; ++j)
        if (h[j] < bk) {
          bk = h[j];
          best = j;
        }
      if (!(bk < k)) break;
      put(i, bk);
      i = best;
    }
    put(i, k);
  }
  /// Heap order over the keys already in h (one per edge).
  void build() {
    if (h.size() >= 2)
      for (std::size_t i = (h.size() - 2) / 4 + 1; i-- > 0;) down(i, h[i]);
    for (std::size_t i = 0; i < h.size(); ++i) slot[edge_of(h[i])] = static_cast<std::uint32_t>(i);
  }
  /// Edge e's key becomes k (inserted if e has none).
  void set(std::uint32_t e, std::uint64_t k) {
    const std::uint32_t i = slot[e];
    if (i == kNone) {
      h.push_back(k);
      up(h.size() - 1, k);
    } else if (k < h[i]) {
      up(i, k);
    } else {
      down(i, k);
    }
  }
  void erase(std::uint32_t e) {
    const std::uint32_t i = slot[e];
    if (i == kNone) return;
    slot[e] = kNone;
    const std::uint64_t gone = h[i], last = h.back();
    h.pop_back();
    if (i == h.size()) return;
    if (last < gone) up(i, last);
    else down(i, last);
  }
  std::uint64_t pop() {
    const std::uint64_t top = h.front();
    erase(edge_of(top));
    return top;
  }
  /// Empty the heap, clearing the slots it used.
  void clear() {
    for (std::uint64_t k : h) slot[edge_of(k)] = kNone;
    h.clear();
  }
};

struct Simplifier {
  Manifold& m;
  double singular_thresh;
  double limit2;  // (error_thresh x radius)^2 on cost / weight
  std::vector<Quadric> q;
  std::vector<std::uint64_t> ekey, best, m1, vmin;
  std::vector<std::uint8_t> blocked, mdirty, ldirty, lead, hasblk;  // hasblk: may have a blocked edge
  std::vector<std::uint8_t> known;  // patch phase: ekey[e] is current
  std::vector<std::uint8_t> frozen;  // patch phase: the vertex has a neighbour in another patch
  std::vector<std::uint32_t> hslot;  // patch phase: the edge's place in its patch's heap (EdgeHeap)
  // Merge levels and final pass: the live edges in id order (dead ones are
  // dropped at each use), once the first such call made it.
  std::vector<std::uint32_t> live_edges;
  bool have_live_edges = false;
  // The patches frozen[] was last worked out for (shift 0: none, or one patch).
  std::uint32_t frozen_shift = 0, frozen_offset = 0;
  bool all_tri = true, closed = false;  // set by prepare()
  bool edge_lists = true;               // SimplifyOptions::edge_lists
  std::array<std::size_t, 4> counts{};   // patch phase: pops, stale, outside, failed
  std::size_t rounds = 0;               // rounds run() ran

  std::uint64_t edge_key(std::uint32_t e) const {
    const HalfEdgeID h{2 * e};
    const VertexID v1 = m.vert(h), v0 = m.source(h);
    const Quadric qq = q[v0.index()] + q[v1.index()];
    const Placement p = place(qq, m.pos(v0), m.pos(v1), singular_thresh);
    if (p.err > limit2 * qq.weight()) return kNoKey;
    return detail::make_key(p.err, e);
  }
  /// Start loading vertex v's quadric (it spans two cache lines).
  void prefetch_quadric(std::uint32_t v) const {
    const char* p = reinterpret_cast<const char*>(q.data() + v);
    __builtin_prefetch(p);
    __builtin_prefetch(p + sizeof(Quadric) - 1);
  }
  /// Start loading what the next pops of a patch loop will need, two deep:
  /// the next top's end points (the vertex, position and quadric lines,
  /// reached through its halfedges, asked for one pop earlier) and the
  /// halfedges and key of the smallest key below it. Where the data lies
  /// scattered (the final pass, after most vertices died) every pop would
  /// otherwise wait on these loads one after the other. Only loads: the
  /// order of the work is unchanged.
  void look_ahead(const EdgeHeap& heap) const {
    const std::vector<std::uint64_t>& hv = heap.h;
    if (hv.empty()) return;
    const std::uint32_t t1 = EdgeHeap::edge_of(hv[0]);
    for (std::uint32_t s = 0; s < 2; ++s) {
      const std::uint32_t v = m.vert(HalfEdgeID{2 * t1 + s}).index();
      __builtin_prefetch(m.out_array().data() + v);
      __builtin_prefetch(&m.pos(VertexID{v}));
      prefetch_quadric(v);
    }
    if (hv.size() < 2) return;
    const std::size_t end = std::min<std::size_t>(hv.size(), 5);
    std::uint64_t k2 = hv[1];
    for (std::size_t j = 2; j < end; ++j) k2 = std::min(k2, hv[j]);
    const std::uint32_t t2 = EdgeHeap::edge_of(k2);
    __builtin_prefetch(m.vert_array().data() + 2 * t2);
    __builtin_prefetch(m.next_array().data() + 2 * t2);
    __builtin_prefetch(m.prev_array().data() + 2 * t2);
    __builtin_prefetch(m.face_array().data() + 2 * t2);
    __builtin_prefetch(&ekey[t2]);
  }
  std::uint64_t vertex_best(std::uint32_t v) const {
    std::uint64_t b = kNoKey;
    m.for_each_outgoing(VertexID{v}, [&](HalfEdgeID h) {
      const std::uint32_t e = h.index() >> 1;
      if (!blocked[e]) b = std::min(b, ekey[e]);
    });
    return b;
  }

  void init_quadrics() {
    const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
    q.clear();
    detail::resize_huge(q, nv);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 2048),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
                        for (std::uint32_t i = r.begin(); i != r.end(); ++i) {
                          const VertexID v{i};
                          if (!m.vertex_in_use(v)) continue;
                          Quadric& qv = q[i];
                          m.for_each_outgoing(v, [&](HalfEdgeID h) {
                            const FaceID f = m.face(h);
                            if (f.valid()) {
                              const Vec3 s = all_tri ? triangle_area_vector(m, f)
                                                     : face_area_vector(m, f, v, v, Vec3::Zero(), false);
                              const double len = s.norm();
                              if (len > 0) {
                                const Vec3 n = s / len;
                                qv.add_plane(n, -n.dot(m.pos(v)), 0.5 * len);
                              }
                            }
                            // Boundary edges at v: a plane through the edge,
                            // at right angles to its face.
                            if (closed) return;
                            const HalfEdgeID hb = f.valid() ? Manifold::opp(h) : h;
                            const FaceID fi = m.face(Manifold::opp(hb));
                            if (!m.face(hb).valid() && fi.valid()) {
                              const Vec3 d = m.pos(m.vert(hb)) - m.pos(m.source(hb));
                              const Vec3 s = face_area_vector(m, fi, v, v, Vec3::Zero(), false);
                              Vec3 nb = d.cross(s);
                              const double l = nb.norm();
                              if (l > 0) {
                                nb /= l;
                                qv.add_plane(nb, -nb.dot(m.pos(v)), kBoundaryWeight * d.squaredNorm());
                              }
                            }
                          });
                        }
                      });
  }

  /// Run until `work` collapses are done or nothing is left to do; returns
  /// the number done.
  ///
  /// Proposals are kept up to date incrementally: best[v] (v's cheapest
  /// unblocked edge), m1[v] (the smallest best[] over v's closed ring) and
  /// lead[v] (best[v] == m1[v]: no neighbour proposes anything cheaper) are
  /// refreshed only where a collapse or a block changed something, so a round
  /// costs O(#vertices / 8) bytes of scanning plus work near its collapses.
  /// Only leaders take part in the region test; the cheapest proposal of all
  /// always leads, so every round makes progress.
  /// The mesh-wide flags and the vertex quadrics, once before either phase.
  void prepare() {
    const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
    const auto nf = static_cast<std::uint32_t>(m.no_allocated_faces());
    // Collapses keep triangles triangles, so one check up front suffices.
    all_tri = tbb::parallel_reduce(
        tbb::blocked_range<std::uint32_t>(0, nf, 8192), true,
        [&](const tbb::blocked_range<std::uint32_t>& r, bool acc) {
          for (std::uint32_t f = r.begin(); acc && f != r.end(); ++f)
            if (m.face_in_use(FaceID{f})) acc = is_triangle(m, m.last(FaceID{f}));
          return acc;
        },
        [](bool a, bool b) { return a && b; });
    // Without holes (collapses make none) no vertex needs fix_out.
    closed = tbb::parallel_reduce(
        tbb::blocked_range<std::uint32_t>(0, 2 * ne, 8192), true,
        [&](const tbb::blocked_range<std::uint32_t>& r, bool acc) {
          for (std::uint32_t h = r.begin(); acc && h != r.end(); ++h)
            if (m.edge_in_use(EdgeID{h >> 1})) acc = m.face(HalfEdgeID{h}).valid();
          return acc;
        },
        [](bool a, bool b) { return a && b; });
    init_quadrics();
    detail::assign_huge(ekey, ne, kNoKey);
    detail::assign_huge(blocked, ne, std::uint8_t{0});
    detail::assign_huge(hasblk, static_cast<std::uint32_t>(m.no_allocated_vertices()), std::uint8_t{0});
    detail::assign_huge(known, ne, std::uint8_t{0});
    detail::assign_huge(frozen, static_cast<std::uint32_t>(m.no_allocated_vertices()), std::uint8_t{0});
    detail::assign_huge(hslot, ne, kNone);
  }

  std::size_t run(std::size_t work) {
    const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
    const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
    detail::assign_huge(ekey, ne, kNoKey);
    detail::assign_huge(blocked, ne, std::uint8_t{0});
    detail::assign_huge(best, nv, kNoKey);
    detail::assign_huge(m1, nv, kNoKey);
    detail::assign_huge(vmin, nv, kNoKey);
    detail::assign_huge(mdirty, nv, std::uint8_t{0});
    detail::assign_huge(ldirty, nv, std::uint8_t{0});
    detail::assign_huge(lead, nv, std::uint8_t{0});
    detail::assign_huge(hasblk, nv, std::uint8_t{0});
    auto m1_of = [&](std::uint32_t v) {
      std::uint64_t b = best[v];
      m.for_each_outgoing(VertexID{v}, [&](HalfEdgeID h) { b = std::min(b, best[m.vert(h).index()]); });
      return b;
    };
    // A live vertex leads when its own best proposal is the minimum of its ring.
    auto leads = [&](std::uint32_t v) { return best[v] != kNoKey && m1[v] == best[v]; };
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, ne, 2048),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
                        for (std::uint32_t e = r.begin(); e != r.end(); ++e)
                          if (m.edge_in_use(EdgeID{e})) ekey[e] = edge_key(e);
                      });
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 2048),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
                        for (std::uint32_t v = r.begin(); v != r.end(); ++v)
                          if (m.vertex_in_use(VertexID{v})) best[v] = vertex_best(v);
                      });
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 2048),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
                        for (std::uint32_t v = r.begin(); v != r.end(); ++v)
                          if (m.vertex_in_use(VertexID{v})) {
                            m1[v] = m1_of(v);
                            lead[v] = leads(v);
                          }
                      });

    std::vector<std::uint32_t> cands, chosen, dirty_m, touched, rec;
    std::vector<std::size_t> roff;
    std::vector<std::uint8_t> win;
    std::vector<Vec3> target;
    std::vector<Quadric> merged;
    std::vector<Kills> kills;
    detail::ThreadLists<std::uint32_t> rlists, mlists, llists, tlists;
    std::size_t done = 0;

    auto other_end = [&](std::uint32_t e, std::uint32_t v) {
      const std::uint32_t a = m.vert(HalfEdgeID{2 * e}).index();
      return a == v ? m.vert(HalfEdgeID{2 * e + 1}).index() : a;
    };
    auto ends = [&](std::uint32_t e) {
      const HalfEdgeID h{2 * e};
      return std::pair{m.source(h), m.vert(h)};
    };
    auto mark_m = [&](std::uint32_t v) {
      if (detail::claim(mdirty[v])) mlists.local().push_back(v);
    };
    // best[w] went from old to b (w's ring unchanged or w marked): the ring
    // minimum of a neighbour u only needs a new walk if old was it and b is
    // larger; a smaller b is lowered into it directly (only its leader flag
    // is then refreshed). Whatever order other threads lower m1[u] in, the
    // result after the round is the exact ring minimum: if another lowering
    // hides old here, that one is below everything u's ring held before.
    auto spread = [&](VertexID w, std::uint64_t old, std::uint64_t b) {
      m.for_each_outgoing(w, [&](HalfEdgeID z) {
        const std::uint32_t u = m.vert(z).index();
        if (std::atomic_ref<std::uint8_t>(mdirty[u]).load(std::memory_order_relaxed)) return;
        std::atomic_ref<std::uint64_t> r(m1[u]);
        const std::uint64_t cur = r.load(std::memory_order_relaxed);
        if (b < cur) {
          detail::atomic_min(m1[u], b);
          if (detail::claim(ldirty[u])) llists.local().push_back(u);
        } else if (cur == old) {
          mark_m(u);
        }
      });
    };
    // Lower vmin[v] to k; the one writer that replaces kNoKey lists v, so the
    // reset visits each touched slot once without walking regions again.
    auto lower = [&](std::uint32_t v, std::uint64_t k, std::vector<std::uint32_t>& t) {
      std::atomic_ref<std::uint64_t> r(vmin[v]);
      std::uint64_t cur = r.load(std::memory_order_relaxed);
      while (k < cur)
        if (r.compare_exchange_weak(cur, k, std::memory_order_relaxed)) {
          if (cur == kNoKey) t.push_back(v);
          return;
        }
    };

    // Check chosen[i] (link condition, placement, face turning); a failure
    // blocks the edge and refreshes the proposals next to it. Regions are
    // disjoint: nobody else touches these proposals or flags meanwhile.
    auto check = [&](std::size_t i) {
      const std::uint32_t e = chosen[i];
      const HalfEdgeID h{2 * e};
      const auto [v0, v1] = ends(e);
      bool ok = can_simplify(m, h);
      if (ok) {
        merged[i] = q[v0.index()] + q[v1.index()];
        target[i] = place(merged[i], m.pos(v0), m.pos(v1), singular_thresh).x;
        ok = keeps_orientation(m, h, target[i]);
      }
      if (!ok) {
        blocked[e] = 1;
        for (VertexID v : {v0, v1}) {
          hasblk[v.index()] = 1;
          best[v.index()] = vertex_best(v.index());
          mark_m(v.index());
          m.for_each_outgoing(v, [&](HalfEdgeID y) { mark_m(m.vert(y).index()); });
        }
      }
      return ok;
    };
    // Apply the checked chosen[i], recording its kills in k.
    auto apply = [&](std::size_t i, Kills& k) {
      const HalfEdgeID h{2 * chosen[i]};
      const VertexID v1 = m.vert(h);
      collapse(m, h, target[i], closed, k);
      q[v1.index()] = merged[i];
      best[k.v] = kNoKey;
      lead[k.v] = 0;
      // While the region is hot: new costs on the edges at v1, new proposals
      // at v1 and its neighbours (whose edges' legality may have changed:
      // they are unblocked). Everything read or written here is in this
      // collapse's region or on an edge with an end in it that no other
      // region reaches.
      m.for_each_outgoing(v1, [&](HalfEdgeID y) { ekey[y.index() >> 1] = edge_key(y.index() >> 1); });
      // refresh(v, true) also marks v's ring; refresh(v, false) marks it
      // only if best[v] changed (v's ring is unchanged: the ring minima of
      // its neighbours depend on best[v] alone from here).
      auto refresh = [&](VertexID v, bool ring_changed) {
        std::uint64_t b = kNoKey;
        hasblk[v.index()] = 0;
        mark_m(v.index());
        m.for_each_outgoing(v, [&](HalfEdgeID y) {
          const std::uint32_t e = y.index() >> 1;
          std::atomic_ref<std::uint8_t>(blocked[e]).store(0, std::memory_order_relaxed);
          b = std::min(b, ekey[e]);
          if (ring_changed) mark_m(m.vert(y).index());
        });
        if (!ring_changed && b != best[v.index()]) spread(v, best[v.index()], b);
        best[v.index()] = b;
      };
      refresh(v1, true);
      // A neighbour w whose cheapest edge neither moved nor died and that
      // has no blocked edge only compares it with its new edge to v1.
      m.for_each_outgoing(v1, [&](HalfEdgeID y) {
        const VertexID w = m.vert(y);
        const std::uint32_t ey = y.index() >> 1;
        const std::uint64_t old = best[w.index()];
        const auto eo = static_cast<std::uint32_t>(old);
        if (hasblk[w.index()] || old == kNoKey || eo == ey || k.has_edge(eo)) {
          refresh(w, false);
          return;
        }
        mark_m(w.index());
        const std::uint64_t b = std::min(old, ekey[ey]);
        if (b != old) {
          best[w.index()] = b;
          spread(w, old, b);
        }
      });
    };

    while (done < work) {
      ++rounds;
      // 1. the leaders' proposals, once per edge; each lowers the per-vertex
      // minimum over its region R(e) right away and records itself as
      // [e, key low, key high, n, the n region vertices].
      tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 8192),
                        [&](const tbb::blocked_range<std::uint32_t>& r) {
                          auto& l = rlists.local();
                          auto& t = tlists.local();
                          for (std::uint32_t v = r.begin(); v != r.end(); ++v) {
                            if (!lead[v]) continue;
                            const auto e = static_cast<std::uint32_t>(best[v]);
                            const std::uint32_t w = other_end(e, v);
                            if (lead[w] && best[w] == best[v] && w < v) continue;
                            // The other end's ring must not hold a cheaper
                            // proposal either (that one would conflict).
                            if (m1[w] < best[v]) continue;
                            const std::uint64_t k = best[v];
                            const std::size_t at = l.size();
                            l.insert(l.end(), {e, static_cast<std::uint32_t>(k),
                                               static_cast<std::uint32_t>(k >> 32), 0});
                            for_region(m, VertexID{v}, VertexID{w}, all_tri, [&](std::uint32_t u) {
                              lower(u, k, t);
                              l.push_back(u);
                            });
                            l[at + 3] = static_cast<std::uint32_t>(l.size() - at - 4);
                          }
                        });
      rec.clear();
      rlists.flatten_into(rec);
      touched.clear();
      tlists.flatten_into(touched);
      cands.clear();
      roff.clear();
      for (std::size_t p = 0; p < rec.size(); p += 4 + rec[p + 3]) {
        roff.push_back(p);
        cands.push_back(rec[p]);
      }
      if (cands.empty()) break;
      // 2. a proposal wins if it is the smallest over its whole region: read
      // from its record, no walk (and no read of anything step 3 writes).
      auto wins = [&](std::size_t i) {
        const std::uint32_t* x = rec.data() + roff[i];
        const std::uint64_t k = x[1] | std::uint64_t{x[2]} << 32;
        for (std::uint32_t j = 0; j < x[3]; ++j)
          if (vmin[x[4 + j]] != k) return false;
        return true;
      };
      // 3. check and apply. While the round cannot overshoot `work` each
      // winner is found, checked and applied in one go (the winners' regions
      // are disjoint, and the test of a loser reads only its record and the
      // minima); the last round checks all winners first and applies only
      // the cheapest still needed.
      const std::size_t ns = cands.size();
      if (ns <= work - done) {
        chosen.swap(cands);
        target.resize(ns);
        merged.resize(ns);
        kills.assign(ns, Kills{});
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ns, 256),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              if (wins(i) && check(i)) apply(i, kills[i]);
                            }
                          });
      } else {
        win.assign(ns, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ns, 512),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                            for (std::size_t i = r.begin(); i != r.end(); ++i) win[i] = wins(i);
                          });
        chosen.clear();
        for (std::size_t i = 0; i < ns; ++i)
          if (win[i]) chosen.push_back(cands[i]);
        const std::size_t nc = chosen.size();
        target.resize(nc);
        merged.resize(nc);
        kills.assign(nc, Kills{});
        win.assign(nc, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nc, 256),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                            for (std::size_t i = r.begin(); i != r.end(); ++i) win[i] = check(i);
                          });
        std::vector<std::size_t> order;
        for (std::size_t i = 0; i < nc; ++i)
          if (win[i]) order.push_back(i);
        if (order.size() > work - done) {
          std::sort(order.begin(), order.end(),
                    [&](std::size_t a, std::size_t b) { return ekey[chosen[a]] < ekey[chosen[b]]; });
          order.resize(work - done);
        }
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 256),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                            for (std::size_t j = r.begin(); j != r.end(); ++j)
                              apply(order[j], kills[order[j]]);
                          });
      }
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, touched.size(), 4096),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) vmin[touched[i]] = kNoKey;
                        });
      // 4. kills, then refresh costs, proposals, ring minima and leaders.
      std::size_t applied = 0;
      for (const Kills& k : kills) {
        if (k.v == kNone) continue;
        ++applied;
        m.kill_vertex(VertexID{k.v});
        for (int i = 0; i < k.ne; ++i) m.kill_edge(EdgeID{k.e[i]});
        for (int i = 0; i < k.nf; ++i) m.kill_face(FaceID{k.f[i]});
      }
      done += applied;
      dirty_m.clear();
      mlists.flatten_into(dirty_m);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, dirty_m.size(), 512),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                            const std::uint32_t v = dirty_m[i];
                            mdirty[v] = 0;
                            const bool alive = m.vertex_in_use(VertexID{v});
                            m1[v] = alive ? m1_of(v) : kNoKey;
                            lead[v] = alive && leads(v);
                          }
                        });
      dirty_m.clear();
      llists.flatten_into(dirty_m);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, dirty_m.size(), 2048),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                            const std::uint32_t v = dirty_m[i];
                            ldirty[v] = 0;
                            lead[v] = m.vertex_in_use(VertexID{v}) && leads(v);
                          }
                        });
    }
    return done;
  }

  /// Refresh live_edges (all live edges in id order) and bucket them by
  /// patch: out[start[p], start[p + 1]) are the live edges with both ends in
  /// patch p (ids u with (u + offset) >> shift == p), in id order. Parallel
  /// over a fixed cut of the list, so the same for any thread count.
  void bucket_live_edges(std::uint32_t shift, std::uint32_t offset, std::uint32_t np,
                         std::vector<std::uint32_t>& out, std::vector<std::uint32_t>& start) {
    const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
    constexpr std::uint32_t kChunk = 1u << 15;
    if (!have_live_edges) {
      // First use: every edge id is a candidate (a dead one is dropped below).
      live_edges.resize(ne);
      tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, ne, 1u << 16),
                        [&](const tbb::blocked_range<std::uint32_t>& r) {
                          for (std::uint32_t e = r.begin(); e != r.end(); ++e) live_edges[e] = e;
                        });
      have_live_edges = true;
    }
    const auto n = static_cast<std::uint32_t>(live_edges.size());
    const std::uint32_t nc = (n + kChunk - 1) / kChunk;
    // Per list entry its bucket: a patch, np for an edge across patches,
    // np + 1 for a dead edge; per chunk the count of each bucket.
    const std::uint32_t nb = np + 2;
    std::vector<std::uint32_t> bk(n), cnt(std::size_t{nc} * nb, 0);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nc, 1), [&](const tbb::blocked_range<std::uint32_t>& r) {
      for (std::uint32_t c = r.begin(); c != r.end(); ++c) {
        std::uint32_t* cc = cnt.data() + std::size_t{c} * nb;
        const std::uint32_t end = std::min(n, (c + 1) * kChunk);
        for (std::uint32_t i = c * kChunk; i < end; ++i) {
          const std::uint32_t e = live_edges[i];
          std::uint32_t b = np + 1;
          if (m.edge_in_use(EdgeID{e})) {
            const std::uint64_t pa = (std::uint64_t{m.vert(HalfEdgeID{2 * e}).index()} + offset) >> shift;
            const std::uint64_t pb = (std::uint64_t{m.vert(HalfEdgeID{2 * e + 1}).index()} + offset) >> shift;
            b = pa == pb && pa < np ? static_cast<std::uint32_t>(pa) : np;
          }
          bk[i] = b;
          ++cc[b];
        }
      }
    });
    // Offsets bucket-major, chunk-minor (so each bucket keeps id order), and
    // for the live list (buckets below np + 1) chunk-major.
    start.assign(std::size_t{np} + 2, 0);
    std::uint32_t at = 0;
    for (std::uint32_t b = 0; b < nb; ++b) {
      start[b] = at;
      for (std::uint32_t c = 0; c < nc; ++c) {
        std::uint32_t& x = cnt[std::size_t{c} * nb + b];
        const std::uint32_t k = x;
        x = at;
        at += k;
      }
    }
    // start[np]: the edges across patches begin; start[np + 1]: the dead ones.
    // The live list keeps buckets 0 .. np in id order: its chunk offsets.
    std::vector<std::uint32_t> lstart(std::size_t{nc} + 1, 0), alive_in(nc, 0);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nc, 1), [&](const tbb::blocked_range<std::uint32_t>& r) {
      for (std::uint32_t c = r.begin(); c != r.end(); ++c) {
        const std::uint32_t end = std::min(n, (c + 1) * kChunk);
        std::uint32_t k = 0;
        for (std::uint32_t i = c * kChunk; i < end; ++i) k += bk[i] <= np;
        alive_in[c] = k;
      }
    });
    for (std::uint32_t c = 0; c < nc; ++c) lstart[c + 1] = lstart[c] + alive_in[c];
    out.resize(start[np]);
    std::vector<std::uint32_t> next_live(lstart[nc]);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nc, 1), [&](const tbb::blocked_range<std::uint32_t>& r) {
      for (std::uint32_t c = r.begin(); c != r.end(); ++c) {
        std::uint32_t* cc = cnt.data() + std::size_t{c} * nb;
        std::uint32_t l = lstart[c];
        const std::uint32_t end = std::min(n, (c + 1) * kChunk);
        for (std::uint32_t i = c * kChunk; i < end; ++i) {
          const std::uint32_t b = bk[i];
          if (b > np) continue;
          next_live[l++] = live_edges[i];
          if (b < np) out[cc[b]++] = live_edges[i];
        }
      }
    });
    live_edges.swap(next_live);
    start.resize(std::size_t{np} + 1);
  }

  /// The patch phase: the vertex ids are cut into patches of 2^shift
  /// consecutive ids, and each patch, on its own task, runs the classic
  /// sequential greedy loop (cheapest collapse first, from a heap with one
  /// entry per edge, EdgeHeap) over its edges, with the rounds' cost, placement, checks
  /// and error limit. A collapse is taken only if its whole region (both end
  /// points and every corner of every face around them) lies in the patch.
  /// What a collapse reads and writes is then the patch's alone: the
  /// halfedges around a vertex of the region, the region's positions and
  /// quadrics, and the costs and flags of edges with both ends in the patch;
  /// the faces and halfedges next to a patch border stay as they are, since a
  /// vertex with a neighbour elsewhere never becomes an end point. Each patch
  /// is therefore a function of the mesh alone, whatever runs beside it.
  ///
  /// So that cheap regions lose more vertices than detailed ones (as in a
  /// mesh-wide greedy order), the patches advance in stages up to a common
  /// cost: a stage's limit is the key of rank kappa x (collapses still
  /// wanted) among all the patches' current edge keys, and a patch stops at
  /// the limit or at its cap, the still wanted collapses times its share of
  /// the live vertices (so the caps add up to no more than is wanted).
  /// Stages stop when `want` collapses are done, a stage does almost
  /// nothing, or after kMaxStages. The kills are recorded per patch and
  /// applied at the end in patch order (the live counters are plain
  /// integers). Returns the number of collapses; per_patch[p] gets patch p's.
  ///
  /// No stage limit is above `ceiling`; *last_limit (if given) gets the
  /// largest limit a stage used.
  std::size_t patch_phase(std::uint32_t shift, std::uint32_t offset, std::size_t want,
                          std::vector<std::size_t>& per_patch, std::uint64_t ceiling = kNoKey,
                          std::uint64_t* last_limit = nullptr) {
    constexpr int kMaxStages = 8;
    constexpr double kKappa = 2.0;
    const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
    const std::uint32_t np =
        static_cast<std::uint32_t>((std::uint64_t{nv} + offset + (std::uint64_t{1} << shift) - 1) >> shift);
    std::fill(blocked.begin(), blocked.end(), std::uint8_t{0});
    std::fill(hasblk.begin(), hasblk.end(), std::uint8_t{0});
    if (np == 1) std::fill(frozen.begin(), frozen.end(), std::uint8_t{0});
    struct Patch {
      std::vector<std::uint32_t> edges;  // both ends inside, alive at the start
      // Both ends inside, one frozen: never taken here, but their keys count
      // for the stage limits (collapses a mesh-wide order would also make
      // at that cost).
      std::vector<std::uint32_t> border;
      std::vector<Kills> kills;
      std::vector<std::uint64_t> sample;  // every kSample-th usable key
      std::size_t live = 0, done = 0, cap = 0, usable = 0;
      // Heap entries popped; of them stale, reaching out of the patch, failing a check.
      std::size_t pops = 0, stale = 0, outside = 0, failed = 0;
    };
    constexpr std::size_t kSample = 8;
    std::vector<Patch> patches(np);
    per_patch.assign(np, 0);
    // Min-heap on keys (cost, then edge id): the same order as the rounds'.
    // Each stage builds it afresh from the patch's edge list in a buffer of
    // the thread (no stale entries carried over, no fresh memory per patch).
    tbb::enumerable_thread_specific<std::vector<std::uint64_t>> heaps;
    auto inside_of = [shift, offset](std::uint32_t p) {
      return [p, shift, offset](std::uint32_t u) { return ((std::uint64_t{u} + offset) >> shift) == p; };
    };
    auto for_patches = [&](auto&& f) {
      tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, np, 1), [&](const tbb::blocked_range<std::uint32_t>& pr) {
        for (std::uint32_t p = pr.begin(); p != pr.end(); ++p) f(p, patches[p]);
      });
    };
    // frozen[] from the call before stays right for every vertex it did not
    // mark when this call's patches are unions of that call's: a vertex with
    // all its neighbours in its patch keeps them there (a collapse next to it
    // had its whole region in that patch), so only marked vertices are
    // looked at again.
    const bool nested = np > 1 && frozen_shift != 0 && offset == 0 && frozen_offset == 0 && shift >= frozen_shift;
    // The merge levels (one stage to the ceiling) and the single patch do
    // not depend on the order of a patch's edge list (the heap pops in key
    // order, keys are distinct, and the one patch's bound is a rank), so
    // they take their edges from the list of live edges, bucketed by patch
    // (no ring walk over every live vertex of a mesh that is mostly dead
    // slots by then). The passes keep the ring-walk order: their stage
    // limits sample the lists in order.
    const bool from_list = edge_lists && (np == 1 || ceiling != kNoKey);
    std::vector<std::uint32_t> bucketed, bstart;
    if (from_list) bucket_live_edges(shift, offset, np, bucketed, bstart);
    // The patch's edges (both ends inside), each once: costs only where not
    // known from an earlier pass (a known cost is current: every collapse
    // renews the costs of the edges it changes).
    for_patches([&](std::uint32_t p, Patch& pt) {
      // Patch p: the ids u with (u + offset) >> shift == p.
      const auto lo = static_cast<std::uint32_t>(std::max<std::int64_t>(0, (std::int64_t{p} << shift) - offset));
      const auto hi = static_cast<std::uint32_t>(
          std::min<std::int64_t>(nv, ((std::int64_t{p} + 1) << shift) - offset));
      const auto inside = inside_of(p);
      // A vertex with a neighbour outside keeps one while it lives (the
      // neighbour never collapses here, and their edge only goes with one of
      // them), so no collapse at it ever has its region inside: its edges
      // stay out of the lists and the heaps. (One patch: nothing is outside.)
      auto update_frozen = [&](std::uint32_t v) {
        bool out = false;
        m.for_each_outgoing(VertexID{v}, [&](HalfEdgeID h) { out = out || !inside(m.vert(h).index()); });
        frozen[v] = out;
      };
      auto cost = [&](std::uint32_t e) {
        if (!known[e]) {
          ekey[e] = edge_key(e);
          known[e] = 1;
        }
      };
      if (from_list) {
        for (std::uint32_t v = lo; v < hi; ++v) {
          if (!m.vertex_in_use(VertexID{v})) continue;
          ++pt.live;
          if (np > 1 && (!nested || frozen[v])) update_frozen(v);
        }
        for (std::uint32_t i = bstart[p]; i < bstart[p + 1]; ++i) {
          const std::uint32_t e = bucketed[i];
          cost(e);
          // Under a ceiling there is one stage, to the ceiling: the edges
          // above it would only be skipped (and the stage limits are not
          // sampled, so frozen edges are not listed at all).
          if (ekey[e] > ceiling) continue;
          if (np > 1 && (frozen[m.vert(HalfEdgeID{2 * e}).index()] || frozen[m.vert(HalfEdgeID{2 * e + 1}).index()]))
            continue;
          pt.edges.push_back(e);
        }
        return;
      }
      // One walk per live vertex: its frozen flag, and its edges to higher
      // ids inside (each edge once, from its lower end), in walk order; the
      // edges then go to `edges` or `border` by their ends' flags (all final
      // once the patch's walks are done), keeping that order.
      std::vector<std::uint32_t>& cand = pt.edges;
      for (std::uint32_t v = lo; v < hi; ++v) {
        if (!m.vertex_in_use(VertexID{v})) continue;
        ++pt.live;
        const bool walk_frozen = np > 1 && (!nested || frozen[v]);
        bool out = false;
        m.for_each_outgoing(VertexID{v}, [&](HalfEdgeID h) {
          const std::uint32_t w = m.vert(h).index();
          const bool in = inside(w);
          out = out || !in;
          if (w <= v || !in) return;
          const std::uint32_t e = h.index() >> 1;
          cost(e);
          cand.push_back(e);
        });
        if (walk_frozen) frozen[v] = out;
      }
      std::size_t kept = 0;
      for (std::size_t i = 0; i < cand.size(); ++i) {
        const std::uint32_t e = cand[i];
        const bool fz = frozen[m.vert(HalfEdgeID{2 * e}).index()] || frozen[m.vert(HalfEdgeID{2 * e + 1}).index()];
        if (ceiling != kNoKey) {
          if (ekey[e] <= ceiling && !fz) cand[kept++] = e;
        } else if (fz) {
          pt.border.push_back(e);
        } else {
          cand[kept++] = e;
        }
      }
      cand.resize(kept);
    });
    frozen_shift = np > 1 ? shift : 0;
    frozen_offset = offset;
    // Usable now: alive (dead edges are marked 3), a cost within the error
    // limit, not blocked.
    auto usable = [&](std::uint32_t e) { return ekey[e] != kNoKey && !blocked[e]; };
    // One patch's greedy loop up to key `limit` and its cap.
    auto advance = [&](std::uint32_t p, Patch& pt, std::uint64_t limit) {
      const auto inside = inside_of(p);
      auto& buffer = heaps.local();
      buffer.clear();
      for (std::uint32_t e : pt.edges)
        if (usable(e) && ekey[e] <= limit) buffer.push_back(ekey[e]);
      EdgeHeap heap{buffer, hslot.data()};
      heap.build();
      // Edge e's entry after its key or flags changed: present while usable,
      // takeable here (no frozen end) and within this stage's limit (the
      // next stage rebuilds from the lists).
      auto renew = [&](std::uint32_t e, bool takeable) {
        if (takeable && usable(e) && ekey[e] <= limit) heap.set(e, ekey[e]);
        else heap.erase(e);
      };
      std::size_t done = 0;
      while (done < pt.cap && !heap.empty()) {
        const std::uint64_t k = heap.pop();
        const auto e = static_cast<std::uint32_t>(k);
        ++pt.pops;
        // Every entry is current (kept so by renew); the test stays as a guard.
        if (ekey[e] != k || blocked[e]) {
          ++pt.stale;
          continue;
        }
        const HalfEdgeID h{2 * e};
        const VertexID v0 = m.source(h), v1 = m.vert(h);
        look_ahead(heap);
        // Triangles: the region is the two end points' rings, inside as
        // neither end point is frozen. Other faces add their corners.
        bool in = true;
        if (!all_tri) for_region(m, v0, v1, all_tri, [&](std::uint32_t u) { in = in && inside(u); });
        if (!in) {
          // Left to the later passes: a region that reaches out of the patch
          // keeps doing so while both end points live (the vertices outside
          // never collapse here).
          blocked[e] = 2;
          ++pt.outside;
          continue;
        }
        // The collapse will read the end points' quadrics, and re-cost
        // every edge of both rings (the quadrics and keys at their other
        // ends, their heap slots): their loads are started now, so that
        // they overlap the checks instead of following each other.
        prefetch_quadric(v0.index());
        prefetch_quadric(v1.index());
        bool ok = can_simplify(m, h, [&](HalfEdgeID y) {
          const std::uint32_t ey = y.index() >> 1;
          prefetch_quadric(m.vert(y).index());
          __builtin_prefetch(&ekey[ey]);
          __builtin_prefetch(&hslot[ey]);
        });
        Quadric qq;
        Vec3 x;
        if (ok) {
          qq = q[v0.index()] + q[v1.index()];
          x = place(qq, m.pos(v0), m.pos(v1), singular_thresh).x;
          ok = keeps_orientation(m, h, x);
        }
        if (!ok) {
          blocked[e] = 1;
          hasblk[v0.index()] = hasblk[v1.index()] = 1;
          ++pt.failed;
          continue;
        }
        Kills& kk = pt.kills.emplace_back();
        collapse(m, h, x, closed, kk);
        q[v1.index()] = qq;
        for (int i = 0; i < kk.ne; ++i) {
          ekey[kk.e[i]] = kNoKey;
          blocked[kk.e[i]] = 3;
          heap.erase(kk.e[i]);
        }
        ++done;
        // New costs on the edges at v1 (all inside: they were in the region);
        // those to a frozen vertex are never taken here.
        // The neighbourhood of v1's neighbours changed too: their blocked
        // edges get another chance (as in the rounds). One walk does both:
        // a neighbour's walk never meets another neighbour's edge to v1.
        hasblk[v1.index()] = 0;
        m.for_each_outgoing(v1, [&](HalfEdgeID y) {
          const std::uint32_t ey = y.index() >> 1;
          const VertexID w = m.vert(y);
          blocked[ey] = 0;
          ekey[ey] = edge_key(ey);
          renew(ey, !frozen[w.index()]);
          if (!hasblk[w.index()]) return;
          hasblk[w.index()] = 0;
          m.for_each_outgoing(w, [&](HalfEdgeID z) {
            const std::uint32_t ez = z.index() >> 1;
            if (blocked[ez] != 1) return;
            blocked[ez] = 0;
            renew(ez, !frozen[m.vert(z).index()]);
          });
        });
      }
      heap.clear();
      pt.done += done;
      pt.live -= done;
    };
    std::size_t total = 0;
    std::vector<std::uint64_t> keys;
    std::uint64_t prev_limit = 0;  // the stage limit before (none: 0)
    for (int stage = 0; stage < kMaxStages && total < want; ++stage) {
      const std::size_t need = want - total;
      std::size_t live = 0;
      for (const Patch& pt : patches) live += pt.live;
      if (live == 0) break;
      if (np == 1) {
        // One patch: the plain greedy order to the end. The heap holds only
        // the keys up to a bound (about the 4 x need-th smallest usable
        // key), so it stays small and cache-resident; entries above it are
        // not pushed. While it is not empty its top is the smallest usable
        // key of all (every usable key up to the bound is in it), so the
        // order is exactly that of one heap of all keys; when it runs empty
        // the next bound is taken from what is left.
        Patch& pt = patches[0];
        std::vector<std::uint64_t> usable_keys;
        for (int round = 0; pt.done < need; ++round) {
          const std::size_t rest = need - pt.done;
          usable_keys.clear();
          for (std::uint32_t e : pt.edges)
            if (usable(e) && ekey[e] <= ceiling) usable_keys.push_back(ekey[e]);
          if (usable_keys.empty()) break;
          const std::size_t rank = 4 * rest;
          std::uint64_t bound = ceiling;
          if (rank < usable_keys.size()) {
            std::nth_element(usable_keys.begin(), usable_keys.begin() + static_cast<std::ptrdiff_t>(rank),
                             usable_keys.end());
            bound = usable_keys[rank];
          }
          pt.cap = rest;
          const std::size_t before = pt.done;
          advance(0, pt, bound);
          // Nothing taken up to the bound with keys above it left: the
          // blocked and failing ones stay; a larger bound must follow.
          if (pt.done == before && bound == ceiling) break;
        }
        if (last_limit) *last_limit = ceiling;
        total = pt.done;
        break;
      }
      if (ceiling != kNoKey) {
        // A merge level: one stage to the ceiling, the caps sharing out what
        // is still wanted.
        for (Patch& pt : patches)
          pt.cap = static_cast<std::size_t>(static_cast<double>(need) * static_cast<double>(pt.live) /
                                            static_cast<double>(live));
        for_patches([&](std::uint32_t p, Patch& pt) { advance(p, pt, ceiling); });
        if (last_limit) *last_limit = std::max(*last_limit, ceiling);
        total = 0;
        for (const Patch& pt : patches) total += pt.done;
        break;
      }
      // The stage's limit: about the key of rank kappa x need among the
      // usable keys of all patches, from every kSample-th of them in patch
      // and list order (a function of the mesh alone). Dead edges leave the
      // lists here.
      for_patches([&](std::uint32_t, Patch& pt) {
        pt.sample.clear();
        pt.usable = 0;
        for (auto* list : {&pt.edges, &pt.border}) {
          const bool border = list == &pt.border;
          std::size_t kept = 0;
          for (std::uint32_t e : *list) {
            if (blocked[e] == 3) continue;
            (*list)[kept++] = e;
            // A border edge a stage before could have taken but did not
            // stops counting: it waits for the levels.
            if (border && usable(e) && ekey[e] <= prev_limit) blocked[e] = 2;
            if (usable(e) && pt.usable++ % kSample == 0) pt.sample.push_back(ekey[e]);
          }
          list->resize(kept);
        }
      });
      keys.clear();
      std::size_t nk = 0;
      for (const Patch& pt : patches) {
        keys.insert(keys.end(), pt.sample.begin(), pt.sample.end());
        nk += pt.usable;
      }
      if (keys.empty()) break;
      // Never past the cheaper part of what is left: with few keys left the
      // rest is for the later passes' order.
      const std::size_t rank = std::min(nk / 4, static_cast<std::size_t>(kKappa * static_cast<double>(need)));
      const std::size_t srank = std::min(keys.size() - 1, rank / kSample);
      std::nth_element(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(srank), keys.end());
      const std::uint64_t limit = std::min(keys[srank], ceiling);
      if (last_limit) *last_limit = std::max(*last_limit, limit);
      prev_limit = limit;
      for (Patch& pt : patches)
        pt.cap = static_cast<std::size_t>(static_cast<double>(need) * static_cast<double>(pt.live) /
                                          static_cast<double>(live));
      std::size_t before = 0;
      for (const Patch& pt : patches) before += pt.done;
      for_patches([&](std::uint32_t p, Patch& pt) { advance(p, pt, limit); });
      std::size_t after = 0;
      for (const Patch& pt : patches) after += pt.done;
      total = after;
      if (after - before < need / 64) break;  // too little left to gain here
      if (limit == ceiling && after - before < need / 8) break;  // the ceiling's rest is capped
    }
    // The kills, patch by patch in parallel (each element dies in one
    // collapse of one patch); the live counts fall by what was cleared.
    const detail_access::AliveFlags flags = detail_access::alive_flags(m);
    struct Cleared {
      std::size_t v = 0, e = 0, f = 0;
    };
    std::vector<Cleared> cleared(np);
    for_patches([&](std::uint32_t p, Patch& pt) {
      Cleared& c = cleared[p];
      auto clear = [](std::uint8_t& flag, std::size_t& n) {
        n += flag != 0;
        flag = 0;
      };
      for (const Kills& k : pt.kills) {
        clear(flags.vertex[k.v], c.v);
        for (int i = 0; i < k.ne; ++i) clear(flags.edge[k.e[i]], c.e);
        for (int i = 0; i < k.nf; ++i) clear(flags.face[k.f[i]], c.f);
      }
    });
    std::size_t done = 0;
    Cleared all;
    for (std::uint32_t p = 0; p < np; ++p) {
      per_patch[p] = patches[p].done;
      counts[0] += patches[p].pops;
      counts[1] += patches[p].stale;
      counts[2] += patches[p].outside;
      counts[3] += patches[p].failed;
      done += patches[p].kills.size();
      all.v += cleared[p].v;
      all.e += cleared[p].e;
      all.f += cleared[p].f;
    }
    detail_access::set_live_counts(m, m.no_vertices() - all.v, m.no_edges() - all.e, m.no_faces() - all.f);
    return done;
  }
};

/// Spread the low 21 bits of x to every third bit (Morton interleave).
std::uint64_t spread3(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffull;
  x = (x | x << 16) & 0x1f0000ff0000ffull;
  x = (x | x << 8) & 0x100f00f00f00f00full;
  x = (x | x << 4) & 0x10c30c30c30c30c3ull;
  x = (x | x << 2) & 0x1249249249249249ull;
  return x;
}

/// A renumbering of all elements of a mesh (old -> new and new -> old), in
/// which the live vertices follow a Morton curve through the bounding box and
/// edges and faces follow their smallest vertex: the elements of a
/// neighbourhood sit close together in memory.
struct Renumbering {
  std::vector<std::uint32_t> vnew, vold, enew, eold, fnew, fold;
};

/// The ids i in [0, n) with bucket(i) != kNone, in order of bucket and then
/// id, written to out[0, ...); returns how many, or SIZE_MAX if a bucket is
/// nb or more. A stable sort in two counting passes, both parallel over a
/// fixed cut of the input (so the same for any thread count): by the high
/// bits of the bucket over kChunks chunks of ids, then by the low bits inside
/// each high-bits group. Each pass keeps the order of the one before for
/// equal digits, so the result is the plain counting sort's (bucket, id)
/// order.
template <class Bucket>
std::size_t sort_into_buckets(std::uint32_t n, std::uint32_t nb, Bucket&& bucket,
                              std::vector<std::uint32_t>& out) {
  constexpr std::uint32_t kChunks = 16, kLowBits = 10, kLow = 1u << kLowBits;
  const std::uint32_t nhi = (nb >> kLowBits) + 1;  // high digits 0 .. nb >> kLowBits
  std::vector<std::uint32_t> b;
  detail::resize_huge(b, n);
  const std::uint32_t chunk = (n + kChunks - 1) / kChunks;
  // Pass 1: buckets, and per chunk a count of each high digit.
  std::vector<std::uint32_t> cnt(std::size_t{kChunks} * nhi, 0);
  std::array<std::uint8_t, kChunks> bad{};
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, kChunks, 1), [&](const tbb::blocked_range<std::uint32_t>& r) {
    for (std::uint32_t c = r.begin(); c != r.end(); ++c) {
      std::uint32_t* cc = cnt.data() + std::size_t{c} * nhi;
      const std::uint32_t end = static_cast<std::uint32_t>(std::min<std::uint64_t>(n, std::uint64_t{c + 1} * chunk));
      for (std::uint32_t i = c * chunk; i < end; ++i) {
        const std::uint32_t x = bucket(i);
        b[i] = x;
        if (x == kNone) continue;
        if (x >= nb) {
          bad[c] = 1;
          continue;
        }
        ++cc[x >> kLowBits];
      }
    }
  });
  for (std::uint8_t x : bad)
    if (x) return std::numeric_limits<std::size_t>::max();
  // Start of each (high digit, chunk) run, digit-major; hstart[d] is the
  // start of high digit d in the output.
  std::vector<std::uint32_t> hstart(std::size_t{nhi} + 1, 0);
  std::uint32_t at = 0;
  for (std::uint32_t d = 0; d < nhi; ++d) {
    hstart[d] = at;
    for (std::uint32_t c = 0; c < kChunks; ++c) {
      std::uint32_t& x = cnt[std::size_t{c} * nhi + d];
      const std::uint32_t k = x;
      x = at;
      at += k;
    }
  }
  hstart[nhi] = at;
  // (bucket, id) pairs grouped by high digit, ids ascending in each group.
  std::vector<std::uint64_t> tmp;
  detail::resize_huge(tmp, at);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, kChunks, 1), [&](const tbb::blocked_range<std::uint32_t>& r) {
    for (std::uint32_t c = r.begin(); c != r.end(); ++c) {
      std::uint32_t* cc = cnt.data() + std::size_t{c} * nhi;
      const std::uint32_t end = static_cast<std::uint32_t>(std::min<std::uint64_t>(n, std::uint64_t{c + 1} * chunk));
      for (std::uint32_t i = c * chunk; i < end; ++i) {
        const std::uint32_t x = b[i];
        if (x == kNone) continue;
        tmp[cc[x >> kLowBits]++] = std::uint64_t{x} << 32 | i;
      }
    }
  });
  // Pass 2: inside each high-digit group, a counting sort on the low bits.
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nhi, 16), [&](const tbb::blocked_range<std::uint32_t>& r) {
    std::array<std::uint32_t, kLow> off;
    for (std::uint32_t d = r.begin(); d != r.end(); ++d) {
      const std::uint32_t lo = hstart[d], hi = hstart[d + 1];
      if (lo == hi) continue;
      off.fill(0);
      for (std::uint32_t j = lo; j < hi; ++j) ++off[(tmp[j] >> 32) & (kLow - 1)];
      std::uint32_t s = lo;
      for (std::uint32_t k = 0; k < kLow; ++k) {
        const std::uint32_t x = off[k];
        off[k] = s;
        s += x;
      }
      for (std::uint32_t j = lo; j < hi; ++j)
        out[off[(tmp[j] >> 32) & (kLow - 1)]++] = static_cast<std::uint32_t>(tmp[j]);
    }
  });
  return at;
}

/// The renumbering, or false if the mesh's counts do not add up (then the
/// caller works on the mesh as it is). Deterministic: Morton keys tie-broken
/// by id, rings visited in their fixed order.
bool renumber(const Manifold& m, const Vec3& lo, const Vec3& hi, Renumbering& r) {
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const auto nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  // Vertices: live ones by Morton key (ties by id), then the dead ones in id
  // order. A counting sort by the key's top kTopBits bits (stable, so by id
  // inside a bucket), then each bucket's run sorted by (key, id): the same
  // order as one sort of all (key, id) pairs.
  constexpr std::uint32_t kTopBits = 21;
  std::vector<std::uint64_t> mk;
  detail::resize_huge(mk, nv);
  const Vec3 ext = hi - lo;
  Vec3 scale;
  for (int i = 0; i < 3; ++i) scale[i] = ext[i] > 0 ? 2097151.0 / ext[i] : 0.0;
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 8192),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i) {
                        if (!m.vertex_in_use(VertexID{i})) continue;
                        const Vec3 t = (m.pos(VertexID{i}) - lo).cwiseProduct(scale);
                        std::uint64_t k = 0;
                        for (int c = 0; c < 3; ++c) {
                          const double x = std::clamp(t[c], 0.0, 2097151.0);  // NaN -> 0 below
                          k |= spread3(x == x ? static_cast<std::uint64_t>(x) : 0) << c;
                        }
                        mk[i] = k;
                      }
                    });
  detail::resize_huge(r.vold, nv);
  detail::resize_huge(r.vnew, nv);
  const std::size_t nsorted = sort_into_buckets(
      nv, 1u << kTopBits,
      [&](std::uint32_t i) {
        return m.vertex_in_use(VertexID{i}) ? static_cast<std::uint32_t>(mk[i] >> (63 - kTopBits)) : kNone;
      },
      r.vold);
  const auto nlive = static_cast<std::uint32_t>(m.no_vertices());
  if (nsorted != nlive) return false;  // the live count does not match the flags
  // Each bucket's run by (key, id): a run is sorted by the block it starts
  // in (the runs are found from a copy of the buckets, which the sorts do
  // not move).
  std::vector<std::uint32_t> top;
  detail::resize_huge(top, nlive);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nlive, 8192),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t u = br.begin(); u != br.end(); ++u)
                        top[u] = static_cast<std::uint32_t>(mk[r.vold[u]] >> (63 - kTopBits));
                    });
  auto top_of = [&](std::uint32_t u) { return top[u]; };
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nlive, 8192),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      std::uint32_t u = br.begin();
                      while (u > 0 && u < br.end() && top_of(u) == top_of(u - 1)) ++u;  // run from before
                      while (u < br.end()) {
                        std::uint32_t e = u + 1;
                        while (e < nlive && top_of(e) == top_of(u)) ++e;
                        if (e - u > 1)
                          std::sort(r.vold.begin() + u, r.vold.begin() + e, [&](std::uint32_t a, std::uint32_t b) {
                            return mk[a] != mk[b] ? mk[a] < mk[b] : a < b;
                          });
                        u = e;
                      }
                    });
  {
    std::uint32_t k = nlive;
    for (std::uint32_t i = 0; i < nv; ++i)
      if (!m.vertex_in_use(VertexID{i})) r.vold[k++] = i;
  }
  mk = {};
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 8192),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i) r.vnew[r.vold[i]] = i;
                    });
  // Edges by their end with the smaller new id, faces by their corner with
  // the smallest new id (ties by old id). A halfedge pointing at a dead or
  // out-of-range vertex, or a face loop longer than all halfedges, makes the
  // bucket nlive: the mesh is then taken as it is.
  auto vnew_of = [&](HalfEdgeID h) {
    const std::uint32_t x = m.vert(h).index();
    return x < nv ? r.vnew[x] : nlive;
  };
  r.eold.resize(ne);
  r.enew.resize(ne);
  const std::size_t nle = sort_into_buckets(
      ne, nlive,
      [&](std::uint32_t e) {
        if (!m.edge_in_use(EdgeID{e})) return kNone;
        return std::min(vnew_of(HalfEdgeID{2 * e}), vnew_of(HalfEdgeID{2 * e + 1}));
      },
      r.eold);
  if (nle != m.no_edges()) return false;
  r.fold.resize(nf);
  r.fnew.resize(nf);
  const std::size_t nlf = sort_into_buckets(
      nf, nlive,
      [&](std::uint32_t f) {
        if (!m.face_in_use(FaceID{f})) return kNone;
        const HalfEdgeID h0 = m.last(FaceID{f});
        if (h0.index() >= 2 * std::size_t(ne)) return nlive;
        std::uint32_t c = vnew_of(h0);
        std::size_t guard = 2 * std::size_t(ne);
        for (HalfEdgeID h = m.next(h0); h != h0; h = m.next(h)) {
          if (h.index() >= 2 * std::size_t(ne) || --guard == 0) return nlive;
          c = std::min(c, vnew_of(h));
        }
        return c;
      },
      r.fold);
  if (nlf != m.no_faces()) return false;
  std::uint32_t k = static_cast<std::uint32_t>(nle);
  for (std::uint32_t e = 0; e < ne; ++e)
    if (!m.edge_in_use(EdgeID{e})) r.eold[k++] = e;
  k = static_cast<std::uint32_t>(nlf);
  for (std::uint32_t f = 0; f < nf; ++f)
    if (!m.face_in_use(FaceID{f})) r.fold[k++] = f;
  // The inverse maps. The lists are permutations: the sort lists each id
  // whose element is in use once (and exactly no_edges() / no_faces() of
  // them, checked above), and the loops after it each remaining id once.
  auto invert = [](const std::vector<std::uint32_t>& old_of, std::vector<std::uint32_t>& new_of) {
    const auto n = static_cast<std::uint32_t>(old_of.size());
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 8192),
                      [&](const tbb::blocked_range<std::uint32_t>& br) {
                        for (std::uint32_t i = br.begin(); i != br.end(); ++i) new_of[old_of[i]] = i;
                      });
  };
  invert(r.eold, r.enew);
  invert(r.fold, r.fnew);
  return true;
}

/// Map an id through `map` (halfedges: through the edge map, keeping the
/// side); values out of range (the invalid id, stale values of dead slots)
/// stay as they are, so mapping there and back restores every array.
inline std::uint32_t map_id(const std::vector<std::uint32_t>& map, std::uint32_t x) {
  return x < map.size() ? map[x] : x;
}
inline std::uint32_t map_he(const std::vector<std::uint32_t>& emap, std::uint32_t h) {
  return (h >> 1) < emap.size() ? 2 * emap[h >> 1] + (h & 1) : h;
}

/// The mesh with every element renumbered by r: the same alive flags and
/// arrays, ids mapped through r's old -> new maps.
Manifold renumbered(const Manifold& m, const Renumbering& r) {
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const auto nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  MeshArrays a;
  for (auto* x : {&a.he_next, &a.he_prev, &a.he_vert, &a.he_face}) detail::resize_huge(*x, 2 * std::size_t(ne));
  detail::resize_huge(a.v_out, nv);
  detail::resize_huge(a.pos, nv);
  detail::resize_huge(a.f_last, nf);
  const auto& nx = m.next_array();
  const auto& pv = m.prev_array();
  const auto& vt = m.vert_array();
  const auto& fc = m.face_array();
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, ne, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i)
                        for (std::uint32_t s = 0; s < 2; ++s) {
                          const std::uint32_t h = 2 * r.eold[i] + s, H = 2 * i + s;
                          a.he_next[H] = map_he(r.enew, nx[h]);
                          a.he_prev[H] = map_he(r.enew, pv[h]);
                          a.he_vert[H] = map_id(r.vnew, vt[h]);
                          a.he_face[H] = map_id(r.fnew, fc[h]);
                        }
                    });
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i) {
                        const VertexID v{r.vold[i]};
                        a.v_out[i] = map_he(r.enew, m.out(v).index());
                        a.pos[i] = m.pos(v);
                      }
                    });
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i)
                        a.f_last[i] = map_he(r.enew, m.last(FaceID{r.fold[i]}).index());
                    });
  Manifold w = Manifold::from_arrays(std::move(a));
  for (std::uint32_t i = static_cast<std::uint32_t>(m.no_vertices()); i < nv; ++i) w.kill_vertex(VertexID{i});
  for (std::uint32_t i = static_cast<std::uint32_t>(m.no_edges()); i < ne; ++i) w.kill_edge(EdgeID{i});
  for (std::uint32_t i = static_cast<std::uint32_t>(m.no_faces()); i < nf; ++i) w.kill_face(FaceID{i});
  return w;
}

/// The arrays of a renumbered copy, read by the write-backs.
struct CopyArrays {
  const std::uint32_t *next, *prev, *vert, *face, *out, *last;
  const Vec3* pos;
};

/// m's arrays `a` get the entries of the copy's (renumbered by r) elements i
/// with keep_e(i), keep_v(i), keep_f(i), every id mapped through the new ->
/// old maps; ne, nv, nf: the copy's allocated edges, vertices and faces.
template <class KeepE, class KeepV, class KeepF>
void scatter_back(MeshArrays& a, const CopyArrays& b, const Renumbering& r, std::uint32_t ne, std::uint32_t nv,
                  std::uint32_t nf, const KeepE& keep_e, const KeepV& keep_v, const KeepF& keep_f) {
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, ne, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i) {
                        if (!keep_e(i)) continue;
                        for (std::uint32_t s = 0; s < 2; ++s) {
                          const std::uint32_t h = 2 * r.eold[i] + s, H = 2 * i + s;
                          a.he_next[h] = map_he(r.eold, b.next[H]);
                          a.he_prev[h] = map_he(r.eold, b.prev[H]);
                          a.he_vert[h] = map_id(r.vold, b.vert[H]);
                          a.he_face[h] = map_id(r.fold, b.face[H]);
                        }
                      }
                    });
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i) {
                        if (!keep_v(i)) continue;
                        a.v_out[r.vold[i]] = map_he(r.eold, b.out[i]);
                        a.pos[r.vold[i]] = b.pos[i];
                      }
                    });
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& br) {
                      for (std::uint32_t i = br.begin(); i != br.end(); ++i)
                        if (keep_f(i)) a.f_last[r.fold[i]] = map_he(r.eold, b.last[i]);
                    });
}

/// The end of both write-backs, once m has its arrays back: m's flags were
/// w's at the copy, and w's only went from alive to dead, so each of m's
/// flags becomes its image's in w (the maps are permutations), and so do the
/// live counts.
void write_back_flags(Manifold& m, Manifold& w, const Renumbering& r) {
  const detail_access::AliveFlags fm = detail_access::alive_flags(m), fw = detail_access::alive_flags(w);
  auto copy_flags = [](std::uint8_t* to, const std::uint8_t* from, const std::vector<std::uint32_t>& old_of) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, old_of.size(), 16384),
                      [&](const tbb::blocked_range<std::size_t>& br) {
                        for (std::size_t i = br.begin(); i != br.end(); ++i) to[old_of[i]] = from[i];
                      });
  };
  copy_flags(fm.vertex, fw.vertex, r.vold);
  copy_flags(fm.edge, fw.edge, r.eold);
  copy_flags(fm.face, fw.face, r.fold);
  detail_access::set_live_counts(m, w.no_vertices(), w.no_edges(), w.no_faces());
}

/// Write w (renumbered by r) back into m: every array entry mapped through
/// the new -> old maps, and m's elements that died in w killed.
void write_back(Manifold& m, Manifold& w, const Renumbering& r) {
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const auto nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  const MeshArrays b = detail_access::take_arrays(w);
  MeshArrays a = detail_access::take_arrays(m);
  const CopyArrays from{b.he_next.data(), b.he_prev.data(), b.he_vert.data(), b.he_face.data(),
                        b.v_out.data(),   b.f_last.data(),  b.pos.data()};
  auto all = [](std::uint32_t) { return true; };
  scatter_back(a, from, r, ne, nv, nf, all, all, all);
  detail_access::restore_arrays(m, std::move(a));
  write_back_flags(m, w, r);
}

/// write_back in two parts, so that most of it runs beside the serial final
/// pass: start() takes m's arrays and notes which elements of w are alive;
/// part(0) then writes back the elements dead at that moment, which nothing
/// changes any more (a collapse writes only entries of elements alive before
/// it), while the final pass works on w; finish() writes back the others and
/// the alive flags and counts once it is done. The result is write_back's.
struct SplitWriteBack {
  Manifold& m;
  const Manifold& w;
  const Renumbering& r;
  MeshArrays a;
  std::vector<std::uint8_t> vlive, elive, flive;  // w's alive flags at start()

  void start() {
    a = detail_access::take_arrays(m);
    const auto nv = static_cast<std::uint32_t>(w.no_allocated_vertices());
    const auto ne = static_cast<std::uint32_t>(w.no_allocated_edges());
    const auto nf = static_cast<std::uint32_t>(w.no_allocated_faces());
    detail::resize_huge(vlive, nv);
    detail::resize_huge(elive, ne);
    detail::resize_huge(flive, nf);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, std::max({nv, ne, nf}), 16384),
                      [&](const tbb::blocked_range<std::uint32_t>& br) {
                        for (std::uint32_t i = br.begin(); i != br.end(); ++i) {
                          if (i < nv) vlive[i] = w.vertex_in_use(VertexID{i});
                          if (i < ne) elive[i] = w.edge_in_use(EdgeID{i});
                          if (i < nf) flive[i] = w.face_in_use(FaceID{i});
                        }
                      });
  }
  /// Write back the entries of the elements whose flag at start() is `which`.
  void part(std::uint8_t which) {
    const CopyArrays from{w.next_array().data(), w.prev_array().data(), w.vert_array().data(),
                          w.face_array().data(), w.out_array().data(),  w.last_array().data(),
                          w.position_array().data()};
    scatter_back(
        a, from, r, static_cast<std::uint32_t>(elive.size()), static_cast<std::uint32_t>(vlive.size()),
        static_cast<std::uint32_t>(flive.size()), [&](std::uint32_t i) { return elive[i] == which; },
        [&](std::uint32_t i) { return vlive[i] == which; }, [&](std::uint32_t i) { return flive[i] == which; });
  }
  /// The rest (after part(0) and the final pass): as write_back's end.
  void finish(Manifold& wm) {
    part(1);
    detail_access::restore_arrays(m, std::move(a));
    write_back_flags(m, wm, r);
  }
};

}  // namespace

namespace detail {

void quadric_simplify_with(Manifold& m, double keep_fraction, double singular_thresh,
                           double error_thresh, const SimplifyOptions& opt, SimplifyStats* stats) {
  if (!(keep_fraction >= 0 && keep_fraction <= 1))
    throw InvalidArgument("quadric_simplify: keep_fraction must be in [0, 1], got " +
                          std::to_string(keep_fraction));
  if (!std::isfinite(singular_thresh) || singular_thresh < 0)
    throw InvalidArgument("quadric_simplify: singular_thresh must be finite and >= 0, got " +
                          std::to_string(singular_thresh));
  if (!std::isfinite(error_thresh) || error_thresh < 0)
    throw InvalidArgument("quadric_simplify: error_thresh must be finite and >= 0, got " +
                          std::to_string(error_thresh));
  const double n = static_cast<double>(m.no_vertices());
  const auto work = static_cast<std::size_t>(n - keep_fraction * n);
  if (work == 0 || m.no_faces() == 0) return;
  // Radius: half the bounding-box diagonal (min/max: exact in any order).
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  using Box = std::pair<Vec3, Vec3>;
  const double inf = std::numeric_limits<double>::infinity();
  const Box box = tbb::parallel_reduce(
      tbb::blocked_range<std::uint32_t>(0, nv, 8192), Box{Vec3::Constant(inf), Vec3::Constant(-inf)},
      [&](const tbb::blocked_range<std::uint32_t>& r, Box b) {
        for (std::uint32_t i = r.begin(); i != r.end(); ++i)
          if (m.vertex_in_use(VertexID{i})) {
            b.first = b.first.cwiseMin(m.pos(VertexID{i}));
            b.second = b.second.cwiseMax(m.pos(VertexID{i}));
          }
        return b;
      },
      [](const Box& a, const Box& b) {
        return Box{a.first.cwiseMin(b.first), a.second.cwiseMax(b.second)};
      });
  const double radius = 0.5 * (box.second - box.first).norm();
  const double limit2 = error_thresh * radius * error_thresh * radius;
  if (!(opt.patch_shift >= 1 && opt.patch_shift <= 31) ||
      !std::all_of(opt.pass_shares.begin(), opt.pass_shares.end(), [](double f) { return f >= 0 && f <= 1; }) ||
      !std::all_of(opt.level_shares.begin(), opt.level_shares.end(), [](double f) { return f >= 0 && f <= 1; }))
    throw InvalidArgument("quadric_simplify: internal patch options out of range");
  // Both phases touch every neighbourhood several times and are bound by
  // memory latency, so they run on a copy whose elements are ordered along a
  // space-filling curve (about a third less time for the rounds on the
  // 1.4 M-vertex armadillo), written back afterwards; on that copy the
  // patches of consecutive ids are compact pieces of surface. The copy, and
  // with it the result, does not depend on the thread count.
  using Clock = std::chrono::steady_clock;
  auto t = Clock::now();
  auto cpu_now = [] {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  double c = stats ? cpu_now() : 0;
  // Adds the wall seconds since the last call to *slot and the process CPU
  // seconds to stats->cpu[what] (when stats are wanted).
  auto lap = [&](double SimplifyStats::*slot) {
    const auto now = Clock::now();
    if (stats) {
      stats->*slot += std::chrono::duration<double>(now - t).count();
      const double cn = cpu_now();
      (stats->*(&SimplifyStats::cpu_total)) += cn - c;
      stats->cpu_of[slot == &SimplifyStats::t_copy ? 0 : slot == &SimplifyStats::t_prepare ? 1 : slot == &SimplifyStats::t_patches ? 2 : slot == &SimplifyStats::t_final ? 3 : slot == &SimplifyStats::t_rounds ? 4 : slot == &SimplifyStats::t_write_back ? 5 : 6] += cn - c;
      c = cn;
    }
    t = now;
  };
  Renumbering r;
  const bool renumbered_ok = renumber(m, box.first, box.second, r);
  Manifold w = renumbered_ok ? renumbered(m, r) : Manifold{};
  std::optional<SplitWriteBack> split;  // set when the final pass runs on w
  tbb::task_group early;
  Manifold& mw = renumbered_ok ? w : m;
  if (stats && stats->want_patch_of) {
    stats->patch_of.assign(nv, kNone);
    for (std::uint32_t v = 0; v < nv; ++v)
      if (m.vertex_in_use(VertexID{v})) stats->patch_of[v] = (renumbered_ok ? r.vnew[v] : v) >> opt.patch_shift;
  }
  {
    Simplifier s{mw, singular_thresh, limit2, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}};
    s.edge_lists = opt.edge_lists;
    lap(&SimplifyStats::t_copy);
    s.prepare();
    lap(&SimplifyStats::t_prepare);
    std::size_t done = 0;
    if (opt.patch_phase) {
      std::vector<std::size_t> per_patch;
      std::uint64_t pass_limit = 0;  // the largest stage limit of the passes
      // The patches do a share of the collapses; a second pass on patches
      // shifted by half a patch takes the first pass's borders; the rounds
      // are left the second pass's borders and the mesh-wide choice of the
      // last collapses.
      for (std::size_t pass = 0; pass < opt.pass_shares.size(); ++pass) {
        const auto want = static_cast<std::size_t>(opt.pass_shares[pass] * static_cast<double>(work));
        if (want <= done) continue;
        const std::uint32_t offset = pass % 2 ? std::uint32_t{1} << (opt.patch_shift - 1) : 0;
        done += s.patch_phase(opt.patch_shift, offset, want - done, per_patch, kNoKey, &pass_limit);
      }
      lap(&SimplifyStats::t_patches);
      // The merge levels: pairs of patches, then fours, ..., each to its
      // share, so the borders of the levels below are worked in parallel.
      for (std::size_t lv = 0; lv < opt.level_shares.size(); ++lv) {
        const std::uint32_t shift = opt.patch_shift + 1 + static_cast<std::uint32_t>(lv);
        if (shift >= 31 || (std::uint64_t{mw.no_allocated_vertices()} >> shift) == 0) break;
        const auto want = static_cast<std::size_t>(opt.level_shares[lv] * static_cast<double>(work));
        std::size_t more = 0;
        if (want > done) {
          std::vector<std::size_t> level_per_patch;
          more = s.patch_phase(shift, 0, want - done, level_per_patch,
                               opt.level_ceiling ? pass_limit : kNoKey);
        }
        done += more;
        if (stats) stats->level_collapses.push_back(more);
      }
      lap(&SimplifyStats::t_levels);
      if (opt.final_sequential && done < work) {
        // The final pass is sequential: the write-back of everything it
        // cannot change any more runs beside it (on the other threads).
        if (renumbered_ok && opt.overlap_write_back) {
          split.emplace(SplitWriteBack{m, w, r, {}, {}, {}, {}});
          split->start();
          early.run([&] { split->part(0); });
        }
        std::vector<std::size_t> one;
        std::size_t more = 0;
        try {
          more = s.patch_phase(31, 0, work - done, one);
        } catch (...) {
          // Only an allocation can fail here. m gets its arrays back (with
          // the entries part(0) wrote: ids in range, so the mesh stays safe
          // to destroy or overwrite, though not a valid result).
          early.wait();
          if (split) {
            detail_access::restore_arrays(m, std::move(split->a));
            split.reset();
          }
          throw;
        }
        early.wait();
        done += more;
        if (stats) stats->final_collapses = more;
      }
      lap(&SimplifyStats::t_final);
      if (stats) {
        stats->patch_collapses = done;
        stats->patches = 0;
        for (std::uint32_t p = 0; p < per_patch.size(); ++p)
          if ((std::uint64_t{p} << opt.patch_shift) < m.no_vertices()) ++stats->patches;
      }
    }
    // After the final sequential pass nothing is left that the rounds could
    // take (the same checks on the same mesh), so they run only without it.
    const bool sequential_done = opt.patch_phase && opt.final_sequential;
    if (opt.rounds && !sequential_done && done < work) {
      const std::size_t more = s.run(work - done);
      if (stats) {
        stats->round_collapses = more;
        stats->rounds = s.rounds;
      }
      lap(&SimplifyStats::t_rounds);
    }
    if (stats) {
      stats->heap_pops = s.counts[0];
      stats->stale_pops = s.counts[1];
      stats->outside_pops = s.counts[2];
      stats->failed_checks = s.counts[3];
    }
  }
  if (split) split->finish(w);
  else if (renumbered_ok) write_back(m, w, r);
  lap(&SimplifyStats::t_write_back);
}

}  // namespace detail

void quadric_simplify(Manifold& m, double keep_fraction, double singular_thresh,
                      double error_thresh) {
  detail::one_thread_below(m.no_allocated_halfedges(), detail::kSimplifyOneThreadBelow, [&] {
    detail::quadric_simplify_with(m, keep_fraction, singular_thresh, error_thresh, detail::SimplifyOptions{},
                                  nullptr);
  });
}

}  // namespace hmesh
