#pragma once
// Carry a mesh's attributes over to a mesh rebuilt from new arrays, given for
// each new element the old element it comes from (or kNone for "new": the
// attribute's default). Attributes of the common types are carried; others are
// dropped (the callers document this).
#include <cstdint>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "hmesh/manifold.h"

namespace hmesh::detail {

enum class AttrKind { Vertex, Face, HalfEdge, Edge };

template <class T>
T* add_attribute(Manifold& r, AttrKind k, const std::string& name, const T& init) {
  switch (k) {
    case AttrKind::Vertex: return r.add_vertex_attribute<T>(name, init).data();
    case AttrKind::Face: return r.add_face_attribute<T>(name, init).data();
    case AttrKind::HalfEdge: return r.add_halfedge_attribute<T>(name, init).data();
    case AttrKind::Edge: break;
  }
  return r.add_edge_attribute<T>(name, init).data();
}

/// If attribute `name` of src has type T, add it to r (n_new elements) with
/// value src[from(i)] at i (the default where from(i) is kNone) and return true.
template <class T, class From>
bool carry_typed(const AttributeSet& src, Manifold& r, AttrKind k, const std::string& name,
                 std::size_t n_new, const From& from) {
  AttributeArrayBase* base = src.find(name);
  if (base->type() != typeid(T)) return false;
  const auto& a = static_cast<const AttributeArray<T>&>(*base);
  T* d = add_attribute<T>(r, k, name, a.init());
  const std::vector<T>& s = a.data();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n_new, 8192),
                    [&](const tbb::blocked_range<std::size_t>& rg) {
                      for (std::size_t i = rg.begin(); i != rg.end(); ++i) {
                        const std::uint32_t o = from(static_cast<std::uint32_t>(i));
                        if (o != Manifold::kNone && o < s.size()) d[i] = s[o];
                      }
                    });
  return true;
}

/// Every attribute of src of a common type, carried to r by `from`.
template <class From>
void carry_attributes(const AttributeSet& src, Manifold& r, AttrKind k, std::size_t n_new,
                      const From& from) {
  for (const std::string& name : src.names()) {
    (void)(carry_typed<double>(src, r, k, name, n_new, from) ||
           carry_typed<float>(src, r, k, name, n_new, from) ||
           carry_typed<Vec3>(src, r, k, name, n_new, from) ||
           carry_typed<int>(src, r, k, name, n_new, from) ||
           carry_typed<std::uint32_t>(src, r, k, name, n_new, from) ||
           carry_typed<std::int64_t>(src, r, k, name, n_new, from) ||
           carry_typed<std::uint64_t>(src, r, k, name, n_new, from) ||
           carry_typed<std::uint8_t>(src, r, k, name, n_new, from));
  }
}

}  // namespace hmesh::detail
