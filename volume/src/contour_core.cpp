// The block-parallel isocontouring engine (see contour_core.h), with the
// marching cubes case table it derives at start-up.
//
// The case table is built from one rule per cube face rather than typed in:
// on a face whose four corners alternate inside/outside (the ambiguous face
// of marching cubes) the inside corners are always cut off separately, i.e.
// inside voxels connect through faces only (6-connectivity) and outside ones
// also through edges. The rule depends on the face's four states alone, so the
// two cells that share a face draw the same segments on it: the surface has
// no cracks and every crossing edge is shared by exactly four polygons (one
// per cell around it), which makes a closed isosurface a closed 2-manifold.
// The polygons of a cell are the loops formed by chaining its face segments.
#include "contour_core.h"

#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include "hmesh/errors.h"
#include "../../kernel/src/huge_hint.h"

namespace hmesh::detail {
namespace {

// ------------------------------------------------------------ cube geometry
// Corner c = x + 2y + 4z. Edge e = 4 * axis + k; k = b_lo + 2 b_hi, where lo < hi
// are the two other axes and b_* the corner bits the edge keeps fixed.
struct EdgeGeom {
  int axis;
  std::array<int, 3> offset;  // minimum corner of the edge relative to the cell
  int c0, c1;                 // corners at the edge's low and high end
  int face[2];                // the two cube faces (2 * axis + side) holding it
};

constexpr int other_lo(int a) { return a == 0 ? 1 : 0; }
constexpr int other_hi(int a) { return a == 2 ? 1 : 2; }

std::array<EdgeGeom, 12> make_edges() {
  std::array<EdgeGeom, 12> g{};
  for (int e = 0; e < 12; ++e) {
    const int a = e / 4, lo = other_lo(a), hi = other_hi(a);
    const int blo = e & 1, bhi = (e >> 1) & 1;
    EdgeGeom& eg = g[e];
    eg.axis = a;
    eg.offset = {0, 0, 0};
    eg.offset[lo] = blo;
    eg.offset[hi] = bhi;
    eg.c0 = (blo << lo) | (bhi << hi);
    eg.c1 = eg.c0 | (1 << a);
    eg.face[0] = 2 * lo + blo;
    eg.face[1] = 2 * hi + bhi;
  }
  return g;
}
const std::array<EdgeGeom, 12> kEdges = make_edges();

int edge_between(int c0, int c1) {
  const int d = c0 ^ c1;
  const int a = d == 1 ? 0 : d == 2 ? 1 : 2;
  const int base = c0 & ~d;
  const int lo = other_lo(a), hi = other_hi(a);
  return 4 * a + ((base >> lo) & 1) + 2 * ((base >> hi) & 1);
}

bool share_face(int e0, int e1) {
  for (int f0 : kEdges[e0].face)
    for (int f1 : kEdges[e1].face)
      if (f0 == f1) return true;
  return false;
}

// ------------------------------------------------------------ case table
constexpr std::uint8_t kCentroid = 0xff;

struct CaseInfo {
  std::uint8_t nloops = 0;
  std::uint8_t nedges = 0;
  std::uint8_t start[5] = {};          // loop l is edges[start[l] .. start[l+1])
  std::uint8_t edges[12] = {};         // cube edges; each loop in outward (CCW) order
  std::uint8_t apex[4] = {};           // fan apex within the loop, or kCentroid
  std::int8_t loop_of_edge[12] = {};   // loop holding edge e, -1 if e is not crossed
  // Loop step i (edges[i] -> edges[i+1] within its loop) runs on cube face
  // step_face[i] = 2 * axis + side, as segment step_sigma[i] (0 or 1) of that
  // face in an order both cells sharing the face agree on.
  std::uint8_t step_face[12] = {};
  std::uint8_t step_sigma[12] = {};
  std::uint8_t low_segments[3] = {};   // segments on the faces (axis, side 0)
  std::uint8_t low_offset[3] = {};     // segments on the low faces of smaller axes
  std::uint8_t internal_edges = 0;     // fan diagonals and centre spokes
  // Dual mode: bit f set if cube face f carries two segments of one loop (the
  // surface runs through the face twice as one sheet of this cell).
  std::uint8_t joined_faces = 0;
  std::uint8_t seg_on_face[12][6];     // segment (sigma) on face f that ends at edge e, or 0xff
  std::uint8_t seg_ends[6][2][2];      // face f, sigma -> the segment's two cube edges
};

// Face-local number (0..3) of cube edge e on face (a, s); the same for both
// cells sharing the face, since they differ only along a.
int face_local(int a, int e) {
  const int b = kEdges[e].axis, o = 3 - a - b;
  return (b == (a + 1) % 3 ? 0 : 2) + kEdges[e].offset[o];
}

int common_face(int e0, int e1) {
  for (int f0 : kEdges[e0].face)
    for (int f1 : kEdges[e1].face)
      if (f0 == f1) return f0;
  return -1;
}

std::array<CaseInfo, 256> make_cases() {
  std::array<CaseInfo, 256> table{};
  for (int cs = 0; cs < 256; ++cs) {
    auto inside = [&](int c) { return (cs >> c) & 1; };
    int next[12];
    std::fill(std::begin(next), std::end(next), -1);
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        // Corners counter-clockwise seen from outside the cube.
        const int u = (a + 1) % 3, w = (a + 2) % 3;
        int corner[4];
        const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        for (int i = 0; i < 4; ++i) {
          const int j = s ? i : 3 - i;
          corner[i] = (s << a) | (uv[j][0] << u) | (uv[j][1] << w);
        }
        for (int i = 0; i < 4; ++i) {
          if (!inside(corner[i]) || inside(corner[(i + 1) & 3])) continue;
          // Leaving the inside at side i: walk back over the run of inside
          // corners to the side where it was entered; cut that run off.
          int m = i;
          while (inside(corner[(m + 3) & 3])) m = (m + 3) & 3;
          const int enter = (m + 3) & 3;
          next[edge_between(corner[i], corner[(i + 1) & 3])] =
              edge_between(corner[enter], corner[(enter + 1) & 3]);
        }
      }
    CaseInfo& ci = table[cs];
    std::fill(std::begin(ci.loop_of_edge), std::end(ci.loop_of_edge), std::int8_t{-1});
    // Segment e -> next[e] for every exit edge e: its face and canonical index.
    int seg_face[12], seg_sigma[12];
    for (int e = 0; e < 12; ++e) {
      seg_face[e] = next[e] < 0 ? -1 : common_face(e, next[e]);
      HMESH_ASSERT(next[e] < 0 || seg_face[e] >= 0);
    }
    for (int e = 0; e < 12; ++e) {
      if (next[e] < 0) continue;
      const int a = seg_face[e] / 2;
      const int key = std::min(face_local(a, e), face_local(a, next[e]));
      seg_sigma[e] = 0;
      for (int o = 0; o < 12; ++o)
        if (o != e && next[o] >= 0 && seg_face[o] == seg_face[e] &&
            std::min(face_local(a, o), face_local(a, next[o])) < key)
          seg_sigma[e] = 1;
      if (seg_face[e] % 2 == 0) ++ci.low_segments[a];
    }
    ci.low_offset[1] = ci.low_segments[0];
    ci.low_offset[2] = static_cast<std::uint8_t>(ci.low_segments[0] + ci.low_segments[1]);
    bool seen[12] = {};
    for (int e = 0; e < 12; ++e) {
      if (next[e] < 0 || seen[e]) continue;
      // The chain of next[] runs with the inside on its left seen from outside,
      // i.e. clockwise around the outward normal: store it reversed.
      int chain[12], k = 0;
      for (int x = e; !seen[x]; x = next[x]) {
        seen[x] = true;
        chain[k++] = x;
        HMESH_ASSERT(next[x] >= 0);
      }
      const int l = ci.nloops++;
      ci.start[l] = ci.nedges;
      for (int i = k - 1; i >= 0; --i) {
        ci.loop_of_edge[chain[i]] = static_cast<std::int8_t>(l);
        ci.edges[ci.nedges++] = static_cast<std::uint8_t>(chain[i]);
      }
      ci.start[l + 1] = ci.nedges;
      // Step i of the stored (reversed) loop is chain segment L[i+1] -> L[i].
      for (int i = 0; i < k; ++i) {
        const int from = ci.edges[ci.start[l] + (i + 1) % k];
        ci.step_face[ci.start[l] + i] = static_cast<std::uint8_t>(seg_face[from]);
        ci.step_sigma[ci.start[l] + i] = static_cast<std::uint8_t>(seg_sigma[from]);
      }
      // A fan whose diagonals never join two vertices of one cube face: such a
      // diagonal could be drawn by the neighbour across that face as well.
      ci.apex[l] = kCentroid;
      const std::uint8_t* L = ci.edges + ci.start[l];
      for (int ap = 0; ap < k && ci.apex[l] == kCentroid; ++ap) {
        bool ok = true;
        for (int j = 0; j < k && ok; ++j) {
          if (j == ap || j == (ap + 1) % k || j == (ap + k - 1) % k) continue;
          ok = !share_face(L[ap], L[j]);
        }
        if (ok) ci.apex[l] = static_cast<std::uint8_t>(ap);
      }
      ci.internal_edges = static_cast<std::uint8_t>(ci.internal_edges + (ci.apex[l] == kCentroid ? k : k - 3));
    }
    std::memset(ci.seg_on_face, 0xff, sizeof ci.seg_on_face);
    std::memset(ci.seg_ends, 0xff, sizeof ci.seg_ends);
    int loop_on_face[6][2] = {{-1, -1}, {-1, -1}, {-1, -1}, {-1, -1}, {-1, -1}, {-1, -1}};
    for (int l = 0; l < ci.nloops; ++l)
      for (int i = ci.start[l]; i < ci.start[l + 1]; ++i) {
        const int j = i + 1 < ci.start[l + 1] ? i + 1 : ci.start[l];
        const int fc = ci.step_face[i], sg = ci.step_sigma[i];
        ci.seg_on_face[ci.edges[i]][fc] = static_cast<std::uint8_t>(sg);
        ci.seg_on_face[ci.edges[j]][fc] = static_cast<std::uint8_t>(sg);
        ci.seg_ends[fc][sg][0] = ci.edges[i];
        ci.seg_ends[fc][sg][1] = ci.edges[j];
        loop_on_face[fc][sg] = l;
      }
    for (int fc = 0; fc < 6; ++fc)
      if (loop_on_face[fc][0] >= 0 && loop_on_face[fc][0] == loop_on_face[fc][1])
        ci.joined_faces = static_cast<std::uint8_t>(ci.joined_faces | (1u << fc));
  }
  return table;
}
const std::array<CaseInfo, 256> kCases = make_cases();

// ------------------------------------------------------------ block data
constexpr int kCells = kBlock * kBlock * kBlock;
constexpr int kWords = kCells / 64;

inline int gidx(int x, int y, int z) { return x + kGather * (y + kGather * z); }
inline int cidx(int x, int y, int z) { return x + kBlock * (y + kBlock * z); }
constexpr int kGStride[3] = {1, kGather, kGather * kGather};

struct BlockData {
  std::uint64_t cross[3][kWords];    // owned crossing edges, bit = cell
  std::uint16_t word_prefix[3][kWords];
  std::uint16_t axis_prefix[4];
  std::uint64_t invalid[kWords];     // cells that produce nothing (NaN corner, missing owner)
  std::uint64_t active[kWords];      // cells that produce polygons: crossed, and not invalid
  std::uint8_t cases[kCells];
  std::uint16_t loop_prefix[kCells];  // dual mode: vertices of the cells before
  std::uint16_t seg_prefix[kCells];   // segments on the low faces of the cells before
  std::uint32_t seg_total;
  // Dual mode: bit t of split[c] marks the low face of cell c on axis t as
  // run through twice by one sheet of each of the two cells that share it
  // (CaseInfo::joined_faces on both sides); each such face gets two vertices,
  // after the block's loop vertices, split_prefix[c] of them in cells before c.
  std::uint8_t split[kCells];
  std::uint16_t split_prefix[kCells];
  std::uint32_t loop_total;
  std::size_t nb[27];                 // neighbour blocks, index (dx+1) + 3(dy+1) + 9(dz+1)
};

// Block records live in a per-call arena of 4 MiB chunks mapped with the
// transparent huge-page hint: a few thousand 3 KiB records would otherwise be
// first-touched one 4 KiB page at a time, and page faults are what such a pass
// mostly costs on a virtual machine. Slots are handed out by an atomic counter
// in whatever order the threads ask; where a record lives never changes the
// output (ids come from block order).
class BlockArena {
 public:
  explicit BlockArena(std::size_t max_blocks)
      : chunks_((max_blocks + kPerChunk - 1) / kPerChunk) {}
  BlockArena(const BlockArena&) = delete;
  BlockArena& operator=(const BlockArena&) = delete;
  ~BlockArena() {
    for (auto& c : chunks_)
      if (void* p = c.load(std::memory_order_relaxed)) ::munmap(p, kChunkBytes);
  }
  /// A record with unspecified contents. Precondition: called at most
  /// max_blocks times. Throws std::bad_alloc if the system has no memory.
  BlockData* get() {
    const std::size_t i = next_.fetch_add(1, std::memory_order_relaxed);
    HMESH_ASSERT(i / kPerChunk < chunks_.size());
    auto& slot = chunks_[i / kPerChunk];
    void* chunk = slot.load(std::memory_order_acquire);
    if (!chunk) {
      std::lock_guard<std::mutex> lock(grow_);
      chunk = slot.load(std::memory_order_relaxed);
      if (!chunk) {
        chunk = map_chunk();
        slot.store(chunk, std::memory_order_release);
      }
    }
    return static_cast<BlockData*>(chunk) + i % kPerChunk;
  }

