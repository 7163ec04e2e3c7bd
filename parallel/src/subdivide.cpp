// Loop and Catmull-Clark subdivision built straight into new arrays.
//
// Numbering of the refined mesh (V, E, F: old counts; C: old face corners;
// o_f: exclusive prefix sum of the face degrees):
//  vertices   old v -> v; edge point of e -> V + e; face point of f -> V + E + f
//  halfedges  old h = 2e + s splits into first(h) (source -> edge point) and
//             second(h) (edge point -> target): 4e + {0, 3} and 4e + {2, 1},
//             so that 4e / 4e+1 and 4e+2 / 4e+3 are pairs (opp = h ^ 1);
//             inner edge of corner i of face f: halfedges 4E + 2 (o_f + i) + {0, 1}
//  faces      Loop: corner triangle i of f -> 4f + i, central triangle -> 4f + 3
//             CC:   quad at corner i of f -> o_f + i
// Every slot is written by exactly one task: the halves of a face halfedge and
// the face's inner edges by the face's task, the halves of a boundary halfedge
// by its edge's task. Hence no locks and a result independent of thread count.
#include "hmesh/subdivide.h"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <numbers>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include "hmesh/errors.h"
#include "huge_pages.h"
#include "par.h"

namespace hmesh {
namespace {

constexpr std::uint32_t kNone = Manifold::kNone;
enum class Scheme { Loop, CC };

using detail::par;
using detail::resize_huge;

inline std::uint32_t first_half(std::uint32_t h) { return (h & 1u) ? 2 * h + 1 : 2 * h; }
inline std::uint32_t second_half(std::uint32_t h) { return (h & 1u) ? 2 * h - 1 : 2 * h + 2; }

/// Arrays for a mesh of nh halfedges, nv vertices and nf faces (contents to
/// be written), with the huge-page hint. resize() zero-fills the index arrays
/// on the calling thread (hundreds of megabytes for a large result), so the
/// arrays are sized in tasks of their own, which the threads share.
MeshArrays new_arrays(std::size_t nh, std::size_t nv, std::size_t nf) {
  MeshArrays a;
  tbb::parallel_invoke([&] { resize_huge(a.he_next, nh); },
                       [&] { resize_huge(a.he_prev, nh); },
                       [&] { resize_huge(a.he_vert, nh); },
                       [&] { resize_huge(a.he_face, nh); },
                       [&] { resize_huge(a.v_out, nv); resize_huge(a.f_last, nf); },
                       [&] { resize_huge(a.pos, nv); });
  return a;
}

void compact(Manifold& m) {
  if (m.no_allocated_vertices() != m.no_vertices() || m.no_allocated_faces() != m.no_faces() ||
      m.no_allocated_edges() != m.no_edges())
    m.cleanup();
}

void require_triangles(const Manifold& m, const char* fn) {
  std::atomic<std::uint32_t> bad{kNone};
  par(m.no_allocated_faces(), [&](std::uint32_t f) {
    const HalfEdgeID h = m.last(FaceID{f});
    if (m.next(m.next(m.next(h))) != h) {
      std::uint32_t cur = bad.load(std::memory_order_relaxed);
      while (f < cur && !bad.compare_exchange_weak(cur, f)) {}
    }
  });
  if (const std::uint32_t f = bad.load(); f != kNone)
    throw InvalidArgument(std::string(fn) + ": face " + std::to_string(f) + " has " +
                          std::to_string(m.no_edges(FaceID{f})) +
                          " edges; Loop subdivision needs a triangle mesh (use cc_split or "
                          "triangulate first)");
}

// The two boundary neighbours of boundary vertex v (out(v) is a boundary halfedge).
inline void boundary_neighbours(const Manifold& m, VertexID v, std::uint32_t& a, std::uint32_t& b) {
  const HalfEdgeID h = m.out(v);
  a = m.vert(h).index();
  b = m.source(m.prev(h)).index();
}

inline bool on_boundary(const Manifold& m, VertexID v) {
  const HalfEdgeID h = m.out(v);
  return h.valid() && !m.face(h).valid();
}

/// Sum of the positions of v's neighbours (in ring order from out(v)); n gets
/// their number.
inline Vec3 ring_sum(const Manifold& m, VertexID v, const std::vector<Vec3>& p, int& n) {
  Vec3 sum = Vec3::Zero();
  n = 0;
  m.for_each_outgoing(v, [&](HalfEdgeID h) { sum += p[m.vert(h).index()]; ++n; });
  return sum;
}

// Loop's original weight (GEL's choice; Warren's simpler 3/(8n) is not used).
inline double loop_beta(int n) {
  const double c = 0.375 + 0.25 * std::cos(2.0 * std::numbers::pi / n);
  return (0.625 - c * c) / n;
}

/// The Loop vertex rule moved t times as far (t = 1: a refinement step's old
/// vertex; t = 2: the averaging sweep of loop_smooth and cc_smooth): a boundary
/// vertex goes to (1 - 2w) q + w (a + b) over its two boundary neighbours with
/// w = t / 8 (also Catmull-Clark's boundary rule), an interior one to
/// (1 - t n beta) q + t beta (sum of its ring).
inline Vec3 loop_vertex(const Manifold& m, VertexID v, const std::vector<Vec3>& p, double t) {
  const Vec3& q = p[v.index()];
  if (!m.face(m.out(v)).valid()) {
    std::uint32_t na, nb;
    boundary_neighbours(m, v, na, nb);
    const double w = 0.125 * t;
    return (1.0 - 2.0 * w) * q + w * (p[na] + p[nb]);
  }
  int n = 0;
  const Vec3 sum = ring_sum(m, v, p, n);
  const double b = loop_beta(n);
  return (1.0 - t * n * b) * q + t * b * sum;
}

/// Where a refinement puts its new vertices: edge points at V + e (if any),
/// face points at face_base + f (kNone: none).
struct NewPoints {
  bool edge_points;
  std::uint32_t face_base;
};

/// Interpolate (float types) or copy (integer types) vertex attribute `name` of
/// type T from m into r; returns false if the attribute is not of type T.
template <class T, bool kInterpolate>
bool carry_attribute(const Manifold& m, Manifold& r, const std::string& name, NewPoints np) {
  detail::AttributeArrayBase* base = m.vertex_attributes().find(name);
  if (base->type() != typeid(T)) return false;
  const auto& src = static_cast<const detail::AttributeArray<T>&>(*base);
  VertexAttribute<T> dst = r.add_vertex_attribute<T>(name, src.init());
  const std::vector<T>& a = src.data();
  T* d = dst.data();
  const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::uint32_t ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  par(nv, [&](std::uint32_t v) { d[v] = a[v]; });
  if constexpr (kInterpolate) {
    if (np.edge_points)
      par(ne, [&](std::uint32_t e) {
        d[nv + e] = 0.5 * (a[m.vert(HalfEdgeID{2 * e}).index()] + a[m.vert(HalfEdgeID{2 * e + 1}).index()]);
      });
    if (np.face_base != kNone)
      par(m.no_allocated_faces(), [&](std::uint32_t f) {
        T sum = a[m.vert(m.last(FaceID{f})).index()];
        int k = 1;
        for (HalfEdgeID h = m.next(m.last(FaceID{f})); h != m.last(FaceID{f}); h = m.next(h), ++k)
          sum = sum + a[m.vert(h).index()];
        d[np.face_base + f] = (1.0 / k) * sum;
      });
  }
  return true;
}

void carry_attributes(const Manifold& m, Manifold& r, NewPoints np) {
  for (const std::string& name : m.vertex_attributes().names()) {
    (void)(carry_attribute<double, true>(m, r, name, np) || carry_attribute<float, true>(m, r, name, np) ||
        carry_attribute<Vec3, true>(m, r, name, np) ||
        carry_attribute<int, false>(m, r, name, np) ||
        carry_attribute<std::uint32_t, false>(m, r, name, np) ||
        carry_attribute<std::int64_t, false>(m, r, name, np) ||
        carry_attribute<std::uint64_t, false>(m, r, name, np) ||
        carry_attribute<std::uint8_t, false>(m, r, name, np));
  }
}

Vec3 butterfly_point(const Manifold& m, std::uint32_t e, const std::vector<int>& val);

/// Build the split mesh of m (compact) under scheme s. With smooth, positions
/// follow the subdivision rules (for CC: GEL's cc_smooth mask applied to the
/// split mesh, written out in terms of the old mesh; face points stay at the
/// centroids, since the mask maps a face point to its face's centroid); otherwise old vertices stay, edge points are
/// midpoints and face points centroids. With butterfly_valence (Loop, not
/// smooth: butterfly_subdivide's table of interior valences) the edge points
/// are the butterfly points instead, computed in the same pass.
Manifold refine(const Manifold& m, Scheme s, bool smooth,
                const std::vector<int>* butterfly_valence = nullptr) {
  const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::uint32_t ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const std::uint32_t nf = static_cast<std::uint32_t>(m.no_allocated_faces());

  // Corner offsets: 3f for Loop (triangles checked), a prefix sum for CC.
  std::vector<std::uint32_t> off;
  std::uint64_t corners = 3ull * nf;
  if (s == Scheme::CC) {
    resize_huge(off, std::size_t(nf) + 1);
    par(nf, [&](std::uint32_t f) {
      off[f] = static_cast<std::uint32_t>(m.no_edges(FaceID{f}));
    });
    std::uint64_t acc = 0;
    for (std::uint32_t f = 0; f < nf; ++f) {
      const std::uint64_t d = off[f];
      off[f] = static_cast<std::uint32_t>(acc);
      acc += d;
    }
    corners = acc;
    off[nf] = static_cast<std::uint32_t>(acc);
  }
  const std::uint64_t nh_new = 4ull * ne + 2 * corners;
  const std::uint64_t nv_new = std::uint64_t(nv) + ne + (s == Scheme::CC ? nf : 0);
  if (nh_new >= kNone || nv_new >= kNone)
    throw InvalidArgument(std::string(s == Scheme::CC ? "cc" : "loop") +
                          " subdivision: the result exceeds 32-bit ids");
  const std::uint64_t nf_new = s == Scheme::CC ? corners : 4ull * nf;
  const std::uint32_t base = 4 * ne;  // first inner halfedge
  const std::uint32_t fp0 = nv + ne;  // first face point (CC)

  MeshArrays a = new_arrays(nh_new, nv_new, nf_new);
  std::uint32_t* nx = a.he_next.data();
  std::uint32_t* pv = a.he_prev.data();
  std::uint32_t* vt = a.he_vert.data();
  std::uint32_t* fc = a.he_face.data();
  Vec3* P = a.pos.data();
  const std::vector<Vec3>& p = m.position_array();
  auto link = [&](std::uint32_t x, std::uint32_t y) { nx[x] = y; pv[y] = x; };

  // Faces: topology of the halves of their halfedges and of their inner edges;
  // CC face points.
  par(nf, [&](std::uint32_t f) {
    const HalfEdgeID h0 = m.last(FaceID{f});
    if (s == Scheme::Loop) {
      const std::uint32_t k0 = base + 6 * f;
      HalfEdgeID h = h0;
      for (std::uint32_t i = 0; i < 3; ++i) {
        const HalfEdgeID hn = m.next(h);
        const std::uint32_t sh = second_half(h.index()), fh = first_half(hn.index());
        const std::uint32_t g = k0 + 2 * i, go = g ^ 1u, cf = 4 * f + i;
        link(sh, fh); link(fh, go); link(go, sh);
        fc[sh] = fc[fh] = fc[go] = cf;
        vt[g] = nv + (hn.index() >> 1);
        vt[go] = nv + (h.index() >> 1);
        link(g, k0 + 2 * ((i + 1) % 3));
        fc[g] = 4 * f + 3;
        a.f_last[cf] = sh;
        h = hn;
      }
      a.f_last[4 * f + 3] = k0;
    } else {
      const std::uint32_t o = off[f], d = off[f + 1] - o, c = fp0 + f;
      Vec3 centre = Vec3::Zero();
      HalfEdgeID h = h0;
      for (std::uint32_t i = 0; i < d; ++i) {
        const HalfEdgeID hn = m.next(h);
        const std::uint32_t sh = second_half(h.index()), fh = first_half(hn.index());
        const std::uint32_t k = base + 2 * (o + i), ko = k ^ 1u;
        const std::uint32_t kn = base + 2 * (o + (i + 1 == d ? 0 : i + 1));
        const std::uint32_t q = o + i;
        link(sh, fh); link(fh, kn); link(kn, ko); link(ko, sh);
        fc[sh] = fc[fh] = fc[kn] = fc[ko] = q;
        vt[k] = c;
        vt[ko] = nv + (h.index() >> 1);
        a.f_last[q] = sh;
        centre += p[m.vert(h).index()];
        h = hn;
      }
      P[c] = centre / d;
      a.v_out[c] = (base + 2 * o) ^ 1u;
    }
  });

  // Edges: targets of the halves, boundary halves, edge points.
  par(ne, [&](std::uint32_t e) {
    bool boundary = false;
    for (std::uint32_t sd = 0; sd < 2; ++sd) {
      const HalfEdgeID h{2 * e + sd};
      const std::uint32_t fh = first_half(h.index()), sh = second_half(h.index());
      vt[fh] = nv + e;
      vt[sh] = m.vert(h).index();
      if (!m.face(h).valid()) {
        boundary = true;
        nx[fh] = sh; pv[sh] = fh;
        nx[sh] = first_half(m.next(h).index());
        pv[fh] = second_half(m.prev(h).index());
        fc[fh] = fc[sh] = kNone;
      }
    }
    const HalfEdgeID h0{2 * e}, h1{2 * e + 1};
    a.v_out[nv + e] = m.face(h1).valid() ? second_half(h0.index()) : second_half(h1.index());
    const Vec3& pa = p[m.vert(h0).index()];
    const Vec3& pb = p[m.vert(h1).index()];
    if (butterfly_valence) {
      P[nv + e] = butterfly_point(m, e, *butterfly_valence);
    } else if (!smooth || boundary) {
      P[nv + e] = 0.5 * (pa + pb);
    } else if (s == Scheme::Loop) {
      P[nv + e] = 0.375 * (pa + pb) +
                  0.125 * (p[m.vert(m.next(h0)).index()] + p[m.vert(m.next(h1)).index()]);
    } else {
      // GEL's mask at the edge point of the split mesh (valence 4): 1/4 of
      // itself, 1/8 of each of its four neighbours (the ends and the two face
      // points), 1/16 of the four diagonal edge points.
      const Vec3 mt1 = 0.5 * (pa + p[m.vert(m.next(h0)).index()]);
      const Vec3 ms1 = 0.5 * (pb + p[m.source(m.prev(h0)).index()]);
      const Vec3 ms2 = 0.5 * (pb + p[m.vert(m.next(h1)).index()]);
      const Vec3 mt2 = 0.5 * (pa + p[m.source(m.prev(h1)).index()]);
      const Vec3& c1 = P[fp0 + m.face(h0).index()];
      const Vec3& c2 = P[fp0 + m.face(h1).index()];
      P[nv + e] = 0.125 * (pa + pb) + 0.125 * (pa + pb + c1 + c2) +
                  0.0625 * (mt1 + ms1 + ms2 + mt2);
    }
  });

  // Old vertices.
  par(nv, [&](std::uint32_t i) {
    const VertexID v{i};
    const HalfEdgeID ho = m.out(v);
    a.v_out[i] = ho.valid() ? first_half(ho.index()) : kNone;
    const Vec3& q = p[i];
    if (!smooth || !ho.valid()) {
      P[i] = q;
    } else if (!m.face(ho).valid() || s == Scheme::Loop) {
      P[i] = loop_vertex(m, v, p, 1.0);
    } else {
      // (Q + 2R + (n - 3) P) / n with R the mean of the edge midpoints.
      Vec3 usum = Vec3::Zero(), csum = Vec3::Zero();
      int n = 0;
      m.for_each_outgoing(v, [&](HalfEdgeID h) {
        usum += p[m.vert(h).index()];
        csum += P[fp0 + m.face(h).index()];
        ++n;
      });
      const double dn = n;
      P[i] = (1.0 - 3.0 / dn) * q + (dn * q + usum + csum) / (dn * dn);
    }
  });

  Manifold r = Manifold::from_arrays(std::move(a));
  if (!m.vertex_attributes().empty())
    carry_attributes(m, r, {true, s == Scheme::CC ? nv + ne : kNone});
  return r;
}

/// The averaging half of a step (loop_smooth / cc_smooth), one Jacobi sweep.
void smooth_sweep(const Manifold& m, Scheme s, std::vector<Vec3>& next) {
  const std::vector<Vec3>& p = m.position_array();
  par(m.no_allocated_vertices(), [&](std::uint32_t i) {
    const VertexID v{i};
    const HalfEdgeID ho = m.out(v);
    const Vec3& q = p[i];
    if (!m.vertex_in_use(v) || !ho.valid()) {
      next[i] = q;
    } else if (!m.face(ho).valid() || s == Scheme::Loop) {
      next[i] = loop_vertex(m, v, p, 2.0);
    } else {
      // GEL's Catmull-Clark mask, per incident face: A p + B * (its other
      // corners), A = (1 - 3/n) / n, B = 1/n^2. Around a vertex of quads this is
      // the CC vertex rule (Q + 2R + (n - 3) P) / n with the split mesh's
      // neighbours; the weights sum to 1 only on quads, so other faces are
      // normalised (GEL does not, and drifts towards the origin).
      const HalfEdgeID h0 = ho;
      int n = 0;
      m.for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
      const double A = (1.0 - 3.0 / n) / n, B = 1.0 / (double(n) * n);
      Vec3 sum = Vec3::Zero();
      double wsum = 0;
      bool quads = true;
      HalfEdgeID h = h0;
      do {
        Vec3 others = Vec3::Zero();
        int k = 0;
        for (HalfEdgeID g = h; m.vert(g) != v; g = m.next(g), ++k) others += p[m.vert(g).index()];
        quads = quads && k == 3;
        sum += A * q + B * others;
        wsum += A + B * k;
        h = m.opp(m.prev(h));
      } while (h != h0);
      next[i] = quads ? sum : Vec3(sum / wsum);
    }
  }, 2048);
}


// ---------------------------------------------------------------------------
// Root-3 and root-CC: a point in every face, then the old edges are flipped
// (root-3) or their two triangles merged into a quad (root-CC).
//
// Numbering (V, E, F, C as above; c(h) = o_f + i, the corner index of face
// halfedge h, i its place in its face):
//  vertices   old v -> v; face point of f -> V + f
//  edges      root-3: old edge e keeps id e (flipped or not); root-CC: the old
//             edges that stay (boundary, same face on both sides) get ids 0..K-1
//             by a prefix sum; then one spoke per corner, K + c(h) (K = E for
//             root-3), whose halfedges run src(h) -> face point (S_out) and back
//             (S_in)
//  faces      root-3: triangle c(h) per face halfedge h; root-CC: by a prefix
//             sum over the edges, one quad per merged edge, else one triangle
//             per face halfedge of the edge
// A flipped halfedge h runs from the face point of face(opp h) to that of
// face(h). Every halfedge is written only by the face that holds it.
// ---------------------------------------------------------------------------

enum class FacePointScheme { Root3, RootCC };

/// GEL's root-3 vertex rule (Kobbelt): (1 - n b) p + b * sum(neighbours) with
/// b = (4 - 2 cos(2 pi / n)) / (9 n).
inline double root3_beta(int n) {
  return (4.0 - 2.0 * std::cos(2.0 * std::numbers::pi / n)) / (9.0 * n);
}

Manifold face_point_refine(const Manifold& m, FacePointScheme scheme) {
  const bool root3 = scheme == FacePointScheme::Root3;
  const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::uint32_t ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const std::uint32_t nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  const std::uint32_t nh = 2 * ne;
  const char* name = root3 ? "root3_subdivide" : "rootCC_subdivide";

  // Corner offsets and the corner index of every face halfedge.
  std::vector<std::uint32_t> off, corner;
  resize_huge(off, std::size_t(nf) + 1);
  resize_huge(corner, nh);
  par(nf, [&](std::uint32_t f) { off[f] = static_cast<std::uint32_t>(m.no_edges(FaceID{f})); });
  std::uint64_t acc = 0;
  for (std::uint32_t f = 0; f < nf; ++f) {
    const std::uint64_t d = off[f];
    off[f] = static_cast<std::uint32_t>(acc);
    acc += d;
  }
  const std::uint64_t C = acc;
  if (2 * (std::uint64_t(ne) + C) >= kNone || std::uint64_t(nv) + nf >= kNone)
    throw InvalidArgument(std::string(name) + ": the result exceeds 32-bit ids");
  off[nf] = static_cast<std::uint32_t>(C);
  par(nf, [&](std::uint32_t f) {
    std::uint32_t c = off[f];
    const HalfEdgeID h0 = m.last(FaceID{f});
    HalfEdgeID h = h0;
    do {
      corner[h.index()] = c++;
      h = m.next(h);
    } while (h != h0);
  });

  // Which old edges change (flip / merge): a face on both sides, two different
  // faces, and (root-3) no lower edge between the same two faces, since that
  // edge's flip already joins their face points (GEL, flipping in id order,
  // refuses the later ones for the same reason).
  std::vector<std::uint8_t> change;
  resize_huge(change, ne);
  par(ne, [&](std::uint32_t e) {
    const HalfEdgeID h0{2 * e}, h1{2 * e + 1};
    const FaceID f = m.face(h0), g = m.face(h1);
    bool c = f.valid() && g.valid() && f != g;
    if (c && root3)
      for (HalfEdgeID x = m.next(h0); x != h0 && c; x = m.next(x))
        if ((x.index() >> 1) < e && m.face(m.opp(x)) == g) c = false;
    change[e] = c;
  });

  // Root-CC: ids of the kept edges and the first face of every edge.
  std::vector<std::uint32_t> kept, fo;
  std::uint32_t K = ne, nf_new = static_cast<std::uint32_t>(C);
  if (!root3) {
    resize_huge(kept, std::size_t(ne) + 1);
    resize_huge(fo, std::size_t(ne) + 1);
    par(ne, [&](std::uint32_t e) {
      kept[e] = change[e] ? 0 : 1;
      fo[e] = change[e] ? 1
                        : std::uint32_t(m.face(HalfEdgeID{2 * e}).valid()) +
                              std::uint32_t(m.face(HalfEdgeID{2 * e + 1}).valid());
    });
    std::uint32_t ka = 0, fa = 0;
    for (std::uint32_t e = 0; e < ne; ++e) {
      const std::uint32_t k = kept[e], f = fo[e];
      kept[e] = ka;
      fo[e] = fa;
      ka += k;
      fa += f;
    }
    kept[ne] = K = ka;
    fo[ne] = nf_new = fa;
  }
  const std::uint64_t nh_new = 2 * (std::uint64_t(K) + C);
  const std::uint32_t nv_new = nv + nf;
  const std::uint32_t S = 2 * K;  // first spoke halfedge
  auto s_out = [&](HalfEdgeID h) { return S + 2 * corner[h.index()]; };
  auto s_in = [&](HalfEdgeID h) { return S + 2 * corner[h.index()] + 1; };
  // New id of old halfedge h (of an unchanged edge for root-CC).
  auto same = [&](HalfEdgeID h) {
    return root3 ? h.index() : 2 * kept[h.index() >> 1] + (h.index() & 1u);
  };

  MeshArrays a = new_arrays(nh_new, nv_new, nf_new);
  std::uint32_t* nx = a.he_next.data();
  std::uint32_t* pv = a.he_prev.data();
  std::uint32_t* vt = a.he_vert.data();
  std::uint32_t* fc = a.he_face.data();
  Vec3* P = a.pos.data();
  const std::vector<Vec3>& p = m.position_array();
  // A face from its halfedges (in order) and their targets.
  auto face = [&](std::uint32_t id, std::initializer_list<std::uint32_t> hs,
                  std::initializer_list<std::uint32_t> vs) {
    const std::uint32_t* h = hs.begin();
    const std::uint32_t* v = vs.begin();
    const std::size_t n = hs.size();
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t x = h[i], y = h[i + 1 == n ? 0 : i + 1];
      nx[x] = y;
      pv[y] = x;
      fc[x] = id;
      vt[x] = v[i];
    }
    a.f_last[id] = h[n - 1];
  };

