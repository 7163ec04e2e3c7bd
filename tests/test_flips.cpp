// Edge-flip optimisation: validity on every shape and shared mesh, the energy
// each function minimises goes down, determinism for 1 and 2 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "../kernel/src/loops.h"
#include "hmesh/flips.h"
#include "hmesh/io.h"
#include "hmesh/measures.h"
#include "hmesh/subdivide.h"
#include "hmesh/threads.h"
#include "support/shapes.h"
#include "support/test_util.h"

using namespace hmesh;
namespace fs = std::filesystem;

namespace {

struct FlipOp {
  std::string name;
  std::function<void(Manifold&)> run;
};

std::vector<FlipOp> flip_ops() {
  return {
      {"minimize_curvature", [](Manifold& m) { minimize_curvature(m); }},
      {"minimize_dihedral_angle", [](Manifold& m) { minimize_dihedral_angle(m); }},
      {"maximize_min_angle", [](Manifold& m) { maximize_min_angle(m); }},
      {"optimize_valency", [](Manifold& m) { optimize_valency(m); }},
      {"randomize_mesh", [](Manifold& m) { randomize_mesh(m, 2); }},
      {"minimize_dihedral_angle_anneal",
       [](Manifold& m) { minimize_dihedral_angle(m, 30, true); }},
  };
}

std::vector<Vec3> tri(const Manifold& m, FaceID f) {
  std::vector<Vec3> p;
  m.for_each_face_halfedge(f, [&](HalfEdgeID h) { p.push_back(m.pos(m.vert(h))); });
  return p;
}

/// Smallest corner angle over the triangles of m (radians).
double min_angle(const Manifold& m) {
  double best = M_PI;
  for (FaceID f : m.faces()) {
    const auto p = tri(m, f);
    if (p.size() != 3) continue;
    for (int i = 0; i < 3; ++i) {
      const Vec3 u = (p[(i + 1) % 3] - p[i]).normalized(), v = (p[(i + 2) % 3] - p[i]).normalized();
      best = std::min(best, std::acos(std::clamp(u.dot(v), -1.0, 1.0)));
    }
  }
  return best;
}

/// Mean over the triangles of their smallest corner angle.
double mean_min_angle(const Manifold& m) {
  double s = 0;
  int n = 0;
  for (FaceID f : m.faces()) {
    const auto p = tri(m, f);
    if (p.size() != 3) continue;
    double best = M_PI;
    for (int i = 0; i < 3; ++i) {
      const Vec3 u = (p[(i + 1) % 3] - p[i]).normalized(), v = (p[(i + 2) % 3] - p[i]).normalized();
      best = std::min(best, std::acos(std::clamp(u.dot(v), -1.0, 1.0)));
    }
    s += best;
    ++n;
  }
  return n ? s / n : 0;
}

/// Sum over interior edges of f(length, cos dihedral).
double edge_energy(const Manifold& m, const std::function<double(double, double)>& f) {
  double s = 0;
  for (EdgeID e : m.edges()) {
    const HalfEdgeID h = halfedge_of(e);
    const FaceID f0 = m.face(h), f1 = m.face(Manifold::opp(h));
    if (!f0.valid() || !f1.valid()) continue;
    const double c = std::clamp(m.face_normal(f0).dot(m.face_normal(f1)), -1.0, 1.0);
    s += f(m.edge_length(h), c);
  }
  return s;
}
double dihedral_energy(const Manifold& m) {
  return edge_energy(m, [](double l, double c) { return std::pow(l * (1 - c), 0.25); });
}
double curvature_energy(const Manifold& m) {
  return edge_energy(m, [](double l, double c) { return l * std::acos(c); });
}
double valency_energy(const Manifold& m) {
  double s = 0;
  for (VertexID v : m.vertices()) {
    if (!m.out(v).valid()) continue;
    const int t = m.is_vertex_at_boundary(v) ? 4 : 6;
    s += (m.valency(v) - t) * (m.valency(v) - t);
  }
  return s;
}

/// A randomised (so improvable) icosphere.
Manifold scrambled_sphere(int level) {
  Manifold m = shapes::icosphere(level);
  randomize_mesh(m, 3);
  return m;
}

}  // namespace