 private:
  static constexpr std::size_t kChunkBytes = std::size_t{4} << 20;
  static constexpr std::size_t kPerChunk = kChunkBytes / sizeof(BlockData);
  static void* map_chunk() {
    // Over-map by one huge page so that the chunk can start on a 2 MiB
    // boundary, then give the unaligned ends back.
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    void* raw = ::mmap(nullptr, kChunkBytes + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const auto r = reinterpret_cast<std::uintptr_t>(raw);
    const std::uintptr_t a = (r + kHuge - 1) & ~std::uintptr_t(kHuge - 1);
    if (a > r) ::munmap(raw, a - r);
    if (const std::uintptr_t end = r + kChunkBytes + kHuge; end > a + kChunkBytes)
      ::munmap(reinterpret_cast<void*>(a + kChunkBytes), end - (a + kChunkBytes));
    ::madvise(reinterpret_cast<void*>(a), kChunkBytes, MADV_HUGEPAGE);
    return reinterpret_cast<void*>(a);
  }
  std::vector<std::atomic<void*>> chunks_;
  std::atomic<std::size_t> next_{0};
  std::mutex grow_;
};

// Per-block tables (record pointers and counts) in one fresh anonymous mapping
// with the huge-page hint given before anything touches it: such memory reads
// as zero, so there is no fill pass, and a dense grid's tens of thousands of
// blocks cost one or two page faults instead of hundreds.
class ZeroedTables {
 public:
  explicit ZeroedTables(std::size_t bytes) {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    bytes_ = (bytes + kHuge - 1) / kHuge * kHuge + kHuge;  // room to align the start
    raw_ = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw_ == MAP_FAILED) throw std::bad_alloc();
    const auto r = reinterpret_cast<std::uintptr_t>(raw_);
    const std::uintptr_t a = (r + kHuge - 1) & ~std::uintptr_t(kHuge - 1);
    ::madvise(reinterpret_cast<void*>(a), bytes_ - (a - r), MADV_HUGEPAGE);
    data_ = reinterpret_cast<unsigned char*>(a);
  }
  ZeroedTables(const ZeroedTables&) = delete;
  ZeroedTables& operator=(const ZeroedTables&) = delete;
  ~ZeroedTables() { ::munmap(raw_, bytes_); }
  /// 2 MiB-aligned, zeroed, at least `bytes` long.
  unsigned char* data() const { return data_; }

