// hmesh distance MESH POINTS -o OUT [--signed | --inside [--rays N]] [--upper U]
//
// Distances (unsigned by default, signed with --signed) or inside flags
// (--inside, --rays N rays per point, default 3) from every point of POINTS
// to the mesh, through hmesh::MeshDistance.
//
// POINTS: a text file with one "x y z" line per point (blank lines and lines
// starting with '#' are skipped), or a .npy file holding a C-order N x 3
// float32 or float64 array (little-endian). OUT: one value per line
// (distances with 17 significant digits, inside flags 0/1), or a .npy file
// (float64 N distances, int32 N flags) when it ends in .npy. The output is
// written to a temporary file beside OUT, then renamed over it.
//
// Exit codes: a bad mesh or point file is 3 (one "hmesh: FILE:LINE: reason"
// line), a bad command line 2, a failed computation or write 1.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <fast_float/fast_float.h>

#include "commands.h"
#include "common.h"
#include "hmesh/errors.h"
#include "hmesh/mesh_distance.h"

namespace hmesh::cli {
namespace {

bool ends_with(const std::string& s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i]) return false;
  return true;
}

std::string read_all(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(path + ": cannot open: " + std::strerror(errno));
  std::string data;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) data.append(buf, n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) throw InputError(path + ": read failed");
  return data;
}

[[noreturn]] void bad_points(const std::string& path, std::uint64_t line, const std::string& why) {
  throw InputError(path + ":" + std::to_string(line) + ": " + why);
}

// "x y z" lines. Numbers go through fast_float (locale-free, exact rounding).
std::vector<Vec3> parse_text_points(const std::string& path, const std::string& data) {
  std::vector<Vec3> pts;
  const char* p = data.data();
  const char* const end = p + data.size();
  if (std::memchr(p, '\0', data.size())) throw InputError(path + ": NUL byte in a text point file");
  std::uint64_t line = 0;
  auto is_blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; };
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (!eol) eol = end;
    const char* q = p;
    while (q < eol && is_blank(*q)) ++q;
    if (q < eol && *q != '#') {
      double v[3];
      for (int k = 0; k < 3; ++k) {
        while (q < eol && is_blank(*q)) ++q;
        if (q == eol) bad_points(path, line, "expected 3 coordinates \"x y z\", found " + std::to_string(k));
        if (*q == '+') ++q;
        const auto r = fast_float::from_chars(q, eol, v[k]);
        if (r.ec != std::errc() && r.ec != std::errc::result_out_of_range)
          bad_points(path, line, "coordinate " + std::to_string(k + 1) + " is not a number");
        q = r.ptr;
        if (q < eol && !is_blank(*q))
          bad_points(path, line, "coordinate " + std::to_string(k + 1) + " is followed by '" + std::string(1, *q) + "'");
        if (r.ec == std::errc::result_out_of_range || !std::isfinite(v[k]))
          bad_points(path, line, "coordinate " + std::to_string(k + 1) + " is not finite");
      }
      while (q < eol && is_blank(*q)) ++q;
      if (q < eol) bad_points(path, line, "more than 3 values on the line");
      pts.emplace_back(v[0], v[1], v[2]);
    }
    p = eol < end ? eol + 1 : end;
  }
  if (pts.empty()) throw InputError(path + ": no points");
  return pts;
}

