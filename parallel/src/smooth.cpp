// Uniform Laplacian and Taubin smoothing: Jacobi sweeps, one writer per slot.
#include "hmesh/smooth.h"

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <numbers>
#include <utility>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "hmesh/errors.h"
#include "huge_pages.h"
#include "par.h"

#if HMESH_HAVE_LIBMVEC
#include <immintrin.h>
// glibc's libmvec: exp of two (SSE2) or four (AVX2) doubles, by their x86-64
// vector ABI names.
extern "C" __m128d _ZGVbN2v_exp(__m128d);
#pragma GCC push_options
#pragma GCC target("avx2")
extern "C" __m256d _ZGVdN4v_exp(__m256d);
namespace hmesh {
namespace {
void exp4_in_place(double* x, int n) {
  for (int j = n; j % 4 != 0; ++j) x[j] = 0;
  for (int j = 0; j < n; j += 4) _mm256_storeu_pd(x + j, _ZGVdN4v_exp(_mm256_loadu_pd(x + j)));
}
}  // namespace
}  // namespace hmesh
#pragma GCC pop_options
#endif

namespace hmesh {
namespace {

using detail::par;

// Spread the low 21 bits of x to every third bit (Morton order).
std::uint64_t spread3(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffull;
  x = (x | x << 16) & 0x1f0000ff0000ffull;
  x = (x | x << 8) & 0x100f00f00f00f00full;
  x = (x | x << 4) & 0x10c30c30c30c30c3ull;
  x = (x | x << 2) & 0x1249249249249249ull;
  return x;
}

/// The one-rings as compressed rows over a working order of the vertices:
/// row j is vertex perm[j] and holds its neighbours' working indices in ccw
/// order from out(v). Big meshes are worked on in Morton order of their
/// positions (ties by id), so the random reads of a sweep hit nearby memory;
/// since every row keeps the ring order, the sums, and so the results, are
/// the same as in id order. Dead and isolated vertices get empty rows.
struct Rings {
  std::vector<std::uint32_t> perm;  // working index -> vertex id
  std::vector<std::uint32_t> start, nbr;
};

constexpr std::uint32_t kReorderFrom = 1u << 18;  // vertices

/// True if neighbours are far apart in id order (mean id distance over the
/// rings of a fixed sample of vertices above 8192, about 200 KB of positions):
/// then a sweep in id order misses the caches and the Morton order pays off
/// (e.g. after Loop subdivision, whose edge points follow the old vertices).
/// The result never depends on this choice, only the speed.
bool scattered(const Manifold& m) {
  const auto n = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::uint32_t step = std::max<std::uint32_t>(1, n / 4096);
  double dist = 0, count = 0;
  for (std::uint32_t i = 0; i < n; i += step) {
    if (!m.vertex_in_use(VertexID{i})) continue;
    m.for_each_outgoing(VertexID{i}, [&](HalfEdgeID h) {
      const std::uint32_t u = m.vert(h).index();
      dist += u > i ? u - i : i - u;
      count += 1;
    });
  }
  return count > 0 && dist > 8192.0 * count;
}

/// Stable LSD radix sort of keys by their bits [32, 62), in three passes of
/// ten bits over fixed chunks. With unique low bits the result is simply the
/// sorted order, whatever the thread count.
void radix_sort_high30(std::vector<std::uint64_t>& key) {
  const std::size_t n = key.size();
  constexpr std::size_t kChunk = 1 << 16, kBuckets = 1024;
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  std::vector<std::uint64_t> tmp;
  detail::resize_huge(tmp, n);
  std::vector<std::uint32_t> hist(chunks * kBuckets);
  for (int pass = 0; pass < 3; ++pass) {
    const int shift = 32 + 10 * pass;
    std::fill(hist.begin(), hist.end(), 0u);
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
      std::uint32_t* h = hist.data() + c * kBuckets;
      const std::size_t e = std::min(n, (c + 1) * kChunk);
      for (std::size_t i = c * kChunk; i < e; ++i) ++h[(key[i] >> shift) & (kBuckets - 1)];
    });
    std::uint32_t acc = 0;  // bucket-major, chunk-minor: stable
    for (std::size_t b = 0; b < kBuckets; ++b)
      for (std::size_t c = 0; c < chunks; ++c) {
        const std::uint32_t k = hist[c * kBuckets + b];
        hist[c * kBuckets + b] = acc;
        acc += k;
      }
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
      std::uint32_t* h = hist.data() + c * kBuckets;
      const std::size_t e = std::min(n, (c + 1) * kChunk);
      for (std::size_t i = c * kChunk; i < e; ++i) tmp[h[(key[i] >> shift) & (kBuckets - 1)]++] = key[i];
    });
    key.swap(tmp);
  }
}

