#pragma once
// The vertex quadric of quadric_simplify and the placement of a collapsed
// edge's survivor (not installed; shared by simplify.cpp and its tests).
//
// The placement minimises the quadric in the directions whose eigenvalue is
// at least singular_thresh x the largest and keeps the edge's midpoint in the
// others. On finely tessellated smooth surfaces most merged quadrics have one
// such "flat" direction (the planes around two neighbouring vertices have
// nearly the same normal), so that case is solved without a general
// eigen-decomposition: the smallest eigenvalue comes from Newton's method on
// the characteristic polynomial, its eigenvector from a cross product of two
// rows of the shifted matrix, and the other two directions from one 3 x 3
// solve. Eigen's closed-form solver remains for the cases these steps cannot
// settle cleanly (two nearly equal small eigenvalues, no convergence).
#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "hmesh/manifold.h"

namespace hmesh::detail {

/// Sum of w (n.x + d)^2 over planes: x^T A x + 2 b.x + c, A stored as its
/// upper triangle (xx, xy, xz, yy, yz, zz).
struct Quadric {
  std::array<double, 6> a{};
  std::array<double, 3> b{};
  double c = 0;

  void add_plane(const Vec3& n, double d, double w) {
    a[0] += w * n[0] * n[0];
    a[1] += w * n[0] * n[1];
    a[2] += w * n[0] * n[2];
    a[3] += w * n[1] * n[1];
    a[4] += w * n[1] * n[2];
    a[5] += w * n[2] * n[2];
    b[0] += w * d * n[0];
    b[1] += w * d * n[1];
    b[2] += w * d * n[2];
    c += w * d * d;
  }
  Quadric operator+(const Quadric& o) const {
    Quadric r;
    for (int i = 0; i < 6; ++i) r.a[i] = a[i] + o.a[i];
    for (int i = 0; i < 3; ++i) r.b[i] = b[i] + o.b[i];
    r.c = c + o.c;
    return r;
  }
  Eigen::Matrix3d A() const {
    Eigen::Matrix3d m;
    m << a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5];
    return m;
  }
  /// Sum of the plane weights (the normals are unit vectors).
  double weight() const { return a[0] + a[3] + a[5]; }
};

struct Placement {
  Vec3 x;
  double err;
};

/// The step y = -sum u (u.bb) / l over the unit eigenvectors u of the
/// symmetric a (upper triangle) whose eigenvalue l is above thresh x the
/// largest, by Eigen's closed-form solver.
inline Vec3 eigen_step(const std::array<double, 6>& a, const Vec3& bb, double thresh) {
  Eigen::Matrix3d m;
  m << a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5];
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(m);
  const Vec3 lam = es.eigenvalues();
  const double lmax = lam[2];
  Vec3 y = Vec3::Zero();
  if (lmax > 0)
    for (int i = 0; i < 3; ++i)
      if (lam[i] > thresh * lmax) {
        const Vec3 u = es.eigenvectors().col(i);
        y -= u * (u.dot(bb) / lam[i]);
      }
  return y;
}

/// A unit vector spanning the null space of the symmetric s (upper triangle)
/// when s has rank 2 or nearly so: the longest cross product of two of its
/// rows. False if all three vanish.
inline bool null_direction(const std::array<double, 6>& s, Vec3& u) {
  const Vec3 r0(s[0], s[1], s[2]), r1(s[1], s[3], s[4]), r2(s[2], s[4], s[5]);
  const Vec3 c0 = r0.cross(r1), c1 = r0.cross(r2), c2 = r1.cross(r2);
  const double n0 = c0.squaredNorm(), n1 = c1.squaredNorm(), n2 = c2.squaredNorm();
  const Vec3& c = n0 >= n1 ? (n0 >= n2 ? c0 : c2) : (n1 >= n2 ? c1 : c2);
  const double n = std::max(n0, std::max(n1, n2));
  if (!(n > 0) || !std::isfinite(n)) return false;
  u = c * (1.0 / std::sqrt(n));
  return true;
}

