// Face loops: enumeration, extrusion, removal.
//
// Edits rebuild the mesh from its polygon list (from_polygons is parallel and
// repairs anything non-manifold that a contraction might produce), keeping the
// old vertex and face order, so ids stay predictable and attributes can be
// carried by index maps.
#include "hmesh/face_loops.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "carry_attributes.h"
#include "hmesh/errors.h"
#include "hmesh/measures.h"

namespace hmesh {
namespace {

constexpr std::uint32_t kNone = Manifold::kNone;

bool is_quad(const Manifold& m, FaceID f) {
  const HalfEdgeID h = m.last(f);
  return m.next(m.next(m.next(m.next(h)))) == h;
}

void compact(Manifold& m) {
  if (m.no_allocated_vertices() != m.no_vertices() || m.no_allocated_faces() != m.no_faces() ||
      m.no_allocated_edges() != m.no_edges())
    m.cleanup();
}

struct Loop {
  std::vector<HalfEdgeID> rungs;  // h_k; the loop crosses face(h_k) from h_k to opp(h_{k+1})
  double min_len = 0;
};

/// Every usable directed loop (closed, all quads, no face twice), in order of
/// their lowest halfedge.
std::vector<Loop> find_loops(const Manifold& m) {
  std::vector<Loop> loops;
  std::vector<std::uint8_t> touched(m.no_allocated_halfedges(), 0);
  std::vector<std::uint8_t> in_loop(m.no_allocated_faces(), 0);
  for (HalfEdgeID h0 : m.halfedges()) {
    if (touched[h0.index()]) continue;
    Loop l;
    bool ok = true;
    HalfEdgeID h = h0;
    for (;;) {
      touched[h.index()] = 1;
      const FaceID f = m.face(h);
      if (!f.valid() || !is_quad(m, f)) {
        ok = false;
        break;
      }
      if (in_loop[f.index()]) ok = false;  // crosses itself
      in_loop[f.index()] = 1;
      l.rungs.push_back(h);
      h = m.opp(m.next(m.next(h)));
      if (h == h0) break;
      if (touched[h.index()]) {
        ok = false;
        break;
      }
    }
    for (HalfEdgeID r : l.rungs) in_loop[m.face(r).index()] = 0;
    if (!ok) continue;
    l.min_len = std::numeric_limits<double>::infinity();
    for (HalfEdgeID r : l.rungs) l.min_len = std::min(l.min_len, m.edge_length(r));
    loops.push_back(std::move(l));
  }
  return loops;
}

/// Build a mesh from polygons and carry m's vertex and face attributes:
/// new vertex i comes from old vertex v_from[i], new face j from f_from[j]
/// (kNone: default value).
Manifold rebuild(const Manifold& m, const std::vector<Vec3>& pos, const std::vector<int>& sizes,
                 const std::vector<int>& idx, const std::vector<std::uint32_t>& v_from,
                 const std::vector<std::uint32_t>& f_from) {
  std::vector<double> xyz(3 * pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = pos[i][k];
  BuildReport rep;
  Manifold r = Manifold::from_polygons(xyz, sizes, idx, &rep);
  using detail::AttrKind;
  if (!m.vertex_attributes().empty())
    detail::carry_attributes(m.vertex_attributes(), r, AttrKind::Vertex, r.no_allocated_vertices(),
                             [&](std::uint32_t i) { return i < v_from.size() ? v_from[i] : kNone; });
  const bool faces_kept = rep.dropped_bad_index == 0 && rep.dropped_degenerate == 0 &&
                          rep.dropped_duplicate == 0 && rep.dropped_nonmanifold == 0;
  if (!m.face_attributes().empty() && faces_kept)
    detail::carry_attributes(m.face_attributes(), r, AttrKind::Face, r.no_allocated_faces(),
                             [&](std::uint32_t j) { return j < f_from.size() ? f_from[j] : kNone; });
  return r;
}

/// Remove loop l: drop its quads and contract its rungs. Returns the old-to-new
/// vertex map (kNone for removed vertices) through vmap.
void remove_loop(Manifold& m, const Loop& l, bool average, std::vector<std::uint32_t>& vmap) {
  const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  std::vector<std::uint32_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (HalfEdgeID h : l.rungs) {
    const std::uint32_t a = find(m.source(h).index()), b = find(m.vert(h).index());
    if (a != b) parent[std::max(a, b)] = std::min(a, b);  // root: the lowest id
  }
  // Cluster sizes and means over the loop's vertices.
  std::vector<std::uint32_t> members;
  for (HalfEdgeID h : l.rungs) {
    members.push_back(m.source(h).index());
    members.push_back(m.vert(h).index());
  }
  std::sort(members.begin(), members.end());
  members.erase(std::unique(members.begin(), members.end()), members.end());
  std::vector<std::uint32_t> size(nv, 0);
  std::vector<Vec3> sum(nv, Vec3::Zero());
  for (std::uint32_t v : members) {
    ++size[find(v)];
    sum[find(v)] += m.pos(VertexID{v});
  }
  std::vector<Vec3> root_pos(nv);
  for (std::uint32_t v : members) root_pos[find(v)] = sum[find(v)] / size[find(v)];
  if (!average)
    // A plain rung (two vertices) contracts onto its outside end (the target).
    for (HalfEdgeID h : l.rungs) {
      const std::uint32_t r = find(m.source(h).index());
      if (size[r] == 2) root_pos[r] = m.pos(m.vert(h));
    }
  std::vector<std::uint8_t> dead_face(m.no_allocated_faces(), 0);
  for (HalfEdgeID h : l.rungs) dead_face[m.face(h).index()] = 1;

  vmap.assign(nv, kNone);
  std::vector<Vec3> pos;
  std::vector<std::uint32_t> v_from;
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (!m.vertex_in_use(VertexID{v}) || find(v) != v) continue;
    vmap[v] = static_cast<std::uint32_t>(pos.size());
    pos.push_back(size[v] ? root_pos[v] : m.pos(VertexID{v}));
    v_from.push_back(v);
  }
  for (std::uint32_t v = 0; v < nv; ++v)
    if (m.vertex_in_use(VertexID{v})) vmap[v] = vmap[find(v)];
  std::vector<int> sizes, idx;
  std::vector<std::uint32_t> f_from;
  for (FaceID f : m.faces()) {
    if (dead_face[f.index()]) continue;
    int n = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      idx.push_back(static_cast<int>(vmap[m.source(h).index()]));
      ++n;
    });
    sizes.push_back(n);
    f_from.push_back(f.index());
  }
  m = rebuild(m, pos, sizes, idx, v_from, f_from);
}

}  // namespace

