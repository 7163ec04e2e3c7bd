// MeshDistance on Embree 3.
//
// Layout built once by the constructor (t = triangle, k = local edge/corner):
//   tri_[3t + k]   compact vertex index of corner k; edge k runs corner k -> k+1
//   pos_[v]        the vertex in double (exact distances and signs)
//   tn_[t]         unit normal of t (zero for a degenerate triangle)
//   nbr_[3t + k]   triangle across edge k (kNone on a boundary)
//   vn_[v]         angle-weighted vertex pseudonormal (not normalised)
// An edge's pseudonormal is tn_[t] + tn_[nbr]: both faces meet it at angle pi.
//
// Closest point: Embree's rtcPointQuery over groups of 16 clusters of 8
// triangles (a two-level hierarchy of oriented boxes below Embree's
// axis-aligned BVH), with a callback that bounds the group's clusters, files
// the ones that may hold the answer and shrinks the query radius; the exact
// distance in double is then computed on the filed clusters' triangles,
// nearest bound first. Embree culls with float boxes around float vertices,
// so the radius handed to it is padded by a few float ulps of the
// coordinates: every triangle whose double distance is within the current
// best is still visited. The answer is the minimum of (squared distance,
// triangle index), a total order, so it depends neither on traversal order
// nor on the initial radius as long as that radius is an upper bound;
// batches exploit this by seeding each search with the distance to the
// previous point's triangle along a Morton curve, which cuts the traversal
// to a few nodes, and by sharing one traversal among 16 consecutive points
// of that curve (Impl::search_bundle).
#include "hmesh/mesh_distance.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>
#include <embree3/rtcore.h>
#include <immintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include "hmesh/errors.h"
#include "huge_alloc.h"

namespace hmesh {
namespace {

using accel_detail::Buffer;
using accel_detail::fill_parallel;
using accel_detail::assign_hinted;
using accel_detail::reserve_hinted;
using accel_detail::resize_hinted;

constexpr std::uint32_t kNone = 0xffffffffu;
constexpr int kMaxRays = 64;
// A ray hit this close to a triangle's edge (in barycentric terms) or this
// close to parallel to it might be counted twice or missed: the ray is
// replaced by the next direction instead.
constexpr float kBaryEps = 1e-5f;
constexpr float kCosEps = 1e-5f;
// Triangles per cluster of the closest-point BVH (see Impl::Cluster).
constexpr std::uint32_t kClusterSize = 8;
// Clusters per group, the primitives of Embree's closest-point scene (see
// Impl::Group).
constexpr std::uint32_t kGroupSize = 16;
// Points per bundle of the batch signed distance: consecutive points of the
// Morton order share one Embree query (see Impl::search_bundle).
constexpr std::uint32_t kBundle = 16;
// A bundle whose points lie farther than this many times the smallest
// initial bound from their centre is searched point by point: its enclosing
// sphere would reach far more groups than the points need.
constexpr double kMaxSpread = 1.0;
// Mesh coordinates and ray origins must stay well inside Embree's float
// range (it asserts |x| < 1.8e18).
constexpr double kMaxCoord = 1e17;

// ------------------------------------------------------------ Embree device
void embree_error(void*, RTCError code, const char* str) {
  // Errors are also polled with rtcGetDeviceError after each call that can
  // fail; nothing to do here but keep Embree from printing.
  (void)code;
  (void)str;
}

RTCDevice device() {
  static RTCDevice dev = [] {
    RTCDevice d = rtcNewDevice(nullptr);
    if (!d) throw std::runtime_error("MeshDistance: cannot create an Embree device");
    rtcSetDeviceErrorFunction(d, embree_error, nullptr);
    return d;
  }();
  return dev;
}

void check_embree(const char* what) {
  const RTCError e = rtcGetDeviceError(device());
  if (e != RTC_ERROR_NONE)
    throw std::runtime_error(std::string("MeshDistance: Embree failed in ") + what + " (error " +
                             std::to_string(static_cast<int>(e)) + ")");
}

// ------------------------------------------------------------ geometry
// Features of a triangle holding the closest point.
enum Feature : std::uint8_t { kFace = 0, kVert0 = 1, kVert1 = 2, kVert2 = 3, kEdge0 = 4, kEdge1 = 5, kEdge2 = 6 };

struct Closest {
  Vec3 c;
  double d2;
  Feature f;
};

// Closest point on segment a-b; feature codes for "a", "b", "inside".
inline Closest closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b, Feature fa, Feature fb,
                                  Feature fe) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double s = l2 > 0 ? (p - a).dot(ab) / l2 : 0.0;
  Closest r;
  if (s <= 0) {
    r.c = a;
    r.f = fa;
  } else if (s >= 1) {
    r.c = b;
    r.f = fb;
  } else {
    r.c = a + s * ab;
    r.f = fe;
  }
  r.d2 = (p - r.c).squaredNorm();
  return r;
}

// Closest point on triangle abc by the Voronoi regions of its features
// (Ericson, Real-Time Collision Detection, 5.1.5), in double. A degenerate
// triangle (no interior) falls back to its three edges.
inline Closest closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {a, ap.squaredNorm(), kVert0};
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {b, bp.squaredNorm(), kVert1};
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {c, cp.squaredNorm(), kVert2};
  const double vc = d1 * d4 - d3 * d2;
  const double vb = d5 * d2 - d1 * d6;
  const double va = d3 * d6 - d5 * d4;
  const double sum = va + vb + vc;
  if (!(sum > 0) || !std::isfinite(sum)) {
    // Degenerate (collinear) triangle: the nearest of its edges.
    Closest r = closest_on_segment(p, a, b, kVert0, kVert1, kEdge0);
    Closest s = closest_on_segment(p, b, c, kVert1, kVert2, kEdge1);
    if (s.d2 < r.d2) r = s;
    s = closest_on_segment(p, c, a, kVert2, kVert0, kEdge2);
    if (s.d2 < r.d2) r = s;
    return r;
  }
  Closest r;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    r.c = a + v * ab;
    r.f = kEdge0;
  } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    r.c = a + w * ac;
    r.f = kEdge2;
  } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    r.c = b + w * (c - b);
    r.f = kEdge1;
  } else {
    const double v = vb / sum, w = vc / sum;
    r.c = a + v * ab + w * ac;
    r.f = kFace;
  }
  r.d2 = (p - r.c).squaredNorm();
  return r;
}

// Interior angle at corner a of triangle abc (0 if an edge is degenerate).
inline double corner_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = b - a, v = c - a;
  const double s = u.cross(v).norm(), d = u.dot(v);
  if (s == 0 && d == 0) return 0.0;
  return std::atan2(s, d);
}

// Fixed ray directions for the inside test: the R2 low-discrepancy sequence
// (Roberts 2018) mapped to the sphere by equal-area (z, phi), so that every
// prefix of the list is spread over the sphere; never axis-aligned.
const std::array<Vec3, kMaxRays>& ray_directions() {
  static const std::array<Vec3, kMaxRays> dirs = [] {
    std::array<Vec3, kMaxRays> d;
    const double g = 1.32471795724474602596;  // plastic number
    const double a1 = 1.0 / g, a2 = 1.0 / (g * g);
    for (int i = 0; i < kMaxRays; ++i) {
      const double u = std::fmod(0.5 + a1 * (i + 1), 1.0), v = std::fmod(0.5 + a2 * (i + 1), 1.0);
      const double z = 2 * u - 1, r = std::sqrt(std::max(0.0, 1 - z * z));
      const double phi = 2 * std::numbers::pi * v;
      d[static_cast<std::size_t>(i)] = Vec3(r * std::cos(phi), r * std::sin(phi), z).normalized();
    }
    return d;
  }();
  return dirs;
}

// Morton order of the points (10 bits per axis over their bounding box),
// by a two-pass LSD radix sort: O(n), deterministic.
std::vector<std::uint32_t> morton_order(std::span<const Vec3> pts) {
  const std::size_t n = pts.size();
  std::vector<std::uint32_t> order;
  resize_hinted(order, n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  if (n < 64) return order;
  Vec3 lo = pts[0], hi = pts[0];
  for (const Vec3& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(1e-300));
  auto spread = [](std::uint32_t x) {  // 10 bits -> every third bit
    x &= 0x3ffu;
    x = (x | (x << 16)) & 0x030000ffu;
    x = (x | (x << 8)) & 0x0300f00fu;
    x = (x | (x << 4)) & 0x030c30c3u;
    x = (x | (x << 2)) & 0x09249249u;
    return x;
  };
  std::vector<std::uint32_t> code;
  resize_hinted(code, n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Vec3 s = ((pts[i] - lo).cwiseQuotient(ext) * 1023.0).cwiseMax(0.0).cwiseMin(1023.0);
      code[i] = spread(static_cast<std::uint32_t>(s.x())) | (spread(static_cast<std::uint32_t>(s.y())) << 1) |
                (spread(static_cast<std::uint32_t>(s.z())) << 2);
    }
  });
  std::vector<std::uint32_t> tmp;
  resize_hinted(tmp, n);
  std::vector<std::uint32_t> count(1u << 15);
  for (int pass = 0; pass < 2; ++pass) {
    const int shift = 15 * pass;
    std::fill(count.begin(), count.end(), 0u);
    for (std::size_t i = 0; i < n; ++i) ++count[(code[order[i]] >> shift) & 0x7fffu];
    std::uint32_t sum = 0;
    for (auto& c : count) {
      const std::uint32_t t = c;
      c = sum;
      sum += t;
    }
    for (std::size_t i = 0; i < n; ++i) tmp[count[(code[order[i]] >> shift) & 0x7fffu]++] = order[i];
    order.swap(tmp);
  }
  return order;
}

bool finite(const Vec3& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

void check_points(const char* fn, std::span<const Vec3> pts) {
  const std::size_t n = pts.size();
  const std::size_t bad = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 65536), n,
      [&](const auto& r, std::size_t b) {
        for (std::size_t i = r.begin(); i != r.end() && i < b; ++i)
          if (!finite(pts[i])) return i;
        return b;
      },
      [](std::size_t a, std::size_t b) { return std::min(a, b); });
  if (bad < n)
    throw InvalidArgument(std::string("MeshDistance::") + fn + ": point " + std::to_string(bad) +
                          " has a non-finite coordinate");
}

std::span<const Vec3> as_points(const char* fn, std::span<const double> xyz) {
  if (xyz.size() % 3 != 0)
    throw InvalidArgument(std::string("MeshDistance::") + fn + ": the flat point array has " +
                          std::to_string(xyz.size()) + " values, not a multiple of 3");
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  return {reinterpret_cast<const Vec3*>(xyz.data()), xyz.size() / 3};
}

void check_upper(double upper) {
  if (!(upper > 0))
    throw InvalidArgument("MeshDistance::signed_distance: upper must be > 0, got " + std::to_string(upper));
}

void check_rays(int no_rays) {
  if (no_rays < 1 || no_rays > kMaxRays)
    throw InvalidArgument("MeshDistance::ray_inside_test: no_rays must be in [1, " + std::to_string(kMaxRays) +
                          "], got " + std::to_string(no_rays));
}

// Per-ray crossing counter filled by the context filter.
struct RayCount {
  std::uint32_t hits = 0;
  std::uint32_t ambiguous = 0;
};

struct CountContext {
  RTCIntersectContext ctx;  // first member: Embree hands back this pointer
  RayCount* counts;
};

