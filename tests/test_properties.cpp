// Data-driven: every mesh under data/formats and data/meshes loads with the
// counts measured in data/properties.jsonl (by two independent readers).
// Manifold files must come out unchanged with the measured topology (closed,
// boundary loops, components, Euler characteristic); non-manifold ones are
// repaired (fewer or equal faces, a report that says so, a valid mesh).
// Non-mesh files (materials, images, point sets, graphs, volumes) have
// "manifold": null and are skipped. In data/bad, files the readers accept must
// hold the measured raw counts at the soup level (which bad files are refused
// is decided and tested in test_io_bad.cpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "../kernel/src/io/readers.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "support/test_util.h"

namespace t = hmesh::test;
namespace d = hmesh::detail;
using nlohmann::json;

namespace {

std::vector<json> entries() {
  std::vector<json> r;
  std::ifstream in(t::data_path("properties.jsonl"));
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) r.push_back(json::parse(line));
  return r;
}

bool under(const std::string& path, const char* dir) { return path.rfind(dir, 0) == 0; }

}  // namespace

TEST(Properties, EveryMeshLoadsWithTheMeasuredCounts) {
  HMESH_REQUIRE_DATA();
  const auto all = entries();
  ASSERT_GT(all.size(), 100u);
  std::size_t checked = 0;
  std::set<std::string> listed;
  for (const json& e : all) {
    const std::string rel = e.at("path").get<std::string>();
    listed.insert(rel);
    if (!under(rel, "formats/") && !under(rel, "meshes/")) continue;
    if (e.at("manifold").is_null()) continue;  // not a mesh
    SCOPED_TRACE(rel);
    const std::string path = t::data_path(rel);
    const auto nv = e.at("vertices").get<std::size_t>(), nf = e.at("faces").get<std::size_t>();
    hmesh::BuildReport r;
    hmesh::Manifold m;
    try {
      m = hmesh::load(path, &r);
    } catch (const std::exception& ex) {
      ADD_FAILURE() << ex.what();
      continue;
    }
    ++checked;
    ASSERT_TRUE(hmesh::valid(m));
    EXPECT_EQ(r.input_vertices, nv);
    EXPECT_EQ(r.input_faces, nf);
    if (e.at("manifold").get<bool>()) {
      EXPECT_FALSE(r.changed()) << r.summary();
      EXPECT_EQ(m.no_vertices(), nv);
      EXPECT_EQ(m.no_faces(), nf);
      EXPECT_EQ(hmesh::closed(m), e.at("closed").get<bool>());
      EXPECT_EQ(hmesh::count_boundary_curves(m), e.at("boundary_loops").get<std::size_t>());
      EXPECT_EQ(hmesh::connected_components(m), e.at("components").get<std::size_t>());
      // The measured Euler characteristic counts referenced vertices only.
      const auto chi = static_cast<long long>(m.no_vertices() - r.isolated_vertices) -
                       static_cast<long long>(m.no_edges()) + static_cast<long long>(m.no_faces());
      EXPECT_EQ(chi, e.at("euler").get<long long>());
    } else {
      EXPECT_LE(m.no_faces(), nf);
      EXPECT_GE(m.no_vertices(), nv);
      EXPECT_TRUE(r.changed()) << "a non-manifold file came out unchanged";
    }
  }
  EXPECT_GE(checked, 60u);
  // Every mesh file on disk is described in properties.jsonl.
  for (const char* dir : {"formats", "meshes"})
    for (const auto& f : std::filesystem::recursive_directory_iterator(t::data_path(dir))) {
      if (!f.is_regular_file()) continue;
      const std::string rel = std::filesystem::relative(f.path(), t::data_dir()).string();
      EXPECT_TRUE(listed.count(rel)) << rel << " is missing from properties.jsonl";
    }
}

TEST(Properties, AcceptedBadFilesHoldTheMeasuredRawCounts) {
  HMESH_REQUIRE_DATA();
  std::size_t checked = 0;
  for (const json& e : entries()) {
    const std::string rel = e.at("path").get<std::string>();
    if (!under(rel, "bad/") || !e.contains("faces") || e.value("parse_error", false)) continue;
    SCOPED_TRACE(rel);
    d::PolygonSoup s;
    try {
      s = d::read_soup(t::data_path(rel));
    } catch (const hmesh::IoError&) {
      continue;  // refused on purpose: see kTable in test_io_bad.cpp
    }
    ++checked;
    EXPECT_EQ(s.positions.size(), e.at("vertices").get<std::size_t>());
    EXPECT_EQ(s.no_faces(), e.at("faces").get<std::size_t>());
  }
  EXPECT_GE(checked, 25u);
}
