// The parallel component's operations for `hmesh process`.
#include "hmesh/parallel_operations.h"

#include "hmesh/smooth.h"
#include "hmesh/subdivide.h"
// repair, triangulation, face loops, Delaunay (issue 4, first half)
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "hmesh/delaunay.h"
#include "hmesh/errors.h"
#include "hmesh/face_loops.h"
#include "hmesh/repair.h"
#include "hmesh/triangulate.h"
#include "hmesh/flips.h"
#include "hmesh/simplify.h"

namespace hmesh {

namespace {
// Numbers separated by spaces or ';' (commas separate parameters in a spec).
std::vector<double> number_list(const std::string& op, const std::string& key, const std::string& text) {
  std::string t = text;
  for (char& c : t)
    if (c == ';') c = ' ';
  std::istringstream in(t);
  std::vector<double> r;
  std::string tok;
  while (in >> tok) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(tok, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != tok.size() || !std::isfinite(x))
      throw InvalidArgument(op + ": " + key + " = '" + text + "': '" + tok + "' is not a finite number");
    r.push_back(x);
  }
  return r;
}
Vec3 axis(const std::string& op, const std::string& key, const std::string& text) {
  const std::vector<double> v = number_list(op, key, text);
  if (v.size() != 3)
    throw InvalidArgument(op + ": " + key + " needs three numbers, e.g. \"1 0 0\", got '" + text + "'");
  return Vec3(v[0], v[1], v[2]);
}
}  // namespace

