#include "hmesh/errors.h"

#include <string>

#include "hmesh/build.h"

namespace hmesh {

namespace {
std::string io_message(const std::string& file, const std::string& reason, std::uint64_t line,
                       std::uint64_t offset) {
  std::string s = file;
  if (line > 0) {
    s += ":" + std::to_string(line);
  } else if (offset != IoError::kNoOffset) {
    s += ": byte " + std::to_string(offset);
  }
  s += ": " + reason;
  return s;
}
}  // namespace

IoError::IoError(std::string file, std::string reason, std::uint64_t line,
                 std::uint64_t byte_offset)
    : std::runtime_error(io_message(file, reason, line, byte_offset)),
      file_(std::move(file)),
      reason_(std::move(reason)),
      line_(line),
      offset_(byte_offset) {}

std::string BuildReport::summary() const {
  std::string s;
  auto add = [&](std::size_t n, const char* what) {
    if (!n) return;
    if (!s.empty()) s += "; ";
    s += std::to_string(n) + " " + what;
  };
  add(dropped_bad_index, "faces dropped (index out of range)");
  add(dropped_degenerate, "faces dropped (fewer than 3 distinct vertices)");
  add(dropped_duplicate, "faces dropped (duplicate)");
  add(dropped_nonmanifold, "faces dropped (would double an edge)");
  add(merged_repeated_corners, "repeated corners merged");
  add(flipped_faces, "faces reoriented");
  add(cut_edges, "non-manifold edges cut");
  add(split_vertices, "vertex copies made to split non-manifold vertices");
  add(isolated_vertices, "isolated vertices kept");
  return s.empty() ? "none" : s;
}

}  // namespace hmesh
