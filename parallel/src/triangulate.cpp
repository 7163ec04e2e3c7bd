// Triangulation by growing the mesh's own arrays.
//
// Pass 1 decides how each face is cut (one code byte per face: a quad's
// diagonal, or "a larger face whose cut is kept", or nothing) and counts the
// diagonals of each fixed block of faces; a scan over the blocks gives each
// block's offset, and a face's offset o_f is its block's plus the diagonals of
// the block's earlier faces (pass 2 counts them as it goes). The arrays are
// then moved out of the mesh and grown: diagonal j of face f is edge
// E + o_f + j, the first piece of f keeps face id f and piece t >= 1 becomes
// face F + o_f + t - 1. Old halfedges keep their ids (and targets), so vertices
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
#include <cstring>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <emmintrin.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/enumerable_thread_specific.h>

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

// Faces are handled in fixed blocks of kBlock (one task each; the diagonal
// counts are summed per block, and pass 2 numbers a block's diagonals in face
// order from the block's offset), and within a block in batches of kBatch
// whose dependent reads (the face's halfedge chain, its corners' positions,
// the first step of the ring walk) are issued for the whole batch, level by
// level, so the misses of different faces overlap.
constexpr std::uint32_t kBlock = 4096;
constexpr std::uint32_t kBatch = 32;

/// A batch of quads' corner positions (corner k of quad i at x[k][i], ...;
/// lanes that are no quad hold zeros) and what first_diagonal() needs of
/// them: Newell normals and the corners' shape scores.
struct QuadBatch {
  double x[4][kBatch], y[4][kBatch], z[4][kBatch];
  double nx[kBatch], ny[kBatch], nz[kBatch];
  double score[4][kBatch];
  // The ear-clipping diagonal where the best-shaped corner is a strict ear
  // (first_diagonal()'s usual case), else kUndecided.
  std::uint8_t pick[kBatch];
};
constexpr std::uint8_t kUndecided = 2;

