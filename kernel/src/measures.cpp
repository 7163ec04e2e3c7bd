// Whole-mesh checks and measures. Floating-point sums use
// parallel_deterministic_reduce with a fixed grain, so they do not depend on
// the number of threads.
#include "hmesh/measures.h"

#include "hmesh/threads.h"
#include "loops.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Dense>

namespace hmesh {

namespace {
using Range = tbb::blocked_range<std::size_t>;
constexpr std::uint32_t kNone = Manifold::kNone;
constexpr std::size_t kGrain = 4096;

// Below the kernel's serial threshold (loops.h), or with one thread, the
// passes run serially: on a mesh of a few thousand elements waking oneTBB's
// workers and spawning tasks costs more than the work (hmesh batch runs two
// summaries per small item).
using detail::kSerialBelow;

bool serial(std::size_t n) { return detail::run_serially(n) || num_threads() <= 1; }

// summarize() takes its serial fused pass below this many allocated
// elements, past the kernel's loop threshold: its three parallel passes cost
// more than they save on a mid-size mesh. On the 2-vCPU test machine
// (BM_summarize_large) the parallel pass took 1.11x the serial one's time on
// gel-bunny-zipper (209 k halfedges: 2.53 vs 2.28 ms), and 0.52x on the
// twice loop-subdivided armadillo (2.1 M). hmesh batch summarizes each output;
// after quadric_simplify that is a mesh of many dead elements (the
// loop-subdivided bunny at 20 %: 84 k halfedges, 17 k alive).
constexpr std::size_t kSummarySerialBelow = std::size_t{1} << 18;

// The value parallel_deterministic_reduce computes with a simple partitioner,
// without tasks: it splits a range in halves (blocked_range's split) while it
// is longer than the grain, sums each leaf from the identity and adds the two
// halves' sums. Same tree, same additions, so bit-identical by construction.
template <class T, class Leaf, class Join>
T det_tree(std::size_t b, std::size_t e, std::size_t grain, const Leaf& leaf, const Join& join) {
  if (e - b > grain) {
    const std::size_t mid = b + (e - b) / 2;
    const T left = det_tree<T>(b, mid, grain, leaf, join);
    return join(left, det_tree<T>(mid, e, grain, leaf, join));
  }
  return leaf(b, e);
}

// Sum of term(i) over [0, n) in a fixed tree (see det_tree), so the result
// does not depend on the thread count or on the serial fast path.
template <class T, class F>
T det_sum_of(std::size_t n, const F& term) {
  auto leaf = [&](std::size_t b, std::size_t e) {
    T s{};
    for (std::size_t i = b; i != e; ++i) s += term(i);
    return s;
  };
  auto join = [](T a, const T& b) {
    a += b;
    return a;
  };
  if (serial(n)) return n == 0 ? T{} : det_tree<T>(0, n, kGrain, leaf, join);
  return tbb::parallel_deterministic_reduce(
      Range(0, n, kGrain), T{},
      [&](const Range& r, T s) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) s += term(i);
        return s;
      },
      join);
}

template <class F>
double det_sum(std::size_t n, F&& term) {
  return det_sum_of<double>(n, term);
}

// Order-independent reductions (integer counts, min/max): serially in one go
// for small ranges, else tbb::parallel_reduce.
template <class T, class Body, class Join>
T reduce(std::size_t n, std::size_t grain, T identity, const Body& body, const Join& join) {
  if (serial(n)) return body(Range(0, n, grain), identity);
  return tbb::parallel_reduce(Range(0, n, grain), identity, body, join);
}

// An axis-aligned box grown point by point. bbox() and summarize() grow it in
// one fixed tree over the vertex ids (det_tree, or
// parallel_deterministic_reduce, with kBoxGrain), so the minima and maxima see
// the same operands in the same order for any thread count, NaN coordinates
// included (std::min keeps whichever operand a NaN comparison leaves).
struct Box {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void add(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  static Box joined(Box a, const Box& b) {
    a.lo = a.lo.cwiseMin(b.lo);
    a.hi = a.hi.cwiseMax(b.hi);
    return a;
  }
  static Box zero() {
    Box b;
    b.lo = b.hi = Vec3::Zero();
    return b;
  }
};
constexpr std::size_t kBoxGrain = 8192;

// A face's terms of area() and volume(): the length of its vector area, and
// the dot product of its vector area with (a point of the face - c), c the
// bbox centre (the divergence theorem, volume = the sum / 3). A triangle
// (p0 the target of last(f), p1 and p2 the next ones) has the vector area
// 0.5 (p1 - p0) x (p2 - p0) and the point p0 (on a plane face every point
// gives the same product; edge vectors keep the cross product accurate away
// from the origin and need neither the centroid's divisions nor a zero
// start). Any other face has Newell's vector area, summed from last(f), and
// its centroid, which makes the volume that of the fan of triangles around
// the centroid (no triangulation choice). summarize()'s face pass computes
// the same operations in the same order (two triangles at a time in SIMD
// lanes, one IEEE operation per lane for each scalar one; this file is
// compiled without floating-point contraction), so its sums are these bits.
struct FaceTerms {
  double area = 0, volume = 0;
};
FaceTerms triangle_terms(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& c) {
  const Vec3 av = 0.5 * (p1 - p0).cross(p2 - p0);
  return {av.norm(), (p0 - c).dot(av)};
}
FaceTerms face_terms(const Manifold& m, FaceID f, const Vec3& c) {
  const HalfEdgeID h0 = m.last(f), h1 = m.next(h0), h2 = m.next(h1);
  if (m.next(h2) == h0 && h1 != h0) return triangle_terms(m.pos(m.vert(h0)), m.pos(m.vert(h1)), m.pos(m.vert(h2)), c);
  Vec3 n = Vec3::Zero(), s = Vec3::Zero();
  int k = 0;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
    const Vec3& a = m.pos(m.source(h));
    const Vec3& b = m.pos(m.vert(h));
    n += a.cross(b);
    s += b;
    ++k;
  });
  const Vec3 av = 0.5 * n;
  const Vec3 centroid = s / k;
  return {av.norm(), (centroid - c).dot(av)};
}
// valid()'s check of the fan of a vertex v with out(v) set: the cycle walked
// from out(v) by opp(prev(h)) leaves v at every step and closes within
// live_h steps, out(v) is on the boundary where the fan has one, and no
// neighbour comes twice (compared with the earlier ones, sorted where the fan
// is longer than 32; many is scratch). Returns the cycle's length, or 0 where
// a check fails. Needs next/prev to be checked already (valid()'s halfedge pass).
std::size_t checked_fan(const Manifold& m, VertexID v, std::size_t live_h, std::vector<std::uint32_t>& many) {
  const HalfEdgeID h0 = m.out(v);
  if (!m.halfedge_in_use(h0) || m.source(h0) != v) return 0;
  std::uint32_t seen[32];
  std::size_t k = 0;
  bool boundary = false;
  many.clear();
  HalfEdgeID h = h0;
  do {
    if (m.source(h) != v) return 0;
    const std::uint32_t w = m.vert(h).index();
    if (k < 32) {
      for (std::size_t j = 0; j < k; ++j)
        if (seen[j] == w) return 0;
      seen[k] = w;
    } else {
      if (many.empty()) many.assign(seen, seen + 32);
      many.push_back(w);
    }
    boundary |= !m.face(h).valid();
    h = Manifold::opp(m.prev(h));
    ++k;
  } while (h != h0 && k <= live_h);
  if (h != h0 || (boundary && m.face(h0).valid())) return 0;
  if (!many.empty()) {
    std::sort(many.begin(), many.end());
    if (std::adjacent_find(many.begin(), many.end()) != many.end()) return 0;
  }
  return k;
}
}  // namespace

