// OperationRegistry: spec parsing, defaults, errors, and the kernel operations.
#include <algorithm>
#include <clocale>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hmesh/errors.h"
#include "hmesh/measures.h"
#include "hmesh/operations.h"
#include "support/shapes.h"

using namespace hmesh;

namespace {

// A registry with one parameter of every type, one of them required.
OperationRegistry typed_registry() {
  OperationRegistry r;
  r.add({"typed",
         "every parameter type",
         {{"n", OpParam::Type::Int, "3", "an int"},
          {"w", OpParam::Type::Double, "0.5", "a double"},
          {"anneal", OpParam::Type::Bool, "false", "a bool"},
          {"mode", OpParam::Type::String, "fast", "a string"}},
         [](Manifold&, const OpArgs&) {}});
  r.add({"needs",
         "a required parameter",
         {{"keep_fraction", OpParam::Type::Double, "", "required"}},
         [](Manifold&, const OpArgs&) {}});
  return r;
}

// Expect spec to be rejected with a message containing every word in needles.
void expect_rejected(const OperationRegistry& r, const std::string& spec,
                     const std::vector<std::string>& needles) {
  try {
    r.parse(spec);
    ADD_FAILURE() << "'" << spec << "' was accepted";
  } catch (const InvalidArgument& e) {
    const std::string msg = e.what();
    for (const std::string& n : needles)
      EXPECT_NE(msg.find(n), std::string::npos) << "'" << spec << "': message '" << msg
                                                << "' does not mention '" << n << "'";
  }
}

// The vertex cycle of every live face, rotated to start at its smallest vertex.
std::vector<std::vector<std::uint32_t>> face_loops(const Manifold& m) {
  std::vector<std::vector<std::uint32_t>> loops;
  for (FaceID f : m.faces()) {
    std::vector<std::uint32_t> l = m.circulate_face(f, 'v');
    std::rotate(l.begin(), std::min_element(l.begin(), l.end()), l.end());
    loops.push_back(std::move(l));
  }
  return loops;
}

}  // namespace

TEST(OperationParse, NameOnlyFillsDefaults) {
  const OperationRegistry r = typed_registry();
  auto [op, args] = r.parse("typed");
  ASSERT_NE(op, nullptr);
  EXPECT_EQ(op->name, "typed");
  EXPECT_EQ(args.get_int("n"), 3);
  EXPECT_DOUBLE_EQ(args.get_double("w"), 0.5);
  EXPECT_FALSE(args.get_bool("anneal"));
  EXPECT_EQ(args.get_string("mode"), "fast");
  EXPECT_EQ(args.values.size(), 4u);
}

TEST(OperationParse, TrailingColonMeansNoArguments) {
  const OperationRegistry r = typed_registry();
  EXPECT_EQ(r.parse("typed:").second.get_int("n"), 3);
}

TEST(OperationParse, ValuesOfEveryType) {
  const OperationRegistry r = typed_registry();
  auto [op, args] = r.parse("typed:n=-7,w=1e-3,anneal=1,mode=slow");
  EXPECT_EQ(args.get_int("n"), -7);
  EXPECT_DOUBLE_EQ(args.get_double("w"), 1e-3);
  EXPECT_TRUE(args.get_bool("anneal"));
  EXPECT_EQ(args.get_string("mode"), "slow");
  // Bools are canonical; the other values keep their spelling.
  EXPECT_EQ(args.to_string(), "anneal=true,mode=slow,n=-7,w=1e-3");
}

TEST(OperationParse, BoolSpellings) {
  const OperationRegistry r = typed_registry();
  EXPECT_TRUE(r.parse("typed:anneal=true").second.get_bool("anneal"));
  EXPECT_TRUE(r.parse("typed:anneal=1").second.get_bool("anneal"));
  EXPECT_FALSE(r.parse("typed:anneal=false").second.get_bool("anneal"));
  EXPECT_FALSE(r.parse("typed:anneal=0").second.get_bool("anneal"));
}

TEST(OperationParse, LeadingPlusAndSpacesAccepted) {
  const OperationRegistry r = typed_registry();
  auto [op, args] = r.parse("typed: n = +4 , w=+.25");
  EXPECT_EQ(args.get_int("n"), 4);
  EXPECT_DOUBLE_EQ(args.get_double("w"), 0.25);
}

