#include "perf_support.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <hmesh/io.h>
#include <hmesh/subdivide.h>
#include <hmesh/threads.h>

#ifndef HMESH_DATA_DIR
#define HMESH_DATA_DIR ""
#endif

namespace hmesh::perf {

namespace fs = std::filesystem;

namespace {

/// splitmix64: a hash of the element index, so the noise is the same on every
/// run and for any thread count (no engine state).
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// The private temporary folder; removed (with its files) when the process exits.
struct TempDir {
  fs::path dir;
  TempDir() {
    dir = fs::temp_directory_path() / ("hmesh-bench-" + std::to_string(::getpid()));
    fs::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};
TempDir& temp_dir() {
  static TempDir d;
  return d;
}

struct Entry {
  std::unique_ptr<Manifold> mesh, half;
  std::unique_ptr<TriangleSoup> soup;
  std::string obj, ply;
};
Entry& entry(int id) {
  static std::map<int, Entry> cache;
  return cache[id];
}

void check_id(int id) {
  if (!available(id)) throw std::runtime_error("perf: mesh " + std::to_string(id) + " is not available");
}

/// Triangle arrays of a mesh whose elements are all alive and all triangles.
TriangleSoup to_soup(const Manifold& m) {
  if (m.no_allocated_vertices() != m.no_vertices() || m.no_allocated_faces() != m.no_faces())
    throw std::runtime_error("perf: to_soup needs a compact mesh");
  TriangleSoup s;
  s.xyz.reserve(3 * m.no_vertices());
  for (const Vec3& p : m.position_array()) s.xyz.insert(s.xyz.end(), {p.x(), p.y(), p.z()});
  s.tri.reserve(3 * m.no_faces());
  for (FaceID f : m.faces()) {
    int k = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      s.tri.push_back(static_cast<int>(m.vert(h).index()));
      ++k;
    });
    if (k != 3) throw std::runtime_error("perf: to_soup: the mesh has a non-triangle face");
  }
  return s;
}

}  // namespace

TriangleSoup torus_soup(int nu, int nv, double R, double r, double noise) {
  TriangleSoup s;
  const auto n = static_cast<std::size_t>(nu) * static_cast<std::size_t>(nv);
  s.xyz.resize(3 * n);
  s.tri.resize(6 * n);
  const double du = 2 * std::numbers::pi / nu, dv = 2 * std::numbers::pi / nv;
  for (int i = 0; i < nu; ++i) {
    const double cu = std::cos(i * du), su = std::sin(i * du);
    for (int j = 0; j < nv; ++j) {
      const std::size_t k = static_cast<std::size_t>(i) * nv + j;
      // Radial noise on the tube: keeps the surface embedded for noise << r.
      const double h = static_cast<double>(mix(k) >> 11) * 0x1.0p-53 * 2.0 - 1.0;
      const double rr = r * (1.0 + noise * h / r);
      const double cv = std::cos(j * dv), sv = std::sin(j * dv);
      s.xyz[3 * k + 0] = (R + rr * cv) * cu;
      s.xyz[3 * k + 1] = (R + rr * cv) * su;
      s.xyz[3 * k + 2] = rr * sv;
      // Quad (i,j) (i+1,j) (i+1,j+1) (i,j+1), split along its diagonal.
      const int a = static_cast<int>(k);
      const int b = ((i + 1) % nu) * nv + j;
      const int c = ((i + 1) % nu) * nv + (j + 1) % nv;
      const int d = i * nv + (j + 1) % nv;
      int* t = &s.tri[6 * k];
      t[0] = a, t[1] = b, t[2] = c;
      t[3] = a, t[4] = c, t[5] = d;
    }
  }
  return s;
}

std::string real_mesh_path() {
  // The largest real mesh by vertex count (34 834 vertices, 69 451 triangles,
  // with boundary). gel-warrior.obj is the largest file but has fewer vertices.
  return std::string(HMESH_DATA_DIR) + "/meshes/boundary/gel-bunny-zipper.obj";
}

bool available(int id) {
  if (id == kTorus) return true;
  if (id == kReal) {
    std::error_code ec;
    return std::string(HMESH_DATA_DIR).size() > 0 && fs::is_regular_file(real_mesh_path(), ec);
  }
  return false;
}

std::string name(int id) {
  return id == kTorus ? "torus-2.8M" : id == kReal ? fs::path(real_mesh_path()).stem().string() : "?";
}

const TriangleSoup& soup(int id) {
  check_id(id);
  Entry& e = entry(id);
  if (!e.soup) {
    if (id == kTorus)
      e.soup = std::make_unique<TriangleSoup>(torus_soup(1400, 1000));
    else
      e.soup = std::make_unique<TriangleSoup>(to_soup(mesh(id)));
  }
  return *e.soup;
}

