#pragma once
// Helpers shared by the tests: data folder, byte comparison, temp files.
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh::test {

/// The shared data folder, or "" when absent (tests then GTEST_SKIP()).
std::string data_dir();
/// data_dir()/rel, or "" when the data folder is absent.
std::string data_path(const std::string& rel);
/// The regular files below data_dir()/sub, sorted; empty when the data
/// folder or sub is absent.
std::vector<std::filesystem::path> data_files(const std::string& sub = "meshes");
/// A fresh empty folder under the system temp directory, removed at exit.
std::filesystem::path temp_dir();

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}
/// |a - b| relative to the larger magnitude.
double rel_err(double a, double b);
/// Every live or dead position of m is finite.
bool all_finite(const Manifold& m);

/// Every raw array of a and b identical byte for byte.
bool same_arrays(const Manifold& a, const Manifold& b);

/// Number of face corners (sum of the face degrees).
std::size_t corners(const Manifold& m);
/// Every live face has d sides.
bool all_degree(const Manifold& m, int d);

}  // namespace hmesh::test

#define HMESH_REQUIRE_DATA()                                           \
  do {                                                                 \
    if (::hmesh::test::data_dir().empty())                             \
      GTEST_SKIP() << "shared data folder not found (HMESH_DATA_DIR)"; \
  } while (0)
