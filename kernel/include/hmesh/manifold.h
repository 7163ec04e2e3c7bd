#pragma once
/// class Manifold: the halfedge mesh, stored as structure of arrays.
///
/// Halfedges come in pairs: the opposite of h is h ^ 1 and edge e owns the
/// halfedges 2e and 2e+1. Per halfedge: next, prev, vert (the vertex it points
/// to) and face (invalid on a boundary). Per vertex: out (an outgoing halfedge,
/// a boundary one where the vertex is on a boundary; invalid for an isolated
/// vertex) and its position. Per face: one of its halfedges (`last`).
/// Removal marks elements dead; cleanup() compacts every array, keeping the
/// survivors in their old order, and returns the old-to-new maps.
///
/// Thread safety: const methods may run concurrently; any edit needs exclusive
/// access. Distinct meshes are independent.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hmesh/attributes.h"
#include "hmesh/build.h"
#include "hmesh/errors.h"
#include "hmesh/ids.h"
#include "hmesh/pod_vector.h"

namespace hmesh {

using Vec3 = Eigen::Vector3d;
/// Zero-copy N x 3 view of the vertex positions (rows of dead vertices included).
using PositionsView = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;
using ConstPositionsView =
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;

/// Old-to-new index maps returned by Manifold::cleanup(); removed elements map
/// to 0xffffffff.
struct CleanupMaps {
  std::vector<std::uint32_t> vertex, face, halfedge;
};

/// The raw arrays of a mesh with every element alive, for algorithms that build
/// a whole new mesh at once (subdivision, isocontouring). Halfedge arrays have
/// even length; he_face / v_out / f_last use 0xffffffff for "none". The
/// connectivity arrays are PodVectors: resize(n) leaves new elements unset.
struct MeshArrays {
  PodVector<std::uint32_t> he_next, he_prev, he_vert, he_face;
  PodVector<std::uint32_t> v_out;
  PodVector<std::uint32_t> f_last;
  std::vector<Vec3> pos;
};

/// Iterable over the live ids of one kind, in increasing order.
template <class IdT>
class IdRange {
 public:
  class iterator {
   public:
    using value_type = IdT;
    using difference_type = std::ptrdiff_t;
    iterator() = default;
    iterator(const std::uint8_t* alive, std::uint32_t i, std::uint32_t n, std::uint32_t shift)
        : alive_(alive), i_(i), n_(n), shift_(shift) { skip(); }
    IdT operator*() const { return IdT{i_}; }
    iterator& operator++() { ++i_; skip(); return *this; }
    iterator operator++(int) { iterator t = *this; ++*this; return t; }
    bool operator==(const iterator& o) const { return i_ == o.i_; }
   private:
    void skip() { while (i_ < n_ && !alive_[i_ >> shift_]) ++i_; }
    const std::uint8_t* alive_ = nullptr;
    std::uint32_t i_ = 0, n_ = 0, shift_ = 0;
  };
  IdRange(const std::uint8_t* alive, std::uint32_t n, std::uint32_t shift = 0)
      : alive_(alive), n_(n), shift_(shift) {}
  iterator begin() const { return iterator(alive_, 0, n_, shift_); }
  iterator end() const { return iterator(alive_, n_, n_, shift_); }
  /// The ids as a vector (what pygel3d's vertices()/faces()/halfedges() return).
  std::vector<IdT> to_vector() const {
    std::vector<IdT> r;
    for (IdT i : *this) r.push_back(i);
    return r;
  }
 private:
  const std::uint8_t* alive_;
  std::uint32_t n_, shift_;
};

class Manifold {
 public:
  static constexpr std::uint32_t kNone = 0xffffffffu;

  Manifold() = default;
  Manifold(const Manifold&) = default;
  Manifold(Manifold&&) noexcept = default;
  Manifold& operator=(const Manifold&) = default;
  Manifold& operator=(Manifold&&) noexcept = default;
  ~Manifold() = default;

  // ---------------------------------------------------------------- builders
  /// Build from a flat array of 3*N coordinates and 3*F vertex indices
  /// (pygel3d from_triangles). Vertices keep the caller's order; vertices used by
  /// no face stay as isolated vertices. Non-manifold input is made manifold
  /// (see BuildReport). Runs in parallel; the result does not depend on the
  /// thread count.
  /// @throws InvalidArgument if a size is not a multiple of 3, an index is out
  ///         of range, or a coordinate is not finite.
  static Manifold from_triangles(std::span<const double> vertices, std::span<const int> faces,
                                 BuildReport* report = nullptr);
  static Manifold from_triangles(std::span<const Vec3> vertices,
                                 std::span<const std::array<int, 3>> faces,
                                 BuildReport* report = nullptr);
  /// Build from polygons: face f has face_sizes[f] corners, taken in order from
  /// `indices`. Same guarantees and errors as from_triangles.
  static Manifold from_polygons(std::span<const double> vertices,
                                std::span<const int> face_sizes, std::span<const int> indices,
                                BuildReport* report = nullptr);
  /// Adopt whole arrays (every element alive). No checks beyond sizes in
  /// release builds; call valid() when unsure.
  static Manifold from_arrays(MeshArrays&& arrays);

