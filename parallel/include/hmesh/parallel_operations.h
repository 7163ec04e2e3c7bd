#pragma once
/// The parallel component's `hmesh process` operations.
#include "hmesh/operations.h"

namespace hmesh {

/// Register laplacian_smooth, taubin_smooth, loop_subdivide, loop_split,
/// loop_smooth, cc_subdivide, cc_split and cc_smooth (pygel3d names and defaults);
/// and remove_caps, remove_needles, close_holes, triangulate, extrude_faces (fset:
/// face ids separated by spaces or ';'), kill_face_loop, kill_degenerate_face_loops
/// and from_points (xaxis, yaxis: three numbers each; replaces the mesh by the
/// Delaunay triangulation of its vertices).
void register_parallel_operations(OperationRegistry& registry);

}  // namespace hmesh
