// What the readers make of the constructs real files contain, checked at the
// polygon-soup level (before the builder) on small inline files and on the
// shared data folder; plus a few whole-mesh loads.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "../kernel/src/io/readers.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/test_util.h"

using hmesh::Vec3;
using hmesh::detail::PolygonSoup;
namespace d = hmesh::detail;
namespace t = hmesh::test;

namespace {

constexpr std::uint32_t kBad = PolygonSoup::kBadIndex;

std::vector<std::vector<std::uint32_t>> faces_of(const PolygonSoup& s) {
  std::vector<std::vector<std::uint32_t>> f;
  for (std::size_t i = 0; i < s.no_faces(); ++i)
    f.emplace_back(s.indices.begin() + s.offsets[i], s.indices.begin() + s.offsets[i + 1]);
  return f;
}

/// Faces as a sorted list of rotation-normalised corner lists (order-free comparison).
std::vector<std::vector<std::uint32_t>> face_set(const PolygonSoup& s) {
  auto f = faces_of(s);
  for (auto& c : f)
    if (!c.empty()) std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
  std::sort(f.begin(), f.end());
  return f;
}

bool same_soup(const PolygonSoup& a, const PolygonSoup& b) {
  return t::same_bytes(a.positions, b.positions) && a.offsets == b.offsets && a.indices == b.indices;
}

std::string bytes_le32(std::uint32_t v) {
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>((v >> (8 * i)) & 0xff);
  return s;
}
std::string bytes_be32(std::uint32_t v) {
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[3 - i] = static_cast<char>((v >> (8 * i)) & 0xff);
  return s;
}
std::string f32_le(float f) { return bytes_le32(std::bit_cast<std::uint32_t>(f)); }
std::string f32_be(float f) { return bytes_be32(std::bit_cast<std::uint32_t>(f)); }

}  // namespace

