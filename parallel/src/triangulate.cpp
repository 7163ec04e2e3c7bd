// Triangulation by growing the mesh's own arrays.
//
// Pass 1 (one task per face) decides how each face is cut and counts its
// diagonals k_f; an exclusive scan gives offsets o_f. The arrays are then
// moved out of the mesh and grown: diagonal j of face f is edge E + o_f + j,
// the first piece of f keeps face id f and piece t >= 1 becomes face
// F + o_f + t - 1. Old halfedges keep their ids (and targets), so vertices
// keep their outgoing halfedges and uncut faces need no writes. Pass 2 relinks
// the cut faces (quads directly, larger faces from the cuts pass 1 kept, since
// pass 2 edits the arrays pass 1 read). Each slot is written by one task only:
// no locks, and a result independent of the thread count.
//
// A cut is described per face by local "sides": side s < d is the face's old
// halfedge s (from corner s to corner s + 1); side d + 2j (+1) is diagonal j in
// its first (second) direction, diagonal j running from corner dfrom[j] to
// dto[j] in its first direction.
#include "hmesh/triangulate.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_scan.h>

#include "carry_attributes.h"
#include "hmesh/errors.h"
#include "huge_pages.h"
#include "manifold_access.h"

namespace hmesh {
namespace {

constexpr std::uint32_t kNone = Manifold::kNone;
constexpr std::uint8_t kNoDiagonal = 0xff;
using detail::resize_huge;

/// May face f insert the edge u-v? Not if u == v, not if u and v are already
/// connected, and not if another face of lower id also has both as corners
/// (it might insert the same edge; the lower id wins, so no edge is doubled).
bool diagonal_allowed(const Manifold& m, std::uint32_t f, std::uint32_t u, std::uint32_t v) {
  if (u == v) return false;
  // Around u by next(opp(h)): next[h] and next[h ^ 1] share a cache line.
  const HalfEdgeID h0 = m.out(VertexID{u});
  HalfEdgeID h = h0;
  do {
    if (m.vert(h).index() == v) return false;
    const std::uint32_t g = m.face(h).index();
    if (g != kNone && g < f) {
      // The corners of g that are not u's neighbours: from vert(next(h)) to
      // the one before the neighbour vert(next(next(...))) = source(prev(h)).
      // (The neighbours are vert() of u's outgoing halfedges, all checked by
      // this walk; a quad has one such corner, a triangle none.)
      const HalfEdgeID stop = m.prev(h);
      for (HalfEdgeID x = m.next(h); m.next(x) != stop; x = m.next(x))
        if (m.vert(x).index() == v) return false;
    }
    h = m.next(m.opp(h));
  } while (h != h0);
  return true;
}

/// 4 sqrt(3) area / sum of squared sides: 1 for an equilateral triangle, 0 for a
/// degenerate one.
double quality(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e0 = b - a, e1 = c - b, e2 = a - c;
  const double s = e0.squaredNorm() + e1.squaredNorm() + e2.squaredNorm();
  if (!(s > 0)) return 0;
  return 2.0 * std::numbers::sqrt3 * e0.cross(e2).norm() / s;
}

/// Scratch and result of cutting one face.
struct Cut {
  // The face: halfedges (side s), corner vertices (corner s = source of side s)
  // and positions.
  std::vector<std::uint32_t> he, vtx;
  std::vector<Vec3> p;
  // Result: pieces as runs of sides, and the diagonals' end corners.
  std::vector<std::uint32_t> sides, piece_end, dfrom, dto;
  // Ear clipping state.
  std::vector<std::uint32_t> prv, nxt, out;
  std::vector<std::uint8_t> ear;  // 2 strict ear, 1 other corner, 0 excluded
  std::vector<double> score;
  // Shortest-diagonal state: a stack of pieces (corners and sides).
  std::vector<std::vector<std::uint32_t>> stack_c, stack_s;

