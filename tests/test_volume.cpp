// The volume component: volumetric_isocontour on dense and OpenVDB grids
// (marching cubes and dual connectivity), .vdb files, mesh_to_level_set.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <vector>

#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "hmesh/volume.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
using test::rel_err;

namespace {

constexpr double kPi = std::numbers::pi;

using Dims = std::array<std::size_t, 3>;

template <class T = float, class F>
std::vector<T> sample(Dims d, F&& f) {
  std::vector<T> v(d[0] * d[1] * d[2]);
  for (std::size_t z = 0; z < d[2]; ++z)
    for (std::size_t y = 0; y < d[1]; ++y)
      for (std::size_t x = 0; x < d[0]; ++x)
        v[x + d[0] * (y + d[1] * z)] = static_cast<T>(f(double(x), double(y), double(z)));
  return v;
}

// Signed distance to a sphere / torus around the grid centre (negative inside).
std::vector<float> sphere_sdf(std::size_t n, double r) {
  const double c = 0.5 * double(n - 1);
  return sample({n, n, n}, [&](double x, double y, double z) {
    return std::sqrt((x - c) * (x - c) + (y - c) * (y - c) + (z - c) * (z - c)) - r;
  });
}
std::vector<float> torus_sdf(std::size_t n, double R, double r) {
  const double c = 0.5 * double(n - 1);
  return sample({n, n, n}, [&](double x, double y, double z) {
    const double q = std::sqrt((x - c) * (x - c) + (y - c) * (y - c)) - R;
    return std::sqrt(q * q + (z - c) * (z - c)) - r;
  });
}

// V - E + F over used vertices; genus of a single closed component.
long euler(const Manifold& m) {
  return long(m.no_vertices()) - long(m.no_edges()) + long(m.no_faces());
}

// Voxel (i,j,k) at (i,j,k): bbox_min 0, bbox_max dims - 1.
Manifold contour_unit(const std::vector<float>& v, Dims d, bool tri = true, bool hi = false,
                      bool dual = false, double tau = 0.0) {
  return volumetric_isocontour(DenseGridView(v, d), Vec3::Zero(),
                               Vec3(double(d[0] - 1), double(d[1] - 1), double(d[2] - 1)), tau, tri, hi,
                               dual);
}

// Every face as its corner positions, rotated to start at the smallest one
// (keeps orientation), then sorted: compares meshes up to vertex/face order.
std::vector<std::vector<std::array<double, 3>>> face_set(const Manifold& m) {
  std::vector<std::vector<std::array<double, 3>>> out;
  for (FaceID f : m.faces()) {
    std::vector<std::array<double, 3>> c;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      const Vec3& p = m.pos(m.vert(h));
      c.push_back({p[0], p[1], p[2]});
    });
    std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
    out.push_back(std::move(c));
  }
  std::sort(out.begin(), out.end());
  return out;
}

void expect_closed_manifold(const Manifold& m, const std::string& what) {
  EXPECT_GT(m.no_faces(), 0u) << what;
  EXPECT_TRUE(valid(m)) << what;
  EXPECT_TRUE(closed(m)) << what;
  EXPECT_TRUE(test::all_finite(m)) << what;
}

struct Mode {
  bool tri, dual;
  const char* name;
};
const Mode kModes[] = {{true, false, "mc-triangles"}, {false, false, "mc-polygons"},
                       {true, true, "dual-triangles"}, {false, true, "dual-quads"}};

}  // namespace

// ------------------------------------------------------------ analytic shapes

TEST(Isocontour, SphereClosedGenus0AtSeveralResolutions) {
  for (std::size_t n : {16u, 33u, 64u}) {
    const double r = 0.35 * double(n - 1);
    const auto v = sphere_sdf(n, r);
    for (const Mode& md : kModes) {
      const Manifold m = contour_unit(v, {n, n, n}, md.tri, false, md.dual);
      const std::string what = std::string(md.name) + " n=" + std::to_string(n);
      expect_closed_manifold(m, what);
      EXPECT_EQ(connected_components(m), 1u) << what;
      EXPECT_EQ(euler(m), 2) << what;
      EXPECT_GT(volume(m), 0.0) << what << ": faces must point outwards";
      EXPECT_LT(rel_err(volume(m), 4.0 / 3.0 * kPi * r * r * r), 0.05) << what;
    }
  }
}

