#pragma once
// The one build path every loader and public builder goes through.
#include <cstdint>
#include <vector>

#include "hmesh/build.h"
#include "hmesh/manifold.h"

namespace hmesh::detail {

/// A polygon soup as parsed from a file: positions plus faces in CSR form
/// (face f uses indices[offsets[f] .. offsets[f+1])). offsets has F+1 entries
/// and starts at 0. Indices are 0-based; a loader writes kBadIndex for an
/// index that it could not map (negative, zero in OBJ, beyond range) and the
/// builder drops that face and counts it in dropped_bad_index. Indices >=
/// positions.size() are treated the same way.
struct PolygonSoup {
  static constexpr std::uint32_t kBadIndex = 0xffffffffu;
  std::vector<Vec3> positions;
  std::vector<std::uint32_t> offsets{0};
  std::vector<std::uint32_t> indices;

  std::size_t no_faces() const { return offsets.size() - 1; }
  void add_face(std::initializer_list<std::uint32_t> f) {
    indices.insert(indices.end(), f.begin(), f.end());
    offsets.push_back(static_cast<std::uint32_t>(indices.size()));
  }
};

/// Build a manifold from soup (consumed). Vertices keep their order; repairs
/// are counted in report (which is reset first). Parallel and deterministic.
/// Positions are not checked here: callers reject non-finite ones first.
/// @throws InvalidArgument if the mesh would exceed 2^32 - 2 halfedges.
Manifold build_manifold(PolygonSoup&& soup, BuildReport& report);

}  // namespace hmesh::detail
