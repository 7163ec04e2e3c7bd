// The bulk builder behind from_triangles, from_polygons and every loader.
//
// Opposite halfedges are paired by bucketing the directed corner edges by
// their smaller end point (a counting sort: count, exclusive scan, fill) and
// sorting each small bucket by (other end point, corner). No hash map per
// edge. Every step is a parallel loop with one writer per slot, so the result
// is the same for any thread count; atomics only count or take minima.
// Big scratch arrays are left untouched on allocation, get the transparent
// huge-page hint and are first written by the parallel loops: on virtual
// machines first-touch page faults otherwise cost more than the build itself.
//
// Repairs (all counted in the BuildReport):
//  - faces with an index out of range, or fewer than 3 distinct vertices after
//    merging consecutive repeats, or a vertex repeated non-consecutively: dropped;
//  - faces with the same vertex set as an earlier face: dropped;
//  - faces whose orientation disagrees with their neighbours: reversed (the
//    smaller part of each connected patch is flipped);
//  - edges that still have 3+ faces or two faces in the same direction
//    (Moebius): cut, so each extra face gets its own boundary edge;
//  - vertices whose faces form several fans (bow-ties, also those created by
//    cutting): one copy of the vertex per extra fan, appended after the input
//    vertices.
#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <mutex>
#include <memory>
#include <numeric>
#include <type_traits>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "build_internal.h"
#include "io/io_util.h"
#include "loops.h"

namespace hmesh::detail {

namespace {

using Range = tbb::blocked_range<std::size_t>;
using io::reserve_huge;
using io::resize_huge;

/// assign(n, x) on storage that got the huge-page hint first (first-touch
/// page faults dominate big builds on virtual machines).
template <class V, class T>
void assign_huge(V& v, std::size_t n, const T& x) {
  reserve_huge(v, n);
  v.assign(n, x);
}

constexpr std::uint32_t kNone = 0xffffffffu;

/// A scratch array of a trivial type whose storage is not touched on
/// allocation (std::vector would memset it on one thread first): it gets the
/// huge-page hint and is filled in parallel by its user.
template <class T>
class Scratch {
  static_assert(std::is_trivial_v<T>);

 public:
  Scratch() = default;
  explicit Scratch(std::size_t n) : p_(new T[n]), n_(n) { io::hint_huge_pages(p_.get(), n * sizeof(T)); }
  /// Allocate n elements set to x, filled in parallel.
  Scratch(std::size_t n, T x) : Scratch(n) {
    detail::for_range(std::size_t{n}, 1 << 16, [&](const Range& r) { std::fill(p_.get() + r.begin(), p_.get() + r.end(), x); });
  }
  T& operator[](std::size_t i) { return p_[i]; }
  const T& operator[](std::size_t i) const { return p_[i]; }
  T* data() { return p_.get(); }
  const T* data() const { return p_.get(); }
  std::size_t size() const { return n_; }

