// STL, binary and ASCII. Binary is recognised by its size (84 + 50 n bytes
// for the n in its header), since binary files may start with "solid" too;
// otherwise a file starting with "solid" is ASCII and anything else binary.
// STL stores every corner: corners with identical positions are welded
// (exactly; -0 equals +0) by a sort, vertices numbered in order of first
// occurrence, so the result does not depend on the thread count.
#include <bit>
#include <cmath>
#include <cstring>
#include <numeric>

#include <tbb/parallel_for.h>

#include "hmesh/io.h"
#include "io/io_util.h"
#include "io/readers.h"

namespace hmesh {
namespace detail {
namespace {

std::uint32_t le32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap32(v);
  return v;
}
float lef(const char* p) { return std::bit_cast<float>(le32(p)); }

PolygonSoup parse_stl_binary(const char* fb, const char* e, const std::string& name) {
  const std::uint64_t n = le32(fb + 80);
  const auto size = static_cast<std::uint64_t>(e - fb);
  if (84 + 50 * n > size)
    io::fail_byte(name, 80, "truncated binary STL: header declares " + std::to_string(n) + " triangles (" +
                                std::to_string(84 + 50 * n) + " bytes), the file has " + std::to_string(size));
  if (n == 0) io::fail(name, "no faces (binary STL with 0 triangles)");
  if (3 * n >= PolygonSoup::kBadIndex) io::fail(name, "too many triangles");
  PolygonSoup s;
  io::resize_huge(s.positions, 3 * n);
  std::atomic<std::uint64_t> first_bad{~std::uint64_t{0}};
  detail::for_range(std::size_t{n}, 16384, [&](const tbb::blocked_range<std::size_t>& r) {
    std::uint64_t bad = ~std::uint64_t{0};
    for (std::size_t t = r.begin(); t != r.end(); ++t) {
      const char* q = fb + 84 + 50 * t + 12;  // skip the facet normal
      for (int k = 0; k < 3; ++k) {
        const Vec3 x(lef(q + 12 * k), lef(q + 12 * k + 4), lef(q + 12 * k + 8));
        if (!(std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2])) && bad == ~std::uint64_t{0})
          bad = t;
        s.positions[3 * t + k] = x;
      }
    }
    std::uint64_t cur = first_bad.load();
    while (bad < cur && !first_bad.compare_exchange_weak(cur, bad)) {
    }
  });
  if (first_bad.load() != ~std::uint64_t{0})
    io::fail_byte(name, 84 + 50 * first_bad.load(), "non-finite coordinate in triangle " + std::to_string(first_bad.load()));
  io::resize_huge(s.indices, 3 * n);
  io::resize_huge(s.offsets, n + 1);
  for (std::size_t i = 0; i < 3 * n; ++i) s.indices[i] = static_cast<std::uint32_t>(i);
  for (std::size_t t = 0; t <= n; ++t) s.offsets[t] = static_cast<std::uint32_t>(3 * t);
  return s;
}

bool word_is(const char* b, const char* e, const char* w) {
  const std::size_t n = std::strlen(w);
  return static_cast<std::size_t>(e - b) == n && std::memcmp(b, w, n) == 0;
}