 private:
  void* raw_ = nullptr;
  std::size_t bytes_ = 0;
  unsigned char* data_ = nullptr;
};

inline int nb_index(int dx, int dy, int dz) { return (dx + 1) + 3 * (dy + 1) + 9 * (dz + 1); }

inline bool bit(const std::uint64_t* m, int c) { return (m[c >> 6] >> (c & 63)) & 1u; }

inline std::uint32_t edge_rank(const BlockData& d, int axis, int c) {
  const int w = c >> 6;
  const std::uint64_t below = d.cross[axis][w] & ((std::uint64_t{1} << (c & 63)) - 1);
  return d.axis_prefix[axis] + d.word_prefix[axis][w] + static_cast<std::uint32_t>(std::popcount(below));
}

struct Scratch {
  std::array<std::int64_t, 3> org;  // origin of the block whose values these are
  double val[kGather3];
  std::uint8_t oob[kGather3];
  std::uint8_t in[kGather3];
  std::uint8_t nan[kGather3];
};

// The four cells around the edge (p, a), p a local voxel of block b, in the
// order whose quad has normal +e_a; false if one of them yields nothing.
struct Ring {
  std::size_t block[4];
  int cell[4];
  int edge[4];
};

class Engine {
 public:
  Engine(const BlockSource& src, const ContourOptions& o) : src_(src), o_(o), n_(src.size()) {}

  Manifold run();

 private:
  bool load(std::size_t b, Scratch& s) const;
  void classify(std::size_t b, Scratch& s);
  void mark_split_faces(std::size_t b);
  std::int64_t split_vertex(const Ring& r, int a, int i) const;
  void count_dual_faces(std::size_t b);
  void fill_primal(std::size_t b, Scratch& s);
  void fill_direct(std::size_t b, Scratch& s);
  void fill_dual_vertices(std::size_t b, Scratch& s);
  void fill_dual_faces(std::size_t b, Scratch& s);

  Eigen::Vector3d edge_point(std::size_t b, const Scratch& s, int g, int axis) const;
  /// Id of the vertex on edge eg of cell (x, y, z) of block d. The edge
  /// belongs to the cell at its low end, which may lie in a forward block.
  std::uint64_t edge_vertex(const BlockData& d, int x, int y, int z, const EdgeGeom& eg) const {
    const int q[3] = {x + eg.offset[0], y + eg.offset[1], z + eg.offset[2]};
    const int bo[3] = {q[0] >> 3, q[1] >> 3, q[2] >> 3};
    const std::size_t nb = d.nb[nb_index(bo[0], bo[1], bo[2])];
    const BlockData& od = *data_[nb];
    const int oc = cidx(q[0] - 8 * bo[0], q[1] - 8 * bo[1], q[2] - 8 * bo[2]);
    HMESH_ASSERT(bit(od.cross[eg.axis], oc));
    return nverts_[nb] + edge_rank(od, eg.axis, oc);
  }
  const BlockData* block_at(const BlockData& d, int dx, int dy, int dz, std::size_t& nb) const {
    nb = d.nb[nb_index(dx, dy, dz)];
    return nb == kNoBlock ? nullptr : data_[nb];
  }