bool valid(const Manifold& m) {
  // Each halfedge is checked locally (links inverse, pairing, faces agree
  // along next). next is then a permutation of the live halfedges, and so is
  // the rotation h -> opp(prev(h)) about a vertex; so if the face loops
  // walked from last(f) add up to the number of halfedges that have a face,
  // every such halfedge is in its face's one loop, and if the vertex cycles
  // walked from out(v) add up to the number of live halfedges, every vertex
  // has one cycle. No per-element counters or atomics are needed.
  const std::size_t nh = m.no_allocated_halfedges(), nv = m.no_allocated_vertices(),
                    nf = m.no_allocated_faces();
  auto h_ok = [&](std::uint32_t h) { return h < nh && m.halfedge_in_use(HalfEdgeID{h}); };
  constexpr std::size_t kFail = ~std::size_t{0};
  auto plus = [](std::size_t a, std::size_t b) { return a == kFail || b == kFail ? kFail : a + b; };

  // Per halfedge; returns the number of live halfedges with a face.
  const std::size_t with_face = reduce(
      nh, 8192, std::size_t{0},
      [&](const Range& r, std::size_t acc) {
        if (acc == kFail) return acc;
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const HalfEdgeID h{static_cast<std::uint32_t>(i)};
          if (!m.halfedge_in_use(h)) continue;
          // prev(next(h)) == h with next(h) live, for every live h, makes next
          // injective on the finite live set, hence a permutation with prev its
          // inverse there: next(prev(h)) == h and a live prev(h) need no check.
          // source(h) is vert(opp(h)), checked in opp(h)'s own turn.
          const HalfEdgeID n = m.next(h);
          if (!h_ok(n.index()) || m.prev(n) != h) return kFail;
          const VertexID v = m.vert(h);
          if (!m.vertex_in_use(v) || v == m.source(h) || m.source(n) != v) return kFail;
          const FaceID f = m.face(h);
          if (m.face(n) != f) return kFail;
          if (f.valid()) {
            if (!m.face_in_use(f)) return kFail;
            ++acc;
          } else if (!m.face(Manifold::opp(h)).valid()) {
            return kFail;  // an edge with no face on either side
          }
        }
        return acc;
      },
      plus);
  if (with_face == kFail) return false;

  // Per face: walk the loop from last(f); at least 3 halfedges.
  const std::size_t loops = reduce(
      nf, 4096, std::size_t{0},
      [&](const Range& r, std::size_t acc) {
        if (acc == kFail) return acc;
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const FaceID f{static_cast<std::uint32_t>(i)};
          if (!m.face_in_use(f)) continue;
          const HalfEdgeID h0 = m.last(f);
          if (!h_ok(h0.index()) || m.face(h0) != f) return kFail;
          std::size_t k = 0;
          HalfEdgeID h = h0;
          do {
            h = m.next(h);
            ++k;
          } while (h != h0 && k <= nh);
          if (h != h0 || k < 3) return kFail;
          acc += k;
        }
        return acc;
      },
      plus);
  if (loops != with_face) return false;

  // Per vertex: walk the cycle from out(v); out() on the boundary where there
  // is one; no neighbour twice. As in GEL, a vertex may touch several holes
  // (remove_face can leave one so); the builder never makes such vertices.
  const std::size_t live_h = m.no_halfedges();
  const std::size_t cycles = reduce(
      nv, 4096, std::size_t{0},
      [&](const Range& r, std::size_t acc) {
        if (acc == kFail) return acc;
        std::vector<std::uint32_t> many;
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const VertexID v{static_cast<std::uint32_t>(i)};
          if (!m.vertex_in_use(v) || !m.out(v).valid()) continue;  // dead or isolated
          const std::size_t k = checked_fan(m, v, live_h, many);
          if (k == 0) return kFail;
          acc += k;
        }
        return acc;
      },
      plus);
  return cycles == live_h;
}

bool closed(const Manifold& m) {
  const std::size_t nh = m.no_allocated_halfedges();
  if (serial(nh)) {
    for (std::size_t i = 0; i < nh; ++i) {
      const HalfEdgeID h{static_cast<std::uint32_t>(i)};
      if (m.halfedge_in_use(h) && !m.face(h).valid()) return false;
    }
    return true;
  }
  std::atomic<bool> ok{true};
  tbb::parallel_for(Range(0, nh, 16384), [&](const Range& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const HalfEdgeID h{static_cast<std::uint32_t>(i)};
      if (m.halfedge_in_use(h) && !m.face(h).valid()) {
        ok.store(false, std::memory_order_relaxed);
        return;
      }
    }
  });
  return ok.load();
}

double area(const Manifold& m) {
  return det_sum(m.no_allocated_faces(), [&](std::size_t i) {
    const FaceID f{static_cast<std::uint32_t>(i)};
    return m.face_in_use(f) ? face_terms(m, f, Vec3::Zero()).area : 0.0;
  });
}

double volume(const Manifold& m) {
  // Divergence theorem (face_terms), relative to the bbox centre for accuracy.
  const auto [lo, hi] = bbox(m);
  const Vec3 c = 0.5 * (lo + hi);
  return det_sum(m.no_allocated_faces(), [&](std::size_t i) {
           const FaceID f{static_cast<std::uint32_t>(i)};
           return m.face_in_use(f) ? face_terms(m, f, c).volume : 0.0;
         }) / 3.0;
}

