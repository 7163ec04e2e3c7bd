// OFF (Geomview object file format), ASCII and binary.
//
// ASCII is read as whitespace-separated tokens with '#' comments, because real
// files spread a face over several lines (libigl's inspired_mesh_*.off). A
// vertex is 3 numbers, a face a degree and that many indices; whatever
// follows the last number of a record on its own line (normals, colours, a
// per-face colour) is skipped. Header: [ST][C][N][4]OFF, optionally followed
// by BINARY; the counts "V F [E]" may follow on the same or the next lines.
//
// Binary (pmp-library writes it, "OFF BINARY"): int32 V F E, then V records of
// float32 xyz (plus normal / colour / texture floats as the keyword says), then
// per face int32 degree and int32 indices. pmp writes little-endian and no
// per-face colour count; Geomview's spec says big-endian with a colour count
// after each face. We accept both byte orders (chosen by which one makes the
// counts fit the file) and both face layouts (the one that consumes exactly
// the file wins; pmp's is tried first).
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include <tbb/parallel_for.h>

#include "hmesh/io.h"
#include "io/io_util.h"
#include "io/readers.h"

namespace hmesh {
namespace detail {
namespace {

struct OffHeader {
  bool normals = false, colours = false, texcoords = false, four = false, binary = false;
};

std::uint32_t load_u32(const char* p, bool swap) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return swap ? __builtin_bswap32(v) : v;
}
float load_f32(const char* p, bool swap) {
  return std::bit_cast<float>(load_u32(p, swap));
}

PolygonSoup parse_off_binary(const std::string& name, const char* fb, const char* p,
                             const char* e, const OffHeader& h) {
  auto off = [&](const char* q) { return static_cast<std::uint64_t>(q - fb); };
  const auto remaining = static_cast<std::uint64_t>(e - p);
  if (remaining < 12) io::fail_byte(name, off(p), "truncated binary OFF header (counts missing)");
  const unsigned floats_per_vertex =
      (h.four ? 4 : 3) + (h.normals ? 3 : 0) + (h.colours ? 4 : 0) + (h.texcoords ? 2 : 0);
  const std::uint64_t vrec = 4ull * floats_per_vertex;
  // Byte order: the one whose counts fit the file (little-endian preferred).
  bool swap = false;
  std::uint64_t nv = 0, nf = 0;
  bool fits = false;
  for (bool s : {false, true}) {
    const auto v = static_cast<std::int32_t>(load_u32(p, s));
    const auto f = static_cast<std::int32_t>(load_u32(p + 4, s));
    if (v < 0 || f < 0) continue;
    if (static_cast<std::uint64_t>(v) * vrec + static_cast<std::uint64_t>(f) * 4 <= remaining - 12) {
      swap = s;
      nv = static_cast<std::uint64_t>(v);
      nf = static_cast<std::uint64_t>(f);
      fits = true;
      break;
    }
  }
  if (!fits)
    io::fail_byte(name, off(p),
                  "declared counts (" + std::to_string(static_cast<std::int32_t>(load_u32(p, false))) +
                      " vertices, " + std::to_string(static_cast<std::int32_t>(load_u32(p + 4, false))) +
                      " faces) cannot fit in " + std::to_string(e - fb) + " bytes");
  if (nv >= PolygonSoup::kBadIndex) io::fail_byte(name, off(p), "too many vertices");
  const char* q = p + 12;
  PolygonSoup s;
  io::resize_huge(s.positions, nv);
  std::uint64_t bad = ~std::uint64_t{0};
  for (std::uint64_t i = 0; i < nv; ++i, q += vrec) {
    const Vec3 x(load_f32(q, swap), load_f32(q + 4, swap), load_f32(q + 8, swap));
    if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2])) {
      bad = i;
      break;
    }
    s.positions[i] = x;
  }
  if (bad != ~std::uint64_t{0})
    io::fail_byte(name, off(p + 12 + bad * vrec), "non-finite coordinate at vertex " + std::to_string(bad));
  // Two face layouts: pmp's (no colour count) must end at the end of the
  // file; else Geomview's (colour count after each face); else pmp's with
  // trailing bytes; else the error of pmp's.
  struct Try {
    PolygonSoup faces;
    const char* end = nullptr;  // nullptr on failure
    std::string error;
    std::uint64_t error_offset = 0;
  };
  auto parse_faces = [&](bool colour_count) {
    Try t;
    t.faces.indices.reserve(std::min<std::uint64_t>(nf * 3, static_cast<std::uint64_t>(e - q) / 4));
    const char* r = q;
    for (std::uint64_t f = 0; f < nf; ++f) {
      if (e - r < 4) {
        t.error = "truncated at face " + std::to_string(f);
        t.error_offset = off(r);
        return t;
      }
      const auto d = static_cast<std::int32_t>(load_u32(r, swap));
      if (d < 0 || static_cast<std::uint64_t>(d) * 4 > static_cast<std::uint64_t>(e - r - 4)) {
        t.error = "face " + std::to_string(f) + " has degree " + std::to_string(d) +
                  (d < 0 ? "" : ", more than the file holds (truncated?)");
        t.error_offset = off(r);
        return t;
      }
      r += 4;
      for (std::int32_t k = 0; k < d; ++k, r += 4)
        t.faces.indices.push_back(io::to_index(static_cast<std::int32_t>(load_u32(r, swap))));
      if (t.faces.indices.size() >= PolygonSoup::kBadIndex) io::fail(name, "too many face corners");
      t.faces.offsets.push_back(static_cast<std::uint32_t>(t.faces.indices.size()));
      if (colour_count) {
        if (e - r < 4) {
          t.error = "truncated at the colour of face " + std::to_string(f);
          t.error_offset = off(r);
          return t;
        }
        const auto nc = static_cast<std::int32_t>(load_u32(r, swap));
        r += 4;
        if (nc < 0 || static_cast<std::uint64_t>(nc) * 4 > static_cast<std::uint64_t>(e - r)) {
          t.error = "bad colour count of face " + std::to_string(f);
          t.error_offset = off(r - 4);
          return t;
        }
        r += 4 * static_cast<std::size_t>(nc);
      }
    }
    t.end = r;
    return t;
  };
  auto take = [&](Try& t) {
    s.offsets = std::move(t.faces.offsets);
    s.indices = std::move(t.faces.indices);
    return std::move(s);
  };
  Try pmp = parse_faces(false);
  if (pmp.end && e - pmp.end < 4) return take(pmp);
  Try geomview = parse_faces(true);
  if (geomview.end) return take(geomview);
  if (pmp.end) return take(pmp);
  io::fail_byte(name, pmp.error_offset, pmp.error);
}

