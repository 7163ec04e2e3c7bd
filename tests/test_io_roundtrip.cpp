// Savers: every format written and read back gives the same mesh (positions
// exact except STL's float32), with a compacted numbering and the saved mesh
// untouched; saves are atomic; loads and saves do not depend on the thread
// count. An opt-in timing test (HMESH_IO_PERF=1) measures a 1.4 M-vertex mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../kernel/src/io/readers.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

namespace d = hmesh::detail;
namespace t = hmesh::test;
namespace fs = std::filesystem;
using hmesh::Manifold;
using hmesh::Vec3;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

/// Faces of the compacted mesh, each rotated to start at its smallest index
/// (a loaded face may start at another corner), in face order.
std::vector<std::vector<std::uint32_t>> normalised_faces(const d::PolygonSoup& s) {
  std::vector<std::vector<std::uint32_t>> f;
  for (std::size_t i = 0; i < s.no_faces(); ++i) {
    std::vector<std::uint32_t> c(s.indices.begin() + s.offsets[i], s.indices.begin() + s.offsets[i + 1]);
    std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
    f.push_back(std::move(c));
  }
  return f;
}

struct Format {
  const char* name;
  const char* ext;
  void (*save)(const std::string&, const Manifold&);
};
const Format kExact[] = {
    {"obj", ".obj", [](const std::string& p, const Manifold& m) { hmesh::obj_save(p, m); }},
    {"off", ".off", [](const std::string& p, const Manifold& m) { hmesh::off_save(p, m); }},
    {"x3d", ".x3d", [](const std::string& p, const Manifold& m) { hmesh::x3d_save(p, m); }},
    {"ply_binary", ".ply", [](const std::string& p, const Manifold& m) { hmesh::ply_save(p, m, true); }},
    {"ply_ascii", ".ply", [](const std::string& p, const Manifold& m) { hmesh::ply_save(p, m, false); }},
    {"stl_ascii", ".stl", [](const std::string& p, const Manifold& m) { hmesh::stl_save(p, m, false); }},
};

/// Positions that need all 17 significant digits.
Manifold awkward_icosphere() {
  Manifold m = hmesh::shapes::icosphere(2);
  for (hmesh::VertexID v : m.vertices()) m.pos(v) = m.pos(v).cwiseProduct(Vec3(1.0 / 3.0, 1e300, 1e-310));
  return m;
}

}  // namespace

TEST(RoundTrip, EveryShapeEveryExactFormat) {
  const auto dir = t::temp_dir();
  std::vector<hmesh::shapes::ShapeCase> shapes = hmesh::shapes::all_shapes();
  shapes.push_back({"awkward_icosphere", awkward_icosphere, true});
  for (const auto& sc : shapes) {
    const Manifold m = sc.make();
    if (m.no_vertices() == 0) continue;  // the empty mesh: see EmptyMesh below
    const d::PolygonSoup want = d::compact_soup(m);
    for (const Format& f : kExact) {
      // ASCII STL keeps positions exactly but not isolated vertices, and
      // splits polygons: only for triangle meshes without isolated vertices.
      const bool stl = std::string(f.ext) == ".stl";
      if (stl) {
        bool tri = true;
        for (std::size_t i = 0; i < want.no_faces(); ++i) tri &= want.offsets[i + 1] - want.offsets[i] == 3;
        std::vector<char> used(want.positions.size(), 0);
        for (auto i : want.indices) used[i] = 1;
        if (!tri || std::count(used.begin(), used.end(), 0) > 0) continue;
        // Split vertex copies share a position: STL would weld them again.
        std::vector<Vec3> ps = want.positions;
        std::sort(ps.begin(), ps.end(), [](const Vec3& a, const Vec3& b) {
          return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
        });
        if (std::adjacent_find(ps.begin(), ps.end()) != ps.end()) continue;
      }
      SCOPED_TRACE(sc.name + " " + f.name);
      const std::string path = (dir / (sc.name + "_" + f.name + f.ext)).string();
      const Manifold before = m;
      f.save(path, m);
      EXPECT_TRUE(t::same_arrays(before, m)) << "saving changed the mesh";
      hmesh::BuildReport r;
      const Manifold back = hmesh::load(path, &r);
      EXPECT_FALSE(r.changed()) << r.summary();
      ASSERT_TRUE(hmesh::valid(back));
      EXPECT_EQ(back.no_vertices(), m.no_vertices());
      EXPECT_EQ(back.no_faces(), m.no_faces());
      const d::PolygonSoup got = d::compact_soup(back);
      if (!stl) {
        EXPECT_TRUE(t::same_bytes(got.positions, want.positions));
        EXPECT_EQ(normalised_faces(got), normalised_faces(want));
      } else {
        // Welding renumbers by first occurrence; compare geometry per face.
        ASSERT_EQ(got.no_faces(), want.no_faces());
        for (std::size_t i = 0; i < want.no_faces(); ++i)
          for (int k = 0; k < 3; ++k) {
            const Vec3& a = got.positions[got.indices[3 * i + k]];
            bool found = false;
            for (int j = 0; j < 3; ++j) found |= a == want.positions[want.indices[3 * i + j]];
            EXPECT_TRUE(found);
          }
      }
    }
  }
}

