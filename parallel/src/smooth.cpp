// Uniform Laplacian and Taubin smoothing: Jacobi sweeps, one writer per slot.
#include "hmesh/smooth.h"

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "hmesh/errors.h"
#include "huge_pages.h"

namespace hmesh {
namespace {

// The one-rings as compressed rows (neighbour ids in ccw order from out(v)),
// built once per call: later sweeps then read two sequential arrays instead of
// chasing prev/vert pointers, at the cost of about one sweep. Dead and isolated
// vertices get empty rows.
struct Rings {
  std::vector<std::uint32_t> start, nbr;
};

Rings one_rings(const Manifold& m) {
  const auto n = static_cast<std::uint32_t>(m.no_allocated_vertices());
  Rings r;
  detail::resize_huge(r.start, std::size_t(n) + 1);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t i = b.begin(); i != b.end(); ++i) {
                        std::uint32_t k = 0;
                        if (m.vertex_in_use(VertexID{i}))
                          m.for_each_outgoing(VertexID{i}, [&](HalfEdgeID) { ++k; });
                        r.start[i] = k;
                      }
                    });
  std::uint64_t acc = 0;  // <= #halfedges < 2^32
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t k = r.start[i];
    r.start[i] = static_cast<std::uint32_t>(acc);
    acc += k;
  }
  r.start[n] = static_cast<std::uint32_t>(acc);
  detail::resize_huge(r.nbr, acc);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t i = b.begin(); i != b.end(); ++i) {
                        std::uint32_t k = r.start[i];
                        if (k == r.start[i + 1]) continue;
                        m.for_each_outgoing(VertexID{i},
                                            [&](HalfEdgeID h) { r.nbr[k++] = m.vert(h).index(); });
                      }
                    });
  return r;
}

// One sweep: next[v] = p[v] + w * (mean of one-ring - p[v]). Vertices without
// neighbours (isolated, dead) are copied unchanged. The neighbour sum runs in
// the same order for any thread count.
void sweep(const Rings& r, const std::vector<Vec3>& p, double w, std::vector<Vec3>& next) {
  const auto n = static_cast<std::uint32_t>(p.size());
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t i = b.begin(); i != b.end(); ++i) {
                        const std::uint32_t k0 = r.start[i], k1 = r.start[i + 1];
                        Vec3 q = p[i];
                        if (k1 > k0) {
                          Vec3 sum = Vec3::Zero();
                          for (std::uint32_t k = k0; k < k1; ++k) sum += p[r.nbr[k]];
                          q += w * (sum / static_cast<double>(k1 - k0) - q);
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
  const Rings r = one_rings(m);
  std::vector<Vec3> next;
  detail::resize_huge(next, m.no_allocated_vertices());
  for (int i = 0; i < iter; ++i) {
    sweep(r, m.position_array(), w, next);
    m.swap_positions(next);
  }
}

void taubin_smooth(Manifold& m, int iter) {
  check_iter(iter, "taubin_smooth");
  if (iter == 0 || m.no_vertices() == 0) return;
  const Rings r = one_rings(m);
  std::vector<Vec3> next;
  detail::resize_huge(next, m.no_allocated_vertices());
  for (int i = 0; i < 2 * iter; ++i) {
    sweep(r, m.position_array(), (i % 2 == 0) ? 0.5 : -0.52, next);
    m.swap_positions(next);
  }
}

}  // namespace hmesh