  /// Append a copy of other (pygel3d merge_with). Ids of other are shifted by
  /// this mesh's allocated counts. Attributes present in both (same name and
  /// type) are appended; others get default values.
  void merge_with(const Manifold& other);
  /// Add one isolated polygon with fresh vertices at pts (pygel3d add_face).
  /// @throws InvalidArgument with fewer than 3 points or non-finite ones.
  FaceID add_face(std::span<const Vec3> pts);

  // ---------------------------------------------------------------- storage
  PositionsView positions() {
    return PositionsView(pos_.empty() ? nullptr : pos_.data()->data(),
                         static_cast<Eigen::Index>(pos_.size()), 3);
  }
  ConstPositionsView positions() const {
    return ConstPositionsView(pos_.empty() ? nullptr : pos_.data()->data(),
                              static_cast<Eigen::Index>(pos_.size()), 3);
  }
  std::size_t no_allocated_vertices() const { return pos_.size(); }
  std::size_t no_allocated_faces() const { return f_last_.size(); }
  std::size_t no_allocated_halfedges() const { return he_next_.size(); }
  std::size_t no_allocated_edges() const { return he_next_.size() / 2; }
  /// Live counts.
  std::size_t no_vertices() const { return n_vertices_; }
  std::size_t no_faces() const { return n_faces_; }
  std::size_t no_halfedges() const { return 2 * n_edges_; }
  std::size_t no_edges() const { return n_edges_; }

  IdRange<VertexID> vertices() const { return {v_alive_.data(), u32(pos_.size()), 0}; }
  IdRange<FaceID> faces() const { return {f_alive_.data(), u32(f_last_.size()), 0}; }
  IdRange<HalfEdgeID> halfedges() const { return {e_alive_.data(), u32(he_next_.size()), 1}; }
  IdRange<EdgeID> edges() const { return {e_alive_.data(), u32(e_alive_.size()), 0}; }

  /// False for ids out of range or of removed elements (never throws).
  bool vertex_in_use(VertexID v) const { return v.index() < v_alive_.size() && v_alive_[v.index()]; }
  bool face_in_use(FaceID f) const { return f.index() < f_alive_.size() && f_alive_[f.index()]; }
  bool halfedge_in_use(HalfEdgeID h) const {
    return h.index() < he_next_.size() && e_alive_[h.index() >> 1];
  }
  bool edge_in_use(EdgeID e) const { return e.index() < e_alive_.size() && e_alive_[e.index()]; }

  /// Remove dead elements, keep survivors in their old order, remap every
  /// array and attribute (in parallel) and return the old-to-new maps.
  CleanupMaps cleanup();

  // ------------------------------------------------- fast, unchecked access
  HalfEdgeID next(HalfEdgeID h) const { return HalfEdgeID{he_next_[h.index()]}; }
  HalfEdgeID prev(HalfEdgeID h) const { return HalfEdgeID{he_prev_[h.index()]}; }
  static HalfEdgeID opp(HalfEdgeID h) { return HalfEdgeID{h.index() ^ 1u}; }
  VertexID vert(HalfEdgeID h) const { return VertexID{he_vert_[h.index()]}; }
  FaceID face(HalfEdgeID h) const { return FaceID{he_face_[h.index()]}; }
  HalfEdgeID out(VertexID v) const { return HalfEdgeID{v_out_[v.index()]}; }
  HalfEdgeID last(FaceID f) const { return HalfEdgeID{f_last_[f.index()]}; }
  Vec3& pos(VertexID v) { return pos_[v.index()]; }
  const Vec3& pos(VertexID v) const { return pos_[v.index()]; }
  /// The vertex h starts from.
  VertexID source(HalfEdgeID h) const { return vert(opp(h)); }

  /// Visit the outgoing halfedges of v counter-clockwise, starting at out(v).
  template <class F>
  void for_each_outgoing(VertexID v, F&& f) const {
    const HalfEdgeID h0 = out(v);
    if (!h0.valid()) return;
    HalfEdgeID h = h0;
    do {
      f(h);
      h = opp(prev(h));
    } while (h != h0);
  }
  /// Visit the halfedges of face f in order, starting at last(f).
  template <class F>
  void for_each_face_halfedge(FaceID fid, F&& f) const {
    const HalfEdgeID h0 = last(fid);
    HalfEdgeID h = h0;
    do {
      f(h);
      h = next(h);
    } while (h != h0);
  }

