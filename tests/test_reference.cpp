// Parity with GEL on load: for every mesh with a GEL reference result in
// shared/reference/gel/, our loader gives the same counts, closedness,
// boundary curves, bounding box and area, and the same volume for closed
// meshes. GEL renumbers vertices on load (see the reference README); we keep
// the file order, so nothing here compares by index.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "support/test_util.h"

using namespace hmesh;
using test::rel_err;
namespace fs = std::filesystem;

namespace {
fs::path reference_dir() {
  const std::string d = test::data_dir();
  if (d.empty()) return {};
  const fs::path r = fs::path(d).parent_path() / "reference" / "gel";
  return fs::is_directory(r) ? r : fs::path{};
}

}  // namespace

TEST(GelParity, LoadMatchesGelOnEveryReferenceMesh) {
  HMESH_REQUIRE_DATA();
  const fs::path ref = reference_dir();
  if (ref.empty()) GTEST_SKIP() << "no shared/reference/gel";
  int checked = 0;
  for (const auto& cat : fs::directory_iterator(ref)) {
    if (!cat.is_directory()) continue;
    for (const auto& entry : fs::directory_iterator(cat.path())) {
      if (entry.path().extension() != ".json") continue;
      std::ifstream in(entry.path());
      const nlohmann::json j = nlohmann::json::parse(in);
      const std::string rel = j.at("mesh");
      const nlohmann::json& g = j.at("load");
      SCOPED_TRACE(rel);
      BuildReport report;
      const Manifold m = load(test::data_path("meshes/" + rel), &report);
      EXPECT_TRUE(valid(m));
      EXPECT_EQ(m.no_faces(), g.at("faces").get<std::size_t>());
      EXPECT_EQ(m.no_edges(), g.at("edges").get<std::size_t>());
      // GEL drops unreferenced vertices; we keep them (isolated).
      EXPECT_EQ(m.no_vertices() - report.isolated_vertices, g.at("vertices").get<std::size_t>());
      EXPECT_EQ(closed(m), g.at("closed").get<bool>());
      EXPECT_EQ(count_boundary_curves(m), g.at("boundary_curves").get<std::size_t>());
      EXPECT_LT(rel_err(area(m), g.at("area").get<double>()), 1e-9);
      if (g.contains("volume")) {
        // GEL ear-clips polygons, we use each face's centroid fan: equal for
        // planar faces; non-planar polygons may differ slightly.
        const double tol = g.at("max_face_degree").get<int>() == 3 ? 1e-9 : 5e-3;  // arma_quads: 0.15%
        EXPECT_LT(rel_err(volume(m), g.at("volume").get<double>()), tol);
      }
      if (report.isolated_vertices == 0) {
        const auto [lo, hi] = bbox(m);
        for (int k = 0; k < 3; ++k) {
          EXPECT_DOUBLE_EQ(lo[k], g.at("bbox_min")[k].get<double>());
          EXPECT_DOUBLE_EQ(hi[k], g.at("bbox_max")[k].get<double>());
        }
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 40);
}