// ------------------------------------------------------------------- OBJ
TEST(ObjReader, TokensCommentsAndIgnoredStatements) {
  const std::string obj =
      "# comment\r\n"
      "mtllib a.mtl\r\n o thing\r\ng grp\ns 1\nusemtl m\n"
      "v 1 2 3 # trailing\n"
      "v\t4.5\t-5e-1  6\r\n"
      "v 7 8 9 1.0 0.5 0.25 0.125\n"  // w / colour after xyz
      "vt 0.5 0.5\nvn 0 0 1\nvc 1 0 0\nvp 0.1\n"
      "f 1/1/1 2/1/1 3/1/1\n"
      "f 3//1 2//1 1//1 # comment after face\n"
      "f 1/1 3/1 2/1\n"
      "l 1 2\n"
      "f -3 -2 -1";  // no final newline
  const PolygonSoup s = d::parse_obj(obj, "t.obj");
  ASSERT_EQ(s.positions.size(), 3u);
  EXPECT_EQ(s.positions[0], Vec3(1, 2, 3));
  EXPECT_EQ(s.positions[1], Vec3(4.5, -0.5, 6));
  EXPECT_EQ(s.positions[2], Vec3(7, 8, 9));
  const auto f = faces_of(s);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[0], (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(f[1], (std::vector<std::uint32_t>{2, 1, 0}));
  EXPECT_EQ(f[2], (std::vector<std::uint32_t>{0, 2, 1}));
  EXPECT_EQ(f[3], (std::vector<std::uint32_t>{0, 1, 2}));
}

TEST(ObjReader, ShortFacesAreKeptForTheBuilderAndBadIndicesMarked) {
  const PolygonSoup s = d::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1\nf 1 2\nf\nf 0 1 2\nf 1 2 -4\nf 1 2 3\n", "t.obj");
  const auto f = faces_of(s);
  ASSERT_EQ(f.size(), 6u);
  EXPECT_EQ(f[0].size(), 1u);
  EXPECT_EQ(f[1].size(), 2u);
  EXPECT_EQ(f[2].size(), 0u);
  EXPECT_EQ(f[3][0], kBad);  // OBJ is 1-based
  EXPECT_EQ(f[4][2], kBad);  // -4 with 3 vertices
  EXPECT_EQ(f[5], (std::vector<std::uint32_t>{0, 1, 2}));
}

TEST(ObjReader, PointSetWithoutFacesLoads) {
  const PolygonSoup s = d::parse_obj("v 0 0 0\nv 1 0 0\n", "t.obj");
  EXPECT_EQ(s.positions.size(), 2u);
  EXPECT_EQ(s.no_faces(), 0u);
}

// A file of several MiB so it is cut into chunks: relative indices and chunk
// joins must give exactly what absolute indices give, on 1 and 2 threads.
TEST(ObjReader, RelativeIndicesAcrossChunks) {
  std::string abs, rel;
  const int n = 400000;
  for (int i = 0; i < n; ++i) {
    const std::string v = "v " + std::to_string(i) + ".25 " + std::to_string(i % 7) + " -" + std::to_string(i % 13) + "\n";
    abs += v;
    rel += v;
    if (i >= 2) {
      abs += "f " + std::to_string(i - 1) + " " + std::to_string(i) + " " + std::to_string(i + 1) + "\n";
      rel += "f -3 -2 -1\n";
    }
  }
  ASSERT_GT(rel.size(), 8u << 20);  // at least three 4 MiB chunks
  PolygonSoup a, r1, r2;
  hmesh::with_threads(1, [&] { a = d::parse_obj(abs, "abs.obj"); r1 = d::parse_obj(rel, "rel.obj"); });
  hmesh::with_threads(2, [&] { r2 = d::parse_obj(rel, "rel.obj"); });
  EXPECT_EQ(a.positions.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(a.no_faces(), static_cast<std::size_t>(n - 2));
  EXPECT_TRUE(same_soup(a, r1));
  EXPECT_TRUE(same_soup(r1, r2));
  EXPECT_EQ(a.positions[n - 1], Vec3(n - 1 + 0.25, (n - 1) % 7, -((n - 1) % 13)));
}

TEST(ObjReader, DataVariantsAgreeWithThePlainFile) {
  HMESH_REQUIRE_DATA();
  const PolygonSoup ref = d::read_obj(t::data_path("formats/bunny-little.obj"));
  ASSERT_EQ(ref.positions.size(), 582u);
  ASSERT_EQ(ref.no_faces(), 1160u);
  for (const char* f : {"formats/bunny-little_comments.obj", "formats/bunny-little_crlf.obj",
                        "formats/bunny-little_v_vn.obj", "formats/bunny-little_vt_vn.obj",
                        "formats/bunny-little_negative_idx.obj"}) {
    SCOPED_TRACE(f);
    const PolygonSoup s = d::read_obj(t::data_path(f));
    EXPECT_TRUE(t::same_bytes(s.positions, ref.positions));
    EXPECT_EQ(face_set(s), face_set(ref));
  }
}

// ------------------------------------------------------------------- OFF
TEST(OffReader, HeaderVariantsAndExtraPerVertexData) {
  struct Case { const char* text; };
  const Case cases[] = {
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"OFF\n# comment\n\n3 1\n\n0 0 0\n1 0 0 # c\n0 1 0\n3 0 1 2 255 0 0\n"},
      {"COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n"},
      {"NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"},
      {"CNOFF\n3 1 0\n0 0 0 0 0 1 1 1 1 1\n1 0 0 0 0 1 1 1 1 1\n0 1 0 0 0 1 1 1 1 1\n3 0 1 2\n"},
      {"STOFF\n3 1 0\n0 0 0 0.5 0.5\n1 0 0 0.5 0.5\n0 1 0 0.5 0.5\n3 0 1 2\n"},
      {"OFF\r\n3 1 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3\r\n0\r\n1\r\n2\r\n"},  // face over several lines
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const PolygonSoup s = d::parse_off(c.text, "t.off");
    ASSERT_EQ(s.positions.size(), 3u);
    EXPECT_EQ(s.positions[1], Vec3(1, 0, 0));
    EXPECT_EQ(s.positions[2], Vec3(0, 1, 0));
    ASSERT_EQ(s.no_faces(), 1u);
    EXPECT_EQ(faces_of(s)[0], (std::vector<std::uint32_t>{0, 1, 2}));
  }
}

// Big regular files take the parallel line path; a comment line or a face
// spread over lines makes the reader fall back to the serial tokenizer. Both
// must give the same soup, on any thread count.
TEST(OffReader, ParallelLinePathEqualsSerialPath) {
  const int n = 300000;
  std::string head = "OFF\n" + std::to_string(n) + " " + std::to_string(n - 2) + " 0\n", verts, faces, faces_split;
  for (int i = 0; i < n; ++i)
    verts += std::to_string(i) + ".5 " + std::to_string(i % 11) + " " + std::to_string(-i % 5) + " 0.1 0.2 0.3\n";
  for (int i = 0; i + 2 < n; ++i) {
    const std::string a = std::to_string(i), b = std::to_string(i + 1), c = std::to_string(i + 2);
    faces += "3 " + a + " " + b + " " + c + " 255 0 0\n";
    faces_split += "3 " + a + "\n" + b + " " + c + " 255 0 0\n";
  }
  const std::string regular = head + verts + faces;
  ASSERT_GT(regular.size(), 12u << 20);
  PolygonSoup a1, a2, b, c;
  hmesh::with_threads(1, [&] { a1 = d::parse_off(regular, "r.off"); });
  hmesh::with_threads(2, [&] {
    a2 = d::parse_off(regular, "r.off");
    b = d::parse_off(head + "# comment\n" + verts + faces, "c.off");
    c = d::parse_off(head + verts + faces_split, "s.off");
  });
  ASSERT_EQ(a1.positions.size(), static_cast<std::size_t>(n));
  ASSERT_EQ(a1.no_faces(), static_cast<std::size_t>(n - 2));
  EXPECT_EQ(a1.positions[n - 1], Vec3(n - 1 + 0.5, (n - 1) % 11, -((n - 1) % 5)));
  EXPECT_EQ(faces_of(a1)[n - 3], (std::vector<std::uint32_t>{static_cast<std::uint32_t>(n - 3), static_cast<std::uint32_t>(n - 2), static_cast<std::uint32_t>(n - 1)}));
  EXPECT_TRUE(same_soup(a1, a2));
  EXPECT_TRUE(same_soup(a1, b));
  EXPECT_TRUE(same_soup(a1, c));
}

TEST(OffReader, FacesSpreadOverLinesMatchCounts) {
  HMESH_REQUIRE_DATA();
  const PolygonSoup s = d::read_off(t::data_path("formats/igl-inspired_mesh_quads_Smooth.off"));
  EXPECT_EQ(s.positions.size(), 1963u);
  ASSERT_EQ(s.no_faces(), 1838u);
  for (const auto& f : faces_of(s)) {
    EXPECT_EQ(f.size(), 4u);
    for (auto i : f) EXPECT_LT(i, 1963u);
  }
}

TEST(OffReader, BinaryPmpBeetle) {
  HMESH_REQUIRE_DATA();
  const std::string path = t::data_path("formats/pmp-beetle-binary.off");
  const PolygonSoup s = d::read_off(path);
  ASSERT_EQ(s.positions.size(), 5105u);
  ASSERT_EQ(s.no_faces(), 9664u);
  // Derived from the bytes: 11-byte header, 3 int32 counts, then float32 xyz.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_EQ(bytes.size(), 11u + 12u + 5105u * 12u + 9664u * 16u);
  float x0;
  std::memcpy(&x0, bytes.data() + 23, 4);
  EXPECT_EQ(s.positions[0][0], static_cast<double>(x0));
  for (auto i : s.indices) EXPECT_LT(i, 5105u);
}

TEST(OffReader, BinaryBigEndianAndGeomviewColourCount) {
  auto make = [](bool be, bool colour) {
    auto i32 = be ? bytes_be32 : bytes_le32;
    auto f32 = be ? f32_be : f32_le;
    std::string s = "OFF BINARY\n" + i32(3) + i32(1) + i32(0);
    for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) s += f32(v);
    s += i32(3) + i32(0) + i32(1) + i32(2);
    if (colour) s += i32(1) + f32(0.5f);
    return s;
  };
  for (bool be : {false, true})
    for (bool colour : {false, true}) {
      SCOPED_TRACE(std::to_string(be) + std::to_string(colour));
      const PolygonSoup s = d::parse_off(make(be, colour), "b.off");
      ASSERT_EQ(s.positions.size(), 3u);
      EXPECT_EQ(s.positions[1], Vec3(1, 0, 0));
      ASSERT_EQ(s.no_faces(), 1u);
      EXPECT_EQ(faces_of(s)[0], (std::vector<std::uint32_t>{0, 1, 2}));
    }
}