  // Faces: every new face made from the corners of an old face; face points.
  par(nf, [&](std::uint32_t f) {
    const std::uint32_t cf = nv + f;
    const HalfEdgeID h0 = m.last(FaceID{f});
    Vec3 centre = Vec3::Zero();
    std::uint32_t d = 0;
    HalfEdgeID h = h0;
    do {
      const std::uint32_t e = h.index() >> 1;
      const std::uint32_t va = m.source(h).index(), vb = m.vert(h).index();
      const HalfEdgeID o = m.opp(h);
      if (root3) {
        if (change[e]) {  // (a, cg, cf): a -> cg, cg -> cf, cf -> a
          const std::uint32_t cg = nv + m.face(o).index();
          face(corner[h.index()], {s_out(m.next(o)), h.index(), s_in(h)}, {cg, cf, va});
        } else {          // (a, b, cf)
          face(corner[h.index()], {h.index(), s_out(m.next(h)), s_in(h)}, {vb, cf, va});
        }
      } else if (!change[e]) {
        const std::uint32_t id = fo[e] + ((h.index() & 1u) && m.face(m.opp(h)).valid() ? 1 : 0);
        face(id, {same(h), s_out(m.next(h)), s_in(h)}, {vb, cf, va});
      } else if ((h.index() & 1u) == 0) {  // the quad (a, cg, b, cf), once per edge
        const std::uint32_t cg = nv + m.face(o).index();
        face(fo[e], {s_out(m.next(o)), s_in(o), s_out(m.next(h)), s_in(h)}, {cg, vb, cf, va});
      }
      centre += p[vb];
      ++d;
      h = m.next(h);
    } while (h != h0);
    P[cf] = centre / d;
    a.v_out[cf] = s_in(h0);
  });