const Manifold& mesh(int id) {
  check_id(id);
  Entry& e = entry(id);
  if (!e.mesh) {
    if (id == kTorus) {
      const TriangleSoup& s = soup(id);
      e.mesh = std::make_unique<Manifold>(Manifold::from_triangles(s.xyz, s.tri));
    } else {
      e.mesh = std::make_unique<Manifold>(load(real_mesh_path()));
    }
  }
  return *e.mesh;
}

const Manifold& half_removed(int id) {
  Entry& e = entry(id);
  if (!e.half) {
    auto m = std::make_unique<Manifold>(mesh(id));
    for (FaceID f : m->faces().to_vector())
      if (f.index() % 2 == 0) m->remove_face(f);
    e.half = std::move(m);
  }
  return *e.half;
}

std::string temp_path(const std::string& file) { return (temp_dir().dir / file).string(); }

const std::string& obj_path(int id) {
  Entry& e = entry(id);
  if (e.obj.empty()) {
    if (id == kReal) {
      check_id(id);
      e.obj = real_mesh_path();
    } else {
      const std::string p = temp_path(name(id) + ".obj");
      obj_save(p, mesh(id));
      e.obj = p;
    }
  }
  return e.obj;
}

const std::string& ply_path(int id) {
  Entry& e = entry(id);
  if (e.ply.empty()) {
    const std::string p = temp_path(name(id) + ".ply");
    ply_save(p, mesh(id), /*binary=*/true);
    e.ply = p;
  }
  return e.ply;
}

std::uintmax_t file_size(const std::string& path) {
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  return ec ? 0 : n;
}

std::size_t capacity_bytes(const Manifold& m) {
  auto cap = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return cap(m.next_array()) + cap(m.prev_array()) + cap(m.vert_array()) + cap(m.face_array()) +
         cap(m.out_array()) + cap(m.position_array()) + cap(m.last_array()) +
         // alive bytes: one per allocated edge, vertex and face (private arrays).
         m.no_allocated_edges() + m.no_allocated_vertices() + m.no_allocated_faces();
}

std::size_t resident_bytes() {
  std::ifstream in("/proc/self/statm");
  std::size_t size = 0, resident = 0;
  if (!(in >> size >> resident)) return 0;
  return resident * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
}

bool reset_peak_resident() {
  std::ofstream out("/proc/self/clear_refs");
  if (!out) return false;
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

std::size_t peak_resident_bytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) {
      std::istringstream ss(line.substr(6));
      std::size_t kb = 0;
      ss >> kb;
      return kb * 1024;
    }
  return 0;
}

std::int64_t minor_faults() {
  rusage u{};
  if (::getrusage(RUSAGE_SELF, &u) != 0) return 0;
  return u.ru_minflt;
}

namespace {
std::string armadillo_path() { return std::string(HMESH_DATA_DIR) + "/meshes/closed/gel-armadillo.obj"; }
}  // namespace

bool armadillo_available() {
  std::error_code ec;
  return fs::is_regular_file(armadillo_path(), ec);
}

const Manifold& armadillo_loop(int loops) {
  static std::map<int, std::unique_ptr<Manifold>> cache;
  std::unique_ptr<Manifold>& m = cache[loops];
  if (!m) {
    Manifold a = loops > 0 ? armadillo_loop(loops - 1) : load(armadillo_path());
    if (loops > 0) loop_subdivide(a);
    m = std::make_unique<Manifold>(std::move(a));
  }
  return *m;
}

const Manifold* prepare(benchmark::State& st, std::initializer_list<ExtraMesh> extra) {
  static std::deque<std::string> messages;  // SkipWithError may keep the pointer
  set_num_threads(static_cast<int>(st.range(0)));
  const int id = static_cast<int>(st.range(1));
  const ExtraMesh* x = nullptr;
  for (const ExtraMesh& e : extra)
    if (e.id == id) x = &e;
  if (x ? !armadillo_available() : !available(id)) {
    messages.push_back("mesh " + std::to_string(id) + " not available (set HMESH_DATA_DIR)");
    st.SkipWithError(messages.back().c_str());
    return nullptr;
  }
  try {
    const Manifold* m = x ? &x->get() : &mesh(id);
    st.SetLabel(x ? x->name : name(id));
    st.counters["threads"] = num_threads();
    st.counters["vertices"] = static_cast<double>(m->no_vertices());
    return m;
  } catch (const std::exception& e) {
    messages.push_back(std::string("setup failed: ") + e.what());
    st.SkipWithError(messages.back().c_str());
    return nullptr;
  }
}

}  // namespace hmesh::perf
