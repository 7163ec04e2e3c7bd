#include "support/test_util.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <system_error>
#include <unistd.h>

namespace hmesh::test {

std::string data_dir() {
  static const std::string dir = [] {
    const char* env = std::getenv("HMESH_DATA_DIR");
    std::filesystem::path p = env && *env ? env : HMESH_DATA_DIR;
    std::error_code ec;
    if (std::filesystem::is_directory(p / "meshes", ec)) return std::filesystem::canonical(p).string();
    return std::string();
  }();
  return dir;
}

std::string data_path(const std::string& rel) {
  const std::string d = data_dir();
  return d.empty() ? d : d + "/" + rel;
}

std::vector<std::filesystem::path> data_files(const std::string& sub) {
  std::vector<std::filesystem::path> r;
  const std::string d = data_path(sub);
  std::error_code ec;
  if (d.empty() || !std::filesystem::is_directory(d, ec)) return r;
  for (const auto& e : std::filesystem::recursive_directory_iterator(d))
    if (e.is_regular_file()) r.push_back(e.path());
  std::sort(r.begin(), r.end());
  return r;
}

namespace {
struct TempRoot {
  std::filesystem::path root;
  TempRoot() {
    root = std::filesystem::temp_directory_path() / ("hmesh-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(root);
  }
  ~TempRoot() {
    std::error_code ec;
    std::filesystem::remove_all(root, ec);
  }
};
}  // namespace

std::filesystem::path temp_dir() {
  static TempRoot root;
  static std::atomic<int> counter{0};
  auto p = root.root / std::to_string(counter++);
  std::filesystem::create_directories(p);
  return p;
}

double rel_err(double a, double b) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), 1e-300});
}

bool all_finite(const Manifold& m) {
  for (const Vec3& p : m.position_array())
    if (!p.allFinite()) return false;
  return true;
}

bool same_arrays(const Manifold& a, const Manifold& b) {
  return same_bytes(a.next_array(), b.next_array()) && same_bytes(a.prev_array(), b.prev_array()) &&
         same_bytes(a.vert_array(), b.vert_array()) && same_bytes(a.face_array(), b.face_array()) &&
         same_bytes(a.out_array(), b.out_array()) && same_bytes(a.last_array(), b.last_array()) &&
         same_bytes(a.position_array(), b.position_array());
}

std::size_t corners(const Manifold& m) {
  std::size_t c = 0;
  for (FaceID f : m.faces()) c += static_cast<std::size_t>(m.no_edges(f));
  return c;
}

bool all_degree(const Manifold& m, int d) {
  for (FaceID f : m.faces())
    if (m.no_edges(f) != d) return false;
  return true;
}

}  // namespace hmesh::test