// ------------------------------------------------------------------- PLY
TEST(PlyReader, AllScalarTypeNamesAnyOrderAndSkippedElements) {
  const std::string ply =
      "ply\r\nformat ascii 1.0\r\ncomment hi\r\nobj_info x\r\n"
      "element material 1\nproperty uchar r\nproperty list ushort float coeffs\n"
      "element vertex 3\nproperty int16 id\nproperty double z\nproperty list int8 uint8 lst\n"
      "property float32 x\nproperty float64 y\nproperty uint32 u\n"
      "element edge 2\nproperty int vertex1\nproperty int vertex2\n"
      "element face 2\nproperty char flag\nproperty list uint16 uint16 vertex_index\nproperty short s\n"
      "end_header\n"
      "7 2 0.25 0.5\n"
      "1 3 0 0 1.5 9\n"
      "2 4 2 5 6 2 0.5 9\n"
      "3 5 0 -1 4.0e0 9\n"
      "0 1\n1 2\n"
      "1 3 0 1 2 -4\n"
      "0 4 2 1 0 7 3\n";
  const PolygonSoup s = d::parse_ply(ply, "t.ply");
  ASSERT_EQ(s.positions.size(), 3u);
  EXPECT_EQ(s.positions[0], Vec3(0, 1.5, 3));
  EXPECT_EQ(s.positions[1], Vec3(2, 0.5, 4));
  EXPECT_EQ(s.positions[2], Vec3(-1, 4, 5));
  const auto f = faces_of(s);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0], (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(f[1], (std::vector<std::uint32_t>{2, 1, 0, 7}));
}