TEST(RoundTrip, BinaryStlIsFloat32AndFanTriangulated) {
  const auto dir = t::temp_dir();
  for (const auto& sc : hmesh::shapes::all_shapes()) {
    const Manifold m = sc.make();
    const d::PolygonSoup want = d::compact_soup(m);
    std::size_t tris = 0;
    for (std::size_t i = 0; i < want.no_faces(); ++i) tris += want.offsets[i + 1] - want.offsets[i] - 2;
    if (tris == 0) continue;
    SCOPED_TRACE(sc.name);
    const std::string path = (dir / (sc.name + ".stl")).string();
    hmesh::stl_save(path, m);
    EXPECT_EQ(fs::file_size(path), 84 + 50 * tris);
    const d::PolygonSoup got = d::read_stl(path);
    EXPECT_EQ(got.no_faces(), tris);
    // Every welded position is some vertex rounded to float32.
    for (const Vec3& p : got.positions) {
      bool found = false;
      for (const Vec3& q : want.positions) found |= p == q.cast<float>().cast<double>();
      EXPECT_TRUE(found);
    }
  }
}

TEST(RoundTrip, CompactsDeadElementsWithoutTouchingTheMesh) {
  Manifold m = hmesh::shapes::icosphere(1);
  ASSERT_TRUE(m.remove_face(hmesh::FaceID{3}));
  ASSERT_TRUE(m.remove_vertex(hmesh::VertexID{5}));
  ASSERT_LT(m.no_vertices(), m.no_allocated_vertices());
  const Manifold before = m;
  const auto dir = t::temp_dir();
  for (const Format& f : kExact) {
    if (std::string(f.ext) == ".stl") continue;
    SCOPED_TRACE(f.name);
    const std::string path = (dir / (std::string("holes_") + f.name + f.ext)).string();
    f.save(path, m);
    EXPECT_TRUE(t::same_arrays(before, m));
    const Manifold back = hmesh::load(path);
    EXPECT_EQ(back.no_vertices(), m.no_vertices());
    EXPECT_EQ(back.no_allocated_vertices(), m.no_vertices());
    EXPECT_EQ(back.no_faces(), m.no_faces());
    EXPECT_EQ(hmesh::count_boundary_curves(back), hmesh::count_boundary_curves(m));
    EXPECT_TRUE(t::same_bytes(d::compact_soup(back).positions, d::compact_soup(m).positions));
  }
}

// OFF, PLY and X3D can state "no vertices, no faces" and load it back as an
// empty mesh; OBJ and STL cannot tell an empty mesh from junk, so loading the
// empty files they write is an IoError.
TEST(RoundTrip, EmptyMesh) {
  const auto dir = t::temp_dir();
  const Manifold e = hmesh::shapes::empty();
  for (const char* ext : {".off", ".ply", ".x3d"}) {
    const std::string p = (dir / (std::string("empty") + ext)).string();
    hmesh::save(p, e);
    const Manifold back = hmesh::load(p);
    EXPECT_EQ(back.no_vertices(), 0u) << ext;
    EXPECT_EQ(back.no_faces(), 0u) << ext;
  }
  for (const char* ext : {".obj", ".stl"}) {
    const std::string p = (dir / (std::string("empty") + ext)).string();
    hmesh::save(p, e);
    EXPECT_THROW(hmesh::load(p), hmesh::IoError) << ext;
  }
}