  // Boundary halfedges keep their ends and their boundary successors.
  par(nh, [&](std::uint32_t i) {
    const HalfEdgeID h{i};
    if (m.face(h).valid()) return;
    const std::uint32_t x = same(h), y = same(m.next(h));
    nx[x] = y;
    pv[y] = x;
    fc[x] = kNone;
    vt[x] = m.vert(h).index();
  });

  // Old vertices: the root-3 rule inside; boundary and isolated vertices stay.
  par(nv, [&](std::uint32_t i) {
    const VertexID v{i};
    const HalfEdgeID ho = m.out(v);
    if (!ho.valid()) {
      a.v_out[i] = kNone;
      P[i] = p[i];
      return;
    }
    if (!m.face(ho).valid()) {
      a.v_out[i] = same(ho);
      P[i] = p[i];
      return;
    }
    a.v_out[i] = s_out(ho);
    int n = 0;
    const Vec3 sum = ring_sum(m, v, p, n);
    const double b = root3_beta(n);
    P[i] = (1.0 - n * b) * p[i] + b * sum;
  });

  Manifold r = Manifold::from_arrays(std::move(a));
  if (!m.vertex_attributes().empty()) carry_attributes(m, r, {false, nv});
  return r;
}

// ---------------------------------------------------------------------------
// Butterfly: Loop's connectivity, edge points from the modified butterfly
// stencils (Zorin, Schroeder and Sweldens 1996), old vertices stay.
// ---------------------------------------------------------------------------

/// Weight of the k-th neighbour (ccw from the other end of the edge) in the
/// stencil of an interior vertex of valence n >= 3 that is not regular or
/// whose partner is not; the vertex itself has weight 3/4.
inline double butterfly_weight(int n, int k) {
  if (n == 3) return k == 0 ? 5.0 / 12.0 : -1.0 / 12.0;
  if (n == 4) return k == 0 ? 3.0 / 8.0 : (k == 2 ? -1.0 / 8.0 : 0.0);
  const double t = 2.0 * std::numbers::pi * k / n;
  return (0.25 + std::cos(t) + 0.5 * std::cos(2.0 * t)) / n;
}

/// The butterfly stencil of halfedge h seen from its source v0 (valence n):
/// weight w0 on v0 and w(k) on the k-th neighbour counted ccw from vert(h).
template <class W>
Vec3 butterfly_half(const Manifold& m, HalfEdgeID h, double w0, W&& w) {
  const std::vector<Vec3>& p = m.position_array();
  Vec3 sum = w0 * p[m.source(h).index()];
  int k = 0;
  HalfEdgeID g = h;
  do {
    sum += w(k) * p[m.vert(g).index()];
    ++k;
    g = m.opp(m.prev(g));  // next outgoing halfedge ccw
  } while (g != h);
  return sum;
}

/// Valence of v if it is an interior vertex with a full stencil (>= 3), else 0.
inline int interior_valence(const Manifold& m, VertexID v) {
  if (on_boundary(m, v)) return 0;
  int n = 0;
  m.for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
  return n >= 3 ? n : 0;
}

Vec3 butterfly_point(const Manifold& m, std::uint32_t e, const std::vector<int>& val) {
  const std::vector<Vec3>& p = m.position_array();
  const HalfEdgeID h0{2 * e}, h1{2 * e + 1};
  const std::uint32_t a = m.vert(h1).index(), b = m.vert(h0).index();  // h0: a -> b
  if (!m.face(h0).valid() || !m.face(h1).valid()) {
    // Boundary edge: the four-point rule along the boundary curve.
    const HalfEdgeID hb = m.face(h0).valid() ? h1 : h0;  // boundary halfedge
    const std::uint32_t s = m.source(hb).index(), t = m.vert(hb).index();
    const std::uint32_t before = m.source(m.prev(hb)).index(), after = m.vert(m.next(hb)).index();
    if (before == t || after == s || before == after) return 0.5 * (p[s] + p[t]);
    return 0.5625 * (p[s] + p[t]) - 0.0625 * (p[before] + p[after]);
  }
  const int na = val[a], nb = val[b];
  auto extraordinary = [&](HalfEdgeID h, int n) {
    return butterfly_half(m, h, 0.75, [n](int k) { return butterfly_weight(n, k); });
  };
  if (na == 6 && nb == 6) {
    // The regular ten-point butterfly (the mean of the two ends' halves): 1/2
    // the ends, 1/8 the opposite corners c, d of the edge's two triangles,
    // -1/16 the four wings across the other edges of those triangles. Both
    // ends are interior, so every face named here exists.
    auto far = [&](HalfEdgeID h) { return p[m.vert(m.next(m.opp(h))).index()]; };
    const HalfEdgeID n0 = m.next(h0), n1 = m.next(h1);
    const Vec3& c = p[m.vert(n0).index()];
    const Vec3& d = p[m.vert(n1).index()];
    const Vec3 wings = (far(n0) + far(m.prev(h0))) + (far(n1) + far(m.prev(h1)));
    return 0.5 * (p[a] + p[b]) + 0.125 * (c + d) - 0.0625 * wings;
  }
  const bool ua = na >= 3 && na != 6, ub = nb >= 3 && nb != 6;
  if (ua && ub) return 0.5 * (extraordinary(h0, na) + extraordinary(h1, nb));
  if (ua) return extraordinary(h0, na);
  if (ub) return extraordinary(h1, nb);
  // One end regular, the other without a full stencil (boundary, valence < 3):
  // the regular end's stencil, written with the general formula.
  if (na == 6) return extraordinary(h0, 6);
  if (nb == 6) return extraordinary(h1, 6);
  return 0.5 * (p[a] + p[b]);
}

// Below this many allocated halfedges of the input the subdivisions run on
// one thread (detail::one_thread_below): on the 2-vCPU test machine two
// oneTBB threads against one took 1.07-1.23x the time on the 3.5 k-vertex
// bunny (20.9 k halfedges) and 1.25-1.35x on its loop subdivision (84 k;
// loop, Catmull-Clark and root-3), and 0.60-0.66x on the twice-subdivided
// bunny (334 k).
constexpr std::size_t kSubdivideOneThreadBelow = std::size_t{1} << 17;

template <class F>
void small_on_one_thread(const Manifold& m, const F& f) {
  detail::one_thread_below(m.no_allocated_halfedges(), kSubdivideOneThreadBelow, f);
}

}  // namespace