/// The common layout of big ASCII OFF files, parsed in parallel: after the
/// header, exactly one vertex per line, then one face per line, no blank or
/// comment lines in between. The body is cut into fixed 4 MiB chunks at line
/// starts; a parallel pass counts lines per chunk, so every chunk knows the
/// index of its first line and thus which of its lines are vertices or faces.
/// Each line is parsed by the same rules as the serial reader (3 numbers then
/// the rest of the line skipped; a degree and that many indices then the rest
/// skipped), so on success the result equals the serial one; anything else
/// (a record over several lines, a blank or comment line, a bad number)
/// returns false and the serial reader, which also words the errors, runs.
bool parse_off_lines_parallel(const char* p, const char* e, std::uint64_t nv, std::uint64_t nf,
                              PolygonSoup& s) {
  constexpr std::size_t kChunk = std::size_t{4} << 20;
  struct Chunk {
    const char* b;
    const char* e;
    std::uint64_t first_line = 0, lines = 0;
    std::vector<std::uint32_t> face_end, idx;
    bool ok = true;
  };
  std::vector<Chunk> chunks;
  for (const char* q = p; q < e;) {
    const char* r = (static_cast<std::size_t>(e - q) <= kChunk) ? e : io::skip_line(q + kChunk, e);
    Chunk c;
    c.b = q;
    c.e = r;
    chunks.push_back(std::move(c));
    q = r;
  }
  if (chunks.size() < 2) return false;
  detail::for_each_piece(chunks.size(), static_cast<std::size_t>(e - p), [&](std::size_t i) {
    Chunk& c = chunks[i];
    c.lines = static_cast<std::uint64_t>(std::count(c.b, c.e, '\n')) + (c.e[-1] != '\n' ? 1 : 0);
  });
  std::uint64_t line = 0;
  for (Chunk& c : chunks) {
    c.first_line = line;
    line += c.lines;
  }
  if (line < nv + nf) return false;
  io::resize_huge(s.positions, nv);
  detail::for_each_piece(chunks.size(), static_cast<std::size_t>(e - p), [&](std::size_t ci) {
    Chunk& c = chunks[ci];
    if (c.first_line >= nv + nf) return;
    const char* q = c.b;
    for (std::uint64_t l = c.first_line; q < c.e && l < nv + nf; ++l) {
      const char* le = static_cast<const char*>(std::memchr(q, '\n', static_cast<std::size_t>(c.e - q)));
      if (!le) le = c.e;
      auto number_end = [&](const char* r) { return r == le || io::is_blank(*r) || *r == '#'; };
      if (l < nv) {
        double x[3];
        for (double& xi : x) {
          q = io::skip_blank(q, le);
          const char* r = q < le ? io::parse_double(q, le, xi) : nullptr;
          if (!r || !number_end(r) || !std::isfinite(xi)) { c.ok = false; return; }
          q = r;
        }
        s.positions[l] = Vec3(x[0], x[1], x[2]);
      } else {
        q = io::skip_blank(q, le);
        std::int64_t d;
        const char* r = q < le ? io::parse_int(q, le, d) : nullptr;
        if (!r || !number_end(r) || d < 0 || d > (le - r) / 2 + 1) { c.ok = false; return; }
        q = r;
        for (std::int64_t k = 0; k < d; ++k) {
          q = io::skip_blank(q, le);
          std::int64_t v;
          r = q < le ? io::parse_int(q, le, v) : nullptr;
          if (!r || !number_end(r)) { c.ok = false; return; }
          c.idx.push_back(io::to_index(v));
          q = r;
        }
        c.face_end.push_back(static_cast<std::uint32_t>(c.idx.size()));
      }
      q = le < c.e ? le + 1 : c.e;
    }
  });
  std::uint64_t corners = 0, faces = 0;
  for (const Chunk& c : chunks) {
    if (!c.ok) return false;
    corners += c.idx.size();
    faces += c.face_end.size();
  }
  if (faces != nf || corners >= PolygonSoup::kBadIndex) return false;
  io::resize_huge(s.offsets, nf + 1);
  io::resize_huge(s.indices, corners);
  s.offsets[0] = 0;
  std::vector<std::uint64_t> fbase(chunks.size() + 1, 0), ibase(chunks.size() + 1, 0);
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    fbase[i + 1] = fbase[i] + chunks[i].face_end.size();
    ibase[i + 1] = ibase[i] + chunks[i].idx.size();
  }
  detail::for_each_piece(chunks.size(), static_cast<std::size_t>(e - p), [&](std::size_t i) {
    const Chunk& c = chunks[i];
    std::copy(c.idx.begin(), c.idx.end(), s.indices.begin() + static_cast<std::ptrdiff_t>(ibase[i]));
    const auto ib = static_cast<std::uint32_t>(ibase[i]);
    for (std::size_t f = 0; f < c.face_end.size(); ++f) s.offsets[fbase[i] + f + 1] = ib + c.face_end[f];
  });
  return true;
}

}  // namespace