// Context filter for the inside test: record every hit, reject it so that
// traversal goes on, and flag hits too near an edge or too oblique to trust.
void count_filter(const RTCFilterFunctionNArguments* a) {
  const auto* cc = reinterpret_cast<const CountContext*>(a->context);
  for (unsigned i = 0; i < a->N; ++i) {
    if (a->valid[i] == 0) continue;
    RayCount& rc = cc->counts[RTCRayN_id(a->ray, a->N, i)];
    const float u = RTCHitN_u(a->hit, a->N, i), v = RTCHitN_v(a->hit, a->N, i), w = 1.0f - u - v;
    const float nx = RTCHitN_Ng_x(a->hit, a->N, i), ny = RTCHitN_Ng_y(a->hit, a->N, i),
                nz = RTCHitN_Ng_z(a->hit, a->N, i);
    const float dx = RTCRayN_dir_x(a->ray, a->N, i), dy = RTCRayN_dir_y(a->ray, a->N, i),
                dz = RTCRayN_dir_z(a->ray, a->N, i);
    const float nn = std::sqrt(nx * nx + ny * ny + nz * nz);
    const float cosine = std::fabs(nx * dx + ny * dy + nz * dz);  // |dir| == 1
    if (std::min(u, std::min(v, w)) < kBaryEps || !(cosine >= kCosEps * nn)) rc.ambiguous = 1;
    ++rc.hits;
    a->valid[i] = 0;
  }
}

void init_ray16(RTCRayHit16& rh, int lane, const Vec3& o, const Vec3& d, unsigned id) {
  rh.ray.org_x[lane] = static_cast<float>(o.x());
  rh.ray.org_y[lane] = static_cast<float>(o.y());
  rh.ray.org_z[lane] = static_cast<float>(o.z());
  rh.ray.dir_x[lane] = static_cast<float>(d.x());
  rh.ray.dir_y[lane] = static_cast<float>(d.y());
  rh.ray.dir_z[lane] = static_cast<float>(d.z());
  rh.ray.tnear[lane] = 0.0f;
  rh.ray.tfar[lane] = std::numeric_limits<float>::infinity();
  rh.ray.time[lane] = 0.0f;
  rh.ray.mask[lane] = 0xffffffffu;
  rh.ray.id[lane] = id;
  rh.ray.flags[lane] = 0;
  rh.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID[lane] = RTC_INVALID_GEOMETRY_ID;
}

void init_ray1(RTCRayHit& rh, const Vec3& o, const Vec3& d, unsigned id) {
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = id;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
}

void group_bounds(const RTCBoundsFunctionArguments* a) {
  *a->bounds_o = static_cast<const RTCBounds*>(a->geometryUserPtr)[a->primID];
}
// The group scene only answers point queries.
void no_intersect(const RTCIntersectFunctionNArguments*) {}
void no_occluded(const RTCOccludedFunctionNArguments*) {}

// Fields of a cluster's float block (see MeshDistance::Impl::Block): per
// triangle the corner a, the edges e0 = b - a and e1 = c - a, the vectors
// m1 = (e1 x n) / |n|^2 and m0 = (n x e0) / |n|^2 (n = e0 x e1) whose dot
// products with p - a are the barycentrics of p's projection, the unit
// normal, "one" (1, or -1 where the triangle has no usable interior, so
// the projection never counts as inside) and the inverse squared lengths
// of the three edges.
enum Lane {
  kAx, kAy, kAz, kE0x, kE0y, kE0z, kE1x, kE1y, kE1z, kM0x, kM0y, kM0z, kM1x, kM1y, kM1z,
  kNx, kNy, kNz, kOne, kIl0, kIl1, kIl2, kLanes
};

// Squared distances from p' (relative to the cluster origin) to the
// cluster's triangles, in float, branch-free so that it vectorises (this
// file is compiled with -fno-trapping-math, which lets GCC turn the
// comparisons into masks): the plane distance if the projection on the
// plane falls inside, else the nearest edge. Compiled twice (see the
// wrappers below): for AVX2 with FMA (8 lanes at a time) and for any x86-64.
[[gnu::always_inline]] inline void block_dist2_body(const float (&f)[kLanes][kClusterSize], float px, float py,
                                                    float pz, float* out) {
#pragma GCC ivdep
  for (std::uint32_t i = 0; i < kClusterSize; ++i) {
    const float wx = px - f[kAx][i], wy = py - f[kAy][i], wz = pz - f[kAz][i];
    const float e0x = f[kE0x][i], e0y = f[kE0y][i], e0z = f[kE0z][i];
    const float e1x = f[kE1x][i], e1y = f[kE1y][i], e1z = f[kE1z][i];
    const float beta = wx * f[kM1x][i] + wy * f[kM1y][i] + wz * f[kM1z][i];
    const float gamma = wx * f[kM0x][i] + wy * f[kM0y][i] + wz * f[kM0z][i];
    const float h = wx * f[kNx][i] + wy * f[kNy][i] + wz * f[kNz][i];
    const float mi = std::min(std::min(beta, gamma), f[kOne][i] - beta - gamma);
    // edges a-b, a-c, b-c
    float t0 = (wx * e0x + wy * e0y + wz * e0z) * f[kIl0][i];
    t0 = std::min(std::max(t0, 0.0f), 1.0f);
    const float d0x = wx - t0 * e0x, d0y = wy - t0 * e0y, d0z = wz - t0 * e0z;
    float t1 = (wx * e1x + wy * e1y + wz * e1z) * f[kIl1][i];
    t1 = std::min(std::max(t1, 0.0f), 1.0f);
    const float d1x = wx - t1 * e1x, d1y = wy - t1 * e1y, d1z = wz - t1 * e1z;
    const float bx = wx - e0x, by = wy - e0y, bz = wz - e0z;
    const float e2x = e1x - e0x, e2y = e1y - e0y, e2z = e1z - e0z;
    float t2 = (bx * e2x + by * e2y + bz * e2z) * f[kIl2][i];
    t2 = std::min(std::max(t2, 0.0f), 1.0f);
    const float d2x = bx - t2 * e2x, d2y = by - t2 * e2y, d2z = bz - t2 * e2z;
    const float s0 = d0x * d0x + d0y * d0y + d0z * d0z;
    const float s1 = d1x * d1x + d1y * d1y + d1z * d1z;
    const float s2 = d2x * d2x + d2y * d2y + d2z * d2z;
    const float se = std::min(std::min(s0, s1), s2);
    out[i] = mi >= 0.0f ? h * h : se;
  }
}

// Fields of a group's float block of oriented cluster boxes (see
// MeshDistance::Impl::GroupBlock): the box centre relative to the group
// origin, the three unit axes and the three half extents.
enum ObbLane { kOx, kOy, kOz, kU0x, kU0y, kU0z, kU1x, kU1y, kU1z, kU2x, kU2y, kU2z, kH0, kH1, kH2, kObbLanes };

// Squared distances from p' (relative to the group origin) to the oriented
// boxes of a group's clusters, in float and branch-free (as
// block_dist2_lanes): the per-axis excess of |(p' - centre) . axis| over the
// half extent. The caller allows for the rounding.
[[gnu::always_inline]] inline void group_lb2_body(const float (&f)[kObbLanes][kGroupSize], float px, float py,
                                                  float pz, float* out) {
#pragma GCC ivdep
  for (std::uint32_t i = 0; i < kGroupSize; ++i) {
    const float qx = px - f[kOx][i], qy = py - f[kOy][i], qz = pz - f[kOz][i];
    const float x0 = qx * f[kU0x][i] + qy * f[kU0y][i] + qz * f[kU0z][i];
    const float x1 = qx * f[kU1x][i] + qy * f[kU1y][i] + qz * f[kU1z][i];
    const float x2 = qx * f[kU2x][i] + qy * f[kU2y][i] + qz * f[kU2z][i];
    const float e0 = std::max(std::fabs(x0) - f[kH0][i], 0.0f);
    const float e1 = std::max(std::fabs(x1) - f[kH1][i], 0.0f);
    const float e2 = std::max(std::fabs(x2) - f[kH2][i], 0.0f);
    out[i] = e0 * e0 + e1 * e1 + e2 * e2;
  }
}

// A group's oriented box in float, relative to the centre of the mesh's
// bounding box: centre c, unit axes u[k], half extents h[k] (rounded up).
// One cache line, read once per bundle.
struct alignas(64) GroupObb {
  float c[3];
  float u[3][3];
  float h[3];
  float unused;
};

// Squared distances from kBundle points (relative to the mesh's centre, one
// coordinate array each) to one group's oriented box, in float and
// branch-free (as group_lb2_lanes, across points instead of boxes). The
// caller allows for the rounding.
[[gnu::always_inline]] inline void bundle_lb2_body(const GroupObb& g, const float* px, const float* py,
                                                   const float* pz, float* out) {
#pragma GCC ivdep
  for (std::uint32_t i = 0; i < kBundle; ++i) {
    const float qx = px[i] - g.c[0], qy = py[i] - g.c[1], qz = pz[i] - g.c[2];
    const float x0 = qx * g.u[0][0] + qy * g.u[0][1] + qz * g.u[0][2];
    const float x1 = qx * g.u[1][0] + qy * g.u[1][1] + qz * g.u[1][2];
    const float x2 = qx * g.u[2][0] + qy * g.u[2][1] + qz * g.u[2][2];
    const float e0 = std::max(std::fabs(x0) - g.h[0], 0.0f);
    const float e1 = std::max(std::fabs(x1) - g.h[1], 0.0f);
    const float e2 = std::max(std::fabs(x2) - g.h[2], 0.0f);
    out[i] = e0 * e0 + e1 * e1 + e2 * e2;
  }
}

// The float passes above, compiled for AVX2 with FMA (contracted: their
// rounding stays far inside the margins the callers allow) and for any
// x86-64, chosen by one predictable branch on what the processor supports.
// The exact double-precision tests live elsewhere and are never contracted
// into FMAs, so the answers do not depend on the processor.
const bool kAvx2Fma = [] {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}();

