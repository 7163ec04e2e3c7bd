#pragma once
/// Subdivision (pygel3d loop_split, loop_smooth, loop_subdivide, cc_split,
/// cc_smooth, cc_subdivide, root3_subdivide, rootCC_subdivide,
/// butterfly_subdivide, volume_preserving_cc_smooth), in parallel.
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

/// One step of Kobbelt's root-3 subdivision (pygel3d root3_subdivide): a
/// vertex at the centroid of every face, joined to the face's corners, then
/// every old edge between two different faces flipped, so that it joins their
/// face points. Old interior vertices of valence n move to (1 - n b) p +
/// b * sum(neighbours), b = (4 - 2 cos(2 pi / n)) / (9 n), as in GEL. Any
/// polygon mesh; the result is all triangles: V + F vertices, one triangle per
/// old face corner. Where two faces share several edges only the lowest is
/// flipped (as GEL's in-order flips end up). Boundary edges are not flipped
/// and, unlike GEL, boundary vertices stay put (GEL applies the interior rule
/// to their partial rings, which pulls the boundary inwards); isolated
/// vertices stay put. Built straight into new arrays; deterministic.
void root3_subdivide(Manifold& m);

/// Root-CC subdivision (pygel3d rootCC_subdivide): a vertex at the centroid of
/// every face, joined to its corners, then the two triangles on either side of
/// every old edge between two different faces merged into a quad (face point,
/// end, face point, end). Two steps on a quad mesh resemble one Catmull-Clark
/// step. Old interior vertices move by the root-3 rule above, as in GEL;
/// boundary and isolated vertices stay put (GEL moves boundary vertices).
/// Result: V + F vertices; one quad per interior edge, one triangle per face
/// side of the other edges.
void rootCC_subdivide(Manifold& m);

/// Butterfly subdivision (pygel3d butterfly_subdivide), interpolating: Loop's
/// connectivity (as loop_split), old vertices keep their positions, edge
/// points from the modified butterfly stencils (Zorin et al. 1996, GEL's
/// weights): between two regular (valence 6) vertices the ten-point butterfly
/// (1/2 ends, 1/8 opposite corners, -1/16 wings); at an extraordinary end of
/// valence n: 3/4 of it plus the weights (1/4 + cos(2 pi k / n) + cos(4 pi k /
/// n) / 2) / n of its ring (5/12, -1/12 for n = 3; 3/8, 0, -1/8, 0 for n = 4),
/// averaged when both ends are extraordinary. Boundary edges use the
/// four-point rule (9/16 ends, -1/16 the next boundary vertices); an interior
/// edge with one end on the boundary uses the other end's stencil, and with no
/// usable end the midpoint (GEL reads out of its tables there).
/// @throws hmesh::InvalidArgument if a face is not a triangle
void butterfly_subdivide(Manifold& m);

/// Volume-preserving Catmull-Clark smoothing (pygel3d
/// volume_preserving_cc_smooth): per iteration, q = S(p) and then
/// q - 0.98 (S(q) - q), with S the cc_smooth sweep -- a Taubin-like pair of a
/// positive and a negative step, as GEL. S is normalised on non-quad faces
/// and uses the crease rule on boundaries (see cc_smooth), so that on
/// triangle meshes the mesh does not drift towards the origin as in GEL.
/// @throws hmesh::InvalidArgument on a negative iter
void volume_preserving_cc_smooth(Manifold& m, int iter);

}  // namespace hmesh
