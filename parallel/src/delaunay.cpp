// 2.5-D Delaunay triangulation: exact predicates and Guibas-Stolfi divide and
// conquer on a quad-edge structure.
//
// Predicates: the determinant is first evaluated in double precision with a
// forward error bound (Shewchuk, "Adaptive precision floating-point arithmetic
// and fast robust geometric predicates", 1997: the bounds (3 + 16 eps) eps and
// (10 + 96 eps) eps times the permanent); only when the value is within the
// bound is it recomputed exactly as a floating-point expansion (a sum of
// non-overlapping doubles built from exact two-sums and fma two-products), whose
// sign is that of its largest component.
#include "hmesh/delaunay.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "hmesh/errors.h"

namespace hmesh {
namespace {

// ------------------------------------------------------------- expansions
using Expansion = std::vector<double>;  // increasing magnitude, non-overlapping

inline void two_sum(double a, double b, double& x, double& y) {
  x = a + b;
  const double bv = x - a, av = x - bv;
  y = (a - av) + (b - bv);
}
inline void fast_two_sum(double a, double b, double& x, double& y) {  // |a| >= |b|
  x = a + b;
  y = b - (x - a);
}
inline void two_prod(double a, double b, double& x, double& y) {
  x = a * b;
  y = std::fma(a, b, -x);
}

/// a - b exactly, as a two-component expansion.
Expansion diff(double a, double b) {
  double x, y;
  two_sum(a, -b, x, y);
  Expansion e;
  if (y != 0) e.push_back(y);
  if (x != 0 || e.empty()) e.push_back(x);
  return e;
}

/// e + b (Shewchuk's Grow-Expansion, zeros dropped).
Expansion grow(const Expansion& e, double b) {
  Expansion h;
  h.reserve(e.size() + 1);
  double q = b;
  for (double x : e) {
    double s, t;
    two_sum(q, x, s, t);
    if (t != 0) h.push_back(t);
    q = s;
  }
  if (q != 0 || h.empty()) h.push_back(q);
  return h;
}

Expansion add(const Expansion& e, const Expansion& f) {
  Expansion r = e;
  for (double x : f) r = grow(r, x);
  return r;
}

/// e * b (Shewchuk's Scale-Expansion, zeros dropped).
Expansion scale(const Expansion& e, double b) {
  Expansion h;
  h.reserve(2 * e.size());
  double q, t;
  two_prod(e[0], b, q, t);
  if (t != 0) h.push_back(t);
  for (std::size_t i = 1; i < e.size(); ++i) {
    double p1, p0, s, u;
    two_prod(e[i], b, p1, p0);
    two_sum(q, p0, s, u);
    if (u != 0) h.push_back(u);
    fast_two_sum(p1, s, q, u);
    if (u != 0) h.push_back(u);
  }
  if (q != 0 || h.empty()) h.push_back(q);
  return h;
}

Expansion mul(const Expansion& e, const Expansion& f) {
  Expansion r{0.0};
  for (double x : f) r = add(r, scale(e, x));
  return r;
}

Expansion neg(Expansion e) {
  for (double& x : e) x = -x;
  return e;
}

int sign(const Expansion& e) {
  for (std::size_t i = e.size(); i-- > 0;)
    if (e[i] != 0) return e[i] > 0 ? 1 : -1;
  return 0;
}

constexpr double kEps = 0x1p-53;
constexpr double kCcwBound = (3.0 + 16.0 * kEps) * kEps;
constexpr double kIccBound = (10.0 + 96.0 * kEps) * kEps;

int orient_exact(const double* a, const double* b, const double* c) {
  const Expansion acx = diff(a[0], c[0]), bcy = diff(b[1], c[1]);
  const Expansion acy = diff(a[1], c[1]), bcx = diff(b[0], c[0]);
  return sign(add(mul(acx, bcy), neg(mul(acy, bcx))));
}

int incircle_exact(const double* a, const double* b, const double* c, const double* d) {
  const Expansion adx = diff(a[0], d[0]), ady = diff(a[1], d[1]);
  const Expansion bdx = diff(b[0], d[0]), bdy = diff(b[1], d[1]);
  const Expansion cdx = diff(c[0], d[0]), cdy = diff(c[1], d[1]);
  const Expansion alift = add(mul(adx, adx), mul(ady, ady));
  const Expansion blift = add(mul(bdx, bdx), mul(bdy, bdy));
  const Expansion clift = add(mul(cdx, cdx), mul(cdy, cdy));
  const Expansion bc = add(mul(bdx, cdy), neg(mul(cdx, bdy)));
  const Expansion ca = add(mul(cdx, ady), neg(mul(adx, cdy)));
  const Expansion ab = add(mul(adx, bdy), neg(mul(bdx, ady)));
  return sign(add(add(mul(alift, bc), mul(blift, ca)), mul(clift, ab)));
}

// ------------------------------------------------------------- quad edges
// Edge record e: 4 slots q, q+1, q+2, q+3 (the edge, its dual, the reverse,
// the reverse dual); onext per slot, origin per primal slot.
struct QuadEdges {
  std::vector<std::uint32_t> next;
  std::vector<std::uint32_t> org;  // per slot (only primal slots used)
  std::vector<std::uint8_t> dead;  // per record
  const std::vector<std::array<double, 2>>* p = nullptr;

