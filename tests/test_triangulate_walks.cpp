// triangulate's quads against the rule written out with the plain vertex walk,
// on meshes whose diagonals conflict: two faces with the same two opposite
// corners (doubled "pillows" whose corner vertices have valence 2, the
// two-quad sphere), diagonals that exist already as edges, and lower faces of
// every kind (triangles, quads, larger polygons) around the walked corner,
// over many batches and blocks and with 1, 2 and 3 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "hmesh/measures.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "hmesh/triangulate.h"
#include "support/ear_clip_rule.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {

/// A polygon soup being assembled: components with their own vertices.
struct Soup {
  std::vector<double> xyz;
  std::vector<std::vector<int>> faces;
  std::uint64_t seed = 1;

  /// A vertex near p, moved by up to `jitter` in each coordinate.
  int vertex(double x, double y, double z, double jitter) {
    xyz.push_back(x + jitter * (test::hash01(seed++) - 0.5));
    xyz.push_back(y + jitter * (test::hash01(seed++) - 0.5));
    xyz.push_back(z + jitter * (test::hash01(seed++) - 0.5));
    return static_cast<int>(xyz.size() / 3 - 1);
  }
  /// A flat closed "pillow": an nx x ny grid of quads on top, the same grid
  /// reversed below, sharing the border vertices (nx, ny >= 2 keeps every
  /// edge on two faces). The grid's corner vertices have valence 2, and the
  /// top and bottom corner quads have the same two opposite corners.
  void pillow(int nx, int ny, double jitter, double ox) {
    std::vector<int> top((nx + 1) * (ny + 1)), bottom((nx + 1) * (ny + 1));
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        const int k = j * (nx + 1) + i;
        const bool border = i == 0 || j == 0 || i == nx || j == ny;
        top[k] = vertex(ox + i, j, border ? 0.0 : 0.5, jitter);
        bottom[k] = border ? top[k] : vertex(ox + i, j, -0.5, jitter);
      }
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
        faces.push_back({top[a], top[b], top[c], top[d]});
        faces.push_back({bottom[a], bottom[d], bottom[c], bottom[b]});
      }
  }
  /// Two quads on the same four vertices (a sphere of two faces): each
  /// diagonal is wanted by both.
  void two_quads(double jitter, double ox) {
    const int a = vertex(ox, 0, 0, jitter), b = vertex(ox + 1, 0, 0, jitter), c = vertex(ox + 1, 1, 0, jitter),
              d = vertex(ox, 1, 0, jitter);
    faces.push_back({a, b, c, d});
    faces.push_back({a, d, c, b});
  }
  /// A quad whose diagonal a-c exists already: quad abcd over triangles acb
  /// and adc.
  void quad_with_edge(double jitter, double ox) {
    const int a = vertex(ox, 0, 0, jitter), b = vertex(ox + 1, 0, 0, jitter), c = vertex(ox + 1, 1, 0, jitter),
              d = vertex(ox, 1, 0, jitter);
    faces.push_back({a, b, c, d});
    faces.push_back({a, c, b});
    faces.push_back({a, d, c});
  }
  /// A prism: n-gon top and bottom, n quads around (the quads' walks meet
  /// the n-gons).
  void prism(int n, double jitter, double ox) {
    std::vector<int> t(n), b(n);
    for (int i = 0; i < n; ++i) {
      const double a = 2 * M_PI * i / n;
      t[i] = vertex(ox + std::cos(a), std::sin(a), 1, jitter);
      b[i] = vertex(ox + std::cos(a), std::sin(a), 0, jitter);
    }
    std::vector<int> top = t, bottom(b.rbegin(), b.rend());
    faces.push_back(top);
    faces.push_back(bottom);
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      faces.push_back({b[i], b[j], t[j], t[i]});
    }
  }
  /// A quad-based pyramid: square bottom, four triangles.
  void pyramid(double jitter, double ox) {
    const int a = vertex(ox, 0, 0, jitter), b = vertex(ox + 1, 0, 0, jitter), c = vertex(ox + 1, 1, 0, jitter),
              d = vertex(ox, 1, 0, jitter), e = vertex(ox + 0.5, 0.5, 1, jitter);
    faces.push_back({a, d, c, b});
    faces.push_back({a, b, e});
    faces.push_back({b, c, e});
    faces.push_back({c, d, e});
    faces.push_back({d, a, e});
  }
  /// The mesh, faces in a hashed order (so which of two conflicting faces has
  /// the lower id varies).
  Manifold build(std::uint64_t order_seed) const {
    std::vector<std::size_t> order(faces.size());
    std::iota(order.begin(), order.end(), 0);
    std::vector<double> key(faces.size());
    for (std::size_t i = 0; i < faces.size(); ++i) key[i] = test::hash01(order_seed * 1000003 + i);
    std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return key[x] < key[y]; });
    std::vector<int> sizes, idx;
    for (std::size_t o : order) {
      sizes.push_back(static_cast<int>(faces[o].size()));
      idx.insert(idx.end(), faces[o].begin(), faces[o].end());
    }
    return Manifold::from_polygons(xyz, sizes, idx);
  }
};


