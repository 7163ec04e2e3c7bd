// Manifold: storage, builders' front doors, navigation, queries, cleanup.
// Topology edits live in edit.cpp.
#include "hmesh/manifold.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>

#include "build_internal.h"
#include "io/io_util.h"
#include "loops.h"

namespace hmesh {

namespace {
using Range = tbb::blocked_range<std::size_t>;
constexpr std::uint32_t kNone = Manifold::kNone;

std::string id_str(std::uint32_t i) { return i == kNone ? std::string("invalid") : std::to_string(i); }

/// Position of the first element for which bad(i) holds, or n (parallel).
template <class F>
std::size_t first_bad(std::size_t n, F&& bad) {
  return detail::reduce_range(
      n, 1 << 14, n,
      [&](const Range& r, std::size_t best) {
        if (r.begin() >= best) return best;
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          if (bad(i)) return std::min(best, i);
        return best;
      },
      [](std::size_t a, std::size_t b) { return std::min(a, b); });
}

void check_finite(std::span<const double> v, const char* fn) {
  const std::size_t i = first_bad(v.size(), [&](std::size_t k) { return !std::isfinite(v[k]); });
  if (i != v.size())
    throw InvalidArgument(std::string(fn) + ": coordinate " + std::to_string(i % 3) +
                          " of vertex " + std::to_string(i / 3) + " is not finite");
}

Manifold build_checked(std::span<const double> vertices, std::vector<std::uint32_t>&& offsets,
                       std::span<const int> indices, BuildReport* report, const char* fn) {
  if (vertices.size() % 3 != 0)
    throw InvalidArgument(std::string(fn) + ": vertex array length " +
                          std::to_string(vertices.size()) + " is not a multiple of 3");
  check_finite(vertices, fn);
  const std::size_t nv = vertices.size() / 3;
  const std::size_t bad = first_bad(indices.size(), [&](std::size_t k) {
    return indices[k] < 0 || static_cast<std::size_t>(indices[k]) >= nv;
  });
  if (bad != indices.size())
    throw InvalidArgument(std::string(fn) + ": index " + std::to_string(indices[bad]) + " at position " +
                          std::to_string(bad) + " is outside [0, " + std::to_string(nv) + ")");
  detail::PolygonSoup soup;
  detail::io::resize_huge(soup.positions, nv);
  detail::io::resize_huge(soup.indices, indices.size());
  detail::for_range(std::size_t{nv}, 1 << 14, [&](const Range& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i)
      soup.positions[i] = Vec3(vertices[3 * i], vertices[3 * i + 1], vertices[3 * i + 2]);
  });
  detail::for_range(std::size_t{indices.size()}, 1 << 15, [&](const Range& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) soup.indices[i] = static_cast<std::uint32_t>(indices[i]);
  });
  soup.offsets = std::move(offsets);
  BuildReport local;
  return detail::build_manifold(std::move(soup), report ? *report : local);
}
}  // namespace

// ------------------------------------------------------------------ builders

Manifold Manifold::from_triangles(std::span<const double> vertices, std::span<const int> faces,
                                  BuildReport* report) {
  if (faces.size() % 3 != 0)
    throw InvalidArgument("from_triangles: face array length " + std::to_string(faces.size()) +
                          " is not a multiple of 3");
  std::vector<std::uint32_t> offsets;
  detail::io::resize_huge(offsets, faces.size() / 3 + 1);
  detail::for_range(std::size_t{offsets.size()}, 1 << 15, [&](const Range& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) offsets[f] = static_cast<std::uint32_t>(3 * f);
  });
  return build_checked(vertices, std::move(offsets), faces, report, "from_triangles");
}

Manifold Manifold::from_triangles(std::span<const Vec3> vertices,
                                  std::span<const std::array<int, 3>> faces, BuildReport* report) {
  return from_triangles(
      std::span<const double>(vertices.empty() ? nullptr : vertices.data()->data(), 3 * vertices.size()),
      std::span<const int>(faces.empty() ? nullptr : faces.data()->data(), 3 * faces.size()), report);
}

