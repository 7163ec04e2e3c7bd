#pragma once
/// Loop and Catmull-Clark subdivision (pygel3d loop_split, loop_smooth,
/// loop_subdivide, cc_split, cc_smooth, cc_subdivide), in parallel.
///
/// The split functions build the refined mesh directly into new arrays: old
/// vertices keep their ids, then one vertex per old edge (edge e -> V + e), then
/// (Catmull-Clark) one per old face (face f -> V + E + f). Halfedge and face ids
/// come from index arithmetic and a prefix sum over the old face degrees, so the
/// result does not depend on the thread count. A mesh with dead elements is
/// compacted with cleanup() first. Vertex attributes of type float, double and
/// Vec3 are interpolated (old vertices keep their value, edge points take the
/// mean of the edge's ends, face points the mean of the face's corners);
/// attributes of integer types are copied for old vertices and default for new
/// ones; attributes of other types and face/edge/halfedge attributes are dropped.
///
/// Boundaries (deliberate difference from GEL, which pulls boundary vertices
/// towards the origin or aborts): the standard crease rules, boundary edge point
/// = midpoint, boundary vertex = 1/8, 6/8, 1/8 of its two boundary neighbours
/// and itself. Isolated vertices stay put.
#include "hmesh/manifold.h"

namespace hmesh {

/// Split every triangle into four by inserting the edge midpoints (pygel3d
/// loop_split). Result: V + E vertices, 4F faces.
/// @throws hmesh::InvalidArgument if a face is not a triangle (GEL instead cuts
///         n-gons into n corner triangles and a central n-gon)
/// Cost O(#halfedges); the old arrays are replaced.
void loop_split(Manifold& m);

/// The smoothing half of a Loop step (pygel3d loop_smooth): an interior vertex
/// of valence n moves to (1 - 2 n b) p + 2 b * sum(neighbours), with Loop's
/// original b(n) = (5/8 - (3/8 + cos(2 pi / n) / 4)^2) / n (GEL's choice); a
/// boundary vertex to 1/4, 1/2, 1/4 of its boundary neighbours and itself.
/// After loop_split this completes loop_subdivide. Works on any mesh; Jacobi,
/// deterministic.
void loop_smooth(Manifold& m);

/// One step of Loop subdivision (pygel3d loop_subdivide = loop_split +
/// loop_smooth): new positions straight from the old mesh with Loop's rules
/// (edge point 3/8, 3/8, 1/8, 1/8; vertex (1 - n b) p + b * sum(neighbours),
/// Loop's original b as GEL) and the crease rules on boundaries.
/// @throws hmesh::InvalidArgument if a face is not a triangle
void loop_subdivide(Manifold& m);

/// Split every face of degree d into d quads around a new face point at its
/// centroid, with the edge midpoints as edge points (pygel3d cc_split). Result:
/// V + E + F vertices, one quad per old face corner. Any polygon mesh.
void cc_split(Manifold& m);

/// The smoothing half of a Catmull-Clark step (pygel3d cc_smooth), iter times,
/// with GEL's mask: an interior vertex of valence n takes, per incident face,
/// A p + B * (the face's other corners) with A = (1 - 3/n) / n, B = 1/n^2 --
/// on the quads cc_split makes, the Catmull-Clark vertex rule
/// (Q + 2R + (n - 3) P) / n -- normalised on non-quads (GEL is not, which pulls
/// such vertices towards the origin). A boundary vertex moves to 1/4, 1/2, 1/4
/// of its boundary neighbours and itself, so that after cc_split the boundary
/// follows the cubic B-spline crease rule. Jacobi, deterministic.
/// @throws hmesh::InvalidArgument on a negative iter
void cc_smooth(Manifold& m, int iter = 1);

/// One step of Catmull-Clark subdivision (pygel3d cc_subdivide): the result of
/// cc_split + cc_smooth, as in GEL (whose areas it reproduces on closed
/// meshes), computed in one pass from the old mesh. On regular quad regions
/// this is exactly Catmull-Clark (bicubic B-splines) and old vertices always
/// follow (Q + 2R + (n - 3) P) / n; face points stay at the centroids and edge
/// points take GEL's mask (1/4 itself, 1/8 ends and face points, 1/16 the four
/// neighbouring edge midpoints) rather than the textbook (a + b + f1 + f2) / 4,
/// which differs next to non-quads, so the limit on triangle meshes is GEL's.
void cc_subdivide(Manifold& m);

}  // namespace hmesh
