// Wavefront OBJ: `v` and `f` lines; everything else (vt, vn, vc, o, g, s,
// usemtl, mtllib, l, comments) is skipped. Parsed in parallel: the buffer is
// cut at line starts into chunks of fixed size (independent of the thread
// count), each chunk is parsed into its own arrays, and the arrays are joined
// in chunk order. Relative (negative) indices are stored against the chunk's
// local vertex count and fixed once every chunk's vertex offset is known.
#include <algorithm>
#include <cmath>
#include <numeric>

#include <tbb/parallel_for.h>

#include "hmesh/io.h"
#include "io/io_util.h"
#include "io/readers.h"

namespace hmesh {
namespace detail {
namespace {

using io::is_blank;
using io::is_ws;
using io::skip_blank;
using io::skip_line;

struct ObjChunk {
  const char* begin = nullptr;
  const char* end = nullptr;
  std::vector<Vec3> pos;
  std::vector<std::uint32_t> face_end;  // local running corner count after each face
  std::vector<std::uint32_t> idx;
  /// (slot in idx, local vertex count + relative index) for negative indices.
  std::vector<std::pair<std::uint32_t, std::int64_t>> rel;
  const char* err_pos = nullptr;
  const char* err = nullptr;
};

/// End of a keyword: blank, newline, comment or end of data.
inline bool kw_end(const char* q, const char* e) { return q == e || is_ws(*q) || *q == '#'; }

void parse_chunk(ObjChunk& c) {
  const char* p = c.begin;
  const char* const e = c.end;
  // Generous estimates (a vertex line is rarely under 16 bytes, a corner under
  // 4, a face line under 12), so vectors seldom grow; untouched reserved
  // pages cost nothing, and the total stays within ~3x the chunk.
  const auto bytes = static_cast<std::size_t>(e - p);
  io::reserve_huge(c.pos, bytes / 16 + 1);
  io::reserve_huge(c.idx, bytes / 4 + 1);
  io::reserve_huge(c.face_end, bytes / 12 + 1);
  auto error = [&](const char* where, const char* why) {
    c.err_pos = where;
    c.err = why;
  };
  while (p < e) {
    p = skip_blank(p, e);
    if (p >= e) break;
    const char k = *p;
    if (k == 'v' && kw_end(p + 1, e)) {
      const char* q = p + 1;
      double x[3];
      for (double& xi : x) {
        q = skip_blank(q, e);
        if (q == e || *q == '\n' || *q == '#')
          return error(p, "vertex line with fewer than 3 coordinates");
        const char* r = io::parse_double(q, e, xi);
        if (!r || !kw_end(r, e)) return error(q, "non-numeric vertex coordinate");
        if (!std::isfinite(xi)) return error(q, "non-finite vertex coordinate");
        q = r;
      }
      c.pos.emplace_back(x[0], x[1], x[2]);
      p = skip_line(q, e);  // w or colours may follow
    } else if (k == 'f' && kw_end(p + 1, e)) {
      const char* q = p + 1;
      for (;;) {
        q = skip_blank(q, e);
        if (q == e || *q == '\n' || *q == '#') break;
        std::int64_t v;
        const char* r = io::parse_int(q, e, v);
        if (!r) return error(q, "bad face index (expected an integer)");
        if (r < e && *r == '/') {  // v/vt/vn, v//vn, v/vt: only v is used
          while (r < e && (*r == '/' || *r == '-' || *r == '+' || (*r >= '0' && *r <= '9'))) ++r;
        }
        if (!kw_end(r, e)) return error(q, "bad face index (expected an integer)");
        if (c.idx.size() >= 0xfffffff0u) return error(q, "too many face corners");
        if (v > 0) {
          c.idx.push_back(io::to_index(v - 1));
        } else if (v < 0 && v > std::numeric_limits<std::int64_t>::min()) {
          c.rel.emplace_back(static_cast<std::uint32_t>(c.idx.size()),
                             static_cast<std::int64_t>(c.pos.size()) + v);
          c.idx.push_back(PolygonSoup::kBadIndex);
        } else {
          c.idx.push_back(PolygonSoup::kBadIndex);  // 0 (OBJ is 1-based) or absurd
        }
        q = r;
      }
      // Faces with fewer than 3 corners go to the builder as they are: it
      // drops and counts them.
      c.face_end.push_back(static_cast<std::uint32_t>(c.idx.size()));
      p = skip_line(q, e);
    } else {
      p = skip_line(p, e);
    }
  }
}

}  // namespace

PolygonSoup parse_obj(std::string_view data, const std::string& name) {
  const char* const file_begin = data.data();
  const char* const e = data.data() + data.size();
  const char* const b = io::check_text(name, file_begin, e);

  // Chunks of ~4 MiB cut after a newline; the cut points depend only on the data.
  constexpr std::size_t kChunk = std::size_t{4} << 20;
  std::vector<ObjChunk> chunks;
  for (const char* p = b; p < e;) {
    const char* q = (static_cast<std::size_t>(e - p) <= kChunk) ? e : io::skip_line(p + kChunk, e);
    ObjChunk c;
    c.begin = p;
    c.end = q;
    chunks.push_back(std::move(c));
    p = q;
  }
  detail::for_each_piece(chunks.size(), static_cast<std::size_t>(e - b), [&](std::size_t i) { parse_chunk(chunks[i]); });
  for (const ObjChunk& c : chunks)
    if (c.err) io::fail_line(name, file_begin, c.err_pos, c.err);

  // Offsets of each chunk in the joined arrays.
  const std::size_t n = chunks.size();
  std::vector<std::size_t> vbase(n + 1, 0), fbase(n + 1, 0), ibase(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    vbase[i + 1] = vbase[i] + chunks[i].pos.size();
    fbase[i + 1] = fbase[i] + chunks[i].face_end.size();
    ibase[i + 1] = ibase[i] + chunks[i].idx.size();
  }
  if (vbase[n] >= PolygonSoup::kBadIndex || ibase[n] >= PolygonSoup::kBadIndex)
    io::fail(name, "too many vertices or face corners (more than 2^32 - 2)");
  if (vbase[n] == 0 && fbase[n] == 0) io::fail(name, "no vertices or faces");

  PolygonSoup s;
  io::resize_huge(s.positions, vbase[n]);
  io::resize_huge(s.offsets, fbase[n] + 1);
  io::resize_huge(s.indices, ibase[n]);
  s.offsets[0] = 0;
  detail::for_each_piece(n, static_cast<std::size_t>(e - b), [&](std::size_t i) {
    ObjChunk& c = chunks[i];
    std::copy(c.pos.begin(), c.pos.end(), s.positions.begin() + static_cast<std::ptrdiff_t>(vbase[i]));
    std::copy(c.idx.begin(), c.idx.end(), s.indices.begin() + static_cast<std::ptrdiff_t>(ibase[i]));
    for (const auto& [slot, local] : c.rel) {
      const std::int64_t abs = static_cast<std::int64_t>(vbase[i]) + local;
      s.indices[ibase[i] + slot] = io::to_index(abs);
    }
    const auto ib = static_cast<std::uint32_t>(ibase[i]);
    for (std::size_t f = 0; f < c.face_end.size(); ++f) s.offsets[fbase[i] + f + 1] = ib + c.face_end[f];
    // Free chunk memory as soon as it is copied.
    std::vector<Vec3>().swap(c.pos);
    std::vector<std::uint32_t>().swap(c.idx);
    std::vector<std::uint32_t>().swap(c.face_end);
  });
  return s;
}

PolygonSoup read_obj(const std::string& path) {
  const io::FileData f = io::read_whole_file(path);
  return parse_obj(std::string_view(f.data(), f.size()), path);
}

}  // namespace detail

void obj_save(const std::string& path, const Manifold& m) {
  const detail::PolygonSoup s = detail::compact_soup(m);
  detail::io::write_file_atomic(path, [&](detail::io::FileSink& out) {
    out.write("# written by hmesh\n");
    detail::io::write_formatted(out, s.positions.size(), [&](std::size_t i, std::string& o) {
      const Vec3& p = s.positions[i];
      detail::io::append_xyz(o, "v ", p[0], p[1], p[2]);
    });
    detail::io::write_formatted(out, s.no_faces(), [&](std::size_t f, std::string& o) {
      detail::io::append_face(o, 'f', s.indices.data() + s.offsets[f], s.offsets[f + 1] - s.offsets[f], 1);
    });
  });
}

}  // namespace hmesh
