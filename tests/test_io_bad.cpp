// Bad input: every file in data/bad either loads (the builder repairs and
// reports) or throws IoError naming the file, the place and the reason. The
// table below is the decision per file; the test enumerates the folder, so a
// new file without an entry fails. Also: truncation of valid files at every
// length and byte corruption never crash (run under ASan), and declared counts
// far beyond the file size are refused before anything is allocated.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "../kernel/src/io/readers.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "support/test_util.h"

namespace d = hmesh::detail;
namespace t = hmesh::test;
using hmesh::IoError;

namespace {

enum class Where { kLine, kByte, kNone };

struct Expect {
  const char* file;
  /// nullptr: loads (repaired as needed). Otherwise a substring of the reason.
  const char* error;
  Where where = Where::kNone;
};

// The decision for every file in data/bad. Why some are errors and others not:
// a defect the builder can repair (bad index, short or duplicate face,
// non-manifold) loads and is reported; anything that leaves the geometry
// unknown (non-finite or non-numeric coordinates, truncation against a
// declared count, encoding problems, absurd counts) is an error. OBJ has no
// counts, so an OBJ cut inside a face line is indistinguishable from a file
// with a 2-corner face: it loads and the builder drops that face.
const Expect kTable[] = {
    {"bowtie_two_tets.off", nullptr},
    {"bowtie_vertex.obj", nullptr},
    {"collinear_quad.off", nullptr},
    {"duplicated_face.obj", nullptr},
    {"duplicated_face_flipped.obj", nullptr},
    {"duplicated_vertices_soup_cube.obj", nullptr},
    {"empty.obj", "empty file"},
    {"empty.off", "empty file"},
    {"empty.ply", "empty file"},
    {"empty.x3d", "empty file"},
    {"faces_with_1_and_2_vertices.obj", nullptr},
    {"garbage.obj", "NUL byte", Where::kLine},
    {"garbage.off", "not an OFF file", Where::kLine},
    {"garbage.ply", "not a PLY file", Where::kLine},
    {"garbage.x3d", "NUL byte", Where::kLine},
    {"garbage_after_ply_header.ply", "truncated file or wrong count", Where::kByte},
    {"header_only.off", "truncated header", Where::kLine},
    {"header_only.ply", "truncated file or wrong count", Where::kLine},
    {"inconsistent_orientation.obj", nullptr},
    {"index_huge.off", nullptr},
    {"index_negative.off", nullptr},
    {"index_negative_beyond_start.obj", nullptr},
    {"index_out_of_range.obj", nullptr},
    {"index_out_of_range.off", nullptr},
    {"index_out_of_range.x3d", nullptr},
    {"index_out_of_range_binary.ply", nullptr},
    {"index_zero.obj", nullptr},
    {"inverted_normals_cube.obj", nullptr},
    {"isolated_vertices.obj", nullptr},
    {"mobius_strip.obj", nullptr},
    {"nan_inf.obj", "non-finite", Where::kLine},
    {"nan_inf.off", "non-finite", Where::kLine},
    {"nan_inf_binary.ply", "non-finite", Where::kByte},
    {"nonmanifold_edge_3faces.obj", nullptr},
    {"nonmanifold_edge_4faces_two_tets.off", nullptr},
    {"nonnumeric_coords.obj", "non-numeric", Where::kLine},
    {"nul_bytes.obj", "NUL byte", Where::kLine},
    {"obj_long_line.obj", nullptr},
    {"octahedron_reference.obj", nullptr},
    {"off_bad_keyword.off", "not an OFF file", Where::kLine},
    {"off_count_2pow31.off", "cannot fit", Where::kLine},
    {"off_face_degree_huge.off", nullptr},  // the huge face is past the 3 declared ones
    {"off_negative_counts.off", "cannot fit", Where::kLine},
    {"ply_bad_magic.ply", "not a PLY file", Where::kLine},
    {"ply_face_count_uint32max.ply", "truncated file or wrong count", Where::kByte},
    {"ply_list_count_255.ply", "truncated list", Where::kByte},
    {"ply_list_count_negative.ply", "negative list count", Where::kByte},
    {"ply_negative_count.ply", "negative count", Where::kLine},
    {"ply_no_end_header.ply", "no end_header", Where::kNone},
    {"ply_unknown_format.ply", "unknown PLY format", Where::kLine},
    {"ply_vertex_count_2pow31.ply", "truncated file or wrong count", Where::kByte},
    {"ply_vertex_count_2pow31_ascii.ply", "truncated file or wrong count", Where::kLine},
    {"repeated_vertex_in_face.obj", nullptr},
    {"self_intersecting_octahedron.obj", nullptr},
    {"self_intersecting_two_tets.obj", nullptr},
    {"truncated.x3d", "truncated", Where::kLine},
    {"truncated_ascii.ply", "truncated", Where::kLine},
    {"truncated_binary.ply", "truncated", Where::kByte},
    {"truncated_faces.off", "truncated", Where::kLine},
    {"truncated_header.ply", "truncated", Where::kNone},
    {"truncated_mid_face.obj", nullptr},
    {"truncated_mid_vertex.obj", "fewer than 3 coordinates", Where::kLine},
    {"truncated_vertices.off", "truncated vertex list", Where::kLine},
    {"utf16le.obj", "UTF-16", Where::kNone},
    {"whitespace_only.obj", "no vertices or faces", Where::kNone},
    {"x3d_no_coordinate.x3d", "without a Coordinate", Where::kLine},
    {"x3d_odd_point_count.x3d", "not a multiple of 3", Where::kLine},
    {"zero_area_face_closed.obj", nullptr},
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

std::uint64_t count_lines(const std::string& s) {
  return 1 + static_cast<std::uint64_t>(std::count(s.begin(), s.end(), '\n'));
}

/// Parse from an exactly sized heap copy, so ASan sees any read past the end.
d::PolygonSoup parse_exact(const std::string& ext, const std::string& bytes) {
  std::unique_ptr<char[]> buf(new char[std::max<std::size_t>(bytes.size(), 1)]);
  std::memcpy(buf.get(), bytes.data(), bytes.size());
  const std::string_view v(buf.get(), bytes.size());
  if (ext == ".obj") return d::parse_obj(v, "x" + ext);
  if (ext == ".off") return d::parse_off(v, "x" + ext);
  if (ext == ".ply") return d::parse_ply(v, "x" + ext);
  if (ext == ".x3d") return d::parse_x3d(v, "x" + ext);
  return d::parse_stl(v, "x" + ext);
}

}  // namespace

TEST(BadFiles, EveryFileIsInTheTable) {
  HMESH_REQUIRE_DATA();
  std::map<std::string, const Expect*> table;
  for (const Expect& e : kTable) table[e.file] = &e;
  std::size_t seen = 0;
  for (const auto& entry : std::filesystem::directory_iterator(t::data_path("bad"))) {
    const std::string name = entry.path().filename().string();
    EXPECT_TRUE(table.count(name)) << name << " is not in kTable: decide whether it loads or fails";
    ++seen;
  }
  EXPECT_EQ(seen, table.size()) << "kTable names files that are not in data/bad";
}

TEST(BadFiles, EachLoadsOrFailsAsDecided) {
  HMESH_REQUIRE_DATA();
  for (const Expect& x : kTable) {
    const std::string path = t::data_path(std::string("bad/") + x.file);
    SCOPED_TRACE(path);
    if (!std::filesystem::exists(path)) continue;  // reported by EveryFileIsInTheTable
    if (!x.error) {
      hmesh::BuildReport r;
      const d::PolygonSoup soup = d::read_soup(path);
      const hmesh::Manifold m = hmesh::load(path, &r);
      EXPECT_TRUE(hmesh::valid(m));
      EXPECT_EQ(r.input_vertices, soup.positions.size());
      EXPECT_EQ(r.input_faces, soup.no_faces());
      // Every vertex record stays (isolated ones too); splits only add copies.
      EXPECT_EQ(m.no_vertices(), soup.positions.size() + r.split_vertices);
      EXPECT_LE(m.no_faces(), soup.no_faces());
      if (m.no_faces() < soup.no_faces()) {
        EXPECT_TRUE(r.changed()) << "faces were dropped silently";
      }
      continue;
    }
    try {
      hmesh::load(path);
      ADD_FAILURE() << "loaded, expected an IoError containing '" << x.error << "'";
    } catch (const IoError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_NE(e.reason().find(x.error), std::string::npos) << "reason: " << e.reason();
      EXPECT_NE(std::string(e.what()).find(x.file), std::string::npos) << e.what();
      const std::string bytes = slurp(path);
      switch (x.where) {
        case Where::kLine:
          EXPECT_GE(e.line(), 1u) << e.what();
          EXPECT_LE(e.line(), count_lines(bytes)) << e.what();
          break;
        case Where::kByte:
          EXPECT_NE(e.byte_offset(), IoError::kNoOffset) << e.what();
          EXPECT_LE(e.byte_offset(), bytes.size()) << e.what();
          break;
        case Where::kNone:
          break;
      }
    }
  }
}

// Places derived from the files themselves.
TEST(BadFiles, ErrorsNameTheRightLine) {
  HMESH_REQUIRE_DATA();
  auto line_of_first = [](const std::string& bytes, const std::string& needle) -> std::uint64_t {
    const auto pos = bytes.find(needle);
    if (pos == std::string::npos) return 0;
    return 1 + static_cast<std::uint64_t>(std::count(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
  };
  struct Case { const char* file; std::string needle; };
  const Case cases[] = {
      {"nul_bytes.obj", std::string(1, '\0')},
      {"nan_inf.obj", "nan"},
      {"nan_inf.off", "NaN"},
      {"nonnumeric_coords.obj", "zero"},
      {"garbage.obj", std::string(1, '\0')},
  };
  for (const Case& c : cases) {
    const std::string path = t::data_path(std::string("bad/") + c.file);
    SCOPED_TRACE(path);
    const std::string bytes = slurp(path);
    const std::uint64_t want = line_of_first(bytes, c.needle);
    ASSERT_GT(want, 0u);
    try {
      hmesh::load(path);
      ADD_FAILURE() << "no error";
    } catch (const IoError& e) {
      EXPECT_EQ(e.line(), want) << e.what();
    }
  }
  // A vertex line cut short: the error is on the file's last line.
  const std::string cut = t::data_path("bad/truncated_mid_vertex.obj");
  try {
    hmesh::load(cut);
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    const std::string bytes = slurp(cut);
    EXPECT_EQ(e.line(), count_lines(bytes) - (bytes.back() == '\n' ? 1 : 0)) << e.what();
  }
}

TEST(BadInput, NonFiniteAndOverflowingCoordinates) {
  for (const char* v : {"nan", "-inf", "Infinity", "1e400", "-1e999"}) {
    SCOPED_TRACE(v);
    const std::string obj = std::string("v 0 0 0\nv 1 0 0\nv 0 ") + v + " 0\nf 1 2 3\n";
    try {
      d::parse_obj(obj, "n.obj");
      ADD_FAILURE() << "no error";
    } catch (const IoError& e) {
      EXPECT_EQ(e.line(), 3u);
      EXPECT_NE(e.reason().find("non-finite"), std::string::npos) << e.what();
    }
    const std::string off = std::string("OFF\n3 1 0\n0 0 0\n1 0 0\n0 ") + v + " 0\n3 0 1 2\n";
    EXPECT_THROW(d::parse_off(off, "n.off"), IoError);
    const std::string ply = std::string("ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                                        "property double z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                        "end_header\n0 0 0\n1 0 0\n0 ") + v + " 0\n3 0 1 2\n";
    EXPECT_THROW(d::parse_ply(ply, "n.ply"), IoError);
    const std::string x3d = std::string("<X3D><IndexedFaceSet coordIndex='0 1 2'><Coordinate point='0 0 0 1 0 0 0 ") + v +
                            " 0'/></IndexedFaceSet></X3D>";
    EXPECT_THROW(d::parse_x3d(x3d, "n.x3d"), IoError);
  }
}

TEST(BadInput, AbsurdCountsAreRefusedUpFront) {
  // Counts that could only be honoured by allocating gigabytes: each must be
  // refused by the size check (this test would run out of memory otherwise).
  EXPECT_THROW(d::parse_off("OFF\n4000000000 1 0\n0 0 0\n", "c.off"), IoError);
  EXPECT_THROW(d::parse_off("OFF\n3 2000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "c.off"), IoError);
  EXPECT_THROW(d::parse_off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2000000000 0 1 2\n", "c.off"), IoError);
  EXPECT_THROW(d::parse_ply("ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                            "property float y\nproperty float z\nend_header\n0123456789ab",
                            "c.ply"),
               IoError);
  EXPECT_THROW(d::parse_ply("ply\nformat ascii 1.0\nelement vertex 100000000\nproperty float x\nproperty float y\n"
                            "property float z\nend_header\n0 0 0\n",
                            "c.ply"),
               IoError);
  std::string stl(80, ' ');
  stl += std::string("\xff\xff\xff\x7f", 4);
  EXPECT_THROW(d::parse_stl(stl, "c.stl"), IoError);
}

TEST(BadInput, LongCommentLineIsFine) {
  std::string obj = "#" + std::string(300000, 'x') + "\nv 0 0 0\nv 1 0 0\nv 0 1 0\n#" + std::string(300000, 'y') +
                    "\nf 1 2 3\n";
  const d::PolygonSoup s = d::parse_obj(obj, "long.obj");
  EXPECT_EQ(s.positions.size(), 3u);
  EXPECT_EQ(s.no_faces(), 1u);
}

// Every prefix of a small valid file in each format, and deterministic byte
// corruptions of it: IoError or a soup, never a crash or an out-of-bounds read.
TEST(BadInput, TruncationAndCorruptionNeverCrash) {
  const std::pair<std::string, std::string> files[] = {
      {".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1/1/1 4//2 -2\n"},
      {".off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2 1 1 1\n"},
      {".ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
               "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
               "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n"},
      {".x3d", "<X3D><Scene><Shape><IndexedFaceSet coordIndex='0 2 1 -1 0 1 3 -1 1 2 3 -1 0 3 2'>"
               "<Coordinate point='0 0 0, 1 0 0, 0 1 0, 0 0 1'/></IndexedFaceSet></Shape></Scene></X3D>\n"},
      {".stl", "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
               "endsolid t\n"},
  };
  std::vector<std::pair<std::string, std::string>> all(std::begin(files), std::end(files));
  // Binary PLY and OFF, built by the savers.
  {
    const auto dir = t::temp_dir();
    const hmesh::Manifold m = hmesh::Manifold::from_triangles(
        std::vector<double>{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, std::vector<int>{0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2});
    hmesh::ply_save((dir / "b.ply").string(), m, true);
    hmesh::stl_save((dir / "b.stl").string(), m, true);
    all.emplace_back(".ply", slurp((dir / "b.ply").string()));
    all.emplace_back(".stl", slurp((dir / "b.stl").string()));
    std::string boff = "OFF BINARY\n";
    auto i32 = [&](std::uint32_t v) { boff.append(reinterpret_cast<const char*>(&v), 4); };
    auto f32 = [&](float v) { boff.append(reinterpret_cast<const char*>(&v), 4); };
    i32(3); i32(1); i32(0);
    for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) f32(v);
    i32(3); i32(0); i32(1); i32(2);
    all.emplace_back(".off", boff);
  }
  std::size_t parsed = 0, refused = 0;
  for (const auto& [ext, bytes] : all) {
    SCOPED_TRACE(ext);
    for (std::size_t n = 0; n <= bytes.size(); ++n) {
      try {
        parse_exact(ext, bytes.substr(0, n));
        ++parsed;
      } catch (const IoError&) {
        ++refused;
      }
    }
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (int k = 0; k < 400; ++k) {
      std::string c = bytes;
      for (int j = 0; j < 3; ++j) {
        h ^= h << 13, h ^= h >> 7, h ^= h << 17;
        c[h % c.size()] = static_cast<char>(h >> 32);
      }
      try {
        parse_exact(ext, c);
        ++parsed;
      } catch (const IoError&) {
        ++refused;
      }
    }
  }
  EXPECT_GT(parsed, 0u);
  EXPECT_GT(refused, 0u);
}

TEST(BadInput, ComplexCountsAreTreatedAsTruncation) {
  // The whole file is valid except that the face count promises one more face.
  try {
    d::parse_off("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "t.off");
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(e.reason().find("truncated"), std::string::npos) << e.what();
  }
  try {
    d::parse_ply("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                 "t.ply");
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(e.reason().find("truncated"), std::string::npos) << e.what();
    EXPECT_EQ(e.line(), 13u);  // the last line, holding the first face
  }
}