// .npy: magic, version, header length, a Python dict literal, then the data.
std::vector<Vec3> parse_npy_points(const std::string& path, const std::string& data) {
  auto fail = [&](const std::string& why) -> void { throw InputError(path + ": " + why); };
  if (data.size() < 10 || std::memcmp(data.data(), "\x93NUMPY", 6) != 0) fail("not a .npy file (bad magic)");
  const unsigned major = static_cast<unsigned char>(data[6]);
  std::size_t hlen = 0, hstart = 0;
  if (major == 1) {
    hlen = static_cast<unsigned char>(data[8]) | (static_cast<std::size_t>(static_cast<unsigned char>(data[9])) << 8);
    hstart = 10;
  } else if (major == 2 || major == 3) {
    if (data.size() < 12) fail("truncated .npy header");
    hlen = 0;
    for (int i = 0; i < 4; ++i) hlen |= static_cast<std::size_t>(static_cast<unsigned char>(data[8 + i])) << (8 * i);
    hstart = 12;
  } else {
    fail("unsupported .npy version " + std::to_string(major));
  }
  if (hlen > data.size() - hstart) fail("truncated .npy header");
  const std::string h = data.substr(hstart, hlen);
  auto value_of = [&](const std::string& key) -> std::string {
    const auto k = h.find("'" + key + "'");
    if (k == std::string::npos) fail(".npy header has no '" + key + "'");
    auto c = h.find(':', k);
    if (c == std::string::npos) fail(".npy header: no value for '" + key + "'");
    ++c;
    while (c < h.size() && h[c] == ' ') ++c;
    return h.substr(c);
  };
  const std::string descr = value_of("descr");
  std::size_t item = 0;
  if (descr.rfind("'<f8'", 0) == 0) item = 8;
  else if (descr.rfind("'<f4'", 0) == 0) item = 4;
  else fail(".npy dtype must be little-endian float32 or float64 ('<f4' or '<f8'), got " + descr.substr(0, descr.find(',')));
  if (value_of("fortran_order").rfind("False", 0) != 0) fail(".npy array must be in C order (fortran_order False)");
  const std::string shape = value_of("shape");
  // (N, 3)
  std::uint64_t n = 0;
  std::size_t i = 0;
  if (shape.empty() || shape[0] != '(') fail(".npy shape must be (N, 3)");
  i = 1;
  bool digits = false;
  while (i < shape.size() && std::isdigit(static_cast<unsigned char>(shape[i]))) {
    if (n > (std::uint64_t{1} << 40)) fail(".npy shape is absurdly large");
    n = n * 10 + static_cast<std::uint64_t>(shape[i] - '0');
    ++i;
    digits = true;
  }
  std::string rest = shape.substr(i);
  rest.erase(std::remove(rest.begin(), rest.end(), ' '), rest.end());
  if (!digits || rest.rfind(",3)", 0) != 0) fail(".npy shape must be (N, 3), got " + shape.substr(0, shape.find(')') + 1));
  const std::size_t body = hstart + hlen;
  const std::uint64_t need = n * 3 * item;
  if (data.size() - body != need)
    fail(".npy holds " + std::to_string(data.size() - body) + " data bytes, shape (" + std::to_string(n) +
         ", 3) needs " + std::to_string(need));
  if (n == 0) fail("no points");
  std::vector<Vec3> pts(n);
  const char* d = data.data() + body;
  for (std::uint64_t r = 0; r < n; ++r)
    for (int k = 0; k < 3; ++k) {
      double v;
      if (item == 8) {
        std::memcpy(&v, d + (3 * r + static_cast<std::uint64_t>(k)) * 8, 8);
      } else {
        float f;
        std::memcpy(&f, d + (3 * r + static_cast<std::uint64_t>(k)) * 4, 4);
        v = f;
      }
      if (!std::isfinite(v))
        throw InputError(path + ": point " + std::to_string(r) + " has a non-finite coordinate");
      pts[r][k] = v;
    }
  return pts;
}

std::vector<Vec3> load_points(const std::string& path) {
  const std::string data = read_all(path);
  return ends_with(path, ".npy") ? parse_npy_points(path, data) : parse_text_points(path, data);
}

std::string npy_header(const char* descr, std::size_t n) {
  std::string dict = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (" +
                     std::to_string(n) + ",), }";
  // magic(6) + version(2) + len(2) + dict + padding + '\n' is a multiple of 64
  const std::size_t total = (10 + dict.size() + 1 + 63) / 64 * 64;
  dict.append(total - 10 - dict.size() - 1, ' ');
  dict.push_back('\n');
  std::string h("\x93NUMPY\x01\x00", 8);
  h.push_back(static_cast<char>(dict.size() & 0xff));
  h.push_back(static_cast<char>(dict.size() >> 8));
  return h + dict;
}

// Write to a temporary file beside path, then rename it over path.
void write_atomic(const std::string& path, const std::string& bytes) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()));
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Failure("cannot write " + path + ": cannot create " + tmp.string() + ": " + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int err = errno;
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw Failure("cannot write " + path + ": " + std::strerror(ok ? errno : err));
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw Failure("cannot write " + path + ": " + ec.message());
  }
}

}  // namespace

int run_distance(const DistanceOptions& o) {
  if (o.signed_distance && o.inside) throw UsageError("distance: --signed and --inside exclude each other");
  if (o.rays != 3 && !o.inside) throw UsageError("distance: --rays needs --inside");
  if (o.rays < 1 || o.rays > 64) throw UsageError("distance: --rays must be in [1, 64]");
  if (!(o.upper > 0)) throw UsageError("distance: --upper must be > 0");
  if (o.inside && o.upper != 1e30) throw UsageError("distance: --upper applies to distances, not --inside");

  const Manifold m = load_input(o.mesh, nullptr);
  const std::vector<Vec3> pts = load_points(o.points);
  std::unique_ptr<MeshDistance> md;
  try {
    md = std::make_unique<MeshDistance>(m);
  } catch (const InvalidArgument& e) {
    throw InputError(o.mesh + ": " + e.what());
  }

  const bool npy = ends_with(o.output, ".npy");
  std::string out;
  if (o.inside) {
    const std::vector<int> in = md->ray_inside_test(pts, o.rays);
    if (npy) {
      out = npy_header("<i4", in.size());
      for (int v : in) {
        const std::int32_t x = v;
        out.append(reinterpret_cast<const char*>(&x), 4);
      }
    } else {
      out.reserve(2 * in.size());
      for (int v : in) out += v ? "1\n" : "0\n";
    }
  } else {
    std::vector<double> d = md->signed_distance(pts, o.upper);
    if (!o.signed_distance)
      for (double& x : d) x = std::fabs(x);
    if (npy) {
      out = npy_header("<f8", d.size());
      out.append(reinterpret_cast<const char*>(d.data()), d.size() * sizeof(double));
    } else {
      out.reserve(24 * d.size());
      char buf[40];
      for (double x : d) {
        const int k = std::snprintf(buf, sizeof buf, "%.17g\n", x);
        out.append(buf, static_cast<std::size_t>(k));
      }
    }
  }
  write_atomic(o.output, out);
  return kExitOk;
}

}  // namespace hmesh::cli