#pragma GCC push_options
#pragma GCC optimize("fp-contract=fast")
// block_dist2_body written out in AVX2 (8 lanes = one register): GCC turns
// the body's std::min/max into compares and blends, not vminps/vmaxps.
// The same formulas; min/max and the blend differ from the body only on
// NaN, which no finite input of the callers produces.
__attribute__((target("avx2,fma"))) void block_dist2_fma(const float (&f)[kLanes][kClusterSize], float px, float py,
                                                          float pz, float* out) {
  static_assert(kClusterSize == 8);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 wx = _mm256_set1_ps(px) - _mm256_loadu_ps(f[kAx]);
  const __m256 wy = _mm256_set1_ps(py) - _mm256_loadu_ps(f[kAy]);
  const __m256 wz = _mm256_set1_ps(pz) - _mm256_loadu_ps(f[kAz]);
  const __m256 e0x = _mm256_loadu_ps(f[kE0x]), e0y = _mm256_loadu_ps(f[kE0y]), e0z = _mm256_loadu_ps(f[kE0z]);
  const __m256 e1x = _mm256_loadu_ps(f[kE1x]), e1y = _mm256_loadu_ps(f[kE1y]), e1z = _mm256_loadu_ps(f[kE1z]);
  const __m256 beta = wx * _mm256_loadu_ps(f[kM1x]) + wy * _mm256_loadu_ps(f[kM1y]) + wz * _mm256_loadu_ps(f[kM1z]);
  const __m256 gamma = wx * _mm256_loadu_ps(f[kM0x]) + wy * _mm256_loadu_ps(f[kM0y]) + wz * _mm256_loadu_ps(f[kM0z]);
  const __m256 h = wx * _mm256_loadu_ps(f[kNx]) + wy * _mm256_loadu_ps(f[kNy]) + wz * _mm256_loadu_ps(f[kNz]);
  const __m256 mi = _mm256_min_ps(_mm256_min_ps(beta, gamma), _mm256_loadu_ps(f[kOne]) - beta - gamma);
  __m256 t0 = (wx * e0x + wy * e0y + wz * e0z) * _mm256_loadu_ps(f[kIl0]);
  t0 = _mm256_min_ps(_mm256_max_ps(t0, zero), one);
  const __m256 d0x = wx - t0 * e0x, d0y = wy - t0 * e0y, d0z = wz - t0 * e0z;
  __m256 t1 = (wx * e1x + wy * e1y + wz * e1z) * _mm256_loadu_ps(f[kIl1]);
  t1 = _mm256_min_ps(_mm256_max_ps(t1, zero), one);
  const __m256 d1x = wx - t1 * e1x, d1y = wy - t1 * e1y, d1z = wz - t1 * e1z;
  const __m256 bx = wx - e0x, by = wy - e0y, bz = wz - e0z;
  const __m256 e2x = e1x - e0x, e2y = e1y - e0y, e2z = e1z - e0z;
  __m256 t2 = (bx * e2x + by * e2y + bz * e2z) * _mm256_loadu_ps(f[kIl2]);
  t2 = _mm256_min_ps(_mm256_max_ps(t2, zero), one);
  const __m256 d2x = bx - t2 * e2x, d2y = by - t2 * e2y, d2z = bz - t2 * e2z;
  const __m256 s0 = d0x * d0x + d0y * d0y + d0z * d0z;
  const __m256 s1 = d1x * d1x + d1y * d1y + d1z * d1z;
  const __m256 s2 = d2x * d2x + d2y * d2y + d2z * d2z;
  const __m256 se = _mm256_min_ps(_mm256_min_ps(s0, s1), s2);
  _mm256_storeu_ps(out, _mm256_blendv_ps(se, h * h, _mm256_cmp_ps(mi, zero, _CMP_GE_OQ)));
}
// The lanes of out[0..n) at or below thr (one threshold, or one per lane)
// as a bit mask: vector compares instead of a branch or shift per lane.
__attribute__((target("avx2,fma"))) inline std::uint32_t le_mask8_avx2(const float* out, __m256 thr) {
  return static_cast<std::uint32_t>(_mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(out), thr, _CMP_LE_OQ)));
}
inline std::uint32_t le_mask4_sse(const float* out, __m128 thr) {
  return static_cast<std::uint32_t>(_mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(out), thr)));
}
__attribute__((target("avx2,fma"))) std::uint32_t group_lb2_fma(const float (&f)[kObbLanes][kGroupSize], float px,
                                                                 float py, float pz, float thr, float* out) {
  group_lb2_body(f, px, py, pz, out);
  static_assert(kGroupSize == 16);
  const __m256 t = _mm256_set1_ps(thr);
  return le_mask8_avx2(out, t) | le_mask8_avx2(out + 8, t) << 8;
}
__attribute__((target("avx2,fma"))) std::uint32_t bundle_lb2_fma(const GroupObb& g, const float* px, const float* py,
                                                                  const float* pz, const float* thr, float* out) {
  bundle_lb2_body(g, px, py, pz, out);
  static_assert(kBundle == 16);
  return le_mask8_avx2(out, _mm256_loadu_ps(thr)) | le_mask8_avx2(out + 8, _mm256_loadu_ps(thr + 8)) << 8;
}
#pragma GCC pop_options
void block_dist2_base(const float (&f)[kLanes][kClusterSize], float px, float py, float pz, float* out) {
  block_dist2_body(f, px, py, pz, out);
}
std::uint32_t group_lb2_base(const float (&f)[kObbLanes][kGroupSize], float px, float py, float pz, float thr,
                             float* out) {
  group_lb2_body(f, px, py, pz, out);
  const __m128 t = _mm_set1_ps(thr);
  std::uint32_t mask = 0;
  for (std::uint32_t i = 0; i < kGroupSize; i += 4) mask |= le_mask4_sse(out + i, t) << i;
  return mask;
}
std::uint32_t bundle_lb2_base(const GroupObb& g, const float* px, const float* py, const float* pz, const float* thr,
                              float* out) {
  bundle_lb2_body(g, px, py, pz, out);
  std::uint32_t mask = 0;
  for (std::uint32_t i = 0; i < kBundle; i += 4) mask |= le_mask4_sse(out + i, _mm_loadu_ps(thr + i)) << i;
  return mask;
}
inline void block_dist2_lanes(const float (&f)[kLanes][kClusterSize], float px, float py, float pz, float* out) {
  if (kAvx2Fma) block_dist2_fma(f, px, py, pz, out);
  else block_dist2_base(f, px, py, pz, out);
}
// The squared bounds in out and the mask of the lanes at or below thr.
inline std::uint32_t group_lb2_lanes(const float (&f)[kObbLanes][kGroupSize], float px, float py, float pz, float thr,
                                     float* out) {
  return kAvx2Fma ? group_lb2_fma(f, px, py, pz, thr, out) : group_lb2_base(f, px, py, pz, thr, out);
}
inline std::uint32_t bundle_lb2_lanes(const GroupObb& g, const float* px, const float* py, const float* pz,
                                      const float* thr, float* out) {
  return kAvx2Fma ? bundle_lb2_fma(g, px, py, pz, thr, out) : bundle_lb2_base(g, px, py, pz, thr, out);
}

// Embree callback of a bundle's query: collect every group whose box
// reaches the sphere; the radius stays.
bool collect_cb(RTCPointQueryFunctionArguments* args) {
  static_cast<std::vector<std::uint32_t>*>(args->userPtr)->push_back(args->primID);
  return false;
}

}  // namespace

// ------------------------------------------------------------ Impl
struct MeshDistance::Impl {
  std::vector<std::uint32_t> tri_;  // 3 per triangle, plus padding for Embree's SSE loads
  std::vector<Vec3> pos_, tn_, vn_;
  std::vector<std::uint32_t> nbr_;
  std::size_t nt_ = 0;
  double max_abs_ = 0, diag_ = 0;
  Vec3 lo_, hi_;  // bounding box of the triangles

  // A point outside the bounding box is outside: no ray needed (this also
  // keeps far points, which Embree's float rays cannot start from, away).
  bool outside_box(const Vec3& p) const {
    return (p.array() < lo_.array()).any() || (p.array() > hi_.array()).any();
  }
  RTCScene cscene_ = nullptr;  // the groups of clusters, for closest points
  // The triangles, for rays: built on the first query that casts one
  // (ray_inside_test, intersect, the rare sign fallback of signed_distance),
  // so signed distances alone never pay for this BVH.
  mutable std::once_flag ray_once_;
  mutable RTCScene scene_ = nullptr;

  // Run f once per flag, isolated: a TBB thread waiting inside f's parallel
  // loops must not pick up another task of the caller's loop that would
  // wait on the same flag.
  template <class F>
  static void once_isolated(std::once_flag& flag, F&& f) {
    std::call_once(flag, [&] { tbb::this_task_arena::isolate([&] { f(); }); });
  }