/// The placement step y for a positive semi-definite a (upper triangle) with
/// trace t > 0, the sum s2 of its principal 2 x 2 minors and determinant det,
/// when the bound of place() could not prove all eigenvalues large: the same
/// rule as eigen_step (up to rounding), for the eigenvalues l0 <= l1 <= l2.
inline Vec3 singular_step(const std::array<double, 6>& a, const Vec3& bb, double t, double s2, double det,
                          double thresh) {
  // p(l) = det(A - l I) = det - s2 l + t l^2 - l^3.
  auto shifted = [&](double l) {
    return std::array<double, 6>{a[0] - l, a[1], a[2], a[3] - l, a[4], a[5] - l};
  };
  // The largest eigenvalue by Newton's method from t (>= l2) downwards: p is
  // concave and decreasing above t / 3 <= l2, so the iterates fall
  // monotonically to l2 (fast when l2 is well apart from l1).
  auto largest = [&](double& l2) {
    double l = t;
    for (int it = 0; it < 32; ++it) {
      const double p = det + l * (-s2 + l * (t - l));
      const double dp = -s2 + l * (2 * t - 3 * l);
      if (!(dp < 0)) return false;
      const double step = p / dp;  // >= 0 up to rounding
      if (!(step > 1e-15 * t)) {
        l2 = l;
        return true;
      }
      l -= step;
    }
    return false;
  };
  // l1 <= s2 / l2 and l2 >= t / 3, so s2 <= thresh t^2 / 9 means l1 (and l0)
  // are at most thresh x l2: only the largest direction is solved in.
  const bool rank1 = s2 <= thresh * t * t / 9;
  double l0 = 0, l1l2 = 0, l2 = 0;
  if (!rank1) {
    // The smallest eigenvalue by Newton's method from 0: p is convex and
    // decreasing on [0, l0] (l0 <= t / 3), so the iterates rise
    // monotonically to l0 (fast when l0 is well below l1). Near l0 the error
    // after a step is about step^2 x p'' / (2 |p'|) <= step^2 t / s2, so the
    // loop ends after a step with step^2 <= 1e-14 s2: l0 is then known to
    // about 1e-14 t, enough for the direction (error ~ that / (l1 - l0)) and
    // far below the threshold's scale.
    double l = 0;
    bool converged = false;
    for (int it = 0; it < 32; ++it) {
      const double p = det + l * (-s2 + l * (t - l));
      const double dp = -s2 + l * (2 * t - 3 * l);
      if (!(dp < 0)) break;
      const double step = -p / dp;
      if (!(step > 1e-15 * t)) {
        converged = true;
        break;
      }
      l += step;
      if (step * step <= 1e-14 * s2) {
        converged = true;
        break;
      }
    }
    if (!converged) return eigen_step(a, bb, thresh);
    l0 = l;
    // l1 + l2 = t - l0 and l1 l2 = s2 - l0 (l1 + l2).
    const double sum = t - l0, prod = s2 - l0 * sum;
    l2 = 0.5 * (sum + std::sqrt(std::max(0.0, sum * sum - 4 * prod)));
    if (!(l2 > 0)) return eigen_step(a, bb, thresh);
    l1l2 = prod;  // l1 x l2: the tests below compare l1 without dividing
  } else if (!largest(l2) || !(l2 > 0)) {
    return eigen_step(a, bb, thresh);
  }
  const double cut = thresh * l2;
  if (!rank1 && l0 > cut) {
    // All three directions: the full solve by the adjugate.
    const double c00 = a[3] * a[5] - a[4] * a[4], c01 = a[2] * a[4] - a[1] * a[5],
                 c02 = a[1] * a[4] - a[2] * a[3], c11 = a[0] * a[5] - a[2] * a[2],
                 c12 = a[1] * a[2] - a[0] * a[4], c22 = a[0] * a[3] - a[1] * a[1];
    if (!(det > 0)) return eigen_step(a, bb, thresh);
    const double s = -1.0 / det;
    return Vec3(c00 * bb[0] + c01 * bb[1] + c02 * bb[2], c01 * bb[0] + c11 * bb[1] + c12 * bb[2],
                c02 * bb[0] + c12 * bb[1] + c22 * bb[2]) *
           s;
  }
  if (rank1 || !(l1l2 > cut * l2)) {
    // Only the largest direction: u2 spans the null space of A - l2 I,
    // whose other eigenvalues (l0 - l2, l1 - l2) are both far from 0.
    Vec3 u;
    if (!null_direction(shifted(l2), u)) return eigen_step(a, bb, thresh);
    return -u * (u.dot(bb) / l2);
  }
  // Two directions: l0 is dropped. Its eigenvector u0 spans the null space
  // of A - l0 I, well defined only if l0 is clearly apart from l1.
  if (!(l1l2 - l0 * l2 > 1e-3 * l1l2)) return eigen_step(a, bb, thresh);
  Vec3 u;
  if (!null_direction(shifted(l0), u)) return eigen_step(a, bb, thresh);
  // On the plane normal to u0, A equals B = A + l2 u0 u0^T, which is
  // invertible (eigenvalues l0 + l2, l1, l2) and keeps that plane: the step
  // is -B^-1 of bb's part in the plane.
  const std::array<double, 6> bm{a[0] + l2 * u[0] * u[0], a[1] + l2 * u[0] * u[1], a[2] + l2 * u[0] * u[2],
                                 a[3] + l2 * u[1] * u[1], a[4] + l2 * u[1] * u[2], a[5] + l2 * u[2] * u[2]};
  const Vec3 h = bb - u * u.dot(bb);
  const double c00 = bm[3] * bm[5] - bm[4] * bm[4], c01 = bm[2] * bm[4] - bm[1] * bm[5],
               c02 = bm[1] * bm[4] - bm[2] * bm[3], c11 = bm[0] * bm[5] - bm[2] * bm[2],
               c12 = bm[1] * bm[2] - bm[0] * bm[4], c22 = bm[0] * bm[3] - bm[1] * bm[1];
  const double bdet = bm[0] * c00 + bm[1] * c01 + bm[2] * c02;
  if (!(bdet > 0)) return eigen_step(a, bb, thresh);
  const double s = -1.0 / bdet;
  Vec3 y = Vec3(c00 * h[0] + c01 * h[1] + c02 * h[2], c01 * h[0] + c11 * h[1] + c12 * h[2],
                c02 * h[0] + c12 * h[1] + c22 * h[2]) *
           s;
  // Rounding leaves a trace of u0 in y; the rule keeps that direction.
  return y - u * u.dot(y);
}