  std::size_t degree() const { return vtx.size(); }
  std::size_t diagonals() const { return dfrom.size(); }
  bool chosen(std::uint32_t u, std::uint32_t v) const {
    for (std::size_t j = 0; j < dfrom.size(); ++j) {
      const std::uint32_t a = vtx[dfrom[j]], b = vtx[dto[j]];
      if ((a == u && b == v) || (a == v && b == u)) return true;
    }
    return false;
  }
};

void load_face(const Manifold& m, std::uint32_t f, Cut& c) {
  c.he.clear();
  c.vtx.clear();
  c.p.clear();
  c.sides.clear();
  c.piece_end.clear();
  c.dfrom.clear();
  c.dto.clear();
  const HalfEdgeID h0 = m.last(FaceID{f});
  HalfEdgeID h = h0;
  do {
    c.he.push_back(h.index());
    const VertexID v = m.source(h);
    c.vtx.push_back(v.index());
    c.p.push_back(m.pos(v));
    h = m.next(h);
  } while (h != h0);
}

void ear_clip(const Manifold& m, std::uint32_t f, Cut& c) {
  const std::uint32_t d = static_cast<std::uint32_t>(c.degree());
  const std::vector<Vec3>& P = c.p;
  Vec3 n = Vec3::Zero();  // Newell normal: orientation reference
  for (std::uint32_t i = 0; i < d; ++i) n += P[i].cross(P[i + 1 == d ? 0 : i + 1]);
  auto orient = [&](std::uint32_t a, std::uint32_t b, std::uint32_t x) {
    return (P[b] - P[a]).cross(P[x] - P[a]).dot(n);
  };
  c.prv.resize(d);
  c.nxt.resize(d);
  c.out.resize(d);
  c.ear.resize(d);
  c.score.resize(d);
  for (std::uint32_t i = 0; i < d; ++i) {
    c.prv[i] = i == 0 ? d - 1 : i - 1;
    c.nxt[i] = i + 1 == d ? 0 : i + 1;
    c.out[i] = i;
  }
  // Geometric status of corner i (whether the diagonal may be inserted is
  // checked when the corner is picked).
  auto classify = [&](std::uint32_t i) {
    const std::uint32_t a = c.prv[i], b = c.nxt[i];
    c.score[i] = quality(P[a], P[i], P[b]);
    if (!(orient(a, i, b) > 0)) {
      c.ear[i] = 1;
      return;
    }
    for (std::uint32_t j = c.nxt[b]; j != a; j = c.nxt[j]) {
      if (orient(a, i, j) >= 0 && orient(i, b, j) >= 0 && orient(b, a, j) >= 0) {
        c.ear[i] = 1;
        return;
      }
    }
    c.ear[i] = 2;
  };
  std::uint32_t head = 0;  // some remaining corner
  auto classify_all = [&] {
    std::uint32_t i = head;
    do {
      classify(i);
      i = c.nxt[i];
    } while (i != head);
  };
  classify_all();
  std::uint32_t remaining = d;
  bool fresh = true;  // statuses recomputed since the last clip
  while (remaining > 3) {
    std::uint32_t best = kNone;
    for (std::uint8_t level = 2; level >= 1 && best == kNone; --level) {
      for (;;) {
        std::uint32_t cand = kNone;
        std::uint32_t i = head;
        do {
          if (c.ear[i] == level &&
              (cand == kNone || c.score[i] > c.score[cand] || (c.score[i] == c.score[cand] && i < cand)))
            cand = i;
          i = c.nxt[i];
        } while (i != head);
        if (cand == kNone) break;
        const std::uint32_t u = c.vtx[c.prv[cand]], v = c.vtx[c.nxt[cand]];
        if (diagonal_allowed(m, f, u, v) && !c.chosen(u, v)) {
          best = cand;
          break;
        }
        c.ear[cand] = 0;
      }
      if (best == kNone && level == 2 && !fresh) {
        // Only the clipped ear's neighbours were updated; look again at every
        // corner before accepting a non-ear.
        classify_all();
        fresh = true;
        level = 3;  // retry strict ears
      }
    }
    if (best == kNone) break;  // nothing may be inserted: keep the rest as one face
    const std::uint32_t a = c.prv[best], b = c.nxt[best];
    const std::uint32_t j = static_cast<std::uint32_t>(c.dfrom.size());
    c.dfrom.push_back(b);
    c.dto.push_back(a);
    c.sides.insert(c.sides.end(), {c.out[a], c.out[best], d + 2 * j});
    c.piece_end.push_back(static_cast<std::uint32_t>(c.sides.size()));
    c.out[a] = d + 2 * j + 1;
    c.nxt[a] = b;
    c.prv[b] = a;
    head = a;
    --remaining;
    classify(a);
    classify(b);
    fresh = false;
  }
  std::uint32_t i = head;
  do {
    c.sides.push_back(c.out[i]);
    i = c.nxt[i];
  } while (i != head);
  c.piece_end.push_back(static_cast<std::uint32_t>(c.sides.size()));
}

void shortest_edge(const Manifold& m, std::uint32_t f, Cut& c) {
  const std::uint32_t d = static_cast<std::uint32_t>(c.degree());
  c.stack_c.resize(1);
  c.stack_s.resize(1);
  c.stack_c[0].resize(d);
  c.stack_s[0].resize(d);
  for (std::uint32_t i = 0; i < d; ++i) c.stack_c[0][i] = c.stack_s[0][i] = i;
  std::size_t top = 1;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> excluded;
  while (top > 0) {
    --top;
    std::vector<std::uint32_t> C = std::move(c.stack_c[top]), S = std::move(c.stack_s[top]);
    const std::uint32_t r = static_cast<std::uint32_t>(C.size());
    std::uint32_t ba = kNone, bb = kNone;
    excluded.clear();
    while (r > 3) {
      double best = 0;
      ba = kNone;
      for (std::uint32_t a = 0; a + 2 < r; ++a)
        for (std::uint32_t b = a + 2; b < r; ++b) {
          if (a == 0 && b + 1 == r) continue;  // adjacent
          if (std::find(excluded.begin(), excluded.end(), std::pair{a, b}) != excluded.end()) continue;
          const double l = (c.p[C[a]] - c.p[C[b]]).squaredNorm();
          if (ba == kNone || l < best) {
            best = l;
            ba = a;
            bb = b;
          }
        }
      if (ba == kNone) break;
      const std::uint32_t u = c.vtx[C[ba]], v = c.vtx[C[bb]];
      if (diagonal_allowed(m, f, u, v) && !c.chosen(u, v)) break;
      excluded.emplace_back(ba, bb);
      ba = kNone;
    }
    if (r <= 3 || ba == kNone) {
      c.sides.insert(c.sides.end(), S.begin(), S.end());
      c.piece_end.push_back(static_cast<std::uint32_t>(c.sides.size()));
      continue;
    }
    const std::uint32_t j = static_cast<std::uint32_t>(c.dfrom.size());
    c.dfrom.push_back(C[ba]);
    c.dto.push_back(C[bb]);
    if (c.stack_c.size() < top + 2) {
      c.stack_c.resize(top + 2);
      c.stack_s.resize(top + 2);
    }
    // Piece 2: corners b..r-1, 0..a; sides S[b..r-1], S[0..a-1], diagonal a -> b.
    std::vector<std::uint32_t>& c2 = c.stack_c[top + 1];
    std::vector<std::uint32_t>& s2 = c.stack_s[top + 1];
    c2.assign(C.begin() + bb, C.end());
    c2.insert(c2.end(), C.begin(), C.begin() + ba + 1);
    s2.assign(S.begin() + bb, S.end());
    s2.insert(s2.end(), S.begin(), S.begin() + ba);
    s2.push_back(d + 2 * j);
    // Piece 1: corners a..b; sides S[a..b-1], diagonal b -> a.
    std::vector<std::uint32_t>& c1 = c.stack_c[top];
    std::vector<std::uint32_t>& s1 = c.stack_s[top];
    c1.assign(C.begin() + ba, C.begin() + bb + 1);
    s1.assign(S.begin() + ba, S.begin() + bb);
    s1.push_back(d + 2 * j + 1);
    top += 2;
  }
}

/// The diagonal a quad gets: s for the one between corners s and s + 2 (s = 0
/// or 1), kNoDiagonal if neither may be inserted. Same choice as ear_clip /
/// shortest_edge make on a quad, without their scratch arrays.
std::uint8_t cut_quad(const Manifold& m, std::uint32_t f, bool clip_ear) {
  const HalfEdgeID h0 = m.last(FaceID{f});
  const HalfEdgeID h1 = m.next(h0), h2 = m.next(h1), h3 = m.next(h2);
  const std::uint32_t v[4] = {m.source(h0).index(), m.source(h1).index(), m.source(h2).index(),
                              m.source(h3).index()};
  const Vec3 p[4] = {m.pos(VertexID{v[0]}), m.pos(VertexID{v[1]}), m.pos(VertexID{v[2]}),
                     m.pos(VertexID{v[3]})};
  int allowed[2] = {-1, -1};  // per diagonal: unknown, no, yes
  auto may = [&](std::uint32_t s) {
    // diagonal_allowed(f, u, v) is symmetric in u and v; walk around the
    // larger id: subdivision numbers its new vertices last, and those have
    // short rings numbered close together (a Catmull-Clark face point has its
    // faces' halfedges side by side), so that ring is the cheaper one.
    const std::uint32_t a = v[s], b = v[s + 2];
    if (allowed[s] < 0) allowed[s] = diagonal_allowed(m, f, std::max(a, b), std::min(a, b)) ? 1 : 0;
    return allowed[s] == 1;
  };
  if (!clip_ear) {
    const double l0 = (p[0] - p[2]).squaredNorm(), l1 = (p[1] - p[3]).squaredNorm();
    const std::uint32_t first = l1 < l0 ? 1 : 0;
    if (may(first)) return static_cast<std::uint8_t>(first);
    if (may(1 - first)) return static_cast<std::uint8_t>(1 - first);
    return kNoDiagonal;
  }
  const Vec3 n = p[0].cross(p[1]) + p[1].cross(p[2]) + p[2].cross(p[3]) + p[3].cross(p[0]);
  auto orient = [&](int a, int b, int x) { return (p[b] - p[a]).cross(p[x] - p[a]).dot(n); };
  // Ear i: corner i with its neighbours a, b and the opposite corner o; level
  // 2 for a strict ear (convex, o not in its triangle), else 1.
  auto level_of = [&](int i) {
    const int a = (i + 3) & 3, b = (i + 1) & 3, o = (i + 2) & 3;
    const bool strict = orient(a, i, b) > 0 &&
                        !(orient(a, i, o) >= 0 && orient(i, b, o) >= 0 && orient(b, a, o) >= 0);
    return strict ? 2 : 1;
  };
  double score[4];
  for (int i = 0; i < 4; ++i) score[i] = quality(p[(i + 3) & 3], p[i], p[(i + 1) & 3]);
  // Ear i cuts the diagonal between corners i - 1 and i + 1, i.e. s = 1 - (i & 1).
  auto diagonal_of = [](int i) { return 1u - (static_cast<std::uint32_t>(i) & 1u); };
  // The usual case first: the best-shaped corner (ties by order) is a strict
  // ear whose diagonal may be inserted. It is then also the best strict ear,
  // the first the full search below would try. (Only for ordered scores: with
  // a NaN the scan is not a maximum.)
  int top = 0;
  bool ordered = score[0] == score[0];
  for (int i = 1; i < 4; ++i) {
    ordered = ordered && score[i] == score[i];
    if (score[i] > score[top]) top = i;
  }
  if (ordered && level_of(top) == 2 && may(diagonal_of(top)))
    return static_cast<std::uint8_t>(diagonal_of(top));
  int level[4];
  for (int i = 0; i < 4; ++i) level[i] = level_of(i);
  for (int want = 2; want >= 1; --want) {
    for (;;) {
      int cand = -1;
      for (int i = 0; i < 4; ++i)
        if (level[i] == want && (cand < 0 || score[i] > score[cand])) cand = i;
      if (cand < 0) break;
      const std::uint32_t s = diagonal_of(cand);
      if (may(s)) return static_cast<std::uint8_t>(s);
      level[cand] = 0;
    }
  }
  return kNoDiagonal;
}

void cut_face(const Manifold& m, std::uint32_t f, bool clip_ear, Cut& c) {
  load_face(m, f, c);
  if (clip_ear)
    ear_clip(m, f, c);
  else
    shortest_edge(m, f, c);
}

/// What pass 2 needs of a cut larger face.
struct Polygon {
  std::uint32_t f;
  std::vector<std::uint32_t> he, vtx, sides, piece_end, dfrom, dto;
};

Polygon polygon_of(std::uint32_t f, const Cut& c) {
  return Polygon{f, c.he, c.vtx, c.sides, c.piece_end, c.dfrom, c.dto};
}

}  // namespace

void triangulate(Manifold& m, bool clip_ear) {
  if (m.no_allocated_vertices() != m.no_vertices() || m.no_allocated_faces() != m.no_faces() ||
      m.no_allocated_edges() != m.no_edges())
    m.cleanup();
  const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::uint32_t ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const std::uint32_t nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  if (nf == 0) return;
  const std::uint32_t nh = 2 * ne;

  // Pass 1: per face the number of diagonals; for quads which one, for larger
  // faces the whole cut (kept per thread, then sorted by face).
  std::vector<std::uint32_t> off;
  std::vector<std::uint8_t> quad;
  resize_huge(off, std::size_t(nf) + 1);
  resize_huge(quad, nf);
  tbb::enumerable_thread_specific<std::vector<Polygon>> polygons_tls;
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 2048),
                    [&](const tbb::blocked_range<std::uint32_t>& r) {
                      Cut c;
                      std::vector<Polygon>* mine = nullptr;
                      for (std::uint32_t f = r.begin(); f != r.end(); ++f) {
                        const HalfEdgeID h = m.last(FaceID{f});
                        quad[f] = kNoDiagonal;
                        if (m.next(m.next(m.next(h))) == h) {
                          off[f] = 0;
                          continue;
                        }
                        if (m.next(m.next(m.next(m.next(h)))) == h) {
                          quad[f] = cut_quad(m, f, clip_ear);
                          off[f] = quad[f] == kNoDiagonal ? 0 : 1;
                          continue;
                        }
                        cut_face(m, f, clip_ear, c);
                        off[f] = static_cast<std::uint32_t>(c.diagonals());
                        if (c.diagonals() == 0) continue;
                        if (!mine) mine = &polygons_tls.local();
                        mine->push_back(polygon_of(f, c));
                      }
                    });
  const std::uint64_t total = tbb::parallel_scan(
      tbb::blocked_range<std::uint32_t>(0, nf, 16384), std::uint64_t{0},
      [&](const tbb::blocked_range<std::uint32_t>& r, std::uint64_t sum, bool final) {
        for (std::uint32_t f = r.begin(); f != r.end(); ++f) {
          const std::uint64_t k = off[f];
          if (final) off[f] = static_cast<std::uint32_t>(sum);
          sum += k;
        }
        return sum;
      },
      [](std::uint64_t a, std::uint64_t b) { return a + b; });
  if (total == 0) return;  // all triangles already (or nothing may be cut)
  if (2 * (std::uint64_t(ne) + total) >= kNone || std::uint64_t(nf) + total >= kNone)
    throw InvalidArgument("triangulate: the result exceeds 32-bit ids");
  off[nf] = static_cast<std::uint32_t>(total);
  const std::uint32_t k_all = static_cast<std::uint32_t>(total);
  const std::uint32_t ne2 = ne + k_all, nf2 = nf + k_all;
  std::vector<Polygon> polygons;
  for (std::vector<Polygon>& v : polygons_tls)
    for (Polygon& q : v) polygons.push_back(std::move(q));
  polygons_tls.clear();
  std::sort(polygons.begin(), polygons.end(),
            [](const Polygon& x, const Polygon& y) { return x.f < y.f; });

  // The old arrays grow in place: old halfedges, edges and faces keep their
  // slots (and targets), vertices their positions and outgoing halfedges; only
  // the links of cut faces change.
  MeshArrays a = detail_access::take_arrays(m);
  try {
    // Each array's copy runs on one thread (its released pages are reused by
    // that thread's next faults); the arrays grow side by side.
    const std::size_t nh2 = std::size_t(2) * ne2;
    tbb::parallel_invoke([&] { detail::grow_huge(a.he_vert, nh2); }, [&] { detail::grow_huge(a.he_next, nh2); },
                         [&] { detail::grow_huge(a.he_prev, nh2); }, [&] { detail::grow_huge(a.he_face, nh2); },
                         [&] { detail::grow_huge(a.f_last, nf2); });
  } catch (...) {  // out of memory: m as it was (shrinking does not allocate)
    for (auto* v : {&a.he_vert, &a.he_next, &a.he_prev, &a.he_face}) v->resize(nh);
    a.f_last.resize(nf);
    detail_access::restore_arrays(m, std::move(a));
    throw;
  }
  std::uint32_t* nx = a.he_next.data();
  std::uint32_t* pv = a.he_prev.data();
  std::uint32_t* vt = a.he_vert.data();
  std::uint32_t* fc = a.he_face.data();
  std::uint32_t* fl = a.f_last.data();
  auto link = [&](std::uint32_t x, std::uint32_t y) { nx[x] = y; pv[y] = x; };

  // Pass 2a: quads. Each task reads and writes only its face's halfedges and
  // its own new slots.
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& r) {
    for (std::uint32_t f = r.begin(); f != r.end(); ++f) {
      if (quad[f] == kNoDiagonal) continue;
      const std::uint32_t o = off[f];
      const std::uint32_t h0 = fl[f], h1 = nx[h0], h2 = nx[h1], h3 = nx[h2];
      const std::uint32_t h[4] = {h0, h1, h2, h3};
      const std::uint32_t s = quad[f], t = s + 2;  // diagonal between corners s and t
      const std::uint32_t D = 2 * (ne + o);        // runs s -> t
      vt[D] = vt[h[t - 1]];                        // corner t = target of side t - 1
      vt[D ^ 1u] = vt[h[(s + 3) & 3]];             // corner s
      const std::uint32_t f1 = nf + o;
      // Sides s, s + 1 stay linked and in f; sides t, t + 1 stay linked.
      link(h[s + 1], D ^ 1u);
      link(D ^ 1u, h[s]);
      fc[D ^ 1u] = f;
      fl[f] = h[s];
      link(h[(t + 1) & 3], D);
      link(D, h[t]);
      fc[h[t]] = fc[h[(t + 1) & 3]] = fc[D] = f1;
      fl[f1] = h[t];
    }
  });
  // Pass 2b: larger faces, from the cuts of pass 1.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, polygons.size(), 64),
                    [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<std::uint32_t> g;
    for (std::size_t q = r.begin(); q != r.end(); ++q) {
      const Polygon& c = polygons[q];
      const std::uint32_t f = c.f, o = off[f], k = off[f + 1] - o;
      HMESH_ASSERT(c.dfrom.size() == k);
      const std::uint32_t d = static_cast<std::uint32_t>(c.he.size());
      for (std::uint32_t j = 0; j < k; ++j) {
        const std::uint32_t D = 2 * (ne + o + j);
        vt[D] = c.vtx[c.dto[j]];
        vt[D ^ 1u] = c.vtx[c.dfrom[j]];
      }
      std::uint32_t begin = 0;
      for (std::size_t t = 0; t < c.piece_end.size(); ++t) {
        const std::uint32_t end = c.piece_end[t];
        const std::uint32_t face = t == 0 ? f : nf + o + static_cast<std::uint32_t>(t) - 1;
        g.clear();
        for (std::uint32_t i = begin; i < end; ++i) {
          const std::uint32_t sd = c.sides[i];
          g.push_back(sd < d ? c.he[sd] : 2 * (ne + o) + (sd - d));
        }
        for (std::size_t i = 0; i < g.size(); ++i) {
          link(g[i], g[i + 1 == g.size() ? 0 : i + 1]);
          fc[g[i]] = face;
        }
        fl[face] = g[0];
        begin = end;
      }
    }
  });

  if (m.vertex_attributes().empty() && m.halfedge_attributes().empty() &&
      m.edge_attributes().empty() && m.face_attributes().empty()) {
    // No attributes to carry: the alive flags grow in place too (the vertices'
    // stay as they are).
    std::vector<std::uint8_t> ea = detail_access::take_edge_alive(m);
    std::vector<std::uint8_t> fa = detail_access::take_face_alive(m);
    try {
      detail::grow_huge(ea, ne2, std::uint8_t{1});
      detail::grow_huge(fa, nf2, std::uint8_t{1});
    } catch (...) {  // out of memory: fall back to a new mesh below
      ea.clear();
      fa.clear();
    }
    if (ea.size() == ne2 && fa.size() == nf2) {
      detail_access::restore_grown_arrays(m, std::move(a), std::move(ea), std::move(fa));
      return;
    }
  }
  Manifold r = Manifold::from_arrays(std::move(a));
  using detail::AttrKind;
  if (!m.vertex_attributes().empty())
    detail::carry_attributes(m.vertex_attributes(), r, AttrKind::Vertex, nv,
                             [](std::uint32_t v) { return v; });
  if (!m.halfedge_attributes().empty())
    detail::carry_attributes(m.halfedge_attributes(), r, AttrKind::HalfEdge, 2 * std::size_t(ne2),
                             [nh](std::uint32_t h) { return h < nh ? h : kNone; });
  if (!m.edge_attributes().empty())
    detail::carry_attributes(m.edge_attributes(), r, AttrKind::Edge, ne2,
                             [ne](std::uint32_t e) { return e < ne ? e : kNone; });
  if (!m.face_attributes().empty()) {
    // Parent face of each new face: by binary search in the offsets.
    detail::carry_attributes(m.face_attributes(), r, AttrKind::Face, nf2, [&](std::uint32_t x) {
      if (x < nf) return x;
      const std::uint32_t k = x - nf;
      // The face f with off[f] <= k < off[f + 1].
      return static_cast<std::uint32_t>(std::upper_bound(off.begin(), off.end(), k) - off.begin() - 1);
    });
  }
  m = std::move(r);
}

}  // namespace hmesh
