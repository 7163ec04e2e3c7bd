#pragma once
// Helpers shared by the tests: data folder, byte comparison, temp files.
#include <cstdint>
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

template <class T, class A>
bool same_bytes(const std::vector<T, A>& a, const std::vector<T, A>& b) {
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

/// A counter-based hash of x to [0, 1): reproducible pseudo-random values
/// (the triangulate tests' mesh jitter and face orders).
inline double hash01(std::uint64_t x) {
  x = x * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
  x ^= x >> 31;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 29;
  return static_cast<double>(x >> 11) * 0x1p-53;
}

}  // namespace hmesh::test

#define HMESH_REQUIRE_DATA()                                           \
  do {                                                                 \
    if (::hmesh::test::data_dir().empty())                             \
      GTEST_SKIP() << "shared data folder not found (HMESH_DATA_DIR)"; \
  } while (0)
