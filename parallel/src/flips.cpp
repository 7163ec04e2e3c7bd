// Edge-flip optimisation in deterministic parallel rounds (see flips.h).
//
// The quad of edge e (halfedge h = 2e, ho = h ^ 1):
//   a = vert(h), b = vert(ho), c = vert(next(h)), d = vert(next(ho));
//   before: F1 = (b, a, c) = {h, hn, hp},   F2 = (a, b, d) = {ho, hon, hop};
//   after:  G1 = (a, c, d) = {hn, h, hop},  G2 = (b, d, c) = {hon, ho, hp}.
// A flip rewrites only the halfedges of F1 and F2 and the out() of a and b,
// and it changes the energy terms of the five quad edges only. Every input of
// an edge's energy change lies in faces that contain one of its quad
// vertices, so flips with disjoint quad vertices are independent: they can be
// applied together, and evaluating them together on the old mesh gives the
// same numbers as evaluating them one after the other.
#include "hmesh/flips.h"

#include <algorithm>
#include <bit>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif
#endif

#include "../../kernel/src/loops.h"
#include "flip_rounds.h"
#include "huge_pages.h"
#include "hmesh/errors.h"

namespace hmesh {
namespace {

using detail::kNoKey;

enum class Energy { Curvature, Dihedral, MinAngle, Valency, Random };

struct Params {
  Energy energy = Energy::Dihedral;
  double inv_gamma = 0.25;
  bool alpha = false;
  double thresh = 0.95;  // maximize_min_angle's dihedral_thresh
};

constexpr int kMaxRounds = 10000;     // GEL stops an edge after 10000 re-queues
constexpr std::uint64_t kSeed = 0x68'6d'65'73'68'66'6c'70ull;  // stream of the flip hashes
constexpr double kAnnealMinCos = -0.4;  // GEL's fold guard while annealing

struct Quad {
  HalfEdgeID h, ho, hn, hp, hon, hop;
  VertexID a, b, c, d;
  FaceID f1, f2;
};

struct State {
  const Params& p;
  Manifold& m;
  std::vector<std::int32_t> val;    // valency per vertex, kept up to date
  std::vector<std::uint8_t> bnd;    // vertex on a boundary (flips never change it)
  std::vector<Vec3> fn;             // unit face normals (zero if degenerate), if needed
  std::vector<std::uint8_t> tri;    // face is a triangle (flips keep it so)
  bool need_normals = false;
  bool all_tri = false;     // every face is a triangle: tri[] need not be read
  bool all_alive = false;   // no removed edges: edge_in_use() need not be read

  /// The quad of edge e if both sides are triangles.
  bool get_quad(std::uint32_t e, Quad& q) const {
    q.h = HalfEdgeID{2 * e};
    q.ho = HalfEdgeID{2 * e + 1};
    q.f1 = m.face(q.h);
    q.f2 = m.face(q.ho);
    if (!q.f1.valid() || !q.f2.valid()) return false;
    if (!all_tri && (!tri[q.f1.index()] || !tri[q.f2.index()])) return false;
    q.hn = m.next(q.h);
    q.hp = m.prev(q.h);
    q.hon = m.next(q.ho);
    q.hop = m.prev(q.ho);
    q.a = m.vert(q.h);
    q.b = m.vert(q.ho);
    q.c = m.vert(q.hn);
    q.d = m.vert(q.hon);
    return true;
  }