  void build_ray_scene() const {
    // Float vertices in an Embree-owned (padded) buffer, our index array
    // shared. ROBUST avoids traversal shortcuts that lose hits.
    RTCDevice dev = device();
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (!g) check_embree("rtcNewGeometry");
    const std::size_t nv = pos_.size();
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
    if (!vb) {
      rtcReleaseGeometry(g);
      check_embree("rtcSetNewGeometryBuffer");
      throw std::runtime_error("MeshDistance: Embree could not allocate the vertex buffer");
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 16384), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i)
        for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(pos_[i][k]);
    });
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, tri_.data(), 0,
                               3 * sizeof(std::uint32_t), nt_);
    rtcCommitGeometry(g);
    RTCScene sc = rtcNewScene(dev);
    rtcSetSceneFlags(sc, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    rtcSetSceneBuildQuality(sc, RTC_BUILD_QUALITY_MEDIUM);
    rtcAttachGeometry(sc, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(sc);
    if (rtcGetDeviceError(dev) != RTC_ERROR_NONE) {
      rtcReleaseScene(sc);
      check_embree("rtcCommitScene");
    }
    scene_ = sc;
  }

  // The ray scene, built on first use (thread-safe).
  RTCScene rays() const {
    once_isolated(ray_once_, [this] { build_ray_scene(); });
    return scene_;
  }

  // A run of kClusterSize consecutive triangles (consecutive along a Morton
  // curve of their centroids, so spatially compact) with an oriented box:
  // axes ax (ax[2] along the cluster's mean normal, so the box is thin
  // across the surface) and extents [lo, hi] of its vertices on each axis.
  // The distance to that box is a lower bound on the distance to any of its
  // triangles, far tighter than Embree's axis-aligned box for nearly flat
  // patches: this is what keeps far queries from testing hundreds of
  // triangles that are all nearly as close as the nearest one.
  struct Cluster {
    Vec3 ax[3];
    double lo[3], hi[3];
    std::uint32_t begin, end;
  };
  std::vector<Cluster> cl_;
  // Per cluster, its triangles relative to its group's origin in float,
  // field-major over kClusterSize lanes (see Lane): the cheap, vectorisable
  // first pass of the exact test.
  struct alignas(64) Block {
    float f[kLanes][kClusterSize];
  };
  std::vector<Block> blk_;

  // A run of kGroupSize consecutive clusters: the primitives of Embree's
  // closest-point scene. With 16x fewer, 4x wider primitives, Embree's
  // axis-aligned boxes reach a far query's sphere about 4x less often; the
  // group's own oriented box (same construction as a cluster's) rejects
  // most of those hits, and the survivors bound all their clusters' oriented
  // boxes at once in float (group_lb2_lanes over a GroupBlock).
  struct Group {
    Vec3 ax[3];
    double lo[3], hi[3];
    Vec3 org;    // origin of the float block, the centre of the box
    double rad;  // radius of the group about org
    std::uint32_t begin, end;  // clusters
  };
  std::vector<Group> grp_;
  struct alignas(64) GroupBlock {
    float f[kObbLanes][kGroupSize];
  };
  std::vector<GroupBlock> gblk_;
  // The groups' oriented boxes in float about ctr_, for bundles.
  Vec3 ctr_;
  std::vector<GroupObb> gobb_;

  ~Impl() {
    if (scene_) rtcReleaseScene(scene_);
    if (cscene_) rtcReleaseScene(cscene_);
  }

  // A lower bound on the squared distance from p to an oriented box, in
  // double: each axis's excess less the rounding of the projection
  // (err, from the size of p and of the mesh's coordinates), so that it
  // stays a bound for points far from the mesh, where the rounding of
  // ax . p reaches the size of the box.
  template <class Box>
  double box_lb2(const Box& c, const Vec3& p) const {
    const double err = 0x1p-48 * (p.cwiseAbs().sum() + 3 * max_abs_);
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double x = c.ax[k].dot(p);
      double e = x < c.lo[k] ? c.lo[k] - x : (x > c.hi[k] ? x - c.hi[k] : 0.0);
      e = std::max(0.0, e - err);
      s += e * e;
    }
    return s;
  }

  // Search state of one point query, handed to the Embree callback.
  static constexpr int kMaxCandidates = 128;
  struct Candidate {
    double lb2;  // squared lower bound from the oriented box
    std::uint32_t cluster;
    std::uint32_t slot;  // its float pass: Query::cand_d2f[slot]
  };
  struct Query {
    const Impl* impl;
    Vec3 p;
    double best_d2;  // exact: the best triangle so far
    double ub2;      // <= best_d2: also the nearest cluster vertex seen
    std::uint32_t best;
    Feature feature;
    Vec3 c;
    float slack;
    // The error bound of every float pass of this query (oriented boxes and
    // triangles, relative to a group's origin or to ctr_), and the float
    // threshold (sqrt(ub2) + margin)^2 rounded up: a float squared distance
    // beyond it is beyond ub2. Kept in step with ub2 by set_ub2.
    double margin;
    float thr;
    int n_cand;
    Candidate cand[kMaxCandidates];
    float cand_d2f[kMaxCandidates][kClusterSize];
  };

  // Keep triangle t (c: its closest point to q.p) if it is nearer than q's
  // best, or as near with a smaller id (the order-independent answer: the
  // minimum of (distance, triangle)). Returns whether it was kept.
  static bool offer(Query& q, std::uint32_t t, const Closest& c) {
    if (!(c.d2 < q.best_d2 || (c.d2 == q.best_d2 && (q.best == kNone || t < q.best)))) return false;
    q.best_d2 = c.d2;
    q.best = t;
    q.feature = c.f;
    q.c = c.c;
    return true;
  }

  static void set_ub2(Query& q, double ub2) {
    q.ub2 = ub2;
    const double t = std::sqrt(ub2) + q.margin;
    q.thr = static_cast<float>(t * t * (1 + 0x1p-20));
  }

  static void block_dist2(const Block& B, float px, float py, float pz, float* out) {
    block_dist2_lanes(B.f, px, py, pz, out);
  }

  // Test the triangles of cluster ci: the float pass above, then the exact
  // double test on those within the best distance plus the float pass's
  // error bound (a generous 2^-16 of the local coordinates' magnitude).
  void test_cluster(Query& q, std::uint32_t ci) const {
    const Group& g = grp_[ci / kGroupSize];
    const Vec3 pl = q.p - g.org;
    alignas(64) float d2f[kClusterSize];
    block_dist2(blk_[ci], static_cast<float>(pl.x()), static_cast<float>(pl.y()), static_cast<float>(pl.z()), d2f);
    test_cluster(q, ci, d2f);
  }
  // The same with the float pass already done (d2f: its squared distances,
  // from p - the group's origin rounded to float, as above).
  void test_cluster(Query& q, std::uint32_t ci, const float* d2f) const {
    const Cluster& cl = cl_[ci];
    const Group& g = grp_[ci / kGroupSize];
    const Vec3 pl = q.p - g.org;
    const double margin = (pl.norm() + 2 * g.rad) * 0x1p-16;
    double lim = std::sqrt(q.best_d2) + margin, lim2 = lim * lim;
    for (std::uint32_t i = 0; i < cl.end - cl.begin; ++i) {
      if (static_cast<double>(d2f[i]) > lim2) continue;
      const std::uint32_t t = cl.begin + i;
      const std::uint32_t* v = &tri_[3 * std::size_t{t}];
      if (offer(q, t, closest_on_triangle(q.p, pos_[v[0]], pos_[v[1]], pos_[v[2]]))) {
        lim = std::sqrt(q.best_d2) + margin;
        lim2 = lim * lim;
      }
    }
    if (q.best_d2 < q.ub2) set_ub2(q, q.best_d2);
  }

  // Radius for Embree: r rounded up and padded by the float error of the
  // coordinates involved.
  static float pad(double r, float slack) {
    if (!(r < 1e37)) return std::numeric_limits<float>::infinity();
    return static_cast<float>(r * (1.0 + 1e-6)) + slack;
  }

  // File cluster ci for the exact tests of the query, unless its oriented
  // box is beyond the bound; tightens q.ub2 with the float pass's upper
  // bound. Returns whether q.ub2 shrank.
  // lbf: the squared distance to the cluster's oriented box in float (less
  // margin, a lower bound). pl: p - the group's origin, in float; margin:
  // the error bound of the float passes relative to that origin (tighter
  // than q.margin, which is for thresholds). A float distance beyond q.thr
  // rules the cluster out without a square root.
  bool file_cluster(Query& q, std::uint32_t ci, float lbf, const float (&pl)[3], double margin) const {
    if (q.n_cand == kMaxCandidates) {  // buffer full: test now
      const double before = q.ub2;
      test_cluster(q, ci);
      return q.ub2 < before;
    }
    // The float pass bounds the cluster's exact distance from both sides.
    alignas(64) float d2f[kClusterSize];
    block_dist2(blk_[ci], pl[0], pl[1], pl[2], d2f);
    static_assert(kClusterSize == 8);
    const float fmin = std::min(std::min(std::min(d2f[0], d2f[4]), std::min(d2f[1], d2f[5])),
                                std::min(std::min(d2f[2], d2f[6]), std::min(d2f[3], d2f[7])));
    if (fmin > q.thr) return false;
    const double df = std::sqrt(static_cast<double>(fmin));
    const double lb = std::sqrt(static_cast<double>(lbf)) - margin;
    const double lo = std::max(lb, df - margin), lo2 = lo > 0 ? lo * lo : 0.0;
    if (lo2 > q.ub2) return false;
    std::memcpy(q.cand_d2f[q.n_cand], d2f, sizeof d2f);
    q.cand[q.n_cand] = {lo2, ci, static_cast<std::uint32_t>(q.n_cand)};
    ++q.n_cand;
    const double hi = df + margin;
    if (!(hi * hi < q.ub2)) return false;
    set_ub2(q, hi * hi);
    return true;
  }

  // Embree calls this for each group whose axis-aligned box reaches the
  // query sphere, in its traversal order, which is not nearest first. So the
  // callback only files the group's clusters that its oriented boxes cannot
  // rule out, with their lower bounds, and shrinks the radius to the float
  // pass's upper bound; the exact tests run afterwards in increasing order
  // of the lower bounds and stop at the first bound beyond the best
  // distance. Only the clusters touching the nearest point's neighbourhood
  // get their triangles tested.
  static bool point_query_cb(RTCPointQueryFunctionArguments* args) {
    Query& q = *static_cast<Query*>(args->userPtr);
    const Impl& m = *q.impl;
    const std::uint32_t gi = args->primID;
    if (m.box_lb2(m.grp_[gi], q.p) > q.ub2) return false;
    if (!m.visit_group(q, gi)) return false;
    args->query->radius = pad(std::sqrt(q.ub2), q.slack);
    return true;
  }

  // File the clusters of group gi that may hold q's answer (see
  // point_query_cb); returns whether q.ub2 shrank.
  bool visit_group(Query& q, std::uint32_t gi) const {
    const Impl& m = *this;
    const Group& g = m.grp_[gi];
    // The clusters' boxes in float, all at once.
    const Vec3 pl = q.p - g.org;
    const float plf[3] = {static_cast<float>(pl.x()), static_cast<float>(pl.y()), static_cast<float>(pl.z())};
    alignas(64) float lbf[kGroupSize];
    // The float passes of the group's clusters and the bounds above work on
    // coordinates relative to g.org of size up to |p - g.org| + g.rad (the
    // clusters' boxes have centres within g.rad and half extents below
    // g.rad), which q.margin bounds (see begin_search). A cluster is skipped
    // when its float bound is beyond q.thr.
    bool shrunk = false;
    // The lanes within the bound as a bit mask (vectorised compares), then
    // only those lanes, each checked again as the bound shrinks.
    // The error bound of the float passes about g.org (the 1-norm bounds
    // |p - g.org| without a square root).
    const double margin =
        (std::fabs(pl.x()) + std::fabs(pl.y()) + std::fabs(pl.z()) + 2 * g.rad) * 0x1p-16;
    std::uint32_t mask = group_lb2_lanes(m.gblk_[gi].f, plf[0], plf[1], plf[2], q.thr, lbf);
    mask &= (std::uint32_t{1} << (g.end - g.begin)) - 1;  // real clusters only
    for (; mask != 0; mask &= mask - 1) {
      const auto i = static_cast<std::uint32_t>(std::countr_zero(mask));
      if (lbf[i] > q.thr) continue;
      shrunk = m.file_cluster(q, g.begin + i, lbf[i], plf, margin) || shrunk;
    }
    return shrunk;
  }

  Closest closest_to(const Vec3& p, std::uint32_t t) const {
    const std::uint32_t* v = &tri_[3 * std::size_t{t}];
    return closest_on_triangle(p, pos_[v[0]], pos_[v[1]], pos_[v[2]]);
  }

  Vec3 pseudonormal(std::uint32_t t, Feature f) const {
    switch (f) {
      case kFace: return tn_[t];
      case kVert0: case kVert1: case kVert2: return vn_[tri_[3 * std::size_t{t} + (f - kVert0)]];
      default: {
        const std::uint32_t o = nbr_[3 * std::size_t{t} + (f - kEdge0)];
        return o == kNone ? tn_[t] : Vec3(tn_[t] + tn_[o]);
      }
    }
  }

  // One unsigned search; seed = a triangle whose distance bounds the answer
  // (kNone: start from upper). Returns the triangle or kNone beyond upper.
  std::uint32_t search(Query& q, double upper, std::uint32_t seed) const {
    begin_search(q, upper, seed);
    return search_begun(q);
  }

  // The state of a search before any traversal: the bound from upper and
  // the seed triangle.
  void begin_search(Query& q, double upper, std::uint32_t seed) const {
    q.impl = this;
    q.best = kNone;
    q.best_d2 = upper * upper;
    q.n_cand = 0;
    q.feature = kFace;
    q.slack = static_cast<float>((max_abs_ + q.p.cwiseAbs().maxCoeff()) * 0x1p-20);
    // Coordinates of the float passes: relative to a group's origin (within
    // the box, so |p - g.org| <= |p - ctr_| + diag_ / 2, and the boxes reach
    // at most diag_ further) or relative to ctr_: all below
    // |p - ctr_| + 1.5 diag_. Float rounding there is below 2^-20 of it.
    q.margin = ((q.p - ctr_).norm() + 1.5 * diag_) * 0x1p-16;
    set_ub2(q, q.best_d2);
    if (seed != kNone) {
      const Closest c = closest_to(q.p, seed);
      if (c.d2 <= q.best_d2) {
        q.best_d2 = c.d2;
        q.best = seed;
        q.feature = c.f;
        q.c = c.c;
        set_ub2(q, c.d2);
      }
    }
  }

  // Points this far out are searched without Embree (see search_begun).
  static bool far_point(const Vec3& p) { return !(p.cwiseAbs().maxCoeff() < 1e18); }

  // The rest of search() after begin_search.
  std::uint32_t search_begun(Query& q) const {
    // the radius: upper, or the seed's distance (ub2 == best_d2 here)
    const double r = std::sqrt(q.best_d2);
    if (far_point(q.p)) {
      // Beyond float's comfortable range Embree's boxes say nothing: scan
      // every cluster (only absurdly far points come here).
      // The float pass would overflow here: exact tests only.
      for (std::uint32_t ci = 0; ci < cl_.size(); ++ci) {
        if (box_lb2(cl_[ci], q.p) > q.best_d2) continue;
        for (std::uint32_t t = cl_[ci].begin; t < cl_[ci].end; ++t) offer(q, t, closest_to(q.p, t));
      }
      return q.best;
    }
    alignas(16) RTCPointQuery pq;
    pq.x = static_cast<float>(q.p.x());
    pq.y = static_cast<float>(q.p.y());
    pq.z = static_cast<float>(q.p.z());
    pq.time = 0.0f;
    pq.radius = pad(r, q.slack);
    RTCPointQueryContext ctx;
    rtcInitPointQueryContext(&ctx);
    rtcPointQuery(cscene_, &pq, &ctx, point_query_cb, &q);
    return finish_search(q);
  }

  // The exact tests of the filed clusters, nearest bound first.
  std::uint32_t finish_search(Query& q) const {
    std::sort(q.cand, q.cand + q.n_cand, [](const Candidate& x, const Candidate& y) {
      return x.lb2 < y.lb2 || (x.lb2 == y.lb2 && x.cluster < y.cluster);
    });
    for (int i = 0; i < q.n_cand && !(q.cand[i].lb2 > q.best_d2); ++i)
      test_cluster(q, q.cand[i].cluster, q.cand_d2f[q.cand[i].slot]);
    return q.best;
  }

  // Scratch of one bundle of consecutive Morton-order points.
  struct GroupRef {
    float lbf;  // squared distance to the group's oriented box, in float
    std::uint32_t group;
  };
  struct Bundle {
    Query q[kBundle];
    std::vector<std::uint32_t> groups;  // what Embree found
    std::vector<GroupRef> list[kBundle];  // per point: the groups to visit
  };

  // Closest triangles of the m <= kBundle points b.q[j].p, all searches
  // begun with the same seed. One Embree query with the sphere enclosing
  // every point's sphere (centre c, radius max |p_j - c| + r_j, r_j the
  // point's initial bound) collects the groups that any point may need;
  // each point then bounds those groups with their oriented boxes (in float,
  // all points at once) and visits the ones within its own bound, nearest
  // first, with the same cluster and exact triangle tests as search(). The
  // answers are those of search(): the minimum of (distance, triangle) over
  // all triangles within the initial bound, however they are reached.
  // Bundles spread widely compared with their radii, and far points, are
  // searched point by point. Returns the last point's triangle (or kNone).
  std::uint32_t search_bundle(Bundle& b, std::uint32_t m, double upper, std::uint32_t seed) const {
    Vec3 lo = b.q[0].p, hi = lo;
    bool far = false;
    double rmin = std::numeric_limits<double>::infinity();
    for (std::uint32_t j = 0; j < m; ++j) {
      Query& q = b.q[j];
      begin_search(q, upper, seed);
      far = far || far_point(q.p);
      lo = lo.cwiseMin(q.p);
      hi = hi.cwiseMax(q.p);
      rmin = std::min(rmin, q.best_d2);
    }
    rmin = std::sqrt(rmin);
    const Vec3 c = 0.5 * (lo + hi);
    double R = 0, spread = 0;
    for (std::uint32_t j = 0; j < m; ++j) {
      const double s = (b.q[j].p - c).norm();
      spread = std::max(spread, s);
      R = std::max(R, s + std::sqrt(b.q[j].best_d2));
    }
    if (far || !(R < 1e37) || spread > kMaxSpread * rmin) {
      // point by point, each seeded with its predecessor's answer
      std::uint32_t t = search_begun(b.q[0]);
      for (std::uint32_t j = 1; j < m; ++j) {
        const std::uint32_t s = t != kNone ? t : seed;
        if (s != seed) begin_search(b.q[j], upper, s);
        const std::uint32_t u = search_begun(b.q[j]);
        if (u != kNone) t = u;
      }
      return t;
    }
    alignas(16) RTCPointQuery pq;
    pq.x = static_cast<float>(c.x());
    pq.y = static_cast<float>(c.y());
    pq.z = static_cast<float>(c.z());
    pq.time = 0.0f;
    pq.radius = pad(R, static_cast<float>((max_abs_ + c.cwiseAbs().maxCoeff()) * 0x1p-20));
    RTCPointQueryContext ctx;
    rtcInitPointQueryContext(&ctx);
    b.groups.clear();
    rtcPointQuery(cscene_, &pq, &ctx, collect_cb, &b.groups);

    // Every group's box against every point, in float relative to ctr_
    // (coordinates up to |p - ctr_| + diag_: q.margin bounds the rounding);
    // a group is skipped for a point when its float bound is beyond q.thr.
    alignas(64) float px[kBundle], py[kBundle], pz[kBundle], thr[kBundle], lbf[kBundle];
    for (std::uint32_t j = 0; j < kBundle; ++j) {
      const Query& q = b.q[j < m ? j : 0];
      const Vec3 d = q.p - ctr_;
      px[j] = static_cast<float>(d.x());
      py[j] = static_cast<float>(d.y());
      pz[j] = static_cast<float>(d.z());
      thr[j] = q.thr;
      b.list[j].clear();
    }
    static_assert(kBundle <= 32);
    const auto live = static_cast<std::uint32_t>((std::uint64_t{1} << m) - 1);
    for (const std::uint32_t gi : b.groups) {
      std::uint32_t mask = bundle_lb2_lanes(gobb_[gi], px, py, pz, thr, lbf);
      for (mask &= live; mask != 0; mask &= mask - 1) {
        const auto j = static_cast<std::uint32_t>(std::countr_zero(mask));
        b.list[j].push_back({lbf[j], gi});
      }
    }
    std::uint32_t t = kNone;
    for (std::uint32_t j = 0; j < m; ++j) {
      Query& q = b.q[j];
      const std::vector<GroupRef>& l = b.list[j];
      // The previous point's triangle is usually a far better bound than
      // the bundle's seed: test it first.
      if (t != kNone && t != q.best && offer(q, t, closest_to(q.p, t)) && q.best_d2 < q.ub2)
        set_ub2(q, q.best_d2);
      // The nearest group first: it brings the bound close to the answer,
      // so the order of the others matters little (no sort).
      std::size_t first = 0;
      for (std::size_t i = 1; i < l.size(); ++i)
        if (l[i].lbf < l[first].lbf) first = i;
      if (!l.empty()) visit_group(q, l[first].group);
      for (std::size_t i = 0; i < l.size(); ++i)
        if (i != first && l[i].lbf <= q.thr) visit_group(q, l[i].group);
      const std::uint32_t u = finish_search(q);
      if (u != kNone) t = u;
    }
    return t;
  }

  double signed_from(const Query& q, double upper) const {
    if (q.best == kNone) return inside_one(q.p, 3) ? -upper : upper;
    const double d = std::sqrt(q.best_d2);
    if (d == 0) return 0.0;
    const double s = (q.p - q.c).dot(pseudonormal(q.best, q.feature));
    if (s > 0) return d;
    if (s < 0) return -d;
    return inside_one(q.p, 3) ? -d : d;
  }

  // Crossings of one ray (scalar path).
  RayCount cast_count(const Vec3& o, const Vec3& d) const {
    RayCount rc;
    CountContext cc;
    rtcInitIntersectContext(&cc.ctx);
    cc.ctx.filter = count_filter;
    cc.counts = &rc;
    RTCRayHit rh;
    init_ray1(rh, o, d, 0);
    rtcIntersect1(rays(), &cc.ctx, &rh);
    return rc;
  }

  // Finish the vote of one point: `done` directions already cast with
  // results res[0..done). Casts further directions with single rays.
  static int vote(std::array<RayCount, kMaxRays>& res, int done, int no_rays, const Impl& m, const Vec3& p) {
    const auto& dirs = ray_directions();
    int unamb = 0;
    for (int i = 0; i < done; ++i) unamb += res[static_cast<std::size_t>(i)].ambiguous == 0;
    for (int i = done; i < kMaxRays && unamb < no_rays; ++i) {
      res[static_cast<std::size_t>(i)] = m.cast_count(p, dirs[static_cast<std::size_t>(i)]);
      unamb += res[static_cast<std::size_t>(i)].ambiguous == 0;
      done = i + 1;
    }
    // The first no_rays unambiguous results vote; if too few, the ambiguous
    // ones fill up in direction order.
    int votes = 0, inside = 0;
    for (int pass = 0; pass < 2 && votes < no_rays; ++pass)
      for (int i = 0; i < done && votes < no_rays; ++i) {
        const RayCount& r = res[static_cast<std::size_t>(i)];
        if ((r.ambiguous == 0) == (pass == 0)) {
          ++votes;
          inside += r.hits & 1u;
        }
      }
    return 2 * inside > no_rays ? 1 : 0;
  }

  // ---- the inside grid (closed meshes only)
  // On a closed mesh (every edge has two triangles) the triangles form a
  // cycle mod 2, so the parity of a ray's crossings is the same for every
  // ray from p: it only depends on which region of the complement of the
  // surface p is in. A grid over the bounding box whose cells no
  // triangle's box touches is split into 6-connected components, each
  // inside one such region; one ray vote at a cell centre labels the whole
  // component. A point in a labelled cell takes that label, which is what
  // its own unambiguous rays would say; points in cells near the surface
  // still cast rays. Built on first use.
  bool closed_ = false;
  mutable std::once_flag grid_once_;
  mutable Buffer<std::int8_t> grid_;  // -1: near the surface, else 0 / 1
  mutable std::array<std::size_t, 3> gdim_{};
  mutable double ginv_ = 0;  // cells per unit length

  void build_grid() const {
    const Vec3 ext = hi_ - lo_;
    const double side = ext.maxCoeff();
    if (!(side > 0)) return;
    constexpr double kCells = 96;  // along the longest side
    ginv_ = kCells / side;
    for (int k = 0; k < 3; ++k)
      gdim_[static_cast<std::size_t>(k)] =
          std::clamp<std::size_t>(static_cast<std::size_t>(std::ceil(ext[k] * ginv_)), 1, 96);
    const std::size_t nx = gdim_[0], ny = gdim_[1], nz = gdim_[2], ncell = nx * ny * nz;
    Buffer<std::uint8_t> near;
    resize_hinted(near, ncell);
    fill_parallel(near, std::uint8_t{0});
    // every cell a triangle's box (padded) touches is near the surface
    const double eps = 1e-6 * diag_;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt_, 8192), [&](const auto& r) {
      for (std::size_t t = r.begin(); t != r.end(); ++t) {
        Vec3 a = pos_[tri_[3 * t]], b = a;
        for (int k = 1; k < 3; ++k) {
          a = a.cwiseMin(pos_[tri_[3 * t + static_cast<std::size_t>(k)]]);
          b = b.cwiseMax(pos_[tri_[3 * t + static_cast<std::size_t>(k)]]);
        }
        std::size_t c0[3], c1[3];
        for (int k = 0; k < 3; ++k) {
          const auto K = static_cast<std::size_t>(k);
          c0[k] = cell_of((a[k] - eps - lo_[k]) * ginv_, gdim_[K]);
          c1[k] = cell_of((b[k] + eps - lo_[k]) * ginv_, gdim_[K]);
        }
        for (std::size_t z = c0[2]; z <= c1[2]; ++z)
          for (std::size_t y = c0[1]; y <= c1[1]; ++y)
            for (std::size_t x = c0[0]; x <= c1[0]; ++x)
              std::atomic_ref<std::uint8_t>(near[(z * ny + y) * nx + x]).store(1, std::memory_order_relaxed);
      }
    });
    // components of the other cells, in index order (deterministic)
    Buffer<std::int8_t> g;
    resize_hinted(g, ncell);
    for (std::size_t i = 0; i < ncell; ++i) g[i] = near[i] ? -1 : -2;  // -2: not yet labelled
    std::vector<std::size_t> stack;
    for (std::size_t i = 0; i < ncell; ++i) {
      if (g[i] != -2) continue;
      const std::size_t x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
      const Vec3 centre = lo_ + Vec3((static_cast<double>(x) + 0.5) / ginv_, (static_cast<double>(y) + 0.5) / ginv_,
                                     (static_cast<double>(z) + 0.5) / ginv_);
      const std::int8_t label = static_cast<std::int8_t>(inside_rays(centre, 5));
      g[i] = label;
      stack.assign(1, i);
      while (!stack.empty()) {
        const std::size_t c = stack.back();
        stack.pop_back();
        const std::size_t cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
        const std::size_t nb[6] = {cx > 0 ? c - 1 : c,           cx + 1 < nx ? c + 1 : c,
                                   cy > 0 ? c - nx : c,          cy + 1 < ny ? c + nx : c,
                                   cz > 0 ? c - nx * ny : c,     cz + 1 < nz ? c + nx * ny : c};
        for (const std::size_t o : nb)
          if (g[o] == -2) {
            g[o] = label;
            stack.push_back(o);
          }
      }
    }
    grid_.swap(g);
  }

  static std::size_t cell_of(double u, std::size_t n) {
    if (!(u > 0)) return 0;
    const double f = std::floor(u);
    return f >= static_cast<double>(n - 1) ? n - 1 : static_cast<std::size_t>(f);
  }

  // The grid's label for p (inside the bounding box), or -1.
  int grid_label(const Vec3& p) const {
    if (!closed_) return -1;
    once_isolated(grid_once_, [this] { build_grid(); });
    if (grid_.empty()) return -1;
    const std::size_t x = cell_of((p.x() - lo_.x()) * ginv_, gdim_[0]),
                      y = cell_of((p.y() - lo_.y()) * ginv_, gdim_[1]),
                      z = cell_of((p.z() - lo_.z()) * ginv_, gdim_[2]);
    return grid_[(z * gdim_[1] + y) * gdim_[0] + x];
  }

  // The ray vote alone (no grid).
  int inside_rays(const Vec3& p, int no_rays) const {
    if (outside_box(p)) return 0;
    std::array<RayCount, kMaxRays> res{};
    return vote(res, 0, no_rays, *this, p);
  }

  int inside_one(const Vec3& p, int no_rays) const {
    if (outside_box(p)) return 0;
    if (const int g = grid_label(p); g >= 0) return g;
    if (outside_box(p)) return 0;
    std::array<RayCount, kMaxRays> res{};
    return vote(res, 0, no_rays, *this, p);
  }
};

