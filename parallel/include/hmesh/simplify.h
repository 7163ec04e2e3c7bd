#pragma once
/// Mesh simplification and edge refinement (pygel3d quadric_simplify,
/// refine_edges).
#include "hmesh/manifold.h"

namespace hmesh {

/// Garland-Heckbert simplification by edge collapses (pygel3d quadric_simplify).
///
/// Every vertex carries the quadric of the planes of its faces, weighted by
/// face area, plus, on a boundary, planes through each boundary edge at right
/// angles to its face (weighted 10 x the squared edge length), which hold the
/// boundary in place. Collapsing an edge merges the two quadrics and places
/// the survivor where the merged quadric is smallest; directions whose
/// eigenvalue is below singular_thresh x the largest one are left at the
/// edge midpoint (so flat or creased regions do not send vertices far away).
/// The cost of a collapse is the merged quadric's value there.
///
/// The collapses run in two phases on a copy of the mesh renumbered along a
/// space-filling curve. First the vertices are cut into patches of 16384
/// consecutive ids (compact pieces of surface; the cut depends on the mesh
/// alone), and each patch, on its own task, takes collapses in the classic
/// greedy order (cheapest first, ties by edge id) whose neighbourhoods (the
/// faces around both end points) lie wholly inside it, in stages up to a
/// common cost limit, until about 90% of the collapses are done. Then one
/// sequential greedy pass over the whole mesh does the rest, the patch
/// borders included. The result is bit-identical for any thread count and
/// close to, but not the same as, GEL's one-at-a-time greedy order over the
/// whole mesh.
///
/// Every collapse keeps the mesh a valid manifold: the kernel's seven
/// precond_collapse_edge tests (link condition, no merged holes, no
/// tetrahedron collapse), and no face may turn by 90 degrees or more (or
/// lose its area). Boundaries stay boundaries; closed meshes stay closed.
///
/// Stops after round(V - keep_fraction x V) collapses (GEL's count: about
/// keep_fraction x V vertices are left, V the live vertices at the start), or
/// when no collapse is left whose root-mean-square plane distance (the cost
/// over the quadric's total weight) is at most error_thresh x the radius of
/// the bounding sphere (GEL: the same threshold on its unweighted QEM value);
/// the default 1 in effect never stops early. Removed elements stay dead
/// until cleanup(), as in GEL.
/// @param keep_fraction    in [0, 1]; 1 leaves the mesh unchanged
/// @param singular_thresh  finite, >= 0
/// @param error_thresh     finite, >= 0
/// @throws hmesh::InvalidArgument on arguments out of range or NaN
/// Cost O(#edges) once, then O(log #edges) heap work per collapse plus work in
/// the one- and two-rings of each collapse; the final sequential pass (about
/// a tenth of the collapses and a heap over the edges left) does not speed up
/// with threads. Both phases run on a copy of the mesh renumbered along a
/// space-filling curve (for memory locality), written back at the end: extra
/// memory about 170 bytes per vertex and 50 per edge while it runs.
/// Attributes and the ids of surviving elements are untouched.
void quadric_simplify(Manifold& m, double keep_fraction, double singular_thresh = 1e-4,
                      double error_thresh = 1);

/// Split every edge at least `threshold` long that has a face on one side
/// (pygel3d refine_edges, GEL's rule): the new midpoint vertex has valency two
/// and its faces gain a corner (triangles become quads). Each edge is split at
/// most once; lengths are those before any split. Returns the number of splits.
/// New ids in increasing edge order (those of split_edge() called edge by
/// edge), with the splits applied in parallel: the same result for any thread
/// count. Attributes of new halfedges and edges are copied from the split
/// ones; new vertices take their attributes' defaults.
/// @throws hmesh::InvalidArgument on a NaN threshold
int refine_edges(Manifold& m, double threshold);

}  // namespace hmesh