/// May quad f insert u-v? Not if u == v, not if an edge u-v exists, not if a
/// face of lower id has both u and v as corners. Written with the public
/// circulators (around u by opp(prev(h)), every corner of every face).
bool allowed(const Manifold& m, FaceID f, VertexID u, VertexID v) {
  if (u == v) return false;
  bool ok = true;
  m.for_each_outgoing(u, [&](HalfEdgeID h) {
    if (m.vert(h) == v) ok = false;
    const FaceID g = m.face(h);
    if (g.valid() && g.index() < f.index())
      m.for_each_face_halfedge(g, [&](HalfEdgeID x) {
        if (m.vert(x) == v) ok = false;
      });
  });
  return ok;
}

struct QuadCase {
  FaceID f;
  std::array<VertexID, 4> c;  // corners from last(f)
  int want;                   // expected diagonal (0, 1) or -1 for none
};

/// Every quad of m with the diagonal the rule gives it: the first diagonal
/// (best ear or shorter one), else the other one, else none.
std::vector<QuadCase> expected(const Manifold& m, bool clip_ear, int& second, int& none) {
  std::vector<QuadCase> r;
  for (FaceID f : m.faces()) {
    if (m.no_edges(f) != 4) continue;
    QuadCase q{f, {}, -1};
    std::array<Vec3, 4> p;
    int i = 0;
    m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
      q.c[i] = m.source(h);
      p[i] = m.pos(q.c[i]);
      ++i;
    });
    int s = 0;
    if (clip_ear)
      s = test::ear_clip_quad_rule(p);
    else
      s = (p[1] - p[3]).squaredNorm() < (p[0] - p[2]).squaredNorm() ? 1 : 0;
    if (allowed(m, f, q.c[s], q.c[s + 2]))
      q.want = s;
    else if (allowed(m, f, q.c[1 - s], q.c[3 - s])) {
      q.want = 1 - s;
      ++second;
    } else {
      ++none;
    }
    r.push_back(q);
  }
  return r;
}

/// Face q.f after triangulate: still the quad (no diagonal), or its first
/// triangle, corners s, s + 1, s + 2 for diagonal s.
void check_quad(const Manifold& out, const QuadCase& q) {
  std::vector<std::uint32_t> got;
  out.for_each_face_halfedge(q.f, [&](HalfEdgeID h) { got.push_back(out.source(h).index()); });
  std::sort(got.begin(), got.end());
  std::vector<std::uint32_t> want;
  if (q.want < 0)
    for (VertexID v : q.c) want.push_back(v.index());
  else
    for (int k = 0; k < 3; ++k) want.push_back(q.c[q.want + k].index());
  std::sort(want.begin(), want.end());
  EXPECT_EQ(got, want) << "face " << q.f.index() << " wants diagonal " << q.want;
}

