// Kernel results are byte-identical for 1 and several threads.
#include <gtest/gtest.h>

#include <cmath>

#include "hmesh/manifold.h"
#include "hmesh/measures.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;

namespace {
// A noisy, large soup: 4 levels of icosphere, every triangle as its own
// polygon list, with repeated vertices to exercise every parallel loop.
void big_soup(std::vector<double>& v, std::vector<int>& t) {
  Manifold ref = shapes::icosphere(6);
  v.assign(ref.positions().data(), ref.positions().data() + 3 * ref.no_allocated_vertices());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] += 1e-3 * std::sin(double(i));
  t.clear();
  for (FaceID f : ref.faces())
    for (auto x : ref.circulate_face(f, 'v')) t.push_back(int(x));
}
}  // namespace

TEST(Determinism, FromTriangles) {
  std::vector<double> v;
  std::vector<int> t;
  big_soup(v, t);
  Manifold a, b, c;
  with_threads(1, [&] { a = Manifold::from_triangles(v, t); });
  with_threads(2, [&] { b = Manifold::from_triangles(v, t); });
  with_threads(4, [&] { c = Manifold::from_triangles(v, t); });
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_TRUE(test::same_arrays(a, c));
}

TEST(Determinism, ValidAndMeasures) {
  std::vector<double> v;
  std::vector<int> t;
  big_soup(v, t);
  const Manifold m = Manifold::from_triangles(v, t);
  bool v1 = false, v2 = false;
  std::pair<Vec3, double> s1, s2;
  double m1 = 0, m2 = 0;
  with_threads(1, [&] { v1 = valid(m); s1 = bsphere(m); m1 = median_edge_length(m); });
  with_threads(2, [&] { v2 = valid(m); s2 = bsphere(m); m2 = median_edge_length(m); });
  EXPECT_TRUE(v1);
  EXPECT_TRUE(v2);
  EXPECT_EQ(s1.first, s2.first);
  EXPECT_EQ(s1.second, s2.second);
  EXPECT_EQ(m1, m2);
}
