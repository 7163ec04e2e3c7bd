#pragma once
/// Whole-mesh smoothing (pygel3d laplacian_smooth, taubin_smooth,
/// anisotropic_smooth, regularize_quads), in parallel.
#include "hmesh/manifold.h"

namespace hmesh {

/// Uniform Laplacian smoothing (pygel3d laplacian_smooth): each sweep moves every
/// vertex to p + w * (average of its one-ring - p). Jacobi update: new positions
/// read only old ones, so the result is bit-identical for any thread count.
/// Boundary vertices move, as in GEL; isolated vertices stay put (GEL gives NaN
/// there) and meshes with fewer than 8 vertices work (GEL divides by zero).
/// @param w  step, finite, usually in [0, 1]   @param iter  sweeps, >= 0
/// @throws hmesh::InvalidArgument on a non-finite w or negative iter
/// Cost O(iter * #halfedges); extra memory one position array and the one-rings
/// as index arrays (4 bytes per vertex and per halfedge), built once per call.
void laplacian_smooth(Manifold& m, double w = 0.5, int iter = 1);

/// Taubin smoothing (pygel3d taubin_smooth): 2 * iter uniform Laplacian sweeps
/// with alternating steps lambda = 0.5 and mu = -0.52, as GEL, which keeps the
/// volume nearly constant. Same determinism and odd-input behaviour as
/// laplacian_smooth; boundary vertices move, as in GEL.
/// @throws hmesh::InvalidArgument on a negative iter
void taubin_smooth(Manifold& m, int iter = 1);

/// Anisotropic smoothing (pygel3d anisotropic_smooth), iter times: every face
/// normal is replaced by a bilateral average over the face and the faces that
/// share a vertex with it, each weighted by its area times
/// exp(-(sharpness * |n_f - n_g| / (pi/8))^2) -- a Gaussian of the (chordal)
/// angle between the normals, so with sharpness 0 the plain area-weighted mean
/// and, at the default 0.5, normals 90 degrees apart weigh about 2%; then every
/// face is rotated about its centroid onto its new normal and each vertex moves
/// to the mean of its rotated corners. Jacobi, deterministic. GEL's weight is
/// exp(-sharpness * angle / pi) over a neighbourhood that counts faces several
/// times, which smooths across creases even at high sharpness.
/// @param sharpness >= 0   @param iter >= 0
/// @throws hmesh::InvalidArgument on a negative or non-finite sharpness or a
///         negative iter
/// Cost O(iter * #halfedges * valence); extra memory 4 vectors per face.
void anisotropic_smooth(Manifold& m, double sharpness = 0.5, int iter = 1);

/// Quad regularisation (pygel3d regularize_quads), iter times: in every quad
/// with centroid c and diagonals of lengths la, lb, each corner's target is c
/// plus l = (1 - shrink) (la + lb) / 4 along its diagonal (away from the
/// opposite corner), which makes the diagonals equal and bisected at c; a
/// vertex moves to w * (mean of its targets over its quads) + (1 - w) * p, as
/// GEL. Non-quad faces are ignored; vertices in no quad stay put (GEL divides
/// by zero there). Jacobi, deterministic.
/// @throws hmesh::InvalidArgument on a non-finite w or shrink or negative iter
void regularize_quads(Manifold& m, double w = 0.5, double shrink = 0.0, int iter = 1);

}  // namespace hmesh