PolygonSoup parse_stl_ascii(const char* fb, const char* b, const char* e, const std::string& name) {
  PolygonSoup s;
  const char* p = b;
  std::uint32_t in_facet = 0;  // corners of the open facet
  bool open = false;
  const char* facet_at = nullptr;
  while (true) {
    p = io::skip_ws(p, e);
    if (p >= e) break;
    const char* we = io::token_end(p, e);
    if (word_is(p, we, "solid")) {
      p = io::skip_line(we, e);  // the name may contain anything
      continue;
    }
    if (word_is(p, we, "facet")) {
      if (open) io::fail_line(name, fb, p, "facet inside a facet (missing endfacet)");
      open = true;
      in_facet = 0;
      facet_at = p;
      // "normal nx ny nz" is not used (the builder's faces define it); skip
      // its tokens, not the line, since some writers put a facet on one line.
      p = io::skip_blank(we, e);
      const char* ne = io::token_end(p, e);
      if (word_is(p, ne, "normal")) {
        p = ne;
        for (int k = 0; k < 3; ++k) p = io::token_end(io::skip_ws(p, e), e);
      }
      continue;
    }
    if (word_is(p, we, "vertex")) {
      if (!open) io::fail_line(name, fb, p, "vertex outside a facet");
      const char* q = we;
      double x[3];
      for (double& xi : x) {
        q = io::skip_blank(q, e);
        const char* r = io::parse_double(q, e, xi);
        if (!r || (r < e && !io::is_ws(*r))) io::fail_line(name, fb, q, "non-numeric vertex coordinate");
        if (!std::isfinite(xi)) io::fail_line(name, fb, q, "non-finite vertex coordinate");
        q = r;
      }
      s.positions.emplace_back(x[0], x[1], x[2]);
      ++in_facet;
      p = q;
      continue;
    }
    if (word_is(p, we, "endfacet")) {
      if (!open) io::fail_line(name, fb, p, "endfacet without facet");
      open = false;
      const auto n = static_cast<std::uint32_t>(s.positions.size());
      for (std::uint32_t k = n - in_facet; k < n; ++k) s.indices.push_back(k);
      s.offsets.push_back(static_cast<std::uint32_t>(s.indices.size()));
      p = we;
      continue;
    }
    if (word_is(p, we, "outer") || word_is(p, we, "loop") || word_is(p, we, "endloop") ||
        word_is(p, we, "endsolid")) {
      p = word_is(p, we, "endsolid") ? io::skip_line(we, e) : we;
      continue;
    }
    io::fail_line(name, fb, p, "unexpected token in ASCII STL: '" +
                                   std::string(p, static_cast<std::size_t>(std::min<std::ptrdiff_t>(we - p, 40))) + "'");
  }
  if (open) io::fail_line(name, fb, facet_at, "truncated: facet without endfacet");
  if (s.no_faces() == 0) io::fail(name, "no faces");
  if (s.positions.size() >= PolygonSoup::kBadIndex) io::fail(name, "too many corners");
  return s;
}

}  // namespace

void weld_exact(PolygonSoup& soup) {
  const std::size_t n = soup.positions.size();
  if (n == 0) return;
  std::vector<Vec3>& p = soup.positions;
  for (Vec3& x : p) x += Vec3::Zero();  // -0 + 0 == +0: one representation of zero
  std::vector<std::uint32_t> order;
  io::resize_huge(order, n);
  std::iota(order.begin(), order.end(), 0u);
  // Total order (position, then corner index): the sorted sequence is unique,
  // whatever the thread count.
  auto before = [&](std::uint32_t a, std::uint32_t b) {
    const Vec3 &pa = p[a], &pb = p[b];
    if (pa[0] != pb[0]) return pa[0] < pb[0];
    if (pa[1] != pb[1]) return pa[1] < pb[1];
    if (pa[2] != pb[2]) return pa[2] < pb[2];
    return a < b;
  };
  detail::sort_range(order.begin(), order.end(), before);
  // rep[c]: first corner (smallest index) with c's position.
  std::vector<std::uint32_t> rep;
  io::resize_huge(rep, n);
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i + 1;
    while (j < n && p[order[j]] == p[order[i]]) ++j;
    for (std::size_t k = i; k < j; ++k) rep[order[k]] = order[i];
    i = j;
  }
  std::vector<std::uint32_t> id;
  io::resize_huge(id, n);
  std::vector<Vec3> welded;
  io::reserve_huge(welded, n);
  for (std::size_t c = 0; c < n; ++c) {
    if (rep[c] == c) {
      id[c] = static_cast<std::uint32_t>(welded.size());
      welded.push_back(p[c]);
    }
  }
  for (std::uint32_t& i : soup.indices)
    if (i < n) i = id[rep[i]];
  soup.positions = std::move(welded);
}

PolygonSoup parse_stl(std::string_view data, const std::string& name) {
  const char* const fb = data.data();
  const char* const e = fb + data.size();
  if (data.empty()) io::fail(name, "empty file");
  PolygonSoup s;
  const bool sized_binary = data.size() >= 84 && 84 + 50 * std::uint64_t{le32(fb + 80)} == data.size();
  const char* t = io::skip_ws(fb, e);
  const bool says_solid = e - t >= 5 && std::memcmp(t, "solid", 5) == 0 && (e - t == 5 || io::is_ws(t[5]));
  if (sized_binary || (!says_solid && data.size() >= 84)) {
    s = parse_stl_binary(fb, e, name);
  } else {
    const char* b = io::check_text(name, fb, e);
    s = parse_stl_ascii(fb, b, e, name);
  }
  weld_exact(s);
  return s;
}