 private:
  std::unique_ptr<T[]> p_;
  std::size_t n_ = 0;
};
constexpr std::size_t kMaxMessages = 8;

enum FaceStatus : std::uint8_t { kKeep = 0, kBadIndex = 1, kDegenerate = 2, kDuplicate = 3 };


/// Exclusive prefix sum in place; returns the total. Sequential: it is a
/// single streaming pass, far cheaper than the loops around it.
template <class T>
T exclusive_scan_inplace(std::vector<T>& v) {
  T sum = 0;
  for (auto& x : v) {
    const T t = x;
    x = sum;
    sum += t;
  }
  return sum;
}

void add_message(BuildReport& r, std::string s) {
  if (r.messages.size() < kMaxMessages) r.messages.push_back(std::move(s));
}

/// Faces in CSR form, as the builder works on them.
struct Faces {
  std::vector<std::uint32_t> offsets{0};
  std::vector<std::uint32_t> indices;
  std::size_t size() const { return offsets.size() - 1; }
};

/// Step 1: drop faces with bad indices or too few distinct vertices, merge
/// consecutive repeated corners. Keeps face order.
Faces clean_faces(PolygonSoup& soup, BuildReport& report) {
  const std::size_t nf = soup.no_faces();
  const std::uint32_t nv = static_cast<std::uint32_t>(soup.positions.size());
  // Fast path: every index in range and every face a proper triangle or
  // polygon without repeated corners. Then the soup is used as it is.
  {
    std::atomic<bool> dirty{false};
    detail::for_range(std::size_t{nf}, 8192, [&](const Range& r) {
      for (std::size_t f = r.begin(); f != r.end(); ++f) {
        const std::uint32_t b = soup.offsets[f], k = soup.offsets[f + 1] - b;
        const std::uint32_t* idx = soup.indices.data() + b;
        bool bad = k < 3 || k > 32;  // big polygons take the sorting path
        for (std::uint32_t i = 0; i < k && !bad; ++i) bad = idx[i] >= nv;
        if (!bad) {
          if (k == 3) {
            bad = idx[0] == idx[1] || idx[1] == idx[2] || idx[2] == idx[0];
          } else {
            for (std::uint32_t i = 0; i < k && !bad; ++i)
              for (std::uint32_t j = i + 1; j < k && !bad; ++j) bad = idx[i] == idx[j];
          }
        }
        if (bad) {
          dirty.store(true, std::memory_order_relaxed);
          return;
        }
      }
    });
    if (!dirty.load()) {
      Faces same;
      same.offsets = std::move(soup.offsets);
      same.indices = std::move(soup.indices);
      return same;
    }
  }
  std::vector<std::uint8_t> status(nf, kKeep);
  std::vector<std::uint32_t> new_size(nf, 0);
  std::vector<std::uint32_t> merged(nf, 0);

  detail::for_range(std::size_t{nf}, 4096, [&](const Range& r) {
    std::vector<std::uint32_t> tmp;
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const std::uint32_t b = soup.offsets[f], e = soup.offsets[f + 1];
      const std::uint32_t k = e - b;
      const std::uint32_t* idx = soup.indices.data() + b;
      bool bad = false;
      for (std::uint32_t i = 0; i < k; ++i) bad |= idx[i] >= nv;
      if (bad) {
        status[f] = kBadIndex;
        continue;
      }
      // Fast path: a triangle with three distinct corners.
      if (k == 3 && idx[0] != idx[1] && idx[1] != idx[2] && idx[2] != idx[0]) {
        new_size[f] = 3;
        continue;
      }
      tmp.assign(idx, idx + k);
      // Merge consecutive repeats, cyclically.
      std::size_t w = 0;
      for (std::size_t i = 0; i < tmp.size(); ++i)
        if (w == 0 || tmp[w - 1] != tmp[i]) tmp[w++] = tmp[i];
      while (w > 1 && tmp[w - 1] == tmp[0]) --w;
      merged[f] = k - static_cast<std::uint32_t>(w);
      tmp.resize(w);
      if (w < 3) {
        status[f] = kDegenerate;
        continue;
      }
      std::sort(tmp.begin(), tmp.end());
      if (std::adjacent_find(tmp.begin(), tmp.end()) != tmp.end()) {
        status[f] = kDegenerate;
        continue;
      }
      new_size[f] = static_cast<std::uint32_t>(w);
    }
  });

  // Report (sequential over one byte per face: cheap and ordered).
  for (std::size_t f = 0; f < nf; ++f) {
    if (status[f] == kBadIndex) {
      if (++report.dropped_bad_index <= 2)
        add_message(report, "face " + std::to_string(f) + " dropped: vertex index out of range (" +
                                std::to_string(nv) + " vertices)");
    } else if (status[f] == kDegenerate) {
      if (++report.dropped_degenerate <= 2)
        add_message(report, "face " + std::to_string(f) +
                                " dropped: fewer than 3 distinct vertices");
    } else if (merged[f]) {
      report.merged_repeated_corners += merged[f];
    }
  }

  // Kept faces, compacted in order: dropped faces have new_size 0.
  std::vector<std::uint32_t> start(new_size);
  start.push_back(0);
  const std::uint32_t total = exclusive_scan_inplace(start);
  std::vector<std::uint32_t> kept;
  kept.reserve(nf);
  for (std::size_t f = 0; f < nf; ++f)
    if (status[f] == kKeep) kept.push_back(static_cast<std::uint32_t>(f));
  Faces res;
  res.offsets.resize(kept.size() + 1);
  for (std::size_t i = 0; i < kept.size(); ++i) res.offsets[i] = start[kept[i]];
  res.offsets[kept.size()] = total;
  res.indices.resize(total);
  detail::for_range(std::size_t{kept.size()}, 4096, [&](const Range& r) {
    std::vector<std::uint32_t> tmp;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const std::size_t f = kept[i];
      const std::uint32_t b = soup.offsets[f], k = soup.offsets[f + 1] - b;
      std::uint32_t* dst = res.indices.data() + res.offsets[i];
      const std::uint32_t* idx = soup.indices.data() + b;
      if (merged[f] == 0) {
        std::memcpy(dst, idx, k * sizeof(std::uint32_t));
        continue;
      }
      tmp.clear();
      for (std::uint32_t j = 0; j < k; ++j)
        if (tmp.empty() || tmp.back() != idx[j]) tmp.push_back(idx[j]);
      // Cyclic repeats at the end were trimmed above: keep new_size corners.
      std::memcpy(dst, tmp.data(), new_size[f] * sizeof(std::uint32_t));
    }
  });
  return res;
}