std::vector<FaceID> extrude_faces(Manifold& m, std::span<const FaceID> fset) {
  for (FaceID f : fset)
    if (!m.face_in_use(f))
      throw InvalidArgument("extrude_faces: face " + std::to_string(f.index()) + " is not in use");
  if (fset.empty()) return {};
  if (m.no_allocated_vertices() != m.no_vertices() || m.no_allocated_faces() != m.no_faces() ||
      m.no_allocated_edges() != m.no_edges()) {
    // Compact, and translate fset through the face map.
    std::vector<FaceID> kept(fset.begin(), fset.end());
    const CleanupMaps maps = m.cleanup();
    for (FaceID& f : kept) f = FaceID{maps.face[f.index()]};
    return extrude_faces(m, kept);
  }
  const std::uint32_t nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::uint32_t nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  std::vector<std::uint8_t> in_set(nf, 0);
  for (FaceID f : fset) in_set[f.index()] = 1;
  // The halfedges of the set's faces whose other side is outside the set.
  std::vector<HalfEdgeID> rim;
  for (std::uint32_t f = 0; f < nf; ++f) {
    if (!in_set[f]) continue;
    m.for_each_face_halfedge(FaceID{f}, [&](HalfEdgeID h) {
      const FaceID g = m.face(m.opp(h));
      if (!g.valid() || !in_set[g.index()]) rim.push_back(h);
    });
  }
  std::sort(rim.begin(), rim.end());
  std::vector<std::uint32_t> dup(nv, kNone);
  std::vector<Vec3> pos(m.position_array().begin(), m.position_array().end());
  std::vector<std::uint32_t> v_from(nv);
  std::iota(v_from.begin(), v_from.end(), 0u);
  std::vector<std::uint32_t> rim_vertices;
  for (HalfEdgeID h : rim) {
    rim_vertices.push_back(m.source(h).index());
    rim_vertices.push_back(m.vert(h).index());
  }
  std::sort(rim_vertices.begin(), rim_vertices.end());
  rim_vertices.erase(std::unique(rim_vertices.begin(), rim_vertices.end()), rim_vertices.end());
  for (std::uint32_t v : rim_vertices) {
    dup[v] = static_cast<std::uint32_t>(pos.size());
    pos.push_back(m.pos(VertexID{v}));
    v_from.push_back(v);
  }
  std::vector<int> sizes, idx;
  std::vector<std::uint32_t> f_from;
  for (std::uint32_t f = 0; f < nf; ++f) {
    int n = 0;
    m.for_each_face_halfedge(FaceID{f}, [&](HalfEdgeID h) {
      const std::uint32_t v = m.source(h).index();
      idx.push_back(static_cast<int>(in_set[f] && dup[v] != kNone ? dup[v] : v));
      ++n;
    });
    sizes.push_back(n);
    f_from.push_back(f);
  }
  // One quad per rim edge a -> b: (b', a', a, b), sharing a'-b' with the set's
  // face and a-b with the face outside.
  for (HalfEdgeID h : rim) {
    const std::uint32_t a = m.source(h).index(), b = m.vert(h).index();
    idx.insert(idx.end(), {static_cast<int>(dup[b]), static_cast<int>(dup[a]), static_cast<int>(a),
                           static_cast<int>(b)});
    sizes.push_back(4);
  }
  m = rebuild(m, pos, sizes, idx, v_from, f_from);
  std::vector<FaceID> out;
  for (std::uint32_t k = 0; k < rim.size(); ++k) out.push_back(FaceID{nf + k});
  return out;
}

