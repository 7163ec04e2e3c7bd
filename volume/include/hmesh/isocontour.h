#pragma once
/// Isocontouring of dense scalar grids (pygel3d volumetric_isocontour).
#include <array>
#include <cstddef>
#include <optional>
#include <span>

#include "hmesh/manifold.h"

namespace hmesh {

/// A read-only view of a dense 3D grid of float or double values, which the
/// caller keeps alive while the view is used. Voxel (x, y, z) is
/// values[x + dims[0] * (y + dims[1] * z)]: x varies fastest (NumPy's
/// order='F' for an array of shape dims, which is what pygel3d passes on).
class DenseGridView {
 public:
  /// @throws InvalidArgument unless values.size() == dims[0] * dims[1] * dims[2]
  ///         (computed without overflow) and every dimension is at least 2.
  DenseGridView(std::span<const float> values, std::array<std::size_t, 3> dims);
  DenseGridView(std::span<const double> values, std::array<std::size_t, 3> dims);

  const std::array<std::size_t, 3>& dims() const { return dims_; }
  std::size_t size() const { return dims_[0] * dims_[1] * dims_[2]; }
  /// Exactly one of these is non-null.
  const float* floats() const { return f_; }
  const double* doubles() const { return d_; }
  /// Value of voxel (x, y, z) as double. Precondition: inside dims().
  double at(std::size_t x, std::size_t y, std::size_t z) const {
    const std::size_t i = x + dims_[0] * (y + dims_[1] * z);
    return f_ ? static_cast<double>(f_[i]) : d_[i];
  }

 private:
  const float* f_ = nullptr;
  const double* d_ = nullptr;
  std::array<std::size_t, 3> dims_{};
};

/// A polygonal mesh of the isosurface {value = tau} of `data` (pygel3d
/// volumetric_isocontour, same arguments, defaults and meaning).
///
/// Voxel (i, j, k) sits at bbox_min + (i, j, k) * (bbox_max - bbox_min) / (dims - 1),
/// per axis (GEL's XForm; bbox_min defaults to (0,0,0), bbox_max to dims; if
/// bbox_max.x < bbox_min.x, voxel (i, j, k) sits at (i, j, k), as in GEL). A
/// voxel is inside when value > tau (high_is_inside) or value <= tau
/// (otherwise); NaN voxels are neither, and the surface has holes around them.
/// Beyond the grid everything is outside, so a region that touches the border
/// is closed off there, with its border vertices on the border voxels (as in GEL).
///
/// - dual_connectivity = false: marching cubes. Vertices lie on the grid edges
///   that cross the isovalue (linear interpolation) and are shared by the four
///   cells around their edge. The case table separates inside voxels that touch
///   only along a cube edge or corner (6-connected inside), the same rule on
///   every face, so there are no cracks: a surface that closes inside the grid
///   gives a closed manifold. make_triangles = false keeps each cell's polygon
///   (3 to 12 corners, usually 3 to 6); true fans it into triangles whose
///   diagonals never lie in a cube face, adding a centre vertex in the rare loop
///   where no such fan exists.
/// - dual_connectivity = true: one vertex per surface sheet in each cell (the
///   average of the sheet's edge crossings; a cell crossed by two sheets gets two
///   vertices, where GEL merges them into one non-manifold vertex), and a quad
///   across every crossing edge; make_triangles splits each quad along its
///   shorter diagonal. Where one sheet of each of two neighbouring cells runs
///   through their common face twice (a thin tube or handle through the face),
///   each of the face's two segments also gets a vertex (the midpoint of its two
///   crossings), taken as a fifth corner by the two polygons across it (fanned
///   from that vertex with make_triangles); otherwise the two cell vertices
///   would need two edges between them. So a closed isosurface gives a closed
///   manifold here too, where GEL's mesh is not manifold there.
/// Faces are oriented with normals pointing from inside to outside.
///
/// Differences from GEL: GEL converts the values to float, always contours
/// through its cuberille mesh and then runs remove_needles after triangulation;
/// here double values stay double and no needle removal is done (vertices stay
/// exactly on the interpolated crossings).
///
/// @throws InvalidArgument if tau, bbox_min or bbox_max is not finite, or the
///         output would exceed 2^31 - 1 vertices or corners.
/// Cost: O(voxels) for the sign pass (8^3 blocks with no crossing are skipped
/// after one read), O(surface cells) for the rest; parallel over blocks, and the
/// result is the same for any thread count.
Manifold volumetric_isocontour(const DenseGridView& data, std::optional<Vec3> bbox_min = std::nullopt,
                               std::optional<Vec3> bbox_max = std::nullopt, double tau = 0.0,
                               bool make_triangles = true, bool high_is_inside = true,
                               bool dual_connectivity = false);

}  // namespace hmesh