Manifold Manifold::from_polygons(std::span<const double> vertices, std::span<const int> face_sizes,
                                 std::span<const int> indices, BuildReport* report) {
  std::vector<std::uint32_t> offsets(face_sizes.size() + 1, 0);
  std::size_t total = 0;
  for (std::size_t f = 0; f < face_sizes.size(); ++f) {
    if (face_sizes[f] < 0)
      throw InvalidArgument("from_polygons: face " + std::to_string(f) + " has negative size");
    total += static_cast<std::size_t>(face_sizes[f]);
    if (total > indices.size())
      throw InvalidArgument("from_polygons: face sizes add up to more than the " +
                            std::to_string(indices.size()) + " indices given");
    offsets[f + 1] = static_cast<std::uint32_t>(total);
  }
  if (total != indices.size())
    throw InvalidArgument("from_polygons: face sizes add up to " + std::to_string(total) +
                          " but " + std::to_string(indices.size()) + " indices were given");
  return build_checked(vertices, std::move(offsets), indices, report, "from_polygons");
}

Manifold Manifold::from_arrays(MeshArrays&& a) {
  const std::size_t nh = a.he_next.size();
  if (nh % 2 || a.he_prev.size() != nh || a.he_vert.size() != nh || a.he_face.size() != nh ||
      a.v_out.size() != a.pos.size())
    throw InvalidArgument("from_arrays: array sizes do not agree");
  Manifold m;
  m.he_next_ = std::move(a.he_next);
  m.he_prev_ = std::move(a.he_prev);
  m.he_vert_ = std::move(a.he_vert);
  m.he_face_ = std::move(a.he_face);
  m.v_out_ = std::move(a.v_out);
  m.pos_ = std::move(a.pos);
  m.f_last_ = std::move(a.f_last);
  // Alive flags: huge-page hint before the first touch (page faults dominate
  // on virtual machines); the edges' flags (about as many bytes as the
  // vertices' and faces' together) are filled beside the others.
  auto all_alive = [](std::vector<std::uint8_t>& flags, std::size_t n) {
    detail::io::reserve_huge(flags, n);
    flags.assign(n, 1);
  };
  auto edges = [&] { all_alive(m.e_alive_, nh / 2); };
  auto others = [&] {
    all_alive(m.v_alive_, m.pos_.size());
    all_alive(m.f_alive_, m.f_last_.size());
  };
  if (nh >= (std::size_t{1} << 21)) {
    tbb::parallel_invoke(edges, others);
  } else {
    edges();
    others();
  }
  m.n_edges_ = nh / 2;
  m.n_vertices_ = m.pos_.size();
  m.n_faces_ = m.f_last_.size();
  return m;
}

void Manifold::merge_with(const Manifold& o) {
  if (this == &o) {
    const Manifold copy(o);
    merge_with(copy);
    return;
  }
  const std::uint32_t ov = u32(pos_.size()), of = u32(f_last_.size()), oh = u32(he_next_.size());
  if (std::size_t(oh) + o.he_next_.size() > 0xfffffffeu || std::size_t(ov) + o.pos_.size() > 0xfffffffeu)
    throw InvalidArgument("merge_with: result exceeds 32-bit ids");
  auto shift = [](std::uint32_t x, std::uint32_t by) { return x == kNone ? kNone : x + by; };
  const std::size_t nh = o.he_next_.size();
  he_next_.reserve(oh + nh);
  for (std::size_t h = 0; h < nh; ++h) {
    he_next_.push_back(shift(o.he_next_[h], oh));
    he_prev_.push_back(shift(o.he_prev_[h], oh));
    he_vert_.push_back(shift(o.he_vert_[h], ov));
    he_face_.push_back(shift(o.he_face_[h], of));
  }
  for (std::size_t v = 0; v < o.pos_.size(); ++v) v_out_.push_back(shift(o.v_out_[v], oh));
  for (std::size_t f = 0; f < o.f_last_.size(); ++f) f_last_.push_back(shift(o.f_last_[f], oh));
  pos_.insert(pos_.end(), o.pos_.begin(), o.pos_.end());
  e_alive_.insert(e_alive_.end(), o.e_alive_.begin(), o.e_alive_.end());
  v_alive_.insert(v_alive_.end(), o.v_alive_.begin(), o.v_alive_.end());
  f_alive_.insert(f_alive_.end(), o.f_alive_.begin(), o.f_alive_.end());
  n_vertices_ += o.n_vertices_;
  n_faces_ += o.n_faces_;
  n_edges_ += o.n_edges_;
  vattr_.append(o.vattr_, ov, o.pos_.size());
  fattr_.append(o.fattr_, of, o.f_last_.size());
  hattr_.append(o.hattr_, oh, nh);
  eattr_.append(o.eattr_, oh / 2, nh / 2);
}