Rings one_rings(const Manifold& m) {
  const auto n = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::vector<Vec3>& p = m.position_array();
  Rings r;
  detail::resize_huge(r.perm, n);
  std::vector<std::uint32_t> inv;  // vertex id -> working index
  if (n >= kReorderFrom && scattered(m)) {
    using Box = std::pair<Vec3, Vec3>;
    const Box empty{Vec3::Constant(std::numeric_limits<double>::max()),
                    Vec3::Constant(-std::numeric_limits<double>::max())};
    // Min and max are exact, so the box does not depend on the split.
    const Box box = tbb::parallel_reduce(
        tbb::blocked_range<std::uint32_t>(0, n, 8192), empty,
        [&](const tbb::blocked_range<std::uint32_t>& b, Box acc) {
          for (std::uint32_t i = b.begin(); i != b.end(); ++i)
            if (m.vertex_in_use(VertexID{i}) && p[i].allFinite()) {
              acc.first = acc.first.cwiseMin(p[i]);
              acc.second = acc.second.cwiseMax(p[i]);
            }
          return acc;
        },
        [](const Box& x, const Box& y) {
          return Box{x.first.cwiseMin(y.first), x.second.cwiseMax(y.second)};
        });
    const Vec3 lo = box.first, hi = box.second;
    const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(1e-300));
    // Key: 30-bit Morton code (10 bits per axis) above the 32-bit id, so keys
    // are unique and the sorted order does not depend on the thread count.
    std::vector<std::uint64_t> key;
    detail::resize_huge(key, n);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::uint32_t>& b) {
                        for (std::uint32_t i = b.begin(); i != b.end(); ++i) {
                          std::uint64_t code = 0;
                          if (m.vertex_in_use(VertexID{i}) && p[i].allFinite()) {
                            const Vec3 t = ((p[i] - lo).cwiseQuotient(ext) * 1023.0)
                                               .cwiseMax(0.0).cwiseMin(1023.0);
                            code = spread3(static_cast<std::uint64_t>(t.x())) |
                                   spread3(static_cast<std::uint64_t>(t.y())) << 1 |
                                   spread3(static_cast<std::uint64_t>(t.z())) << 2;
                          }
                          key[i] = code << 32 | i;
                        }
                      });
    radix_sort_high30(key);
    detail::resize_huge(inv, n);
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::uint32_t>& b) {
                        for (std::uint32_t j = b.begin(); j != b.end(); ++j) {
                          const auto v = static_cast<std::uint32_t>(key[j]);
                          r.perm[j] = v;
                          inv[v] = j;
                        }
                      });
  } else {
    for (std::uint32_t i = 0; i < n; ++i) r.perm[i] = i;
  }
  const auto work = [&](std::uint32_t v) { return inv.empty() ? v : inv[v]; };

  // One circulation per vertex: the first kSlots neighbours go to a scratch
  // row, counted; after the scan they are copied into place, and only the rare
  // vertices of higher valence are circulated again.
  constexpr std::uint32_t kSlots = 8;
  std::vector<std::uint32_t> tmp;
  detail::resize_huge(tmp, std::size_t(n) * kSlots);
  detail::resize_huge(r.start, std::size_t(n) + 1);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t j = b.begin(); j != b.end(); ++j) {
                        const VertexID v{r.perm[j]};
                        std::uint32_t k = 0;
                        std::uint32_t* row = tmp.data() + std::size_t(j) * kSlots;
                        if (m.vertex_in_use(v))
                          m.for_each_outgoing(v, [&](HalfEdgeID h) {
                            if (k < kSlots) row[k] = work(m.vert(h).index());
                            ++k;
                          });
                        r.start[j] = k;
                      }
                    });
  std::uint64_t acc = 0;  // <= #halfedges < 2^32
  for (std::uint32_t j = 0; j < n; ++j) {
    const std::uint32_t k = r.start[j];
    r.start[j] = static_cast<std::uint32_t>(acc);
    acc += k;
  }
  r.start[n] = static_cast<std::uint32_t>(acc);
  detail::resize_huge(r.nbr, acc);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t j = b.begin(); j != b.end(); ++j) {
                        std::uint32_t k = r.start[j];
                        const std::uint32_t d = r.start[j + 1] - k;
                        if (d <= kSlots) {
                          const std::uint32_t* row = tmp.data() + std::size_t(j) * kSlots;
                          for (std::uint32_t i = 0; i < d; ++i) r.nbr[k + i] = row[i];
                          continue;
                        }
                        m.for_each_outgoing(VertexID{r.perm[j]}, [&](HalfEdgeID h) {
                          r.nbr[k++] = work(m.vert(h).index());
                        });
                      }
                    });
  return r;
}

