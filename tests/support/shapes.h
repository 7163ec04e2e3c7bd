#pragma once
// Small meshes generated in code, so tests run everywhere.
#include <functional>
#include <string>
#include <vector>

#include "hmesh/manifold.h"

namespace hmesh::shapes {

Manifold tetrahedron();                // closed, 4 triangles
Manifold cube();                       // closed, 6 quads (unit cube)
Manifold cube_triangles();             // closed, 12 triangles
Manifold octahedron();                 // closed, 8 triangles
Manifold icosahedron();                // closed, 20 triangles, unit circumradius
Manifold icosphere(int subdivisions);  // closed, 20*4^n triangles on the unit sphere
Manifold torus(int nu, int nv, double R = 1.0, double r = 0.3);  // closed quads, genus 1
Manifold grid(int nx, int ny);         // open, nx*ny quads in [0,nx]x[0,ny]
Manifold triangle_grid(int nx, int ny);  // open, 2*nx*ny triangles
Manifold fan(int n);                   // open disk of n triangles around a centre vertex
Manifold single_triangle();
Manifold single_quad();
Manifold bowtie();                     // two triangles sharing one vertex (repaired)
Manifold nonmanifold_edge();           // three triangles on one edge (repaired)
Manifold with_isolated_vertex();       // tetrahedron plus one unused vertex
Manifold empty();

struct ShapeCase {
  std::string name;
  std::function<Manifold()> make;
  bool closed;
};
/// Every shape above with its name, for parameterised tests.
std::vector<ShapeCase> all_shapes();
std::vector<ShapeCase> triangle_shapes();
std::vector<ShapeCase> nonempty_shapes();  // all_shapes() without "empty"

}  // namespace hmesh::shapes