// ------------------------------------------------------------ construction
MeshDistance::MeshDistance(const Manifold& m) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  const std::size_t nva = m.no_allocated_vertices(), nfa = m.no_allocated_faces(),
                    nha = m.no_allocated_halfedges();
  if (m.no_faces() == 0) throw InvalidArgument("MeshDistance: the mesh has no faces");
  if (nva >= kNone || nha >= kNone) throw InvalidArgument("MeshDistance: mesh too large");

  // Compact vertex numbering of the live vertices.
  std::vector<std::uint32_t> vmap;
  assign_hinted(vmap, nva, kNone);
  std::uint32_t nv = 0;
  for (std::size_t i = 0; i < nva; ++i)
    if (m.vertex_in_use(VertexID{static_cast<std::uint32_t>(i)})) vmap[i] = nv++;
  resize_hinted(I.pos_, nv);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nva, 16384), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i)
      if (vmap[i] != kNone) I.pos_[vmap[i]] = m.pos(VertexID{static_cast<std::uint32_t>(i)});
  });

  // Triangles per face (n - 2 for an n-gon). The faces are laid out along a
  // Morton curve of one of their vertices, so that runs of consecutive
  // triangles are spatially compact (the clusters below) and nearby rays
  // read nearby memory; a face's triangles start at ftri[f].
  std::vector<std::uint32_t> fcnt, ftri;
  assign_hinted(fcnt, nfa, 0u);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nfa, 8192), [&](const auto& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const FaceID fid{static_cast<std::uint32_t>(f)};
      if (!m.face_in_use(fid)) continue;
      const int n = m.no_edges(fid);
      fcnt[f] = n >= 3 ? static_cast<std::uint32_t>(n - 2) : 0u;
    }
  });
  std::vector<std::uint32_t> fids;
  reserve_hinted(fids, m.no_faces());
  for (std::size_t f = 0; f < nfa; ++f)
    if (fcnt[f]) fids.push_back(static_cast<std::uint32_t>(f));
  std::uint64_t total = 0;
  {
    std::vector<Vec3> fpos;
    resize_hinted(fpos, fids.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fids.size(), 16384), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) fpos[i] = m.pos(m.vert(m.last(FaceID{fids[i]})));
    });
    std::vector<std::uint32_t> ford = morton_order(fpos);
    assign_hinted(ftri, nfa, kNone);
    for (const std::uint32_t i : ford) {
      ftri[fids[i]] = static_cast<std::uint32_t>(std::min<std::uint64_t>(total, kNone));
      total += fcnt[fids[i]];
    }
  }
  if (total >= kNone / 3) throw InvalidArgument("MeshDistance: too many triangles");
  const std::size_t nt = total;
  if (nt == 0) throw InvalidArgument("MeshDistance: the mesh has no face with 3 or more sides");
  I.nt_ = nt;
  assign_hinted(I.tri_, 3 * nt + 1, 0u);  // + 1: Embree may read 16 bytes at the last triangle
  assign_hinted(I.nbr_, 3 * nt, kNone);
  resize_hinted(I.tn_, nt);
  // Code 3t + k of the triangle edge that each halfedge became.
  std::vector<std::uint32_t> he_code;
  assign_hinted(he_code, nha, kNone);
  std::atomic<bool> bad_pos{false};
  std::vector<float> ang;  // corner angles, 3 per triangle (the weights of vn_)
  resize_hinted(ang, 3 * nt);

  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nfa, 4096), [&](const auto& r) {
    std::vector<std::uint32_t> vs, hs;
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const std::uint32_t cnt = fcnt[f], t0 = ftri[f];
      if (cnt == 0) continue;
      vs.clear();
      hs.clear();
      // Halfedge h_i runs from vertex v_i to v_{i+1}. The walk reads the
      // targets (stored with the halfedge; the source would need its twin,
      // a cache miss): v_{i+1} = vert(h_i), so v_0 = vert(h_{n-1}).
      vs.push_back(0);
      m.for_each_face_halfedge(FaceID{static_cast<std::uint32_t>(f)}, [&](HalfEdgeID h) {
        vs.push_back(vmap[m.vert(h).index()]);
        hs.push_back(h.index());
      });
      vs[0] = vs.back();
      vs.pop_back();
      const std::size_t n = vs.size();
      for (std::uint32_t k = 1; k + 1 < n; ++k) {
        const std::uint32_t t = t0 + k - 1;
        std::uint32_t* tv = &I.tri_[3 * std::size_t{t}];
        tv[0] = vs[0];
        tv[1] = vs[k];
        tv[2] = vs[k + 1];
        // edge 0: v0 -> vk is h_0 for the first triangle, else a diagonal
        if (k == 1) he_code[hs[0]] = 3 * t + 0;
        else I.nbr_[3 * std::size_t{t} + 0] = t - 1;
        he_code[hs[k]] = 3 * t + 1;
        if (k + 2 == n) he_code[hs[n - 1]] = 3 * t + 2;
        else I.nbr_[3 * std::size_t{t} + 2] = t + 1;
        const Vec3 &a = I.pos_[tv[0]], &b = I.pos_[tv[1]], &c = I.pos_[tv[2]];
        // Embree works in float and rejects coordinates beyond ~1.8e18
        if (!(a.cwiseAbs().maxCoeff() < kMaxCoord) || !(b.cwiseAbs().maxCoeff() < kMaxCoord) ||
            !(c.cwiseAbs().maxCoeff() < kMaxCoord))
          bad_pos = true;
        const Vec3 nrm = (b - a).cross(c - a);
        const double len = nrm.norm();
        I.tn_[t] = len > 0 && std::isfinite(len) ? Vec3(nrm / len) : Vec3::Zero();
        ang[3 * std::size_t{t}] = static_cast<float>(corner_angle(a, b, c));
        ang[3 * std::size_t{t} + 1] = static_cast<float>(corner_angle(b, c, a));
        ang[3 * std::size_t{t} + 2] = static_cast<float>(corner_angle(c, a, b));
      }
    }
  });
  if (bad_pos)
    throw InvalidArgument("MeshDistance: a vertex of a face has a non-finite coordinate or one beyond +-1e17");

  // Neighbours across mesh edges (and whether the mesh is closed).
  std::atomic<bool> boundary{false};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nha, 16384), [&](const auto& r) {
    for (std::size_t h = r.begin(); h != r.end(); ++h) {
      const std::uint32_t c = he_code[h];
      if (c == kNone) continue;
      const std::uint32_t o = he_code[h ^ 1u];
      if (o != kNone) I.nbr_[c] = o / 3;
      else boundary.store(true, std::memory_order_relaxed);
    }
  });
  I.closed_ = !boundary.load();

  // Angle-weighted vertex pseudonormals: the corner angles come from the
  // parallel pass above; the sums run over the triangles in their (fixed,
  // Morton) order in one thread, so they do not depend on the thread count,
  // and nearby triangles share vertices, so the scattered adds stay in cache.
  assign_hinted(I.vn_, nv, Vec3::Zero());
  for (std::size_t t = 0; t < nt; ++t) {
    const Vec3& n = I.tn_[t];
    for (int k = 0; k < 3; ++k) I.vn_[I.tri_[3 * t + k]] += static_cast<double>(ang[3 * t + k]) * n;
  }
  std::vector<float>().swap(ang);

  // Bounding box of the triangles' corners, in parallel (min/max are exact:
  // neither order nor split matters).
  using BoxPair = std::pair<Vec3, Vec3>;
  const Vec3 inf3 = Vec3::Constant(std::numeric_limits<double>::infinity());
  const BoxPair box = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, 3 * nt, 65536), BoxPair{inf3, -inf3},
      [&](const auto& r, BoxPair b) {
        for (std::size_t t = r.begin(); t != r.end(); ++t) {
          b.first = b.first.cwiseMin(I.pos_[I.tri_[t]]);
          b.second = b.second.cwiseMax(I.pos_[I.tri_[t]]);
        }
        return b;
      },
      [](const BoxPair& a, const BoxPair& b) {
        return BoxPair{a.first.cwiseMin(b.first), a.second.cwiseMax(b.second)};
      });
  const Vec3 lo = box.first, hi = box.second;
  I.diag_ = (hi - lo).norm();
  I.max_abs_ = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  I.lo_ = lo;
  I.hi_ = hi;

  // Clusters with their oriented boxes (padded by far more than the rounding
  // of the projections) and float axis-aligned boxes rounded outwards.
  const std::size_t nc = (nt + kClusterSize - 1) / kClusterSize;
  resize_hinted(I.cl_, nc);
  resize_hinted(I.blk_, nc);
  std::vector<RTCBounds> cbox(nc);
  const double obb_pad = 1e-12 * I.max_abs_;
  // The oriented box of triangles [t0, t1) (its axes: the mean normal and two
  // directions across it) and their axis-aligned box [blo, bhi].
  auto fit_box = [&](auto& B, std::size_t t0, std::size_t t1, Vec3& blo, Vec3& bhi) {
    Vec3 n = Vec3::Zero();
    for (std::size_t t = t0; t < t1; ++t) {
      const Vec3 &a = I.pos_[I.tri_[3 * t]], &b = I.pos_[I.tri_[3 * t + 1]], &cc = I.pos_[I.tri_[3 * t + 2]];
      n += (b - a).cross(cc - a);
    }
    const double nl = n.norm();
    B.ax[2] = nl > 0 && std::isfinite(nl) ? Vec3(n / nl) : Vec3::UnitZ();
    {
      // The mean normal makes a thick box where the patch folds or is in
      // pieces (a Morton run can jump): the direction of least spread of the
      // vertices (the covariance's smallest eigenvector) is then thinner.
      // Whichever of the two gives the thinner extent is the box's normal.
      const double cnt = static_cast<double>(3 * (t1 - t0));
      Vec3 mean = Vec3::Zero();
      for (std::size_t j = 3 * t0; j < 3 * t1; ++j) mean += I.pos_[I.tri_[j]];
      mean /= cnt;
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::size_t j = 3 * t0; j < 3 * t1; ++j) {
        const Vec3 d = I.pos_[I.tri_[j]] - mean;
        cov += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(cov);  // closed form: any fair direction will do
      const Vec3 least = es.eigenvectors().col(0);  // eigenvalues ascending
      auto extent = [&](const Vec3& ax) {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (std::size_t j = 3 * t0; j < 3 * t1; ++j) {
          const double x = ax.dot(I.pos_[I.tri_[j]]);
          lo = std::min(lo, x);
          hi = std::max(hi, x);
        }
        return hi - lo;
      };
      const double ll = least.norm();
      if (es.info() == Eigen::Success && ll > 0.5 && std::isfinite(ll)) {
        const Vec3 u = least / ll;
        if (extent(u) < extent(B.ax[2])) B.ax[2] = u;
      }
    }
    B.ax[0] = (std::fabs(B.ax[2].x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(B.ax[2]).normalized();
    B.ax[1] = B.ax[2].cross(B.ax[0]);
    {
      // In the plane, the principal directions of the vertices: the box
      // then follows the patch's elongation.
      double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
      for (std::size_t j = 3 * t0; j < 3 * t1; ++j) {
        const Vec3& v = I.pos_[I.tri_[j]];
        const double x = B.ax[0].dot(v), y = B.ax[1].dot(v);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
      }
      const double cnt = static_cast<double>(3 * (t1 - t0));
      const double cxx = sxx / cnt - (sx / cnt) * (sx / cnt), cxy = sxy / cnt - (sx / cnt) * (sy / cnt),
                   cyy = syy / cnt - (sy / cnt) * (sy / cnt);
      const double phi = 0.5 * std::atan2(2 * cxy, cxx - cyy);
      if (std::isfinite(phi)) {
        const Vec3 u = std::cos(phi) * B.ax[0] + std::sin(phi) * B.ax[1];
        B.ax[0] = u.normalized();
        B.ax[1] = B.ax[2].cross(B.ax[0]);
      }
    }
    blo = Vec3::Constant(std::numeric_limits<double>::infinity());
    bhi = -blo;
    for (int k = 0; k < 3; ++k) {
      B.lo[k] = std::numeric_limits<double>::infinity();
      B.hi[k] = -B.lo[k];
    }
    for (std::size_t j = 3 * t0; j < 3 * t1; ++j) {
      const Vec3& v = I.pos_[I.tri_[j]];
      blo = blo.cwiseMin(v);
      bhi = bhi.cwiseMax(v);
      for (int k = 0; k < 3; ++k) {
        const double x = B.ax[k].dot(v);
        B.lo[k] = std::min(B.lo[k], x);
        B.hi[k] = std::max(B.hi[k], x);
      }
    }
    for (int k = 0; k < 3; ++k) {
      B.lo[k] -= obb_pad;
      B.hi[k] += obb_pad;
    }
  };
  // Cluster c's float block, its triangles relative to o (its group's
  // origin).
  auto fill_block = [&](std::size_t c, const Vec3& o) {
    const Impl::Cluster& C = I.cl_[c];
    Impl::Block& Bk = I.blk_[c];
    for (std::uint32_t i = 0; i < kClusterSize; ++i) {
      const std::uint32_t t = C.begin + i;
      if (t >= C.end) {  // padding lane: far away, never inside
        for (int l = 0; l < kLanes; ++l) Bk.f[l][i] = 0.0f;
        Bk.f[kAx][i] = Bk.f[kAy][i] = Bk.f[kAz][i] = 1e18f;
        Bk.f[kOne][i] = -1.0f;
        continue;
      }
      const Vec3 a = I.pos_[I.tri_[3 * std::size_t{t}]] - o;
      const Vec3 e0 = I.pos_[I.tri_[3 * std::size_t{t} + 1]] - o - a;
      const Vec3 e1 = I.pos_[I.tri_[3 * std::size_t{t} + 2]] - o - a;
      const Vec3 nn = e0.cross(e1);
      const double n2 = nn.squaredNorm();
      const double l0 = e0.squaredNorm(), l1 = e1.squaredNorm(), l2 = (e1 - e0).squaredNorm();
      // a triangle whose normal is too small for float gets no interior
      // (the edges still bound it): the exact test decides anyway
      const double inn = n2 > 1e-30 * l0 * l1 && n2 > 0 ? 1.0 / n2 : 0.0;
      const bool interior = inn > 0 && std::isfinite(static_cast<float>(inn));
      const Vec3 m1 = interior ? Vec3(e1.cross(nn) * inn) : Vec3::Zero();
      const Vec3 m0 = interior ? Vec3(nn.cross(e0) * inn) : Vec3::Zero();
      const Vec3 un = interior ? Vec3(nn / std::sqrt(n2)) : Vec3::Zero();
      for (int k = 0; k < 3; ++k) {
        Bk.f[kAx + k][i] = static_cast<float>(a[k]);
        Bk.f[kE0x + k][i] = static_cast<float>(e0[k]);
        Bk.f[kE1x + k][i] = static_cast<float>(e1[k]);
        Bk.f[kM0x + k][i] = static_cast<float>(m0[k]);
        Bk.f[kM1x + k][i] = static_cast<float>(m1[k]);
        Bk.f[kNx + k][i] = static_cast<float>(un[k]);
      }
      Bk.f[kOne][i] = interior ? 1.0f : -1.0f;
      Bk.f[kIl0][i] = l0 > 0 ? static_cast<float>(1.0 / l0) : 0.0f;
      Bk.f[kIl1][i] = l1 > 0 ? static_cast<float>(1.0 / l1) : 0.0f;
      Bk.f[kIl2][i] = l2 > 0 ? static_cast<float>(1.0 / l2) : 0.0f;
    }
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nc, 1024), [&](const auto& r) {
    for (std::size_t c = r.begin(); c != r.end(); ++c) {
      Impl::Cluster& C = I.cl_[c];
      C.begin = static_cast<std::uint32_t>(c * kClusterSize);
      C.end = static_cast<std::uint32_t>(std::min<std::size_t>(nt, (c + 1) * kClusterSize));
      Vec3 blo, bhi;
      fit_box(C, C.begin, C.end, blo, bhi);
      const float inf = std::numeric_limits<float>::infinity();
      RTCBounds& B = cbox[c];
      B.lower_x = std::nextafter(static_cast<float>(blo.x()), -inf);
      B.lower_y = std::nextafter(static_cast<float>(blo.y()), -inf);
      B.lower_z = std::nextafter(static_cast<float>(blo.z()), -inf);
      B.upper_x = std::nextafter(static_cast<float>(bhi.x()), inf);
      B.upper_y = std::nextafter(static_cast<float>(bhi.y()), inf);
      B.upper_z = std::nextafter(static_cast<float>(bhi.z()), inf);
      B.align0 = B.align1 = 0.0f;
    }
  });

  // Groups of consecutive clusters: an oriented box of their triangles, the
  // union of the clusters' float boxes for Embree, and the clusters'
  // oriented boxes in float relative to the group's centre, each half extent
  // rounded up.
  const std::size_t ng = (nc + kGroupSize - 1) / kGroupSize;
  resize_hinted(I.grp_, ng);
  resize_hinted(I.gblk_, ng);
  I.ctr_ = 0.5 * (lo + hi);
  resize_hinted(I.gobb_, ng);
  std::vector<RTCBounds> gbox(ng);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ng, 64), [&](const auto& r) {
    const float inf = std::numeric_limits<float>::infinity();
    for (std::size_t gi = r.begin(); gi != r.end(); ++gi) {
      Impl::Group& G = I.grp_[gi];
      G.begin = static_cast<std::uint32_t>(gi * kGroupSize);
      G.end = static_cast<std::uint32_t>(std::min<std::size_t>(nc, (gi + 1) * kGroupSize));
      Vec3 blo, bhi;
      fit_box(G, I.cl_[G.begin].begin, I.cl_[G.end - 1].end, blo, bhi);
      G.org = 0.5 * (blo + bhi);
      G.rad = 0.5 * (bhi - blo).norm();
      for (std::uint32_t c = G.begin; c < G.end; ++c) fill_block(c, G.org);
      RTCBounds& B = gbox[gi];
      B = cbox[G.begin];
      for (std::uint32_t c = G.begin + 1; c < G.end; ++c) {
        B.lower_x = std::min(B.lower_x, cbox[c].lower_x);
        B.lower_y = std::min(B.lower_y, cbox[c].lower_y);
        B.lower_z = std::min(B.lower_z, cbox[c].lower_z);
        B.upper_x = std::max(B.upper_x, cbox[c].upper_x);
        B.upper_y = std::max(B.upper_y, cbox[c].upper_y);
        B.upper_z = std::max(B.upper_z, cbox[c].upper_z);
      }
      {
        GroupObb& O = I.gobb_[gi];
        Vec3 centre = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          centre += 0.5 * (G.lo[k] + G.hi[k]) * G.ax[k];
          O.h[k] = std::nextafter(static_cast<float>(0.5 * (G.hi[k] - G.lo[k])), inf);
          for (int j = 0; j < 3; ++j) O.u[k][j] = static_cast<float>(G.ax[k][j]);
        }
        const Vec3 rel = centre - I.ctr_;
        for (int j = 0; j < 3; ++j) O.c[j] = static_cast<float>(rel[j]);
        O.unused = 0.0f;
      }
      Impl::GroupBlock& Gb = I.gblk_[gi];
      for (std::uint32_t i = 0; i < kGroupSize; ++i) {
        const std::uint32_t c = G.begin + i;
        if (c >= G.end) {  // padding lane: a point box far away
          for (int l = 0; l < kObbLanes; ++l) Gb.f[l][i] = 0.0f;
          Gb.f[kOx][i] = Gb.f[kOy][i] = Gb.f[kOz][i] = 1e18f;
          Gb.f[kU0x][i] = Gb.f[kU1y][i] = Gb.f[kU2z][i] = 1.0f;
          continue;
        }
        const Impl::Cluster& C = I.cl_[c];
        Vec3 centre = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          centre += 0.5 * (C.lo[k] + C.hi[k]) * C.ax[k];
          Gb.f[kH0 + k][i] = std::nextafter(static_cast<float>(0.5 * (C.hi[k] - C.lo[k])), inf);
          for (int j = 0; j < 3; ++j) Gb.f[kU0x + 3 * k + j][i] = static_cast<float>(C.ax[k][j]);
        }
        const Vec3 rel = centre - G.org;
        for (int j = 0; j < 3; ++j) Gb.f[kOx + j][i] = static_cast<float>(rel[j]);
      }
    }
  });

  // The ray scene is built on first use (Impl::rays).
  RTCDevice dev = device();

  // The group scene: user primitives whose boxes Embree takes from gbox.
  RTCGeometry cg = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_USER);
  if (!cg) check_embree("rtcNewGeometry");
  rtcSetGeometryUserPrimitiveCount(cg, static_cast<unsigned>(ng));
  rtcSetGeometryUserData(cg, gbox.data());  // what the bounds callback sees
  rtcSetGeometryBoundsFunction(cg, group_bounds, gbox.data());
  rtcSetGeometryIntersectFunction(cg, no_intersect);
  rtcSetGeometryOccludedFunction(cg, no_occluded);
  rtcCommitGeometry(cg);
  I.cscene_ = rtcNewScene(dev);
  rtcSetSceneBuildQuality(I.cscene_, RTC_BUILD_QUALITY_MEDIUM);
  rtcAttachGeometry(I.cscene_, cg);
  rtcReleaseGeometry(cg);
  rtcCommitScene(I.cscene_);
  check_embree("rtcCommitScene (clusters)");
}