  const BlockSource& src_;
  const ContourOptions& o_;
  std::size_t n_;
  std::unique_ptr<BlockArena> arena_;
  std::unique_ptr<ZeroedTables> tables_;
  BlockData** data_ = nullptr;  // per block: its record, or null (nothing to contour)
  std::uint64_t *nverts_ = nullptr, *nfaces_ = nullptr, *ncorners_ = nullptr,
                *nedges_ = nullptr;  // n_ + 1 each: counts, then offsets
  std::atomic<bool> needs_builder_{false};  // a cell yields nothing, or a face has one side only
  MeshArrays arrays_;
  std::vector<double> xyz_;
  std::vector<int> sizes_, indices_;
};

bool Engine::load(std::size_t b, Scratch& s) const {
  s.org = src_.origin(b);
  src_.gather(b, s.val, s.oob);
  // Branch-free so that it vectorises: NaN compares false both ways.
  const double tau = o_.tau;
  const std::uint8_t want_gt = o_.high_is_inside;
  int n_in = 0, n_nan = 0;
  for (int i = 0; i < kGather3; ++i) {
    const double v = s.val[i];
    const std::uint8_t gt = v > tau, le = v <= tau, in_domain = !s.oob[i];
    const std::uint8_t inside = (want_gt ? gt : le) & in_domain;
    const std::uint8_t is_nan = static_cast<std::uint8_t>((1 - (gt | le)) & in_domain);
    s.in[i] = inside;
    s.nan[i] = is_nan;
    n_in += inside;
    n_nan += is_nan;
  }
  return !(n_nan == 0 && (n_in == 0 || n_in == kGather3));
}

void Engine::classify(std::size_t b, Scratch& s) {
  if (src_.surely_uniform(b, o_.tau, o_.high_is_inside) || !load(b, s)) return;
  BlockData* d = arena_->get();  // trivial type: every field used is written below
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        d->nb[nb_index(dx, dy, dz)] = (dx | dy | dz) ? src_.neighbour(b, dx, dy, dz) : b;
  std::fill(std::begin(d->invalid), std::end(d->invalid), 0);
  std::fill(std::begin(d->active), std::end(d->active), 0);
  // Inside and NaN states as rows of 9 bits (bit x of row [z][y] is voxel
  // (x, y, z)): crossings and cube cases then come from a few shifts per row.
  std::uint32_t in_row[kGather][kGather], nan_row[kGather][kGather];
  for (int z = 0; z < kGather; ++z)
    for (int y = 0; y < kGather; ++y) {
      const std::uint8_t* in = s.in + gidx(0, y, z);
      const std::uint8_t* nn = s.nan + gidx(0, y, z);
      std::uint32_t ri = 0, rn = 0;
      for (int x = 0; x < kGather; ++x) {
        ri |= std::uint32_t{in[x]} << x;
        rn |= std::uint32_t{nn[x]} << x;
      }
      in_row[z][y] = ri;
      nan_row[z][y] = rn;
    }
  // Owned crossing edges: the states at both ends differ and neither is NaN.
  // Word z of an axis holds the cells of slab z, bit 8y + x.
  for (int z = 0; z < kBlock; ++z) {
    std::uint64_t cx = 0, cy = 0, cz = 0;
    for (int y = 0; y < kBlock; ++y) {
      const std::uint32_t i0 = in_row[z][y], n0 = nan_row[z][y];
      const std::uint64_t rx = (i0 ^ (i0 >> 1)) & ~(n0 | (n0 >> 1)) & 0xffu;
      const std::uint64_t ry = (i0 ^ in_row[z][y + 1]) & ~(n0 | nan_row[z][y + 1]) & 0xffu;
      const std::uint64_t rz = (i0 ^ in_row[z + 1][y]) & ~(n0 | nan_row[z + 1][y]) & 0xffu;
      cx |= rx << (8 * y);
      cy |= ry << (8 * y);
      cz |= rz << (8 * y);
    }
    d->cross[0][z] = cx;
    d->cross[1][z] = cy;
    d->cross[2][z] = cz;
  }
  static_assert(kWords == kBlock && kBlock == 8, "one 64-bit word per slab of 8 x 8 cells");
  std::uint32_t total = 0;
  for (int a = 0; a < 3; ++a) {
    d->axis_prefix[a] = static_cast<std::uint16_t>(total);
    std::uint32_t acc = 0;
    for (int w = 0; w < kWords; ++w) {
      d->word_prefix[a][w] = static_cast<std::uint16_t>(acc);
      acc += static_cast<std::uint32_t>(std::popcount(d->cross[a][w]));
    }
    total += acc;
  }
  d->axis_prefix[3] = static_cast<std::uint16_t>(total);
  // Cells whose owned-edge lookups may reach a block that is not visited: only
  // those on the block's upper faces, and only if such a block is missing.
  bool forward_missing = false;
  for (int k = 1; k < 8; ++k)
    forward_missing |= d->nb[nb_index(k & 1, (k >> 1) & 1, k >> 2)] == kNoBlock;
  // Cube cases; a cell produces nothing if a corner is NaN or an edge it
  // crosses belongs to a block that is not visited.
  std::uint64_t verts = o_.dual_connectivity ? 0 : total, faces = 0, corners = 0, internal = 0;
  std::uint32_t loops_before = 0, segs_before = 0;
  bool one_sided = false;
  for (int z = 0; z < kBlock; ++z)
    for (int y = 0; y < kBlock; ++y) {
      const std::uint32_t r0 = in_row[z][y], r1 = in_row[z][y + 1], r2 = in_row[z + 1][y], r3 = in_row[z + 1][y + 1];
      const std::uint32_t n0 = nan_row[z][y], n1 = nan_row[z][y + 1], n2 = nan_row[z + 1][y],
                          n3 = nan_row[z + 1][y + 1];
      const std::uint32_t nan_any = n0 | n1 | n2 | n3, nan_cells = (nan_any | (nan_any >> 1)) & 0xffu;
      const std::uint32_t all = r0 & r1 & r2 & r3, any = r0 | r1 | r2 | r3;
      // Cells with both inside and not-inside corners.
      const std::uint32_t mixed = ((any | (any >> 1)) & ~(all & (all >> 1))) & 0xffu;
      std::uint8_t* cases = d->cases + cidx(0, y, z);
      for (int x = 0; x < kBlock; ++x)
        cases[x] = static_cast<std::uint8_t>(((r0 >> x) & 3u) | (((r1 >> x) & 3u) << 2) | (((r2 >> x) & 3u) << 4) |
                                             (((r3 >> x) & 3u) << 6));
      for (std::uint32_t m = mixed; m; m &= m - 1) {
        const int x = std::countr_zero(m);
        const int c = cidx(x, y, z);
        d->loop_prefix[c] = static_cast<std::uint16_t>(loops_before);
        d->seg_prefix[c] = static_cast<std::uint16_t>(segs_before);
        const int cs = cases[x];
        bool bad = (nan_cells >> x) & 1u;
        const CaseInfo& ci = kCases[cs];
        if (!bad && !o_.dual_connectivity && forward_missing && (x == kBlock - 1 || y == kBlock - 1 || z == kBlock - 1)) {
          for (int i = 0; i < ci.nedges && !bad; ++i) {
            const EdgeGeom& eg = kEdges[ci.edges[i]];
            const int q[3] = {x + eg.offset[0], y + eg.offset[1], z + eg.offset[2]};
            bad = d->nb[nb_index(q[0] >> 3, q[1] >> 3, q[2] >> 3)] == kNoBlock;
          }
        }
        if (bad) {
          d->invalid[c >> 6] |= std::uint64_t{1} << (c & 63);
          one_sided = true;
          continue;
        }
        d->active[c >> 6] |= std::uint64_t{1} << (c & 63);
        loops_before += ci.nloops;
        segs_before += ci.low_segments[0] + ci.low_segments[1] + ci.low_segments[2];
        internal += o_.make_triangles ? ci.internal_edges : 0;
        // A segment on a low face whose other cell is in a block not visited.
        const int lc[3] = {x, y, z};
        for (int a = 0; a < 3; ++a)
          if (lc[a] == 0 && ci.low_segments[a] &&
              d->nb[nb_index(-(a == 0), -(a == 1), -(a == 2))] == kNoBlock)
            one_sided = true;
        if (o_.dual_connectivity) continue;
        for (int l = 0; l < ci.nloops; ++l) {
          const int k = ci.start[l + 1] - ci.start[l];
          if (!o_.make_triangles) {
            faces += 1;
            corners += k;
          } else if (ci.apex[l] == kCentroid) {
            verts += 1;
            faces += k;
          } else {
            faces += k - 2;
          }
        }
      }
    }
  d->loop_total = loops_before;
  if (o_.dual_connectivity) verts = loops_before;
  else if (o_.make_triangles) corners = 3 * faces;
  d->seg_total = segs_before;
  nedges_[b] = segs_before + internal;
  if (one_sided) needs_builder_.store(true, std::memory_order_relaxed);
  nverts_[b] = verts;
  nfaces_[b] = faces;
  ncorners_[b] = corners;
  data_[b] = d;
}


bool ring_around(const BlockData& d, BlockData* const* data,
                 int px, int py, int pz, int a, Ring& r) {
  const int u = (a + 1) % 3, w = (a + 2) % 3;
  const int du[4] = {0, 1, 1, 0}, dw[4] = {0, 0, 1, 1};
  for (int i = 0; i < 4; ++i) {
    int m[3] = {px, py, pz};
    m[u] -= du[i];
    m[w] -= dw[i];
    int bo[3];
    for (int t = 0; t < 3; ++t) {
      bo[t] = m[t] < 0 ? -1 : 0;
      m[t] -= kBlock * bo[t];
    }
    const std::size_t nb = d.nb[nb_index(bo[0], bo[1], bo[2])];
    if (nb == kNoBlock || !data[nb]) return false;
    const BlockData& nd = *data[nb];
    const int c = cidx(m[0], m[1], m[2]);
    if (bit(nd.invalid, c)) return false;
    const int cs = nd.cases[c];
    // The edge (p, a) seen from cell m: its fixed bits in the other axes.
    const int lo = other_lo(a), hi = other_hi(a);
    const int off[3] = {du[i] * (u == 0) + dw[i] * (w == 0), du[i] * (u == 1) + dw[i] * (w == 1),
                        du[i] * (u == 2) + dw[i] * (w == 2)};
    const int e = 4 * a + off[lo] + 2 * off[hi];
    if (kCases[cs].loop_of_edge[e] < 0) return false;  // cannot happen for consistent data
    r.block[i] = nb;
    r.cell[i] = c;
    r.edge[i] = e;
  }
  return true;
}

// Dual mode. A cube face whose two segments belong to one loop in each of the
// two cells sharing it would give those two cell vertices two edges between
// them (one per segment): the four quads around the face's crossing edges
// would all meet on one edge. Instead each segment gets a vertex of its own
// on the face, which the two quads across the segment's ends take as a fifth
// corner. Marks those faces (BlockData::split) and counts their vertices.
void Engine::mark_split_faces(std::size_t b) {
  if (!data_[b]) return;
  BlockData& d = *data_[b];
  std::uint32_t before = 0;
  for (int w = 0; w < kWords; ++w)
    for (std::uint64_t m = d.active[w]; m; m &= m - 1) {
      const int c = 64 * w + std::countr_zero(m);
      const int x = c & 7, y = (c >> 3) & 7, z = c >> 6;
      const CaseInfo& ci = kCases[d.cases[c]];
      std::uint8_t bits = 0;
      for (int t = 0; t < 3; ++t) {
        if (!((ci.joined_faces >> (2 * t)) & 1u)) continue;
        int q[3] = {x, y, z}, bo[3] = {0, 0, 0};
        if (--q[t] < 0) q[t] += kBlock, bo[t] = -1;
        const std::size_t nb = d.nb[nb_index(bo[0], bo[1], bo[2])];
        if (nb == kNoBlock || !data_[nb]) continue;
        const BlockData& od = *data_[nb];
        const int oc = cidx(q[0], q[1], q[2]);
        if (bit(od.active, oc) && ((kCases[od.cases[oc]].joined_faces >> (2 * t + 1)) & 1u))
          bits = static_cast<std::uint8_t>(bits | (1u << t));
      }
      d.split[c] = bits;
      d.split_prefix[c] = static_cast<std::uint16_t>(before);
      before += 2u * static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(bits)));
    }
  nverts_[b] += before;
}