// One sweep in working order: next[j] = p[j] + w * (mean of one-ring - p[j]).
// Rows without neighbours (isolated, dead) are copied unchanged.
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

/// Run the sweeps with steps w(0), w(1), ... w(count - 1) in working order and
/// write the result back into m.
template <class Step>
void smooth(Manifold& m, int count, Step&& step) {
  const Rings r = one_rings(m);
  const auto n = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const std::vector<Vec3>& p0 = m.position_array();
  std::vector<Vec3> cur, next;
  detail::resize_huge(cur, n);
  detail::resize_huge(next, n);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t j = b.begin(); j != b.end(); ++j) cur[j] = p0[r.perm[j]];
                    });
  for (int i = 0; i < count; ++i) {
    sweep(r, cur, step(i), next);
    cur.swap(next);
  }
  // The old positions are no longer needed: write the result straight back.
  PositionsView out = m.positions();
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, n, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& b) {
                      for (std::uint32_t j = b.begin(); j != b.end(); ++j)
                        out.row(r.perm[j]) = cur[j].transpose();
                    });
}

void check_iter(int iter, const char* fn) {
  if (iter < 0)
    throw InvalidArgument(std::string(fn) + ": iter must be >= 0, got " + std::to_string(iter));
}

/// x[j] = exp(x[j]) for j < n; x has room for n + 3 values. On one machine
/// every value goes through the same routine wherever it sits (four or two
/// at a time through libmvec where there is one, the tail padded), so each
/// result depends on its argument alone, never on the thread count.
inline void exp_in_place(double* x, int n) {
#if HMESH_HAVE_LIBMVEC
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return exp4_in_place(x, n);
  if (n % 2 != 0) x[n] = 0;
  for (int j = 0; j < n; j += 2) _mm_storeu_pd(x + j, _ZGVbN2v_exp(_mm_loadu_pd(x + j)));
#else
  for (int j = 0; j < n; ++j) x[j] = std::exp(x[j]);
#endif
}

/// Faces around every vertex, in the ring order of for_each_outgoing from
/// out(v), boundary gaps left out. Up to kFanSlots faces are kept in a fixed
/// row per vertex; the rare vertices with more are circulated again on use,
/// which visits the same faces in the same order.
struct Fans {
  static constexpr std::uint32_t kSlots = 8;
  std::vector<std::uint32_t> slot;  // vertex v's row: slot[v * kSlots ...]
  std::vector<std::uint8_t> count;  // faces around v, saturated at 255

  explicit Fans(const Manifold& m) {
    const auto n = static_cast<std::uint32_t>(m.no_allocated_vertices());
    detail::resize_huge(slot, std::size_t(n) * kSlots);
    detail::resize_huge(count, n);
    par(n, [&](std::uint32_t i) {
      std::uint32_t k = 0;
      std::uint32_t* row = slot.data() + std::size_t(i) * kSlots;
      if (m.vertex_in_use(VertexID{i}))
        m.for_each_outgoing(VertexID{i}, [&](HalfEdgeID h) {
          const FaceID f = m.face(h);
          if (!f.valid()) return;
          if (k < kSlots) row[k] = f.index();
          ++k;
        });
      count[i] = static_cast<std::uint8_t>(std::min<std::uint32_t>(k, 255));
    });
  }