class FlipsOnEveryShape : public ::testing::TestWithParam<shapes::ShapeCase> {};
TEST_P(FlipsOnEveryShape, StaysValidAndKeepsCounts) {
  for (const auto& op : flip_ops()) {
    Manifold m = GetParam().make();
    const auto nv = m.no_vertices(), nf = m.no_faces(), ne = m.no_edges();
    const bool was_closed = closed(m);
    op.run(m);
    EXPECT_TRUE(valid(m)) << GetParam().name << " " << op.name;
    EXPECT_EQ(m.no_vertices(), nv) << op.name;
    EXPECT_EQ(m.no_faces(), nf) << op.name;
    EXPECT_EQ(m.no_edges(), ne) << op.name;
    EXPECT_EQ(closed(m), was_closed) << op.name;
  }
}
INSTANTIATE_TEST_SUITE_P(Shapes, FlipsOnEveryShape, ::testing::ValuesIn(shapes::all_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Flips, RejectBadArguments) {
  Manifold m = shapes::icosphere(1);
  const Manifold ref = m;
  EXPECT_THROW(minimize_dihedral_angle(m, -1), InvalidArgument);
  EXPECT_THROW(minimize_dihedral_angle(m, 10, false, false, 0.0), InvalidArgument);
  EXPECT_THROW(minimize_dihedral_angle(m, 10, false, false, std::nan("")), InvalidArgument);
  EXPECT_THROW(maximize_min_angle(m, std::nan("")), InvalidArgument);
  EXPECT_THROW(randomize_mesh(m, -2), InvalidArgument);
  EXPECT_TRUE(test::same_arrays(m, ref));
  Manifold e = shapes::empty();
  minimize_curvature(e);
  randomize_mesh(e, 3);
  EXPECT_EQ(e.no_faces(), 0u);
}

TEST(Flips, RandomizeChangesTheMeshReproducibly) {
  Manifold a = shapes::icosphere(3), b = a;
  const Manifold ref = a;
  randomize_mesh(a, 1);
  randomize_mesh(b, 1);
  EXPECT_TRUE(test::same_arrays(a, b));
  EXPECT_FALSE(test::same_arrays(a, ref));
  EXPECT_TRUE(valid(a));
  EXPECT_EQ(a.position_array(), ref.position_array());  // no vertex moves
  Manifold z = ref;
  randomize_mesh(z, 0);
  EXPECT_TRUE(test::same_arrays(z, ref));
}

TEST(Flips, MaximizeMinAngleRaisesTheMinimumAngle) {
  // A flat grid scrambled by random flips comes back to a Delaunay
  // triangulation of the unit grid: right isosceles triangles.
  Manifold g = shapes::triangle_grid(8, 6);
  randomize_mesh(g, 2);
  for (FaceID f : g.faces()) ASSERT_GT(g.area(f), 0.0);  // randomize makes no slivers
  const double g0 = min_angle(g);
  ASSERT_LT(g0, M_PI / 4 - 0.1);
  maximize_min_angle(g);
  EXPECT_TRUE(valid(g));
  EXPECT_NEAR(min_angle(g), M_PI / 4, 1e-9) << g0;
  // On a scrambled sphere the smallest angle never drops and the triangles'
  // own smallest angles grow on average. (The worst sliver may be stuck: its
  // fix can need an edge that exists already.)
  Manifold m = shapes::icosphere(3);
  randomize_mesh(m, 1);
  const double before = min_angle(m), mean_before = mean_min_angle(m);
  maximize_min_angle(m);
  EXPECT_TRUE(valid(m));
  EXPECT_GE(min_angle(m), before);
  EXPECT_GT(mean_min_angle(m), mean_before + 0.05) << mean_before;
  // Already Delaunay: nothing to gain, nothing lost.
  Manifold d = shapes::triangle_grid(6, 5);
  const double d0 = min_angle(d);
  maximize_min_angle(d);
  EXPECT_GE(min_angle(d), d0);
}

TEST(Flips, MaximizeMinAngleKeepsTheShapeBehindTheThreshold) {
  // A cube's triangle pairs across its edges are at 90 degrees: with the
  // default threshold nothing there may flip, so the cube stays a cube.
  Manifold m = shapes::cube_triangles();
  const double a0 = area(m), v0 = volume(m);
  maximize_min_angle(m);
  EXPECT_NEAR(area(m), a0, 1e-12);
  EXPECT_NEAR(volume(m), v0, 1e-12);
}

TEST(Flips, MinimizeDihedralAngleLowersTheDihedralEnergy) {
  Manifold m = scrambled_sphere(3);
  const double before = dihedral_energy(m);
  minimize_dihedral_angle(m);
  EXPECT_TRUE(valid(m));
  EXPECT_LT(dihedral_energy(m), before * 0.95);
  // Annealing ends no worse than where it started on this input.
  Manifold a = scrambled_sphere(3);
  minimize_dihedral_angle(a, 50, true);
  EXPECT_TRUE(valid(a));
  EXPECT_LT(dihedral_energy(a), before);
  // alpha and another gamma also descend.
  Manifold b = scrambled_sphere(3);
  minimize_dihedral_angle(b, 10, false, true, 2.0);
  EXPECT_TRUE(valid(b));
  EXPECT_LT(dihedral_energy(b), before);
}

TEST(Flips, MinimizeCurvatureLowersTheCurvatureEnergy) {
  Manifold m = scrambled_sphere(3);
  const double before = curvature_energy(m);
  minimize_curvature(m);
  EXPECT_TRUE(valid(m));
  EXPECT_LT(curvature_energy(m), before * 0.95);
}

TEST(Flips, OptimizeValencyLowersTheValencyEnergy) {
  Manifold m = scrambled_sphere(3);
  const double before = valency_energy(m);
  optimize_valency(m);
  EXPECT_TRUE(valid(m));
  EXPECT_LT(valency_energy(m), before * 0.8);
  Manifold a = shapes::icosphere(2);
  randomize_mesh(a, 2);
  const double before_a = valency_energy(a);
  optimize_valency(a, true);
  EXPECT_TRUE(valid(a));
  EXPECT_LT(valency_energy(a), before_a);
}

TEST(Determinism, FlipsAreIdenticalForOneAndTwoThreads) {
  // The parallel rounds even on this small mesh (optimize_valency and
  // randomize_mesh would otherwise run it on one thread).
  const detail::KeepParallel keep;
  Manifold base = shapes::icosphere(4);
  randomize_mesh(base, 2);
  for (const auto& op : flip_ops()) {
    Manifold a = base, b = base;
    with_threads(1, [&] { op.run(a); });
    with_threads(2, [&] { op.run(b); });
    EXPECT_TRUE(test::same_arrays(a, b)) << op.name;
  }
}

TEST(Determinism, SmallMeshesFlipOnOneThreadWithTheSameResult) {
  // Below kFlipsOneThreadBelow optimize_valency and randomize_mesh narrow
  // oneTBB to the calling thread: inside, one thread; the same bits as the
  // parallel rounds.
  Manifold base = shapes::icosphere(4);
  ASSERT_LT(base.no_allocated_halfedges(), std::size_t{1} << 17);
  int seen = 0;
  detail::one_thread_below(base.no_allocated_halfedges(), std::size_t{1} << 17,
                           [&] { seen = tbb::this_task_arena::max_concurrency(); });
  EXPECT_EQ(seen, 1);
  with_threads(2, [&] {
    detail::one_thread_below(1u << 17, std::size_t{1} << 17, [&] { seen = tbb::this_task_arena::max_concurrency(); });
  });
  EXPECT_EQ(seen, 2);
  for (const bool valency : {true, false}) {
    Manifold a = base, b = base;
    with_threads(2, [&] { valency ? optimize_valency(a) : randomize_mesh(a, 2); });
    with_threads(2, [&] {
      const detail::KeepParallel keep;
      valency ? optimize_valency(b) : randomize_mesh(b, 2);
    });
    ASSERT_TRUE(valid(a));
    EXPECT_TRUE(test::same_arrays(a, b)) << (valency ? "optimize_valency" : "randomize_mesh");
  }
  // An exception from inside the narrowed arena reaches the caller.
  EXPECT_THROW(detail::one_thread_below(0, 1, [] { throw InvalidArgument("inside"); }), InvalidArgument);
}

TEST(RealMeshes, FlipsKeepEverySharedMeshValid) {
  HMESH_REQUIRE_DATA();
  const auto files = test::data_files();
  if (files.empty()) GTEST_SKIP() << "no shared meshes";
  const auto ops = flip_ops();
  for (const auto& f : files) {
    Manifold ref;
    try {
      ref = load(f.string());
    } catch (const std::exception& e) {
      ADD_FAILURE() << f << ": " << e.what();
      continue;
    }
    for (std::size_t i = 0; i < 5; ++i) {  // the five functions with their defaults
      Manifold m = ref;
      const bool was_closed = closed(m);
      ops[i].run(m);
      EXPECT_TRUE(valid(m)) << f << " " << ops[i].name;
      EXPECT_EQ(closed(m), was_closed) << f << " " << ops[i].name;
      EXPECT_EQ(m.no_faces(), ref.no_faces()) << f << " " << ops[i].name;
    }
  }
}

TEST(RealMeshes, FlipsImproveTheArmadillo) {
  HMESH_REQUIRE_DATA();
  Manifold m = load(test::data_path("meshes/closed/gel-armadillo.obj"));
  Manifold a = m;
  const double ma = min_angle(a);
  maximize_min_angle(a);
  EXPECT_GE(min_angle(a), ma);
  EXPECT_TRUE(valid(a));
  Manifold d = m;
  const double ed = dihedral_energy(d);
  minimize_dihedral_angle(d);
  EXPECT_LT(dihedral_energy(d), ed);
  EXPECT_TRUE(valid(d));
}
