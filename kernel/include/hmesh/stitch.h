#pragma once
/// Gluing and orientation: pygel3d stitch, merge_coincident_boundary_vertices,
/// flip_orientation.
#include <cstddef>

#include "hmesh/manifold.h"

namespace hmesh {

/// Stitch together boundary edges whose end points coincide within rad.
/// Returns the number of boundary edges left unstitched (often because a stitch
/// would make the mesh non-manifold).
std::size_t stitch(Manifold& m, double rad = 1e-30);
/// Merge coincident boundary vertices, unless one lies in the other's one-ring
/// or their one-rings share a vertex.
void merge_coincident_boundary_vertices(Manifold& m, double rad = 1e-30);
/// Reverse the orientation of every face.
void flip_orientation(Manifold& m);

}  // namespace hmesh