/// Result of pairing corners into edges.
struct Pairing {
  Scratch<std::uint32_t> corner_he;  // halfedge of each corner
  std::uint32_t n_edges = 0;
  std::size_t bad_groups = 0;  // groups with 3+ corners or same-direction pairs
};

/// Which face each corner belongs to.
std::vector<std::uint32_t> corner_faces(const Faces& fc) {
  std::vector<std::uint32_t> cf;
  resize_huge(cf, fc.indices.size());
  detail::for_range(std::size_t{fc.size()}, 4096, [&](const Range& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f)
      for (std::uint32_t c = fc.offsets[f]; c < fc.offsets[f + 1]; ++c)
        cf[c] = static_cast<std::uint32_t>(f);
  });
  return cf;
}


/// The corner lists of every unordered vertex pair, bucketed by the smaller
/// vertex; entries are (larger vertex << 32 | corner), sorted within a bucket.
struct EdgeBuckets {
  std::vector<std::uint32_t> start;  // nv + 1
  Scratch<std::uint64_t> keys;
};

EdgeBuckets bucket_edges(const Faces& fc, std::size_t nv) {
  const std::size_t nc = fc.indices.size(), nf = fc.size();
  EdgeBuckets b;
  assign_huge(b.start, nv + 1, 0u);
  // Visit every corner edge (c -> next corner of its face), face by face.
  auto for_corner_edges = [&](auto&& visit) {
    detail::for_range(std::size_t{nf}, 2048, [&](const Range& r) {
      for (std::size_t f = r.begin(); f != r.end(); ++f) {
        const std::uint32_t lo = fc.offsets[f], hi = fc.offsets[f + 1];
        for (std::uint32_t c = lo; c < hi; ++c) visit(c, fc.indices[c], fc.indices[c + 1 < hi ? c + 1 : lo]);
      }
    });
  };
  // On the calling thread (a small mesh) the counters need no atomic
  // read-modify-write (a locked add per corner was most of this function's
  // time on the 3.5 k-vertex bunny), and the buckets no sort.
  const bool serial = detail::run_serially(nf);
  auto bump = [](std::uint32_t& x) -> std::uint32_t {
    return std::atomic_ref<std::uint32_t>(x).fetch_add(1, std::memory_order_relaxed);
  };
  if (serial) {
    // On one thread the buckets come out sorted without sorting them: a
    // stable counting sort of the corner edges (visited in corner order) by
    // their larger vertex, then a stable one by the smaller vertex into the
    // buckets, leaves each bucket in (larger vertex, corner) order, which is
    // the order of its keys, as the sort below gives. (That sort's branches
    // were a seventh of loading the 3.5 k-vertex bunny.)
    std::vector<std::uint32_t> hstart(nv + 1, 0u);
    for_corner_edges([&](std::uint32_t, std::uint32_t a, std::uint32_t d) {
      ++b.start[std::min(a, d)];
      ++hstart[std::max(a, d)];
    });
    exclusive_scan_inplace(b.start);
    exclusive_scan_inplace(hstart);
    Scratch<std::uint64_t> by_hi(nc);
    Scratch<std::uint32_t> lo_of(nc);
    for_corner_edges([&](std::uint32_t c, std::uint32_t a, std::uint32_t d) {
      const std::uint32_t hi = std::max(a, d), slot = hstart[hi]++;
      by_hi[slot] = (std::uint64_t(hi) << 32) | c;
      lo_of[slot] = std::min(a, d);
    });
    b.keys = Scratch<std::uint64_t>(nc);
    for (std::size_t i = 0; i < nc; ++i) b.keys[b.start[lo_of[i]]++] = by_hi[i];
  } else {
    for_corner_edges([&](std::uint32_t, std::uint32_t a, std::uint32_t d) { bump(b.start[std::min(a, d)]); });
    exclusive_scan_inplace(b.start);
    b.keys = Scratch<std::uint64_t>(nc);
    for_corner_edges([&](std::uint32_t c, std::uint32_t a, std::uint32_t d) {
      const std::uint32_t lo = std::min(a, d), hi = std::max(a, d);
      const std::uint32_t slot = bump(b.start[lo]);
      b.keys[slot] = (std::uint64_t(hi) << 32) | c;
    });
  }
  // start[v] served as bucket v's cursor; it now holds the bucket's end, and
  // shifting by one restores the starts.
  std::copy_backward(b.start.begin(), b.start.end() - 1, b.start.end());
  b.start[0] = 0;
  if (serial) return b;  // sorted already
  // Sort each bucket: makes the order independent of the fill order above.
  detail::for_range(std::size_t{nv}, 4096, [&](const Range& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      std::uint64_t* p = b.keys.data() + b.start[v];
      const std::size_t n = b.start[v + 1] - b.start[v];
      if (n <= 16) {
        // Insertion sort holding the moving key in a register. (The form with
        // std::swap compiled to 16-byte loads of two keys just stored 8 bytes
        // at a time, which cannot be forwarded from the store buffer: a stall
        // per step.)
        for (std::size_t i = 1; i < n; ++i) {
          const std::uint64_t x = p[i];
          std::size_t j = i;
          for (; j > 0 && p[j - 1] > x; --j) p[j] = p[j - 1];
          p[j] = x;
        }
      } else {
        std::sort(p, p + n);
      }
    }
  });
  return b;
}

