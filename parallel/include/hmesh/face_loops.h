#pragma once
/// Face loops of quad meshes (pygel3d extrude_faces, kill_face_loop,
/// kill_degenerate_face_loops).
///
/// A face loop is a closed ring of quads, each entered through one edge (a
/// "rung") and left through the opposite one: from a halfedge h in a quad the
/// loop continues at opp(next(next(h))). Each loop can be walked in two
/// directions; the side of prev(h) is its "inside". Loops that reach a boundary
/// or a non-quad face, or pass through a face twice, are not used here (GEL's
/// kill_face_loop skips the latter too; it has undefined behaviour on the
/// former).
///
/// These edits rebuild the mesh from its polygons (Manifold::from_polygons), so
/// halfedge ids change; vertex and face ids are kept where stated. Attributes of
/// the common types (float, double, Vec3, int, uint8/32/64, int64) on vertices
/// and faces are carried (a merged vertex takes the value of its lowest old id,
/// a duplicated vertex its original's, new faces the default); halfedge and edge
/// attributes are dropped.
#include <span>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {

/// Insert a new face loop around the faces fset (pygel3d extrude_faces): every
/// edge between a face of fset and one outside it (or the boundary) gets a new
/// quad, and the vertices along those edges are split into an inner copy (used
/// by fset) and the outer original, at the same place, so the new quads have
/// zero area until the caller moves the faces. Returns the new faces, in
/// increasing id order. A mesh with dead elements is compacted first; then old
/// vertices and faces keep their ids and the new vertices and faces follow.
/// @throws hmesh::InvalidArgument if an id in fset is not a face in use
/// Cost O(#halfedges) (the mesh is rebuilt).
std::vector<FaceID> extrude_faces(Manifold& m, std::span<const FaceID> fset);

/// Remove the face loop around the patch of smallest area (pygel3d
/// kill_face_loop), GEL's way: the patch area is the sum of sqrt(face area)
/// over the faces on the loop's inside (flood fill up to the loop), the loop's
/// quads are removed and each rung contracted, its inside end moving to its
/// outside end (to the mean where more than two vertices merge), and then the
/// vertices inside the patch get 10 sweeps of uniform Laplacian smoothing (in id
/// order, as GEL). Returns false (mesh unchanged) if m has no usable face loop.
/// Ties go to the loop found first from the lowest halfedge id. Vertex and face
/// ids are compacted (survivors in their old order). Meant for pure quad meshes.
/// Cost O(#loops * #faces) at worst for the flood fills (pruned at the best
/// area so far), plus a rebuild.
bool kill_face_loop(Manifold& m);

/// Remove degenerate face loops (pygel3d kill_degenerate_face_loops), GEL's
/// loop: find the loop with the shortest rung; if that rung is shorter than
/// thresh * the average edge length (of the mesh as given) and no rung joins
/// two vertices of valency < 4 or touches a vertex of a loop removed before,
/// remove it (rungs contracted to their midpoints, or the mean where more
/// vertices merge) and repeat; else stop. Vertex and face ids are compacted
/// (GEL calls cleanup() too). Returns the number of loops removed.
/// @throws hmesh::InvalidArgument on a negative or non-finite thresh
/// Cost O(#halfedges) per loop removed.
std::size_t kill_degenerate_face_loops(Manifold& m, double thresh = 0.01);

}  // namespace hmesh