MeshDistance::~MeshDistance() = default;
MeshDistance::MeshDistance(MeshDistance&&) noexcept = default;
MeshDistance& MeshDistance::operator=(MeshDistance&&) noexcept = default;

std::size_t MeshDistance::no_triangles() const { return impl_->nt_; }
double MeshDistance::bbox_diagonal() const { return impl_->diag_; }

// ------------------------------------------------------------ signed distance
double MeshDistance::signed_distance(const Vec3& p, double upper) const {
  check_upper(upper);
  check_points("signed_distance", {&p, 1});
  Impl::Query q;
  q.p = p;
  impl_->search(q, upper, kNone);
  return impl_->signed_from(q, upper);
}

std::vector<double> MeshDistance::signed_distance(std::span<const Vec3> pts, double upper) const {
  check_upper(upper);
  check_points("signed_distance", pts);
  const std::size_t n = pts.size();
  std::vector<double> out;
  resize_hinted(out, n);
  if (n == 0) return out;
  const std::vector<std::uint32_t> order = morton_order(pts);
  // Fixed chunks of the curve, each a chain of seeded searches.
  // Each chain starts with an unseeded (slow) search: long chains, but
  // still hundreds of them for the threads to share.
  constexpr std::size_t kChunk = 2048;
  const Impl& I = *impl_;
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, (n + kChunk - 1) / kChunk, 1),
      [&](const auto& r) {
        auto b = std::make_unique<Impl::Bundle>();
        for (std::size_t c = r.begin(); c != r.end(); ++c) {
          std::uint32_t seed = kNone;
          // The chunk's first point alone (it has no seed), then bundles of
          // kBundle consecutive points: the bundles depend on the position
          // in the Morton order only, never on the threads.
          for (std::size_t i = c * kChunk, e = std::min(n, i + kChunk); i < e;) {
            const auto m = static_cast<std::uint32_t>(seed == kNone ? 1 : std::min<std::size_t>(kBundle, e - i));
            // The Morton order scatters the points and answers in memory:
            // fetch those of the next bundle.
            for (std::size_t k = i + m, ke = std::min(e, i + m + kBundle); k < ke; ++k) {
              __builtin_prefetch(&pts[order[k]]);
              __builtin_prefetch(&out[order[k]], 1);
            }
            for (std::uint32_t j = 0; j < m; ++j) b->q[j].p = pts[order[i + j]];
            const std::uint32_t t = m == 1 ? I.search(b->q[0], upper, seed) : I.search_bundle(*b, m, upper, seed);
            if (t != kNone) seed = t;
            for (std::uint32_t j = 0; j < m; ++j) out[order[i + j]] = I.signed_from(b->q[j], upper);
            i += m;
          }
        }
      },
      tbb::simple_partitioner());
  return out;
}