  static std::uint32_t rot(std::uint32_t e) { return (e & ~3u) | ((e + 1) & 3u); }
  static std::uint32_t sym(std::uint32_t e) { return (e & ~3u) | ((e + 2) & 3u); }
  static std::uint32_t rot_inv(std::uint32_t e) { return (e & ~3u) | ((e + 3) & 3u); }
  std::uint32_t onext(std::uint32_t e) const { return next[e]; }
  std::uint32_t oprev(std::uint32_t e) const { return rot(next[rot(e)]); }
  std::uint32_t lnext(std::uint32_t e) const { return rot(next[rot_inv(e)]); }
  std::uint32_t rprev(std::uint32_t e) const { return next[sym(e)]; }
  std::uint32_t dest(std::uint32_t e) const { return org[sym(e)]; }

  std::uint32_t make_edge(std::uint32_t a, std::uint32_t b) {
    const std::uint32_t q = static_cast<std::uint32_t>(next.size());
    next.push_back(q);
    next.push_back(q + 3);
    next.push_back(q + 2);
    next.push_back(q + 1);
    org.push_back(a);
    org.push_back(0);
    org.push_back(b);
    org.push_back(0);
    dead.push_back(0);
    return q;
  }
  void splice(std::uint32_t a, std::uint32_t b) {
    const std::uint32_t alpha = rot(next[a]), beta = rot(next[b]);
    std::swap(next[a], next[b]);
    std::swap(next[alpha], next[beta]);
  }
  std::uint32_t connect(std::uint32_t a, std::uint32_t b) {
    const std::uint32_t e = make_edge(dest(a), org[b]);
    splice(e, lnext(a));
    splice(sym(e), b);
    return e;
  }
  void remove(std::uint32_t e) {
    splice(e, oprev(e));
    splice(sym(e), oprev(sym(e)));
    dead[e >> 2] = 1;
  }

  const double* pt(std::uint32_t v) const { return (*p)[v].data(); }
  bool ccw(std::uint32_t a, std::uint32_t b, std::uint32_t c) const {
    return orient2d_sign(pt(a), pt(b), pt(c)) > 0;
  }
  bool right_of(std::uint32_t x, std::uint32_t e) const { return ccw(x, dest(e), org[e]); }
  bool left_of(std::uint32_t x, std::uint32_t e) const { return ccw(x, org[e], dest(e)); }
  bool in_circle(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) const {
    return incircle_sign(pt(a), pt(b), pt(c), pt(d)) > 0;
  }

