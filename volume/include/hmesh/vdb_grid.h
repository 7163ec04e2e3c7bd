#pragma once
/// OpenVDB grids behind an opaque handle (no OpenVDB header is needed to use
/// them): .vdb files, isocontouring of sparse grids, mesh -> level set.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "hmesh/isocontour.h"
#include "hmesh/manifold.h"

namespace hmesh {

/// A float or double OpenVDB grid (openvdb::FloatGrid / DoubleGrid) with its
/// index-to-world transform. Immutable after construction; copies share the
/// grid. Reading a shared grid from several threads at once is safe.
class VdbGrid {
 public:
  enum class ValueType { Float, Double };

  /// An empty float grid (background 0, voxel size 1, no active voxels).
  VdbGrid();

  /// The grid named grid_name in a .vdb file, or with an empty name the first
  /// float or double grid in it.
  /// @throws IoError if the file cannot be opened, is not a valid .vdb file,
  ///         or holds no float/double grid (of that name).
  static VdbGrid read(const std::string& path, const std::string& grid_name = "");
  /// Write this grid as the only grid of a .vdb file (written to a temporary
  /// file beside it and renamed into place).
  /// @throws IoError on a write failure.
  void write(const std::string& path) const;

  /// The values of a dense grid as a sparse grid of the same value type: voxel
  /// (i, j, k) of the view becomes voxel (i, j, k) of the grid, active unless it
  /// equals `background`; world position = (i, j, k) * voxel_size.
  /// @throws InvalidArgument for a non-finite background or voxel_size <= 0.
  /// Cost O(voxels) (OpenVDB's copyFromDense, parallel).
  static VdbGrid from_dense(const DenseGridView& data, double background, double voxel_size = 1.0);

  ValueType value_type() const;
  /// True if OpenVDB's grid class says level set (negative inside).
  bool is_level_set() const;
  /// Length of a voxel's x edge in world units.
  double voxel_size() const;
  double background() const;
  std::size_t active_voxel_count() const;
  std::size_t leaf_count() const;
  std::string name() const;
  /// The value at index-space voxel ijk (background where nothing is stored).
  double value(const std::array<std::int32_t, 3>& ijk) const;

  struct Impl;  ///< OpenVDB side, defined in volume/src/vdb.cpp
  const Impl& impl() const { return *impl_; }
  explicit VdbGrid(std::shared_ptr<const Impl> impl);

 private:
  std::shared_ptr<const Impl> impl_;
};

/// volumetric_isocontour on a sparse grid: the same surface rules as the dense
/// version (marching cubes or dual connectivity, tau, high_is_inside,
/// make_triangles; see isocontour.h), with vertices in the grid's world space.
/// Values are taken as stored everywhere (tiles and background included), and
/// only cells that touch a leaf node are visited, so a narrow-band level set
/// costs in proportion to its surface; a crossing between two tiles is not seen
/// (no well-formed level set has one). A level set (negative inside) wants
/// high_is_inside = false. The same values as a dense grid (inside its border)
/// give the same polygons, up to vertex and face order.
/// @throws InvalidArgument for a non-finite tau or a non-linear transform.
Manifold volumetric_isocontour(const VdbGrid& grid, double tau = 0.0, bool make_triangles = true,
                               bool high_is_inside = true, bool dual_connectivity = false);

/// A narrow-band signed distance level set of a closed mesh (OpenVDB's
/// meshToLevelSet): float grid, voxel size voxel_size, origin at world (0,0,0),
/// half_width voxels of band on each side, negative inside. Polygons with more
/// than four corners are fanned into triangles. The mesh should be closed
/// (OpenVDB's sign is undefined elsewhere).
/// @throws InvalidArgument for voxel_size <= 0 or non-finite, half_width < 1,
///         a mesh without faces, or a grid beyond 2^30 voxels per axis.
/// Cost: O(faces * band voxels per face); OpenVDB's threads.
VdbGrid mesh_to_level_set(const Manifold& m, double voxel_size, double half_width = 3.0);

}  // namespace hmesh
