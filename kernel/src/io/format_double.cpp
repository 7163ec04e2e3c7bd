// put_double(): std::to_chars(double)'s shortest round-trip form, from the
// digits of fmt's Dragonbox (libfmt-dev, used header-only here: nothing of
// fmt is linked or exported). libstdc++'s to_chars took about 570
// instructions per value, most of the time of saving a mesh's positions as
// text; Dragonbox and the layout below take about 300, with the same bytes:
// tests/test_io_format_double.cpp compares them with std::to_chars on random
// bit patterns, typical coordinates and the edge cases.
//
// std::to_chars(first, last, value) writes the shortest digits that read back
// as value, in fixed or scientific notation, whichever is shorter, fixed on a
// tie. Dragonbox gives the same shortest digits (the one nearest the value).
// Where fixed notation would print 16 or more integer digits, to_chars prints
// the value's exact integer digits, not the shortest ones padded with zeros;
// those values (|v| >= 1e15), zero, infinities and NaN go to to_chars itself.
#define FMT_HEADER_ONLY
#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <string>

#include "io/io_util.h"

namespace hmesh::detail::io {

char* put_double(char* out, double v) {
  if (!std::isfinite(v) || v == 0 || std::fabs(v) >= 1e15) return std::to_chars(out, out + 32, v).ptr;
  if (std::signbit(v)) {
    *out++ = '-';
    v = -v;
  }
  const auto dec = fmt::detail::dragonbox::to_decimal(v);  // v = significand * 10^exponent
  char dig[24];
  const int n = static_cast<int>(std::to_chars(dig, dig + sizeof dig, dec.significand).ptr - dig);
  const int x = n + dec.exponent - 1;  // v = d.ddd * 10^x
  const int ax = x < 0 ? -x : x;
  const int sci = n + (n > 1 ? 1 : 0) + 2 + (ax >= 100 ? 3 : 2);  // d.ddde+XX
  const int fixed = x >= 0 ? (n <= x + 1 ? x + 1 : n + 1) : n + 1 - x;
  if (fixed <= sci) {
    if (x < 0) {  // 0.000ddd
      *out++ = '0';
      *out++ = '.';
      std::memset(out, '0', static_cast<std::size_t>(-x - 1));
      out += -x - 1;
      std::memcpy(out, dig, static_cast<std::size_t>(n));
      return out + n;
    }
    if (n <= x + 1) {  // ddd000
      std::memcpy(out, dig, static_cast<std::size_t>(n));
      std::memset(out + n, '0', static_cast<std::size_t>(x + 1 - n));
      return out + x + 1;
    }
    std::memcpy(out, dig, static_cast<std::size_t>(x + 1));  // ddd.ddd
    out += x + 1;
    *out++ = '.';
    std::memcpy(out, dig + x + 1, static_cast<std::size_t>(n - x - 1));
    return out + (n - x - 1);
  }
  *out++ = dig[0];
  if (n > 1) {
    *out++ = '.';
    std::memcpy(out, dig + 1, static_cast<std::size_t>(n - 1));
    out += n - 1;
  }
  *out++ = 'e';
  *out++ = x < 0 ? '-' : '+';
  if (ax >= 100) *out++ = static_cast<char>('0' + ax / 100);
  *out++ = static_cast<char>('0' + ax / 10 % 10);
  *out++ = static_cast<char>('0' + ax % 10);
  return out;
}

}  // namespace hmesh::detail::io