/// Newell normals and scores of all lanes of q, with the operations of
/// first_diagonal()'s Newell sum and of quality() in the same order (Eigen
/// sums a 3-vector's products as (x + y) + z and adds the four cross products
/// left to right), so with the same bits; then each lane's pick: the diagonal
/// first_diagonal() returns when its usual case holds, else kUndecided.
/// Written lane by lane so that it vectorises (square roots through SSE2,
/// correctly rounded like sqrt()), and cloned for AVX2, which has no fused
/// multiply-add, so rounds the same.
__attribute__((target_clones("avx2", "default")))
void quad_batch_geometry(QuadBatch& q) {
  double cn[4][kBatch], ss[4][kBatch];
  for (std::uint32_t i = 0; i < kBatch; ++i) {
    double sx = 0, sy = 0, sz = 0;
    for (int k = 0; k < 4; ++k) {
      const int l = (k + 1) & 3;
      const double ax = q.x[k][i], ay = q.y[k][i], az = q.z[k][i];
      const double bx = q.x[l][i], by = q.y[l][i], bz = q.z[l][i];
      const double cx = ay * bz - az * by, cy = az * bx - ax * bz, cz = ax * by - ay * bx;
      if (k == 0) {
        sx = cx;
        sy = cy;
        sz = cz;
      } else {
        sx += cx;
        sy += cy;
        sz += cz;
      }
    }
    q.nx[i] = sx;
    q.ny[i] = sy;
    q.nz[i] = sz;
    for (int k = 0; k < 4; ++k) {
      // quality(a, b, c) for a, b, c = corners k - 1, k, k + 1.
      const int ka = (k + 3) & 3, kc = (k + 1) & 3;
      const double e0x = q.x[k][i] - q.x[ka][i], e0y = q.y[k][i] - q.y[ka][i], e0z = q.z[k][i] - q.z[ka][i];
      const double e1x = q.x[kc][i] - q.x[k][i], e1y = q.y[kc][i] - q.y[k][i], e1z = q.z[kc][i] - q.z[k][i];
      const double e2x = q.x[ka][i] - q.x[kc][i], e2y = q.y[ka][i] - q.y[kc][i], e2z = q.z[ka][i] - q.z[kc][i];
      ss[k][i] = ((e0x * e0x + e0y * e0y) + e0z * e0z) + ((e1x * e1x + e1y * e1y) + e1z * e1z) +
                 ((e2x * e2x + e2y * e2y) + e2z * e2z);
      const double cx = e0y * e2z - e0z * e2y, cy = e0z * e2x - e0x * e2z, cz = e0x * e2y - e0y * e2x;
      cn[k][i] = (cx * cx + cy * cy) + cz * cz;
    }
  }
  for (int k = 0; k < 4; ++k)
    for (std::uint32_t i = 0; i < kBatch; i += 2) _mm_storeu_pd(&cn[k][i], _mm_sqrt_pd(_mm_loadu_pd(&cn[k][i])));
  for (int k = 0; k < 4; ++k)
    for (std::uint32_t i = 0; i < kBatch; ++i) {
      const double v = 2.0 * std::numbers::sqrt3 * cn[k][i] / ss[k][i];
      q.score[k][i] = ss[k][i] > 0 ? v : 0.0;
    }
  // first_diagonal()'s usual case, lane by lane: the best-shaped corner t
  // (the first of equal scores; no NaN among them) is a strict ear. The four
  // orientations are first_diagonal()'s level_of(t) with the same operands in
  // the same order (Eigen's cross product is (a1 b2 - a2 b1, a2 b0 - a0 b2,
  // a0 b1 - a1 b0), its dot product (x + y) + z), so they have the same signs.
  // (GCC vector types: four lanes per operation, 256-bit in the AVX2 clone,
  // two 128-bit halves in the default one; each operation rounds as scalar.)
  using D4 = double __attribute__((vector_size(32)));
  using M4 = std::int64_t __attribute__((vector_size(32)));  // lane masks: -1 or 0
  auto load = [](const double* x) {
    D4 r;
    std::memcpy(&r, x, sizeof r);
    return r;
  };
  for (std::uint32_t i = 0; i < kBatch; i += 4) {
    const D4 s0 = load(&q.score[0][i]), s1 = load(&q.score[1][i]), s2 = load(&q.score[2][i]),
             s3 = load(&q.score[3][i]);
    const M4 ordered = (s0 == s0) & (s1 == s1) & (s2 == s2) & (s3 == s3);
    // t = the first corner of the largest score (as first_diagonal()'s scan).
    const M4 g1 = s1 > s0;
    const D4 b1 = g1 ? s1 : s0;
    const M4 g2 = s2 > b1;
    const D4 b2 = g2 ? s2 : b1;
    const M4 t3 = s3 > b2, t2 = g2 & ~t3, t1 = g1 & ~g2 & ~t3, t0 = ~(t1 | t2 | t3);
    // Corner t + r of each lane.
    auto at = [&](const double (&w)[4][kBatch], int r) {
      const D4 w0 = load(&w[r & 3][i]), w1 = load(&w[(r + 1) & 3][i]), w2 = load(&w[(r + 2) & 3][i]),
               w3 = load(&w[(r + 3) & 3][i]);
      return t0 ? w0 : t1 ? w1 : t2 ? w2 : w3;
    };
    const D4 ax = at(q.x, 3), ay = at(q.y, 3), az = at(q.z, 3);
    const D4 cx = at(q.x, 0), cy = at(q.y, 0), cz = at(q.z, 0);
    const D4 bx = at(q.x, 1), by = at(q.y, 1), bz = at(q.z, 1);
    const D4 ox = at(q.x, 2), oy = at(q.y, 2), oz = at(q.z, 2);
    const D4 nx = load(&q.nx[i]), ny = load(&q.ny[i]), nz = load(&q.nz[i]);
    // orient(p, r, x) = (r - p).cross(x - p).dot(n)
    auto orient = [&](D4 px, D4 py, D4 pz, D4 rx, D4 ry, D4 rz, D4 xx, D4 xy, D4 xz) {
      const D4 dx = rx - px, dy = ry - py, dz = rz - pz;
      const D4 ex = xx - px, ey = xy - py, ez = xz - pz;
      const D4 kx = dy * ez - dz * ey, ky = dz * ex - dx * ez, kz = dx * ey - dy * ex;
      return (kx * nx + ky * ny) + kz * nz;
    };
    const D4 zero = {0.0, 0.0, 0.0, 0.0};
    const M4 convex = orient(ax, ay, az, cx, cy, cz, bx, by, bz) > zero;
    const M4 inside = (orient(ax, ay, az, cx, cy, cz, ox, oy, oz) >= zero) &
                      (orient(cx, cy, cz, bx, by, bz, ox, oy, oz) >= zero) &
                      (orient(bx, by, bz, ax, ay, az, ox, oy, oz) >= zero);
    // Ear t cuts the diagonal 1 - (t & 1).
    const M4 strict = ordered & convex & ~inside, odd = t1 | t3;
    for (int l = 0; l < 4; ++l)
      q.pick[i + l] = strict[l] ? (odd[l] ? 0 : 1) : kUndecided;
  }
}