TEST(Isocontour, SphereAreaAndVolumeWithin1PercentAt128) {
  const std::size_t n = 128;
  const double r = 0.35 * double(n - 1);
  const auto v = sphere_sdf(n, r);
  for (const Mode& md : kModes) {
    const Manifold m = contour_unit(v, {n, n, n}, md.tri, false, md.dual);
    expect_closed_manifold(m, md.name);
    EXPECT_EQ(euler(m), 2) << md.name;
    EXPECT_LT(rel_err(area(m), 4.0 * kPi * r * r), 0.01) << md.name << " area " << area(m);
    EXPECT_LT(rel_err(volume(m), 4.0 / 3.0 * kPi * r * r * r), 0.01) << md.name << " volume " << volume(m);
  }
}

TEST(Isocontour, TorusClosedGenus1) {
  for (std::size_t n : {24u, 48u, 128u}) {
    const double R = 0.28 * double(n - 1), r = 0.11 * double(n - 1);
    const auto v = torus_sdf(n, R, r);
    for (const Mode& md : kModes) {
      const Manifold m = contour_unit(v, {n, n, n}, md.tri, false, md.dual);
      const std::string what = std::string(md.name) + " n=" + std::to_string(n);
      expect_closed_manifold(m, what);
      EXPECT_EQ(connected_components(m), 1u) << what;
      EXPECT_EQ(euler(m), 0) << what << " (genus 1)";
      if (n == 128) {
        EXPECT_LT(rel_err(area(m), 4.0 * kPi * kPi * R * r), 0.01) << what << " area";
        EXPECT_LT(rel_err(volume(m), 2.0 * kPi * kPi * R * r * r), 0.01) << what << " volume";
      }
    }
  }
}

TEST(Isocontour, PrimalVerticesLieOnGridEdgesAndAreShared) {
  const std::size_t n = 20;
  const auto v = sphere_sdf(n, 6.3);
  const Manifold m = contour_unit(v, {n, n, n});
  // Every vertex is on a grid edge: at least two integer coordinates.
  for (VertexID id : m.vertices()) {
    const Vec3& p = m.pos(id);
    int integral = 0;
    for (int a = 0; a < 3; ++a) integral += p[a] == std::floor(p[a]);
    EXPECT_GE(integral, 2);
  }
  // Shared, not duplicated: no two vertices at the same place.
  std::vector<std::array<double, 3>> ps;
  for (VertexID id : m.vertices()) ps.push_back({m.pos(id)[0], m.pos(id)[1], m.pos(id)[2]});
  std::sort(ps.begin(), ps.end());
  EXPECT_EQ(std::adjacent_find(ps.begin(), ps.end()), ps.end());
}

TEST(Isocontour, DoubleValuesMatchFloatValuesWhenExact) {
  const std::size_t n = 24;
  const auto f = sphere_sdf(n, 7.0);
  const std::vector<double> d(f.begin(), f.end());
  const Dims dims{n, n, n};
  const Manifold a = volumetric_isocontour(DenseGridView(f, dims));
  const Manifold b = volumetric_isocontour(DenseGridView(d, dims));
  EXPECT_TRUE(test::same_arrays(a, b));
}

TEST(Isocontour, DefaultBoxIsGelsXForm) {
  // pygel3d: bbox_max defaults to dims and voxel i sits at i * dims / (dims - 1).
  const std::size_t n = 16;
  const auto v = sphere_sdf(n, 4.5);
  const Manifold def = volumetric_isocontour(DenseGridView(v, {n, n, n}), std::nullopt, std::nullopt, 0.0,
                                             true, false);
  const Manifold unit = contour_unit(v, {n, n, n});
  ASSERT_EQ(def.no_vertices(), unit.no_vertices());
  const double s = double(n) / double(n - 1);
  for (VertexID id : unit.vertices()) EXPECT_NEAR((def.pos(id) - s * unit.pos(id)).norm(), 0.0, 1e-9);
  // A box with urt.x < llf.x means voxel coordinates, as GEL's XForm.
  const Manifold raw = volumetric_isocontour(DenseGridView(v, {n, n, n}), Vec3(5, 5, 5), Vec3(0, 9, 9), 0.0,
                                             true, false);
  EXPECT_TRUE(test::same_arrays(raw, unit));
}