  bool adjacent(VertexID x, VertexID y) const {
    bool found = false;
    m.for_each_outgoing(x, [&](HalfEdgeID h) { found = found || m.vert(h) == y; });
    return found;
  }
  /// The kernel's precond_flip_edge on a quad, with cached valencies.
  bool flippable(const Quad& q) const {
    if (val[q.a.index()] < 4 && !bnd[q.a.index()]) return false;
    if (val[q.b.index()] < 4 && !bnd[q.b.index()]) return false;
    if (q.c == q.d) return false;
    const bool c_smaller = val[q.c.index()] <= val[q.d.index()];
    return c_smaller ? !adjacent(q.c, q.d) : !adjacent(q.d, q.c);
  }
};

Vec3 tri_normal(const Vec3& p0, const Vec3& p1, const Vec3& p2) {
  Vec3 n = (p1 - p0).cross(p2 - p0);
  const double l = n.norm();
  return l > 0 ? Vec3(n / l) : Vec3::Zero();
}

Vec3 face_unit_normal(const Manifold& m, FaceID f) {
  const HalfEdgeID h = m.last(f);
  const HalfEdgeID n = m.next(h), nn = m.next(n);
  if (m.next(nn) == h) return tri_normal(m.pos(m.vert(h)), m.pos(m.vert(n)), m.pos(m.vert(nn)));
  return m.face_normal(f);
}

double clamp_cos(double c) { return std::max(-1.0, std::min(1.0, c)); }

// Square roots and quotients two at a time. IEEE 754 rounds both correctly,
// so every lane holds exactly the bits std::sqrt or operator/ would give:
// the packing changes the speed, never a result.

/// x[i] = sqrt(x[i]) for i < n; n is even.
inline void sqrt_pairs(double* x, int n) {
#if defined(__SSE2__)
  for (int i = 0; i < n; i += 2) _mm_storeu_pd(x + i, _mm_sqrt_pd(_mm_loadu_pd(x + i)));
#else
  for (int i = 0; i < n; ++i) x[i] = std::sqrt(x[i]);
#endif
}

/// x[i] = x[i] > 0 ? 1 / x[i] : 0 for i < n; n is even.
inline void inverse_pairs(double* x, int n) {
#if defined(__SSE2__)
  const __m128d one = _mm_set1_pd(1.0), zero = _mm_setzero_pd();
  for (int i = 0; i < n; i += 2) {
    const __m128d v = _mm_loadu_pd(x + i);
    _mm_storeu_pd(x + i, _mm_and_pd(_mm_div_pd(one, v), _mm_cmpgt_pd(v, zero)));
  }
#else
  for (int i = 0; i < n; ++i) x[i] = x[i] > 0 ? 1.0 / x[i] : 0.0;
#endif
}

/// u1, u2 = tri_normal(p0, p1, p2), tri_normal(q0, q1, q2), bit for bit.
inline void tri_normals(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& q0,
                        const Vec3& q1, const Vec3& q2, Vec3& u1, Vec3& u2) {
  const Vec3 n1 = (p1 - p0).cross(p2 - p0), n2 = (q1 - q0).cross(q2 - q0);
  alignas(16) double l[2] = {n1.squaredNorm(), n2.squaredNorm()};
  sqrt_pairs(l, 2);
#if defined(__SSE2__)
  // The six component quotients n / l, two at a time.
  alignas(16) double q[6];
  _mm_store_pd(q, _mm_div_pd(_mm_set_pd(n1.y(), n1.x()), _mm_set1_pd(l[0])));
  _mm_store_pd(q + 2, _mm_div_pd(_mm_set_pd(n2.x(), n1.z()), _mm_set_pd(l[1], l[0])));
  _mm_store_pd(q + 4, _mm_div_pd(_mm_set_pd(n2.z(), n2.y()), _mm_set1_pd(l[1])));
  u1 = l[0] > 0 ? Vec3(q[0], q[1], q[2]) : Vec3(Vec3::Zero());
  u2 = l[1] > 0 ? Vec3(q[3], q[4], q[5]) : Vec3(Vec3::Zero());
#else
  u1 = l[0] > 0 ? Vec3(n1 / l[0]) : Vec3(Vec3::Zero());
  u2 = l[1] > 0 ? Vec3(n2 / l[1]) : Vec3(Vec3::Zero());
#endif
}

struct EvalResult {
  double delta = 0;      // energy after - before
  double tol = 0;        // changes above -tol count as no improvement
  double min_cos = 1;    // smallest dihedral cosine after the flip (annealing guard)
  bool ok = false;       // energy defined here (min angle: new normals agree)
  bool degenerate = false;  // a new triangle would have zero area
};

/// The energy change of flipping q (not Random: that one is drawn by the caller).
EvalResult evaluate(const State& s, const Quad& q, bool want_min_cos) {
  const Manifold& m = s.m;
  const Params& p = s.p;
  EvalResult r;
  if (p.energy == Energy::Valency) {
    auto dev = [&](VertexID v, int dv) {
      const int t = s.bnd[v.index()] ? 4 : 6;
      const int x = s.val[v.index()] + dv - t;
      return x * x;
    };
    const int before = dev(q.a, 0) + dev(q.b, 0) + dev(q.c, 0) + dev(q.d, 0);
    const int after = dev(q.a, -1) + dev(q.b, -1) + dev(q.c, 1) + dev(q.d, 1);
    r.delta = after - before;
    r.tol = 0.5;
    r.ok = true;
    if (!want_min_cos) return r;
  }
  const Vec3 &pa = m.pos(q.a), &pb = m.pos(q.b), &pc = m.pos(q.c), &pd = m.pos(q.d);
  if (p.energy == Energy::MinAngle) {
    // The four triangles share six edges: one length each, twelve corners.
    const Vec3 ab = pb - pa, ac = pc - pa, bc = pc - pb, bd = pd - pb, ad = pd - pa, cd = pd - pc;
    // Inverse lengths (0 for a zero length), two at a time.
    alignas(16) double il[6] = {ab.squaredNorm(), ac.squaredNorm(), bc.squaredNorm(),
                                bd.squaredNorm(), ad.squaredNorm(), cd.squaredNorm()};
    sqrt_pairs(il, 6);
    inverse_pairs(il, 6);
    const double iab = il[0], iac = il[1], ibc = il[2], ibd = il[3], iad = il[4], icd = il[5];
    // Largest corner cosine of a triangle; 1 (angle 0) if an edge is zero.
    auto tri = [](double i0, double i1, double i2, double c0, double c1, double c2) {
      if (i0 == 0 || i1 == 0 || i2 == 0) return 1.0;
      return std::max({c0, c1, c2});
    };
    const double before =
        std::max(tri(iab, iac, ibc, ab.dot(ac) * iab * iac, -ab.dot(bc) * iab * ibc,
                     ac.dot(bc) * iac * ibc),
                 tri(iab, iad, ibd, ab.dot(ad) * iab * iad, -ab.dot(bd) * iab * ibd,
                     ad.dot(bd) * iad * ibd));
    const double after =
        std::max(tri(iac, iad, icd, ac.dot(ad) * iac * iad, -ac.dot(cd) * iac * icd,
                     ad.dot(cd) * iad * icd),
                 tri(ibd, ibc, icd, bd.dot(bc) * ibd * ibc, bd.dot(cd) * ibd * icd,
                     -bc.dot(cd) * ibc * icd));
    r.delta = after - before;
    r.tol = 1e-12;
    // No gain (the common case) needs no normals; otherwise the new pair
    // must not fold.
    if (!want_min_cos && !(r.delta < -r.tol)) return r;
    if (!(tri_normal(pa, pc, pd).dot(tri_normal(pb, pd, pc)) > p.thresh)) return r;
    r.ok = true;
    if (!want_min_cos) return r;
  }
  Vec3 g1, g2;
  tri_normals(pa, pc, pd, pb, pd, pc, g1, g2);
  // Normals of the outer faces across the quad edges (zero across a boundary).
  auto outer = [&](HalfEdgeID x) {
    const FaceID f = m.face(Manifold::opp(x));
    return f.valid() ? s.fn[f.index()] : Vec3(Vec3::Zero());
  };
  const Vec3 na = outer(q.hn), nb = outer(q.hp), nc = outer(q.hon), nd = outer(q.hop);
  const bool ha = m.face(Manifold::opp(q.hn)).valid(), hb = m.face(Manifold::opp(q.hp)).valid(),
             hc = m.face(Manifold::opp(q.hon)).valid(), hd = m.face(Manifold::opp(q.hop)).valid();
  if (want_min_cos) {
    r.degenerate = g1.isZero(0) || g2.isZero(0);
    double mc = clamp_cos(g1.dot(g2));
    if (ha) mc = std::min(mc, clamp_cos(g1.dot(na)));
    if (hb) mc = std::min(mc, clamp_cos(g2.dot(nb)));
    if (hc) mc = std::min(mc, clamp_cos(g2.dot(nc)));
    if (hd) mc = std::min(mc, clamp_cos(g1.dot(nd)));
    r.min_cos = mc;
  }
  if (p.energy != Energy::Curvature && p.energy != Energy::Dihedral) return r;
  const Vec3 &n1 = s.fn[q.f1.index()], &n2 = s.fn[q.f2.index()];
  // Ten terms len * f(cos): before in x[0, 5), after in x[5, 10), for the
  // edges ab | ac, cb, bd, da before and cd | ac, cb, bd, da after (the outer
  // four only where a face lies across; the others are computed and unused).
  alignas(16) double len[6] = {(pa - pb).squaredNorm(), (pc - pd).squaredNorm(),
                               (pa - pc).squaredNorm(), (pc - pb).squaredNorm(),
                               (pb - pd).squaredNorm(), (pd - pa).squaredNorm()};
  sqrt_pairs(len, 6);
  const double lab = len[0], lcd = len[1], lac = len[2], lcb = len[3], lbd = len[4], lda = len[5];
  alignas(16) double x[10] = {n1.dot(n2), n1.dot(na), n1.dot(nb), n2.dot(nc), n2.dot(nd),
                              g1.dot(g2), g1.dot(na), g2.dot(nb), g2.dot(nc), g1.dot(nd)};
  const double xl[10] = {lab, lac, lcb, lbd, lda, lcd, lac, lcb, lbd, lda};
  const bool angle = p.energy == Energy::Curvature || p.alpha;
  for (int i = 0; i < 10; ++i) {
    const double c = clamp_cos(x[i]);
    x[i] = angle ? xl[i] * std::acos(c) : xl[i] * (1.0 - c);
  }
  if (p.energy == Energy::Dihedral) {
    if (p.inv_gamma == 0.25) {
      sqrt_pairs(x, 10);
      sqrt_pairs(x, 10);
    } else if (p.inv_gamma == 0.5) {
      sqrt_pairs(x, 10);
    } else if (p.inv_gamma != 1.0) {
      for (double& t : x) t = std::pow(t, p.inv_gamma);
    }
  }
  double before = x[0], after = x[5];
  if (ha) {
    before += x[1];
    after += x[6];
  }
  if (hb) {
    before += x[2];
    after += x[7];
  }
  if (hc) {
    before += x[3];
    after += x[8];
  }
  if (hd) {
    before += x[4];
    after += x[9];
  }
  r.delta = after - before;
  r.tol = 1e-12 * (before + after) + std::numeric_limits<double>::min();
  r.ok = std::isfinite(r.delta);
  return r;
}


/// Which term an edge energy sums, as a template argument (the energy's
/// branches leave the inner loops): the kAngle bit for acos(c) (curvature,
/// alpha) instead of 1 - c; the low bits for the power 1 / gamma applied
/// (dihedral): kPowNone (none: curvature, or gamma 1), kPowQuarter, kPowHalf
/// or kPowAny. kNotEdge: not an edge energy.
constexpr int kNotEdge = -1, kPowNone = 0, kPowQuarter = 1, kPowHalf = 2, kPowAny = 3,
              kAngle = 4;

int term_kind(const Params& p) {
  if (p.energy != Energy::Curvature && p.energy != Energy::Dihedral) return kNotEdge;
  int k = (p.energy == Energy::Curvature || p.alpha) ? kAngle : 0;
  if (p.energy == Energy::Dihedral)
    k |= p.inv_gamma == 0.25  ? kPowQuarter
         : p.inv_gamma == 0.5 ? kPowHalf
         : p.inv_gamma != 1.0 ? kPowAny
                              : kPowNone;
  return k;
}

/// f(std::integral_constant<int, k>()) for k = a term_kind() value.
template <class F>
void with_term_kind(int k, F&& f) {
  switch (k) {
    case 0: return f(std::integral_constant<int, 0>());
    case 1: return f(std::integral_constant<int, 1>());
    case 2: return f(std::integral_constant<int, 2>());
    case 3: return f(std::integral_constant<int, 3>());
    case 4: return f(std::integral_constant<int, 4>());
    case 5: return f(std::integral_constant<int, 5>());
    case 6: return f(std::integral_constant<int, 6>());
    case 7: return f(std::integral_constant<int, 7>());
    default: return f(std::integral_constant<int, kNotEdge>());
  }
}

/// Edges evaluated together: their memory reads are issued (prefetched) level
/// by level for the whole batch before any is used, so the cache misses of
/// different edges overlap instead of following one another.
constexpr std::size_t kBatch = 32;

#if defined(__SSE2__)
/// A batch of edge-energy evaluations, one edge per lane (see
/// flip_terms.inc). Corners a, b, c, d; normals of the two faces (n) and of
/// the faces across ac, cb, bd, da (no, zero where none, with keep all ones
/// there and zero elsewhere); the terms, in the order ab, ac, cb, bd, da
/// before the flip, cd, ac, cb, bd, da after it.
struct TermBatch {
  alignas(32) double p[4][3][kBatch];
  alignas(32) double n[2][3][kBatch];
  alignas(32) double no[4][3][kBatch];
  alignas(32) double keep[4][kBatch];
  alignas(32) double len[10][kBatch];
  alignas(32) double t[10][kBatch];
  alignas(32) double delta[kBatch];
  alignas(32) double tol[kBatch];
};

/// Lanes computed for n edges: a multiple of every register width.
inline std::size_t padded_lanes(std::size_t n) { return (n + 3) & ~std::size_t{3}; }

namespace sse2 {
using vd = __m128d;
constexpr std::size_t kW = 2;
inline vd ld(const double* p) { return _mm_load_pd(p); }
inline void st(double* p, vd v) { _mm_store_pd(p, v); }
inline vd set1(double x) { return _mm_set1_pd(x); }
inline vd add(vd a, vd b) { return _mm_add_pd(a, b); }
inline vd sub(vd a, vd b) { return _mm_sub_pd(a, b); }
inline vd mul(vd a, vd b) { return _mm_mul_pd(a, b); }
inline vd div(vd a, vd b) { return _mm_div_pd(a, b); }
inline vd sqrt(vd a) { return _mm_sqrt_pd(a); }
inline vd min_(vd a, vd b) { return _mm_min_pd(a, b); }  // b where either is NaN
inline vd max_(vd a, vd b) { return _mm_max_pd(a, b); }
inline vd and_(vd a, vd b) { return _mm_and_pd(a, b); }
inline vd gt(vd a, vd b) { return _mm_cmpgt_pd(a, b); }
#include "flip_terms.inc"
}  // namespace sse2

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define HMESH_FLIPS_AVX2 1
#pragma GCC push_options
#pragma GCC target("avx2")
namespace avx2 {
using vd = __m256d;
constexpr std::size_t kW = 4;
inline vd ld(const double* p) { return _mm256_load_pd(p); }
inline void st(double* p, vd v) { _mm256_store_pd(p, v); }
inline vd set1(double x) { return _mm256_set1_pd(x); }
inline vd add(vd a, vd b) { return _mm256_add_pd(a, b); }
inline vd sub(vd a, vd b) { return _mm256_sub_pd(a, b); }
inline vd mul(vd a, vd b) { return _mm256_mul_pd(a, b); }
inline vd div(vd a, vd b) { return _mm256_div_pd(a, b); }
inline vd sqrt(vd a) { return _mm256_sqrt_pd(a); }
inline vd min_(vd a, vd b) { return _mm256_min_pd(a, b); }  // b where either is NaN
inline vd max_(vd a, vd b) { return _mm256_max_pd(a, b); }
inline vd and_(vd a, vd b) { return _mm256_and_pd(a, b); }
inline vd gt(vd a, vd b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
#include "flip_terms.inc"
}  // namespace avx2
#pragma GCC pop_options
#endif

/// batch_terms<K> with the widest registers this processor has.
template <int K>
void batch_terms_best(TermBatch& b, std::size_t n, double inv_gamma) {
#if defined(HMESH_FLIPS_AVX2)
  static const bool have_avx2 = __builtin_cpu_supports("avx2");
  if (have_avx2) return avx2::batch_terms<K>(b, n, inv_gamma);
#endif
  sse2::batch_terms<K>(b, n, inv_gamma);
}
#endif

/// Apply the flip of q (preconditions checked by the caller).
void apply_flip(State& s, const Quad& q) {
  Manifold& m = s.m;
  m.set_face(q.hop, q.f1);
  m.set_face(q.hp, q.f2);
  m.set_last(q.f1, q.h);
  m.set_last(q.f2, q.ho);
  m.link(q.hn, q.h);
  m.link(q.h, q.hop);
  m.link(q.hop, q.hn);
  m.link(q.hon, q.ho);
  m.link(q.ho, q.hp);
  m.link(q.hp, q.hon);
  m.set_vert(q.h, q.d);
  m.set_vert(q.ho, q.c);
  if (m.out(q.a) == q.ho) m.set_out(q.a, q.hn);
  if (m.out(q.b) == q.h) m.set_out(q.b, q.hon);
  --s.val[q.a.index()];
  --s.val[q.b.index()];
  ++s.val[q.c.index()];
  ++s.val[q.d.index()];
  if (s.need_normals) {
    s.fn[q.f1.index()] = tri_normal(m.pos(q.a), m.pos(q.c), m.pos(q.d));
    s.fn[q.f2.index()] = tri_normal(m.pos(q.b), m.pos(q.d), m.pos(q.c));
  }
}

/// One candidate flip with its quad vertices and key.
struct Cand {
  std::uint64_t key;
  std::uint32_t e;
  std::uint32_t v[4];
};

Cand make_cand(const Quad& q, std::uint32_t e, std::uint64_t key) {
  return Cand{key, e, {q.a.index(), q.b.index(), q.c.index(), q.d.index()}};
}

/// Move v into fresh storage for n elements that has the huge-page hint
/// before its first touch (a plain reserve would copy the old elements into
/// 4 KiB pages first: on virtual machines each first touch of such a page is
/// a costly fault, and the rounds' lists reach tens of MB).
template <class T>
void grow_hinted(std::vector<T>& v, std::size_t n) {
  std::vector<T> w;
  detail::reserve_hinted(w, n);
  w.insert(w.end(), v.begin(), v.end());
  v.swap(w);
}

/// Double v's capacity (at least to 2 MiB) through grow_hinted; kept out of
/// line so that push() inlines.
template <class T>
[[gnu::noinline]] void grow_for_push(std::vector<T>& v) {
  grow_hinted(v, std::max(2 * v.capacity(), (std::size_t{2} << 20) / sizeof(T)));
}

/// v.push_back(x), growing by doubling (at least to 2 MiB) through grow_hinted.
template <class T>
inline void push(std::vector<T>& v, const T& x) {
  if (v.size() == v.capacity()) [[unlikely]]
    grow_for_push(v);
  v.push_back(x);
}

/// detail::ThreadLists whose lists grow with push() and whose flattening
/// reserves the whole result at once; the lists keep their storage, so later
/// rounds reuse it.
template <class T>
class HintedLists {
 public:
  std::vector<T>& local() { return lists_.local(); }
  void flatten_into(std::vector<T>& out) {
    std::size_t n = out.size();
    for (auto& l : lists_) n += l.size();
    if (n > out.capacity()) grow_hinted(out, n);
    for (auto& l : lists_) {
      out.insert(out.end(), l.begin(), l.end());
      l.clear();
    }
  }

