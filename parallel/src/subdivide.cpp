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
#include <numbers>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "hmesh/errors.h"
#include "huge_pages.h"

namespace hmesh {
namespace {

constexpr std::uint32_t kNone = Manifold::kNone;
enum class Scheme { Loop, CC };

using detail::resize_huge;

inline std::uint32_t first_half(std::uint32_t h) { return (h & 1u) ? 2 * h + 1 : 2 * h; }
inline std::uint32_t second_half(std::uint32_t h) { return (h & 1u) ? 2 * h - 1 : 2 * h + 2; }

template <class F>
void par(std::size_t n, F&& f, std::size_t grain = 4096) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) f(static_cast<std::uint32_t>(i));
                    });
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

// Loop's original weight (GEL's choice; Warren's simpler 3/(8n) is not used).
inline double loop_beta(int n) {
  const double c = 0.375 + 0.25 * std::cos(2.0 * std::numbers::pi / n);
  return (0.625 - c * c) / n;
}

/// Interpolate (float types) or copy (integer types) vertex attribute `name` of
/// type T from m into r; returns false if the attribute is not of type T.
template <class T, bool kInterpolate>
bool carry_attribute(const Manifold& m, Manifold& r, const std::string& name, Scheme s) {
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
    par(ne, [&](std::uint32_t e) {
      d[nv + e] = 0.5 * (a[m.vert(HalfEdgeID{2 * e}).index()] + a[m.vert(HalfEdgeID{2 * e + 1}).index()]);
    });
    if (s == Scheme::CC)
      par(m.no_allocated_faces(), [&](std::uint32_t f) {
        T sum = a[m.vert(m.last(FaceID{f})).index()];
        int k = 1;
        for (HalfEdgeID h = m.next(m.last(FaceID{f})); h != m.last(FaceID{f}); h = m.next(h), ++k)
          sum = sum + a[m.vert(h).index()];
        d[nv + ne + f] = (1.0 / k) * sum;
      });
  }
  return true;
}

void carry_attributes(const Manifold& m, Manifold& r, Scheme s) {
  for (const std::string& name : m.vertex_attributes().names()) {
    (void)(carry_attribute<double, true>(m, r, name, s) || carry_attribute<float, true>(m, r, name, s) ||
        carry_attribute<Vec3, true>(m, r, name, s) ||
        carry_attribute<int, false>(m, r, name, s) ||
        carry_attribute<std::uint32_t, false>(m, r, name, s) ||
        carry_attribute<std::int64_t, false>(m, r, name, s) ||
        carry_attribute<std::uint64_t, false>(m, r, name, s) ||
        carry_attribute<std::uint8_t, false>(m, r, name, s));
  }
}

/// Build the split mesh of m (compact) under scheme s. With smooth, positions
/// follow the subdivision rules (for CC: GEL's cc_smooth mask applied to the
/// split mesh, written out in terms of the old mesh; face points stay at the
/// centroids, since the mask maps a face point to its face's centroid); otherwise old vertices stay, edge points are
/// midpoints and face points centroids.
Manifold refine(const Manifold& m, Scheme s, bool smooth) {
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

  MeshArrays a;
  resize_huge(a.he_next, nh_new);
  resize_huge(a.he_prev, nh_new);
  resize_huge(a.he_vert, nh_new);
  resize_huge(a.he_face, nh_new);
  resize_huge(a.v_out, nv_new);
  resize_huge(a.f_last, nf_new);
  resize_huge(a.pos, nv_new);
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
    if (!smooth || boundary) {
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
    } else if (!m.face(ho).valid()) {
      std::uint32_t na, nb;
      boundary_neighbours(m, v, na, nb);
      P[i] = 0.75 * q + 0.125 * (p[na] + p[nb]);
    } else if (s == Scheme::Loop) {
      Vec3 sum = Vec3::Zero();
      int n = 0;
      m.for_each_outgoing(v, [&](HalfEdgeID h) { sum += p[m.vert(h).index()]; ++n; });
      const double b = loop_beta(n);
      P[i] = (1.0 - n * b) * q + b * sum;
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
  if (!m.vertex_attributes().empty()) carry_attributes(m, r, s);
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
    } else if (!m.face(ho).valid()) {
      std::uint32_t na, nb;
      boundary_neighbours(m, v, na, nb);
      next[i] = 0.5 * q + 0.25 * (p[na] + p[nb]);
    } else if (s == Scheme::Loop) {
      Vec3 sum = Vec3::Zero();
      int n = 0;
      m.for_each_outgoing(v, [&](HalfEdgeID h) { sum += p[m.vert(h).index()]; ++n; });
      const double b = loop_beta(n);
      next[i] = (1.0 - 2.0 * n * b) * q + 2.0 * b * sum;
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

}  // namespace

void loop_split(Manifold& m) {
  compact(m);
  require_triangles(m, "loop_split");
  m = refine(m, Scheme::Loop, false);
}

void loop_smooth(Manifold& m) {
  if (m.no_vertices() == 0) return;
  std::vector<Vec3> next;
  resize_huge(next, m.no_allocated_vertices());
  smooth_sweep(m, Scheme::Loop, next);
  m.swap_positions(next);
}

void loop_subdivide(Manifold& m) {
  compact(m);
  require_triangles(m, "loop_subdivide");
  m = refine(m, Scheme::Loop, true);
}

void cc_split(Manifold& m) {
  compact(m);
  m = refine(m, Scheme::CC, false);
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
  compact(m);
  m = refine(m, Scheme::CC, true);
}

}  // namespace hmesh