TEST(Isocontour, HighIsInsideFlipsTheSide) {
  const std::size_t n = 32;
  const double r = 9.0;
  const auto v = sphere_sdf(n, r);
  const Manifold low = contour_unit(v, {n, n, n}, true, /*hi=*/false);
  const Manifold high = contour_unit(v, {n, n, n}, true, /*hi=*/true);
  // With high values inside, the inside is the grid minus the ball: the grid's
  // border closes it as a box, and the sphere is its inner, inward-facing wall.
  expect_closed_manifold(high, "high_is_inside");
  EXPECT_EQ(connected_components(high), 2u);
  const double box = std::pow(double(n - 1), 3);
  EXPECT_LT(rel_err(volume(high), box - volume(low)), 1e-9);
  // The same surface with reversed faces where the field is negated.
  std::vector<float> neg(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) neg[i] = -v[i];
  const Manifold flipped = contour_unit(neg, {n, n, n}, true, /*hi=*/true);
  EXPECT_LT(rel_err(volume(flipped), volume(low)), 1e-12);
}

TEST(Isocontour, EverySingleCubeCaseGivesAClosedManifold) {
  // All 256 sign patterns of one cell (a 2x2x2 grid, closed off by the border),
  // and each of them inside a 4x4x4 grid, every output mode.
  for (int cs = 1; cs < 256; ++cs) {
    std::vector<float> v(8);
    for (int c = 0; c < 8; ++c) v[c] = (cs >> c) & 1 ? 1.0f : -1.0f;
    std::vector<float> w(64, -1.0f);
    for (int c = 0; c < 8; ++c) w[(1 + (c & 1)) + 4 * ((1 + ((c >> 1) & 1)) + 4 * (1 + (c >> 2)))] = v[c];
    for (const Mode& md : kModes) {
      for (int big = 0; big < 2; ++big) {
        const Manifold m = big ? contour_unit(w, {4, 4, 4}, md.tri, true, md.dual)
                               : contour_unit(v, {2, 2, 2}, md.tri, true, md.dual);
        const std::string what = std::string(md.name) + " case " + std::to_string(cs) + (big ? " in 4^3" : "");
        expect_closed_manifold(m, what);
        EXPECT_GT(volume(m), 0.0) << what;
      }
    }
  }
}

TEST(Isocontour, RandomFieldsGiveClosedManifolds) {
  // Noise from a hash: many ambiguous faces and cells.
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    const Dims d{11, 9, 13};
    std::uint32_t i = 0;
    const auto v = sample(d, [&](double, double, double) {
      std::uint32_t h = (++i) * 2654435761u ^ seed * 40503u;
      h ^= h >> 15;
      h *= 2246822519u;
      h ^= h >> 13;
      return double(h % 2001) / 1000.0 - 1.0;
    });
    for (const Mode& md : kModes) {
      const std::string what = std::string(md.name) + " seed " + std::to_string(seed);
      const Manifold m = contour_unit(v, d, md.tri, true, md.dual);
      EXPECT_TRUE(valid(m)) << what;
      if (!md.dual) {
        // Marching cubes: closed, and every vertex is used.
        EXPECT_TRUE(closed(m)) << what;
        for (VertexID id : m.vertices()) EXPECT_TRUE(m.out(id).valid()) << what;
      }
    }
  }
}

TEST(Isocontour, NaNVoxelsLeaveHolesNotCrashes) {
  const std::size_t n = 24;
  auto v = sphere_sdf(n, 7.0);
  for (std::size_t x = 0; x < n; ++x)
    for (std::size_t y = 0; y < n; ++y) v[x + n * (y + n * 12)] = std::numeric_limits<float>::quiet_NaN();
  for (const Mode& md : kModes) {
    const Manifold m = contour_unit(v, {n, n, n}, md.tri, false, md.dual);
    EXPECT_TRUE(valid(m)) << md.name;
    EXPECT_FALSE(closed(m)) << md.name;
    EXPECT_TRUE(test::all_finite(m)) << md.name;
  }
}