/// The diagonal a quad with corner positions p (corners in order from
/// last(f)) tries first: s for the one between corners s and s + 2; n its
/// Newell normal and score its corners' quality() (ear clipping only). Both
/// rules try the other diagonal next and nothing else, so the quad gets the
/// first of the two that may be inserted. (Ear clipping tries every corner,
/// strict ears first, each level by falling score with ties by corner order,
/// and corners i and i + 2 cut the same diagonal, so only the first corner
/// tried matters; the shortest-diagonal rule tries the shorter one first.)
/// Same choice as ear_clip / shortest_edge make on a quad, without their
/// scratch arrays.
std::uint32_t first_diagonal(const Vec3 (&p)[4], bool clip_ear, const Vec3& n, const double (&score)[4]) {
  if (!clip_ear) {
    const double l0 = (p[0] - p[2]).squaredNorm(), l1 = (p[1] - p[3]).squaredNorm();
    return l1 < l0 ? 1 : 0;
  }
  auto orient = [&](int a, int b, int x) { return (p[b] - p[a]).cross(p[x] - p[a]).dot(n); };
  // Ear i: corner i with its neighbours a, b and the opposite corner o; level
  // 2 for a strict ear (convex, o not in its triangle), else 1.
  auto level_of = [&](int i) {
    const int a = (i + 3) & 3, b = (i + 1) & 3, o = (i + 2) & 3;
    const bool strict = orient(a, i, b) > 0 &&
                        !(orient(a, i, o) >= 0 && orient(i, b, o) >= 0 && orient(b, a, o) >= 0);
    return strict ? 2 : 1;
  };
  // Ear i cuts the diagonal between corners i - 1 and i + 1, i.e. s = 1 - (i & 1).
  auto diagonal_of = [](int i) { return 1u - (static_cast<std::uint32_t>(i) & 1u); };
  // The usual case first: the best-shaped corner (ties by order) is a strict
  // ear, so it is also the best strict ear, the first corner tried. (Only for
  // ordered scores: with a NaN the scan is not a maximum.)
  int top = 0;
  bool ordered = score[0] == score[0];
  for (int i = 1; i < 4; ++i) {
    ordered = ordered && score[i] == score[i];
    if (score[i] > score[top]) top = i;
  }
  if (ordered && level_of(top) == 2) return diagonal_of(top);
  int level[4];
  for (int i = 0; i < 4; ++i) level[i] = level_of(i);
  for (int want = 2; want >= 1; --want) {
    int cand = -1;
    for (int i = 0; i < 4; ++i)
      if (level[i] == want && (cand < 0 || score[i] > score[cand])) cand = i;
    if (cand >= 0) return diagonal_of(cand);
  }
  return 0;  // not reached: every corner has level 1 or 2
}

/// One step of the walks below: false if the ring's halfedge h rules v out
/// (h points to v, or a lower face than f on h has v as a corner that is not
/// a neighbour of the ring's centre; see diagonal_allowed).
inline bool ring_step_allows(const std::uint32_t* nx, const std::uint32_t* pv, const std::uint32_t* vt,
                             const std::uint32_t* fc, std::uint32_t f, std::uint32_t h, std::uint32_t v) {
  if (vt[h] == v) return false;
  const std::uint32_t g = fc[h];
  if (g != kNone && g < f) {
    const std::uint32_t stop = pv[h];
    for (std::uint32_t x = nx[h]; nx[x] != stop; x = nx[x])
      if (vt[x] == v) return false;
  }
  return true;
}