// The split-face vertex between ring cells i and i + 1 (mod 4) of a crossing
// edge along axis a, or -1. Cells 0 and 1 (and 3 and 2) differ along
// u = a + 1, cells 1 and 2 (and 0 and 3) along w = a + 2; the face is the low
// face of the cell of the pair that sits at offset 0 along that axis.
std::int64_t Engine::split_vertex(const Ring& r, int a, int i) const {
  static constexpr int kOwner[4] = {0, 1, 3, 0};
  const int t = (i % 2 == 0) ? (a + 1) % 3 : (a + 2) % 3, o = kOwner[i];
  const BlockData& od = *data_[r.block[o]];
  const int c = r.cell[o];
  if (!((od.split[c] >> t) & 1u)) return -1;
  const int sigma = kCases[od.cases[c]].seg_on_face[r.edge[o]][2 * t];
  HMESH_ASSERT(sigma == 0 || sigma == 1);
  const int rank = std::popcount(static_cast<unsigned>(od.split[c] & ((1u << t) - 1)));
  return static_cast<std::int64_t>(nverts_[r.block[o]] + od.loop_total + od.split_prefix[c] + 2 * rank + sigma);
}

void Engine::count_dual_faces(std::size_t b) {
  if (!data_[b]) return;
  const BlockData& d = *data_[b];
  std::uint64_t faces = 0, corners = 0;
  Ring r;
  for (int a = 0; a < 3; ++a)
    for (int w = 0; w < kWords; ++w)
      for (std::uint64_t m = d.cross[a][w]; m; m &= m - 1) {
        const int c = 64 * w + std::countr_zero(m);
        if (!ring_around(d, data_, c & 7, (c >> 3) & 7, c >> 6, a, r)) continue;
        int n = 4;
        for (int i = 0; i < 4; ++i) n += split_vertex(r, a, i) >= 0;
        // A polygon of n corners, or n - 2 triangles.
        faces += o_.make_triangles ? std::uint64_t(n - 2) : 1u;
        corners += o_.make_triangles ? 3u * std::uint64_t(n - 2) : std::uint64_t(n);
      }
  nfaces_[b] = faces;
  ncorners_[b] = corners;
}