  /// Triangulate the sorted points [lo, hi) (at least 2); returns the
  /// counter-clockwise convex hull edge out of the leftmost point and the
  /// clockwise one out of the rightmost point.
  std::pair<std::uint32_t, std::uint32_t> build(std::uint32_t lo, std::uint32_t hi) {
    const std::uint32_t n = hi - lo;
    if (n == 2) {
      const std::uint32_t a = make_edge(lo, lo + 1);
      return {a, sym(a)};
    }
    if (n == 3) {
      const std::uint32_t s1 = lo, s2 = lo + 1, s3 = lo + 2;
      const std::uint32_t a = make_edge(s1, s2), b = make_edge(s2, s3);
      splice(sym(a), b);
      if (ccw(s1, s2, s3)) {
        connect(b, a);
        return {a, sym(b)};
      }
      if (ccw(s1, s3, s2)) {
        const std::uint32_t c = connect(b, a);
        return {sym(c), c};
      }
      return {a, sym(b)};  // collinear
    }
    const std::uint32_t mid = lo + n / 2;
    auto [ldo, ldi] = build(lo, mid);
    auto [rdi, rdo] = build(mid, hi);
    // The lower common tangent.
    for (;;) {
      if (left_of(org[rdi], ldi)) {
        ldi = lnext(ldi);
      } else if (right_of(org[ldi], rdi)) {
        rdi = rprev(rdi);
      } else {
        break;
      }
    }
    std::uint32_t basel = connect(sym(rdi), ldi);
    if (org[ldi] == org[ldo]) ldo = sym(basel);
    if (org[rdi] == org[rdo]) rdo = basel;
    // Zip up.
    for (;;) {
      auto valid = [&](std::uint32_t e) { return right_of(dest(e), basel); };
      std::uint32_t lcand = onext(sym(basel));
      if (valid(lcand)) {
        while (in_circle(dest(basel), org[basel], dest(lcand), dest(onext(lcand)))) {
          const std::uint32_t t = onext(lcand);
          remove(lcand);
          lcand = t;
        }
      }
      std::uint32_t rcand = oprev(basel);
      if (valid(rcand)) {
        while (in_circle(dest(basel), org[basel], dest(rcand), dest(oprev(rcand)))) {
          const std::uint32_t t = oprev(rcand);
          remove(rcand);
          rcand = t;
        }
      }
      const bool lv = valid(lcand), rv = valid(rcand);
      if (!lv && !rv) break;
      if (!lv || (rv && in_circle(dest(lcand), org[lcand], org[rcand], dest(rcand))))
        basel = connect(rcand, sym(basel));
      else
        basel = connect(sym(basel), sym(lcand));
    }
    return {ldo, rdo};
  }
};

inline bool same(const double* a, const double* b) { return a[0] == b[0] && a[1] == b[1]; }

}  // namespace

int orient2d_sign(const double* a, const double* b, const double* c) {
  const double l = (a[0] - c[0]) * (b[1] - c[1]);
  const double r = (a[1] - c[1]) * (b[0] - c[0]);
  const double det = l - r;
  const double bound = kCcwBound * (std::abs(l) + std::abs(r));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  // Repeated points (common in the merge step) are exactly degenerate.
  if (same(a, b) || same(b, c) || same(a, c)) return 0;
  return orient_exact(a, b, c);
}

int incircle_sign(const double* a, const double* b, const double* c, const double* d) {
  const double adx = a[0] - d[0], ady = a[1] - d[1];
  const double bdx = b[0] - d[0], bdy = b[1] - d[1];
  const double cdx = c[0] - d[0], cdy = c[1] - d[1];
  const double bc = bdx * cdy - cdx * bdy, ca = cdx * ady - adx * cdy, ab = adx * bdy - bdx * ady;
  const double al = adx * adx + ady * ady, bl = bdx * bdx + bdy * bdy, cl = cdx * cdx + cdy * cdy;
  const double det = al * bc + bl * ca + cl * ab;
  const double perm = (std::abs(bdx * cdy) + std::abs(cdx * bdy)) * al +
                      (std::abs(cdx * ady) + std::abs(adx * cdy)) * bl +
                      (std::abs(adx * bdy) + std::abs(bdx * ady)) * cl;
  const double bound = kIccBound * perm;
  if (det > bound) return 1;
  if (-det > bound) return -1;
  if (same(a, d) || same(b, d) || same(c, d)) return 0;  // d on the circle
  return incircle_exact(a, b, c, d);
}

Manifold from_points(std::span<const Vec3> pts, const Vec3& xaxis, const Vec3& yaxis) {
  if (!xaxis.allFinite() || !yaxis.allFinite() || !(xaxis.cross(yaxis).squaredNorm() > 0))
    throw InvalidArgument("from_points: xaxis and yaxis must be finite, non-zero and not parallel");
  const std::size_t n = pts.size();
  if (n >= Manifold::kNone / 8) throw InvalidArgument("from_points: too many points");
  for (std::size_t i = 0; i < n; ++i)
    if (!pts[i].allFinite())
      throw InvalidArgument("from_points: point " + std::to_string(i) + " is not finite");
  // Projected points in (x, y) order, duplicates dropped (the lowest index kept).
  std::vector<std::array<double, 2>> uv(n);
  for (std::size_t i = 0; i < n; ++i) uv[i] = {pts[i].dot(xaxis), pts[i].dot(yaxis)};
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return uv[a] != uv[b] ? uv[a] < uv[b] : a < b;
  });
  std::vector<std::array<double, 2>> sorted;
  std::vector<std::uint32_t> original;
  sorted.reserve(n);
  original.reserve(n);
  for (std::uint32_t i : order) {
    if (!sorted.empty() && sorted.back() == uv[i]) continue;
    sorted.push_back(uv[i]);
    original.push_back(i);
  }
  std::vector<int> tris;
  tris.reserve(6 * sorted.size());
  if (sorted.size() >= 3) {
    QuadEdges q;
    q.p = &sorted;
    // The merges create (and delete) more edges than the final 3n; room for 4n.
    q.next.reserve(16 * sorted.size());
    q.org.reserve(16 * sorted.size());
    q.dead.reserve(4 * sorted.size());
    q.build(0, static_cast<std::uint32_t>(sorted.size()));
    // Each triangle once: from its lowest primal slot, counter-clockwise.
    for (std::uint32_t rec = 0; rec < q.dead.size(); ++rec) {
      if (q.dead[rec]) continue;
      for (std::uint32_t e : {4 * rec, 4 * rec + 2}) {
        const std::uint32_t e1 = q.lnext(e), e2 = q.lnext(e1);
        if (q.lnext(e2) != e || e1 < e || e2 < e) continue;
        const std::uint32_t a = q.org[e], b = q.org[e1], c = q.org[e2];
        if (!q.ccw(a, b, c)) continue;  // the outer face of three hull points
        tris.insert(tris.end(), {static_cast<int>(original[a]), static_cast<int>(original[b]),
                                 static_cast<int>(original[c])});
      }
    }
  }
  std::vector<double> xyz(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = pts[i][k];
  return Manifold::from_triangles(std::span<const double>(xyz), std::span<const int>(tris));
}

Manifold from_points(std::span<const double> pts, const Vec3& xaxis, const Vec3& yaxis) {
  if (pts.size() % 3)
    throw InvalidArgument("from_points: " + std::to_string(pts.size()) +
                          " coordinates is not a multiple of 3");
  std::vector<Vec3> p(pts.size() / 3);
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = Vec3(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
  return from_points(std::span<const Vec3>(p), xaxis, yaxis);
}

}  // namespace hmesh
