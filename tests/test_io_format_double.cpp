// The writers' number formatting (detail::io::append_double, fmt's Dragonbox
// digits laid out as std::to_chars lays them out) against std::to_chars
// itself: the same bytes for every value tried, so files written by hmesh do
// not change with the faster formatter.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "../kernel/src/io/io_util.h"

namespace {

std::string reference(double v) {
  char buf[64];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

std::string ours(double v) {
  std::string s = "x";  // appends after what is there
  hmesh::detail::io::append_double(s, v);
  return s.substr(1);
}

// The first few mismatches, as text for the failure message.
std::string mismatches(const std::vector<double>& values) {
  std::string msg;
  int shown = 0;
  for (double v : values) {
    const std::string a = reference(v), b = ours(v);
    if (a != b && shown++ < 8) msg += " [" + a + " != " + b + "]";
  }
  return msg;
}

TEST(FormatDouble, RandomBitPatterns) {
  std::mt19937_64 rng(20261215);
  std::vector<double> v;
  for (int i = 0; i < 400000; ++i) {
    const std::uint64_t bits = rng();
    double d;
    std::memcpy(&d, &bits, sizeof d);
    v.push_back(d);
  }
  EXPECT_EQ(mismatches(v), "");
}

TEST(FormatDouble, CoordinatesAndRoundNumbers) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> v;
  for (int i = 0; i < 100000; ++i) {
    const double x = u(rng);
    v.push_back(x);                                 // 17 significant digits
    v.push_back(std::round(x * 1e6) / 1e6);         // what mesh files hold
    v.push_back(static_cast<double>(static_cast<float>(x * 100)));  // float data
    v.push_back(x * 1e-7);
    v.push_back(x * 1e9);
  }
  for (int k = 0; k < 100000; ++k) {
    v.push_back(k);
    v.push_back(k * 1000.0);
    v.push_back(k / 8.0);
    v.push_back(-k / 3.0);
  }
  EXPECT_EQ(mismatches(v), "");
}

TEST(FormatDouble, EdgeCases) {
  using L = std::numeric_limits<double>;
  std::vector<double> v = {0.0, -0.0, L::min(), -L::min(), L::max(), -L::max(), L::denorm_min(),
                           L::epsilon(), 1.0, -1.0, 0.1, 0.5, 1e15, 1e15 - 1, 1e15 + 2, 9.999999999999999e14,
                           9007199254740992.0, 9007199254740993.0, 123456789012345678.0,
                           L::infinity(), -L::infinity(), L::quiet_NaN(), -L::quiet_NaN()};
  // Powers of ten and their neighbours, where fixed and scientific notation
  // trade places (1e-05 against 0.0001, 1e+05 against 10000).
  for (int k = -324; k <= 308; ++k) {
    const double p = std::pow(10.0, k);
    for (double m : {1.0, 1.5, 2.0, 9.5, 3.0})
      for (double s : {1.0, -1.0}) {
        const double x = s * m * p;
        v.push_back(x);
        v.push_back(std::nextafter(x, 0.0));
        v.push_back(std::nextafter(x, s * L::infinity()));
      }
  }
  EXPECT_EQ(mismatches(v), "");
  EXPECT_EQ(ours(-0.0260146), "-0.0260146");
  EXPECT_EQ(ours(100000.0), "1e+05");
  EXPECT_EQ(ours(0.0001), "1e-04");
  EXPECT_EQ(ours(-0.0), "-0");
}

}  // namespace

namespace {

// The writers' line helpers against the same lines built piece by piece.
TEST(FormatDouble, VertexAndFaceLines) {
  using namespace hmesh::detail::io;
  std::string got;
  append_xyz(got, "v ", -0.0260146, 1e-300, -1.7976931348623157e308);
  EXPECT_EQ(got, "v -0.0260146 1e-300 -1.7976931348623157e+308\n");
  std::mt19937 rng(3);
  for (std::size_t n : {0u, 1u, 3u, 4u, 11u, 12u, 13u, 19u, 20u, 21u, 100u, 1000u}) {
    std::vector<std::uint32_t> idx(n);
    for (auto& i : idx) i = n == 1000 ? 0xfffffffeu - (rng() % 3) : rng();
    for (char lead : {'f', '\0'}) {
      for (std::uint32_t add : {0u, 1u}) {
        std::string want = lead ? std::string(1, lead) : std::to_string(n);
        for (std::uint32_t i : idx) want += ' ' + std::to_string(std::uint64_t{i} + add);
        want += '\n';
        std::string line = "prefix";
        append_face(line, lead, idx.data(), idx.size(), add);
        EXPECT_EQ(line, "prefix" + want) << n << " corners";
      }
    }
  }
}

}  // namespace
