#pragma once
/// Whole-mesh smoothing (pygel3d laplacian_smooth, taubin_smooth), in parallel.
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

}  // namespace hmesh