  /// Vertex v's row of slots (its first min(count, kSlots) faces).
  const std::uint32_t* row(std::uint32_t v) const { return slot.data() + std::size_t(v) * kSlots; }

  /// The first face of v's fan (kNone if it has none).
  std::uint32_t first(std::uint32_t v) const { return count[v] > 0 ? row(v)[0] : Manifold::kNone; }

  template <class F>
  void for_each(const Manifold& m, std::uint32_t v, F&& f) const {
    const std::uint32_t c = count[v];
    if (c <= kSlots) {
      const std::uint32_t* r = row(v);
      for (std::uint32_t k = 0; k < c; ++k) f(r[k]);
      return;
    }
    m.for_each_outgoing(VertexID{v}, [&](HalfEdgeID h) {
      const FaceID g = m.face(h);
      if (g.valid()) f(g.index());
    });
  }
};

}  // namespace

void laplacian_smooth(Manifold& m, double w, int iter) {
  if (!std::isfinite(w))
    throw InvalidArgument("laplacian_smooth: w must be finite, got " + std::to_string(w));
  check_iter(iter, "laplacian_smooth");
  if (iter == 0 || m.no_vertices() == 0) return;
  smooth(m, iter, [w](int) { return w; });
}

void taubin_smooth(Manifold& m, int iter) {
  check_iter(iter, "taubin_smooth");
  if (iter == 0 || m.no_vertices() == 0) return;
  smooth(m, 2 * iter, [](int i) { return (i % 2 == 0) ? 0.5 : -0.52; });
}