FaceID Manifold::add_face(std::span<const Vec3> pts) {
  const std::size_t n = pts.size();
  if (n < 3) throw InvalidArgument("add_face: a face needs at least 3 points, got " + std::to_string(n));
  for (const Vec3& p : pts)
    if (!p.allFinite()) throw InvalidArgument("add_face: point is not finite");
  std::vector<VertexID> vs(n);
  std::vector<HalfEdgeID> hs(n);
  for (std::size_t i = 0; i < n; ++i) vs[i] = add_vertex(pts[i]);
  for (std::size_t i = 0; i < n; ++i) hs[i] = add_edge_element();
  const FaceID f = add_face_element();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = (i + 1) % n, k = (i + n - 1) % n;
    // hs[i]: vs[i] -> vs[j], inside the face; opp(hs[i]) on the boundary.
    link(hs[i], hs[j]);
    set_vert(hs[i], vs[j]);
    set_face(hs[i], f);
    const HalfEdgeID b = opp(hs[i]);
    set_vert(b, vs[i]);
    set_face(b, InvalidFaceID);
    link(b, opp(hs[k]));
    set_out(vs[i], opp(hs[k]));
  }
  set_last(f, hs[0]);
  return f;
}

// ------------------------------------------------------------------ storage

VertexID Manifold::add_vertex(const Vec3& p) {
  if (pos_.size() >= 0xfffffffeu) throw InvalidArgument("add_vertex: 32-bit vertex ids exhausted");
  pos_.push_back(p);
  v_out_.push_back(kNone);
  v_alive_.push_back(1);
  ++n_vertices_;
  if (!vattr_.empty()) vattr_.resize(pos_.size());
  return VertexID{u32(pos_.size() - 1)};
}

FaceID Manifold::add_face_element() {
  if (f_last_.size() >= 0xfffffffeu) throw InvalidArgument("add_face: 32-bit face ids exhausted");
  f_last_.push_back(kNone);
  f_alive_.push_back(1);
  ++n_faces_;
  if (!fattr_.empty()) fattr_.resize(f_last_.size());
  return FaceID{u32(f_last_.size() - 1)};
}

HalfEdgeID Manifold::add_edge_element() {
  if (he_next_.size() >= 0xfffffffcu) throw InvalidArgument("add_edge: 32-bit halfedge ids exhausted");
  const std::uint32_t h = u32(he_next_.size());
  for (int i = 0; i < 2; ++i) {
    he_next_.push_back(kNone);
    he_prev_.push_back(kNone);
    he_vert_.push_back(kNone);
    he_face_.push_back(kNone);
  }
  e_alive_.push_back(1);
  ++n_edges_;
  if (!hattr_.empty()) hattr_.resize(he_next_.size());
  if (!eattr_.empty()) eattr_.resize(e_alive_.size());
  return HalfEdgeID{h};
}

void Manifold::kill_vertex(VertexID v) {
  if (v_alive_[v.index()]) {
    v_alive_[v.index()] = 0;
    --n_vertices_;
  }
}
void Manifold::kill_face(FaceID f) {
  if (f_alive_[f.index()]) {
    f_alive_[f.index()] = 0;
    --n_faces_;
  }
}
void Manifold::kill_edge(EdgeID e) {
  if (e_alive_[e.index()]) {
    e_alive_[e.index()] = 0;
    --n_edges_;
  }
}

