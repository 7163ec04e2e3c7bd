// Benchmarks of the accel component: MeshDistance scene build (alone and
// with the lazily built ray BVH), 1 M signed distance queries, a bare Embree
// rtcPointQuery closest-point loop for comparison, 100 k ray inside tests and
// 1 M ray intersections.
//
// Arguments are (threads, mesh): threads 1 and 2; mesh 0 = the generated
// 2.8 M-triangle torus, 1 = the largest real mesh of HMESH_DATA_DIR, 3 = the
// issue's target: the shared armadillo Loop-subdivided twice by hmesh
// (346 k vertices, 692 k triangles). Query points are uniform in the mesh's
// bounding box, from a hash of their index (the same points every run).
// Wall time (manual, steady_clock) around the measured call only.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <hmesh/manifold.h>
#include <hmesh/mesh_distance.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>

#include "perf_support.h"

namespace {

using hmesh::Manifold;
using hmesh::MeshDistance;
using hmesh::Vec3;
namespace perf = hmesh::perf;

constexpr int kArmadillo2 = 3;

const Manifold& mesh(int id) { return id == kArmadillo2 ? perf::armadillo_loop(2) : perf::mesh(id); }

const MeshDistance& distance(int id) {
  static std::map<int, std::unique_ptr<MeshDistance>> cache;
  auto& p = cache[id];
  if (!p) p = std::make_unique<MeshDistance>(mesh(id));
  return *p;
}

double hash01(std::uint64_t i, std::uint64_t seed) {
  std::uint64_t x = i * 0x9E3779B97F4A7C15ull + seed * 0xD1B54A32D192ED03ull;
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 31;
  return static_cast<double>(x >> 11) * 0x1p-53;
}

/// n points uniform in the bounding box of mesh(id), cached.
const std::vector<Vec3>& points(int id, std::size_t n, std::uint64_t seed) {
  static std::map<std::tuple<int, std::size_t, std::uint64_t>, std::vector<Vec3>> cache;
  auto& v = cache[{id, n, seed}];
  if (v.empty()) {
    const Manifold& m = mesh(id);
    Vec3 lo = Vec3::Constant(1e300), hi = -lo;
    for (hmesh::VertexID vid : m.vertices()) {
      lo = lo.cwiseMin(m.pos(vid));
      hi = hi.cwiseMax(m.pos(vid));
    }
    v.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      v[i] = lo + (hi - lo).cwiseProduct(Vec3(hash01(3 * i, seed), hash01(3 * i + 1, seed), hash01(3 * i + 2, seed)));
  }
  return v;
}

const Manifold* prepare(benchmark::State& st) {
  return perf::prepare(st, {{kArmadillo2, "armadillo-loop2-346k", []() -> const Manifold& { return perf::armadillo_loop(2); }}});
}

template <class F>
double timed(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_MeshDistance_build(benchmark::State& st) {
  const Manifold* m = prepare(st);
  if (!m) return;
  // The first MeshDistance of a process also creates the Embree device (a
  // one-time cost): do that outside the timed loop.
  const std::size_t triangles = distance(static_cast<int>(st.range(1))).no_triangles();
  for (auto _ : st) {
    std::unique_ptr<MeshDistance> md;
    st.SetIterationTime(timed([&] { md = std::make_unique<MeshDistance>(*m); }));
    benchmark::DoNotOptimize(md.get());
  }
  st.counters["triangles"] = static_cast<double>(triangles);
}

// The constructor plus one ray query, which builds the triangle BVH for
// rays (the constructor leaves it to the first query that casts a ray): what
// a user of ray_inside_test or intersect waits before the first answer.
void BM_MeshDistance_build_with_rays(benchmark::State& st) {
  const Manifold* m = prepare(st);
  if (!m) return;
  const std::size_t triangles = distance(static_cast<int>(st.range(1))).no_triangles();
  for (auto _ : st) {
    std::unique_ptr<MeshDistance> md;
    st.SetIterationTime(timed([&] {
      md = std::make_unique<MeshDistance>(*m);
      benchmark::DoNotOptimize(md->intersect(Vec3::Zero(), Vec3(1, 0, 0)));
    }));
    benchmark::DoNotOptimize(md.get());
  }
  st.counters["triangles"] = static_cast<double>(triangles);
}

void BM_signed_distance(benchmark::State& st) {
  if (!prepare(st)) return;
  const int id = static_cast<int>(st.range(1));
  const MeshDistance& md = distance(id);
  const auto& pts = points(id, 1000000, 1);
  for (auto _ : st) {
    std::vector<double> d;
    st.SetIterationTime(timed([&] { d = md.signed_distance(pts); }));
    benchmark::DoNotOptimize(d.data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(pts.size()));
}

// ---- the bare loop: what a plain use of Embree does. One float scene, one
// rtcPointQuery per point in input order with an infinite initial radius and
// a float closest-point-on-triangle callback; unsigned distance only.
struct BareScene {
  RTCDevice dev = nullptr;
  RTCScene scene = nullptr;
  std::vector<float> v;        // 3 per vertex (+ padding)
  std::vector<std::uint32_t> t;  // 3 per triangle (+ padding)
  ~BareScene() {
    if (scene) rtcReleaseScene(scene);
    if (dev) rtcReleaseDevice(dev);
  }
};

const BareScene& bare_scene(int id) {
  static std::map<int, std::unique_ptr<BareScene>> cache;
  auto& p = cache[id];
  if (p) return *p;
  p = std::make_unique<BareScene>();
  const perf::TriangleSoup* soup = nullptr;
  std::vector<double> xyz;
  std::vector<int> tri;
  if (id == kArmadillo2) {
    const Manifold& m = mesh(id);
    std::vector<std::uint32_t> vmap(m.no_allocated_vertices());
    std::uint32_t k = 0;
    for (hmesh::VertexID v : m.vertices()) {
      vmap[v.index()] = k++;
      for (int c = 0; c < 3; ++c) xyz.push_back(m.pos(v)[c]);
    }
    for (hmesh::FaceID f : m.faces())
      m.for_each_face_halfedge(f, [&](hmesh::HalfEdgeID h) { tri.push_back(static_cast<int>(vmap[m.vert(h).index()])); });
  } else {
    soup = &perf::soup(id);
  }
  const std::vector<double>& X = soup ? soup->xyz : xyz;
  const std::vector<int>& T = soup ? soup->tri : tri;
  for (double x : X) p->v.push_back(static_cast<float>(x));
  p->v.push_back(0.0f);
  for (int i : T) p->t.push_back(static_cast<std::uint32_t>(i));
  p->t.push_back(0);
  p->dev = rtcNewDevice(nullptr);
  p->scene = rtcNewScene(p->dev);
  RTCGeometry g = rtcNewGeometry(p->dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, p->v.data(), 0, 3 * sizeof(float),
                             X.size() / 3);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, p->t.data(), 0,
                             3 * sizeof(std::uint32_t), T.size() / 3);
  rtcCommitGeometry(g);
  rtcAttachGeometry(p->scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(p->scene);
  return *p;
}

struct BareQuery {
  const BareScene* s;
  float best;
};

// Closest point on a triangle in float (Voronoi regions, as in every tutorial).
float closest_d2(const float* p, const float* a, const float* b, const float* c) {
  auto sub = [](const float* x, const float* y, float* r) {
    for (int i = 0; i < 3; ++i) r[i] = x[i] - y[i];
  };
  auto dot = [](const float* x, const float* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  float ab[3], ac[3], ap[3], bp[3], cp[3], q[3];
  sub(b, a, ab);
  sub(c, a, ac);
  sub(p, a, ap);
  const float d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return dot(ap, ap);
  sub(p, b, bp);
  const float d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return dot(bp, bp);
  sub(p, c, cp);
  const float d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return dot(cp, cp);
  const float vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  float v, w;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    v = d1 / (d1 - d3);
    w = 0;
  } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    v = 0;
    w = d2 / (d2 - d6);
  } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    v = 1 - w;
  } else {
    const float den = 1.0f / (va + vb + vc);
    v = vb * den;
    w = vc * den;
  }
  for (int i = 0; i < 3; ++i) q[i] = a[i] + v * ab[i] + w * ac[i] - p[i];
  return dot(q, q);
}

bool bare_cb(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<BareQuery*>(args->userPtr);
  const std::uint32_t* t = &q->s->t[3 * std::size_t{args->primID}];
  const float p[3] = {args->query->x, args->query->y, args->query->z};
  const float d2 = closest_d2(p, &q->s->v[3 * t[0]], &q->s->v[3 * t[1]], &q->s->v[3 * t[2]]);
  if (d2 < q->best * q->best) {
    q->best = std::sqrt(d2);
    args->query->radius = q->best;
    return true;
  }
  return false;
}

void BM_bare_rtcPointQuery(benchmark::State& st) {
  if (!prepare(st)) return;
  const int id = static_cast<int>(st.range(1));
  const BareScene& s = bare_scene(id);
  // Fewer points than BM_signed_distance: the bare loop is slow. Compare
  // items/s (time per query), not the iteration time.
  const auto& pts = points(id, 1000000, 1);
  const std::size_t n = static_cast<std::size_t>(st.range(2));
  for (auto _ : st) {
    std::vector<float> d(n);
    st.SetIterationTime(timed([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          alignas(16) RTCPointQuery q;
          q.x = static_cast<float>(pts[i].x());
          q.y = static_cast<float>(pts[i].y());
          q.z = static_cast<float>(pts[i].z());
          q.time = 0;
          q.radius = std::numeric_limits<float>::infinity();
          RTCPointQueryContext ctx;
          rtcInitPointQueryContext(&ctx);
          BareQuery bq{&s, std::numeric_limits<float>::infinity()};
          rtcPointQuery(s.scene, &q, &ctx, bare_cb, &bq);
          d[i] = bq.best;
        }
      });
    }));
    benchmark::DoNotOptimize(d.data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
}