TEST(Isocontour, DirectArraysMatchTheBuilder) {
  // Marching cubes normally writes the halfedge arrays itself; a NaN voxel far
  // from the surface sends the same surface through Manifold::from_polygons.
  const std::size_t n = 30;
  const auto v = torus_sdf(n, 8.0, 3.5);
  auto with_nan = v;
  with_nan[0] = std::numeric_limits<float>::quiet_NaN();
  for (bool tri : {true, false}) {
    const Manifold direct = contour_unit(v, {n, n, n}, tri);
    const Manifold built = contour_unit(with_nan, {n, n, n}, tri);
    expect_closed_manifold(direct, "direct");
    EXPECT_EQ(direct.no_vertices(), built.no_vertices());
    EXPECT_EQ(direct.no_edges(), built.no_edges());
    EXPECT_EQ(face_set(direct), face_set(built)) << (tri ? "triangles" : "polygons");
  }
}

TEST(Isocontour, TauSelectsTheLevel) {
  const std::size_t n = 40;
  const auto v = sphere_sdf(n, 8.0);
  const Manifold m = contour_unit(v, {n, n, n}, true, false, false, /*tau=*/4.0);
  EXPECT_LT(rel_err(volume(m), 4.0 / 3.0 * kPi * 12.0 * 12.0 * 12.0), 0.02);
}

TEST(Isocontour, EmptyWhenNothingCrosses) {
  const std::vector<float> v(27, 1.0f);
  EXPECT_EQ(contour_unit(v, {3, 3, 3}, true, false).no_faces(), 0u);  // all outside
  const Manifold box = contour_unit(v, {3, 3, 3}, true, true);  // all inside: closed off by the border
  expect_closed_manifold(box, "box");
  EXPECT_NEAR(volume(box), 8.0, 1e-12);
}

// Grids larger than one block: the border blocks' uniform shortcut must still
// see the wall that the outside beyond the grid makes against inside voxels,
// and a NaN in a border block must not be taken for a uniform value.
TEST(Isocontour, BorderBlocksOfBigGrids) {
  const Dims d{40, 37, 33};
  std::vector<float> v(d[0] * d[1] * d[2], 1.0f);
  for (bool tri : {true, false}) {
    EXPECT_EQ(contour_unit(v, d, tri, /*hi=*/false).no_faces(), 0u);  // all outside
    const Manifold box = contour_unit(v, d, tri, /*hi=*/true);      // all inside: the grid's box
    expect_closed_manifold(box, "big box");
    EXPECT_NEAR(volume(box), 39.0 * 36.0 * 32.0, 1e-9);
  }
  // Outside everywhere but one NaN voxel on the border: nothing to contour,
  // yet the NaN must not turn the whole block uniform "inside" either.
  v[5 + d[0] * (7 + d[1] * 0)] = std::nanf("");
  EXPECT_EQ(contour_unit(v, d, true, /*hi=*/false).no_faces(), 0u);
  // One inside voxel on the border face z = 0: a closed cap around it.
  v[5 + d[0] * (7 + d[1] * 0)] = -1.0f;
  const Manifold cap = contour_unit(v, d, true, /*hi=*/false);
  expect_closed_manifold(cap, "border cap");
  EXPECT_GT(volume(cap), 0.0);
}