void Manifold::swap_positions(std::vector<Vec3>& p) {
  if (p.size() != pos_.size())
    throw InvalidArgument("swap_positions: expected " + std::to_string(pos_.size()) +
                          " positions, got " + std::to_string(p.size()));
  pos_.swap(p);
}

namespace {
/// Old-to-new map (stride consecutive slots per element) and its inverse,
/// by a blocked count, scan and fill: parallel, and the same for any thread
/// count.
void make_maps(const std::vector<std::uint8_t>& alive, std::uint32_t stride,
               std::vector<std::uint32_t>& old_to_new, std::vector<std::uint32_t>& new_to_old,
               bool want_inverse) {
  const std::size_t n = alive.size();
  constexpr std::size_t kBlock = 16384;
  const std::size_t nb = (n + kBlock - 1) / kBlock;
  std::vector<std::uint32_t> count(nb + 1, 0);
  detail::for_each_piece(nb, n, [&](std::size_t b) {
    std::uint32_t c = 0;
    for (std::size_t i = b * kBlock, e = std::min(n, i + kBlock); i < e; ++i) c += alive[i];
    count[b] = c;
  });
  std::uint32_t total = 0;
  for (auto& c : count) {
    const std::uint32_t t = c;
    c = total;
    total += t;
  }
  detail::io::resize_huge(old_to_new, n * stride);
  const bool inverse = want_inverse;
  if (inverse) detail::io::resize_huge(new_to_old, std::size_t{total} * stride);
  detail::for_each_piece(nb, n * stride, [&](std::size_t b) {
    std::uint32_t k = count[b];
    for (std::size_t i = b * kBlock, e = std::min(n, i + kBlock); i < e; ++i)
      for (std::uint32_t s = 0; s < stride; ++s) {
        if (alive[i]) {
          old_to_new[i * stride + s] = k * stride + s;
          if (inverse) new_to_old[std::size_t{k} * stride + s] = static_cast<std::uint32_t>(i * stride + s);
        } else {
          old_to_new[i * stride + s] = kNone;
        }
        if (s + 1 == stride) k += alive[i];
      }
  });
}

}  // namespace

namespace {
/// Move the live elements of a (stride slots per alive flag) to the front,
/// keeping their order, and shrink it. new index <= old index, so one forward
/// pass does it in place without fresh memory (on virtual machines first-touch
/// page faults cost more than the copy).
template <class V>
void compact_in_place(V& a, const std::vector<std::uint8_t>& alive, std::size_t stride) {
  std::size_t k = 0;
  for (std::size_t i = 0; i < alive.size(); ++i) {
    if (!alive[i]) continue;
    for (std::size_t s = 0; s < stride; ++s) a[k * stride + s] = a[i * stride + s];
    ++k;
  }
  a.resize(k * stride);
}
}  // namespace

