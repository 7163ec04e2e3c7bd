#pragma once
// The file parsers behind hmesh/io.h, at the polygon-soup level (before the
// manifold builder runs), so tests can check exactly what a file holds.
// parse_* read an in-memory buffer (`name` is only used in error messages);
// read_* read a file. All throw hmesh::IoError naming the file, the 1-based
// line (text) or byte offset (binary) and the reason.
#include <string>
#include <string_view>

#include "../build_internal.h"

namespace hmesh::detail {

PolygonSoup parse_obj(std::string_view data, const std::string& name);
PolygonSoup parse_off(std::string_view data, const std::string& name);
PolygonSoup parse_ply(std::string_view data, const std::string& name);
PolygonSoup parse_x3d(std::string_view data, const std::string& name);
PolygonSoup parse_stl(std::string_view data, const std::string& name);

PolygonSoup read_obj(const std::string& path);
PolygonSoup read_off(const std::string& path);
PolygonSoup read_ply(const std::string& path);
PolygonSoup read_x3d(const std::string& path);
PolygonSoup read_stl(const std::string& path);
/// By extension (case-insensitive). @throws IoError for an unknown one.
PolygonSoup read_soup(const std::string& path);

/// Weld corners with identical positions (exact; -0 equals +0), numbering the
/// new vertices in order of first occurrence. Used by the STL reader; the
/// result does not depend on the thread count.
void weld_exact(PolygonSoup& soup);

/// The live part of m with compacted numbering (live vertex i -> its rank
/// among live vertices), faces in id order, each starting at its last(f)
/// halfedge's vertex. What every saver writes.
PolygonSoup compact_soup(const Manifold& m);

}  // namespace hmesh::detail
