#pragma once
/// What a bulk build (from_triangles, from_polygons, every loader) changed to
/// make its input a valid halfedge manifold.
#include <cstddef>
#include <string>
#include <vector>

namespace hmesh {

struct BuildReport {
  std::size_t input_vertices = 0;
  std::size_t input_faces = 0;
  /// Faces dropped because an index was outside [0, vertices).
  std::size_t dropped_bad_index = 0;
  /// Faces dropped because they had fewer than 3 distinct vertices (after
  /// merging consecutive repeats) or repeated a vertex non-consecutively.
  std::size_t dropped_degenerate = 0;
  /// Faces dropped because an earlier face has the same vertex set.
  std::size_t dropped_duplicate = 0;
  /// Faces dropped because, after cutting non-manifold edges, they would have
  /// doubled an edge (two edges between the same two vertices).
  std::size_t dropped_nonmanifold = 0;
  /// Faces whose vertex order was reversed to agree with their neighbours.
  std::size_t flipped_faces = 0;
  /// Consecutive repeated vertices removed from faces that were kept.
  std::size_t merged_repeated_corners = 0;
  /// Edges shared by 3+ faces, or whose faces could not be oriented
  /// consistently (Moebius), that were cut into separate boundary edges.
  std::size_t cut_edges = 0;
  /// Vertex copies added to split non-manifold (bow-tie) vertices.
  std::size_t split_vertices = 0;
  /// Vertices referenced by no face (kept as isolated vertices).
  std::size_t isolated_vertices = 0;
  /// The first few repairs in words, with the face index where it helps.
  std::vector<std::string> messages;

  /// True when the built mesh differs from the input in any way above
  /// (isolated vertices alone do not count: they are kept as they were).
  bool changed() const {
    return dropped_bad_index || dropped_degenerate || dropped_duplicate || dropped_nonmanifold || flipped_faces ||
           merged_repeated_corners || cut_edges || split_vertices;
  }
  /// One line, e.g. "dropped 1 duplicate face; split 2 vertices", or "none".
  std::string summary() const;
};

}  // namespace hmesh