std::pair<double, double> area_and_volume(const Manifold& m) {
  // The terms of area() and volume() from one face_terms() per face, summed
  // component-wise in det_sum's tree: each component sees the same terms in
  // the same order as the single-measure sum, so the results are the same bits.
  struct Sums {
    double area = 0, volume = 0;
    Sums& operator+=(const Sums& o) {
      area += o.area;
      volume += o.volume;
      return *this;
    }
  };
  const auto [lo, hi] = bbox(m);
  const Vec3 c = 0.5 * (lo + hi);
  const Sums s = det_sum_of<Sums>(m.no_allocated_faces(), [&](std::size_t i) {
    const FaceID f{static_cast<std::uint32_t>(i)};
    if (!m.face_in_use(f)) return Sums{};
    const FaceTerms t = face_terms(m, f, c);
    return Sums{t.area, t.volume};
  });
  return {s.area, s.volume / 3.0};
}

std::pair<Vec3, Vec3> bbox(const Manifold& m) {
  const std::size_t nv = m.no_allocated_vertices();
  auto leaf = [&](std::size_t b, std::size_t e) {
    Box x;
    for (std::size_t i = b; i != e; ++i) {
      const VertexID v{static_cast<std::uint32_t>(i)};
      if (m.vertex_in_use(v)) x.add(m.pos(v));
    }
    return x;
  };
  if (m.no_vertices() == 0) return {Vec3::Zero(), Vec3::Zero()};
  const Box b = serial(nv) ? det_tree<Box>(0, nv, kBoxGrain, leaf, Box::joined)
                           : tbb::parallel_deterministic_reduce(
                                 Range(0, nv, kBoxGrain), Box{},
                                 [&](const Range& r, const Box&) { return leaf(r.begin(), r.end()); },
                                 Box::joined);
  return {b.lo, b.hi};
}

namespace {
struct Ball {
  Vec3 c = Vec3::Zero();
  double r2 = -1;  // empty
};

/// The smallest ball with all of pts (1 to 4 points) on its boundary, or,
/// where they are affinely dependent, the least-squares centre of their
/// circumscribed ball in their affine hull.
Ball ball_through(const Vec3* pts, int n) {
  Ball b;
  if (n == 0) return b;
  b.c = pts[0];
  b.r2 = 0;
  if (n == 1) return b;
  // centre = p0 + Q * lambda with 2 Q^T Q lambda = diag(Q^T Q).
  Eigen::Matrix<double, 3, Eigen::Dynamic> q(3, n - 1);
  for (int i = 1; i < n; ++i) q.col(i - 1) = pts[i] - pts[0];
  const Eigen::MatrixXd a = 2.0 * q.transpose() * q;
  Eigen::VectorXd rhs(n - 1);
  for (int i = 0; i < n - 1; ++i) rhs[i] = q.col(i).squaredNorm();
  const Eigen::VectorXd lambda = a.completeOrthogonalDecomposition().solve(rhs);
  b.c = pts[0] + q * lambda;
  b.r2 = 0;
  for (int i = 0; i < n; ++i) b.r2 = std::max(b.r2, (pts[i] - b.c).squaredNorm());
  return b;
}

/// Welzl's move-to-front recursion (Gaertner's formulation): the recursion
/// depth is at most 4, the work expected linear for a random point order.
struct Miniball {
  std::vector<Vec3> p;
  std::vector<std::uint32_t> next;  // singly linked list, for move-to-front
  std::uint32_t head = 0;
  double tol2 = 0;
  static constexpr std::uint32_t kEnd = 0xffffffffu;

  Ball run(std::uint32_t end, Vec3* support, int ns) {
    Ball b = ball_through(support, ns);
    if (ns == 4) return b;
    std::uint32_t prev = kEnd;
    for (std::uint32_t i = head; i != end && i != kEnd;) {
      const std::uint32_t nx = next[i];
      if (b.r2 < 0 || (p[i] - b.c).squaredNorm() > b.r2 + tol2) {
        support[ns] = p[i];
        b = run(i, support, ns + 1);
        // move i to the front
        if (prev != kEnd) {
          next[prev] = nx;
          next[i] = head;
          head = i;
        }
      } else {
        prev = i;
      }
      i = nx;
    }
    return b;
  }
};
}  // namespace

std::pair<Vec3, double> bsphere(const Manifold& m) {
  // The minimal enclosing ball (Welzl), over the live vertices in a fixed
  // pseudo-random order (a hash of the index), so the result is reproducible.
  Miniball mb;
  for (VertexID v : m.vertices()) mb.p.push_back(m.pos(v));
  const std::size_t n = mb.p.size();
  if (n == 0) return {Vec3::Zero(), 0.0};
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t x = i + 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    order[i] = {x ^ (x >> 31), static_cast<std::uint32_t>(i)};
  }
  std::sort(order.begin(), order.end());
  std::vector<Vec3> shuffled(n);
  for (std::size_t i = 0; i < n; ++i) shuffled[i] = mb.p[order[i].second];
  mb.p.swap(shuffled);
  mb.next.resize(n);
  for (std::size_t i = 0; i < n; ++i) mb.next[i] = i + 1 < n ? static_cast<std::uint32_t>(i + 1) : Miniball::kEnd;
  const auto [lo, hi] = bbox(m);
  const double scale = (hi - lo).squaredNorm();
  mb.tol2 = 1e-20 * scale;
  Vec3 support[4];
  const Ball b = mb.run(Miniball::kEnd, support, 0);
  // Guard against rounding: every vertex inside.
  double r2 = b.r2;
  for (const Vec3& q : mb.p) r2 = std::max(r2, (q - b.c).squaredNorm());
  return {b.c, std::sqrt(r2)};
}

double average_edge_length(const Manifold& m) {
  if (m.no_edges() == 0) return 0.0;
  const double s = det_sum(m.no_allocated_edges(), [&](std::size_t e) {
    const HalfEdgeID h{static_cast<std::uint32_t>(2 * e)};
    return m.halfedge_in_use(h) ? (m.pos(m.vert(h)) - m.pos(m.source(h))).norm() : 0.0;
  });
  return s / static_cast<double>(m.no_edges());
}

double median_edge_length(const Manifold& m) {
  std::vector<double> l;
  l.reserve(m.no_edges());
  for (EdgeID e : m.edges()) {
    const HalfEdgeID h = halfedge_of(e);
    l.push_back((m.pos(m.vert(h)) - m.pos(m.source(h))).norm());
  }
  if (l.empty()) return 0.0;
  auto mid = l.begin() + static_cast<std::ptrdiff_t>(l.size() / 2);
  std::nth_element(l.begin(), mid, l.end());
  return *mid;
}