/// Visit the groups (runs of equal larger vertex) of bucket v.
template <class F>
void for_each_group(const EdgeBuckets& b, std::size_t v, F&& f) {
  const std::uint64_t* p = b.keys.data() + b.start[v];
  const std::size_t n = b.start[v + 1] - b.start[v];
  std::size_t i = 0;
  while (i < n) {
    std::size_t j = i + 1;
    while (j < n && (p[j] >> 32) == (p[i] >> 32)) ++j;
    f(p + i, j - i);
    i = j;
  }
}

/// Step 2: pair corners into edges. Forward corners (from the smaller vertex)
/// are paired with backward ones in corner order; anything left over gets an
/// edge of its own (a cut).
Pairing pair_corners(const Faces& fc, const EdgeBuckets& b, std::size_t nv) {
  Pairing p;
  const std::size_t nc = fc.indices.size();
  p.corner_he = Scratch<std::uint32_t>(nc);  // every corner is written below
  std::vector<std::uint32_t> edges_in;
  assign_huge(edges_in, nv + 1, 0u);
  std::atomic<std::size_t> bad_total{0};

  auto is_forward = [&](std::uint64_t key, std::size_t v) {
    return fc.indices[static_cast<std::uint32_t>(key)] == v;
  };
  // Pass B's work on one bucket's group: assign halfedges from edge e on;
  // the bad groups counted (3+ corners, or two in the same direction).
  auto assign_group = [&](std::uint32_t& e, std::uint32_t& bad, const std::uint64_t* g, std::size_t n,
                          std::size_t v, std::vector<std::uint32_t>& fwd, std::vector<std::uint32_t>& bwd) {
    if (n == 2 && is_forward(g[0], v) != is_forward(g[1], v)) {  // the common case
      const std::uint32_t c0 = static_cast<std::uint32_t>(g[0]), c1 = static_cast<std::uint32_t>(g[1]);
      const bool f0 = is_forward(g[0], v);
      p.corner_he[f0 ? c0 : c1] = 2 * e;
      p.corner_he[f0 ? c1 : c0] = 2 * e + 1;
      ++e;
      return;
    }
    fwd.clear();
    bwd.clear();
    for (std::size_t i = 0; i < n; ++i)
      (is_forward(g[i], v) ? fwd : bwd).push_back(static_cast<std::uint32_t>(g[i]));
    const std::size_t pairs = std::min(fwd.size(), bwd.size());
    bad += (n > 2 || (n == 2 && pairs == 0));
    for (std::size_t i = 0; i < pairs; ++i, ++e) {
      p.corner_he[fwd[i]] = 2 * e;
      p.corner_he[bwd[i]] = 2 * e + 1;
    }
    for (std::size_t i = pairs; i < fwd.size(); ++i, ++e) p.corner_he[fwd[i]] = 2 * e;
    for (std::size_t i = pairs; i < bwd.size(); ++i, ++e) p.corner_he[bwd[i]] = 2 * e;
  };
  if (detail::run_serially(nv)) {
    // One pass: the edges are numbered in bucket order as they are met, the
    // numbering pass A's counts and their scan give the parallel pass B.
    std::uint32_t e = 0, bad = 0;
    std::vector<std::uint32_t> fw, bw;
    for (std::size_t v = 0; v != nv; ++v)
      for_each_group(b, v, [&](const std::uint64_t* g, std::size_t n) { assign_group(e, bad, g, n, v, fw, bw); });
    p.n_edges = e;
    p.bad_groups = bad;
    return p;
  }
  // Pass A: count edges per bucket.
  detail::for_range(std::size_t{nv}, 4096, [&](const Range& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      std::uint32_t ne = 0, bad = 0;
      for_each_group(b, v, [&](const std::uint64_t* g, std::size_t n) {
        std::size_t nfw = 0;
        for (std::size_t i = 0; i < n; ++i) nfw += is_forward(g[i], v);
        const std::size_t nbw = n - nfw;
        const std::size_t pairs = std::min(nfw, nbw);
        ne += static_cast<std::uint32_t>(n - pairs);
        bad += (n > 2 || (n == 2 && pairs == 0));
      });
      edges_in[v] = ne;
      if (bad) bad_total.fetch_add(bad, std::memory_order_relaxed);
    }
  });
  p.n_edges = exclusive_scan_inplace(edges_in);
  p.bad_groups = bad_total.load();
  // Pass B: assign halfedges to corners.
  detail::for_range(std::size_t{nv}, 4096, [&](const Range& r) {
    std::vector<std::uint32_t> fwd, bwd;
    std::uint32_t unused_bad = 0;  // pass A counted them
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      std::uint32_t e = edges_in[v];
      for_each_group(b, v, [&](const std::uint64_t* g, std::size_t n) { assign_group(e, unused_bad, g, n, v, fwd, bwd); });
    }
  });
  return p;
}

