// The measures' serial fast path (small meshes, one thread) and the fused
// area_and_volume give exactly the bits of the parallel, one-measure versions.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/shapes.h"

using namespace hmesh;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Newell's vector area of a face, written out as the kernel does.
Vec3 face_vector_area(const Manifold& m, FaceID f) {
  Vec3 n = Vec3::Zero();
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { n += m.pos(m.source(h)).cross(m.pos(m.vert(h))); });
  return 0.5 * n;
}

// The area summed by oneTBB's deterministic reduce itself (grain 4096, the
// kernel's), on two threads: what the serial path must reproduce.
double tbb_area(const Manifold& m) {
  using R = tbb::blocked_range<std::size_t>;
  double s = 0;
  with_threads(2, [&] {
    s = tbb::parallel_deterministic_reduce(
        R(0, m.no_allocated_faces(), 4096), 0.0,
        [&](const R& r, double acc) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const FaceID f{static_cast<std::uint32_t>(i)};
            if (m.face_in_use(f)) acc += face_vector_area(m, f).norm();
          }
          return acc;
        },
        [](double a, double b) { return a + b; });
  });
  return s;
}

std::vector<Manifold> meshes() {
  std::vector<Manifold> v;
  for (int k = 0; k <= 6; ++k) v.push_back(shapes::icosphere(k));  // 20 .. 81920 faces
  v.push_back(shapes::torus(97, 61, 1.0, 0.37));                      // 5917 quads
  v.push_back(shapes::triangle_grid(91, 45));                          // 8190 triangles, open
  v.push_back(shapes::triangle_grid(128, 128));                        // 32768, at the threshold
  v.push_back(shapes::grid(3, 2));
  v.push_back(Manifold{});
  Manifold holes = shapes::icosphere(4);  // dead faces in the arrays
  for (std::uint32_t i = 0; i < holes.no_allocated_faces(); i += 7) holes.remove_face(FaceID{i});
  v.push_back(std::move(holes));
  return v;
}

}  // namespace

TEST(MeasuresFast, SerialPathReproducesTbbTree) {
  for (const Manifold& m : meshes()) {
    const double expected = tbb_area(m);
    for (int t : {1, 2}) {
      double a = 0;
      with_threads(t, [&] { a = area(m); });
      EXPECT_TRUE(same_bits(a, expected)) << m.no_faces() << " faces, " << t << " threads: " << a
                                          << " vs " << expected;
    }
  }
}

TEST(MeasuresFast, AreaAndVolumeSameBits) {
  for (const Manifold& m : meshes()) {
    for (int t : {1, 2, 3}) {
      with_threads(t, [&] {
        const auto [a, v] = area_and_volume(m);
        EXPECT_TRUE(same_bits(a, area(m))) << m.no_faces() << " faces, " << t << " threads";
        EXPECT_TRUE(same_bits(v, volume(m))) << m.no_faces() << " faces, " << t << " threads";
      });
    }
  }
  const auto [a, v] = area_and_volume(shapes::cube());
  EXPECT_NEAR(a, 6.0, 1e-12);
  EXPECT_NEAR(v, 1.0, 1e-12);
}

TEST(MeasuresFast, ChecksSameForAnyThreadCount) {
  for (const Manifold& m : meshes()) {
    bool v1 = false, v2 = false, c1 = false, c2 = false;
    std::pair<Vec3, Vec3> b1, b2;
    double e1 = 0, e2 = 0, vol1 = 0, vol2 = 0;
    with_threads(1, [&] { v1 = valid(m); c1 = closed(m); b1 = bbox(m); e1 = average_edge_length(m); vol1 = volume(m); });
    with_threads(2, [&] { v2 = valid(m); c2 = closed(m); b2 = bbox(m); e2 = average_edge_length(m); vol2 = volume(m); });
    EXPECT_EQ(v1, v2);
    EXPECT_EQ(c1, c2);
    EXPECT_EQ(c1, count_boundary_curves(m) == 0);
    EXPECT_EQ(b1, b2);
    EXPECT_TRUE(same_bits(e1, e2));
    EXPECT_TRUE(same_bits(vol1, vol2));
  }
}

TEST(MeasuresFast, ValidDetectsCorruptionOnBothPaths) {
  // icosphere(2) is below the serial threshold, icosphere(6) above it (parallel
  // with two threads, serial with one).
  for (int k : {2, 6}) {
    const Manifold good = shapes::icosphere(k);
    Manifold bad = good;  // next/prev no longer inverse, near the end of the arrays
    const auto last = static_cast<std::uint32_t>(bad.no_allocated_halfedges() - 2);
    bad.link(HalfEdgeID{last}, bad.next(bad.next(HalfEdgeID{last})));
    for (int t : {1, 2}) {
      with_threads(t, [&] {
        EXPECT_TRUE(valid(good)) << k << ", " << t << " threads";
        EXPECT_FALSE(valid(bad)) << k << ", " << t << " threads";
      });
    }
  }
}