Eigen::Vector3d Engine::edge_point(std::size_t b, const Scratch& s, int g, int axis) const {
  const int h = g + kGStride[axis];
  double t;
  if (s.oob[h]) t = 0.0;
  else if (s.oob[g]) t = 1.0;
  else {
    const double va = s.val[g], vb = s.val[h];
    t = (o_.tau - va) / (vb - va);
    if (!(t >= 0.0)) t = 0.0;  // also NaN from infinite values
    if (t > 1.0) t = 1.0;
  }
  const auto& org = s.org;
  const int x = g % kGather, y = (g / kGather) % kGather, z = g / (kGather * kGather);
  Eigen::Vector3d p(static_cast<double>(org[0] + x), static_cast<double>(org[1] + y),
                    static_cast<double>(org[2] + z));
  p[axis] += t;
  return o_.xform.linear * p + o_.xform.offset;
}

void Engine::fill_primal(std::size_t b, Scratch& s) {
  if (!data_[b] || (nverts_[b + 1] == nverts_[b] && nfaces_[b + 1] == nfaces_[b])) return;
  const BlockData& d = *data_[b];
  s.org = src_.origin(b);
  src_.gather(b, s.val, s.oob);  // positions only: no inside states needed
  const std::uint64_t vbase = nverts_[b];
  double* out = xyz_.data();
  auto put = [&](std::uint64_t v, const Eigen::Vector3d& p) {
    out[3 * v] = p[0];
    out[3 * v + 1] = p[1];
    out[3 * v + 2] = p[2];
  };
  for (int a = 0; a < 3; ++a)
    for (int w = 0; w < kWords; ++w)
      for (std::uint64_t m = d.cross[a][w]; m; m &= m - 1) {
        const int c = 64 * w + std::countr_zero(m);
        put(vbase + edge_rank(d, a, c), edge_point(b, s, gidx(c & 7, (c >> 3) & 7, c >> 6), a));
      }
  std::uint64_t extra = vbase + d.axis_prefix[3];
  std::uint64_t f = nfaces_[b], k = ncorners_[b];
  int ids[12];
  Eigen::Vector3d pts[12];
  for (int w = 0; w < kWords; ++w)
  for (std::uint64_t m = d.active[w]; m; m &= m - 1) {
    const int c = 64 * w + std::countr_zero(m);
    const int cs = d.cases[c];
    const int x = c & 7, y = (c >> 3) & 7, z = c >> 6;
    const CaseInfo& ci = kCases[cs];
    for (int i = 0; i < ci.nedges; ++i) {
      const EdgeGeom& eg = kEdges[ci.edges[i]];
      ids[i] = static_cast<int>(edge_vertex(d, x, y, z, eg));
    }
    for (int l = 0; l < ci.nloops; ++l) {
      const int s0 = ci.start[l], kk = ci.start[l + 1] - s0;
      const int* L = ids + s0;
      if (!o_.make_triangles) {
        sizes_[f++] = kk;
        for (int i = 0; i < kk; ++i) indices_[k++] = L[i];
      } else if (ci.apex[l] == kCentroid) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (int i = 0; i < kk; ++i) {
          const EdgeGeom& eg = kEdges[ci.edges[s0 + i]];
          pts[i] = edge_point(b, s, gidx(x + eg.offset[0], y + eg.offset[1], z + eg.offset[2]), eg.axis);
          centre += pts[i];
        }
        put(extra, centre / kk);
        const int cv = static_cast<int>(extra++);
        for (int i = 0; i < kk; ++i) {
          indices_[k++] = L[i];
          indices_[k++] = L[(i + 1) % kk];
          indices_[k++] = cv;
        }
        f += kk;
      } else {
        const int ap = ci.apex[l];
        for (int i = 1; i + 1 < kk; ++i) {
          indices_[k++] = L[ap];
          indices_[k++] = L[(ap + i) % kk];
          indices_[k++] = L[(ap + i + 1) % kk];
        }
        f += kk - 2;
      }
    }
  }
  HMESH_ASSERT(f == nfaces_[b + 1] && k == ncorners_[b + 1] && extra == nverts_[b + 1]);
}

void Engine::fill_dual_vertices(std::size_t b, Scratch& s) {
  if (!data_[b] || nverts_[b + 1] == nverts_[b]) return;
  const BlockData& d = *data_[b];
  s.org = src_.origin(b);
  src_.gather(b, s.val, s.oob);
  double* out = xyz_.data();
  for (int w = 0; w < kWords; ++w)
  for (std::uint64_t m = d.active[w]; m; m &= m - 1) {
    const int c = 64 * w + std::countr_zero(m);
    const int cs = d.cases[c];
    const int x = c & 7, y = (c >> 3) & 7, z = c >> 6;
    const CaseInfo& ci = kCases[cs];
    for (int l = 0; l < ci.nloops; ++l) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      const int kk = ci.start[l + 1] - ci.start[l];
      for (int i = ci.start[l]; i < ci.start[l + 1]; ++i) {
        const EdgeGeom& eg = kEdges[ci.edges[i]];
        p += edge_point(b, s, gidx(x + eg.offset[0], y + eg.offset[1], z + eg.offset[2]), eg.axis);
      }
      p /= kk;
      const std::uint64_t v = nverts_[b] + d.loop_prefix[c] + l;
      out[3 * v] = p[0];
      out[3 * v + 1] = p[1];
      out[3 * v + 2] = p[2];
    }
    // Split faces: each segment's vertex at the midpoint of its two crossings.
    std::uint64_t v = nverts_[b] + d.loop_total + d.split_prefix[c];
    for (int t = 0; t < 3; ++t) {
      if (!((d.split[c] >> t) & 1u)) continue;
      for (int sigma = 0; sigma < 2; ++sigma, ++v) {
        Eigen::Vector3d p = Eigen::Vector3d::Zero();
        for (int e : ci.seg_ends[2 * t][sigma]) {
          const EdgeGeom& eg = kEdges[e];
          p += edge_point(b, s, gidx(x + eg.offset[0], y + eg.offset[1], z + eg.offset[2]), eg.axis);
        }
        p /= 2;
        out[3 * v] = p[0];
        out[3 * v + 1] = p[1];
        out[3 * v + 2] = p[2];
      }
    }
  }
}

