#include "support/shapes.h"

#include <cmath>
#include <map>
#include <utility>

namespace hmesh::shapes {

namespace {
Manifold polys(const std::vector<double>& v, const std::vector<std::vector<int>>& f) {
  std::vector<int> sizes, idx;
  for (const auto& face : f) {
    sizes.push_back(static_cast<int>(face.size()));
    idx.insert(idx.end(), face.begin(), face.end());
  }
  return Manifold::from_polygons(v, sizes, idx);
}
}  // namespace

Manifold tetrahedron() {
  return polys({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}});
}

static const std::vector<double> kCubeV = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,
                                           0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1};

Manifold cube() {
  return polys(kCubeV, {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}});
}

Manifold cube_triangles() {
  return polys(kCubeV, {{0, 3, 2}, {0, 2, 1}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}});
}

Manifold octahedron() {
  return polys({1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1},
               {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
}

namespace {
void icosahedron_data(std::vector<Vec3>& v, std::vector<std::array<int, 3>>& f) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
       {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
       {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
       {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
}
}  // namespace

Manifold icosahedron() { return icosphere(0); }

Manifold icosphere(int n) {
  std::vector<Vec3> v;
  std::vector<std::array<int, 3>> f;
  icosahedron_data(v, f);
  for (int s = 0; s < n; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> g;
    for (const auto& t : f) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      g.push_back({t[0], a, c});
      g.push_back({t[1], b, a});
      g.push_back({t[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  return Manifold::from_triangles(std::span<const Vec3>(v), std::span<const std::array<int, 3>>(f));
}

Manifold torus(int nu, int nv, double R, double r) {
  std::vector<double> v;
  std::vector<std::vector<int>> f;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * pi * i / nu, w = 2 * pi * j / nv;
      v.push_back((R + r * std::cos(w)) * std::cos(u));
      v.push_back((R + r * std::cos(w)) * std::sin(u));
      v.push_back(r * std::sin(w));
    }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) f.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  return polys(v, f);
}

namespace {
/// (nx+1) x (ny+1) points of the integer lattice in the z = 0 plane, row by row.
std::vector<double> lattice(int nx, int ny) {
  std::vector<double> v;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) v.insert(v.end(), {double(i), double(j), 0.0});
  return v;
}
}  // namespace

Manifold grid(int nx, int ny) {
  std::vector<double> v = lattice(nx, ny);
  std::vector<std::vector<int>> f;
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) f.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  return polys(v, f);
}

Manifold triangle_grid(int nx, int ny) {
  std::vector<double> v = lattice(nx, ny);
  std::vector<std::vector<int>> f;
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      f.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      f.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return polys(v, f);
}

Manifold fan(int n) {
  std::vector<double> v = {0, 0, 0};
  std::vector<std::vector<int>> f;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < n; ++i) v.insert(v.end(), {std::cos(2 * pi * i / n), std::sin(2 * pi * i / n), 0.0});
  for (int i = 0; i < n; ++i) f.push_back({0, 1 + i, 1 + (i + 1) % n});
  return polys(v, f);
}

Manifold single_triangle() { return polys({0, 0, 0, 1, 0, 0, 0, 1, 0}, {{0, 1, 2}}); }
Manifold single_quad() { return polys({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {{0, 1, 2, 3}}); }

Manifold bowtie() {
  return polys({0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0}, {{0, 1, 2}, {0, 3, 4}});
}

Manifold nonmanifold_edge() {
  return polys({0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1}, {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
}

Manifold with_isolated_vertex() {
  return polys({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 5, 5, 5},
               {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}});
}

Manifold empty() { return Manifold(); }

std::vector<ShapeCase> all_shapes() {
  return {
      {"tetrahedron", tetrahedron, true},
      {"cube", cube, true},
      {"cube_triangles", cube_triangles, true},
      {"octahedron", octahedron, true},
      {"icosahedron", icosahedron, true},
      {"icosphere2", [] { return icosphere(2); }, true},
      {"torus", [] { return torus(12, 8); }, true},
      {"grid", [] { return grid(4, 3); }, false},
      {"triangle_grid", [] { return triangle_grid(4, 3); }, false},
      {"fan", [] { return fan(7); }, false},
      {"single_triangle", single_triangle, false},
      {"single_quad", single_quad, false},
      {"bowtie", bowtie, false},
      {"nonmanifold_edge", nonmanifold_edge, false},
      {"with_isolated_vertex", with_isolated_vertex, true},
  };
}

std::vector<ShapeCase> triangle_shapes() {
  std::vector<ShapeCase> r;
  for (auto& s : all_shapes())
    if (s.name != "cube" && s.name != "torus" && s.name != "grid" && s.name != "single_quad")
      r.push_back(s);
  return r;
}

std::vector<ShapeCase> nonempty_shapes() {
  std::vector<ShapeCase> r;
  for (auto& s : all_shapes())
    if (s.name != "empty") r.push_back(s);
  return r;
}

}  // namespace hmesh::shapes
