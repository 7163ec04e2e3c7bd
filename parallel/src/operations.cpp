// The parallel component's operations for `hmesh process`.
#include "hmesh/parallel_operations.h"

#include "hmesh/smooth.h"
#include "hmesh/subdivide.h"
#include "hmesh/flips.h"
#include "hmesh/simplify.h"

namespace hmesh {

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