std::size_t connected_components(const Manifold& m, std::vector<std::uint32_t>* labels) {
  const std::size_t nf = m.no_allocated_faces();
  std::vector<std::uint32_t> lab(nf, kNone);
  std::vector<FaceID> stack;
  std::uint32_t n = 0;
  for (FaceID f : m.faces()) {
    if (lab[f.index()] != kNone) continue;
    lab[f.index()] = n;
    stack.push_back(f);
    while (!stack.empty()) {
      const FaceID g = stack.back();
      stack.pop_back();
      m.for_each_face_halfedge(g, [&](HalfEdgeID h) {
        const FaceID o = m.face(Manifold::opp(h));
        if (o.valid() && lab[o.index()] == kNone) {
          lab[o.index()] = n;
          stack.push_back(o);
        }
      });
    }
    ++n;
  }
  if (labels) *labels = std::move(lab);
  return n;
}

std::size_t count_boundary_curves(const Manifold& m) {
  std::vector<std::uint8_t> seen(m.no_allocated_halfedges(), 0);
  std::size_t n = 0;
  for (HalfEdgeID h : m.halfedges()) {
    if (m.face(h).valid() || seen[h.index()]) continue;
    ++n;
    HalfEdgeID g = h;
    do {
      seen[g.index()] = 1;
      g = m.next(g);
    } while (g != h && !seen[g.index()]);
  }
  return n;
}

// ---------------------------------------------------------------- summarize
// hmesh batch logs a summary of every mesh before and after its operations,
// and hmesh info prints one. The dozen separate whole-mesh walks of the
// measures above (several of them serial: connected_components, the degree
// count) cost more than three fused passes, serially on a small mesh and in
// parallel on a large one.

namespace {

// Union-find over vertex or face indices, path halving, the smaller root wins
// (so the result does not depend on the order of the unions, only the count
// matters).
inline std::uint32_t uf_find(std::uint32_t* parent, std::uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}
/// Join the sets of x and y; true if they were two.
inline bool uf_join(std::uint32_t* parent, std::uint32_t x, std::uint32_t y) {
  x = uf_find(parent, x);
  y = uf_find(parent, y);
  if (x == y) return false;
  parent[std::max(x, y)] = std::min(x, y);
  return true;
}

// Buffers of the serial fused pass, kept per thread between calls: hmesh
// batch summarizes two small meshes per item, and fresh vectors would be
// allocated and first-touched each time. Only meshes below kSerialBelow use
// them (larger ones, with one thread, get buffers of their own), so they stay
// small.
struct SummaryScratch {
  std::vector<std::uint32_t> parent;  // union-find over vertices (or faces: the components)
  std::vector<std::uint32_t> mark;    // per vertex: the last fan centre that reached it
  std::vector<std::uint8_t> edge_live;  // the edges' alive flags, copied
};
SummaryScratch& summary_scratch() {
  thread_local SummaryScratch s;
  return s;
}

// The raw arrays both fused paths read.
struct Arrays {
  const Manifold& m;
  const std::uint32_t *next, *prev, *vert, *face, *out, *last;
  const Vec3* pos;
  std::uint32_t nh, nv, nf;

  explicit Arrays(const Manifold& mesh)
      : m(mesh), next(mesh.next_array().data()), prev(mesh.prev_array().data()),
        vert(mesh.vert_array().data()), face(mesh.face_array().data()), out(mesh.out_array().data()),
        last(mesh.last_array().data()), pos(mesh.position_array().data()),
        nh(static_cast<std::uint32_t>(mesh.no_allocated_halfedges())),
        nv(static_cast<std::uint32_t>(mesh.no_allocated_vertices())),
        nf(static_cast<std::uint32_t>(mesh.no_allocated_faces())) {}
  bool h_live(std::uint32_t h) const { return m.halfedge_in_use(HalfEdgeID{h}); }  // h < nh
  bool v_live(std::uint32_t v) const { return m.vertex_in_use(VertexID{v}); }
  bool f_live(std::uint32_t f) const { return m.face_in_use(FaceID{f}); }
  /// The arrays the raw loops index with ids checked against nh, nv, nf only
  /// have the sizes those bounds assume.
  bool consistent() const {
    return nh % 2 == 0 && m.position_array().size() == nv && m.prev_array().size() == nh &&
           m.vert_array().size() == nh && m.face_array().size() == nh && m.out_array().size() == nv;
  }
};

// The face pass's results over a range of faces: the area and volume terms
// of area_and_volume() (face_terms()), summed leaf by leaf in index order and joined in
// det_sum_of's tree, and valid()'s loop checks and the degrees.
struct FaceTotals {
  static constexpr std::size_t kSmallDegree = 16;
  double area = 0, volume = 0;
  std::size_t loops = 0;  // halfedges on the face loops
  std::size_t faces = 0;  // live faces
  bool bad = false;
  std::size_t small[kSmallDegree] = {};
  std::vector<std::size_t> large;  // [k] for k >= kSmallDegree, where any