TEST(AtomicSave, MissingFolderThrowsAndLeavesNothing) {
  const auto dir = t::temp_dir();
  const std::string p = (dir / "no" / "such" / "dir" / "m.obj").string();
  const Manifold m = hmesh::shapes::tetrahedron();
  for (const char* ext : {".obj", ".off", ".ply", ".x3d", ".stl"}) {
    const std::string q = p.substr(0, p.size() - 4) + ext;
    try {
      hmesh::save(q, m);
      ADD_FAILURE() << "no IoError for " << q;
    } catch (const hmesh::IoError& e) {
      EXPECT_EQ(e.file(), q);
    }
  }
  EXPECT_FALSE(fs::exists(dir / "no"));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(AtomicSave, ReplacesAnExistingFileCompletely) {
  const auto dir = t::temp_dir();
  const Manifold m = hmesh::shapes::tetrahedron();
  const fs::path target = dir / "m.obj", fresh = dir / "fresh.obj";
  std::ofstream(target) << std::string(1 << 20, 'x');  // longer than the new content
  hmesh::obj_save(target.string(), m);
  hmesh::obj_save(fresh.string(), m);
  EXPECT_EQ(slurp(target), slurp(fresh));
  EXPECT_EQ(hmesh::load(target.string()).no_faces(), m.no_faces());
  // Only the two files: no temporary left behind.
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  EXPECT_EQ(n, 2u);
}

TEST(AtomicSave, FailedRenameKeepsTheTargetAndRemovesTheTemporary) {
  const auto dir = t::temp_dir();
  const fs::path target = dir / "is_a_folder.ply";
  fs::create_directory(target);
  std::ofstream(target / "keep") << "k";
  EXPECT_THROW(hmesh::ply_save(target.string(), hmesh::shapes::cube()), hmesh::IoError);
  EXPECT_TRUE(fs::is_directory(target));
  EXPECT_TRUE(fs::exists(target / "keep"));
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  EXPECT_EQ(n, 1u) << "a temporary file was left behind";
}

TEST(Determinism, LoadsAndSavesDoNotDependOnThreads) {
  HMESH_REQUIRE_DATA();
  const char* files[] = {"meshes/closed/gel-armadillo.obj", "meshes/boundary/igl-beetle.off",
                         "formats/bunny-little_binary_le.ply", "formats/gel-small.x3d",
                         "meshes/quad_polygon/gel-arma_quads.obj", "formats/pmp-beetle-binary.off"};
  const auto dir = t::temp_dir();
  // Data files are small; this one spans several parse chunks.
  const std::string big = (dir / "big.obj").string();
  hmesh::obj_save(big, hmesh::shapes::triangle_grid(400, 400));
  ASSERT_GT(fs::file_size(big), 8u << 20);
  {
    Manifold a, b;
    hmesh::with_threads(1, [&] { a = hmesh::load(big); });
    hmesh::with_threads(2, [&] { b = hmesh::load(big); });
    EXPECT_EQ(a.no_faces(), 2u * 400u * 400u);
    EXPECT_TRUE(t::same_arrays(a, b));
  }
  for (const char* f : files) {
    SCOPED_TRACE(f);
    Manifold a, b;
    hmesh::with_threads(1, [&] { a = hmesh::load(t::data_path(f)); });
    hmesh::with_threads(2, [&] { b = hmesh::load(t::data_path(f)); });
    EXPECT_GT(a.no_faces(), 0u);
    EXPECT_TRUE(t::same_arrays(a, b));
    for (const char* ext : {".obj", ".ply", ".stl"}) {
      const fs::path p1 = dir / (std::string("t1") + ext), p2 = dir / (std::string("t2") + ext);
      hmesh::with_threads(1, [&] { hmesh::save(p1.string(), a); });
      hmesh::with_threads(2, [&] { hmesh::save(p2.string(), a); });
      EXPECT_EQ(slurp(p1), slurp(p2)) << ext;
    }
  }
}

// Opt-in timings for the targets (1.4 M vertices, 2.8 M triangles, 2
// threads): binary PLY load <= 0.3 s, OBJ load <= 1.5 s, binary PLY save <= 0.2 s.
TEST(Perf, BigMeshTimings) {
  if (!std::getenv("HMESH_IO_PERF")) GTEST_SKIP() << "set HMESH_IO_PERF=1 to run";
  const Manifold m = hmesh::shapes::triangle_grid(1183, 1183);
  ASSERT_GE(m.no_vertices(), 1400000u);
  const auto dir = t::temp_dir();
  const std::string ply = (dir / "big.ply").string(), obj = (dir / "big.obj").string();
  auto time = [](auto&& fn) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  hmesh::with_threads(2, [&] {
    const double ts = time([&] { hmesh::ply_save(ply, m); });
    const double to = time([&] { hmesh::obj_save(obj, m); });
    Manifold a, b;
    d::PolygonSoup sa, sb;
    const double tlp = time([&] { a = hmesh::ply_load(ply); });
    const double tpp = time([&] { sa = d::read_ply(ply); });
    const double tlo = time([&] { b = hmesh::obj_load(obj); });
    const double tpo = time([&] { sb = d::read_obj(obj); });
    std::printf("ply save %.3f s, obj save %.3f s\nply load %.3f s (parse %.3f s)\nobj load %.3f s (parse %.3f s)\n", ts,
                to, tlp, tpp, tlo, tpo);
    EXPECT_EQ(a.no_faces(), m.no_faces());
    EXPECT_TRUE(t::same_arrays(a, b));
  });
}