void loop_split(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    require_triangles(m, "loop_split");
    m = refine(m, Scheme::Loop, false);
  });
}

void loop_smooth(Manifold& m) {
  if (m.no_vertices() == 0) return;
  std::vector<Vec3> next;
  resize_huge(next, m.no_allocated_vertices());
  smooth_sweep(m, Scheme::Loop, next);
  m.swap_positions(next);
}

void loop_subdivide(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    require_triangles(m, "loop_subdivide");
    m = refine(m, Scheme::Loop, true);
  });
}

void cc_split(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    m = refine(m, Scheme::CC, false);
  });
}

void cc_smooth(Manifold& m, int iter) {
  if (iter < 0)
    throw InvalidArgument("cc_smooth: iter must be >= 0, got " + std::to_string(iter));
  if (iter == 0 || m.no_vertices() == 0) return;
  std::vector<Vec3> next;
  resize_huge(next, m.no_allocated_vertices());
  for (int i = 0; i < iter; ++i) {
    smooth_sweep(m, Scheme::CC, next);
    m.swap_positions(next);
  }
}

void cc_subdivide(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    m = refine(m, Scheme::CC, true);
  });
}

void root3_subdivide(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    m = face_point_refine(m, FacePointScheme::Root3);
  });
}

void rootCC_subdivide(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    m = face_point_refine(m, FacePointScheme::RootCC);
  });
}