namespace {
/// The same small mesh as binary PLY of either byte order, with a leading
/// per-face property and a face list of uint8 counts / int32 indices.
std::string binary_ply(bool big, bool quads) {
  auto i32 = big ? bytes_be32 : bytes_le32;
  auto f32 = big ? f32_be : f32_le;
  std::string s = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                  "property uchar red\nelement face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\n"
                  "end_header\n";
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5f}};
  for (const auto& p : v) s += f32(p[0]) + f32(p[1]) + f32(p[2]) + std::string(1, '\x7f');
  if (quads) {
    s += std::string(1, '\1') + std::string(1, '\4') + i32(0) + i32(1) + i32(2) + i32(3);
    s += std::string(1, '\1') + std::string(1, '\3') + i32(0) + i32(2) + i32(static_cast<std::uint32_t>(-7));
  } else {
    s += std::string(1, '\1') + std::string(1, '\3') + i32(0) + i32(1) + i32(2);
    s += std::string(1, '\1') + std::string(1, '\3') + i32(0) + i32(2) + i32(static_cast<std::uint32_t>(-7));
  }
  return s;
}
}  // namespace

TEST(PlyReader, BinaryBothEndiansTrianglesAndPolygons) {
  for (bool big : {false, true})
    for (bool quads : {false, true}) {
      SCOPED_TRACE(std::to_string(big) + std::to_string(quads));
      const PolygonSoup s = d::parse_ply(binary_ply(big, quads), "b.ply");
      ASSERT_EQ(s.positions.size(), 4u);
      EXPECT_EQ(s.positions[3], Vec3(0, 1, 0.5));
      const auto f = faces_of(s);
      ASSERT_EQ(f.size(), 2u);
      EXPECT_EQ(f[0].size(), quads ? 4u : 3u);
      EXPECT_EQ(f[1], (std::vector<std::uint32_t>{0, 2, kBad}));  // -7 is no index
    }
}

TEST(PlyReader, BunnyInAsciiAndBothBinaryOrders) {
  HMESH_REQUIRE_DATA();
  const PolygonSoup a = d::read_ply(t::data_path("formats/bunny-little_ascii.ply"));
  const PolygonSoup le = d::read_ply(t::data_path("formats/bunny-little_binary_le.ply"));
  const PolygonSoup be = d::read_ply(t::data_path("formats/bunny-little_binary_be.ply"));
  ASSERT_EQ(a.positions.size(), 582u);
  ASSERT_EQ(a.no_faces(), 1160u);
  EXPECT_TRUE(same_soup(le, be));
  EXPECT_EQ(a.indices, le.indices);
  ASSERT_EQ(le.positions.size(), a.positions.size());
  for (std::size_t i = 0; i < a.positions.size(); ++i)
    for (int k = 0; k < 3; ++k)  // the binary files hold the ASCII values rounded to float32
      EXPECT_EQ(le.positions[i][k], static_cast<double>(static_cast<float>(a.positions[i][k])));
}