bool kill_face_loop(Manifold& m) {
  compact(m);
  const std::vector<Loop> loops = find_loops(m);
  if (loops.empty()) return false;
  const std::size_t nf = m.no_allocated_faces();
  std::vector<double> face_weight(nf);
  for (std::size_t f = 0; f < nf; ++f) face_weight[f] = std::sqrt(m.area(FaceID{static_cast<std::uint32_t>(f)}));
  std::vector<std::uint32_t> stamp(nf, kNone), loop_stamp(nf, kNone);
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_i = loops.size();
  std::vector<std::uint32_t> queue;
  for (std::size_t i = 0; i < loops.size(); ++i) {
    const std::uint32_t id = static_cast<std::uint32_t>(i);
    for (HalfEdgeID h : loops[i].rungs) loop_stamp[m.face(h).index()] = id;
    queue.clear();
    double acc = 0;
    auto visit = [&](FaceID g) {
      if (!g.valid() || loop_stamp[g.index()] == id || stamp[g.index()] == id) return;
      stamp[g.index()] = id;
      queue.push_back(g.index());
    };
    for (HalfEdgeID h : loops[i].rungs) visit(m.face(m.opp(m.prev(h))));
    bool pruned = false;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      acc += face_weight[queue[q]];
      if (acc >= best) {
        pruned = true;
        break;
      }
      m.for_each_face_halfedge(FaceID{queue[q]}, [&](HalfEdgeID x) { visit(m.face(m.opp(x))); });
    }
    if (!pruned && acc < best) {
      best = acc;
      best_i = i;
    }
  }
  if (best_i == loops.size()) return false;
  // The patch's vertices not on the loop, smoothed afterwards.
  const Loop& l = loops[best_i];
  std::vector<std::uint8_t> on_loop(m.no_allocated_vertices(), 0);
  for (HalfEdgeID h : l.rungs) on_loop[m.source(h).index()] = on_loop[m.vert(h).index()] = 1;
  std::vector<std::uint32_t> inner;
  {
    const std::uint32_t id = static_cast<std::uint32_t>(loops.size());  // a fresh stamp
    for (HalfEdgeID h : l.rungs) loop_stamp[m.face(h).index()] = id;
    queue.clear();
    auto visit = [&](FaceID g) {
      if (!g.valid() || loop_stamp[g.index()] == id || stamp[g.index()] == id) return;
      stamp[g.index()] = id;
      queue.push_back(g.index());
    };
    for (HalfEdgeID h : l.rungs) visit(m.face(m.opp(m.prev(h))));
    for (std::size_t q = 0; q < queue.size(); ++q)
      m.for_each_face_halfedge(FaceID{queue[q]}, [&](HalfEdgeID x) {
        if (!on_loop[m.vert(x).index()]) inner.push_back(m.vert(x).index());
        visit(m.face(m.opp(x)));
      });
  }
  std::sort(inner.begin(), inner.end());
  inner.erase(std::unique(inner.begin(), inner.end()), inner.end());
  std::vector<std::uint32_t> vmap;
  remove_loop(m, l, false, vmap);
  // 10 Gauss-Seidel sweeps of uniform Laplacian smoothing over the patch.
  for (int it = 0; it < 10; ++it)
    for (std::uint32_t old : inner) {
      const VertexID v{vmap[old]};
      if (!v.valid() || !m.vertex_in_use(v) || !m.out(v).valid()) continue;
      Vec3 s = Vec3::Zero();
      int n = 0;
      m.for_each_outgoing(v, [&](HalfEdgeID x) {
        s += m.pos(m.vert(x));
        ++n;
      });
      m.pos(v) = s / n;
    }
  return true;
}