void anisotropic_smooth(Manifold& m, double sharpness, int iter) {
  if (!std::isfinite(sharpness) || sharpness < 0)
    throw InvalidArgument("anisotropic_smooth: sharpness must be finite and >= 0, got " +
                          std::to_string(sharpness));
  check_iter(iter, "anisotropic_smooth");
  if (iter == 0 || m.no_faces() == 0) return;
  const auto nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  const Fans fans(m);
  // Per face: unit normal and area (both zero for a degenerate face), read
  // by the filter; and the rotation about the centroid onto the filtered
  // normal, read by the final pass in one cache line: x -> cos x + u x x +
  // k u (u . x) with u = n x t, cos = n . t, k = 1 / (1 + cos); k < 0 marks a
  // degenerate face, whose corners stay where they are.
  struct alignas(32) Normal {
    Vec3 n;
    double area;
  };
  struct alignas(64) Frame {
    Vec3 centre, u;
    double cos, k;
  };
  std::vector<Normal> nrm;
  std::vector<Frame> frame;
  std::vector<std::uint8_t> owns;  // bit i: f's i-th corner has f first in its fan
  detail::resize_huge(nrm, nf);
  detail::resize_huge(frame, nf);
  detail::resize_huge(owns, nf);
  const double k = sharpness / (std::numbers::pi / 8.0);
  const double k2 = k * k;
  PositionsView out = m.positions();
  for (int it = 0; it < iter; ++it) {
    const std::vector<Vec3>& p = m.position_array();
    // Normal, area and centroid of a face; on the first iteration also which
    // of its corners have it first in their fan (topology does not change).
    const auto store = [&](std::uint32_t i, const Vec3& sum, const Vec3& c, std::uint32_t d) {
      const double len = sum.norm();
      nrm[i] = len > 0 ? Normal{sum / len, 0.5 * len} : Normal{Vec3::Zero(), 0.0};
      frame[i].centre = c / d;
    };
    const auto normal_of = [&](std::uint32_t i) {
      Vec3 sum = Vec3::Zero(), c = Vec3::Zero();
      const HalfEdgeID h0 = m.last(FaceID{i});
      const std::uint32_t v0 = m.vert(h0).index();
      const Vec3& o = p[v0];
      std::uint32_t bits = 0, d = 0;
      HalfEdgeID h = h0;
      std::uint32_t v = v0;
      do {
        const HalfEdgeID g = m.next(h);
        const std::uint32_t w = m.vert(g).index();
        sum += (p[v] - o).cross(p[w] - o);
        c += p[v];
        if (it == 0 && d < 7 && fans.first(v) == i) bits |= 1u << d;
        ++d;
        h = g;
        v = w;
      } while (h != h0);
      store(i, sum, c, d);
      if (it == 0) owns[i] = static_cast<std::uint8_t>(bits | (d > 7 ? 0x80u : 0u));
    };
    // Triangles in groups: corners found (prefetching positions and fan
    // rows) before any is read.
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 4096),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
      constexpr std::uint32_t kGroup = 16;
      std::uint32_t vs[kGroup][3];
      bool tri[kGroup];
      for (std::uint32_t b = r.begin(); b < r.end(); b += kGroup) {
        const std::uint32_t e = std::min<std::uint32_t>(r.end(), b + kGroup);
        for (std::uint32_t i = b; i < e; ++i) {
          const std::uint32_t j = i - b;
          tri[j] = false;
          if (!m.face_in_use(FaceID{i})) continue;
          const HalfEdgeID h0 = m.last(FaceID{i}), h1 = m.next(h0), h2 = m.next(h1);
          if (m.next(h2) != h0) {
            normal_of(i);
            continue;
          }
          tri[j] = true;
          vs[j][0] = m.vert(h0).index();
          vs[j][1] = m.vert(h1).index();
          vs[j][2] = m.vert(h2).index();
          for (std::uint32_t v : vs[j]) {
            __builtin_prefetch(p.data() + v);
            if (it == 0) __builtin_prefetch(fans.row(v));
          }
        }
        for (std::uint32_t i = b; i < e; ++i) {
          const std::uint32_t j = i - b;
          if (!tri[j]) continue;
          const Vec3 &a = p[vs[j][0]], &b1 = p[vs[j][1]], &b2 = p[vs[j][2]];
          store(i, (b1 - a).cross(b2 - a), a + b1 + b2, 3);
          if (it == 0) {
            std::uint32_t bits = 0;
            for (std::uint32_t d = 0; d < 3; ++d)
              if (fans.first(vs[j][d]) == i) bits |= 1u << d;
            owns[i] = static_cast<std::uint8_t>(bits);
          }
        }
      }
    });
    // Filtered normal: f itself and every face sharing a vertex with it, once
    // each (a face across edge h is taken at h's source, not at its target),
    // weighted by area * exp(-(k |n_f - n_g|)^2), added in visiting order.
    // (w = exp(arg) through exp_in_place; arg has room for 3 more values.)
    const auto finish = [&](std::uint32_t i, const Vec3& sum) {
      const Vec3 n0 = nrm[i].n;
      Frame& fr = frame[i];
      if (nrm[i].area == 0) {
        fr.k = -1;
        return;
      }
      const double len = sum.norm();
      const Vec3 t = len > 0 ? Vec3(sum / len) : n0;
      fr.cos = n0.dot(t);
      if (fr.cos <= -1.0 + 1e-12) {  // opposite: no unique rotation, keep x
        fr.u = Vec3::Zero();
        fr.cos = 1;
        fr.k = 0;
      } else {
        fr.u = n0.cross(t);
        fr.k = 1.0 / (1.0 + fr.cos);
      }
    };
    // Adds the weighted area vectors of faces id[0, count) to sum.
    const auto add = [&](const Vec3& n0, const std::uint32_t* id, int count, double* arg,
                         Vec3& sum) {
      if (k2 == 0) {
        for (int j = 0; j < count; ++j) sum += nrm[id[j]].area * nrm[id[j]].n;
        return;
      }
      for (int j = 0; j < count; ++j) arg[j] = -k2 * (n0 - nrm[id[j]].n).squaredNorm();
      exp_in_place(arg, count);
      for (int j = 0; j < count; ++j) sum += (arg[j] * nrm[id[j]].area) * nrm[id[j]].n;
    };
    // Any face: its corners' fans walked one after the other.
    const auto filter_face = [&](std::uint32_t i) {
      constexpr int kBatch = 32;
      std::uint32_t id[kBatch];
      double arg[kBatch + 3];
      int count = 0;
      const Vec3 n0 = nrm[i].n;
      Vec3 sum = nrm[i].area * n0;
      const HalfEdgeID h0 = m.last(FaceID{i});
      HalfEdgeID h = h0;
      do {
        const std::uint32_t v = m.vert(h).index();
        const FaceID across = m.face(m.opp(h));
        const std::uint32_t skip = across.valid() ? across.index() : Manifold::kNone;
        fans.for_each(m, v, [&](std::uint32_t g) {
          if (g == i || g == skip) return;
          id[count] = g;
          if (++count == kBatch) {
            add(n0, id, count, arg, sum);
            count = 0;
          }
        });
        h = m.next(h);
      } while (h != h0);
      add(n0, id, count, arg, sum);
      finish(i, sum);
    };
    // Triangles whose corners have at most Fans::kSlots faces go in groups of
    // kGroup, in three sweeps over the group, so that the cache misses of one
    // sweep (halfedges, then fan rows, then neighbour normals, each
    // prefetched by the sweep before) overlap instead of following one
    // another; any other face goes through filter_face. Same sums either way.
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 1024),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
      constexpr std::uint32_t kGroup = 16, kMax = 3 * Fans::kSlots;
      std::uint32_t vs[kGroup][3], skips[kGroup][3];
      std::uint8_t kind[kGroup];  // 0 dead, 1 grouped triangle, 2 filter_face
      std::uint32_t id[kGroup][kMax];
      int count[kGroup];
      double arg[kMax + 3];
      for (std::uint32_t b = r.begin(); b < r.end(); b += kGroup) {
        const std::uint32_t e = std::min<std::uint32_t>(r.end(), b + kGroup);
        for (std::uint32_t i = b; i < e; ++i) {
          const std::uint32_t j = i - b;
          kind[j] = 0;
          if (!m.face_in_use(FaceID{i})) continue;
          const HalfEdgeID h0 = m.last(FaceID{i}), h1 = m.next(h0), h2 = m.next(h1);
          kind[j] = m.next(h2) == h0 ? 1 : 2;
          if (kind[j] != 1) continue;
          const HalfEdgeID hs[3] = {h0, h1, h2};
          for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = m.vert(hs[k]).index();
            const FaceID across = m.face(m.opp(hs[k]));
            vs[j][k] = v;
            skips[j][k] = across.valid() ? across.index() : Manifold::kNone;
            __builtin_prefetch(fans.row(v));
            __builtin_prefetch(fans.count.data() + v);
          }
        }
        for (std::uint32_t i = b; i < e; ++i) {
          const std::uint32_t j = i - b;
          if (kind[j] != 1) continue;
          int c = 0;
          for (int k = 0; k < 3 && kind[j] == 1; ++k) {
            const std::uint32_t v = vs[j][k], d = fans.count[v];
            if (d > Fans::kSlots) {
              kind[j] = 2;
              break;
            }
            const std::uint32_t* row = fans.row(v);
            for (std::uint32_t t = 0; t < d; ++t) {
              const std::uint32_t g = row[t];
              if (g == i || g == skips[j][k]) continue;
              id[j][c++] = g;
              __builtin_prefetch(nrm.data() + g);
            }
          }
          count[j] = c;
        }
        for (std::uint32_t i = b; i < e; ++i) {
          const std::uint32_t j = i - b;
          if (kind[j] == 2) filter_face(i);
          if (kind[j] != 1) continue;
          const Vec3 n0 = nrm[i].n;
          Vec3 sum = nrm[i].area * n0;
          add(n0, id[j], count[j], arg, sum);
          finish(i, sum);
        }
      }
    });
    // Each face rotated about its centroid onto its filtered normal; a vertex
    // goes to the mean of its rotated corners. Vertices are visited from the
    // first face of their fan, so the frames they read are near in memory;
    // each is written by one task and reads only its own old position.
    const auto move = [&](std::uint32_t v) {
      const Vec3 q = p[v];
      Vec3 sum = Vec3::Zero();
      int n = 0;
      fans.for_each(m, v, [&](std::uint32_t g) {
        const Frame& fr = frame[g];
        ++n;
        if (fr.k < 0) {
          sum += q;
          return;
        }
        const Vec3 x = q - fr.centre;
        sum += fr.centre + (fr.cos * x + fr.u.cross(x) + fr.u * (fr.k * fr.u.dot(x)));
      });
      out.row(v) = (sum / n).transpose();
    };
    // In groups of faces: their owned corners are collected (prefetching the
    // positions and fan rows), then the rows read (prefetching the frames),
    // then the vertices moved.
    tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nf, 1024),
                      [&](const tbb::blocked_range<std::uint32_t>& r) {
      constexpr std::uint32_t kGroup = 16;
      std::uint32_t vl[kGroup * 3];
      for (std::uint32_t b = r.begin(); b < r.end(); b += kGroup) {
        const std::uint32_t e = std::min<std::uint32_t>(r.end(), b + kGroup);
        std::uint32_t nl = 0;
        for (std::uint32_t i = b; i < e; ++i) {
          const std::uint32_t bits = owns[i];
          if (bits == 0 || !m.face_in_use(FaceID{i})) continue;
          const HalfEdgeID h0 = m.last(FaceID{i}), h1 = m.next(h0), h2 = m.next(h1);
          if (m.next(h2) == h0) {
            const HalfEdgeID hs[3] = {h0, h1, h2};
            for (int d = 0; d < 3; ++d) {
              if (!((bits >> d) & 1u)) continue;
              const std::uint32_t v = m.vert(hs[d]).index();
              vl[nl++] = v;
              __builtin_prefetch(p.data() + v);
              __builtin_prefetch(fans.row(v));
              __builtin_prefetch(fans.count.data() + v);
            }
            continue;
          }
          HalfEdgeID h = h0;  // any other face: its owned corners right away
          std::uint32_t d = 0;
          do {
            const std::uint32_t v = m.vert(h).index();
            h = m.next(h);
            if (d < 7 ? ((bits >> d) & 1u) != 0 : (bits & 0x80u) && fans.first(v) == i) move(v);
            ++d;
          } while (h != h0);
        }
        for (std::uint32_t j = 0; j < nl; ++j) {
          const std::uint32_t v = vl[j], c = std::min<std::uint32_t>(fans.count[v], Fans::kSlots);
          const std::uint32_t* row = fans.row(v);
          for (std::uint32_t t = 0; t < c; ++t) __builtin_prefetch(frame.data() + row[t]);
        }
        for (std::uint32_t j = 0; j < nl; ++j) move(vl[j]);
      }
    });
  }
}