TEST(PlyReader, OpenMeshFilesWithExtraElementsAndListProperties) {
  HMESH_REQUIRE_DATA();
  // Each pair holds the same cube: the binary must match the ASCII one.
  const std::pair<const char*, const char*> pairs[] = {
      {"formats/om-cube-minimal-custom_props.ply", "formats/om-cube-minimal-custom_props-binary.ply"},
      {"formats/om-cube-minimal-extra-elements.ply", "formats/om-cube-minimal-extra-elements-binary.ply"},
  };
  for (const auto& [ascii, binary] : pairs) {
    SCOPED_TRACE(ascii);
    const PolygonSoup a = d::read_ply(t::data_path(ascii));
    const PolygonSoup b = d::read_ply(t::data_path(binary));
    EXPECT_EQ(a.positions.size(), 8u);
    EXPECT_EQ(a.no_faces(), 6u);
    EXPECT_EQ(a.indices, b.indices);
    ASSERT_EQ(a.positions.size(), b.positions.size());
    for (std::size_t i = 0; i < a.positions.size(); ++i)
      EXPECT_EQ(b.positions[i], a.positions[i].cast<float>().cast<double>());
  }
}

// ------------------------------------------------------------------- X3D
TEST(X3dReader, AttributeOrderQuotesCommasAndNesting) {
  const std::string x =
      "<?xml version='1.0'?>\n<!-- <IndexedFaceSet coordIndex='9 9 9'/> -->\n"
      "<X3D><Scene><Shape>\n"
      "<IndexedFaceSet solid='false'\n  coordIndex = ' 0, 1, 2, -1,\n 0 2 3 ' creaseAngle=\"0.5\">\n"
      "  <Coordinate DEF=\"C\" point=\"0 0 0, 1 0 0, 1 1 0, 0,1,0\"/>\n"
      "</IndexedFaceSet></Shape>\n"
      "<Shape><IndexedTriangleSet index=\"0 1 2\"><Coordinate USE='C'/></IndexedTriangleSet></Shape>\n"
      "</Scene></X3D>\n";
  const PolygonSoup s = d::parse_x3d(x, "t.x3d");
  ASSERT_EQ(s.positions.size(), 4u);  // the USE shares the DEF's points
  EXPECT_EQ(s.positions[3], Vec3(0, 1, 0));
  const auto f = faces_of(s);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0], (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(f[1], (std::vector<std::uint32_t>{0, 2, 3}));  // last face without -1
  EXPECT_EQ(f[2], (std::vector<std::uint32_t>{0, 1, 2}));
}

TEST(X3dReader, TwoShapesGetSeparateVertexRanges) {
  const std::string x =
      "<X3D><Scene>"
      "<Shape><IndexedFaceSet coordIndex='0 1 2 -1 0 1 5 -1'><Coordinate point='0 0 0 1 0 0 0 1 0'/></IndexedFaceSet></Shape>"
      "<Shape><IndexedFaceSet coordIndex='2 1 0'><Coordinate point='5 0 0 6 0 0 5 1 0'/></IndexedFaceSet></Shape>"
      "</Scene></X3D>";
  const PolygonSoup s = d::parse_x3d(x, "t.x3d");
  ASSERT_EQ(s.positions.size(), 6u);
  const auto f = faces_of(s);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[1][2], kBad);  // 5 is beyond the first Coordinate's 3 points
  EXPECT_EQ(f[2], (std::vector<std::uint32_t>{5, 4, 3}));
}

TEST(X3dReader, GelFilesCoordinateBeforeTheFaceSet) {
  HMESH_REQUIRE_DATA();
  const PolygonSoup s = d::read_x3d(t::data_path("formats/gel-bunny-little.x3d"));
  const PolygonSoup obj = d::read_obj(t::data_path("formats/bunny-little.obj"));
  // The OBJ copies the X3D's decimal strings, so the doubles are identical.
  EXPECT_TRUE(same_soup(s, obj));
}