  void count(std::size_t k) {
    if (k < kSmallDegree) {
      ++small[k];
    } else {
      if (k >= large.size()) large.resize(k + 1, 0);
      ++large[k];
    }
  }
  /// this = this (the left part) joined with r (the right part).
  void join(const FaceTotals& r) {
    area += r.area;
    volume += r.volume;
    loops += r.loops;
    faces += r.faces;
    bad |= r.bad;
    for (std::size_t k = 0; k < kSmallDegree; ++k) small[k] += r.small[k];
    if (r.large.size() > large.size()) large.resize(r.large.size(), 0);
    for (std::size_t k = kSmallDegree; k < r.large.size(); ++k) large[k] += r.large[k];
  }
  /// The histogram of degrees, one past the largest present.
  std::vector<std::size_t> degrees() const {
    std::vector<std::size_t> d = large;
    if (d.empty())
      for (std::size_t k = kSmallDegree; k-- > 0;)
        if (small[k]) {
          d.resize(k + 1, 0);
          break;
        }
    for (std::size_t k = 0; k < std::min(d.size(), kSmallDegree); ++k) d[k] = small[k];
    return d;
  }
};

// Two triangles' face_terms() side by side: lane 0 one triangle, lane 1 the
// next (the same operations in the same order as triangle_terms(), one IEEE
// operation per lane for each scalar one, so each lane is the same bits).
#if defined(__SSE2__)
/// The area terms in area, the volume terms in volume: lane 0 for the
/// triangle (a0, a1, a2), lane 1 for (b0, b1, b2).
inline void triangle_pair_terms(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                                const Vec3& b1, const Vec3& b2, const Vec3& c, __m128d& area,
                                __m128d& volume) {
  auto lanes = [](const double& lo, const double& hi) { return _mm_loadh_pd(_mm_load_sd(&lo), &hi); };
  const __m128d x0 = lanes(a0.x(), b0.x()), y0 = lanes(a0.y(), b0.y()), z0 = lanes(a0.z(), b0.z());
  const __m128d ux = _mm_sub_pd(lanes(a1.x(), b1.x()), x0), uy = _mm_sub_pd(lanes(a1.y(), b1.y()), y0),
                uz = _mm_sub_pd(lanes(a1.z(), b1.z()), z0);
  const __m128d wx = _mm_sub_pd(lanes(a2.x(), b2.x()), x0), wy = _mm_sub_pd(lanes(a2.y(), b2.y()), y0),
                wz = _mm_sub_pd(lanes(a2.z(), b2.z()), z0);
  const __m128d half = _mm_set1_pd(0.5);
  // av = 0.5 * (u x w), Eigen's cross: (uy wz - uz wy, uz wx - ux wz, ux wy - uy wx)
  const __m128d ax = _mm_mul_pd(half, _mm_sub_pd(_mm_mul_pd(uy, wz), _mm_mul_pd(uz, wy)));
  const __m128d ay = _mm_mul_pd(half, _mm_sub_pd(_mm_mul_pd(uz, wx), _mm_mul_pd(ux, wz)));
  const __m128d az = _mm_mul_pd(half, _mm_sub_pd(_mm_mul_pd(ux, wy), _mm_mul_pd(uy, wx)));
  // Eigen's norm() and dot(): x and y first, then z.
  area = _mm_sqrt_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(ax, ax), _mm_mul_pd(ay, ay)), _mm_mul_pd(az, az)));
  const __m128d dx = _mm_sub_pd(x0, _mm_set1_pd(c.x())), dy = _mm_sub_pd(y0, _mm_set1_pd(c.y())),
                dz = _mm_sub_pd(z0, _mm_set1_pd(c.z()));
  volume = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, ax), _mm_mul_pd(dy, ay)), _mm_mul_pd(dz, az));
}
#endif

// Which elements are alive, as face_leaf() and the serial walks ask: through
// the Manifold (MeshFlags), or the edges from a raw copy of their flags
// (WalkFlags), which keeps the fan walk's step free of a bounds test and of
// reloads of the Manifold's vectors (about 0.2 M instructions of 1.9 M on a
// 21 k-halfedge mesh; the copy costs a fifth of that).
struct MeshFlags {
  const Manifold& m;
  bool edge(std::uint32_t e) const { return m.edge_in_use(EdgeID{e}); }
  bool vertex(std::uint32_t v) const { return m.vertex_in_use(VertexID{v}); }
  bool face(std::uint32_t f) const { return m.face_in_use(FaceID{f}); }
};
struct WalkFlags {
  const Manifold& m;
  const std::uint8_t* e;  // a copy of the edge flags, one per allocated edge
  bool edge(std::uint32_t i) const { return e[i] != 0; }
  bool vertex(std::uint32_t v) const { return m.vertex_in_use(VertexID{v}); }
  bool face(std::uint32_t f) const { return m.face_in_use(FaceID{f}); }
};

// Faces [b, e), relative to the box centre c: face_terms() summed in face
// order, the loop checks and the degrees. Needs the halfedge checks to have
// passed: next is then a permutation of the live halfedges (so a loop walked
// from a live halfedge closes, no step bound needed), every live halfedge's
// vertex is in range, and the source of next(h) is the target of h (so a
// walk can take each corner's position from the previous edge: the same
// element, the same bits). Triangles, nearly all faces of most meshes, go
// in pairs through triangle_pair_terms() where SSE2 is there.
template <class Flags>
FaceTotals face_leaf(const Arrays& a, const Flags& alive, const Vec3& c, std::size_t b, std::size_t e) {
  // The arrays in locals: the loop's stores (the counts) cannot move them.
  const std::uint32_t *next = a.next, *vert = a.vert, *face = a.face, *last = a.last;
  const Flags live = alive;
  const Vec3* pos = a.pos;
  const std::uint32_t nh = a.nh;
  FaceTotals t;
  double area = 0, volume = 0;
  std::size_t loops = 0, faces = 0, triangles = 0;
#if defined(__SSE2__)
  const Vec3 *q0 = nullptr, *q1 = nullptr, *q2 = nullptr;  // a triangle whose terms are not added yet
  auto add_pair = [&](const Vec3& p0, const Vec3& p1, const Vec3& p2, bool both) {
    __m128d ta, tv;
    triangle_pair_terms(*q0, *q1, *q2, p0, p1, p2, c, ta, tv);
    area += _mm_cvtsd_f64(ta);
    volume += _mm_cvtsd_f64(tv);
    if (both) {
      area += _mm_cvtsd_f64(_mm_unpackhi_pd(ta, ta));
      volume += _mm_cvtsd_f64(_mm_unpackhi_pd(tv, tv));
    }
    q0 = nullptr;
  };
#endif
  for (std::size_t i = b; i != e; ++i) {
    const auto f = static_cast<std::uint32_t>(i);
    if (!live.face(f)) continue;  // det_sum adds 0.0: no change to a sum that starts at +0
    ++faces;
    const std::uint32_t h0 = last[f];
    if (h0 >= nh || !live.edge(h0 >> 1) || face[h0] != f) {
      t.bad = true;
      return t;
    }
    const std::uint32_t h1 = next[h0], h2 = next[h1];
    if (next[h2] == h0 && h1 != h0) {  // a triangle (a loop of length 1 or 2 fails one test)
      ++triangles;
      const Vec3 &p0 = pos[vert[h0]], &p1 = pos[vert[h1]], &p2 = pos[vert[h2]];
#if defined(__SSE2__)
      if (!q0) {
        q0 = &p0, q1 = &p1, q2 = &p2;
      } else {
        add_pair(p0, p1, p2, true);
      }
#else
      const FaceTerms ft = triangle_terms(p0, p1, p2, c);
      area += ft.area;
      volume += ft.volume;
#endif
      continue;
    }
#if defined(__SSE2__)
    if (q0) add_pair(*q0, *q1, *q2, false);  // the held triangle's terms come first (lane 1 a copy)
#endif
    Vec3 nrm = Vec3::Zero(), cen = Vec3::Zero();
    const Vec3* pa = &pos[vert[h0 ^ 1u]];
    std::size_t k = 0;
    std::uint32_t h = h0;
    do {
      const Vec3* pb = &pos[vert[h]];
      nrm += pa->cross(*pb);
      cen += *pb;
      pa = pb;
      h = next[h];
      ++k;
    } while (h != h0);
    if (k < 3) {
      t.bad = true;
      return t;
    }
    t.count(k);
    loops += k;
    const Vec3 av = 0.5 * nrm;
    const Vec3 centroid = cen / static_cast<int>(k);
    area += av.norm();
    volume += (centroid - c).dot(av);
  }
#if defined(__SSE2__)
  if (q0) add_pair(*q0, *q1, *q2, false);
#endif
  t.small[3] += triangles;
  t.area = area;
  t.volume = volume;
  t.loops = loops + 3 * triangles;
  t.faces = faces;
  return t;
}

