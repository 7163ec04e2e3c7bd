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
}

}  // namespace hmesh