 private:
  tbb::enumerable_thread_specific<std::vector<T>> lists_;
};

/// The candidates that are the smallest key at each of their four vertices;
/// vmin is all kNoKey before and after.
void select_independent(const std::vector<Cand>& cands, std::vector<std::uint64_t>& vmin,
                        std::vector<std::uint8_t>& selected) {
  const std::size_t n = cands.size();
  selected.assign(n, 0);
  // Each pass prefetches the vertex slots of the candidate kAhead places on.
  constexpr std::size_t kAhead = 16;
  auto ahead = [&](std::size_t i) {
    if (i + kAhead < n)
      for (std::uint32_t v : cands[i + kAhead].v) __builtin_prefetch(vmin.data() + v);
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        ahead(i);
                        for (std::uint32_t v : cands[i].v) detail::atomic_min(vmin[v], cands[i].key);
                      }
                    });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        ahead(i);
                        bool best = true;
                        for (std::uint32_t v : cands[i].v) best = best && vmin[v] == cands[i].key;
                        selected[i] = best;
                      }
                    });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        ahead(i);
                        for (std::uint32_t v : cands[i].v) detail::atomic_store(vmin[v], kNoKey);
                      }
                    });
}

/// One flag bit per element. set() and claim() may run concurrently with
/// each other; test(), take_word() and clear_all() run in phases of their own.
class Bits {
 public:
  void reset(std::size_t n) { detail::assign_huge(w_, (n + 63) / 64, std::uint64_t{0}); }
  void clear_all() {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, w_.size(), 1 << 14),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        std::memset(w_.data() + r.begin(), 0, r.size() * sizeof(std::uint64_t));
                      });
  }
  bool test(std::uint32_t i) const { return (w_[i >> 6] >> (i & 63)) & 1u; }
  void set(std::uint32_t i) {
    std::atomic_ref<std::uint64_t>(w_[i >> 6]).fetch_or(bit(i), std::memory_order_relaxed);
  }
  /// Set bit i; true if this call changed it.
  bool claim(std::uint32_t i) {
    std::atomic_ref<std::uint64_t> r(w_[i >> 6]);
    if (r.load(std::memory_order_relaxed) & bit(i)) return false;
    return (r.fetch_or(bit(i), std::memory_order_relaxed) & bit(i)) == 0;
  }
  std::size_t words() const { return w_.size(); }
  /// Word k (bits 64k ...), cleared.
  std::uint64_t take_word(std::size_t k) { return std::exchange(w_[k], 0); }

 private:
  static std::uint64_t bit(std::uint32_t i) { return std::uint64_t{1} << (i & 63); }
  std::vector<std::uint64_t> w_;
};