// The fields the passes leave for the end.
void finish_summary(const Manifold& m, MeshSummary& s, std::size_t used, std::size_t components,
                    std::size_t boundary, const Vec3& lo, const Vec3& hi, const FaceTotals& ft) {
  s.valid = true;
  s.used_vertices = used;
  s.components = components;
  s.boundary_loops = boundary == 0 ? 0 : count_boundary_curves(m);
  s.closed = s.boundary_loops == 0;
  s.area = ft.area;
  if (s.closed && s.faces > 0) s.volume = ft.volume / 3.0;
  s.bbox_min = lo;
  s.bbox_max = hi;
  s.face_degrees = ft.degrees();
}

// The serial fused summary; false (s partly filled) where the mesh is not
// valid, or where this pass does not apply (then the separate measures run;
// they give the same answers). Two walks: the vertex fans, then the face
// loops.
//
// The fan walk checks valid()'s per-halfedge conditions on each halfedge it
// visits, stated through prev instead of next: for h leaving v, p = prev(h)
// live with next(p) == h, p ending at v (the source of h), face(p) ==
// face(h), the target of h not v, and where h has no face, its opposite one.
// If every live halfedge passes them, prev is a permutation of the live
// halfedges (next(prev(h)) == h makes prev injective) with next its inverse,
// which is valid()'s halfedge pass in other words. Every live halfedge is
// visited: each walk keeps to halfedges leaving its vertex (each step's p
// ends at v, so p's opposite leaves v), walks are therefore disjoint, and
// their lengths must add up to the number of live halfedges. A walk ends even
// on a corrupt mesh: next(prev(h)) == h at every step means a walk cannot
// enter a cycle that misses its start, so it comes back to out(v) within
// no_allocated_halfedges() steps or fails a check. The fan conditions are
// valid()'s: no neighbour twice (a per-vertex mark), out(v) on the boundary
// where the fan has one.
//
// Dead elements are not visited, and dead faces are caught by the counts: a
// live halfedge on a dead face is on no live face's loop (faces agree along
// next), so the face loops would add up to fewer halfedges than have a face.
// Likewise each neighbour is a live vertex, as it is the source of a live
// halfedge, whose fan was walked.
//
// The checks are or-ed into one flag rather than each being an early return
// (a valid mesh, the common case, fails none of them), except those that
// guard loads or the end of a walk.
bool fused_summary(const Manifold& m, MeshSummary& s) {
  const std::size_t nh = m.no_allocated_halfedges(), nv = m.no_allocated_vertices(),
                    nf = m.no_allocated_faces();
  if (nh > kNone || nv > kNone || nf > kNone) return false;  // ids would not fit: the general path
  const Arrays a(m);
  if (!a.consistent()) return false;
  const std::uint32_t *prev = a.prev, *vert = a.vert, *face = a.face;
  const std::uint32_t nh32 = a.nh, nv32 = a.nv, nf32 = a.nf;

  // Small meshes reuse this thread's buffers; large ones (one thread) do not
  // leave theirs behind.
  const bool small = nh < kSerialBelow && nv < kSerialBelow && nf < kSerialBelow;
  SummaryScratch own;
  SummaryScratch& scratch = small ? summary_scratch() : own;
  scratch.mark.assign(nv, kNone);
  std::uint32_t* mark = scratch.mark.data();

  // Dead halfedges keep their old links, so on most meshes every prev, vert
  // and face entry is in range; one test over the whole arrays (a few
  // instructions per entry) lets the walk skip its range tests (kRanged).
  // The same loop copies the edges' alive flags, which the walks read per
  // step (the vertex and face flags, read once per element, come from m).
  scratch.edge_live.resize(nh / 2);
  std::uint8_t* const edge_live = scratch.edge_live.data();
  std::uint32_t out_of_range = 0;
  for (std::uint32_t e = 0; e < nh32 / 2; ++e) {
    const std::uint32_t h = 2 * e, g = h + 1;
    edge_live[e] = m.edge_in_use(EdgeID{e});
    out_of_range |= static_cast<std::uint32_t>(prev[h] >= nh32) | static_cast<std::uint32_t>(vert[h] >= nv32) |
                    static_cast<std::uint32_t>(face[h] + 1u > nf32) |  // kNone wraps to 0
                    static_cast<std::uint32_t>(prev[g] >= nh32) | static_cast<std::uint32_t>(vert[g] >= nv32) |
                    static_cast<std::uint32_t>(face[g] + 1u > nf32);
  }
  const WalkFlags flags{m, edge_live};

  // Vertices: the fans, the used count and the box (in bbox()'s tree: the
  // same min/max in the same order), and on the way the boundary halfedges
  // and the components.
  //
  // Boundary: each live halfedge leaves one vertex, so the steps with no face
  // count the boundary halfedges once. Where a fan has one, out(v) (the first
  // step) must be on it, valid()'s rule. An edge with no face on either side
  // shows as two faceless steps in a row: h without a face has p = prev(h)
  // without one (face(p) == face(h) is checked), and the next step is p's
  // opposite; every faceless halfedge is such a p for the vertex it ends at,
  // so every edge is looked at (the last step's next is the first).
  //
  // Components: the used vertices joined along each edge (from its smaller
  // end), less the joins that merged two sets. On a valid mesh where no fan
  // has more than one gap (one faceless outgoing halfedge) this is the count
  // of faces joined across edges (connected_components()): a face's corners
  // are joined by its sides, two faces across an edge share its ends, and
  // the faces around a vertex then form one run whose consecutive faces share
  // an edge; a used vertex has a face, as every edge has one. A vertex
  // between two holes joins faces that share no edge, so where a fan has two
  // gaps the faces are joined across the edges instead, after the walk. (The
  // vertices' union-find is smaller than the faces' and its ends are the
  // walk's loads already: the summary after a load took about 10 % less
  // than with the separate loop over the edges.)
  scratch.parent.resize(nv);
  std::uint32_t* const parent = scratch.parent.data();
  for (std::uint32_t i = 0; i < nv32; ++i) parent[i] = i;
  std::size_t cycles = 0, used = 0, boundary = 0, merges = 0;
  bool gaps = false;  // a fan with two gaps or more
  // Every value that must equal another xor-ed with it, or-ed together: zero
  // for a valid mesh; and every liveness a link needs and-ed.
  std::uint32_t diff = 0;
  std::uint8_t alive = 1;
  bool failed = false;
  auto vertex_leaf = [&]<bool kRanged>(std::size_t b, std::size_t e) {
    // The arrays and totals in locals: through the captures, the compiler
    // would reload them after each store to mark.
    const std::uint32_t *next = a.next, *prev = a.prev, *vert = a.vert, *face = a.face, *out = a.out;
    const Vec3* pos = a.pos;
    std::uint32_t* const mk = mark;
    std::uint32_t* const par = parent;
    const WalkFlags live = flags;
    const std::uint32_t nh32 = a.nh, nv32 = a.nv, nf32 = a.nf;
    Box box;
    std::size_t leaf_cycles = 0, leaf_used = 0, leaf_boundary = 0, leaf_merges = 0;
    bool leaf_gaps = false;
    std::uint32_t d = 0;
    std::uint8_t al = 1;
    bool leaf_failed = false;
    for (auto v = static_cast<std::uint32_t>(b); v != e; ++v) {
      if (!live.vertex(v)) continue;
      box.add(pos[v]);
      const std::uint32_t h0 = out[v];
      if (h0 == kNone) continue;  // isolated
      ++leaf_used;
      if (h0 >= nh32 || !live.edge(h0 >> 1) || vert[h0 ^ 1u] != v) {
        leaf_failed = true;
        break;
      }
      // v marked as its own neighbour: an edge from v to v is a repeat.
      mk[v] = v;
      std::uint32_t root = uf_find(par, v);  // v's set (only this walk joins it)
      const std::uint32_t f0 = face[h0];
      std::uint32_t last_f = f0, open = 0, h = h0, later = 0;
      do {
        const std::uint32_t w = vert[h], f = face[h], p = prev[h];
        if ((!kRanged && (w >= nv32 || p >= nh32 || f + 1u > nf32)) || next[p] != h) {
          leaf_failed = true;
          break;
        }
        al &= live.e[p >> 1];
        const std::uint32_t no_face = static_cast<std::uint32_t>(f == kNone);
        d |= (vert[p] ^ v) | (face[p] ^ f) | static_cast<std::uint32_t>(mk[w] == v) |
             (later & static_cast<std::uint32_t>(last_f == kNone) & no_face);
        mk[w] = v;
        open += no_face;
        leaf_boundary += no_face;
        last_f = f;
        later = 1;
        if (w > v) {
          const std::uint32_t r = uf_find(par, w);
          if (r != root) {
            // The smaller root wins: the count does not depend on the order.
            par[std::max(r, root)] = std::min(r, root);
            root = std::min(r, root);
            ++leaf_merges;
          }
        }
        h = p ^ 1u;
        ++leaf_cycles;
      } while (h != h0);
      if (leaf_failed) break;
      // The wrap-around pair of steps, and out(v) on the boundary where the
      // fan has one.
      d |= static_cast<std::uint32_t>((last_f == kNone) & (f0 == kNone)) |
           (static_cast<std::uint32_t>(open != 0) & static_cast<std::uint32_t>(f0 != kNone));
      leaf_gaps |= open > 1;
    }
    cycles += leaf_cycles;
    used += leaf_used;
    boundary += leaf_boundary;
    merges += leaf_merges;
    gaps |= leaf_gaps;
    diff |= d;
    alive &= al;
    failed |= leaf_failed;
    return box;
  };
  auto vertices = [&]<bool kRanged>() {
    auto leaf = [&](std::size_t b, std::size_t e) { return vertex_leaf.template operator()<kRanged>(b, e); };
    return nv <= kBoxGrain ? leaf(0, nv) : det_tree<Box>(0, nv, kBoxGrain, leaf, Box::joined);
  };
  Box box = out_of_range == 0 ? vertices.template operator()<true>() : vertices.template operator()<false>();
  if (failed || diff != 0 || alive == 0 || cycles != m.no_halfedges()) return false;
  if (m.no_vertices() == 0) box = Box::zero();
  const Vec3 lo = box.lo, hi = box.hi;
  const std::size_t with_face = m.no_halfedges() - boundary;

  // Faces: the loop checks, degrees, area and volume, in det_sum_of's tree.
  const Vec3 c = 0.5 * (lo + hi);
  const FaceTotals ft =
      nf == 0 ? FaceTotals{}
              : det_tree<FaceTotals>(
                    0, nf, kGrain, [&](std::size_t b, std::size_t e) { return face_leaf(a, flags, c, b, e); },
                    [](FaceTotals l, const FaceTotals& r) {
                      l.join(r);
                      return l;
                    });
  if (ft.bad || ft.loops != with_face) return false;
  std::size_t components = used - merges;
  if (gaps) {
    // The faces joined across each edge with faces on both sides (the mesh
    // is valid: every id is in range).
    scratch.parent.resize(nf);
    std::uint32_t* const fp = scratch.parent.data();
    for (std::uint32_t i = 0; i < nf32; ++i) fp[i] = i;
    std::size_t face_merges = 0;
    for (std::uint32_t e = 0; e < nh32 / 2; ++e) {
      if (!flags.edge(e)) continue;
      const std::uint32_t f = face[2 * e], g = face[2 * e + 1];
      if (f == kNone || g == kNone || fp[f] == fp[g]) continue;
      face_merges += uf_join(fp, f, g);
    }
    components = ft.faces - face_merges;
  }
  finish_summary(m, s, used, components, boundary, lo, hi, ft);
  return true;
}

