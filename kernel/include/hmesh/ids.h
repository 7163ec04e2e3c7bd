#pragma once
/// Strong element ids over uint32_t. A VertexID never converts to a FaceID;
/// `index()` gives the plain integer, so an id indexes a std::vector directly.
#include <compare>
#include <cstddef>
#include <cstdint>
#include <functional>

namespace hmesh {

template <class Tag>
class Id {
 public:
  static constexpr std::uint32_t kInvalid = 0xffffffffu;
  constexpr Id() = default;
  constexpr explicit Id(std::uint32_t i) : i_(i) {}
  constexpr std::uint32_t index() const { return i_; }
  constexpr bool valid() const { return i_ != kInvalid; }
  constexpr explicit operator bool() const { return valid(); }
  auto operator<=>(const Id&) const = default;

 private:
  std::uint32_t i_ = kInvalid;
};

using VertexID = Id<struct VertexTag>;
using FaceID = Id<struct FaceTag>;
using HalfEdgeID = Id<struct HalfEdgeTag>;
using EdgeID = Id<struct EdgeTag>;

inline constexpr VertexID InvalidVertexID{};
inline constexpr FaceID InvalidFaceID{};
inline constexpr HalfEdgeID InvalidHalfEdgeID{};
inline constexpr EdgeID InvalidEdgeID{};

/// The edge owning halfedge h (halfedges 2e and 2e+1 form edge e).
constexpr EdgeID edge_of(HalfEdgeID h) { return EdgeID{h.index() >> 1}; }
/// The first halfedge of edge e.
constexpr HalfEdgeID halfedge_of(EdgeID e) { return HalfEdgeID{e.index() << 1}; }

}  // namespace hmesh

template <class Tag>
struct std::hash<hmesh::Id<Tag>> {
  std::size_t operator()(const hmesh::Id<Tag>& id) const noexcept {
    return std::hash<std::uint32_t>{}(id.index());
  }
};
