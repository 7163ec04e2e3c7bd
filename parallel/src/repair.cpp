// remove_caps, remove_needles, close_holes.
//
// The sweeps are GEL's serial sweeps made cheaper: a parallel pass flags the
// elements that can act at all (a cap, a vertex with a short edge), then a
// min-heap of ids replays the sweep over those only. An edit may change the
// shape of other elements; those with a higher id than the current one are
// pushed onto the heap (the sweep has not reached them yet, GEL would look at
// them in their new shape), those with a lower id wait for the next sweep
// (remove_needles) or are left (remove_caps sweeps once, as GEL).
#include "hmesh/repair.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <queue>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "hmesh/errors.h"
#include "hmesh/measures.h"

namespace hmesh {
namespace {

constexpr std::uint32_t kNone = Manifold::kNone;

/// Ids i in [0, n) with pred(i), in increasing order; pred runs in parallel.
template <class Pred>
std::vector<std::uint32_t> flagged(std::size_t n, const Pred& pred) {
  std::vector<std::uint8_t> flag(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i)
                        flag[i] = pred(static_cast<std::uint32_t>(i)) ? 1 : 0;
                    });
  std::vector<std::uint32_t> ids;
  for (std::size_t i = 0; i < n; ++i)
    if (flag[i]) ids.push_back(static_cast<std::uint32_t>(i));
  return ids;
}

/// A min-heap of ids without duplicates.
class IdHeap {
 public:
  explicit IdHeap(std::size_t n) : queued_(n, 0) {}
  void push(std::uint32_t i) {
    if (i >= queued_.size()) queued_.resize(i + 1, 0);
    if (queued_[i]) return;
    queued_[i] = 1;
    heap_.push(i);
  }
  bool empty() const { return heap_.empty(); }
  std::uint32_t pop() {
    const std::uint32_t i = heap_.top();
    heap_.pop();
    queued_[i] = 0;
    return i;
  }

 private:
  std::vector<std::uint8_t> queued_;
  std::priority_queue<std::uint32_t, std::vector<std::uint32_t>, std::greater<>> heap_;
};

bool is_triangle(const Manifold& m, FaceID f) {
  const HalfEdgeID h = m.last(f);
  return m.next(m.next(m.next(h))) == h;
}

/// Cosine of the largest angle of triangle abc (GEL's min_angle: the smallest
/// of the three corner cosines).
double cos_largest_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 x = (b - a).normalized(), y = (c - b).normalized(), z = (a - c).normalized();
  return std::min({-x.dot(z), -y.dot(x), -z.dot(y)});
}

/// The halfedge of triangle f opposite its corner with an angle above thresh,
/// or invalid (GEL skips faces with an edge shorter than 1e-20).
HalfEdgeID cap_edge(const Manifold& m, FaceID f, double thresh) {
  if (!is_triangle(m, f)) return HalfEdgeID{};
  const HalfEdgeID h0 = m.last(f);
  HalfEdgeID h = h0;
  for (int i = 0; i < 3; ++i, h = m.next(h))
    if ((m.pos(m.vert(h)) - m.pos(m.source(h))).norm() < 1e-20) return HalfEdgeID{};
  for (int i = 0; i < 3; ++i, h = m.next(h)) {
    const Vec3& a = m.pos(m.source(h));
    const Vec3& b = m.pos(m.vert(h));
    const Vec3& c = m.pos(m.vert(m.next(h)));
    const double cosang = std::clamp((a - c).normalized().dot((b - c).normalized()), -1.0, 1.0);
    if (std::acos(cosang) > thresh) return h;
  }
  return HalfEdgeID{};
}

/// Sum over faces of (n_f . d)^2: the error of moving a point by d w.r.t. the
/// planes of those faces.
template <class Faces>
double plane_error(const Manifold& m, const Faces& faces, const Vec3& d) {
  double e = 0;
  for (FaceID f : faces) {
    const double t = m.face_normal(f).dot(d);
    e += t * t;
  }
  return e;
}

}  // namespace

