#pragma once
// Moving a mesh's raw arrays out, for algorithms that grow them in place.
//
// Manifold declares `friend struct detail_access;` for this kind of internal
// use. Only this header defines it; keep every use inside the parallel
// component's sources.
#include <utility>

#include "hmesh/manifold.h"

namespace hmesh {

struct detail_access {
  /// Move out the connectivity and positions of m (every element must be
  /// alive) and free its alive flags. m is left with no elements but keeps its
  /// attributes; the caller must assign a whole mesh to it afterwards.
  static MeshArrays take_arrays(Manifold& m) {
    MeshArrays a;
    a.he_next = std::move(m.he_next_);
    a.he_prev = std::move(m.he_prev_);
    a.he_vert = std::move(m.he_vert_);
    a.he_face = std::move(m.he_face_);
    a.v_out = std::move(m.v_out_);
    a.pos = std::move(m.pos_);
    a.f_last = std::move(m.f_last_);
    m.he_next_ = {};
    m.he_prev_ = {};
    m.he_vert_ = {};
    m.he_face_ = {};
    m.v_out_ = {};
    m.pos_ = {};
    m.f_last_ = {};
    std::vector<std::uint8_t>().swap(m.e_alive_);
    std::vector<std::uint8_t>().swap(m.v_alive_);
    std::vector<std::uint8_t>().swap(m.f_alive_);
    m.n_vertices_ = m.n_faces_ = m.n_edges_ = 0;
    return a;
  }
};

}  // namespace hmesh
