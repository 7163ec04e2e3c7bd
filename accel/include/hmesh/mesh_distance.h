#pragma once
/// class MeshDistance (pygel3d MeshDistance): signed distance, inside test and
/// ray intersection against a fixed copy of a mesh, on Embree 3 BVHs.
///
/// Every array the queries need and the closest-point BVH are built once by
/// the constructor from a snapshot of the mesh; the triangle BVH for rays is
/// built from that snapshot by the first query that casts a ray (see
/// ray_inside_test and intersect). Later edits of the Manifold do not affect an
/// existing MeshDistance. Polygons are fan-triangulated internally (the user's
/// mesh is not changed). No Embree type appears in this header.
///
/// Thread safety: every const method may run concurrently from many threads.
/// Batch methods run in parallel with oneTBB; their results are the same for
/// any thread count (each answer depends on its own point only).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh {

class MeshDistance {
 public:
  /// Build the BVH over the live faces of m (faces of n > 3 sides become n - 2
  /// fan triangles around the face's first vertex). Positions are copied in
  /// double precision (for the exact distance) and in float (for Embree).
  /// @throws hmesh::InvalidArgument if m has no face, or a vertex of a face has
  ///         a non-finite coordinate or one beyond +-1e17 (Embree works in
  ///         float).
  /// Cost O(#halfedges) work plus Embree's BVH build over groups of 128
  /// triangles, in parallel; memory about 150 bytes per triangle. The first
  /// ray_inside_test or intersect call (or a signed_distance that needs a ray
  /// for its sign) also builds Embree's triangle BVH, once, thread-safely.
  explicit MeshDistance(const Manifold& m);
  ~MeshDistance();
  MeshDistance(MeshDistance&&) noexcept;
  MeshDistance& operator=(MeshDistance&&) noexcept;
  MeshDistance(const MeshDistance&) = delete;
  MeshDistance& operator=(const MeshDistance&) = delete;

  /// Signed distance from p to the surface: positive outside, negative inside.
  /// The closest triangle is found with Embree, then the distance to it is
  /// computed in double precision (the exact minimum over the triangles, not
  /// Embree's float estimate). The sign is that of (p - c) . N, where c is the
  /// closest point and N the angle-weighted pseudonormal of the feature holding
  /// c (face, edge or vertex; Bærentzen & Aanæs 2005). Where that product is
  /// zero or the pseudonormal vanishes (degenerate triangles), the sign comes
  /// from ray_inside_test(p). A point on the surface gives 0.
  /// Points farther than `upper` from the surface give +upper or -upper (the
  /// sign from ray_inside_test) without a full search (GEL ignores upper).
  /// Open meshes: the sign is the side of the closest feature's pseudonormal,
  /// as on closed ones; a boundary edge's pseudonormal is its one face's
  /// normal. It is well defined but "inside" means little there (see README).
  /// @param upper  > 0 (may be infinite)
  /// @throws hmesh::InvalidArgument on a non-finite coordinate of p or a
  ///         non-positive or NaN upper.
  /// Cost O(log #triangles) expected.
  double signed_distance(const Vec3& p, double upper = 1e30) const;

  /// The batch version: one answer per point, bit-identical to calling the
  /// single-point version on each. The points are visited along a Morton curve
  /// and each search starts with a tight radius from its predecessor's answer;
  /// runs of 16 consecutive points that lie close together compared with
  /// their distances share one Embree query (the bundles depend on the
  /// points' order only, never on the thread count).
  /// @throws hmesh::InvalidArgument naming the first point with a non-finite
  ///         coordinate (nothing is computed then), or on a bad upper.
  std::vector<double> signed_distance(std::span<const Vec3> pts, double upper = 1e30) const;
  /// The same over a flat array x0 y0 z0 x1 y1 z1 ... (an N x 3 row-major
  /// array, e.g. a NumPy array or Eigen matrix). @throws hmesh::InvalidArgument
  /// also if xyz.size() is not a multiple of 3.
  std::vector<double> signed_distance(std::span<const double> xyz, double upper = 1e30) const;

  /// 1 if p is inside, 0 if outside, by a majority vote over no_rays rays from
  /// p in fixed, well-spread directions (deterministic, unlike GEL's random
  /// positive-octant rays); each ray votes "inside" when it crosses the
  /// surface an odd number of times. A ray that hits a triangle within a
  /// small tolerance of its edge or vertex, or nearly parallel to it, is not
  /// counted and is replaced by the next direction of the fixed list (up to 64
  /// directions; if all are ambiguous, the ambiguous ones vote). A tie (even
  /// no_rays) counts as outside.
  /// On a closed mesh (every edge has two faces) the parity of the
  /// crossings is the same for every ray from p, so points away from the
  /// surface are answered from a grid of cells labelled by one ray vote per
  /// connected region (built on the first call, in O(#triangles + 96^3));
  /// the answers are those of the rays.
  /// @param no_rays  >= 1 (at most 64)
  /// @throws hmesh::InvalidArgument on a non-finite coordinate or bad no_rays.
  int ray_inside_test(const Vec3& p, int no_rays = 3) const;
  /// The batch version, with Embree ray packets (16 rays at a time) over the
  /// points in Morton order. Same answers as the single-point version except
  /// where packet and single-ray traversal round differently right at an
  /// edge (such rays are flagged ambiguous by both, so in practice never).
  std::vector<int> ray_inside_test(std::span<const Vec3> pts, int no_rays = 3) const;
  /// The same over a flat x y z array (see signed_distance).
  std::vector<int> ray_inside_test(std::span<const double> xyz, int no_rays = 3) const;

  /// Distance along the ray p0 + t * dir / |dir|, t > 0, to the first surface
  /// hit (either side of a triangle), or nothing on a miss. The hit triangle
  /// comes from Embree; t is then recomputed in double on that triangle's
  /// plane. Unlike GEL, dir need not have unit length and t is Euclidean.
  /// Origins far from the mesh are first moved along the ray to near its
  /// bounding sphere (in double), so they keep their precision in float.
  /// @throws hmesh::InvalidArgument on a non-finite p0 or dir, or dir == 0.
  std::optional<double> intersect(const Vec3& p0, const Vec3& dir) const;
  /// The batch version (Embree packets of 16 rays): origins and directions
  /// pairwise. @throws hmesh::InvalidArgument if the sizes differ, or naming
  /// the first bad ray (nothing is computed then).
  std::vector<std::optional<double>> intersect(std::span<const Vec3> p0,
                                               std::span<const Vec3> dir) const;

  /// Triangles in the scene (after fan triangulation).
  std::size_t no_triangles() const;
  /// Length of the diagonal of the mesh's bounding box.
  double bbox_diagonal() const;

  struct Impl;  // defined in accel/src; public only so the sources can name it

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hmesh