// Dual connectivity where one sheet of each of two neighbouring cells runs
// through their common face twice: voxels (1,0,0) and (1,1,1) of the face
// x = 1 are inside, joined through x = 0 by (0,0,0), (0,1,0), (0,1,1) and
// through x = 2 by (2,0,0), (2,1,0), (2,1,1). One vertex per sheet alone would
// give the two cells' vertices two edges (four quads on one edge, which the
// builder would cut open); the face gets a vertex per segment instead.
TEST(Isocontour, DualSheetThroughAFaceTwice) {
  const Dims d{3, 2, 2};
  std::vector<float> v(12, 0.0f);
  auto at = [&](int x, int y, int z) -> float& { return v[std::size_t(x + 3 * (y + 2 * z))]; };
  for (auto [x, y, z] : {std::array<int, 3>{1, 0, 0}, {1, 1, 1}, {0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {2, 0, 0},
                         {2, 1, 0}, {2, 1, 1}})
    at(x, y, z) = 1.0f;
  for (bool tri : {false, true}) {
    const Manifold m = contour_unit(v, d, tri, /*hi=*/true, /*dual=*/true, /*tau=*/0.5);
    expect_closed_manifold(m, tri ? "dual triangles" : "dual polygons");
    // The eight inside voxels form one face-connected ring: a torus, as marching
    // cubes sees it too.
    EXPECT_EQ(euler(m), 0) << tri;
    EXPECT_EQ(euler(contour_unit(v, d, tri, /*hi=*/true, /*dual=*/false, 0.5)), 0) << tri;
    EXPECT_GT(volume(m), 0.0) << tri;
  }
}

// Random binary volumes: every mode gives a closed manifold (and the same one
// for any thread count).
TEST(Isocontour, RandomBinaryVolumesAreClosed) {
  std::uint64_t state = 0x9e3779b97f4a7c15ull;
  auto next = [&] {
    state ^= state << 13, state ^= state >> 7, state ^= state << 17;
    return state;
  };
  const Dims d{19, 17, 21};
  for (int round = 0; round < 6; ++round) {
    std::vector<float> v(d[0] * d[1] * d[2]);
    const std::uint64_t density = 2 + round % 3;  // inside with probability 1/2, 1/3, 1/4
    for (float& x : v) x = next() % density == 0 ? 1.0f : 0.0f;
    for (const Mode& md : kModes) {
      const std::string what = std::string("random ") + std::to_string(round) + " " + md.name;
      Manifold a, b;
      with_threads(1, [&] { a = contour_unit(v, d, md.tri, /*hi=*/true, md.dual, 0.5); });
      with_threads(2, [&] { b = contour_unit(v, d, md.tri, /*hi=*/true, md.dual, 0.5); });
      expect_closed_manifold(a, what);
      EXPECT_EQ(face_set(a), face_set(b)) << what;
    }
  }
}

TEST(Isocontour, RejectsBadArguments) {
  const std::vector<float> v(27, 0.0f);
  EXPECT_THROW(DenseGridView(v, {3, 3, 4}), InvalidArgument);
  EXPECT_THROW(DenseGridView(v, {27, 1, 1}), InvalidArgument);
  EXPECT_THROW(DenseGridView(std::span<const float>(v.data(), 3), {std::size_t(1) << 62, 4, 4}),
               InvalidArgument);
  const DenseGridView g(v, {3, 3, 3});
  EXPECT_THROW(volumetric_isocontour(g, std::nullopt, std::nullopt, std::nan("")), InvalidArgument);
  EXPECT_THROW(volumetric_isocontour(g, Vec3(0, std::numeric_limits<double>::infinity(), 0)), InvalidArgument);
}

TEST(Isocontour, SameResultForAnyThreadCount) {
  const std::size_t n = 72;
  const auto v = torus_sdf(n, 20.0, 8.0);
  for (const Mode& md : kModes) {
    Manifold a, b;
    with_threads(1, [&] { a = contour_unit(v, {n, n, n}, md.tri, false, md.dual); });
    with_threads(3, [&] { b = contour_unit(v, {n, n, n}, md.tri, false, md.dual); });
    EXPECT_TRUE(test::same_arrays(a, b)) << md.name;
  }
}

// ------------------------------------------------------------ shared volumes

TEST(Isocontour, SharedVolumesGiveClosedManifolds) {
  HMESH_REQUIRE_DATA();
  {
    std::ifstream in(test::data_path("volumes/gel-bunny-little-obb_dist.raw"), std::ios::binary);
    std::vector<float> v(64 * 64 * 64);
    ASSERT_TRUE(in.read(reinterpret_cast<char*>(v.data()), std::streamsize(v.size() * sizeof(float))));
    for (const Mode& md : kModes) {
      const Manifold m = contour_unit(v, {64, 64, 64}, md.tri, /*hi=*/false, md.dual);
      expect_closed_manifold(m, std::string("bunny ") + md.name);
      EXPECT_GT(volume(m), 0.0);
      // 16128 voxels are inside: the volume is of that order.
      EXPECT_GT(volume(m), 0.7 * 16128);
      EXPECT_LT(volume(m), 1.3 * 16128);
    }
  }
  {
    std::ifstream in(test::data_path("volumes/gel-teddybear.raw"), std::ios::binary);
    std::vector<std::uint8_t> raw(128 * 128 * 62);
    ASSERT_TRUE(in.read(reinterpret_cast<char*>(raw.data()), std::streamsize(raw.size())));
    const std::vector<float> v(raw.begin(), raw.end());
    for (double tau : {40.0, 128.0})
      for (const Mode& md : kModes) {
        const Manifold m = contour_unit(v, {128, 128, 62}, md.tri, /*hi=*/true, md.dual, tau);
        const std::string what = std::string("teddybear ") + md.name + " tau " + std::to_string(tau);
        // Dual connectivity included: the faces that one sheet runs through
        // twice (there are dozens in this volume) get their split vertices.
        expect_closed_manifold(m, what);
        EXPECT_GT(volume(m), 0.0) << what;
        EXPECT_GT(m.no_faces(), 1000u) << what;
      }
  }
}

// ------------------------------------------------------------ OpenVDB grids

TEST(Vdb, SameMeshAsTheDenseValues) {
  for (std::size_t n : {20u, 45u}) {
    const auto v = torus_sdf(n, 0.3 * double(n), 0.12 * double(n));
    const Dims d{n, n, n};
    const VdbGrid g = VdbGrid::from_dense(DenseGridView(v, d), /*background=*/1e3);
    EXPECT_EQ(g.value_type(), VdbGrid::ValueType::Float);
    EXPECT_EQ(g.active_voxel_count(), n * n * n);
    EXPECT_EQ(g.value({3, 4, 5}), double(v[3 + n * (4 + n * 5)]));
    for (const Mode& md : kModes) {
      const Manifold dense = contour_unit(v, d, md.tri, false, md.dual);
      const Manifold sparse = volumetric_isocontour(g, 0.0, md.tri, false, md.dual);
      expect_closed_manifold(sparse, md.name);
      EXPECT_EQ(sparse.no_vertices(), dense.no_vertices()) << md.name;
      EXPECT_EQ(face_set(sparse), face_set(dense)) << md.name << " n=" << n;
    }
  }
}

TEST(Vdb, DoubleGridAndVoxelSize) {
  const std::size_t n = 30;
  const auto f = sphere_sdf(n, 9.0);
  const std::vector<double> v(f.begin(), f.end());
  const VdbGrid g = VdbGrid::from_dense(DenseGridView(v, {n, n, n}), 100.0, 0.5);
  EXPECT_EQ(g.value_type(), VdbGrid::ValueType::Double);
  EXPECT_DOUBLE_EQ(g.voxel_size(), 0.5);
  const Manifold m = volumetric_isocontour(g, 0.0, true, false);
  const Manifold ref = contour_unit(f, {n, n, n}, true, false);
  EXPECT_LT(rel_err(volume(m), 0.125 * volume(ref)), 1e-12);
}

TEST(Vdb, WriteReadRoundTrip) {
  const std::size_t n = 26;
  const auto v = sphere_sdf(n, 8.0);
  const VdbGrid g = VdbGrid::from_dense(DenseGridView(v, {n, n, n}), 50.0);
  const std::string path = (test::temp_dir() / "sphere.vdb").string();
  g.write(path);
  const VdbGrid back = VdbGrid::read(path);
  EXPECT_EQ(back.active_voxel_count(), g.active_voxel_count());
  EXPECT_TRUE(test::same_arrays(volumetric_isocontour(back, 0.0, true, false),
                                volumetric_isocontour(g, 0.0, true, false)));
  EXPECT_THROW(VdbGrid::read(path, "no-such-grid"), IoError);
}

TEST(Vdb, BadFilesThrowIoError) {
  const auto dir = test::temp_dir();
  EXPECT_THROW(VdbGrid::read((dir / "missing.vdb").string()), IoError);
  {
    std::ofstream(dir / "garbage.vdb") << "this is not an OpenVDB file at all, just some text\n";
  }
  EXPECT_THROW(VdbGrid::read((dir / "garbage.vdb").string()), IoError);
  // A valid file cut short.
  const std::size_t n = 20;
  const auto v = sphere_sdf(n, 6.0);
  const std::string good = (dir / "good.vdb").string();
  VdbGrid::from_dense(DenseGridView(v, {n, n, n}), 50.0).write(good);
  const auto size = std::filesystem::file_size(good);
  for (double frac : {0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.99}) {
    std::ifstream in(good, std::ios::binary);
    std::vector<char> bytes(std::size_t(double(size) * frac));
    in.read(bytes.data(), std::streamsize(bytes.size()));
    const std::string cut = (dir / "cut.vdb").string();
    std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    EXPECT_THROW(VdbGrid::read(cut), IoError) << frac;
  }
}

TEST(Vdb, SameResultForAnyThreadCount) {
  const std::size_t n = 60;
  const auto v = torus_sdf(n, 17.0, 7.0);
  const VdbGrid g = VdbGrid::from_dense(DenseGridView(v, {n, n, n}), 1e3);
  for (const Mode& md : kModes) {
    Manifold a, b;
    with_threads(1, [&] { a = volumetric_isocontour(g, 0.0, md.tri, false, md.dual); });
    with_threads(3, [&] { b = volumetric_isocontour(g, 0.0, md.tri, false, md.dual); });
    EXPECT_TRUE(test::same_arrays(a, b)) << md.name;
  }
}

TEST(LevelSet, RejectsBadArguments) {
  const std::vector<double> pts = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::vector<int> tris = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  const Manifold m = Manifold::from_triangles(pts, tris);
  EXPECT_THROW(mesh_to_level_set(m, 0.0), InvalidArgument);
  EXPECT_THROW(mesh_to_level_set(m, -1.0), InvalidArgument);
  EXPECT_THROW(mesh_to_level_set(m, std::nan("")), InvalidArgument);
  EXPECT_THROW(mesh_to_level_set(m, 0.1, 0.5), InvalidArgument);
  EXPECT_THROW(mesh_to_level_set(m, 1e-12), InvalidArgument);
  EXPECT_THROW(mesh_to_level_set(Manifold{}, 0.1), InvalidArgument);
}

// Two spheres near each other (the leaves' bounding box is small: a dense
// block table) and far apart along the diagonal (a huge, nearly empty box:
// the sorted block list): the same surfaces either way.
TEST(LevelSet, FarApartLeavesGiveTheSameSurfaces) {
  auto two_spheres = [](double offset) {
    Manifold a = shapes::icosphere(3), b = shapes::icosphere(3);
    for (VertexID v : b.vertices()) b.pos(v) += Vec3(offset, offset, offset);
    a.merge_with(b);
    return a;
  };
  const double voxel = 0.125;  // whole voxels of offset (float rounding moves the far one slightly)
  const Manifold near = volumetric_isocontour(mesh_to_level_set(two_spheres(4.0), voxel), 0.0, true, false);
  const Manifold far = volumetric_isocontour(mesh_to_level_set(two_spheres(1024.0), voxel), 0.0, true, false);
  for (const Manifold* m : {&near, &far}) {
    expect_closed_manifold(*m, m == &near ? "near" : "far");
    EXPECT_EQ(connected_components(*m), 2u);
  }
  EXPECT_LT(rel_err(volume(far), volume(near)), 1e-3);
  EXPECT_LT(rel_err(double(far.no_faces()), double(near.no_faces())), 0.01);
}

TEST(LevelSet, ArmadilloRoundTripKeepsItsVolume) {
  HMESH_REQUIRE_DATA();
  const Manifold arm = load(test::data_path("meshes/closed/gel-armadillo.obj"));
  ASSERT_TRUE(closed(arm));
  const auto [lo, hi] = bbox(arm);
  const double voxel = (hi - lo).norm() / 256.0;
  const VdbGrid ls = mesh_to_level_set(arm, voxel);
  EXPECT_TRUE(ls.is_level_set());
  EXPECT_NEAR(ls.voxel_size(), voxel, 1e-12 * voxel);
  for (const Mode& md : kModes) {
    const Manifold m = volumetric_isocontour(ls, 0.0, md.tri, /*high_is_inside=*/false, md.dual);
    expect_closed_manifold(m, md.name);
    EXPECT_LT(rel_err(volume(m), volume(arm)), 0.01) << md.name << ": " << volume(m) << " vs " << volume(arm);
  }
  // Through a file as well.
  const std::string path = (test::temp_dir() / "arm.vdb").string();
  ls.write(path);
  EXPECT_TRUE(test::same_arrays(volumetric_isocontour(VdbGrid::read(path), 0.0, true, false),
                                volumetric_isocontour(ls, 0.0, true, false)));
}