// The parallel fused summary, for large meshes with several threads; false
// where the mesh is not valid. The same three passes, each a parallel
// reduction (the vertex fans compare neighbours as valid() does, so no shared
// marks), except the union-find of the faces, which runs serially beside the
// vertex and face passes once the halfedge checks have passed. The box is a
// deterministic reduction and the face sums use det_sum_of's tree, so every
// field is the same bits for any thread count, and the same as the serial
// pass gives.
bool fused_summary_parallel(const Manifold& m, MeshSummary& s) {
  if (m.no_allocated_halfedges() > kNone || m.no_allocated_vertices() > kNone ||
      m.no_allocated_faces() > kNone)
    return false;
  const Arrays a(m);
  if (!a.consistent()) return false;

  // Halfedges: the checks of the serial pass; counts of halfedges with a
  // face and without.
  struct HalfedgeTotals {
    std::size_t with_face = 0, boundary = 0;
    bool bad = false;
  };
  const HalfedgeTotals ht = tbb::parallel_reduce(
      tbb::blocked_range<std::uint32_t>(0, a.nh, 8192), HalfedgeTotals{},
      [&](const tbb::blocked_range<std::uint32_t>& r, HalfedgeTotals t) {
        if (t.bad) return t;
        for (std::uint32_t h = r.begin(); h != r.end(); ++h) {
          if (!a.h_live(h)) continue;
          const std::uint32_t n = a.next[h], v = a.vert[h], f = a.face[h];
          if (n >= a.nh || v >= a.nv || (f != kNone && f >= a.nf)) {
            t.bad = true;
            return t;
          }
          t.bad |= !a.h_live(n) | (a.prev[n] != h) | !a.v_live(v) | (v == a.vert[h ^ 1u]) |
                   (a.vert[n ^ 1u] != v) | (a.face[n] != f);
          if (f != kNone) {
            t.bad |= !a.f_live(f);
            ++t.with_face;
          } else {
            t.bad |= a.face[h ^ 1u] == kNone;
            ++t.boundary;
          }
        }
        return t;
      },
      [](HalfedgeTotals x, const HalfedgeTotals& y) {
        x.with_face += y.with_face;
        x.boundary += y.boundary;
        x.bad |= y.bad;
        return x;
      });
  if (ht.bad) return false;

  std::size_t components = 0;
  struct VertexTotals {
    Box box;
    std::size_t cycles = 0, used = 0;
    bool bad = false;
  };
  VertexTotals vt;
  FaceTotals ft;
  const std::size_t live_h = m.no_halfedges();
  tbb::parallel_invoke(
      [&] {
        // Components: the faces joined across each edge with faces on both sides.
        std::vector<std::uint32_t> parent(a.nf);
        for (std::uint32_t i = 0; i < a.nf; ++i) parent[i] = i;
        for (std::uint32_t h = 1; h < a.nh; h += 2) {
          if (!a.h_live(h)) continue;
          const std::uint32_t f = a.face[h], g = a.face[h - 1];
          if (f == kNone || g == kNone) continue;
          uf_join(parent.data(), f, g);
        }
        for (std::uint32_t f = 0; f < a.nf; ++f) components += a.f_live(f) && parent[f] == f;
      },
      [&] {
        // Vertices: valid()'s fan checks (checked_fan), the used count, the box.
        vt = tbb::parallel_deterministic_reduce(
            Range(0, a.nv, kBoxGrain), VertexTotals{},
            [&](const Range& r, VertexTotals t) {
              std::vector<std::uint32_t> many;
              for (auto v = static_cast<std::uint32_t>(r.begin()); v != r.end(); ++v) {
                if (!a.v_live(v)) continue;
                t.box.add(a.pos[v]);
                if (a.out[v] == kNone) continue;  // isolated
                ++t.used;
                const std::size_t k = checked_fan(m, VertexID{v}, live_h, many);
                if (k == 0) {
                  t.bad = true;
                  break;
                }
                t.cycles += k;
              }
              return t;
            },
            [](VertexTotals x, const VertexTotals& y) {
              x.box = Box::joined(x.box, y.box);
              x.cycles += y.cycles;
              x.used += y.used;
              x.bad |= y.bad;
              return x;
            });
        if (vt.bad || vt.cycles != live_h) return;
        if (m.no_vertices() == 0) vt.box = Box::zero();
        // Faces: det_sum_of's tree, leaf by leaf as the serial pass.
        const Vec3 c = 0.5 * (vt.box.lo + vt.box.hi);
        if (a.nf > 0)
          ft = tbb::parallel_deterministic_reduce(
              Range(0, a.nf, kGrain), FaceTotals{},
              [&](const Range& r, const FaceTotals&) { return face_leaf(a, MeshFlags{m}, c, r.begin(), r.end()); },
              [](FaceTotals l, const FaceTotals& r) {
                l.join(r);
                return l;
              });
      });
  if (vt.bad || vt.cycles != live_h || ft.bad || ft.loops != ht.with_face) return false;
  finish_summary(m, s, vt.used, components, ht.boundary, vt.box.lo, vt.box.hi, ft);
  return true;
}

}  // namespace

