// Uniform Laplacian and Taubin smoothing: Jacobi sweeps, one writer per slot.
#include "hmesh/smooth.h"

#include <cmath>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "hmesh/errors.h"

namespace hmesh {
namespace {

// One sweep: next[v] = p[v] + w * (mean of one-ring - p[v]). Vertices without
// neighbours (isolated, dead) are copied unchanged.
void sweep(const Manifold& m, double w, std::vector<Vec3>& next) {
  const auto n = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::vector<Vec3>& p = m.position_array();
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 2048),
                    [&](const tbb::blocked_range<std::uint32_t>& r) {
                      for (std::uint32_t i = r.begin(); i != r.end(); ++i) {
                        const VertexID v{i};
                        Vec3 q = p[i];
                        if (m.vertex_in_use(v)) {
                          Vec3 sum = Vec3::Zero();
                          int k = 0;
                          m.for_each_outgoing(v, [&](HalfEdgeID h) {
                            sum += p[m.vert(h).index()];
                            ++k;
                          });
                          if (k > 0) q += w * (sum / k - q);
                        }
                        next[i] = q;
                      }
                    });
}

void check_iter(int iter, const char* fn) {
  if (iter < 0)
    throw InvalidArgument(std::string(fn) + ": iter must be >= 0, got " + std::to_string(iter));
}

}  // namespace

void laplacian_smooth(Manifold& m, double w, int iter) {
  if (!std::isfinite(w))
    throw InvalidArgument("laplacian_smooth: w must be finite, got " + std::to_string(w));
  check_iter(iter, "laplacian_smooth");
  if (iter == 0 || m.no_vertices() == 0) return;
  std::vector<Vec3> next(m.no_allocated_vertices());
  for (int i = 0; i < iter; ++i) {
    sweep(m, w, next);
    m.swap_positions(next);
  }
}

void taubin_smooth(Manifold& m, int iter) {
  check_iter(iter, "taubin_smooth");
  if (iter == 0 || m.no_vertices() == 0) return;
  std::vector<Vec3> next(m.no_allocated_vertices());
  for (int i = 0; i < 2 * iter; ++i) {
    sweep(m, (i % 2 == 0) ? 0.5 : -0.52, next);
    m.swap_positions(next);
  }
}

}  // namespace hmesh