/// select_independent for the greedy rounds, which keep vmin from round to
/// round: on entry vmin[v] is the smallest key of the candidates at v for
/// every vertex whose candidate set is unchanged since the last selection
/// (bit v of vchg clear), and kNoKey at the others (all of them when `all`).
/// Only the candidates at a changed vertex are looked at: the others were not
/// selected last time, and the vertex that blocked each of them still holds
/// the same candidates, so they are not selected now either. The selected
/// set is therefore exactly select_independent's. On exit vmin[v] is the
/// smallest key at every v, selected[i] flags the selected candidates and
/// `taken` lists them (in no particular order). `lists` is scratch space
/// (empty on entry and exit), kept by the caller so its memory is reused.
void select_changed(const std::vector<Cand>& cands, std::vector<std::uint64_t>& vmin,
                    const Bits& vchg, bool all, std::vector<std::uint8_t>& selected,
                    std::vector<std::uint32_t>& active, std::vector<std::uint32_t>& taken,
                    HintedLists<std::uint32_t>& lists) {
  const std::size_t n = cands.size();
  selected.assign(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      auto& l = lists.local();
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        const Cand& c = cands[i];
                        bool any = all;
                        for (std::uint32_t v : c.v)
                          if (all || vchg.test(v)) {
                            detail::atomic_min(vmin[v], c.key);
                            any = true;
                          }
                        if (any) push(l, static_cast<std::uint32_t>(i));
                      }
                    });
  active.clear();
  lists.flatten_into(active);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, active.size(), 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      auto& l = lists.local();
                      constexpr std::size_t kAhead = 8;
                      for (std::size_t k = r.begin(); k != r.end(); ++k) {
                        if (k + kAhead < r.end())
                          for (std::uint32_t v : cands[active[k + kAhead]].v)
                            __builtin_prefetch(vmin.data() + v);
                        const Cand& c = cands[active[k]];
                        bool best = true;
                        for (std::uint32_t v : c.v) best = best && vmin[v] == c.key;
                        if (best) {
                          selected[active[k]] = 1;
                          push(l, active[k]);
                        }
                      }
                    });
  taken.clear();
  lists.flatten_into(taken);
}

