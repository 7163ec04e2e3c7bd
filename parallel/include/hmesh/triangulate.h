#pragma once
/// Polygon triangulation (pygel3d triangulate), built in parallel.
#include "hmesh/manifold.h"

namespace hmesh {

/// Turn every face of m into triangles by inserting diagonals between its
/// corners (pygel3d triangulate). No vertex is added or moved.
///
/// clip_ear = true: ear clipping in the plane of the face's Newell normal. Each
/// step cuts off the ear (a convex corner whose triangle holds no other corner)
/// with the best shape (largest 4 sqrt(3) area / sum of squared sides; ties by
/// corner order), so a planar simple polygon is split into triangles that cover
/// it exactly: its area is kept. A degenerate polygon (collinear or repeated
/// corners, no strict ear left) continues with the best-shaped corner anyway.
/// clip_ear = false: GEL's shortest_edge_triangulate: split by the shortest
/// diagonal, recursively, with no geometric test.
///
/// A diagonal is never inserted between two vertices that are already
/// connected, nor between two corners that are the same vertex (either would
/// break the mesh); where two faces could both insert the same diagonal, only
/// the one with the lower face id may. A face that cannot be finished under
/// these rules keeps its remaining polygon (as GEL, whose split_face_by_edge
/// refuses there); on ordinary meshes every face becomes d - 2 triangles.
///
/// The mesh's arrays grow in place: the faces' cuts are decided in parallel,
/// a prefix sum over the diagonal counts of fixed blocks of faces gives the
/// new ids, and only the cut faces are relinked, so the result is
/// bit-identical for any thread count. A mesh with dead elements is compacted
/// with cleanup() first. Ids: vertices, old halfedges and edges keep theirs;
/// each face keeps its id for its first triangle, the others follow all old
/// faces, in face order. Attributes of the common types (float, double, Vec3,
/// int, uint8/32/64, int64) are kept: vertex, old halfedge and old edge values
/// as they were, each triangle takes its face's value, new halfedges and edges
/// the attribute's default; attributes of other types are dropped.
/// Difference from GEL: GEL's ear clipping splits faces one at a time in place;
/// the triangles chosen may differ, the counts and (for planar faces) areas
/// agree.
/// @throws hmesh::InvalidArgument if the result would exceed 32-bit ids; on
///         this or std::bad_alloc m is unchanged
/// Cost O(#halfedges) for meshes of small faces; a d-gon costs O(d^2) (ear
/// clipping) or O(d^3) (shortest diagonal). Extra memory: each connectivity
/// array is copied into grown storage, its old pages given back as the copy
/// proceeds; 1 byte per face of scratch (5 with face attributes); the cuts
/// of faces with more than four corners are kept until they are applied.
void triangulate(Manifold& m, bool clip_ear = true);

}  // namespace hmesh