/// Drop faces whose vertex set equals that of an earlier face.
void drop_duplicate_faces(Faces& fc, BuildReport& report) {
  const std::size_t nf = fc.size();
  std::vector<std::uint64_t> hash(nf);
  std::vector<std::uint32_t> sorted(fc.indices.size());
  detail::for_range(std::size_t{nf}, 4096, [&](const Range& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      auto* s = sorted.data() + fc.offsets[f];
      const std::size_t k = fc.offsets[f + 1] - fc.offsets[f];
      std::copy(fc.indices.data() + fc.offsets[f], fc.indices.data() + fc.offsets[f + 1], s);
      std::sort(s, s + k);
      std::uint64_t h = 0x9e3779b97f4a7c15ull ^ k;
      for (std::size_t i = 0; i < k; ++i) {
        h ^= s[i] + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
        h *= 0xff51afd7ed558ccdull;
      }
      hash[f] = h;
    }
  });
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(nf);
  for (std::size_t f = 0; f < nf; ++f) order[f] = {hash[f], static_cast<std::uint32_t>(f)};
  // (hash, face) pairs are distinct, so any sort gives the same order.
  sort_range(order.begin(), order.end(), std::less<>{});
  std::vector<std::uint8_t> drop(nf, 0);
  auto same = [&](std::uint32_t a, std::uint32_t b) {
    const std::size_t ka = fc.offsets[a + 1] - fc.offsets[a], kb = fc.offsets[b + 1] - fc.offsets[b];
    return ka == kb && std::equal(sorted.begin() + fc.offsets[a], sorted.begin() + fc.offsets[a + 1],
                                  sorted.begin() + fc.offsets[b]);
  };
  for (std::size_t i = 0; i < nf;) {
    std::size_t j = i + 1;
    while (j < nf && order[j].first == order[i].first) ++j;
    for (std::size_t a = i; a < j; ++a) {
      if (drop[order[a].second]) continue;
      for (std::size_t b = a + 1; b < j; ++b)
        if (!drop[order[b].second] && same(order[a].second, order[b].second))
          drop[order[b].second] = 1;  // order is by (hash, face): a < b is the earlier face
    }
    i = j;
  }
  std::size_t n_drop = 0;
  for (std::size_t f = 0; f < nf; ++f)
    if (drop[f] && ++n_drop <= 2)
      add_message(report, "face " + std::to_string(f) + " (after earlier drops) removed: duplicate");
  if (!n_drop) return;
  report.dropped_duplicate += n_drop;
  Faces out;
  out.offsets.reserve(nf + 1 - n_drop);
  out.indices.reserve(fc.indices.size());
  for (std::size_t f = 0; f < nf; ++f) {
    if (drop[f]) continue;
    out.indices.insert(out.indices.end(), fc.indices.begin() + fc.offsets[f],
                       fc.indices.begin() + fc.offsets[f + 1]);
    out.offsets.push_back(static_cast<std::uint32_t>(out.indices.size()));
  }
  fc = std::move(out);
}

/// Union-find with parity: parity(f) = 1 if f must be flipped relative to its root.
struct ParityUnionFind {
  std::vector<std::uint32_t> parent;
  std::vector<std::uint8_t> parity;
  explicit ParityUnionFind(std::size_t n) : parent(n), parity(n, 0) {
    std::iota(parent.begin(), parent.end(), 0u);
  }
  std::pair<std::uint32_t, std::uint8_t> find(std::uint32_t x) {
    std::uint8_t par = 0;
    std::uint32_t r = x;
    while (parent[r] != r) {
      par ^= parity[r];
      r = parent[r];
    }
    // Path compression, keeping parities relative to the root.
    std::uint8_t acc = par;
    while (parent[x] != r) {
      const std::uint32_t nx = parent[x];
      const std::uint8_t px = parity[x];
      parent[x] = r;
      parity[x] = acc;
      acc ^= px;
      x = nx;
    }
    return {r, par};
  }
  /// Require parity(a) ^ parity(b) == rel; false if that contradicts.
  bool unite(std::uint32_t a, std::uint32_t b, std::uint8_t rel) {
    auto [ra, pa] = find(a);
    auto [rb, pb] = find(b);
    if (ra == rb) return (pa ^ pb) == rel;
    if (ra > rb) {
      std::swap(ra, rb);
      std::swap(pa, pb);
    }
    parent[rb] = ra;  // the smaller root wins: deterministic
    parity[rb] = pa ^ pb ^ rel;
    return true;
  }
};

