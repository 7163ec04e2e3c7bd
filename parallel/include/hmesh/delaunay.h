#pragma once
/// 2.5-D Delaunay triangulation of points (pygel3d Manifold.from_points).
///
/// pygel3d offers this as the class method Manifold.from_points; here it is the
/// free function hmesh::from_points, because the Delaunay code belongs to the
/// parallel component and the kernel's Manifold may not depend on it.
#include <span>

#include "hmesh/manifold.h"

namespace hmesh {

/// The Delaunay triangulation of pts seen as a height field over the plane
/// spanned by xaxis and yaxis (pygel3d from_points): point i is projected to
/// (pts[i] . xaxis, pts[i] . yaxis), those 2-D points are triangulated, and the
/// triangles are built on the 3-D points. Vertex i of the result is pts[i], in
/// the caller's order; triangles are counter-clockwise in the (xaxis, yaxis)
/// plane, so their normals point along xaxis x yaxis.
///
/// Robust: the orientation and in-circle tests are exact (a floating-point
/// filter, then exact expansion arithmetic where the filter cannot decide), so
/// collinear runs, cocircular points (grids) and near-degenerate input give a
/// valid triangulation in which no point lies strictly inside a triangle's
/// circumcircle (for cocircular points any of the Delaunay choices is taken,
/// deterministically). Points whose projections coincide are triangulated once
/// (the lowest index); the others stay as isolated vertices. With fewer than
/// three distinct projections, or all of them on one line, there are no
/// triangles (every vertex isolated). Projections are exact for the triangulation
/// only up to the rounding of the two dot products.
/// Algorithm: Guibas and Stolfi's divide and conquer on a quad-edge structure.
/// Serial, deterministic. Cost O(n log n) time, O(n) memory.
/// @throws hmesh::InvalidArgument if a coordinate is not finite, or if xaxis
///         and yaxis are zero, not finite or parallel
Manifold from_points(std::span<const Vec3> pts, const Vec3& xaxis = Vec3(1, 0, 0),
                     const Vec3& yaxis = Vec3(0, 1, 0));

/// Flat-array form: pts holds 3 * N coordinates (as pygel3d's N x 3 array).
/// @throws hmesh::InvalidArgument also if pts.size() is not a multiple of 3
Manifold from_points(std::span<const double> pts, const Vec3& xaxis = Vec3(1, 0, 0),
                     const Vec3& yaxis = Vec3(0, 1, 0));

/// Exact predicates used by from_points, public for tests and reuse.
/// orient2d > 0 if a, b, c turn counter-clockwise, < 0 clockwise, 0 collinear.
int orient2d_sign(const double* a, const double* b, const double* c);
/// incircle > 0 if d lies inside the circle through a, b, c (counter-clockwise),
/// < 0 outside, 0 on it. Both return only the sign (-1, 0 or 1).
int incircle_sign(const double* a, const double* b, const double* c, const double* d);

}  // namespace hmesh
