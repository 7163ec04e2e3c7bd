// refine_edges: every long edge split at its midpoint, all splits at once.
//
// Split j (in increasing edge order) of halfedge h (vo -> v, the one of its
// edge with a face, the first if both have one) makes vertex V + j and edge
// E + j, whose halfedges hn = 2(E + j) (vo -> vn, now before h in h's face)
// and hno = hn + 1 (vn -> vo, now after ho = opp(h) in ho's face); h then
// runs vn -> v and ho runs v -> vn. These are the ids the sequential loop of
// split_edge() calls gives (elements are only ever appended), and its links:
// an old link x -> y becomes x [-> hno of x's split, if x is its ho]
// [-> hn of y's split, if y is its h] -> y, whatever the order of the splits.
//
// Each split writes its own new slots and these old ones: prev[h], next[ho],
// vert[ho], next[a] for a = prev(h) (or the hno after it), prev[y] for
// y = next(ho) when y is not the h of a split (that split writes the link to
// it), and out[vo] when that is h. No slot is written by two splits and none
// that a split reads is written by another, so the splits run in parallel
// without locks and the result is the same for any thread count.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>

#include "../../kernel/src/loops.h"
#include "huge_pages.h"
#include "hmesh/errors.h"
#include "hmesh/simplify.h"
#include "manifold_access.h"
#include "par.h"