/// Reverse faces so that edges shared by two faces are traversed in opposite
/// directions where that is possible; in each patch the smaller part flips.
void orient_faces(Faces& fc, BuildReport& report) {
  const std::size_t nv_guess = fc.indices.empty() ? 0
      : *std::max_element(fc.indices.begin(), fc.indices.end()) + std::size_t{1};
  const auto cf = corner_faces(fc);
  const EdgeBuckets b = bucket_edges(fc, nv_guess);
  ParityUnionFind uf(fc.size());
  for (std::size_t v = 0; v < nv_guess; ++v) {
    for_each_group(b, v, [&](const std::uint64_t* g, std::size_t n) {
      if (n != 2) return;  // edges with 3+ faces say nothing reliable
      const std::uint32_t c0 = static_cast<std::uint32_t>(g[0]), c1 = static_cast<std::uint32_t>(g[1]);
      const bool same_dir = (fc.indices[c0] == v) == (fc.indices[c1] == v);
      uf.unite(cf[c0], cf[c1], same_dir ? 1 : 0);
    });
  }
  const std::size_t nf = fc.size();
  std::vector<std::uint32_t> root(nf);
  std::vector<std::uint8_t> par(nf);
  std::vector<std::uint32_t> ones(nf, 0), total(nf, 0);
  for (std::size_t f = 0; f < nf; ++f) {
    auto [r, p] = uf.find(static_cast<std::uint32_t>(f));
    root[f] = r;
    par[f] = p;
    ones[r] += p;
    total[r] += 1;
  }
  std::size_t flipped = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    const std::uint32_t r = root[f];
    // Flip the parity-1 faces if they are the minority (ties keep the root's side).
    const bool flip_ones = 2 * ones[r] <= total[r];
    const bool flip = flip_ones ? par[f] == 1 : par[f] == 0;
    if (!flip) continue;
    std::reverse(fc.indices.begin() + fc.offsets[f] + 1, fc.indices.begin() + fc.offsets[f + 1]);
    if (++flipped <= 2) add_message(report, "face " + std::to_string(f) + " reoriented");
  }
  report.flipped_faces += flipped;
}

