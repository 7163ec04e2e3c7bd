// Builds a tetrahedron through the installed headers and library.
#include <array>
#include <cstdio>
#include <vector>

#include <hmesh/hmesh.h>
#include <hmesh/volume.h>

int main() {
  const std::vector<double> pts = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::vector<int> tris = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  const hmesh::Manifold m = hmesh::Manifold::from_triangles(pts, tris);
  if (!hmesh::valid(m) || !hmesh::closed(m) || m.no_faces() != 4 || m.no_vertices() != 4) {
    std::fprintf(stderr, "consumer: bad tetrahedron\n");
    return 1;
  }
  std::printf("consumer: tetrahedron with %zu faces, volume %g\n", m.no_faces(), hmesh::volume(m));

  // The volume component (static library with OpenVDB behind it): a 4^3 grid
  // whose middle 2^3 voxels are inside, contoured densely and through a VDB grid.
  std::vector<float> grid(64, -1.0f);
  for (int z = 1; z < 3; ++z)
    for (int y = 1; y < 3; ++y)
      for (int x = 1; x < 3; ++x) grid[x + 4 * (y + 4 * z)] = 1.0f;
  const hmesh::DenseGridView view(grid, {4, 4, 4});
  const hmesh::Manifold iso = hmesh::volumetric_isocontour(view);
  const hmesh::Manifold viso = hmesh::volumetric_isocontour(hmesh::VdbGrid::from_dense(view, -1.0));
  if (!hmesh::valid(iso) || !hmesh::closed(iso) || iso.no_faces() != viso.no_faces()) {
    std::fprintf(stderr, "consumer: bad isocontour\n");
    return 1;
  }
  std::printf("consumer: isocontour with %zu faces\n", iso.no_faces());
  return 0;
}
