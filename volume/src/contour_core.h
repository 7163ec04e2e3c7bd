#pragma once
// The isocontouring engine shared by the dense and the OpenVDB front ends.
//
// Space is cut into blocks of 8 x 8 x 8 cells (a cell is the cube between 8
// neighbouring voxels; cell c has its minimum corner at voxel c). A front end
// lists the blocks worth visiting and, per block, hands over the 9 x 9 x 9
// voxel values the block's cells touch. The engine then runs
//   1. per block (parallel): inside/outside states, the crossing edges the
//      block owns (the three edges leaving each cell's minimum corner), the
//      cube case of every cell, and the counts of vertices and faces;
//   2. an exclusive scan of the counts in block order;
//   3. per block (parallel): positions and faces written at those offsets.
// Ids come from block order and rank within a block, so the output does not
// depend on the thread count. No OpenVDB here: vdb.cpp only feeds blocks.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "hmesh/manifold.h"

namespace hmesh::detail {

inline constexpr int kBlock = 8;                 // cells per block edge
inline constexpr int kGather = kBlock + 1;       // voxels per block edge
inline constexpr int kGather3 = kGather * kGather * kGather;
inline constexpr std::size_t kNoBlock = std::numeric_limits<std::size_t>::max();

/// Index space (voxel coordinates) to world: world = linear * idx + offset.
struct IndexToWorld {
  Eigen::Matrix3d linear = Eigen::Matrix3d::Identity();
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

/// What the engine asks of a front end. gather() is called from several
/// threads at once (once or twice per block) and must be thread-safe.
class BlockSource {
 public:
  virtual ~BlockSource() = default;
  virtual std::size_t size() const = 0;
  /// Voxel coordinates of the block's first cell's minimum corner.
  virtual std::array<std::int64_t, 3> origin(std::size_t b) const = 0;
  /// The block whose origin is origin(b) + 8 * (dx, dy, dz) (each in -1..1),
  /// or kNoBlock if that block is not visited.
  virtual std::size_t neighbour(std::size_t b, int dx, int dy, int dz) const = 0;
  /// Values of the voxels origin(b) + (x, y, z), 0 <= x, y, z < 9, at
  /// val[x + 9 * (y + 9 * z)]. outside_domain[i] = 1 marks a voxel beyond the
  /// grid: it counts as outside, and a crossing towards it is placed on its
  /// in-domain neighbour (pygel3d's rule for the grid border).
  virtual void gather(std::size_t b, double* val, std::uint8_t* outside_domain) const = 0;
  /// Optional shortcut: true only if block b certainly has no crossing: none
  /// of its 9^3 voxels NaN, and either all in the domain and all > tau or all
  /// <= tau, or all the ones in the domain outside (<= tau if high_is_inside,
  /// else > tau), like the voxels beyond the grid.
  virtual bool surely_uniform(std::size_t b, double tau, bool high_is_inside) const { return false; }
};

struct ContourOptions {
  double tau = 0.0;
  bool make_triangles = true;
  bool high_is_inside = true;
  bool dual_connectivity = false;
  IndexToWorld xform;
};

/// Contour the blocks of src. Throws InvalidArgument if the output would
/// exceed the builder's index range.
Manifold contour(const BlockSource& src, const ContourOptions& opt);

}  // namespace hmesh::detail