std::size_t kill_degenerate_face_loops(Manifold& m, double thresh) {
  if (!(thresh >= 0) || !std::isfinite(thresh))
    throw InvalidArgument("kill_degenerate_face_loops: thresh must be finite and >= 0, got " +
                          std::to_string(thresh));
  compact(m);
  if (m.no_edges() == 0) return 0;
  const double limit = thresh * average_edge_length(m);
  std::vector<std::uint8_t> touched(m.no_allocated_vertices(), 0);
  std::size_t removed = 0;
  for (;;) {
    const std::vector<Loop> loops = find_loops(m);
    if (loops.empty()) break;
    std::size_t bi = 0;
    for (std::size_t i = 1; i < loops.size(); ++i)
      if (loops[i].min_len < loops[bi].min_len) bi = i;
    const Loop& l = loops[bi];
    if (!(l.min_len < limit)) break;
    bool allowed = true;
    for (HalfEdgeID h : l.rungs) {
      const VertexID a = m.source(h), b = m.vert(h);
      if ((m.valency(a) < 4 && m.valency(b) < 4) || touched[a.index()] || touched[b.index()]) {
        allowed = false;
        break;
      }
    }
    if (!allowed) break;  // GEL stops at the first loop it may not remove
    for (HalfEdgeID h : l.rungs) touched[m.source(h).index()] = touched[m.vert(h).index()] = 1;
    std::vector<std::uint32_t> vmap;
    remove_loop(m, l, true, vmap);
    std::vector<std::uint8_t> t2(m.no_allocated_vertices(), 0);
    for (std::size_t v = 0; v < vmap.size(); ++v)
      if (vmap[v] != kNone && touched[v]) t2[vmap[v]] = 1;
    touched.swap(t2);
    ++removed;
  }
  return removed;
}

}  // namespace hmesh