/// ring_allows(nx, pv, vt, fc, f, hs, v) for a halfedge hs of f whose target
/// is not v, from h1 = nx[hs ^ 1] on: the walk's first step (hs) can only
/// fail by vt[hs] == v, since its face fc[hs] = f is not lower than f, so the
/// caller compares that from the corners it has and the walk starts at the
/// second halfedge (whose lines the caller has prefetched).
bool ring_allows_after(const std::uint32_t* nx, const std::uint32_t* pv, const std::uint32_t* vt,
                       const std::uint32_t* fc, std::uint32_t f, std::uint32_t hs, std::uint32_t h1,
                       std::uint32_t v) {
  for (std::uint32_t h = h1; h != hs; h = nx[h ^ 1u])
    if (!ring_step_allows(nx, pv, vt, fc, f, h, v)) return false;
  return true;
}

/// diagonal_allowed(m, f, u, v) for the vertex u that hs leaves, on the raw
/// arrays: the same walk around u (h -> next(opp(h))), started at hs instead
/// of out(u). The walk visits the same cycle of outgoing halfedges whatever
/// its start, and the answer is a property of the whole cycle (no halfedge
/// points to v, no lower face than f has v as a corner), so it is the same.
/// u == v is the caller's test.
bool ring_allows(const std::uint32_t* nx, const std::uint32_t* pv, const std::uint32_t* vt,
                 const std::uint32_t* fc, std::uint32_t f, std::uint32_t hs, std::uint32_t v) {
  return ring_step_allows(nx, pv, vt, fc, f, hs, v) && ring_allows_after(nx, pv, vt, fc, f, hs, nx[hs ^ 1u], v);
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

// Face codes of pass 1: 0 / 1 a quad's diagonal (corners s, s + 2),
// kNoDiagonal nothing to cut, kPolygon a larger face with its cut kept.
constexpr std::uint8_t kPolygon = 0xfe;

inline void prefetch(const void* p) { __builtin_prefetch(p); }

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
  const std::uint32_t nblocks = (nf - 1) / kBlock + 1;

  // Pass 1: per face its code, per block the number of diagonals; larger
  // faces are cut in full (kept per thread, then sorted by face).
  std::vector<std::uint8_t> code;
  resize_huge(code, nf);
  std::vector<std::uint64_t> boff(std::size_t(nblocks) + 1, 0);
  tbb::enumerable_thread_specific<std::vector<Polygon>> polygons_tls;
  {
    const std::uint32_t* NX = m.next_array().data();
    const std::uint32_t* PV = m.prev_array().data();
    const std::uint32_t* VT = m.vert_array().data();
    const std::uint32_t* FC = m.face_array().data();
    const std::uint32_t* FL = m.last_array().data();
    const Vec3* P = m.position_array().data();
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nblocks, 1),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
      Cut c;
      std::vector<Polygon>* mine = nullptr;
      // Two batches' chains and corners: the next batch's are read (and its
      // corners' positions prefetched) before this batch is worked on.
      std::uint32_t hbuf[2][kBatch][5], vbuf[2][kBatch][4], d1[kBatch], first[kBatch];
      QuadBatch qb;
      // The first five halfedges of each face of the batch at fb (a
      // triangle's repeat), level by level; a quad's corners (corner k =
      // source of side k = target of side k - 1) and their positions' lines.
      auto chains = [&](std::uint32_t fb, std::uint32_t n, std::uint32_t (&h)[kBatch][5],
                        std::uint32_t (&v)[kBatch][4]) {
        for (std::uint32_t i = 0; i < n; ++i) {
          h[i][0] = FL[fb + i];
          prefetch(NX + h[i][0]);
          prefetch(VT + h[i][0]);
        }
        for (int k = 1; k < 5; ++k)
          for (std::uint32_t i = 0; i < n; ++i) {
            h[i][k] = NX[h[i][k - 1]];
            prefetch(NX + h[i][k]);
            prefetch(VT + h[i][k]);
          }
        for (std::uint32_t i = 0; i < n; ++i) {
          if (h[i][3] == h[i][0] || h[i][4] != h[i][0]) continue;
          for (int k = 0; k < 4; ++k) {
            v[i][k] = VT[h[i][(k + 3) & 3]];
            const char* q = reinterpret_cast<const char*>(P + v[i][k]);
            prefetch(q);
            prefetch(q + sizeof(Vec3) - 1);
          }
        }
      };
      for (std::uint32_t b = r.begin(); b != r.end(); ++b) {
        const std::uint32_t f_end = std::min(nf, (b + 1) * kBlock);
        std::uint64_t k_block = 0;
        chains(b * kBlock, std::min(kBatch, f_end - b * kBlock), hbuf[0], vbuf[0]);
        for (std::uint32_t fb = b * kBlock, j = 0; fb < f_end; fb += kBatch, ++j) {
          const std::uint32_t n = std::min(kBatch, f_end - fb);
          if (f_end - fb > kBatch)
            chains(fb + kBatch, std::min(kBatch, f_end - fb - kBatch), hbuf[(j + 1) & 1], vbuf[(j + 1) & 1]);
          std::uint32_t(&h)[kBatch][5] = hbuf[j & 1];
          std::uint32_t(&v)[kBatch][4] = vbuf[j & 1];
          // Quads: the diagonal to try first, and the first step of its walk.
          for (std::uint32_t i = 0; i < kBatch; ++i) {
            const bool is_quad = i < n && h[i][3] != h[i][0] && h[i][4] == h[i][0];
            for (int k = 0; k < 4; ++k) {
              const Vec3 x = is_quad ? P[v[i][k]] : Vec3::Zero();
              qb.x[k][i] = x[0];
              qb.y[k][i] = x[1];
              qb.z[k][i] = x[2];
            }
          }
          if (clip_ear) quad_batch_geometry(qb);
          for (std::uint32_t i = 0; i < n; ++i) {
            if (h[i][3] == h[i][0] || h[i][4] != h[i][0]) continue;
            std::uint32_t s = clip_ear ? qb.pick[i] : kUndecided;
            if (s == kUndecided) {
              const Vec3 p[4] = {P[v[i][0]], P[v[i][1]], P[v[i][2]], P[v[i][3]]};
              const double score[4] = {qb.score[0][i], qb.score[1][i], qb.score[2][i], qb.score[3][i]};
              s = first_diagonal(p, clip_ear, Vec3(qb.nx[i], qb.ny[i], qb.nz[i]), score);
            }
            d1[i] = s;
            // The walk goes around the end with the larger id: subdivision
            // numbers its new vertices last, and those have short rings
            // numbered close together (a Catmull-Clark face point has its
            // faces' halfedges side by side), so that ring is the cheaper one.
            const std::uint32_t corner = v[i][s] > v[i][s + 2] ? s : s + 2;
            const std::uint32_t x = NX[h[i][corner] ^ 1u];
            prefetch(NX + x);
            prefetch(PV + x);
            prefetch(VT + x);
            prefetch(FC + x);
            first[i] = x;
          }
          for (std::uint32_t i = 0; i < n; ++i) {
            const std::uint32_t f = fb + i;
            if (h[i][3] == h[i][0]) {  // triangle
              code[f] = kNoDiagonal;
              continue;
            }
            if (h[i][4] == h[i][0]) {  // quad
              auto may = [&](std::uint32_t s) {
                const std::uint32_t a = v[i][s], bb = v[i][s + 2];
                if (a == bb) return false;
                return a > bb ? ring_allows(NX, PV, VT, FC, f, h[i][s], bb)
                              : ring_allows(NX, PV, VT, FC, f, h[i][s + 2], a);
              };
              // The first diagonal as may(s), its walk from the halfedge
              // after f's own side (first[i], prefetched above); v[i][corner
              // + 1] is that side's target.
              const std::uint32_t s = d1[i], a = v[i][s], bb = v[i][s + 2];
              const std::uint32_t corner = a > bb ? s : s + 2, target = a > bb ? bb : a;
              bool first_ok = a != bb && v[i][(corner + 1) & 3] != target &&
                              ring_allows_after(NX, PV, VT, FC, f, h[i][corner], first[i], target);
              code[f] = first_ok ? static_cast<std::uint8_t>(s)
                                 : may(1 - s) ? static_cast<std::uint8_t>(1 - s) : kNoDiagonal;
              k_block += code[f] != kNoDiagonal;
              continue;
            }
            cut_face(m, f, clip_ear, c);
            if (c.diagonals() == 0) {
              code[f] = kNoDiagonal;
              continue;
            }
            code[f] = kPolygon;
            k_block += c.diagonals();
            if (!mine) mine = &polygons_tls.local();
            mine->push_back(polygon_of(f, c));
          }
        }
        boff[b + 1] = k_block;
      }
    });
  }
  for (std::uint32_t b = 0; b < nblocks; ++b) boff[b + 1] += boff[b];  // ~nf / 4096 blocks
  const std::uint64_t total = boff[nblocks];
  if (total == 0) return;  // all triangles already (or nothing may be cut)
  if (2 * (std::uint64_t(ne) + total) >= kNone || std::uint64_t(nf) + total >= kNone)
    throw InvalidArgument("triangulate: the result exceeds 32-bit ids");
  const std::uint32_t k_all = static_cast<std::uint32_t>(total);
  const std::uint32_t ne2 = ne + k_all, nf2 = nf + k_all;
  std::vector<Polygon> polygons;
  for (std::vector<Polygon>& pl : polygons_tls)
    for (Polygon& q : pl) polygons.push_back(std::move(q));
  polygons_tls.clear();
  std::sort(polygons.begin(), polygons.end(),
            [](const Polygon& x, const Polygon& y) { return x.f < y.f; });
  // The first polygon at or after face f.
  auto first_polygon = [&](std::uint32_t f) {
    return static_cast<std::size_t>(
        std::lower_bound(polygons.begin(), polygons.end(), f,
                         [](const Polygon& q, std::uint32_t x) { return q.f < x; }) -
        polygons.begin());
  };

  // The old arrays grow in place: old halfedges, edges and faces keep their
  // slots (and targets), vertices their positions and outgoing halfedges; only
  // the links of cut faces change.
  MeshArrays a = detail_access::take_arrays(m);
  try {
    // The arrays grow side by side, each on one task (its old pages moved
    // into the new storage, or copied where they cannot be), and their new
    // slots are left unset: pass 2 writes every one.
    const std::size_t nh2 = std::size_t(2) * ne2;
    tbb::parallel_invoke([&] { detail::grow_unset(a.he_vert, nh2); }, [&] { detail::grow_unset(a.he_next, nh2); },
                         [&] { detail::grow_unset(a.he_prev, nh2); }, [&] { detail::grow_unset(a.he_face, nh2); },
                         [&] { detail::grow_unset(a.f_last, nf2); });
  } catch (...) {  // out of memory: m as it was (shrinking does not allocate)
    for (auto* vec : {&a.he_vert, &a.he_next, &a.he_prev, &a.he_face}) vec->resize(nh);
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

  // Pass 2, per block: the block's diagonals are numbered in face order from
  // its offset. A quad's task reads and writes only its face's halfedges and
  // its own new slots; a larger face is relinked from the cut pass 1 kept.
  auto pass2 = [&] {
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nblocks, 1),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
      std::vector<std::uint32_t> g;
      std::uint32_t qf[kBatch], qo[kBatch], h[kBatch][4];
      for (std::uint32_t b = r.begin(); b != r.end(); ++b) {
        const std::uint32_t f_end = std::min(nf, (b + 1) * kBlock);
        std::uint32_t o = static_cast<std::uint32_t>(boff[b]);
        std::size_t q = first_polygon(b * kBlock);
        for (std::uint32_t fb = b * kBlock; fb < f_end; fb += kBatch) {
          const std::uint32_t fe = std::min(f_end, fb + kBatch);
          std::uint32_t n = 0;  // quads of this batch to cut
          for (std::uint32_t f = fb; f < fe; ++f) {
            const std::uint8_t cf = code[f];
            if (cf == kNoDiagonal) continue;
            if (cf != kPolygon) {
              qf[n] = f;
              qo[n] = o++;
              h[n][0] = fl[f];
              prefetch(nx + h[n][0]);
              ++n;
              continue;
            }
            const Polygon& c = polygons[q++];
            HMESH_ASSERT(c.f == f);
            const std::uint32_t k = static_cast<std::uint32_t>(c.dfrom.size());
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
            o += k;
          }
          for (int k = 1; k < 4; ++k)
            for (std::uint32_t i = 0; i < n; ++i) {
              h[i][k] = nx[h[i][k - 1]];
              prefetch(nx + h[i][k]);
            }
          // The other arrays' lines that the relinking below reads or writes
          // (pv at sides s and t, fc at sides t and t + 1, vt at sides s + 1
          // and t + 1; nx's are in cache from the chain).
          for (std::uint32_t i = 0; i < n; ++i) {
            const std::uint32_t s = code[qf[i]], t = s + 2, t1 = (t + 1) & 3;
            const std::uint32_t* hh = h[i];
            __builtin_prefetch(pv + hh[s], 1);
            __builtin_prefetch(pv + hh[t], 1);
            __builtin_prefetch(fc + hh[t], 1);
            __builtin_prefetch(fc + hh[t1], 1);
            prefetch(vt + hh[s + 1]);
            prefetch(vt + hh[t1]);
          }
          for (std::uint32_t i = 0; i < n; ++i) {
            const std::uint32_t f = qf[i], s = code[f], t = s + 2;  // diagonal between corners s and t
            const std::uint32_t* hh = h[i];
            const std::uint32_t D = 2 * (ne + qo[i]);  // runs s -> t
            vt[D] = vt[hh[t - 1]];                     // corner t = target of side t - 1
            vt[D ^ 1u] = vt[hh[(s + 3) & 3]];          // corner s
            const std::uint32_t f1 = nf + qo[i];
            // Sides s, s + 1 stay linked and in f; sides t, t + 1 stay linked.
            link(hh[s + 1], D ^ 1u);
            link(D ^ 1u, hh[s]);
            fc[D ^ 1u] = f;
            fl[f] = hh[s];
            link(hh[(t + 1) & 3], D);
            link(D, hh[t]);
            fc[hh[t]] = fc[hh[(t + 1) & 3]] = fc[D] = f1;
            fl[f1] = hh[t];
          }
        }
        HMESH_ASSERT(o == boff[b + 1]);
      }
    });
  };

  if (m.vertex_attributes().empty() && m.halfedge_attributes().empty() &&
      m.edge_attributes().empty() && m.face_attributes().empty()) {
    // No attributes to carry: the alive flags grow in place too (the vertices'
    // stay as they are), beside pass 2, which does not read them.
    std::vector<std::uint8_t> ea = detail_access::take_edge_alive(m);
    std::vector<std::uint8_t> fa = detail_access::take_face_alive(m);
    tbb::parallel_invoke(pass2, [&] {
      try {
        detail::grow_huge(ea, ne2, std::uint8_t{1});
        detail::grow_huge(fa, nf2, std::uint8_t{1});
      } catch (...) {  // out of memory: fall back to a new mesh below
        ea.clear();
        fa.clear();
      }
    });
    if (ea.size() == ne2 && fa.size() == nf2) {
      detail_access::restore_grown_arrays(m, std::move(a), std::move(ea), std::move(fa));
      return;
    }
  } else {
    pass2();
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
    // Parent face of each new face: the face f with off[f] <= k < off[f + 1]
    // for k = x - nf, by binary search in the per-face offsets (made here
    // from the codes, in pass 2's numbering).
    std::vector<std::uint32_t> off(std::size_t(nf) + 1);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nblocks, 1),
                      [&](const tbb::blocked_range<std::uint32_t>& br) {
      for (std::uint32_t b = br.begin(); b != br.end(); ++b) {
        std::uint32_t o = static_cast<std::uint32_t>(boff[b]);
        std::size_t q = first_polygon(b * kBlock);
        for (std::uint32_t f = b * kBlock; f < std::min(nf, (b + 1) * kBlock); ++f) {
          off[f] = o;
          if (code[f] == kPolygon)
            o += static_cast<std::uint32_t>(polygons[q++].dfrom.size());
          else if (code[f] != kNoDiagonal)
            ++o;
        }
      }
    });
    off[nf] = k_all;
    detail::carry_attributes(m.face_attributes(), r, AttrKind::Face, nf2, [&](std::uint32_t x) {
      if (x < nf) return x;
      const std::uint32_t k = x - nf;
      return static_cast<std::uint32_t>(std::upper_bound(off.begin(), off.end(), k) - off.begin() - 1);
    });
  }
  m = std::move(r);
}

}  // namespace hmesh