CleanupMaps Manifold::cleanup() {
  CleanupMaps maps;
  std::vector<std::uint32_t> v_keep, f_keep, h_keep;
  make_maps(v_alive_, 1, maps.vertex, v_keep, !vattr_.empty());
  make_maps(f_alive_, 1, maps.face, f_keep, !fattr_.empty());
  make_maps(e_alive_, 2, maps.halfedge, h_keep, !hattr_.empty() || !eattr_.empty());
  auto remap = [](const std::vector<std::uint32_t>& map, std::uint32_t x) {
    return x == kNone || x >= map.size() ? kNone : map[x];
  };
  // Renumber references in place (parallel: each slot is its own), then
  // compact every array in place (one task per array).
  const std::size_t nh_old = he_next_.size();
  detail::for_range(std::size_t{nh_old}, 8192, [&](const Range& r) {
    for (std::size_t o = r.begin(); o != r.end(); ++o) {
      if (!e_alive_[o >> 1]) continue;
      he_next_[o] = remap(maps.halfedge, he_next_[o]);
      he_prev_[o] = remap(maps.halfedge, he_prev_[o]);
      he_vert_[o] = remap(maps.vertex, he_vert_[o]);
      he_face_[o] = remap(maps.face, he_face_[o]);
    }
  });
  detail::for_range(std::size_t{v_out_.size()}, 8192, [&](const Range& r) {
    for (std::size_t o = r.begin(); o != r.end(); ++o)
      if (v_alive_[o]) v_out_[o] = remap(maps.halfedge, v_out_[o]);
  });
  detail::for_range(std::size_t{f_last_.size()}, 8192, [&](const Range& r) {
    for (std::size_t o = r.begin(); o != r.end(); ++o)
      if (f_alive_[o]) f_last_[o] = remap(maps.halfedge, f_last_[o]);
  });
  detail::invoke(nh_old, [&] { compact_in_place(he_next_, e_alive_, 2); },
                       [&] { compact_in_place(he_prev_, e_alive_, 2); },
                       [&] { compact_in_place(he_vert_, e_alive_, 2); },
                       [&] { compact_in_place(he_face_, e_alive_, 2); },
                       [&] { compact_in_place(v_out_, v_alive_, 1); },
                       [&] { compact_in_place(pos_, v_alive_, 1); },
                       [&] { compact_in_place(f_last_, f_alive_, 1); });
  const std::size_t nh = he_next_.size(), nv = pos_.size(), nf = f_last_.size();
  e_alive_.assign(nh / 2, 1);
  v_alive_.assign(nv, 1);
  f_alive_.assign(nf, 1);
  n_edges_ = nh / 2;
  n_vertices_ = nv;
  n_faces_ = nf;
  if (!vattr_.empty()) vattr_.gather(v_keep);
  if (!fattr_.empty()) fattr_.gather(f_keep);
  if (!hattr_.empty()) hattr_.gather(h_keep);
  if (!eattr_.empty()) {
    std::vector<std::uint32_t> e_keep(nh / 2);
    for (std::size_t i = 0; i < e_keep.size(); ++i) e_keep[i] = h_keep[2 * i] / 2;
    eattr_.gather(e_keep);
  }
  return maps;
}

// ------------------------------------------------------------- id checking

void Manifold::check_vertex(VertexID v, const char* fn) const {
  if (!vertex_in_use(v))
    throw InvalidArgument(std::string(fn) + ": vertex " + id_str(v.index()) + " is not in use");
}
void Manifold::check_face(FaceID f, const char* fn) const {
  if (!face_in_use(f))
    throw InvalidArgument(std::string(fn) + ": face " + id_str(f.index()) + " is not in use");
}
void Manifold::check_halfedge(HalfEdgeID h, const char* fn) const {
  if (!halfedge_in_use(h))
    throw InvalidArgument(std::string(fn) + ": halfedge " + id_str(h.index()) + " is not in use");
}

// --------------------------------------------------------------- navigation

HalfEdgeID Manifold::next_halfedge(HalfEdgeID h) const {
  check_halfedge(h, "next_halfedge");
  return next(h);
}
HalfEdgeID Manifold::prev_halfedge(HalfEdgeID h) const {
  check_halfedge(h, "prev_halfedge");
  return prev(h);
}
HalfEdgeID Manifold::opposite_halfedge(HalfEdgeID h) const {
  check_halfedge(h, "opposite_halfedge");
  return opp(h);
}
FaceID Manifold::incident_face(HalfEdgeID h) const {
  check_halfedge(h, "incident_face");
  return face(h);
}
VertexID Manifold::incident_vertex(HalfEdgeID h) const {
  check_halfedge(h, "incident_vertex");
  return vert(h);
}

std::vector<std::uint32_t> Manifold::circulate_vertex(VertexID vid, char mode) const {
  check_vertex(vid, "circulate_vertex");
  if (mode != 'v' && mode != 'f' && mode != 'h')
    throw InvalidArgument(std::string("circulate_vertex: mode must be 'v', 'f' or 'h', got '") + mode + "'");
  std::vector<std::uint32_t> r;
  for_each_outgoing(vid, [&](HalfEdgeID h) {
    if (mode == 'v') r.push_back(vert(h).index());
    else if (mode == 'h') r.push_back(h.index());
    else if (face(h).valid()) r.push_back(face(h).index());
  });
  return r;
}

