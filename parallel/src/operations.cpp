// The parallel component's operations for `hmesh process`.
#include "hmesh/parallel_operations.h"

#include "hmesh/smooth.h"
#include "hmesh/subdivide.h"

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
}

}  // namespace hmesh