std::size_t remove_caps(Manifold& m, double thresh) {
  if (!(thresh > 0 && thresh <= std::numbers::pi))
    throw InvalidArgument("remove_caps: thresh must be an angle in (0, pi], got " +
                          std::to_string(thresh));
  const std::size_t nf = m.no_allocated_faces();
  std::vector<std::uint32_t> caps = flagged(nf, [&](std::uint32_t f) {
    return m.face_in_use(FaceID{f}) && cap_edge(m, FaceID{f}, thresh).valid();
  });
  IdHeap heap(nf);
  for (std::uint32_t f : caps) heap.push(f);
  std::size_t flips = 0;
  std::vector<FaceID> around;
  while (!heap.empty()) {
    const FaceID f{heap.pop()};
    if (!m.face_in_use(f)) continue;
    const HalfEdgeID h = cap_edge(m, f, thresh);
    if (!h.valid()) continue;
    const HalfEdgeID ho = m.opp(h);
    const FaceID g = m.face(ho);
    if (!g.valid() || !is_triangle(m, g) || !m.precond_flip_edge(h)) continue;
    const VertexID vc = m.vert(m.next(h));
    const Vec3 a = m.pos(m.source(h)), b = m.pos(m.vert(h)), c = m.pos(vc);
    const Vec3 d = m.pos(m.vert(m.next(ho)));
    const double before = std::min(cos_largest_angle(a, b, c), cos_largest_angle(b, a, d));
    const double after = std::min(cos_largest_angle(c, a, d), cos_largest_angle(c, d, b));
    if (!(before < after)) continue;
    // Snap the cap vertex onto the long edge where that is the smaller error.
    const Vec3 e = (b - a).normalized();
    const Vec3 proj = a + e * e.dot(c - a);
    around.clear();
    m.for_each_outgoing(vc, [&](HalfEdgeID x) {
      if (m.face(x).valid()) around.push_back(m.face(x));
    });
    const FaceID fg[2] = {f, g};
    const bool snap = plane_error(m, fg, c - proj) > plane_error(m, around, proj - c);
    if (snap) m.pos(vc) = proj;
    m.flip_edge(h);
    ++flips;
    // Faces whose shape changed and that the sweep has not reached yet.
    auto requeue = [&](FaceID x) {
      if (x.index() > f.index()) heap.push(x.index());
    };
    requeue(g);
    if (snap)
      for (FaceID x : around) requeue(x);
  }
  return flips;
}

std::size_t remove_needles(Manifold& m, double thresh, bool average_positions) {
  if (!(thresh >= 0) || !std::isfinite(thresh))
    throw InvalidArgument("remove_needles: thresh must be finite and >= 0, got " +
                          std::to_string(thresh));
  if (m.no_edges() == 0) return 0;
  const double limit = thresh * average_edge_length(m);
  const double limit2 = limit * limit;
  auto short_edge = [&](HalfEdgeID h) {
    return (m.pos(m.vert(h)) - m.pos(m.source(h))).squaredNorm() < limit2;
  };
  // The incoming halfedge of v to collapse (v survives), or invalid.
  auto pick = [&](VertexID v) {
    HalfEdgeID best{};
    double best_l = 0;
    if (!m.out(v).valid() || m.is_vertex_at_boundary(v)) return best;
    m.for_each_outgoing(v, [&](HalfEdgeID x) {
      const HalfEdgeID in = m.opp(x);
      if (!short_edge(in)) return;
      const double l = (m.pos(m.vert(x)) - m.pos(v)).squaredNorm();
      if (best.valid() && !(l < best_l || (l == best_l && in.index() < best.index()))) return;
      if (!m.precond_collapse_edge(in)) return;
      best = in;
      best_l = l;
    });
    return best;
  };
  const std::size_t nv = m.no_allocated_vertices();
  std::vector<std::uint32_t> sweep = flagged(nv, [&](std::uint32_t i) {
    const VertexID v{i};
    if (!m.vertex_in_use(v) || !m.out(v).valid()) return false;
    bool any = false;
    m.for_each_outgoing(v, [&](HalfEdgeID x) { any = any || short_edge(x); });
    return any;
  });
  std::size_t collapses = 0;
  std::vector<std::uint32_t> next_sweep;
  std::vector<std::uint8_t> in_next(nv, 0);
  while (!sweep.empty()) {
    IdHeap heap(nv);
    for (std::uint32_t v : sweep) heap.push(v);
    next_sweep.clear();
    while (!heap.empty()) {
      const VertexID v{heap.pop()};
      if (!m.vertex_in_use(v)) continue;
      const HalfEdgeID h = pick(v);
      if (!h.valid()) continue;
      m.collapse_edge(h, average_positions);
      ++collapses;
      // v and its (new) neighbours may have changed; v itself acts again only
      // in the next sweep (one collapse per vertex and sweep, as GEL).
      auto requeue = [&](VertexID w) {
        if (w.index() > v.index()) {
          heap.push(w.index());
        } else if (!in_next[w.index()]) {
          in_next[w.index()] = 1;
          next_sweep.push_back(w.index());
        }
      };
      if (m.vertex_in_use(v)) {
        requeue(v);
        m.for_each_outgoing(v, [&](HalfEdgeID x) { requeue(m.vert(x)); });
      }
    }
    std::sort(next_sweep.begin(), next_sweep.end());
    for (std::uint32_t w : next_sweep) in_next[w] = 0;
    sweep.swap(next_sweep);
  }
  return collapses;
}

std::size_t close_holes(Manifold& m, int max_size) {
  if (max_size < 0)
    throw InvalidArgument("close_holes: max_size must be >= 0, got " + std::to_string(max_size));
  std::size_t closed_count = 0;
  const std::size_t nh = m.no_allocated_halfedges();
  std::vector<std::uint8_t> seen(nh, 0);
  for (std::uint32_t i = 0; i < nh; ++i) {
    const HalfEdgeID h0{i};
    if (!m.halfedge_in_use(h0) || m.face(h0).valid() || seen[i]) continue;
    int count = 0;
    HalfEdgeID h = h0;
    do {
      seen[h.index()] = 1;
      ++count;
      h = m.next(h);
    } while (h != h0);
    if (count < max_size) {
      m.close_hole(h0);
      ++closed_count;
    }
  }
  return closed_count;
}

}  // namespace hmesh
