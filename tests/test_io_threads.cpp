// Loading, the batch operations and saving give the same bits with 1, 2 and
// 3 threads, on meshes below and above the size where the kernel's loops go
// parallel (kernel/src/loops.h: kSerialBelow elements).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "hmesh/io.h"
#include "hmesh/manifold.h"
#include "hmesh/stitch.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {

// dir/<n><ext>
std::filesystem::path out_file(const std::filesystem::path& dir, int n, const char* ext) {
  std::string name = std::to_string(n);
  name += ext;
  return dir / name;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// One pass of what a batch item does, with n threads: load `in`, flip the
// orientation, stitch, save to every format under `dir`/<n>.*. Returns the
// loaded mesh and the mesh after the operations.
struct Pass {
  Manifold loaded, after;
};
Pass run_pass(const std::string& in, const std::filesystem::path& dir, int n) {
  Pass p;
  with_threads(n, [&] {
    p.loaded = load(in);
    p.after = p.loaded;
    flip_orientation(p.after);
    stitch(p.after, 1e-6);
    const std::string stem = (dir / std::to_string(n)).string();
    obj_save(stem + ".obj", p.after);
    off_save(stem + ".off", p.after);
    ply_save(stem + ".ply", p.after, true);
    ply_save(stem + "-ascii.ply", p.after, false);
    stl_save(stem + ".stl", p.after, true);
    x3d_save(stem + ".x3d", p.after);
  });
  return p;
}

void expect_same_for_threads(const std::string& in, std::size_t min_halfedges, std::size_t max_halfedges) {
  const auto dir = test::temp_dir();
  const Pass one = run_pass(in, dir, 1);
  ASSERT_GE(one.loaded.no_allocated_halfedges(), min_halfedges) << in;
  ASSERT_LE(one.loaded.no_allocated_halfedges(), max_halfedges) << in;
  ASSERT_GT(one.loaded.no_faces(), 0u);
  for (int n : {2, 3}) {
    const Pass other = run_pass(in, dir, n);
    EXPECT_TRUE(test::same_arrays(one.loaded, other.loaded)) << in << " loaded with " << n << " threads";
    EXPECT_TRUE(test::same_arrays(one.after, other.after)) << in << " after the ops with " << n << " threads";
    for (const char* ext : {".obj", ".off", ".ply", "-ascii.ply", ".stl", ".x3d"}) {
      const std::string a = slurp(out_file(dir, 1, ext));
      const std::string b = slurp(out_file(dir, n, ext));
      EXPECT_FALSE(a.empty()) << ext;
      EXPECT_TRUE(a == b) << in << ": the " << ext << " written with " << n
                          << " threads differs from the one written with 1";
      // Read back with n threads: the same mesh as read back with one.
      if (std::string(ext) == ".obj" || std::string(ext) == ".ply") {
        Manifold r1, rn;
        with_threads(1, [&] { r1 = load(out_file(dir, 1, ext).string()); });
        with_threads(n, [&] { rn = load(out_file(dir, n, ext).string()); });
        EXPECT_TRUE(test::same_arrays(r1, rn)) << in << " " << ext << " read back";
      }
    }
  }
}

// A soup the loader has to clean: repeated corners, a degenerate face, a
// duplicate face and one with an index out of range, plus an icosphere big
// enough (level 6: 245 k halfedges) or small enough (level 3) to take either
// path. Written as .off text.
std::string write_dirty_off(const std::filesystem::path& dir, int level) {
  const Manifold s = shapes::icosphere(level);
  std::string text = "OFF\n";
  std::vector<std::vector<std::uint32_t>> faces;
  for (FaceID f : s.faces()) {
    std::vector<std::uint32_t> c;
    for (auto v : s.circulate_face(f, 'v')) c.push_back(static_cast<std::uint32_t>(v));
    faces.push_back(c);
  }
  faces[0].insert(faces[0].begin() + 1, faces[0][0]);  // a repeated corner
  faces.push_back(faces[5]);                           // a duplicate face
  faces.push_back({1, 1, 2});                          // degenerate
  const auto nv = static_cast<std::uint32_t>(s.no_allocated_vertices());
  faces.push_back({0, 1, nv + 7});  // index out of range
  text += std::to_string(nv) + " " + std::to_string(faces.size()) + " 0\n";
  for (std::uint32_t v = 0; v < nv; ++v) {
    const Vec3 p = s.pos(VertexID{v});
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", p[0] + 1e-3 * std::sin(v), p[1], p[2]);
    text += buf;
  }
  for (const auto& c : faces) {
    text += std::to_string(c.size());
    for (std::uint32_t v : c) {
      text += ' ';
      text += std::to_string(v);
    }
    text += "\n";
  }
  const auto path = dir / ("dirty" + std::to_string(level) + ".off");
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

}  // namespace

TEST(IoThreads, SmallRealMesh) {
  HMESH_REQUIRE_DATA();
  // igl-bunny: 20.9 k halfedges, every loop below the threshold.
  expect_same_for_threads(test::data_path("meshes/closed/igl-bunny.off"), 20000, 32767);
}

TEST(IoThreads, LargeRealMesh) {
  HMESH_REQUIRE_DATA();
  // pmp-bunny: 209 k halfedges, 70 k faces, 35 k vertices: every loop above it.
  expect_same_for_threads(test::data_path("meshes/closed/pmp-bunny.off"), 200000, 220000);
}

TEST(IoThreads, DirtySoupsBothSides) {
  const auto dir = test::temp_dir();
  for (int level : {3, 6}) {
    const std::string in = write_dirty_off(dir, level);
    BuildReport r1, r2;
    Manifold a, b;
    with_threads(1, [&] { a = load(in, &r1); });
    with_threads(2, [&] { b = load(in, &r2); });
    EXPECT_GT(r1.dropped_bad_index + r1.dropped_degenerate + r1.dropped_duplicate, 0u);
    EXPECT_GT(r1.merged_repeated_corners, 0u);
    EXPECT_EQ(r1.messages, r2.messages);
    EXPECT_EQ(r1.dropped_duplicate, r2.dropped_duplicate);
    EXPECT_TRUE(test::same_arrays(a, b)) << "level " << level;
    expect_same_for_threads(in, level == 3 ? 1000 : 100000, level == 3 ? 32767 : 1u << 20);
  }
}