namespace hmesh {
namespace {

constexpr std::uint32_t kNone = Manifold::kNone;
constexpr std::uint32_t kBlockShift = 14;  // edges per block of pass 1: 16 Ki

/// v grown to n elements, the new ones = fill; arrays of 4 MiB and up
/// through grow_huge (which moves or reuses the old storage's pages).
template <class V>
void grow(V& v, std::size_t n, typename V::value_type fill = {}) {
  if (n * sizeof(typename V::value_type) >= (std::size_t{4} << 20))
    detail::grow_huge(v, n, fill);
  else
    v.resize(n, fill);
}

}  // namespace

int refine_edges(Manifold& m, double threshold) {
  if (std::isnan(threshold)) throw InvalidArgument("refine_edges: threshold is NaN");
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  if (ne == 0) return 0;
  const std::uint32_t nblocks = ((ne - 1) >> kBlockShift) + 1;
  // The edges [first, end) of block b.
  auto block_edges = [ne](std::size_t b) {
    const std::uint32_t e0 = static_cast<std::uint32_t>(b) << kBlockShift;
    return std::pair<std::uint32_t, std::uint32_t>(e0, std::min(ne, e0 + (1u << kBlockShift)));
  };

  // Pass 1: per edge, kNone or (its index in its block << 1 | the side split);
  // per block, the number of splits, then their offsets.
  std::vector<std::uint32_t> code;
  detail::resize_huge(code, ne);
  std::vector<std::uint32_t> boff(std::size_t(nblocks) + 1, 0);
  {
    const std::uint32_t* VT = m.vert_array().data();
    const std::uint32_t* FC = m.face_array().data();
    const Vec3* P = m.position_array().data();
    detail::for_each_piece(nblocks, ne, [&](std::size_t b) {
      const auto [e0, e1] = block_edges(b);
      std::uint32_t k = 0;
      for (std::uint32_t e = e0; e < e1; ++e) {
        code[e] = kNone;
        if (!m.edge_in_use(EdgeID{e})) continue;
        // GEL visits halfedges in id order and splits the first with a face.
        std::uint32_t h = 2 * e;
        if (FC[h] == kNone) h ^= 1u;
        if (FC[h] == kNone) continue;
        const double len = (P[VT[h]] - P[VT[h ^ 1u]]).norm();
        if (len >= threshold) code[e] = (k++ << 1) | (h & 1u);
      }
      boff[b + 1] = k;
    });
  }
  for (std::uint32_t b = 0; b < nblocks; ++b) boff[b + 1] += boff[b];
  const std::uint64_t total = boff[nblocks];
  if (total == 0) return 0;
  if (std::uint64_t(nv) + total > 0xfffffffeu || 2 * (std::uint64_t(ne) + total) > 0xfffffffcu)
    throw InvalidArgument("refine_edges: the result exceeds 32-bit ids");
  const auto k_all = static_cast<std::uint32_t>(total);
  const std::uint32_t nv2 = nv + k_all, ne2 = ne + k_all;

  // Grow the attributes, then the arrays; out of memory leaves m as it was.
  detail::AttributeSet& vattr = detail_access::vertex_attributes(m);
  detail::AttributeSet& hattr = detail_access::halfedge_attributes(m);
  detail::AttributeSet& eattr = detail_access::edge_attributes(m);
  auto shrink_attributes = [&] {
    vattr.resize(nv);
    hattr.resize(std::size_t(2) * ne);
    eattr.resize(ne);
  };
  try {
    vattr.resize(nv2);
    hattr.resize(std::size_t(2) * ne2);
    eattr.resize(ne2);
  } catch (...) {
    shrink_attributes();
    throw;
  }
  MeshArrays a = detail_access::take_arrays(m);
  std::vector<std::uint8_t> va = detail_access::take_vertex_alive(m);
  std::vector<std::uint8_t> ea = detail_access::take_edge_alive(m);
  try {
    const std::size_t nh2 = std::size_t(2) * ne2;
    detail::invoke(nh2, [&] { grow(a.he_vert, nh2); }, [&] { grow(a.he_next, nh2); },
                   [&] { grow(a.he_prev, nh2); }, [&] { grow(a.he_face, nh2); },
                   [&] { grow(a.pos, nv2, Vec3::Zero()); }, [&] { grow(a.v_out, nv2); },
                   [&] { grow(va, nv2, std::uint8_t{1}); }, [&] { grow(ea, ne2, std::uint8_t{1}); });
  } catch (...) {  // shrinking does not allocate
    for (auto* v : {&a.he_vert, &a.he_next, &a.he_prev, &a.he_face}) v->resize(std::size_t(2) * ne);
    a.pos.resize(nv);
    a.v_out.resize(nv);
    va.resize(nv);
    ea.resize(ne);
    detail_access::restore_added(m, std::move(a), std::move(va), std::move(ea), 0, 0);
    shrink_attributes();
    throw;
  }

  // Pass 2: the splits.
  std::uint32_t* nx = a.he_next.data();
  std::uint32_t* pv = a.he_prev.data();
  std::uint32_t* vt = a.he_vert.data();
  std::uint32_t* fc = a.he_face.data();
  std::uint32_t* out = a.v_out.data();
  Vec3* pos = a.pos.data();
  // The index of the split of x's edge if x is that split's h (want_h) or
  // its ho (!want_h), else kNone.
  auto split_of = [&](std::uint32_t x, bool want_h) {
    const std::uint32_t c = code[x >> 1];
    if (c == kNone || (((c ^ x) & 1u) == 0) != want_h) return kNone;
    return boff[x >> (kBlockShift + 1)] + (c >> 1);
  };
  // f(e, j, h) for split j, of edge e's halfedge h, by the task of e's block.
  auto each_split = [&](const auto& f) {
    detail::for_each_piece(nblocks, ne, [&](std::size_t b) {
      const auto [e0, e1] = block_edges(b);
      for (std::uint32_t e = e0; e < e1; ++e)
        if (const std::uint32_t c = code[e]; c != kNone) f(e, boff[b] + (c >> 1), 2 * e + (c & 1u));
    });
  };
  each_split([&](std::uint32_t, std::uint32_t j, std::uint32_t h) {
    const std::uint32_t ho = h ^ 1u;
    const std::uint32_t v = vt[h], vo = vt[ho], x = pv[h], y = nx[ho];
    const std::uint32_t vn = nv + j, hn = 2 * (ne + j), hno = hn + 1;
    pos[vn] = 0.5 * (pos[v] + pos[vo]);
    vt[hn] = vn;
    vt[hno] = vo;
    vt[ho] = vn;
    fc[hn] = fc[h];
    fc[hno] = fc[ho];
    // x [-> hno'] -> hn -> h.
    const std::uint32_t jx = split_of(x, false);
    const std::uint32_t before = jx == kNone ? x : 2 * (ne + jx) + 1;
    nx[before] = hn;
    pv[hn] = before;
    nx[hn] = h;
    pv[h] = hn;
    // ho -> hno [-> y unless y's own split links it].
    nx[ho] = hno;
    pv[hno] = ho;
    if (split_of(y, true) == kNone) {
      nx[hno] = y;
      pv[y] = hno;
    }
    // out[vo] is written only by the split whose h it is, but other splits
    // from vo read it meanwhile.
    std::atomic_ref<std::uint32_t> out_vo(out[vo]);
    if (out_vo.load(std::memory_order_relaxed) == h) out_vo.store(hn, std::memory_order_relaxed);
    out[vn] = hno;
  });

  // Attributes of the new halfedges and edges: those of the split ones.
  if (!hattr.empty() || !eattr.empty()) {
    each_split([&](std::uint32_t e, std::uint32_t j, std::uint32_t h) {
      eattr.copy_element(e, ne + j);
      hattr.copy_element(h, 2 * (ne + j));
      hattr.copy_element(h ^ 1u, 2 * (ne + j) + 1);
    });
  }
  detail_access::restore_added(m, std::move(a), std::move(va), std::move(ea), k_all, k_all);
  return static_cast<int>(k_all);
}

}  // namespace hmesh