void Engine::fill_dual_faces(std::size_t b, Scratch& s) {
  if (!data_[b] || nfaces_[b + 1] == nfaces_[b]) return;
  const BlockData& d = *data_[b];
  load(b, s);
  std::uint64_t f = nfaces_[b], k = ncorners_[b];
  const double* P = xyz_.data();
  auto dist2 = [&](int i, int j) {
    double r = 0;
    for (int t = 0; t < 3; ++t) {
      const double e = P[3 * std::size_t(i) + t] - P[3 * std::size_t(j) + t];
      r += e * e;
    }
    return r;
  };
  Ring r;
  for (int a = 0; a < 3; ++a)
    for (int w = 0; w < kWords; ++w)
      for (std::uint64_t m = d.cross[a][w]; m; m &= m - 1) {
        const int c = 64 * w + std::countr_zero(m);
        const int x = c & 7, y = (c >> 3) & 7, z = c >> 6;
        if (!ring_around(d, data_, x, y, z, a, r)) continue;
        int q[4];
        for (int i = 0; i < 4; ++i) {
          const BlockData& nd = *data_[r.block[i]];
          q[i] = static_cast<int>(nverts_[r.block[i]] + nd.loop_prefix[r.cell[i]] +
                                  kCases[nd.cases[r.cell[i]]].loop_of_edge[r.edge[i]]);
        }
        // The ring with the split-face vertices between its cells.
        int poly[8], n = 0, first_split = -1;
        for (int i = 0; i < 4; ++i) {
          poly[n++] = q[i];
          if (const std::int64_t sv = split_vertex(r, a, i); sv >= 0) poly[n++] = static_cast<int>(sv);
        }
        // Outward normal: towards the outside end of the edge.
        if (!s.in[gidx(x, y, z)]) {
          std::swap(q[1], q[3]);
          std::reverse(poly + 1, poly + n);
        }
        if (n > 4)
          for (int i = 0; i < n && first_split < 0; ++i)
            if (poly[i] != q[0] && poly[i] != q[1] && poly[i] != q[2] && poly[i] != q[3]) first_split = i;
        if (!o_.make_triangles) {
          sizes_[f++] = n;
          for (int i = 0; i < n; ++i) indices_[k++] = poly[i];
        } else if (n > 4) {
          // Fan from a split vertex: every diagonal then ends at that vertex,
          // which no polygon but this one and its neighbour across the segment
          // touches, so no diagonal can double an edge of another polygon.
          for (int i = 1; i + 1 < n; ++i) {
            indices_[k++] = poly[first_split];
            indices_[k++] = poly[(first_split + i) % n];
            indices_[k++] = poly[(first_split + i + 1) % n];
          }
          f += n - 2;
        } else {
          // Split along the shorter diagonal (pygel3d triangulates the same way).
          const int sft = dist2(q[1], q[3]) < dist2(q[0], q[2]) ? 1 : 0;
          const int t0[3] = {q[sft], q[sft + 1], q[(sft + 2) & 3]};
          const int t1[3] = {q[sft], q[(sft + 2) & 3], q[(sft + 3) & 3]};
          for (int i = 0; i < 3; ++i) indices_[k++] = t0[i];
          for (int i = 0; i < 3; ++i) indices_[k++] = t1[i];
          f += 2;
        }
      }
  HMESH_ASSERT(f == nfaces_[b + 1] && k == ncorners_[b + 1]);
}

// Marching cubes straight into halfedge arrays (no builder): every edge has an
// id from its owner (a segment: the cell on the high side of its cube face;
// a diagonal or spoke: its cell), halfedge 2e is the owner's side, 2e + 1 the
// other cell's, so each halfedge is written by exactly one cell.
void Engine::fill_direct(std::size_t b, Scratch& s) {
  if (!data_[b] || (nverts_[b + 1] == nverts_[b] && nfaces_[b + 1] == nfaces_[b])) return;
  const BlockData& d = *data_[b];
  s.org = src_.origin(b);
  src_.gather(b, s.val, s.oob);
  MeshArrays& A = arrays_;
  const std::uint64_t vbase = nverts_[b];
  for (int a = 0; a < 3; ++a)
    for (int w = 0; w < kWords; ++w)
      for (std::uint64_t m = d.cross[a][w]; m; m &= m - 1) {
        const int c = 64 * w + std::countr_zero(m);
        A.pos[vbase + edge_rank(d, a, c)] = edge_point(b, s, gidx(c & 7, (c >> 3) & 7, c >> 6), a);
      }
  std::uint64_t extra = vbase + d.axis_prefix[3];
  std::uint64_t f = nfaces_[b];
  std::uint64_t internal = nedges_[b] + d.seg_total;
  std::uint32_t ids[12], seg[12];
  auto face = [&](std::uint32_t h0, std::uint32_t h1, std::uint32_t h2, std::uint32_t t0, std::uint32_t t1,
                  std::uint32_t t2) {
    // Halfedges h0 -> h1 -> h2 ending at t0, t1, t2.
    const auto fid = static_cast<std::uint32_t>(f++);
    A.he_next[h0] = h1, A.he_next[h1] = h2, A.he_next[h2] = h0;
    A.he_prev[h1] = h0, A.he_prev[h2] = h1, A.he_prev[h0] = h2;
    A.he_vert[h0] = t0, A.he_vert[h1] = t1, A.he_vert[h2] = t2;
    A.he_face[h0] = A.he_face[h1] = A.he_face[h2] = fid;
    A.f_last[fid] = h2;
  };
  for (int w = 0; w < kWords; ++w)
  for (std::uint64_t m = d.active[w]; m; m &= m - 1) {
    const int c = 64 * w + std::countr_zero(m);
    const int cs = d.cases[c];
    const int x = c & 7, y = (c >> 3) & 7, z = c >> 6;
    const CaseInfo& ci = kCases[cs];
    for (int i = 0; i < ci.nedges; ++i) {
      const EdgeGeom& eg = kEdges[ci.edges[i]];
      ids[i] = static_cast<std::uint32_t>(edge_vertex(d, x, y, z, eg));
      // The segment of step i, from its owner: this cell (low face) or the
      // cell above along the face's axis.
      const int fa = ci.step_face[i] >> 1, side = ci.step_face[i] & 1;
      std::uint64_t e;
      if (!side) {
        e = nedges_[b] + d.seg_prefix[c] + ci.low_offset[fa] + ci.step_sigma[i];
      } else {
        int r[3] = {x, y, z};
        r[fa] += 1;
        int ro[3] = {0, 0, 0};
        if (r[fa] == kBlock) ro[fa] = 1, r[fa] = 0;
        const std::size_t ob = d.nb[nb_index(ro[0], ro[1], ro[2])];
        const BlockData& sd = *data_[ob];
        const int rc = cidx(r[0], r[1], r[2]);
        e = nedges_[ob] + sd.seg_prefix[rc] + kCases[sd.cases[rc]].low_offset[fa] + ci.step_sigma[i];
      }
      seg[i] = static_cast<std::uint32_t>(2 * e + side);
      if (eg.offset[0] == 0 && eg.offset[1] == 0 && eg.offset[2] == 0) A.v_out[ids[i]] = seg[i];
    }
    for (int l = 0; l < ci.nloops; ++l) {
      const int s0 = ci.start[l], k = ci.start[l + 1] - s0;
      const std::uint32_t* L = ids + s0;
      const std::uint32_t* S = seg + s0;  // S[i]: L[i] -> L[i+1]
      if (!o_.make_triangles) {
        const auto fid = static_cast<std::uint32_t>(f++);
        for (int i = 0; i < k; ++i) {
          const std::uint32_t h = S[i];
          A.he_next[h] = S[(i + 1) % k];
          A.he_prev[h] = S[(i + k - 1) % k];
          A.he_vert[h] = L[(i + 1) % k];
          A.he_face[h] = fid;
        }
        A.f_last[fid] = S[k - 1];
      } else if (ci.apex[l] == kCentroid) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (int i = 0; i < k; ++i) {
          const EdgeGeom& eg = kEdges[ci.edges[s0 + i]];
          centre += edge_point(b, s, gidx(x + eg.offset[0], y + eg.offset[1], z + eg.offset[2]), eg.axis);
        }
        const auto cv = static_cast<std::uint32_t>(extra++);
        A.pos[cv] = centre / k;
        // Spoke j joins L[j] and the centre: 2e runs L[j] -> centre.
        const auto sp = static_cast<std::uint32_t>(internal);
        internal += k;
        for (int i = 0; i < k; ++i) {
          const std::uint32_t in = 2 * (sp + (i + 1) % k), out = 2 * (sp + i) + 1;
          face(S[i], in, out, L[(i + 1) % k], cv, L[i]);
        }
        A.v_out[cv] = 2 * sp + 1;
      } else {
        // Fan from L[ap]; diagonal j (2 <= j <= k-2) joins L[ap] and L[ap+j],
        // its 2e running L[ap] -> L[ap+j].
        const int ap = ci.apex[l];
        const auto dg = static_cast<std::uint32_t>(internal) - 2;
        internal += k - 3;
        for (int j = 1; j + 1 < k; ++j) {
          const int pb = (ap + j) % k, pc = (ap + j + 1) % k;
          const std::uint32_t ab = j == 1 ? S[ap] : 2 * (dg + j);
          const std::uint32_t ca = j + 1 == k - 1 ? S[(ap + k - 1) % k] : 2 * (dg + j + 1) + 1;
          face(ab, S[pb], ca, L[pb], L[pc], L[ap]);
        }
      }
    }
  }
  HMESH_ASSERT(f == nfaces_[b + 1] && extra == nverts_[b + 1] && internal == nedges_[b + 1]);
}

