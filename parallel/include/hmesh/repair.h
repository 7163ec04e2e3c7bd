#pragma once
/// Mesh repair (pygel3d remove_caps, remove_needles, close_holes).
///
/// remove_caps and remove_needles are greedy sweeps in id order, as GEL's: the
/// candidates (caps, needle vertices) are found in parallel, then the edits are
/// applied one at a time in increasing id order, and an element whose shape an
/// edit changed is looked at again when the sweep reaches it. The result does
/// not depend on the thread count.
#include <cstddef>

#include "hmesh/manifold.h"

namespace hmesh {

/// Remove caps (pygel3d remove_caps): a cap is a triangle with an angle above
/// thresh (radians, close to pi: the closer to pi, the fewer triangles count as
/// caps). GEL's rule, in one sweep over the faces in id order: at a cap with
/// corner c opposite edge e, if flipping e lowers the larger of the two
/// triangles' largest angles, flip it, first moving c onto e where that costs
/// less (by the quadric of the normals of the faces around c) than leaving it
/// off e (by the quadric of e's two faces).
/// Differences from GEL: faces that are not triangles and caps whose long edge
/// is on the boundary or may not be flipped (precond_flip_edge) are left alone;
/// GEL asserts on non-triangles and may move c even when the flip then fails.
/// @param thresh angle in radians, finite, in (0, pi]
/// @throws hmesh::InvalidArgument on a threshold outside (0, pi]
/// @return the number of edges flipped
/// Cost O(#faces) to find caps (parallel), O(valence) per cap.
std::size_t remove_caps(Manifold& m, double thresh = 2.9);

/// Remove needles (pygel3d remove_needles): collapse edges shorter than
/// thresh * average_edge_length(m) (relative, as pygel3d documents it; GEL's
/// Python wrapper scales it and its C library then scales it again, so GEL's
/// effective threshold is thresh times the squared average length; we scale
/// once). As GEL, a vertex on the boundary is never the one kept; each short
/// edge into an interior vertex v is collapsed so that v survives (at its place,
/// or at the edge midpoint with average_positions), if collapse_edge's
/// preconditions allow it. Sweeps over the vertices in id order, one collapse
/// per vertex and sweep, until a sweep changes nothing (GEL's loop); a vertex
/// takes its shortest legal short edge (GEL: the first one around it).
/// @throws hmesh::InvalidArgument on a negative or non-finite thresh
/// @return the number of edges collapsed
/// Cost O(#vertices) to find candidates (parallel) plus O(valence^2) per
/// collapse. Ids of removed vertices become dead (no cleanup()).
std::size_t remove_needles(Manifold& m, double thresh = 0.05, bool average_positions = false);

/// Close holes (pygel3d close_holes): every boundary loop with fewer than
/// max_size edges (GEL's test) becomes one new polygonal face
/// (Manifold::close_hole), so a mesh whose holes are all small becomes closed.
/// Loops are closed in order of their lowest halfedge id.
/// @throws hmesh::InvalidArgument if max_size < 0
/// @return the number of holes closed
/// Cost O(#halfedges).
std::size_t close_holes(Manifold& m, int max_size = 100);

}  // namespace hmesh
