// Gluing and orientation: stitch, merge_coincident_boundary_vertices,
// flip_orientation.
//
// Coincident boundary vertices are found with a uniform grid over their
// bounding box: the cell is at least rad (so every partner lies in one of the
// 27 cells around a vertex) and at least 2^-20 of the extent (so cell indices
// fit in 21 bits each and pack into one sortable 64-bit key). The points are
// sorted by key once; a query is 27 binary searches. No hash map per vertex.
#include "hmesh/stitch.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "loops.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace hmesh {
namespace {

constexpr std::uint32_t kNoCluster = 0xffffffffu;

bool vertex_on_hole(const Manifold& m, VertexID v) {
  const HalfEdgeID h = m.out(v);
  return h.valid() && !m.face(h).valid();
}

void check_rad(double rad, const char* fn) {
  if (!std::isfinite(rad) || rad < 0)
    throw InvalidArgument(std::string(fn) + ": rad must be finite and >= 0, got " +
                          std::to_string(rad));
}

/// Greedy clustering of `vs` (increasing ids): a vertex that is in no cluster
/// yet opens one and claims every unclaimed vertex within rad of it (GEL's
/// cluster_vertices, without its overwriting of earlier claims). Returns a
/// cluster id per allocated vertex (kNoCluster for vertices not in vs).
std::vector<std::uint32_t> cluster_vertices(const Manifold& m, const std::vector<VertexID>& vs,
                                            double rad, std::vector<std::uint32_t>* sizes) {
  std::vector<std::uint32_t> cid(m.no_allocated_vertices(), kNoCluster);
  if (vs.empty()) return cid;
  Vec3 lo = m.pos(vs[0]), hi = lo;
  for (VertexID v : vs) {
    lo = lo.cwiseMin(m.pos(v));
    hi = hi.cwiseMax(m.pos(v));
  }
  const double extent = (hi - lo).maxCoeff();
  const double cell =
      std::max({rad, extent * std::ldexp(1.0, -20), std::numeric_limits<double>::min()});
  constexpr std::int64_t kMaxCell = (std::int64_t{1} << 21) - 1;
  auto cell_of = [&](const Vec3& p) {
    std::array<std::int64_t, 3> c{};
    for (int k = 0; k < 3; ++k) {
      const double t = std::floor((p[k] - lo[k]) / cell);
      c[k] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::min(t, 4.0e6)), 0, kMaxCell);
    }
    return c;
  };
  auto key_of = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return (static_cast<std::uint64_t>(x) << 42) | (static_cast<std::uint64_t>(y) << 21) |
           static_cast<std::uint64_t>(z);
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;  // (cell key, vertex)
  keyed.reserve(vs.size());
  for (VertexID v : vs) {
    const auto c = cell_of(m.pos(v));
    keyed.emplace_back(key_of(c[0], c[1], c[2]), v.index());
  }
  std::sort(keyed.begin(), keyed.end());

  const double r2 = rad * rad;
  std::uint32_t next_cluster = 0;
  for (VertexID v : vs) {
    if (cid[v.index()] != kNoCluster) continue;
    const std::uint32_t c_id = next_cluster++;
    std::uint32_t n = 0;
    cid[v.index()] = c_id;
    ++n;
    const Vec3& p = m.pos(v);
    const auto c = cell_of(p);
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const std::int64_t x = c[0] + dx, y = c[1] + dy, z = c[2] + dz;
          if (x < 0 || y < 0 || z < 0 || x > kMaxCell || y > kMaxCell || z > kMaxCell) continue;
          const std::uint64_t key = key_of(x, y, z);
          auto it = std::lower_bound(keyed.begin(), keyed.end(),
                                     std::make_pair(key, std::uint32_t{0}));
          for (; it != keyed.end() && it->first == key; ++it) {
            const std::uint32_t u = it->second;
            if (cid[u] != kNoCluster) continue;
            if ((m.pos(VertexID{u}) - p).squaredNorm() <= r2) {
              cid[u] = c_id;
              ++n;
            }
          }
        }
    if (sizes) sizes->push_back(n);
  }
  return cid;
}