/// Flag the edges whose energy change may differ after the flip of edge e
/// (just applied). Min angle: only the five edges of the two new triangles
/// (the change depends on the quad alone). Dihedral and curvature: also the
/// edges of the faces across the four quad edges (their quads contain a new
/// triangle). Valency: every edge whose quad contains one of the four
/// vertices. Everything read lies in faces around the quad's vertices, which
/// the other flips of the round (disjoint quad vertices) do not touch, so
/// this may run while they are being applied. Each edge this call flags
/// first (its bit was clear) is appended to `fresh`, so the flips' lists
/// together hold every flagged edge once, each next to the flip that
/// flagged it.
void mark_flip(const State& s, std::uint32_t e, const std::uint32_t (&v)[4], Bits& dirty,
               std::vector<std::uint32_t>& fresh) {
  const Manifold& m = s.m;
  const Energy en = s.p.energy;
  auto mark = [&](HalfEdgeID h) {
    if (dirty.claim(h.index() >> 1)) push(fresh, h.index() >> 1);
  };
  if (en == Energy::Valency) {
    for (std::uint32_t x : v)
      m.for_each_outgoing(VertexID{x}, [&](HalfEdgeID h) {
        mark(h);
        if (m.face(h).valid()) mark(m.next(h));
      });
    return;
  }
  Quad q;
  s.get_quad(e, q);  // the new quad of the flipped edge
  mark(q.h);
  for (HalfEdgeID x : {q.hn, q.hp, q.hon, q.hop}) {
    mark(x);
    if (en == Energy::MinAngle) continue;
    const HalfEdgeID y = Manifold::opp(x);
    const FaceID g = m.face(y);
    if (!g.valid()) continue;
    if (s.all_tri || s.tri[g.index()]) {
      // A triangle: its other two edges are next(y) and prev(y), both read
      // from the lines of y (no dependent miss on next(next(y))).
      mark(m.next(y));
      mark(m.prev(y));
      continue;
    }
    for (HalfEdgeID z = m.next(y); z != y; z = m.next(z)) mark(z);
  }
}


/// Evaluate the edges es[0, n) (n <= kBatch) for the greedy descent; the
/// improving ones go to out. The results are those of evaluate() edge by edge.
/// K is term_kind(s.p): the edge energies go through batch_terms.
template <int K>
void evaluate_batch(const State& s, const std::uint32_t* es, std::size_t n,
                    std::vector<Cand>& out) {
  const Manifold& m = s.m;
  const std::uint32_t* nx = m.next_array().data();
  const std::uint32_t* pv = m.prev_array().data();
  const std::uint32_t* vt = m.vert_array().data();
  const std::uint32_t* fc = m.face_array().data();
  const Vec3* pos = m.position_array().data();
  const Vec3* fn = s.fn.data();
  const std::uint8_t* tri = s.tri.data();
  auto pf = [](const void* p) { __builtin_prefetch(p); };
  // A Vec3 (24 bytes) may straddle two cache lines: fetch both.
  auto pf3 = [](const Vec3* p) {
    __builtin_prefetch(p);
    __builtin_prefetch(reinterpret_cast<const char*>(p) + sizeof(Vec3) - 1);
  };
  auto alive = [&](std::uint32_t e) { return s.all_alive || m.edge_in_use(EdgeID{e}); };
  // Level 0: the edge's own halfedges (both in one line of each array).
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t h = 2 * es[i];
    pf(nx + h);
    pf(pv + h);
    pf(vt + h);
    pf(fc + h);
  }
  // Level 1: the neighbouring halfedges, the faces' flags, the end points.
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t h = 2 * es[i];
    const std::uint32_t f1 = fc[h], f2 = fc[h + 1];
    if (!alive(es[i]) || f1 == Manifold::kNone || f2 == Manifold::kNone) continue;
    if (!s.all_tri) {
      pf(tri + f1);
      pf(tri + f2);
    }
    const std::uint32_t hn = nx[h], hon = nx[h + 1];
    pf(vt + hn);
    pf(vt + hon);
    pf3(pos + vt[h]);
    pf3(pos + vt[h + 1]);
    if (s.need_normals) {
      pf(fc + (hn ^ 1u));
      pf(fc + (hon ^ 1u));
      pf(fc + (pv[h] ^ 1u));
      pf(fc + (pv[h + 1] ^ 1u));
      pf3(fn + f1);
      pf3(fn + f2);
    }
  }
  // Level 2: the quads, the other two corners, the outer faces' normals.
  // (Flippability is checked when a candidate is taken.)
  Quad qs[kBatch];
  bool ok[kBatch];
  for (std::size_t i = 0; i < n; ++i) {
    Quad& q = qs[i];
    ok[i] = alive(es[i]) && s.get_quad(es[i], q);
    if (!ok[i]) continue;
    pf3(pos + q.c.index());
    pf3(pos + q.d.index());
    if (s.need_normals)
      for (HalfEdgeID x : {q.hn, q.hp, q.hon, q.hop})
        if (const std::uint32_t g = fc[x.index() ^ 1u]; g != Manifold::kNone) pf3(fn + g);
  }
#if defined(__SSE2__)
  if constexpr (K != kNotEdge) {
    // The edges' inputs lane by lane, then their energy changes together.
    TermBatch b;
    std::uint32_t lane_of[kBatch];
    std::size_t lanes = 0;
    const double all_ones = std::bit_cast<double>(~std::uint64_t{0});
    auto put = [&](double (&dst)[3][kBatch], std::size_t j, const Vec3& v) {
      dst[0][j] = v.x();
      dst[1][j] = v.y();
      dst[2][j] = v.z();
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!ok[i]) continue;
      const Quad& q = qs[i];
      const std::size_t j = lanes++;
      lane_of[j] = static_cast<std::uint32_t>(i);
      put(b.p[0], j, pos[q.a.index()]);
      put(b.p[1], j, pos[q.b.index()]);
      put(b.p[2], j, pos[q.c.index()]);
      put(b.p[3], j, pos[q.d.index()]);
      put(b.n[0], j, fn[q.f1.index()]);
      put(b.n[1], j, fn[q.f2.index()]);
      const HalfEdgeID outer[4] = {q.hn, q.hp, q.hon, q.hop};
      for (int k = 0; k < 4; ++k) {
        const std::uint32_t g = fc[outer[k].index() ^ 1u];
        const bool there = g != Manifold::kNone;
        put(b.no[k], j, there ? fn[g] : Vec3(Vec3::Zero()));
        b.keep[k][j] = there ? all_ones : 0.0;
      }
    }
    if (lanes == 0) return;
    // Zero the padding lanes (their results are not used).
    for (std::size_t j = lanes; j < padded_lanes(lanes); ++j) {
      for (int k = 0; k < 4; ++k) {
        put(b.p[k], j, Vec3::Zero());
        put(b.no[k], j, Vec3::Zero());
        b.keep[k][j] = 0.0;
      }
      put(b.n[0], j, Vec3::Zero());
      put(b.n[1], j, Vec3::Zero());
    }
    batch_terms_best<K>(b, lanes, s.p.inv_gamma);
    for (std::size_t j = 0; j < lanes; ++j) {
      const double delta = b.delta[j];
      if (std::isfinite(delta) && delta < -b.tol[j]) {
        const std::uint32_t i = lane_of[j];
        push(out, make_cand(qs[i], es[i], detail::make_key(delta, es[i])));
      }
    }
    return;
  }