/// Steps 3-6: halfedge arrays from paired corners, fan splitting, boundary
/// loops. Face f of fc becomes FaceID f.
Manifold assemble(const Faces& fc, const Pairing& pr, std::vector<Vec3>&& positions,
                  BuildReport& report) {
  const std::size_t nv0 = positions.size();
  const std::size_t nf = fc.size();
  const std::size_t nc = fc.indices.size();
  const std::size_t nh = 2 * std::size_t{pr.n_edges};
  MeshArrays a;
  assign_huge(a.he_next, nh, kNone);
  assign_huge(a.he_prev, nh, kNone);
  resize_huge(a.he_vert, nh);
  assign_huge(a.he_face, nh, kNone);
  resize_huge(a.f_last, nf);

  // Face loops.
  detail::for_range(std::size_t{nf}, 4096, [&](const Range& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const std::uint32_t b = fc.offsets[f], e = fc.offsets[f + 1];
      for (std::uint32_t c = b; c < e; ++c) {
        const std::uint32_t cn = c + 1 < e ? c + 1 : b;
        const std::uint32_t h = pr.corner_he[c], hn = pr.corner_he[cn];
        a.he_next[h] = hn;
        a.he_prev[hn] = h;
        a.he_vert[h] = fc.indices[cn];
        a.he_face[h] = static_cast<std::uint32_t>(f);
      }
      a.f_last[f] = pr.corner_he[b];
    }
  });
  // Boundary halfedges point back to the source of their partner.
  // (he_vert of a boundary halfedge = source of its opposite = vert(prev(opp)).)
  detail::for_range(std::size_t{nh}, 8192, [&](const Range& r) {
    for (std::size_t h = r.begin(); h != r.end(); ++h)
      if (a.he_face[h] == kNone) a.he_vert[h] = a.he_vert[a.he_prev[h ^ 1]];
  });

  // Vertex fans: degree (outgoing interior halfedges) and the smallest of them.
  // (Plain stores where the loop runs on the calling thread, as in bucket_edges.)
  Scratch<std::uint32_t> deg(nv0, 0u), first(nv0, kNone);
  if (detail::run_serially(nc)) {
    for (std::size_t c = 0; c != nc; ++c) {
      const std::uint32_t v = fc.indices[c], h = pr.corner_he[c];
      ++deg[v];
      first[v] = std::min(first[v], h);
    }
  } else {
    detail::for_range(std::size_t{nc}, 8192, [&](const Range& r) {
      for (std::size_t c = r.begin(); c != r.end(); ++c) {
        const std::uint32_t v = fc.indices[c], h = pr.corner_he[c];
        std::atomic_ref<std::uint32_t>(deg[v]).fetch_add(1, std::memory_order_relaxed);
        std::atomic_ref<std::uint32_t> m(first[v]);
        std::uint32_t cur = m.load(std::memory_order_relaxed);
        while (h < cur && !m.compare_exchange_weak(cur, h, std::memory_order_relaxed)) {
        }
      }
    });
  }

  // Walk the fan that contains h (an interior halfedge leaving its source):
  // returns the number of interior outgoing halfedges visited and the
  // boundary halfedge leaving the vertex (kNone for a closed fan).
  auto walk_fan = [&](std::uint32_t h, auto&& visit) {
    std::uint32_t count = 0, bout = kNone;
    std::uint32_t g = h;
    for (;;) {
      visit(g);
      ++count;
      const std::uint32_t o = a.he_prev[g] ^ 1u;
      if (a.he_face[o] == kNone) {
        bout = o;
        break;
      }
      if (o == h) return std::pair{count, bout};
      g = o;
    }
    g = h;
    for (;;) {
      const std::uint32_t o = g ^ 1u;
      if (a.he_face[o] == kNone) break;
      g = a.he_next[o];
      visit(g);
      ++count;
    }
    return std::pair{count, bout};
  };

  assign_huge(a.v_out, nv0, kNone);
  std::vector<std::uint8_t> multi_fan;
  assign_huge(multi_fan, nv0, std::uint8_t{0});
  detail::for_range(std::size_t{nv0}, 4096, [&](const Range& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      if (!deg[v]) continue;
      auto [count, bout] = walk_fan(first[v], [](std::uint32_t) {});
      a.v_out[v] = bout != kNone ? bout : first[v];
      if (count != deg[v]) multi_fan[v] = 1;
    }
  });

  // Split vertices with several fans (rare: sequential over those only).
  std::vector<std::uint32_t> flagged;
  for (std::size_t v = 0; v < nv0; ++v) {
    if (!deg[v]) ++report.isolated_vertices;
    if (multi_fan[v]) flagged.push_back(static_cast<std::uint32_t>(v));
  }
  a.pos = std::move(positions);
  if (!flagged.empty()) {
    // Outgoing interior halfedges of each flagged vertex, in increasing order.
    std::vector<std::uint32_t> slot(nv0, kNone);
    for (std::size_t i = 0; i < flagged.size(); ++i) slot[flagged[i]] = static_cast<std::uint32_t>(i);
    std::vector<std::vector<std::uint32_t>> outs(flagged.size());
    for (std::uint32_t h = 0; h < nh; ++h) {
      if (a.he_face[h] == kNone) continue;
      const std::uint32_t s = a.he_vert[a.he_prev[h]];
      if (slot[s] != kNone) outs[slot[s]].push_back(h);
    }
    std::vector<std::uint8_t> seen(nh, 0);
    for (std::size_t i = 0; i < flagged.size(); ++i) {
      const std::uint32_t v = flagged[i];
      bool first_fan = true;
      for (std::uint32_t h : outs[i]) {
        if (seen[h]) continue;
        std::vector<std::uint32_t> fan;
        auto [count, bout] = walk_fan(h, [&](std::uint32_t g) { fan.push_back(g); });
        for (std::uint32_t g : fan) seen[g] = 1;
        if (first_fan) {
          a.v_out[v] = bout != kNone ? bout : h;
          first_fan = false;
          continue;
        }
        const std::uint32_t nvtx = static_cast<std::uint32_t>(a.pos.size());
        a.pos.push_back(a.pos[v]);
        a.v_out.push_back(bout != kNone ? bout : h);
        for (std::uint32_t g : fan) {
          a.he_vert[a.he_prev[g]] = nvtx;
          a.he_vert[g ^ 1u] = nvtx;
        }
        ++report.split_vertices;
      }
    }
    add_message(report, std::to_string(flagged.size()) + " non-manifold vertices split into " +
                            std::to_string(flagged.size() + report.split_vertices) + " vertices");
  }

  // Link boundary loops: next of a boundary halfedge is the boundary halfedge
  // leaving its target, which is unique per vertex now that fans are split.
  detail::for_range(std::size_t{nh}, 8192, [&](const Range& r) {
    for (std::size_t h = r.begin(); h != r.end(); ++h) {
      if (a.he_face[h] != kNone) continue;
      const std::uint32_t n = a.v_out[a.he_vert[h]];
      a.he_next[h] = n;
      a.he_prev[n] = static_cast<std::uint32_t>(h);
    }
  });
  return Manifold::from_arrays(std::move(a));
}