  // ----------------------------------------- navigation (pygel3d names)
  /// These check their argument and throw InvalidArgument for ids not in use.
  HalfEdgeID next_halfedge(HalfEdgeID h) const;
  HalfEdgeID prev_halfedge(HalfEdgeID h) const;
  HalfEdgeID opposite_halfedge(HalfEdgeID h) const;
  FaceID incident_face(HalfEdgeID h) const;
  VertexID incident_vertex(HalfEdgeID h) const;
  /// Neighbours of vid counter-clockwise: mode 'v' vertices, 'f' faces (the
  /// invalid face where the fan crosses a boundary is skipped), 'h' outgoing
  /// halfedges. Indices as plain integers, as pygel3d returns them.
  std::vector<std::uint32_t> circulate_vertex(VertexID vid, char mode = 'v') const;
  /// Around face fid: 'v' its vertices, 'f' the faces across its edges
  /// (boundary edges skipped), 'h' its halfedges.
  std::vector<std::uint32_t> circulate_face(FaceID fid, char mode = 'v') const;

  // ------------------------------------------------------------------ edits
  /// Merge the faces around vid into one and remove it (pygel3d remove_vertex).
  bool remove_vertex(VertexID vid);
  /// Remove a face; boundary edges of it disappear with it (pygel3d remove_face).
  bool remove_face(FaceID fid);
  /// Remove the faces on both sides of the edge and the edge itself.
  bool remove_edge(HalfEdgeID hid);
  /// GEL's three tests: both faces triangles, end points of valency > 3 (GEL lets
  /// a boundary end point have valency 3),
  /// the new diagonal's end points not connected yet.
  bool precond_flip_edge(HalfEdgeID hid) const;
  bool flip_edge(HalfEdgeID hid);
  /// GEL's seven tests (see collapse_edge in pygel3d).
  bool precond_collapse_edge(HalfEdgeID hid) const;
  /// Collapse hid, removing its source vertex; the surviving vertex (its
  /// target) moves to the midpoint when avg_vertices.
  bool collapse_edge(HalfEdgeID hid, bool avg_vertices = false);
  /// Split face fid by a new edge v0-v1; returns the new face, or invalid if
  /// v0 and v1 are not both non-adjacent corners of fid.
  FaceID split_face_by_edge(FaceID fid, VertexID v0, VertexID v1);
  /// Insert a vertex at the centre of fid, connected to every corner; returns it.
  VertexID split_face_by_vertex(FaceID fid);
  /// Insert a vertex at the midpoint of hid; the new halfedge becomes prev of hid.
  VertexID split_edge(HalfEdgeID hid);
  /// Glue two boundary halfedges running in opposite directions into one edge.
  bool stitch_boundary_edges(HalfEdgeID h0, HalfEdgeID h1);
  /// Merge the two faces sharing hid's edge into one polygon.
  bool merge_faces(HalfEdgeID hid);
  /// Fill the hole hid lies on with one face; returns it (or hid's face if hid
  /// is not on a hole).
  FaceID close_hole(HalfEdgeID hid);

  // ---------------------------------------------------------------- queries
  bool is_halfedge_at_boundary(HalfEdgeID hid) const;
  bool is_vertex_at_boundary(VertexID vid) const;
  double edge_length(HalfEdgeID hid) const;
  int valency(VertexID vid) const;
  /// Angle-weighted vertex normal (zero vector for an isolated vertex).
  Vec3 vertex_normal(VertexID vid) const;
  /// True if v1 is in v0's one-ring.
  bool connected(VertexID v0, VertexID v1) const;
  /// Number of edges (= corners) of fid.
  int no_edges(FaceID fid) const;
  /// Unit normal of fid by Newell's method (zero for a degenerate face).
  Vec3 face_normal(FaceID fid) const;
  /// Area of fid: length of its vector area (Newell), as GEL computes it.
  double area(FaceID fid) const;
  double perimeter(FaceID fid) const;
  /// Average of fid's corner positions.
  Vec3 centre(FaceID fid) const;