void BM_ray_inside_test(benchmark::State& st) {
  if (!prepare(st)) return;
  const int id = static_cast<int>(st.range(1));
  const MeshDistance& md = distance(id);
  const auto& pts = points(id, 100000, 2);
  // The lazily built ray BVH and inside grid are timed by
  // BM_ray_inside_test_first_call, not here.
  benchmark::DoNotOptimize(md.ray_inside_test(pts[0]));
  for (auto _ : st) {
    std::vector<int> in;
    st.SetIterationTime(timed([&] { in = md.ray_inside_test(pts); }));
    benchmark::DoNotOptimize(in.data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(pts.size()));
}

// The first ray_inside_test call on a fresh MeshDistance of a closed mesh,
// which also builds the ray BVH and the inside grid (the constructor is not
// timed).
void BM_ray_inside_test_first_call(benchmark::State& st) {
  const Manifold* m = prepare(st);
  if (!m) return;
  const int id = static_cast<int>(st.range(1));
  const auto& pts = points(id, 100000, 2);
  for (auto _ : st) {
    st.PauseTiming();
    auto md = std::make_unique<MeshDistance>(*m);
    st.ResumeTiming();
    std::vector<int> in;
    st.SetIterationTime(timed([&] { in = md->ray_inside_test(pts); }));
    benchmark::DoNotOptimize(in.data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(pts.size()));
}

void BM_intersect(benchmark::State& st) {
  if (!prepare(st)) return;
  const int id = static_cast<int>(st.range(1));
  const MeshDistance& md = distance(id);
  const auto& o = points(id, 1000000, 3);
  static std::vector<Vec3> dirs;
  if (dirs.empty()) {
    dirs.resize(o.size());
    for (std::size_t i = 0; i < o.size(); ++i)
      dirs[i] = Vec3(hash01(3 * i, 4) - 0.5, hash01(3 * i + 1, 4) - 0.5, hash01(3 * i + 2, 4) - 0.5);
  }
  // The lazily built ray BVH is timed by BM_MeshDistance_build_with_rays.
  benchmark::DoNotOptimize(md.intersect(o[0], dirs[0]));
  for (auto _ : st) {
    std::vector<std::optional<double>> h;
    st.SetIterationTime(timed([&] { h = md.intersect(o, dirs); }));
    benchmark::DoNotOptimize(h.data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(o.size()));
}

}  // namespace

#define HMESH_ACCEL_ARGS                                                                 \
  ArgsProduct({{1, 2}, {hmesh::perf::kTorus, hmesh::perf::kReal, kArmadillo2}})         \
      ->ArgNames({"threads", "mesh"})                                                    \
      ->Unit(benchmark::kMillisecond)                                                    \
      ->UseManualTime()

BENCHMARK(BM_MeshDistance_build)->HMESH_ACCEL_ARGS;
BENCHMARK(BM_MeshDistance_build_with_rays)->HMESH_ACCEL_ARGS;
BENCHMARK(BM_signed_distance)->HMESH_ACCEL_ARGS;
// Third argument: the number of points (the first n of BM_signed_distance's).
BENCHMARK(BM_bare_rtcPointQuery)
    ->ArgsProduct({{1, 2}, {hmesh::perf::kTorus, hmesh::perf::kReal, kArmadillo2}, {20000}})
    ->ArgNames({"threads", "mesh", "points"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();
BENCHMARK(BM_ray_inside_test)->HMESH_ACCEL_ARGS;
BENCHMARK(BM_ray_inside_test_first_call)
    ->ArgsProduct({{1, 2}, {kArmadillo2}})
    ->ArgNames({"threads", "mesh"})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(2);
BENCHMARK(BM_intersect)->HMESH_ACCEL_ARGS;
