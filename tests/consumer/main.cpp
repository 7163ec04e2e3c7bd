// Builds a tetrahedron through the installed headers and library.
#include <array>
#include <cstdio>
#include <vector>

#include <hmesh/hmesh.h>

int main() {
  const std::vector<double> pts = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::vector<int> tris = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  const hmesh::Manifold m = hmesh::Manifold::from_triangles(pts, tris);
  if (!hmesh::valid(m) || !hmesh::closed(m) || m.no_faces() != 4 || m.no_vertices() != 4) {
    std::fprintf(stderr, "consumer: bad tetrahedron\n");
    return 1;
  }
  std::printf("consumer: tetrahedron with %zu faces, volume %g\n", m.no_faces(), hmesh::volume(m));
  return 0;
}