/// The minimiser of q near the midpoint of p0 and p1: directions with an
/// eigenvalue below singular_thresh x the largest stay at the midpoint.
///
/// Fast path: for a symmetric positive semi-definite A with trace t,
/// determinant d and sum of principal 2 x 2 minors s2 (= l0 l1 + l0 l2 +
/// l1 l2 >= the product of the two largest eigenvalues), the largest
/// eigenvalue is at most t and the smallest at least d / s2, so
/// d > singular_thresh x t x s2 proves that every eigenvalue passes the
/// threshold; then the full solve A y = -bb by the adjugate gives the
/// minimiser directly. Otherwise (flat or creased neighbourhoods)
/// singular_step finds which directions to solve in.
/// `exact_eigen` takes Eigen's solver for that case instead (the rule as it
/// was first written; tests compare the two).
inline Placement place(const Quadric& q, const Vec3& p0, const Vec3& p1, double singular_thresh,
                       bool exact_eigen = false) {
  const Vec3 x0 = 0.5 * (p0 + p1);
  const auto& a = q.a;
  // A x0, and bb = b + A x0: in coordinates y = x - x0 the quadric is
  // y^T A y + 2 bb.y + c0.
  const Vec3 ax(a[0] * x0[0] + a[1] * x0[1] + a[2] * x0[2], a[1] * x0[0] + a[3] * x0[1] + a[4] * x0[2],
                a[2] * x0[0] + a[4] * x0[1] + a[5] * x0[2]);
  const Vec3 b(q.b[0], q.b[1], q.b[2]);
  const Vec3 bb = b + ax;
  const double c0 = x0.dot(ax) + 2 * b.dot(x0) + q.c;
  const double t = a[0] + a[3] + a[5];
  if (!(t > 0)) return {x0, std::max(0.0, c0)};
  const double c00 = a[3] * a[5] - a[4] * a[4], c01 = a[2] * a[4] - a[1] * a[5],
               c02 = a[1] * a[4] - a[2] * a[3], c11 = a[0] * a[5] - a[2] * a[2],
               c12 = a[1] * a[2] - a[0] * a[4], c22 = a[0] * a[3] - a[1] * a[1];
  const double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
  const double s2 = c00 + c11 + c22;
  Vec3 y;
  // (s2 and det are rounded sums: on a rank-1 quadric they can come out as
  // 0 and a tiny negative s2, which must not pass as "all large".)
  if (det > 0 && s2 > 0 && det > singular_thresh * t * s2) {
    const double s = -1.0 / det;
    y = Vec3(c00 * bb[0] + c01 * bb[1] + c02 * bb[2], c01 * bb[0] + c11 * bb[1] + c12 * bb[2],
             c02 * bb[0] + c12 * bb[1] + c22 * bb[2]) *
        s;
  } else if (exact_eigen || !std::isfinite(s2) || !std::isfinite(det)) {
    y = eigen_step(a, bb, singular_thresh);
  } else {
    y = singular_step(a, bb, t, s2, det, singular_thresh);
  }
  const double err = std::max(0.0, c0 + bb.dot(y));
  return {x0 + y, err};
}

}  // namespace hmesh::detail