TEST(OperationParse, IntegerValuedDoubleAndSubnormalRadius) {
  OperationRegistry r;
  register_kernel_operations(r);
  EXPECT_DOUBLE_EQ(r.parse("stitch:rad=2").second.get_double("rad"), 2.0);
  EXPECT_DOUBLE_EQ(r.parse("stitch").second.get_double("rad"), 1e-30);
}

TEST(OperationParse, NumbersIgnoreTheCLocale) {
  // A host application may have set a locale whose decimal separator is ','.
  const char* locales[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "fr_FR.utf8"};
  const std::string old = std::setlocale(LC_NUMERIC, nullptr);
  bool set = false;
  for (const char* l : locales)
    if (std::setlocale(LC_NUMERIC, l)) { set = true; break; }
  const OperationRegistry r = typed_registry();
  const double w = r.parse("typed:w=0.75").second.get_double("w");
  std::setlocale(LC_NUMERIC, old.c_str());
  EXPECT_DOUBLE_EQ(w, 0.75);
  if (!set) GTEST_SKIP() << "no comma-decimal locale installed; parsed in the C locale only";
}

TEST(OperationParse, RequiredParameter) {
  const OperationRegistry r = typed_registry();
  expect_rejected(r, "needs", {"needs", "keep_fraction", "missing"});
  EXPECT_DOUBLE_EQ(r.parse("needs:keep_fraction=0.2").second.get_double("keep_fraction"), 0.2);
}

TEST(OperationParse, Errors) {
  const OperationRegistry r = typed_registry();
  expect_rejected(r, "nosuch", {"unknown operation", "nosuch"});
  expect_rejected(r, "nosuch:n=1", {"nosuch"});
  expect_rejected(r, "", {"missing operation name"});
  expect_rejected(r, ":n=1", {"missing operation name"});
  expect_rejected(r, "typed:bogus=1", {"unknown parameter", "bogus", "n, w, anneal, mode"});
  expect_rejected(r, "typed:n=1.5", {"'n'", "1.5", "integer"});
  expect_rejected(r, "typed:n=", {"'n'", "integer"});
  expect_rejected(r, "typed:n=99999999999", {"'n'"});
  expect_rejected(r, "typed:w=abc", {"'w'", "abc"});
  expect_rejected(r, "typed:w=1,5", {"'5'"});
  expect_rejected(r, "typed:w=0.5x", {"'w'"});
  expect_rejected(r, "typed:w=inf", {"'w'", "finite"});
  expect_rejected(r, "typed:w=nan", {"'w'", "finite"});
  expect_rejected(r, "typed:anneal=yes", {"'anneal'", "yes"});
  expect_rejected(r, "typed:n", {"'n'", "key=value"});
  expect_rejected(r, "typed:n=1,,w=2", {"empty parameter"});
  expect_rejected(r, "typed:n=1,", {"empty parameter"});
  expect_rejected(r, "typed:n=1,n=2", {"'n'", "twice"});
  expect_rejected(r, "typed:=3", {"unknown parameter"});
}

TEST(OperationParse, OperationWithoutParametersRejectsAny) {
  OperationRegistry r;
  register_kernel_operations(r);
  expect_rejected(r, "flip_orientation:rad=1", {"rad", "takes none"});
}

