#pragma once
// The output hash the measuring probes print (hmesh_simplify_probe,
// hmesh_triangulate_probe), to compare binaries and thread counts: FNV-1a
// over a mesh's raw arrays and its vertices' alive flags.
#include <cstdint>
#include <vector>

#include <hmesh/manifold.h>

namespace hmesh::perf {

inline constexpr std::uint64_t kFnvPrime = 1099511628211ull;

/// h folded with the bytes of v.
template <class T, class A>
std::uint64_t fnv(std::uint64_t h, const std::vector<T, A>& v) {
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t i = 0; i < v.size() * sizeof(T); ++i) h = (h ^ p[i]) * kFnvPrime;
  return h;
}

/// The seven raw arrays, then the vertices' alive flags.
inline std::uint64_t array_hash(const Manifold& m) {
  std::uint64_t h = 1469598103934665603ull;
  h = fnv(h, m.next_array());
  h = fnv(h, m.prev_array());
  h = fnv(h, m.vert_array());
  h = fnv(h, m.face_array());
  h = fnv(h, m.out_array());
  h = fnv(h, m.last_array());
  h = fnv(h, m.position_array());
  for (std::uint32_t v = 0; v < m.no_allocated_vertices(); ++v) h = (h ^ m.vertex_in_use(VertexID{v})) * kFnvPrime;
  return h;
}

}  // namespace hmesh::perf