/// Faces next to the second and later copies of an edge between the same
/// two vertices (one flag per allocated face).
std::vector<std::uint8_t> faces_on_multi_edges(const Manifold& m) {
  std::vector<std::uint8_t> drop(m.no_allocated_faces(), 0);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> nb;
  for (VertexID v : m.vertices()) {
    nb.clear();
    m.for_each_outgoing(v, [&](HalfEdgeID h) { nb.emplace_back(m.vert(h).index(), h.index()); });
    std::sort(nb.begin(), nb.end());
    for (std::size_t i = 1; i < nb.size(); ++i) {
      if (nb[i].first != nb[i - 1].first) continue;
      const HalfEdgeID h{nb[i].second};
      for (FaceID f : {m.face(h), m.face(Manifold::opp(h))})
        if (f.valid()) drop[f.index()] = 1;
    }
  }
  return drop;
}

}  // namespace

namespace {

// glibc's malloc adapts two thresholds: a block at least M_MMAP_THRESHOLD
// (128 KiB at start) big gets its own mmap, and free() hands the top of the
// heap back to the kernel once more than M_TRIM_THRESHOLD (128 KiB at start)
// is free there. When an mmap-ed block is freed, the first rises to its size
// (blocks up to 32 MiB) and the second to twice that, unless the program set
// them itself (mallopt or GLIBC_TUNABLES), which turns the adaptation off. A loop that loads,
// processes and frees small meshes (the bunny: about 1 MB of arrays per
// item) therefore grows the heap, trims it and grows it again on every
// item, each time paying fresh zeroed pages (on a virtual machine with free
// page reporting, host page faults): with brk ten times per item that was
// twice the time of the item's work. So before the first build, one 16 MiB
// block is allocated and freed, as the first mesh of about 700 k halfedges
// would do anyway: allocations below 16 MiB then come from the heap and
// reuse it, and up to 32 MiB of free heap is kept. Where the program set its
// own thresholds this changes nothing.
void adapt_malloc_thresholds_once() {
#if defined(__GLIBC__)
  static std::once_flag once;
  std::call_once(once, [] {
    void* volatile block = std::malloc(std::size_t{16} << 20);  // volatile: not elided
    std::free(block);
  });
#endif
}

}  // namespace

Manifold build_manifold(PolygonSoup&& soup, BuildReport& report) {
  adapt_malloc_thresholds_once();
  report = BuildReport{};
  report.input_vertices = soup.positions.size();
  report.input_faces = soup.no_faces();
  if (soup.indices.size() > 0x7ffffffeu || soup.positions.size() > 0xfffffff0u)
    throw InvalidArgument("build: mesh too large for 32-bit ids (" +
                          std::to_string(soup.indices.size()) + " corners, " +
                          std::to_string(soup.positions.size()) + " vertices)");
  const std::size_t nv0 = soup.positions.size();

  Faces fc = clean_faces(soup, report);
  soup.offsets = {};
  soup.indices = {};

  EdgeBuckets buckets = bucket_edges(fc, nv0);
  Pairing pr = pair_corners(fc, buckets, nv0);
  if (pr.bad_groups) {
    drop_duplicate_faces(fc, report);
    orient_faces(fc, report);
    buckets = bucket_edges(fc, nv0);
    pr = pair_corners(fc, buckets, nv0);
    report.cut_edges = pr.bad_groups;
    if (pr.bad_groups)
      add_message(report, std::to_string(pr.bad_groups) +
                              " edges with 3+ faces or unorientable faces cut apart");
  }
  buckets = EdgeBuckets{};
  if (!pr.bad_groups) return assemble(fc, pr, std::move(soup.positions), report);

  // Cut edges can leave two edges between the same two vertices inside one
  // fan, which no vertex split separates: drop the faces on the extra copies
  // and assemble again until none is left (each round drops a face).
  for (;;) {
    report.split_vertices = 0;
    report.isolated_vertices = 0;
    std::vector<Vec3> pos = soup.positions;
    Manifold m = assemble(fc, pr, std::move(pos), report);
    const std::vector<std::uint8_t> drop = faces_on_multi_edges(m);
    std::size_t n_drop = 0;
    for (auto d : drop) n_drop += d;
    if (!n_drop) return m;
    report.dropped_nonmanifold += n_drop;
    add_message(report, std::to_string(n_drop) + " faces dropped: they doubled an edge");
    Faces kept;
    for (std::size_t f = 0; f < fc.size(); ++f) {
      if (drop[f]) continue;
      kept.indices.insert(kept.indices.end(), fc.indices.begin() + fc.offsets[f],
                          fc.indices.begin() + fc.offsets[f + 1]);
      kept.offsets.push_back(static_cast<std::uint32_t>(kept.indices.size()));
    }
    fc = std::move(kept);
    buckets = bucket_edges(fc, nv0);
    pr = pair_corners(fc, buckets, nv0);
  }
}

}  // namespace hmesh::detail