/// Many conflict-rich components in one mesh (several blocks of 4096 faces).
Soup conflicts(double jitter) {
  Soup s;
  double ox = 0;
  for (int r = 0; r < 40; ++r) {
    s.pillow(2 + r % 4, 2 + (r / 4) % 3, jitter, ox += 8);
    s.two_quads(jitter, ox += 3);
    s.quad_with_edge(jitter, ox += 3);
    s.prism(3 + r % 6, jitter, ox += 3);
    s.pyramid(jitter, ox += 3);
  }
  return s;
}

void run_case(const Manifold& base, bool clip_ear, int min_second, int min_none) {
  int second = 0, none = 0;
  const std::vector<QuadCase> want = expected(base, clip_ear, second, none);
  EXPECT_GE(second, min_second);
  EXPECT_GE(none, min_none);
  Manifold one = base, two = base, three = base;
  with_threads(1, [&] { triangulate(one, clip_ear); });
  with_threads(2, [&] { triangulate(two, clip_ear); });
  with_threads(3, [&] { triangulate(three, clip_ear); });
  ASSERT_TRUE(valid(one));
  EXPECT_TRUE(test::same_arrays(one, two));
  EXPECT_TRUE(test::same_arrays(one, three));
  for (const QuadCase& q : want) check_quad(one, q);
}

}  // namespace

TEST(TriangulateWalks, ConflictingDiagonalsFollowTheRule) {
  for (double jitter : {0.0, 0.3}) {
    const Soup s = conflicts(jitter);
    for (std::uint64_t order : {1u, 2u, 3u}) {
      const Manifold base = s.build(order);
      ASSERT_TRUE(valid(base));
      ASSERT_GT(base.no_faces(), 1000u);
      for (bool clip_ear : {true, false}) {
        SCOPED_TRACE(::testing::Message() << "jitter " << jitter << " order " << order << " clip_ear " << clip_ear);
        run_case(base, clip_ear, 20, 20);
      }
    }
  }
}

TEST(TriangulateWalks, ManyBlocksOfConflicts) {
  // The components repeated until the mesh spans several 4096-face blocks
  // and many batches of 32, each block mixing every kind.
  Soup s;
  for (int k = 0; k < 6; ++k) {
    Soup c = conflicts(0.2);
    c.seed = 100 + k;
    const int off = static_cast<int>(s.xyz.size() / 3);
    s.xyz.insert(s.xyz.end(), c.xyz.begin(), c.xyz.end());
    for (auto f : c.faces) {
      for (int& v : f) v += off;
      s.faces.push_back(f);
    }
  }
  const Manifold base = s.build(7);
  ASSERT_TRUE(valid(base));
  ASSERT_GT(base.no_faces(), 2u * 4096);
  for (bool clip_ear : {true, false}) run_case(base, clip_ear, 100, 100);
}

TEST(TriangulateWalks, SubdividedMeshesFollowTheRule) {
  // Catmull-Clark meshes (the benchmark's kind, rings of valence 3 to 6),
  // with lower faces of every degree around the walked corners after merges.
  std::vector<Manifold> meshes;
  meshes.push_back(shapes::icosahedron());
  meshes.push_back(shapes::torus(30, 20));
  meshes.push_back(shapes::cube());
  for (Manifold& m : meshes) {
    cc_subdivide(m);
    for (std::uint32_t h = 0; h < m.no_allocated_halfedges(); h += 37)
      if (m.halfedge_in_use(HalfEdgeID{h})) m.merge_faces(HalfEdgeID{h});
    m.cleanup();
    ASSERT_TRUE(valid(m));
    for (bool clip_ear : {true, false}) run_case(m, clip_ear, 0, 0);
  }
}