TEST(OpArgs, GettersNameTheMissingKey) {
  OpArgs a;
  a.values["s"] = "text";
  for (auto get : {+[](const OpArgs& x) { (void)x.get_int("absent_key"); },
                   +[](const OpArgs& x) { (void)x.get_double("absent_key"); },
                   +[](const OpArgs& x) { (void)x.get_bool("absent_key"); },
                   +[](const OpArgs& x) { (void)x.get_string("absent_key"); }}) {
    try {
      get(a);
      ADD_FAILURE() << "no exception";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("absent_key"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW((void)a.get_int("s"), InvalidArgument);
  EXPECT_THROW((void)a.get_double("s"), InvalidArgument);
  EXPECT_THROW((void)a.get_bool("s"), InvalidArgument);
  EXPECT_EQ(a.get_string("s"), "text");
}

TEST(OperationRegistry, AddRejectsDuplicatesAndBadDefinitions) {
  OperationRegistry r;
  auto noop = [](Manifold&, const OpArgs&) {};
  r.add({"a", "", {}, noop});
  EXPECT_THROW(r.add({"a", "", {}, noop}), InvalidArgument);
  EXPECT_THROW(r.add({"", "", {}, noop}), InvalidArgument);
  EXPECT_THROW(r.add({"b:c", "", {}, noop}), InvalidArgument);
  EXPECT_THROW(r.add({"b", "", {}, nullptr}), InvalidArgument);
  EXPECT_THROW(r.add({"b", "", {{"x", OpParam::Type::Int, "0.5", ""}}, noop}), InvalidArgument);
  EXPECT_THROW(r.add({"b", "", {{"x", OpParam::Type::Int, "1", ""}, {"x", OpParam::Type::Int, "2", ""}},
                      noop}),
               InvalidArgument);
  EXPECT_EQ(r.all().size(), 1u);
  EXPECT_EQ(r.find("b"), nullptr);
  ASSERT_NE(r.find("a"), nullptr);
}

TEST(KernelOperations, AreRegisteredWithTheirParameters) {
  OperationRegistry r;
  register_kernel_operations(r);
  for (const char* name : {"cleanup", "stitch", "merge_coincident_boundary_vertices",
                           "flip_orientation"})
    EXPECT_NE(r.find(name), nullptr) << name;
  EXPECT_EQ(r.all().size(), 4u);
  const Operation* s = r.find("stitch");
  ASSERT_EQ(s->params.size(), 1u);
  EXPECT_EQ(s->params[0].name, "rad");
  EXPECT_EQ(s->params[0].type, OpParam::Type::Double);
  EXPECT_EQ(s->params[0].default_value, "1e-30");
  // Registering twice into one registry is a mistake and says so.
  EXPECT_THROW(register_kernel_operations(r), InvalidArgument);
}

TEST(KernelOperations, FlipOrientationTwiceRestoresFaceLoops) {
  OperationRegistry r;
  register_kernel_operations(r);
  for (const auto& shape : shapes::all_shapes()) {
    Manifold m = shape.make();
    const auto before = face_loops(m);
    const double vol = volume(m);
    r.run(m, "flip_orientation");
    ASSERT_TRUE(valid(m)) << shape.name;
    if (shape.closed && m.no_faces() > 0) {
      EXPECT_NEAR(volume(m), -vol, 1e-12) << shape.name;
    }
    // One flip reverses every loop (same vertex set, opposite cyclic order).
    const auto once = face_loops(m);
    ASSERT_EQ(once.size(), before.size()) << shape.name;
    for (std::size_t i = 0; i < once.size(); ++i) {
      std::vector<std::uint32_t> rev(before[i].rbegin(), before[i].rend());
      std::rotate(rev.begin(), std::min_element(rev.begin(), rev.end()), rev.end());
      EXPECT_EQ(once[i], rev) << shape.name << " face " << i;
    }
    r.run(m, "flip_orientation");
    ASSERT_TRUE(valid(m)) << shape.name;
    EXPECT_EQ(face_loops(m), before) << shape.name;
  }
}

TEST(KernelOperations, CleanupCompacts) {
  OperationRegistry r;
  register_kernel_operations(r);
  Manifold m = shapes::cube();
  ASSERT_TRUE(m.remove_face(*m.faces().begin()));
  const auto faces = m.no_faces();
  r.run(m, "cleanup");
  EXPECT_EQ(m.no_allocated_faces(), faces);
  EXPECT_TRUE(valid(m));
}

TEST(KernelOperations, StitchAndMergeRunAndCheckTheRadius) {
  OperationRegistry r;
  register_kernel_operations(r);
  Manifold m = shapes::cube();
  r.run(m, "stitch");
  r.run(m, "stitch:rad=1e-6");
  r.run(m, "merge_coincident_boundary_vertices:rad=1e-6");
  EXPECT_TRUE(valid(m));
  EXPECT_EQ(m.no_faces(), 6u);
  EXPECT_THROW(r.run(m, "stitch:rad=-1"), InvalidArgument);
  EXPECT_THROW(r.run(m, "merge_coincident_boundary_vertices:rad=-1"), InvalidArgument);
}
