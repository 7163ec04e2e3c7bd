#pragma once
/// Whole-mesh checks and measures (pygel3d valid, closed, area, volume, bbox,
/// bsphere, average/median edge length) and component counts.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {

// Preconditions. valid() and summarize() accept any mesh, however its links
// were set. The other measures here walk face loops, vertex fans or edges
// and assume a consistent mesh: every mesh the loaders and the operations
// return is one, but a mesh edited through Manifold's low-level construction
// calls (link, set_vert, kill_face, ...) may not be. On a mesh that is not
// valid() their result is unspecified: a walk may not end, or may follow an
// id out of range. Check valid(m) (or summarize(m).valid) first after
// low-level edits.

/// Check every invariant of the halfedge structure: pairing, next/prev
/// inverse, face loops, vertex fans, out() pointing at a boundary halfedge
/// where there is one, no two edges between the same vertices. A vertex may
/// touch several holes (GEL allows it; remove_face can leave one so). Parallel
/// (serial for small meshes or one thread, where tasks would cost more than the
/// work; every measure's result is the same either way).
bool valid(const Manifold& m);
/// True if no live halfedge lacks a face.
bool closed(const Manifold& m);
/// Sum of the face areas (vector areas: a triangle's by edge vectors, else Newell's).
double area(const Manifold& m);
/// Enclosed volume by the divergence theorem over a fan triangulation of each
/// face; meaningful for closed meshes only (for open meshes the value depends
/// on the reference point, the bounding-box centre here).
double volume(const Manifold& m);
/// area(m) and volume(m) together, from one pass over the faces (each face's
/// vector area is computed once). Bit-identical to calling the two (same terms,
/// same summation order), for any thread count. O(faces).
std::pair<double, double> area_and_volume(const Manifold& m);
/// Min and max corners of the live vertices (both zero for an empty mesh).
/// Built in a fixed tree over the vertex ids, so even with NaN coordinates the
/// result is the same bits for any thread count. O(vertices).
std::pair<Vec3, Vec3> bbox(const Manifold& m);
/// The minimal bounding sphere (centre, radius) of the live vertices (Welzl's
/// algorithm; every vertex is inside). GEL's bsphere is looser.
std::pair<Vec3, double> bsphere(const Manifold& m);
double average_edge_length(const Manifold& m);
double median_edge_length(const Manifold& m);

/// Label faces by connected component (through shared edges); returns the
/// number of components, and writes a label per allocated face (dead faces
/// get 0xffffffff) into labels when given. Isolated vertices do not count.
std::size_t connected_components(const Manifold& m,
                                 std::vector<std::uint32_t>* labels = nullptr);
/// Number of boundary loops (cycles of boundary halfedges).
std::size_t count_boundary_curves(const Manifold& m);

/// Everything `hmesh info` reports about a mesh's topology and geometry (see
/// summarize()). On a valid mesh each field is what its own function gives.
struct MeshSummary {
  std::size_t vertices = 0, faces = 0, edges = 0, halfedges = 0;  // no_vertices() ...
  std::size_t used_vertices = 0;   ///< live vertices with an outgoing halfedge (not isolated)
  std::size_t components = 0;      ///< connected_components(m)
  std::size_t boundary_loops = 0;  ///< count_boundary_curves(m)
  bool valid = false;              ///< valid(m)
  bool closed = false;             ///< closed(m), i.e. boundary_loops == 0
  double area = 0;                 ///< area(m)
  std::optional<double> volume;    ///< volume(m), only for a closed mesh with faces
  Vec3 bbox_min = Vec3::Zero(), bbox_max = Vec3::Zero();  ///< bbox(m)
  std::vector<std::size_t> face_degrees;  ///< [k]: how many faces have k edges
};

/// All the measures above in one go, bit for bit what valid(), connected_components(),
/// count_boundary_curves(), closed(), area(), volume() / area_and_volume() and
/// bbox() return, for any thread count, instead of the dozen separate walks.
/// Serially on a small mesh (fewer than 32768 allocated halfedges, or one
/// thread): a walk of the vertex fans checking every halfedge's links, a pass
/// over the edges (union-find of the faces), a walk of the face loops; else three
/// parallel reductions. A mesh that is not valid() gets only the counts,
/// used_vertices, valid (false) and the box; the walked fields stay 0 / false /
/// empty, since a broken loop could make a walk endless. Never throws except
/// std::bad_alloc. O(halfedges); extra memory an index per face and per vertex,
/// a byte per edge (small meshes: kept per calling thread between calls).
MeshSummary summarize(const Manifold& m);

}  // namespace hmesh