#endif
  for (std::size_t i = 0; i < n; ++i) {
    if (!ok[i]) continue;
    const EvalResult ev = evaluate(s, qs[i], false);
    if (ev.ok && ev.delta < -ev.tol)
      push(out, make_cand(qs[i], es[i], detail::make_key(ev.delta, es[i])));
  }
}

/// Selected candidates applied together, their reads prefetched level by
/// level as in evaluate_batch.
constexpr std::size_t kApplyBatch = 16;

/// Check and apply the selected candidates cands[idx[0, n)] (n <=
/// kApplyBatch), flagging the edges to evaluate again in dirty and listing
/// them in fresh (see mark_flip). Taken flips have disjoint quads, and the test
/// reads only the rings of the quad's vertices, so the outcome is that of
/// doing them one by one in any order.
void apply_batch(State& s, const std::vector<Cand>& cands, const std::uint32_t* idx,
                 std::size_t n, Bits& dirty, std::vector<std::uint32_t>& fresh) {
  const Manifold& m = s.m;
  const std::uint32_t* nx = m.next_array().data();
  const std::uint32_t* pv = m.prev_array().data();
  const std::uint32_t* vt = m.vert_array().data();
  const std::uint32_t* fc = m.face_array().data();
  const std::uint32_t* out = m.out_array().data();
  const Vec3* pos = m.position_array().data();
  auto pf = [](const void* p) { __builtin_prefetch(p); };
  // Level 0: the edge's halfedges, the four corners' valencies and out().
  for (std::size_t i = 0; i < n; ++i) {
    const Cand& c = cands[idx[i]];
    const std::uint32_t h = 2 * c.e;
    pf(nx + h);
    pf(pv + h);
    pf(vt + h);
    pf(fc + h);
    for (std::uint32_t v : c.v) {
      pf(s.val.data() + v);
      pf(out + v);
      if (s.need_normals) pf(pos + v);
    }
  }
  // Level 1: the four other halfedges of the quad, the faces' flags, the
  // first step of the ring walks from c and d.
  for (std::size_t i = 0; i < n; ++i) {
    const Cand& c = cands[idx[i]];
    const std::uint32_t h = 2 * c.e;
    for (std::uint32_t x : {nx[h], pv[h], nx[h + 1], pv[h + 1]}) {
      pf(nx + x);
      pf(pv + x);
      pf(vt + x);
      pf(fc + x);
    }
    const std::uint32_t f1 = fc[h], f2 = fc[h + 1];
    if (f1 != Manifold::kNone) pf(s.tri.data() + f1);
    if (f2 != Manifold::kNone) pf(s.tri.data() + f2);
    for (std::uint32_t v : {c.v[2], c.v[3]})
      if (const std::uint32_t o = out[v]; o != Manifold::kNone) {
        pf(pv + o);
        pf(vt + o);
      }
  }
  // s.flippable() of every candidate, the adjacency walks of all of them
  // advanced in lockstep so that their cache misses overlap (each walk's
  // steps depend on each other). A walk stops at the first hit: the answer
  // is the same.
  Quad qs[kApplyBatch];
  bool ok[kApplyBatch];
  std::uint32_t cur[kApplyBatch], first[kApplyBatch], target[kApplyBatch];
  std::size_t walking[kApplyBatch], nw = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Quad& q = qs[i];
    s.get_quad(cands[idx[i]].e, q);
    ok[i] = !((s.val[q.a.index()] < 4 && !s.bnd[q.a.index()]) ||
              (s.val[q.b.index()] < 4 && !s.bnd[q.b.index()]) || q.c == q.d);
    if (!ok[i]) continue;
    // Walk around the end with the smaller valency, as flippable() does.
    const bool c_smaller = s.val[q.c.index()] <= s.val[q.d.index()];
    const std::uint32_t x = (c_smaller ? q.c : q.d).index();
    target[i] = (c_smaller ? q.d : q.c).index();
    first[i] = cur[i] = out[x];
    if (first[i] != Manifold::kNone) walking[nw++] = i;
  }
  while (nw != 0) {
    std::size_t left = 0;
    for (std::size_t k = 0; k < nw; ++k) {
      const std::size_t i = walking[k];
      const std::uint32_t h = cur[i];
      if (vt[h] == target[i]) {
        ok[i] = false;  // c and d are adjacent already
        continue;
      }
      const std::uint32_t g = pv[h] ^ 1u;  // opp(prev(h)): the next outgoing halfedge
      if (g == first[i]) continue;
      cur[i] = g;
      walking[left++] = i;
    }
    nw = left;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!ok[i]) continue;
    apply_flip(s, qs[i]);
    mark_flip(s, cands[idx[i]].e, cands[idx[i]].v, dirty, fresh);
  }
}