PolygonSoup read_stl(const std::string& path) {
  const io::FileData f = io::read_whole_file(path);
  return parse_stl(std::string_view(f.data(), f.size()), path);
}

}  // namespace detail

void stl_save(const std::string& path, const Manifold& m, bool binary) {
  const detail::PolygonSoup s = detail::compact_soup(m);
  const std::size_t nf = s.no_faces();
  // Fan triangulation: face f gives deg - 2 triangles starting at tri[f].
  std::vector<std::uint64_t> tri(nf + 1, 0);
  for (std::size_t f = 0; f < nf; ++f) {
    const std::uint32_t d = s.offsets[f + 1] - s.offsets[f];
    tri[f + 1] = tri[f] + (d >= 3 ? d - 2 : 0);
  }
  const std::uint64_t nt = tri[nf];
  if (binary && nt > 0xffffffffull) throw IoError(path, "too many triangles for binary STL");
  auto corner = [&](std::size_t f, std::uint32_t k) -> const Vec3& { return s.positions[s.indices[s.offsets[f] + k]]; };
  auto normal = [](const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 n = (b - a).cross(c - a);
    const double l = n.norm();
    return l > 0 ? Vec3(n / l) : Vec3::Zero();
  };
  detail::io::write_file_atomic(path, [&](detail::io::FileSink& out) {
    if (binary) {
      std::string head(80, ' ');
      const char title[] = "binary STL written by hmesh";
      std::memcpy(head.data(), title, sizeof title - 1);
      out.write(head);
      std::uint32_t n32 = static_cast<std::uint32_t>(nt);
      if constexpr (std::endian::native == std::endian::big) n32 = __builtin_bswap32(n32);
      out.write(&n32, 4);
      std::unique_ptr<char[]> buf(new char[50 * nt + 1]);
      char* b = buf.get();
      detail::io::hint_huge_pages(b, 50 * nt + 1);
      auto putf = [](char* q, double d) {
        auto v = std::bit_cast<std::uint32_t>(static_cast<float>(d));
        if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap32(v);
        std::memcpy(q, &v, 4);
      };
      detail::for_range(std::size_t{nf}, 8192, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t f = r.begin(); f != r.end(); ++f) {
          const std::uint32_t d = s.offsets[f + 1] - s.offsets[f];
          for (std::uint32_t k = 1; k + 1 < d; ++k) {
            char* q = b + 50 * (tri[f] + k - 1);
            const Vec3 &a = corner(f, 0), &bb = corner(f, k), &c = corner(f, k + 1);
            const Vec3 n = normal(a, bb, c);
            const Vec3* v[4] = {&n, &a, &bb, &c};
            for (int j = 0; j < 4; ++j)
              for (int x = 0; x < 3; ++x) putf(q + 12 * j + 4 * x, (*v[j])[x]);
            q[48] = q[49] = 0;
          }
        }
      });
      out.write(b, 50 * nt);
      return;
    }
    out.write("solid hmesh\n");
    detail::io::write_formatted(out, nf, [&](std::size_t f, std::string& o) {
      const std::uint32_t d = s.offsets[f + 1] - s.offsets[f];
      auto put = [&](const Vec3& x) {
        detail::io::append_double(o, x[0]);
        o += ' ';
        detail::io::append_double(o, x[1]);
        o += ' ';
        detail::io::append_double(o, x[2]);
        o += '\n';
      };
      for (std::uint32_t k = 1; k + 1 < d; ++k) {
        const Vec3 &a = corner(f, 0), &bb = corner(f, k), &c = corner(f, k + 1);
        o += "facet normal ";
        put(normal(a, bb, c));
        o += "  outer loop\n";
        for (const Vec3* x : {&a, &bb, &c}) {
          o += "    vertex ";
          put(*x);
        }
        o += "  endloop\nendfacet\n";
      }
    });
    out.write("endsolid hmesh\n");
  });
}

}  // namespace hmesh