std::vector<double> MeshDistance::signed_distance(std::span<const double> xyz, double upper) const {
  return signed_distance(as_points("signed_distance", xyz), upper);
}

// ------------------------------------------------------------ inside test
int MeshDistance::ray_inside_test(const Vec3& p, int no_rays) const {
  check_rays(no_rays);
  check_points("ray_inside_test", {&p, 1});
  return impl_->inside_one(p, no_rays);
}

std::vector<int> MeshDistance::ray_inside_test(std::span<const Vec3> pts, int no_rays) const {
  check_rays(no_rays);
  check_points("ray_inside_test", pts);
  const std::size_t n = pts.size();
  std::vector<int> out;
  resize_hinted(out, n);
  if (n == 0) return out;
  const std::vector<std::uint32_t> order = morton_order(pts);
  const auto& dirs = ray_directions();
  const Impl& I = *impl_;
  // The lazily built structures, before the parallel loop needs them.
  const RTCScene scene = I.rays();
  (void)I.grid_label(pts[0]);
  constexpr std::size_t kChunk = 256;  // points per task; a multiple of 16
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, (n + kChunk - 1) / kChunk, 1),
      [&](const auto& r) {
        // counts[d * kChunk + j]: direction d of the chunk's point j
        std::vector<RayCount> counts(static_cast<std::size_t>(no_rays) * kChunk);
        alignas(64) RTCRayHit16 rh;
        alignas(64) int valid[16];
        for (std::size_t c = r.begin(); c != r.end(); ++c) {
          const std::size_t b = c * kChunk, e = std::min(n, b + kChunk), m = e - b;
          // The first no_rays directions in packets of 16 neighbouring points.
          std::fill(counts.begin(), counts.end(), RayCount{});
          for (int d = 0; d < no_rays; ++d) {
            CountContext cc;
            rtcInitIntersectContext(&cc.ctx);
            cc.ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
            cc.ctx.filter = count_filter;
            cc.counts = counts.data() + static_cast<std::size_t>(d) * kChunk;
            for (std::size_t p0 = 0; p0 < m; p0 += 16) {
              for (int l = 0; l < 16; ++l) {
                const std::size_t j = p0 + static_cast<std::size_t>(l);
                if (j < m && !I.outside_box(pts[order[b + j]]) && I.grid_label(pts[order[b + j]]) < 0) {
                  init_ray16(rh, l, pts[order[b + j]], dirs[static_cast<std::size_t>(d)],
                             static_cast<unsigned>(j));
                  valid[l] = -1;
                } else {
                  init_ray16(rh, l, Vec3::Zero(), dirs[0], 0);
                  valid[l] = 0;
                }
              }
              rtcIntersect16(valid, scene, &cc.ctx, &rh);
            }
          }
          for (std::size_t j = 0; j < m; ++j) {
            const Vec3& p = pts[order[b + j]];
            if (I.outside_box(p)) {
              out[order[b + j]] = 0;
              continue;
            }
            if (const int g = I.grid_label(p); g >= 0) {
              out[order[b + j]] = g;
              continue;
            }
            // No ambiguous ray: the first no_rays directions vote (what
            // vote() does then, without its 64-entry state).
            bool clear = true;
            int inside = 0;
            for (int d = 0; d < no_rays; ++d) {
              const RayCount& rc = counts[static_cast<std::size_t>(d) * kChunk + j];
              clear = clear && rc.ambiguous == 0;
              inside += static_cast<int>(rc.hits & 1u);
            }
            if (clear) {
              out[order[b + j]] = 2 * inside > no_rays ? 1 : 0;
              continue;
            }
            std::array<RayCount, kMaxRays> res;
            for (int d = 0; d < no_rays; ++d)
              res[static_cast<std::size_t>(d)] = counts[static_cast<std::size_t>(d) * kChunk + j];
            out[order[b + j]] = Impl::vote(res, no_rays, no_rays, I, p);
          }
        }
      },
      tbb::simple_partitioner());
  return out;
}