void init_state(State& s) {
  Manifold& m = s.m;
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  detail::assign_huge(s.val, nv, 0);
  detail::assign_huge(s.bnd, nv, std::uint8_t{0});
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 4096),
                    [&](const tbb::blocked_range<std::uint32_t>& r) {
                      for (std::uint32_t i = r.begin(); i != r.end(); ++i) {
                        const VertexID v{i};
                        if (!m.vertex_in_use(v)) continue;
                        int n = 0;
                        m.for_each_outgoing(v, [&](HalfEdgeID) { ++n; });
                        s.val[i] = n;
                        const HalfEdgeID h = m.out(v);
                        s.bnd[i] = h.valid() && !m.face(h).valid();
                      }
                    });
  const auto nf = static_cast<std::uint32_t>(m.no_allocated_faces());
  detail::resize_huge(s.tri, nf);
  if (s.need_normals) detail::resize_huge(s.fn, nf);
  // Triangle flags and (if needed) unit normals in one pass over the faces.
  // The corners of the face kAhead places on are prefetched; two triangles'
  // normals are computed together (tri_normals gives tri_normal's bits).
  const std::uint32_t* nx = m.next_array().data();
  const std::uint32_t* vt = m.vert_array().data();
  const std::uint32_t* ls = m.last_array().data();
  const Vec3* pos = m.position_array().data();
  tbb::parallel_for(
      tbb::blocked_range<std::uint32_t>(0, nf, 4096),
      [&](const tbb::blocked_range<std::uint32_t>& r) {
        constexpr std::uint32_t kAhead = 8;
        auto ahead = [&](std::uint32_t j) {
          if (j >= r.end()) return;
          if (j + kAhead < r.end() && m.face_in_use(FaceID{j + kAhead})) {
            __builtin_prefetch(nx + ls[j + kAhead]);
            __builtin_prefetch(vt + ls[j + kAhead]);
          }
          if (!s.need_normals || !m.face_in_use(FaceID{j})) return;
          const std::uint32_t h = ls[j], n = nx[h], nn = nx[n];
          for (std::uint32_t x : {h, n, nn}) {
            const Vec3* p = pos + vt[x];
            __builtin_prefetch(p);
            __builtin_prefetch(reinterpret_cast<const char*>(p) + sizeof(Vec3) - 1);
          }
        };
        for (std::uint32_t j = r.begin(); j < std::min(r.end(), r.begin() + kAhead); ++j) ahead(j);
        std::uint32_t pending = Manifold::kNone;  // a triangle whose normal waits for a partner
        for (std::uint32_t i = r.begin(); i != r.end(); ++i) {
          ahead(i + kAhead);
          const FaceID f{i};
          if (!m.face_in_use(f)) {
            s.tri[i] = 0;
            if (s.need_normals) s.fn[i] = Vec3::Zero();
            continue;
          }
          const HalfEdgeID h = m.last(f);
          s.tri[i] = m.next(m.next(m.next(h))) == h;
          if (!s.need_normals) continue;
          if (!s.tri[i]) {
            s.fn[i] = m.face_normal(f);
            continue;
          }
          if (pending == Manifold::kNone) {
            pending = i;
            continue;
          }
          auto corners = [&](std::uint32_t g, const Vec3*& p0, const Vec3*& p1, const Vec3*& p2) {
            const HalfEdgeID x = m.last(FaceID{g}), y = m.next(x), z = m.next(y);
            p0 = &m.pos(m.vert(x));
            p1 = &m.pos(m.vert(y));
            p2 = &m.pos(m.vert(z));
          };
          const Vec3 *a0, *a1, *a2, *b0, *b1, *b2;
          corners(pending, a0, a1, a2);
          corners(i, b0, b1, b2);
          tri_normals(*a0, *a1, *a2, *b0, *b1, *b2, s.fn[pending], s.fn[i]);
          pending = Manifold::kNone;
        }
        if (pending != Manifold::kNone) s.fn[pending] = face_unit_normal(m, FaceID{pending});
      });
  s.all_alive = m.no_edges() == m.no_allocated_edges();
  // Every allocated face in use and a triangle (a count, so any thread order).
  const std::size_t ntri = tbb::parallel_reduce(
      tbb::blocked_range<std::uint32_t>(0, nf, 1 << 14), std::size_t{0},
      [&](const tbb::blocked_range<std::uint32_t>& r, std::size_t acc) {
        for (std::uint32_t i = r.begin(); i != r.end(); ++i) acc += s.tri[i];
        return acc;
      },
      [](std::size_t x, std::size_t y) { return x + y; });
  s.all_tri = ntri == nf;
}

/// Greedy descent: rounds of independent improving flips until none is left.
void greedy(State& s) {
  Manifold& m = s.m;
  const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const auto nv = static_cast<std::uint32_t>(m.no_allocated_vertices());
  std::vector<std::uint64_t> vmin;
  detail::assign_huge(vmin, nv, kNoKey);
  Bits dirty;  // edges to evaluate again
  dirty.reset(ne);
  std::vector<std::uint8_t> selected;
  std::vector<Cand> cands, next;
  HintedLists<Cand> found;
  const int kind = term_kind(s.p);
  auto eval = [&](const std::uint32_t* es, std::size_t n, std::vector<Cand>& l) {
    with_term_kind(kind, [&](auto k) { evaluate_batch<decltype(k)::value>(s, es, n, l); });
  };

  // Evaluate every edge, in id order and batches; add the improving ones to
  // `found`.
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, ne, 2048),
                    [&](const tbb::blocked_range<std::uint32_t>& r) {
                      auto& l = found.local();
                      std::uint32_t es[kBatch];
                      for (std::uint32_t e = r.begin(); e < r.end(); e += kBatch) {
                        const auto n = std::min<std::size_t>(kBatch, r.end() - e);
                        for (std::size_t i = 0; i < n; ++i) es[i] = e + static_cast<std::uint32_t>(i);
                        eval(es, n, l);
                      }
                    });
  found.flatten_into(cands);
  // Later rounds evaluate the edges the round's flips flagged, in the order
  // of the flips that flagged them (see mark_flip): the edges next to one
  // flip share most of their reads, which are then still in the cache. The
  // order changes no result: the candidates are used as a set.
  HintedLists<std::uint32_t> fresh;
  std::vector<std::uint32_t> todo;
  auto evaluate_todo = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, todo.size(), 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        auto& l = found.local();
                        for (std::size_t k = r.begin(); k < r.end(); k += kBatch)
                          eval(todo.data() + k, std::min(kBatch, r.end() - k), l);
                      });
  };

  // Vertices whose candidate set changed since the last selection (every
  // vertex before the first round).
  Bits vchg;
  vchg.reset(nv);
  bool all = true;
  std::vector<std::uint32_t> active, taken, changed;
  HintedLists<std::uint32_t> flagged;
  HintedLists<Cand> kept;
  auto flag = [&](const Cand& c, std::vector<std::uint32_t>& l) {
    for (std::uint32_t v : c.v)
      if (vchg.claim(v)) push(l, v);
  };

  for (int round = 0; round < kMaxRounds && !cands.empty(); ++round) {
    select_changed(cands, vmin, vchg, all, selected, active, taken, flagged);
    vchg.clear_all();
    all = false;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, taken.size(), kApplyBatch),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        auto& fl = fresh.local();
                        for (std::size_t k = r.begin(); k < r.end(); k += kApplyBatch)
                          apply_batch(s, cands, taken.data() + k,
                                      std::min(kApplyBatch, r.end() - k), dirty, fl);
                      });
    // Survivors: unselected candidates whose quad did not change. The
    // vertices of the others (taken or stale) get a changed candidate set.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cands.size(), 2048),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        auto& k = kept.local();
                        auto& l = flagged.local();
                        for (std::size_t i = r.begin(); i != r.end(); ++i) {
                          if (!selected[i] && !dirty.test(cands[i].e))
                            push(k, cands[i]);
                          else
                            flag(cands[i], l);
                        }
                      });
    next.clear();
    kept.flatten_into(next);
    todo.clear();
    fresh.flatten_into(todo);
    dirty.clear_all();
    evaluate_todo();
    const std::size_t old_size = next.size();
    found.flatten_into(next);
    // So do the vertices of the new candidates.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(old_size, next.size(), 2048),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        auto& l = flagged.local();
                        for (std::size_t i = r.begin(); i != r.end(); ++i) flag(next[i], l);
                      });
    changed.clear();
    flagged.flatten_into(changed);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, changed.size(), 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i) vmin[changed[i]] = kNoKey;
                      });
    cands.swap(next);
  }
}