std::vector<VertexID> boundary_vertices(const Manifold& m) {
  std::vector<VertexID> vs;
  for (VertexID v : m.vertices())
    if (vertex_on_hole(m, v)) vs.push_back(v);
  return vs;
}

std::size_t count_boundary_halfedges(const Manifold& m) {
  std::size_t n = 0;
  for (HalfEdgeID h : m.halfedges())
    if (!m.face(h).valid()) ++n;
  return n;
}

/// GEL's Manifold::merge_boundary_vertices: join two boundary vertices that
/// each lie on exactly one hole into one vertex (on two holes). Refused if
/// they are neighbours, their one-rings share a vertex, or a face holds both.
bool merge_boundary_vertices(Manifold& m, VertexID v0, VertexID v1) {
  auto ring = [&](VertexID v) {
    std::vector<VertexID> r;
    m.for_each_outgoing(v, [&](HalfEdgeID h) { r.push_back(m.vert(h)); });
    std::sort(r.begin(), r.end());
    return r;
  };
  auto faces = [&](VertexID v) {
    std::vector<FaceID> r;
    m.for_each_outgoing(v, [&](HalfEdgeID h) {
      if (m.face(h).valid()) r.push_back(m.face(h));
    });
    std::sort(r.begin(), r.end());
    return r;
  };
  auto single_hole = [&](VertexID v, HalfEdgeID& hin, HalfEdgeID& hout) {
    int n = 0;
    m.for_each_outgoing(v, [&](HalfEdgeID h) {
      if (!m.face(h).valid()) {
        hout = h;
        ++n;
      }
    });
    if (n != 1) return false;
    hin = m.prev(hout);
    return true;
  };
  if (v0 == v1) return false;
  const auto r0 = ring(v0), r1 = ring(v1);
  if (std::binary_search(r0.begin(), r0.end(), v1)) return false;
  std::vector<VertexID> common;
  std::set_intersection(r0.begin(), r0.end(), r1.begin(), r1.end(), std::back_inserter(common));
  if (!common.empty()) return false;
  const auto f0 = faces(v0), f1 = faces(v1);
  std::vector<FaceID> fcommon;
  std::set_intersection(f0.begin(), f0.end(), f1.begin(), f1.end(), std::back_inserter(fcommon));
  if (!fcommon.empty()) return false;
  HalfEdgeID h0i, h0o, h1i, h1o;
  if (!single_hole(v0, h0i, h0o) || !single_hole(v1, h1i, h1o)) return false;

  std::vector<HalfEdgeID> incoming;
  m.for_each_outgoing(v1, [&](HalfEdgeID h) { incoming.push_back(Manifold::opp(h)); });
  for (HalfEdgeID h : incoming) m.set_vert(h, v0);
  m.link(h0i, h1o);
  m.link(h1i, h0o);
  m.set_out(v1, HalfEdgeID{});
  m.kill_vertex(v1);
  m.set_out(v0, h0o);
  return true;
}

}  // namespace