void register_parallel_operations(OperationRegistry& registry) {
  using T = OpParam::Type;
  registry.add({"laplacian_smooth",
                "Uniform Laplacian smoothing: iter sweeps of p += w * (mean of one-ring - p)",
                {{"w", T::Double, "0.5", "step weight"},
                 {"iter", T::Int, "1", "number of sweeps (>= 0)"}},
                [](Manifold& m, const OpArgs& a) {
                  laplacian_smooth(m, a.get_double("w"), a.get_int("iter"));
                }});
  registry.add({"taubin_smooth",
                "Taubin smoothing (lambda 0.5, mu -0.52), iter double sweeps; keeps volume",
                {{"iter", T::Int, "1", "number of iterations (>= 0)"}},
                [](Manifold& m, const OpArgs& a) { taubin_smooth(m, a.get_int("iter")); }});
  registry.add({"loop_subdivide", "One step of Loop subdivision (triangle meshes)", {},
                [](Manifold& m, const OpArgs&) { loop_subdivide(m); }});
  registry.add({"loop_split", "Split each triangle into four at the edge midpoints", {},
                [](Manifold& m, const OpArgs&) { loop_split(m); }});
  registry.add({"loop_smooth", "The smoothing half of a Loop step (after loop_split)", {},
                [](Manifold& m, const OpArgs&) { loop_smooth(m); }});
  registry.add({"cc_subdivide", "One step of Catmull-Clark subdivision (any polygon mesh)", {},
                [](Manifold& m, const OpArgs&) { cc_subdivide(m); }});
  registry.add({"cc_split", "Split each face into quads around its centroid", {},
                [](Manifold& m, const OpArgs&) { cc_split(m); }});
  registry.add({"cc_smooth", "The averaging half of a Catmull-Clark step (after cc_split)",
                {{"iter", T::Int, "1", "number of sweeps (>= 0)"}},
                [](Manifold& m, const OpArgs& a) { cc_smooth(m, a.get_int("iter")); }});
  registry.add({"root3_subdivide",
                "Kobbelt's root-3 subdivision: a point per face, old edges flipped (any polygons)",
                {}, [](Manifold& m, const OpArgs&) { root3_subdivide(m); }});
  registry.add({"rootCC_subdivide",
                "A point per face, the triangles on each old edge merged into a quad", {},
                [](Manifold& m, const OpArgs&) { rootCC_subdivide(m); }});
  registry.add({"butterfly_subdivide",
                "Interpolating modified-butterfly subdivision (triangle meshes)", {},
                [](Manifold& m, const OpArgs&) { butterfly_subdivide(m); }});
  registry.add({"volume_preserving_cc_smooth",
                "Catmull-Clark smoothing with a negative second step that keeps the volume",
                {{"iter", T::Int, "1", "number of iterations (>= 0)"}},
                [](Manifold& m, const OpArgs& a) { volume_preserving_cc_smooth(m, a.get_int("iter")); }});
  registry.add({"anisotropic_smooth",
                "Bilateral face-normal filtering, then faces rotated onto the new normals",
                {{"sharpness", T::Double, "0.5", "how strongly creases are kept (>= 0)"},
                 {"iter", T::Int, "1", "number of iterations (>= 0)"}},
                [](Manifold& m, const OpArgs& a) {
                  anisotropic_smooth(m, a.get_double("sharpness"), a.get_int("iter"));
                }});
  registry.add({"regularize_quads", "Make quads more rectangular",
                {{"w", T::Double, "0.5", "step weight"},
                 {"shrink", T::Double, "0.0", "shrink factor for the diagonals"},
                 {"iter", T::Int, "1", "number of iterations (>= 0)"}},
                [](Manifold& m, const OpArgs& a) {
                  regularize_quads(m, a.get_double("w"), a.get_double("shrink"), a.get_int("iter"));
                }});
  // ---- repair, triangulation, face loops, Delaunay (issue 4, first half)
  registry.add({"remove_caps",
                "Flip the long edge of caps (triangles with an angle above thresh radians)",
                {{"thresh", T::Double, "2.9", "angle in radians, in (0, pi]"}},
                [](Manifold& m, const OpArgs& a) { remove_caps(m, a.get_double("thresh")); }});
  registry.add({"remove_needles",
                "Collapse edges shorter than thresh * average edge length",
                {{"thresh", T::Double, "0.05", "relative to the average edge length (>= 0)"},
                 {"average_positions", T::Bool, "false", "move the kept vertex to the midpoint"}},
                [](Manifold& m, const OpArgs& a) {
                  remove_needles(m, a.get_double("thresh"), a.get_bool("average_positions"));
                }});
  registry.add({"close_holes", "Fill every hole with fewer than max_size edges by one face",
                {{"max_size", T::Int, "100", "holes with this many edges or more stay open"}},
                [](Manifold& m, const OpArgs& a) { close_holes(m, a.get_int("max_size")); }});
  registry.add({"triangulate", "Split every polygon into triangles",
                {{"clip_ear", T::Bool, "true", "ear clipping (else shortest diagonal first)"}},
                [](Manifold& m, const OpArgs& a) { triangulate(m, a.get_bool("clip_ear")); }});
  registry.add({"extrude_faces", "Insert a new face loop around the given faces",
                {{"fset", T::String, "", "face ids separated by spaces or ';'"}},
                [](Manifold& m, const OpArgs& a) {
                  std::vector<FaceID> f;
                  for (double x : number_list("extrude_faces", "fset", a.get_string("fset"))) {
                    if (x < 0 || x != std::floor(x) || x >= 4294967295.0)
                      throw InvalidArgument("extrude_faces: fset: " + std::to_string(x) +
                                            " is not a face id");
                    f.push_back(FaceID{static_cast<std::uint32_t>(x)});
                  }
                  extrude_faces(m, f);
                }});
  registry.add({"kill_face_loop", "Remove the face loop around the patch of smallest area (quads)",
                {}, [](Manifold& m, const OpArgs&) { kill_face_loop(m); }});
  registry.add({"kill_degenerate_face_loops", "Remove face loops with very short rungs (quads)",
                {{"thresh", T::Double, "0.01", "relative to the average edge length (>= 0)"}},
                [](Manifold& m, const OpArgs& a) { kill_degenerate_face_loops(m, a.get_double("thresh")); }});
  registry.add({"from_points",
                "Replace the mesh by the 2.5-D Delaunay triangulation of its vertices",
                {{"xaxis", T::String, "1 0 0", "first axis of the plane (three numbers)"},
                 {"yaxis", T::String, "0 1 0", "second axis of the plane (three numbers)"}},
                [](Manifold& m, const OpArgs& a) {
                  const Vec3 x = axis("from_points", "xaxis", a.get_string("xaxis"));
                  const Vec3 y = axis("from_points", "yaxis", a.get_string("yaxis"));
                  std::vector<Vec3> p;
                  for (VertexID v : m.vertices()) p.push_back(m.pos(v));
                  m = from_points(p, x, y);
                }});

  // Edge flips (issue 4, second half).
  registry.add({"minimize_curvature",
                "Flip edges to lower the integrated mean curvature (sum of length x dihedral angle)",
                {{"anneal", T::Bool, "false", "simulated annealing instead of greedy descent"}},
                [](Manifold& m, const OpArgs& a) { minimize_curvature(m, a.get_bool("anneal")); }});
  registry.add({"minimize_dihedral_angle", "Flip edges to lower the dihedral angle energy",
                {{"max_iter", T::Int, "10000", "annealing passes (with anneal)"},
                 {"anneal", T::Bool, "false", "simulated annealing instead of greedy descent"},
                 {"alpha", T::Bool, "false", "use angles instead of 1 - cosines"},
                 {"gamma", T::Double, "4.0", "the energy is (length x angle term)^(1/gamma)"}},
                [](Manifold& m, const OpArgs& a) {
                  minimize_dihedral_angle(m, a.get_int("max_iter"), a.get_bool("anneal"),
                                          a.get_bool("alpha"), a.get_double("gamma"));
                }});
  registry.add({"maximize_min_angle",
                "Flip edges to raise the smallest triangle angles (Delaunay-like flips)",
                {{"dihedral_thresh", T::Double, "0.95",
                  "flip only where the new triangles' normals have dot product above this"},
                 {"anneal", T::Bool, "false", "simulated annealing instead of greedy descent"}},
                [](Manifold& m, const OpArgs& a) {
                  maximize_min_angle(m, a.get_double("dihedral_thresh"), a.get_bool("anneal"));
                }});
  registry.add({"optimize_valency",
                "Flip edges towards valency 6 inside and 4 on the boundary",
                {{"anneal", T::Bool, "false", "simulated annealing instead of greedy descent"}},
                [](Manifold& m, const OpArgs& a) { optimize_valency(m, a.get_bool("anneal")); }});
  registry.add({"randomize_mesh", "Random edge flips (reproducible: hash-based random numbers)",
                {{"max_iter", T::Int, "1", "passes over the edges (>= 0)"}},
                [](Manifold& m, const OpArgs& a) { randomize_mesh(m, a.get_int("max_iter")); }});
  // Simplification and refinement (issue 4, second half).
  registry.add({"quadric_simplify",
                "Garland-Heckbert edge-collapse simplification to about keep_fraction of the vertices",
                {{"keep_fraction", T::Double, "", "fraction of the vertices to keep, in [0, 1]"},
                 {"singular_thresh", T::Double, "1e-4",
                  "eigenvalues below this x the largest are ignored when placing vertices"},
                 {"error_thresh", T::Double, "1",
                  "stop when the RMS quadric error exceeds this x the bounding radius"}},
                [](Manifold& m, const OpArgs& a) {
                  quadric_simplify(m, a.get_double("keep_fraction"), a.get_double("singular_thresh"),
                                   a.get_double("error_thresh"));
                }});
  registry.add({"refine_edges", "Split every edge at least threshold long at its midpoint",
                {{"threshold", T::Double, "", "edge length"}},
                [](Manifold& m, const OpArgs& a) { refine_edges(m, a.get_double("threshold")); }});
}

}  // namespace hmesh