/// GEL's simulated annealing schedule in rounds (see flips.h); Random energy
/// is randomize_mesh.
void anneal(State& s, int max_iter) {
  Manifold& m = s.m;
  const auto ne = static_cast<std::uint32_t>(m.no_allocated_edges());
  const bool random = s.p.energy == Energy::Random;
  auto interior = [&](std::uint32_t e) {
    return m.edge_in_use(EdgeID{e}) && m.face(HalfEdgeID{2 * e}).valid() &&
           m.face(HalfEdgeID{2 * e + 1}).valid();
  };
  // Start temperature: -2 x the most negative change (GEL: 1 if none).
  double T = 1;
  if (!random) {
    const double tmin = tbb::parallel_reduce(
        tbb::blocked_range<std::uint32_t>(0, ne, 4096), 0.0,
        [&](const tbb::blocked_range<std::uint32_t>& r, double acc) {
          for (std::uint32_t e = r.begin(); e != r.end(); ++e) {
            Quad q;
            if (!interior(e) || !s.get_quad(e, q)) continue;
            const EvalResult ev = evaluate(s, q, false);
            if (ev.ok) acc = std::min(acc, ev.delta);
          }
          return acc;
        },
        [](double x, double y) { return std::min(x, y); });  // min: exact in any order
    if (tmin < 0) T = -2 * tmin;
  }
  std::vector<std::uint64_t> vmin(m.no_allocated_vertices(), kNoKey);
  std::vector<std::uint8_t> selected, flipped, dummy_dirty(ne, 0);
  std::vector<Cand> pending, rest;
  detail::ThreadLists<Cand> found;
  for (int iter = 0; iter < max_iter; ++iter) {
    const auto pass = static_cast<std::uint64_t>(iter);
    // Every interior triangle-pair edge is visited once this pass, in the
    // order of a hash (the key); independent visits run together.
    std::vector<std::uint32_t> todo;
    for (std::uint32_t e = 0; e < ne; ++e)
      if (interior(e)) todo.push_back(e);
    std::size_t swaps = 0;
    while (!todo.empty()) {
      pending.clear();
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, todo.size(), 2048),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          auto& l = found.local();
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                            const std::uint32_t e = todo[i];
                            Quad q;
                            if (!s.get_quad(e, q)) continue;  // not a triangle pair now
                            const std::uint64_t prio = detail::hash3(kSeed, pass, e) >> 32;
                            l.push_back(make_cand(q, e, (prio << 32) | e));
                          }
                        });
      found.flatten_into(pending);
      if (pending.empty()) break;
      select_independent(pending, vmin, selected);
      flipped.assign(pending.size(), 0);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pending.size(), 512),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                            if (!selected[i]) continue;
                            const std::uint32_t e = pending[i].e;
                            Quad q;
                            s.get_quad(e, q);
                            if (!s.flippable(q)) continue;
                            const EvalResult ev = evaluate(s, q, true);
                            if (!random && !ev.ok) continue;
                            if (!(ev.min_cos > kAnnealMinCos) || ev.degenerate) continue;
                            double delta = random ? detail::unit(detail::hash3(kSeed + 1, pass, e))
                                                  : ev.delta;
                            bool accept = delta < -1e-8;
                            if (!accept) {
                              delta = std::max(1e-8, delta);
                              const double prob = std::min(0.9999, std::exp(-delta / T));
                              accept = detail::unit(detail::hash3(kSeed + 2, pass, e)) < prob;
                            }
                            if (accept) flipped[i] = 1;
                          }
                        });
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pending.size(), 512),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                            if (!flipped[i]) continue;
                            Quad q;
                            s.get_quad(pending[i].e, q);
                            apply_flip(s, q);
                          }
                        });
      std::vector<std::uint32_t> left;
      left.reserve(pending.size());
      for (std::size_t i = 0; i < pending.size(); ++i) {
        swaps += flipped[i];
        if (!selected[i]) left.push_back(pending[i].e);
      }
      todo.swap(left);
    }
    if (iter % 5 == 0 && iter > 0) T *= 0.9;
    if (swaps == 0) break;
  }
}

// Below this many allocated halfedges optimize_valency() and
// randomize_mesh() run on one thread (detail::one_thread_below): their
// rounds are short, and on the 2-vCPU test machine two oneTBB threads against
// one took 1.26x / 1.50x the time on the 3.5 k-vertex bunny (20.9 k
// halfedges) and 1.43x / 1.34x on its loop subdivision (84 k). The other
// energies' rounds cost more per edge and gain from the second thread
// there (minimize_curvature 0.73x on the bunny), so they are left alone.
constexpr std::size_t kFlipsOneThreadBelow = std::size_t{1} << 17;

void run(Manifold& m, const Params& p, bool do_anneal, int max_iter) {
  if (m.no_faces() == 0) return;
  State s{p, m, {}, {}, {}, {}, false, false, false};
  s.need_normals = do_anneal || p.energy == Energy::Curvature || p.energy == Energy::Dihedral;
  init_state(s);
  if (do_anneal)
    anneal(s, max_iter);
  else
    greedy(s);
}

}  // namespace

void minimize_curvature(Manifold& m, bool anneal) {
  Params p;
  p.energy = Energy::Curvature;
  run(m, p, anneal, 10000);
}

void minimize_dihedral_angle(Manifold& m, int max_iter, bool anneal, bool alpha, double gamma) {
  if (max_iter < 0)
    throw InvalidArgument("minimize_dihedral_angle: max_iter must be >= 0, got " +
                          std::to_string(max_iter));
  if (!std::isfinite(gamma) || !(gamma > 0))
    throw InvalidArgument("minimize_dihedral_angle: gamma must be finite and > 0, got " +
                          std::to_string(gamma));
  Params p;
  p.energy = Energy::Dihedral;
  p.inv_gamma = 1.0 / gamma;
  p.alpha = alpha;
  run(m, p, anneal, max_iter);
}

void maximize_min_angle(Manifold& m, double dihedral_thresh, bool anneal) {
  if (std::isnan(dihedral_thresh))
    throw InvalidArgument("maximize_min_angle: dihedral_thresh is NaN");
  Params p;
  p.energy = Energy::MinAngle;
  p.thresh = dihedral_thresh;
  run(m, p, anneal, 10000);
}

void optimize_valency(Manifold& m, bool anneal) {
  Params p;
  p.energy = Energy::Valency;
  detail::one_thread_below(m.no_allocated_halfedges(), kFlipsOneThreadBelow, [&] { run(m, p, anneal, 10000); });
}

void randomize_mesh(Manifold& m, int max_iter) {
  if (max_iter < 0)
    throw InvalidArgument("randomize_mesh: max_iter must be >= 0, got " + std::to_string(max_iter));
  Params p;
  p.energy = Energy::Random;
  detail::one_thread_below(m.no_allocated_halfedges(), kFlipsOneThreadBelow, [&] { run(m, p, true, max_iter); });
}

}  // namespace hmesh