std::size_t stitch(Manifold& m, double rad) {
  check_rad(rad, "stitch");
  const std::vector<VertexID> bv = boundary_vertices(m);
  const std::vector<std::uint32_t> cid = cluster_vertices(m, bv, rad, nullptr);
  // A stitch can enable another one (a notch closes, a vertex gets a second
  // partner), so repeat while a pass makes progress; GEL does one pass.
  for (int pass = 0; pass < 8; ++pass) {
    // Boundary halfedges grouped by the cluster they leave from.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> by_cluster;
    for (HalfEdgeID h : m.halfedges())
      if (!m.face(h).valid()) by_cluster.emplace_back(cid[m.source(h).index()], h.index());
    std::sort(by_cluster.begin(), by_cluster.end());
    std::size_t stitched = 0, failed = 0;
    const auto nh = static_cast<std::uint32_t>(m.no_allocated_halfedges());
    for (std::uint32_t i = 0; i < nh; ++i) {
      const HalfEdgeID h0{i};
      if (!m.halfedge_in_use(h0) || m.face(h0).valid()) continue;
      const std::uint32_t c0 = cid[m.source(h0).index()], c1 = cid[m.vert(h0).index()];
      if (c0 == kNoCluster || c1 == kNoCluster || c0 == c1) continue;
      auto it = std::lower_bound(by_cluster.begin(), by_cluster.end(),
                                 std::make_pair(c1, std::uint32_t{0}));
      bool done = false;
      for (; it != by_cluster.end() && it->first == c1 && !done; ++it) {
        const HalfEdgeID h1{it->second};
        if (h1 == h0 || !m.halfedge_in_use(h1) || m.face(h1).valid()) continue;
        if (cid[m.source(h1).index()] != c1 || cid[m.vert(h1).index()] != c0) continue;
        done = m.stitch_boundary_edges(h0, h1);
      }
      if (done)
        ++stitched;
      else
        ++failed;
    }
    if (stitched == 0 || failed == 0) break;
  }
  return count_boundary_halfedges(m);
}

void merge_coincident_boundary_vertices(Manifold& m, double rad) {
  check_rad(rad, "merge_coincident_boundary_vertices");
  const std::vector<VertexID> bv = boundary_vertices(m);
  std::vector<std::uint32_t> sizes;
  const std::vector<std::uint32_t> cid = cluster_vertices(m, bv, rad, &sizes);
  // Pairs only: with three or more vertices in one spot the choice is
  // ambiguous and GEL skips them too.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> members;  // (cluster, vertex)
  for (VertexID v : bv)
    if (sizes[cid[v.index()]] == 2) members.emplace_back(cid[v.index()], v.index());
  std::sort(members.begin(), members.end());
  for (std::size_t i = 0; i + 1 < members.size(); i += 2) {
    const VertexID a{members[i].second}, b{members[i + 1].second};
    if (m.vertex_in_use(a) && m.vertex_in_use(b) && vertex_on_hole(m, a) && vertex_on_hole(m, b))
      merge_boundary_vertices(m, a, b);
  }
}

void flip_orientation(Manifold& m) {
  // Reverse every loop (holes too): next and prev swap, each halfedge points
  // to its old source, and out(v) becomes the old prev of out(v) (the old
  // incoming halfedge in front of it, which is a boundary one if out(v) was).
  // Ids stay as they are (GEL rebuilds the mesh instead); applying it twice
  // restores every array. Each link(h, p) writes next[h] and prev[p], distinct
  // slots for distinct h, so the loop runs in parallel without locks.
  const PodVector<std::uint32_t> old_prev = m.prev_array();
  const PodVector<std::uint32_t> old_vert = m.vert_array();
  const auto nh = static_cast<std::uint32_t>(m.no_allocated_halfedges());
  detail::for_range(nh, 4096, [&](const tbb::blocked_range<std::uint32_t>& r) {
    for (std::uint32_t i = r.begin(); i != r.end(); ++i) {
      const HalfEdgeID h{i};
      if (!m.halfedge_in_use(h)) continue;
      m.link(h, HalfEdgeID{old_prev[i]});
      m.set_vert(h, VertexID{old_vert[i ^ 1u]});
    }
  });
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  detail::for_range(nv, 4096, [&](const tbb::blocked_range<std::uint32_t>& r) {
    for (std::uint32_t i = r.begin(); i != r.end(); ++i) {
      const VertexID v{i};
      if (!m.vertex_in_use(v) || !m.out(v).valid()) continue;
      m.set_out(v, HalfEdgeID{old_prev[m.out(v).index()]});
    }
  });
}

}  // namespace hmesh
