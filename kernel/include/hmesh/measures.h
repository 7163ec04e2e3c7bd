#pragma once
/// Whole-mesh checks and measures (pygel3d valid, closed, area, volume, bbox,
/// bsphere, average/median edge length) and component counts.
#include <utility>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {

/// Check every invariant of the halfedge structure: pairing, next/prev
/// inverse, face loops, vertex fans, out() pointing at a boundary halfedge
/// where there is one, no two edges between the same vertices. A vertex may
/// touch several holes (GEL allows it; remove_face can leave one so). Parallel
/// (serial for small meshes or one thread, where tasks would cost more than the
/// work; every measure's result is the same either way).
bool valid(const Manifold& m);
/// True if no live halfedge lacks a face.
bool closed(const Manifold& m);
/// Sum of the face areas (Newell's vector area per face, as GEL).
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

}  // namespace hmesh