// ------------------------------------------------------------------- STL
TEST(StlReader, AsciiWeldsInOrderOfFirstOccurrence) {
  const std::string stl =
      "solid test name with spaces\n"
      "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n"
      "facet normal 0 0 1\n outer loop\n  vertex 1 0 0\n  vertex 1 1 0\n  vertex 0 1 0\n endloop\nendfacet\n"
      "facet normal 0 0 -1\n outer loop\n  vertex -0 0 0\n  vertex 0 1 0\n  vertex 0 0 -1\n endloop\nendfacet\n"
      "endsolid test\n";
  const PolygonSoup s = d::parse_stl(stl, "t.stl");
  ASSERT_EQ(s.positions.size(), 5u);
  EXPECT_EQ(s.positions[3], Vec3(1, 1, 0));
  EXPECT_EQ(s.positions[4], Vec3(0, 0, -1));
  const auto f = faces_of(s);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[1], (std::vector<std::uint32_t>{1, 3, 2}));
  EXPECT_EQ(f[2], (std::vector<std::uint32_t>{0, 2, 4}));  // -0 welds with +0
}

TEST(StlReader, BinaryEvenWhenItStartsWithSolid) {
  std::string b = "solid but binary";
  b.resize(80, ' ');
  b += bytes_le32(2);
  const float tri[2][9] = {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {1, 0, 0, 1, 1, 0, 0, 1, 0}};
  for (const auto& tr : tri) {
    for (int k = 0; k < 3; ++k) b += f32_le(0);  // normal
    for (float v : tr) b += f32_le(v);
    b += std::string(2, '\0');
  }
  ASSERT_EQ(b.size(), 84u + 100u);
  const PolygonSoup s = d::parse_stl(b, "b.stl");
  ASSERT_EQ(s.positions.size(), 4u);
  EXPECT_EQ(faces_of(s)[1], (std::vector<std::uint32_t>{1, 3, 2}));
}

TEST(StlReader, FacetOnOneLine) {
  const PolygonSoup s = d::parse_stl(
      "solid x\nfacet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 vertex 0 1 0 endloop endfacet\nendsolid x\n",
      "o.stl");
  EXPECT_EQ(s.positions.size(), 3u);
  EXPECT_EQ(s.no_faces(), 1u);
}

// ------------------------------------------------------- whole-mesh loads
TEST(Load, EveryFormatOfTheBunnyGivesTheSameMesh) {
  HMESH_REQUIRE_DATA();
  const hmesh::Manifold ref = hmesh::load(t::data_path("formats/bunny-little.obj"));
  ASSERT_TRUE(hmesh::valid(ref));
  EXPECT_EQ(ref.no_vertices(), 582u);
  EXPECT_EQ(ref.no_faces(), 1160u);
  for (const char* f : {"formats/bunny-little.off", "formats/gel-bunny-little.x3d", "formats/bunny-little_ascii.ply",
                        "formats/bunny-little_comments.off", "formats/bunny-little_crlf.obj"}) {
    SCOPED_TRACE(f);
    hmesh::BuildReport r;
    const hmesh::Manifold m = hmesh::load(t::data_path(f), &r);
    EXPECT_FALSE(r.changed()) << r.summary();
    EXPECT_TRUE(t::same_arrays(m, ref));
  }
}

TEST(Load, ExtensionIsCaseInsensitiveAndUnknownOnesAreRefused) {
  const auto dir = t::temp_dir();
  const std::string p = (dir / "TRI.OBJ").string();
  std::ofstream(p) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_EQ(hmesh::load(p).no_faces(), 1u);
  const std::string q = (dir / "tri.xyz").string();
  std::ofstream(q) << "0 0 0\n";
  try {
    hmesh::load(q);
    FAIL() << "no IoError";
  } catch (const hmesh::IoError& e) {
    EXPECT_EQ(e.file(), q);
    EXPECT_NE(e.reason().find("extension"), std::string::npos);
  }
  EXPECT_THROW(hmesh::load((dir / "missing.obj").string()), hmesh::IoError);
}