PolygonSoup parse_off(std::string_view data, const std::string& name) {
  const char* const fb = data.data();
  const char* const e = fb + data.size();
  io::check_not_utf16(name, fb, e);
  const char* p = io::skip_ws_hash(fb, e);
  if (p == e) io::fail(name, "no vertices or faces (only whitespace or comments)");
  // Keyword.
  const char* kw = p;
  const char* kwe = io::token_end(p, e);
  std::string_view word(kw, static_cast<std::size_t>(kwe - kw));
  OffHeader h;
  {
    std::string_view w = word;
    if (w.size() < 3 || w.substr(w.size() - 3) != "OFF")
      io::fail_line(name, fb, kw, "not an OFF file (keyword '" + std::string(word.substr(0, 32)) + "')");
    w.remove_suffix(3);
    if (w.starts_with("ST")) { h.texcoords = true; w.remove_prefix(2); }
    if (w.starts_with("C")) { h.colours = true; w.remove_prefix(1); }
    if (w.starts_with("N")) { h.normals = true; w.remove_prefix(1); }
    if (w.starts_with("4")) { h.four = true; w.remove_prefix(1); }
    if (!w.empty())
      io::fail_line(name, fb, kw, "unsupported OFF variant '" + std::string(word.substr(0, 32)) + "'");
  }
  p = io::skip_blank(kwe, e);
  if (e - p >= 6 && std::memcmp(p, "BINARY", 6) == 0 && (e - p == 6 || io::is_ws(p[6]))) {
    h.binary = true;
    p = io::skip_blank(p + 6, e);
    if (p < e && *p == '\n') ++p;  // exactly one newline ends the header
    return parse_off_binary(name, fb, p, e, h);
  }
  if (const void* z = std::memchr(fb, '\0', data.size()))
    io::fail_line(name, fb, static_cast<const char*>(z), "NUL byte in a text file (binary or corrupt data)");

  // Counts: V F, and E only if it is on the same line as F.
  std::int64_t cnt[2];
  for (std::int64_t& c : cnt) {
    p = io::skip_ws_hash(p, e);
    if (p == e) io::fail_eof(name, fb, p, "truncated header: vertex and face counts missing");
    const char* r = io::parse_int(p, e, c);
    if (!r || (r < e && !io::is_ws(*r) && *r != '#'))
      io::fail_line(name, fb, p, "bad OFF counts (expected integers)");
    p = r;
  }
  p = io::skip_blank(p, e);
  if (p < e && *p != '\n' && *p != '#') {
    std::int64_t ne;
    const char* r = io::parse_int(p, e, ne);
    if (!r) io::fail_line(name, fb, p, "bad OFF edge count");
    p = r;
  }
  p = io::skip_line(p, e);
  const std::int64_t nv = cnt[0], nf = cnt[1];
  const auto body = static_cast<std::uint64_t>(e - p);
  // Each vertex needs >= 3 tokens of 2 bytes ("0 "), each face >= 1 token.
  if (nv < 0 || nf < 0 || static_cast<std::uint64_t>(nv) > body ||
      static_cast<std::uint64_t>(nf) > body ||
      static_cast<std::uint64_t>(nv) * 6 + static_cast<std::uint64_t>(nf) * 2 > body + 2)
    io::fail_line(name, fb, p, "declared counts (" + std::to_string(nv) + " vertices, " +
                                   std::to_string(nf) + " faces) cannot fit in " +
                                   std::to_string(data.size()) + " bytes");
  // "OFF 0 0 0" declares an empty mesh, which is loaded as such.
  PolygonSoup s;
  if (body > (std::uint64_t{8} << 20)) {
    if (parse_off_lines_parallel(p, e, static_cast<std::uint64_t>(nv), static_cast<std::uint64_t>(nf), s)) return s;
    s = PolygonSoup();
  }
  io::resize_huge(s.positions, static_cast<std::size_t>(nv));
  for (std::int64_t i = 0; i < nv; ++i) {
    double x[3];
    for (double& xi : x) {
      p = io::skip_ws_hash(p, e);
      if (p == e) io::fail_eof(name, fb, p, "truncated vertex list at vertex " + std::to_string(i));
      const char* r = io::parse_double(p, e, xi);
      if (!r || (r < e && !io::is_ws(*r) && *r != '#'))
        io::fail_line(name, fb, p, "non-numeric coordinate at vertex " + std::to_string(i));
      if (!std::isfinite(xi))
        io::fail_line(name, fb, p, "non-finite coordinate at vertex " + std::to_string(i));
      p = r;
    }
    s.positions[static_cast<std::size_t>(i)] = Vec3(x[0], x[1], x[2]);
    p = io::skip_line(p, e);  // normals, colours, w on the same line
  }
  io::reserve_huge(s.offsets, static_cast<std::size_t>(nf) + 1);
  io::reserve_huge(s.indices, std::min<std::uint64_t>(static_cast<std::uint64_t>(nf) * 3, body / 2));
  for (std::int64_t f = 0; f < nf; ++f) {
    p = io::skip_ws_hash(p, e);
    if (p == e) io::fail_eof(name, fb, p, "truncated face list at face " + std::to_string(f));
    std::int64_t d;
    const char* r = io::parse_int(p, e, d);
    if (!r || (r < e && !io::is_ws(*r) && *r != '#'))
      io::fail_line(name, fb, p, "bad degree of face " + std::to_string(f));
    if (d < 0 || static_cast<std::uint64_t>(d) > static_cast<std::uint64_t>(e - r) / 2 + 1)
      io::fail_line(name, fb, p, "face " + std::to_string(f) + " has degree " + std::to_string(d) +
                                     (d < 0 ? "" : ", more indices than the file holds"));
    p = r;
    for (std::int64_t k = 0; k < d; ++k) {
      p = io::skip_ws_hash(p, e);
      if (p == e) io::fail_eof(name, fb, p, "truncated face " + std::to_string(f));
      std::int64_t v;
      r = io::parse_int(p, e, v);
      if (!r || (r < e && !io::is_ws(*r) && *r != '#'))
        io::fail_line(name, fb, p, "bad index in face " + std::to_string(f));
      s.indices.push_back(io::to_index(v));
      p = r;
    }
    if (s.indices.size() >= PolygonSoup::kBadIndex) io::fail(name, "too many face corners");
    s.offsets.push_back(static_cast<std::uint32_t>(s.indices.size()));
    p = io::skip_line(p, e);  // a per-face colour on the line of the last index
  }
  return s;
}

PolygonSoup read_off(const std::string& path) {
  const io::FileData f = io::read_whole_file(path);
  return parse_off(std::string_view(f.data(), f.size()), path);
}

}  // namespace detail

void off_save(const std::string& path, const Manifold& m) {
  const detail::PolygonSoup s = detail::compact_soup(m);
  detail::io::write_file_atomic(path, [&](detail::io::FileSink& out) {
    std::string head = "OFF\n";
    detail::io::append_uint(head, s.positions.size());
    head += ' ';
    detail::io::append_uint(head, s.no_faces());
    head += " 0\n";
    out.write(head);
    detail::io::write_formatted(out, s.positions.size(), [&](std::size_t i, std::string& o) {
      const Vec3& p = s.positions[i];
      detail::io::append_xyz(o, "", p[0], p[1], p[2]);
    });
    detail::io::write_formatted(out, s.no_faces(), [&](std::size_t f, std::string& o) {
      detail::io::append_face(o, 0, s.indices.data() + s.offsets[f], s.offsets[f + 1] - s.offsets[f], 0);
    });
  });
}

}  // namespace hmesh