MeshSummary summarize(const Manifold& m) {
  MeshSummary s;
  s.vertices = m.no_vertices();
  s.faces = m.no_faces();
  s.edges = m.no_edges();
  s.halfedges = m.no_halfedges();
  // The serial pass up to kSummarySerialBelow (the kernel's own threshold
  // where a test keeps the parallel pass, detail::KeepParallel).
  const std::size_t below = detail::t_keep_parallel != 0 ? kSerialBelow : kSummarySerialBelow;
  const bool serial_pass = num_threads() <= 1 || (m.no_allocated_halfedges() < below &&
                                                  m.no_allocated_vertices() < below && m.no_allocated_faces() < below);
  if (serial_pass ? fused_summary(m, s) : fused_summary_parallel(m, s)) return s;

  // Invalid (or ids beyond 32 bits): valid() decides. On a broken structure
  // only what needs no walk: connected_components(), count_boundary_curves(),
  // area() and the face degrees follow next() and could loop forever or read
  // out of range. A valid mesh past 32-bit ids gets the separate functions.
  s = MeshSummary{};
  s.vertices = m.no_vertices();
  s.faces = m.no_faces();
  s.edges = m.no_edges();
  s.halfedges = m.no_halfedges();
  s.valid = valid(m);
  s.used_vertices = 0;
  for (VertexID v : m.vertices()) s.used_vertices += m.out(v).valid();
  {
    const auto [lo, hi] = bbox(m);
    s.bbox_min = lo;
    s.bbox_max = hi;
  }
  if (!s.valid) return s;
  s.components = connected_components(m);
  s.boundary_loops = count_boundary_curves(m);
  s.closed = s.boundary_loops == 0;
  if (s.closed && s.faces > 0) {
    const auto [a, vol] = area_and_volume(m);
    s.area = a;
    s.volume = vol;
  } else {
    s.area = area(m);
    s.volume.reset();
  }
  s.face_degrees.clear();
  for (FaceID f : m.faces()) {
    std::size_t n = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID) { ++n; });
    if (n >= s.face_degrees.size()) s.face_degrees.resize(n + 1, 0);
    ++s.face_degrees[n];
  }
  return s;
}

}  // namespace hmesh