  // ------------------------------------------------------------- attributes
  template <class T>
  VertexAttribute<T> add_vertex_attribute(std::string name, T init = T{}) {
    return VertexAttribute<T>(vattr_.add<T>(std::move(name), std::move(init), pos_.size()));
  }
  template <class T>
  FaceAttribute<T> add_face_attribute(std::string name, T init = T{}) {
    return FaceAttribute<T>(fattr_.add<T>(std::move(name), std::move(init), f_last_.size()));
  }
  template <class T>
  HalfEdgeAttribute<T> add_halfedge_attribute(std::string name, T init = T{}) {
    return HalfEdgeAttribute<T>(hattr_.add<T>(std::move(name), std::move(init), he_next_.size()));
  }
  template <class T>
  EdgeAttribute<T> add_edge_attribute(std::string name, T init = T{}) {
    return EdgeAttribute<T>(eattr_.add<T>(std::move(name), std::move(init), e_alive_.size()));
  }
  /// Look up an attribute; an empty handle if there is none of that name.
  /// @throws InvalidArgument if it exists with another type.
  template <class T> VertexAttribute<T> vertex_attribute(std::string_view name) const {
    return VertexAttribute<T>(vattr_.get<T>(name));
  }
  template <class T> FaceAttribute<T> face_attribute(std::string_view name) const {
    return FaceAttribute<T>(fattr_.get<T>(name));
  }
  template <class T> HalfEdgeAttribute<T> halfedge_attribute(std::string_view name) const {
    return HalfEdgeAttribute<T>(hattr_.get<T>(name));
  }
  template <class T> EdgeAttribute<T> edge_attribute(std::string_view name) const {
    return EdgeAttribute<T>(eattr_.get<T>(name));
  }
  bool remove_vertex_attribute(std::string_view name) { return vattr_.remove(name); }
  bool remove_face_attribute(std::string_view name) { return fattr_.remove(name); }
  bool remove_halfedge_attribute(std::string_view name) { return hattr_.remove(name); }
  bool remove_edge_attribute(std::string_view name) { return eattr_.remove(name); }
  const detail::AttributeSet& vertex_attributes() const { return vattr_; }
  const detail::AttributeSet& face_attributes() const { return fattr_; }
  const detail::AttributeSet& halfedge_attributes() const { return hattr_; }
  const detail::AttributeSet& edge_attributes() const { return eattr_; }

  // ------------------------------------- low-level construction (advanced)
  /// Allocate elements. New vertices are isolated, new faces and edges are
  /// unlinked: the caller must link them before the mesh is valid again.
  VertexID add_vertex(const Vec3& p);
  FaceID add_face_element();
  /// Allocate one edge; returns its first halfedge (the second is opp of it).
  HalfEdgeID add_edge_element();
  /// Mark elements dead (no relinking; the caller keeps the mesh consistent).
  void kill_vertex(VertexID v);
  void kill_face(FaceID f);
  void kill_edge(EdgeID e);
  /// Set next(h) = n and prev(n) = h.
  void link(HalfEdgeID h, HalfEdgeID n) {
    he_next_[h.index()] = n.index();
    he_prev_[n.index()] = h.index();
  }
  void set_vert(HalfEdgeID h, VertexID v) { he_vert_[h.index()] = v.index(); }
  void set_face(HalfEdgeID h, FaceID f) { he_face_[h.index()] = f.index(); }
  void set_out(VertexID v, HalfEdgeID h) { v_out_[v.index()] = h.index(); }
  void set_last(FaceID f, HalfEdgeID h) { f_last_[f.index()] = h.index(); }
  /// Make out(v) a boundary halfedge if v has one (call after local edits).
  void fix_out(VertexID v);
  /// Swap in a whole position array of no_allocated_vertices() entries.
  void swap_positions(std::vector<Vec3>& p);
  /// Read-only access to the raw arrays (the connectivity arrays are
  /// PodVectors, hmesh/pod_vector.h: bind them with auto&).
  const std::vector<Vec3>& position_array() const { return pos_; }
  const PodVector<std::uint32_t>& next_array() const { return he_next_; }
  const PodVector<std::uint32_t>& prev_array() const { return he_prev_; }
  const PodVector<std::uint32_t>& vert_array() const { return he_vert_; }
  const PodVector<std::uint32_t>& face_array() const { return he_face_; }
  const PodVector<std::uint32_t>& out_array() const { return v_out_; }
  const PodVector<std::uint32_t>& last_array() const { return f_last_; }

 private:
  friend struct detail_access;
  static std::uint32_t u32(std::size_t n) { return static_cast<std::uint32_t>(n); }
  void check_vertex(VertexID v, const char* fn) const;
  void check_face(FaceID f, const char* fn) const;
  void check_halfedge(HalfEdgeID h, const char* fn) const;

  // Halfedges (2 per edge).
  PodVector<std::uint32_t> he_next_, he_prev_, he_vert_, he_face_;
  std::vector<std::uint8_t> e_alive_;  // per edge
  // Vertices.
  PodVector<std::uint32_t> v_out_;
  std::vector<Vec3> pos_;
  std::vector<std::uint8_t> v_alive_;
  // Faces.
  PodVector<std::uint32_t> f_last_;
  std::vector<std::uint8_t> f_alive_;

  std::size_t n_vertices_ = 0, n_faces_ = 0, n_edges_ = 0;
  detail::AttributeSet vattr_, fattr_, hattr_, eattr_;
};

}  // namespace hmesh