std::vector<int> MeshDistance::ray_inside_test(std::span<const double> xyz, int no_rays) const {
  return ray_inside_test(as_points("ray_inside_test", xyz), no_rays);
}

// ------------------------------------------------------------ intersect
namespace {
bool good_ray(const Vec3& p0, const Vec3& dir) {
  const double l = dir.norm();
  return finite(p0) && finite(dir) && l > 0 && std::isfinite(l);
}

void check_ray(std::size_t i, const Vec3& p0, const Vec3& dir, bool batch) {
  if (good_ray(p0, dir)) return;
  const std::string where = batch ? " of ray " + std::to_string(i) : "";
  if (!finite(p0)) throw InvalidArgument("MeshDistance::intersect: non-finite origin" + where);
  if (!finite(dir)) throw InvalidArgument("MeshDistance::intersect: non-finite direction" + where);
  throw InvalidArgument("MeshDistance::intersect: zero direction" + where);
}
}  // namespace

std::vector<std::optional<double>> MeshDistance::intersect(std::span<const Vec3> p0,
                                                           std::span<const Vec3> dir) const {
  if (p0.size() != dir.size())
    throw InvalidArgument("MeshDistance::intersect: " + std::to_string(p0.size()) + " origins but " +
                          std::to_string(dir.size()) + " directions");
  const std::size_t n = p0.size();
  // the first bad ray (in parallel), named by check_ray
  const std::size_t bad = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 65536), n,
      [&](const auto& r, std::size_t b) {
        for (std::size_t i = r.begin(); i != r.end() && i < b; ++i)
          if (!good_ray(p0[i], dir[i])) return i;
        return b;
      },
      [](std::size_t a, std::size_t b) { return std::min(a, b); });
  if (bad < n) check_ray(bad, p0[bad], dir[bad], true);
  std::vector<std::optional<double>> out;
  resize_hinted(out, n);
  const Impl& I = *impl_;
  const RTCScene scene = I.rays();
  constexpr std::size_t kChunk = 1024;
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, (n + kChunk - 1) / kChunk, 1),
      [&](const auto& r) {
        alignas(64) RTCRayHit16 rh;
        alignas(64) int valid[16];
        std::array<Vec3, 16> unit;
        std::array<double, 16> shift;
        // A far origin is moved along its ray to near the bounding sphere
        // before it is rounded to float (or the ray is a certain miss):
        // float origins far away lose the mesh's scale, and Embree rejects
        // them beyond 1.8e18.
        const Vec3 centre = 0.5 * (I.lo_ + I.hi_);
        const double R = 0.5 * I.diag_;
        for (std::size_t c = r.begin(); c != r.end(); ++c) {
          const std::size_t b = c * kChunk, e = std::min(n, b + kChunk);
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          for (std::size_t s = b; s < e; s += 16) {
            for (int l = 0; l < 16; ++l) {
              const std::size_t i = s + static_cast<std::size_t>(l);
              const auto L = static_cast<std::size_t>(l);
              bool use = i < e;
              shift[L] = 0;
              if (use) {
                unit[L] = dir[i].normalized();
                const Vec3 w = centre - p0[i];
                const double w2 = w.squaredNorm();
                if (w2 > 4 * R * R) {
                  const double t0 = w.dot(unit[L]);
                  if (t0 < 0 || w2 - t0 * t0 > R * R * (1 + 1e-9)) use = false;  // misses the sphere
                  else shift[L] = std::max(0.0, t0 - 2 * R);
                }
              }
              if (use) {
                init_ray16(rh, l, p0[i] + shift[L] * unit[L], unit[L], static_cast<unsigned>(i));
                valid[l] = -1;
              } else {
                init_ray16(rh, l, Vec3::Zero(), Vec3::UnitX(), 0);
                valid[l] = 0;
              }
            }
            rtcIntersect16(valid, scene, &ctx, &rh);
            for (int l = 0; l < 16 && s + static_cast<std::size_t>(l) < e; ++l) {
              const std::size_t i = s + static_cast<std::size_t>(l);
              if (valid[l] == 0 || rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
              // The hit distance again in double, on the hit triangle's plane.
              const std::uint32_t t = rh.hit.primID[l];
              const Vec3& a = I.pos_[I.tri_[3 * std::size_t{t}]];
              const Vec3& u = unit[static_cast<std::size_t>(l)];
              const Vec3& nrm = I.tn_[t];
              const double den = u.dot(nrm);
              double dist = shift[static_cast<std::size_t>(l)] + rh.ray.tfar[l];
              if (std::fabs(den) > 1e-6) {
                const double td = (a - p0[i]).dot(nrm) / den;
                if (td >= 0 && std::isfinite(td)) dist = td;
              }
              out[i] = dist;
            }
          }
        }
      },
      tbb::simple_partitioner());
  return out;
}

std::optional<double> MeshDistance::intersect(const Vec3& p0, const Vec3& dir) const {
  check_ray(0, p0, dir, false);
  return intersect(std::span<const Vec3>(&p0, 1), std::span<const Vec3>(&dir, 1))[0];
}

}  // namespace hmesh