/// v.resize(n) with the transparent huge-page hint on the new storage before
/// its first touch (first-touch page faults are slow on virtual machines).
template <class V>
void resize_huge(V& v, std::size_t n) {
  v.reserve(n);
  hint_huge_pages(v.data(), n * sizeof(typename V::value_type), std::size_t{2} << 20);
  v.resize(n);
}

void exclusive_scan(std::uint64_t* v, std::size_t n) {
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t c = v[i];
    v[i] = acc;
    acc += c;
  }
}

template <class F>
void for_blocks(std::size_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16), [&](const tbb::blocked_range<std::size_t>& r) {
    Scratch s;  // left uninitialised: load() writes all of it
    for (std::size_t b = r.begin(); b != r.end(); ++b) f(b, s);
  });
}

Manifold Engine::run() {
  arena_ = std::make_unique<BlockArena>(n_);
  // The tables start zeroed: null records, zero counts (the null pointer is
  // all zero bits on every platform this builds for).
  tables_ = std::make_unique<ZeroedTables>(n_ * sizeof(BlockData*) + 4 * (n_ + 1) * sizeof(std::uint64_t));
  data_ = reinterpret_cast<BlockData**>(tables_->data());
  nverts_ = reinterpret_cast<std::uint64_t*>(tables_->data() + n_ * sizeof(BlockData*));
  nfaces_ = nverts_ + (n_ + 1);
  ncorners_ = nfaces_ + (n_ + 1);
  nedges_ = ncorners_ + (n_ + 1);
  for_blocks(n_, [&](std::size_t b, Scratch& s) { classify(b, s); });
  if (o_.dual_connectivity) {
    for_blocks(n_, [&](std::size_t b, Scratch&) { mark_split_faces(b); });
    for_blocks(n_, [&](std::size_t b, Scratch&) { count_dual_faces(b); });
  }
  exclusive_scan(nverts_, n_ + 1);
  exclusive_scan(nfaces_, n_ + 1);
  exclusive_scan(ncorners_, n_ + 1);
  exclusive_scan(nedges_, n_ + 1);
  const std::uint64_t nv = nverts_[n_], nf = nfaces_[n_], nc = ncorners_[n_];
  constexpr std::uint64_t kMaxIndex = std::numeric_limits<int>::max();
  if (nv > kMaxIndex || nc > kMaxIndex)
    throw InvalidArgument("volumetric_isocontour: the surface would have " + std::to_string(nv) +
                          " vertices and " + std::to_string(nf) + " faces, beyond the builder's index range");
  if (nf == 0) return Manifold{};
  if (!o_.dual_connectivity && !needs_builder_.load()) {
    const std::uint64_t nh = 2 * nedges_[n_];
    if (nh > 0xfffffffeull || nv > 0xfffffffeull || nf > 0xfffffffeull)
      throw InvalidArgument("volumetric_isocontour: the surface exceeds 32-bit ids");
    // Value-initialising the arrays first-touches their pages: one array per
    // task so that the page faults are spread over the threads.
    MeshArrays& A = arrays_;
    tbb::parallel_invoke([&] { resize_huge(A.he_next, nh); }, [&] { resize_huge(A.he_prev, nh); },
                         [&] { resize_huge(A.he_vert, nh); }, [&] { resize_huge(A.he_face, nh); },
                         [&] {
                           resize_huge(A.v_out, nv);
                           resize_huge(A.f_last, nf);
                           resize_huge(A.pos, nv);
                         });
    for_blocks(n_, [&](std::size_t b, Scratch& s) { fill_direct(b, s); });
    arena_.reset();
    return Manifold::from_arrays(std::move(arrays_));
  }
  xyz_.resize(3 * nv);
  indices_.resize(nc);
  if (!o_.make_triangles) sizes_.resize(nf);
  if (o_.dual_connectivity) {
    for_blocks(n_, [&](std::size_t b, Scratch& s) { fill_dual_vertices(b, s); });
    for_blocks(n_, [&](std::size_t b, Scratch& s) { fill_dual_faces(b, s); });
  } else {
    for_blocks(n_, [&](std::size_t b, Scratch& s) { fill_primal(b, s); });
  }
  arena_.reset();
  if (o_.make_triangles) return Manifold::from_triangles(xyz_, indices_);
  return Manifold::from_polygons(xyz_, sizes_, indices_);
}

}  // namespace

Manifold contour(const BlockSource& src, const ContourOptions& opt) {
  Engine e(src, opt);
  return e.run();
}

}  // namespace hmesh::detail
