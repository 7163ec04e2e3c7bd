#pragma once
// Moving a mesh's raw arrays out, for algorithms that grow them in place.
//
// Manifold declares `friend struct detail_access;` for this kind of internal
// use. Only this header defines it; keep every use inside the parallel
// component's sources.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {

struct detail_access {
  /// Move out the connectivity and positions of m (every element must be
  /// alive). m keeps its alive flags, counts and attributes but no arrays
  /// until restore_arrays() or a whole mesh is assigned to it.
  static MeshArrays take_arrays(Manifold& m) {
    MeshArrays a;
    a.he_next = std::exchange(m.he_next_, {});
    a.he_prev = std::exchange(m.he_prev_, {});
    a.he_vert = std::exchange(m.he_vert_, {});
    a.he_face = std::exchange(m.he_face_, {});
    a.v_out = std::exchange(m.v_out_, {});
    a.pos = std::exchange(m.pos_, {});
    a.f_last = std::exchange(m.f_last_, {});
    return a;
  }
  /// Give back arrays taken by take_arrays() and grown by new elements, all
  /// alive, with the grown alive flags (edge_alive.size() edges, face_alive.size()
  /// faces; vertices unchanged). For a mesh without attributes: those would
  /// not grow with it.
  static void restore_grown_arrays(Manifold& m, MeshArrays&& a, std::vector<std::uint8_t>&& edge_alive,
                                   std::vector<std::uint8_t>&& face_alive) noexcept {
    restore_arrays(m, std::move(a));
    m.e_alive_ = std::move(edge_alive);
    m.f_alive_ = std::move(face_alive);
    m.n_edges_ = m.e_alive_.size();
    m.n_faces_ = m.f_alive_.size();
  }
  /// Move out m's edge and face alive flags (to grow them; see
  /// restore_grown_arrays()).
  static std::vector<std::uint8_t> take_edge_alive(Manifold& m) { return std::exchange(m.e_alive_, {}); }
  static std::vector<std::uint8_t> take_face_alive(Manifold& m) { return std::exchange(m.f_alive_, {}); }
  /// m's alive flags, one byte per allocated vertex, edge and face, for
  /// writing many of them in parallel; set_live_counts() must follow with
  /// the counts of live elements the flags then hold.
  struct AliveFlags {
    std::uint8_t* vertex;
    std::uint8_t* edge;
    std::uint8_t* face;
  };
  static AliveFlags alive_flags(Manifold& m) { return {m.v_alive_.data(), m.e_alive_.data(), m.f_alive_.data()}; }
  static void set_live_counts(Manifold& m, std::size_t vertices, std::size_t edges, std::size_t faces) noexcept {
    m.n_vertices_ = vertices;
    m.n_edges_ = edges;
    m.n_faces_ = faces;
  }
  /// Move out m's vertex alive flags (to grow them; see restore_added()).
  static std::vector<std::uint8_t> take_vertex_alive(Manifold& m) { return std::exchange(m.v_alive_, {}); }
  /// Give back arrays taken by take_arrays() (m may hold dead elements) and
  /// the vertex and edge alive flags taken with them, all grown by
  /// `added_vertices` vertices and `added_edges` edges that are alive; the
  /// faces are unchanged.
  static void restore_added(Manifold& m, MeshArrays&& a, std::vector<std::uint8_t>&& vertex_alive,
                            std::vector<std::uint8_t>&& edge_alive, std::size_t added_vertices,
                            std::size_t added_edges) noexcept {
    restore_arrays(m, std::move(a));
    m.v_alive_ = std::move(vertex_alive);
    m.e_alive_ = std::move(edge_alive);
    m.n_vertices_ += added_vertices;
    m.n_edges_ += added_edges;
  }
  /// m's attribute sets, to grow them beside arrays grown here (each must
  /// end with one element per allocated element of its kind).
  static detail::AttributeSet& vertex_attributes(Manifold& m) { return m.vattr_; }
  static detail::AttributeSet& halfedge_attributes(Manifold& m) { return m.hattr_; }
  static detail::AttributeSet& edge_attributes(Manifold& m) { return m.eattr_; }
  /// Give back arrays taken by take_arrays(), with their original sizes.
  static void restore_arrays(Manifold& m, MeshArrays&& a) noexcept {
    m.he_next_ = std::move(a.he_next);
    m.he_prev_ = std::move(a.he_prev);
    m.he_vert_ = std::move(a.he_vert);
    m.he_face_ = std::move(a.he_face);
    m.v_out_ = std::move(a.v_out);
    m.pos_ = std::move(a.pos);
    m.f_last_ = std::move(a.f_last);
  }
};

}  // namespace hmesh