void butterfly_subdivide(Manifold& m) {
  small_on_one_thread(m, [&] {
    compact(m);
    require_triangles(m, "butterfly_subdivide");
    const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
    std::vector<int> val;
    resize_huge(val, nv);
    par(nv, [&](std::uint32_t v) { val[v] = m.out(VertexID{v}).valid() ? interior_valence(m, VertexID{v}) : 0; });
    m = refine(m, Scheme::Loop, false, &val);
  });
}

void volume_preserving_cc_smooth(Manifold& m, int iter) {
  if (iter < 0)
    throw InvalidArgument("volume_preserving_cc_smooth: iter must be >= 0, got " +
                          std::to_string(iter));
  if (iter == 0 || m.no_vertices() == 0) return;
  std::vector<Vec3> next;
  resize_huge(next, m.no_allocated_vertices());
  for (int i = 0; i < iter; ++i) {
    smooth_sweep(m, Scheme::CC, next);  // next = S(p)
    m.swap_positions(next);             // m: S(p) =: q
    smooth_sweep(m, Scheme::CC, next);  // next = S(q)
    const std::vector<Vec3>& q = m.position_array();
    par(next.size(), [&](std::uint32_t v) { next[v] = q[v] - 0.98 * (next[v] - q[v]); });
    m.swap_positions(next);
  }
}

}  // namespace hmesh