std::vector<std::uint32_t> Manifold::circulate_face(FaceID fid, char mode) const {
  check_face(fid, "circulate_face");
  if (mode != 'v' && mode != 'f' && mode != 'h')
    throw InvalidArgument(std::string("circulate_face: mode must be 'v', 'f' or 'h', got '") + mode + "'");
  std::vector<std::uint32_t> r;
  for_each_face_halfedge(fid, [&](HalfEdgeID h) {
    if (mode == 'v') r.push_back(vert(h).index());
    else if (mode == 'h') r.push_back(h.index());
    else if (face(opp(h)).valid()) r.push_back(face(opp(h)).index());
  });
  return r;
}

// ------------------------------------------------------------------ queries

bool Manifold::is_halfedge_at_boundary(HalfEdgeID h) const {
  check_halfedge(h, "is_halfedge_at_boundary");
  return !face(h).valid() || !face(opp(h)).valid();
}

bool Manifold::is_vertex_at_boundary(VertexID v) const {
  check_vertex(v, "is_vertex_at_boundary");
  const HalfEdgeID h = out(v);
  return h.valid() && !face(h).valid();
}

double Manifold::edge_length(HalfEdgeID h) const {
  check_halfedge(h, "edge_length");
  return (pos(vert(h)) - pos(source(h))).norm();
}

int Manifold::valency(VertexID v) const {
  check_vertex(v, "valency");
  int n = 0;
  for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
  return n;
}

bool Manifold::connected(VertexID v0, VertexID v1) const {
  check_vertex(v0, "connected");
  check_vertex(v1, "connected");
  bool found = false;
  for_each_outgoing(v0, [&](HalfEdgeID h) { found |= vert(h) == v1; });
  return found;
}

int Manifold::no_edges(FaceID f) const {
  check_face(f, "no_edges");
  int n = 0;
  for_each_face_halfedge(f, [&](HalfEdgeID) { ++n; });
  return n;
}

namespace {
Vec3 newell(const Manifold& m, FaceID f) {
  Vec3 n = Vec3::Zero();
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
    const Vec3& a = m.pos(m.source(h));
    const Vec3& b = m.pos(m.vert(h));
    n += a.cross(b);
  });
  return n;
}
}  // namespace

Vec3 Manifold::face_normal(FaceID f) const {
  check_face(f, "face_normal");
  const Vec3 n = newell(*this, f);
  const double l = n.norm();
  return l > 0 ? Vec3(n / l) : Vec3::Zero();
}

double Manifold::area(FaceID f) const {
  check_face(f, "area");
  return 0.5 * newell(*this, f).norm();
}

double Manifold::perimeter(FaceID f) const {
  check_face(f, "perimeter");
  double s = 0;
  for_each_face_halfedge(f, [&](HalfEdgeID h) { s += (pos(vert(h)) - pos(source(h))).norm(); });
  return s;
}

Vec3 Manifold::centre(FaceID f) const {
  check_face(f, "centre");
  Vec3 c = Vec3::Zero();
  int n = 0;
  for_each_face_halfedge(f, [&](HalfEdgeID h) {
    c += pos(vert(h));
    ++n;
  });
  return c / n;
}

Vec3 Manifold::vertex_normal(VertexID v) const {
  check_vertex(v, "vertex_normal");
  Vec3 n = Vec3::Zero();
  const Vec3& p = pos(v);
  for_each_outgoing(v, [&](HalfEdgeID h) {
    const FaceID f = face(h);
    if (!f.valid()) return;
    const Vec3 a = pos(vert(h)) - p;
    const Vec3 b = pos(source(prev(h))) - p;
    const double la = a.norm(), lb = b.norm();
    if (la == 0 || lb == 0) return;
    const double c = std::clamp(a.dot(b) / (la * lb), -1.0, 1.0);
    const Vec3 fn = newell(*this, f);
    const double l = fn.norm();
    if (l > 0) n += std::acos(c) * fn / l;
  });
  const double l = n.norm();
  return l > 0 ? Vec3(n / l) : Vec3::Zero();
}

}  // namespace hmesh