void regularize_quads(Manifold& m, double w, double shrink, int iter) {
  if (!std::isfinite(w) || !std::isfinite(shrink))
    throw InvalidArgument("regularize_quads: w and shrink must be finite");
  check_iter(iter, "regularize_quads");
  if (iter == 0 || m.no_vertices() == 0) return;
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  std::vector<Vec3> next;
  detail::resize_huge(next, nv);
  for (int it = 0; it < iter; ++it) {
    const std::vector<Vec3>& p = m.position_array();
    par(nv, [&](std::uint32_t i) {
      const VertexID v{i};
      const Vec3& q = p[i];
      next[i] = q;
      if (!m.vertex_in_use(v) || !m.out(v).valid()) return;
      Vec3 sum = Vec3::Zero();
      int n = 0;
      m.for_each_outgoing(v, [&](HalfEdgeID g) {
        if (!m.face(g).valid()) return;
        // g leaves v inside a face; the quad is v, b, c, d in order.
        const HalfEdgeID g2 = m.next(g), g3 = m.next(g2), g4 = m.next(g3);
        if (m.next(g4) != g) return;
        const Vec3& b = p[m.vert(g).index()];
        const Vec3& c = p[m.vert(g2).index()];
        const Vec3& d = p[m.vert(g3).index()];
        const Vec3 centre = 0.25 * (q + b + c + d);
        const Vec3 diag = q - c;
        const double la = diag.norm(), lb = (d - b).norm();
        const double l = (1.0 - shrink) * 0.25 * (la + lb);
        sum += la > 0 ? Vec3(centre + (l / la) * diag) : centre;
        ++n;
      });
      if (n > 0) next[i] = w * (sum / n) + (1.0 - w) * q;
    }, 2048);
    m.swap_positions(next);
  }
}

}  // namespace hmesh
