// X3D (XML encoding): IndexedFaceSet (coordIndex, faces separated by -1, the
// last one may lack it) and IndexedTriangleSet (index, triples), each with a
// Coordinate node (point). The Coordinate may be a child of the face set (the
// standard) or precede it as a sibling (what GEL writes); DEF/USE of a
// Coordinate is followed. Several face sets are appended. Numbers may be
// separated by whitespace and commas; attributes may come in any order and use
// either quote. This is a tag scanner, not a full XML parser: comments,
// processing instructions and DOCTYPE are skipped; entities are not expanded.
#include <cmath>
#include <cstring>
#include <map>

#include "hmesh/io.h"
#include "io/io_util.h"
#include "io/readers.h"

namespace hmesh {
namespace detail {
namespace {

struct Coord {
  const char* tag = nullptr;
  std::vector<double> xyz;
  bool used = false;
  std::uint32_t base = 0;
};

struct FaceSet {
  const char* tag = nullptr;
  const char* close = nullptr;  // position of its closing tag (or its own end if self-closing)
  bool triangles = false;
  std::vector<std::int64_t> index;
  int coord = -1;  // index into coords
  std::string use;  // Coordinate USE name found inside
};

inline bool name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == ':' ||
         c == '-' || c == '.';
}

const char* find(const char* p, const char* e, std::string_view what) {
  if (static_cast<std::size_t>(e - p) < what.size()) return nullptr;
  const void* r = memmem(p, static_cast<std::size_t>(e - p), what.data(), what.size());
  return static_cast<const char*>(r);
}

class X3dReader {
 public:
  X3dReader(std::string_view data, const std::string& name)
      : name_(name), fb_(data.data()), e_(data.data() + data.size()) {}

  PolygonSoup run() {
    const char* p = io::check_text(name_, fb_, e_);
    std::map<std::string, int, std::less<>> defs;
    std::vector<int> open_sets;  // face sets whose closing tag is pending
    while (p < e_) {
      const char* lt = static_cast<const char*>(std::memchr(p, '<', static_cast<std::size_t>(e_ - p)));
      if (!lt) break;
      p = lt + 1;
      if (e_ - p >= 3 && std::memcmp(p, "!--", 3) == 0) {
        const char* c = find(p + 3, e_, "-->");
        if (!c) io::fail_line(name_, fb_, lt, "truncated: comment not closed");
        p = c + 3;
        continue;
      }
      if (p < e_ && (*p == '?' || *p == '!')) {
        const char* c = find(p, e_, ">");
        if (!c) io::fail_line(name_, fb_, lt, "truncated: markup not closed");
        p = c + 1;
        continue;
      }
      const bool closing = p < e_ && *p == '/';
      if (closing) ++p;
      const char* nb = p;
      while (p < e_ && name_char(*p)) ++p;
      const std::string_view tag(nb, static_cast<std::size_t>(p - nb));
      if (closing) {
        if ((tag == "IndexedFaceSet" || tag == "IndexedTriangleSet") && !open_sets.empty()) {
          sets_[open_sets.back()].close = lt;
          open_sets.pop_back();
        }
        const char* c = find(p, e_, ">");
        if (!c) io::fail_line(name_, fb_, lt, "truncated: closing tag not closed");
        p = c + 1;
        continue;
      }
      // Attributes.
      const bool want_coord = tag == "Coordinate";
      const bool want_ifs = tag == "IndexedFaceSet", want_its = tag == "IndexedTriangleSet";
      Coord coord;
      FaceSet set;
      std::string def, use;
      bool self_closing = false;
      for (;;) {
        p = io::skip_ws(p, e_);
        if (p >= e_) io::fail_line(name_, fb_, lt, "truncated: tag <" + std::string(tag.substr(0, 40)) + "> not closed");
        if (*p == '>') { ++p; break; }
        if (*p == '/') {
          if (e_ - p >= 2 && p[1] == '>') { self_closing = true; p += 2; break; }
          ++p;
          continue;
        }
        const char* ab = p;
        while (p < e_ && name_char(*p)) ++p;
        const std::string_view attr(ab, static_cast<std::size_t>(p - ab));
        if (attr.empty()) { ++p; continue; }  // stray character: tolerate
        p = io::skip_ws(p, e_);
        if (p >= e_ || *p != '=') continue;  // attribute without a value
        p = io::skip_ws(p + 1, e_);
        if (p >= e_) io::fail_line(name_, fb_, ab, "truncated: attribute '" + std::string(attr) + "' has no value");
        const char q = *p;
        if (q != '"' && q != '\'') io::fail_line(name_, fb_, p, "attribute value without quotes");
        const char* vb = p + 1;
        const char* ve = static_cast<const char*>(std::memchr(vb, q, static_cast<std::size_t>(e_ - vb)));
        if (!ve)
          io::fail_line(name_, fb_, ab, "truncated: value of attribute '" + std::string(attr) + "' is not closed");
        p = ve + 1;
        if (want_coord && attr == "point") {
          numbers(vb, ve, coord.xyz);
        } else if ((want_ifs && attr == "coordIndex") || (want_its && attr == "index")) {
          integers(vb, ve, set.index);
        } else if (want_coord && attr == "DEF") {
          def.assign(vb, ve);
        } else if (want_coord && attr == "USE") {
          use.assign(vb, ve);
        }
      }
      if (want_coord) {
        int id;
        if (!use.empty()) {
          const auto it = defs.find(use);
          if (it == defs.end()) io::fail_line(name_, fb_, lt, "Coordinate USE='" + use + "' names no DEF");
          id = it->second;
        } else {
          if (coord.xyz.size() % 3 != 0)
            io::fail_line(name_, fb_, lt, "Coordinate point has " + std::to_string(coord.xyz.size()) +
                                              " numbers, not a multiple of 3");
          coord.tag = lt;
          id = static_cast<int>(coords_.size());
          coords_.push_back(std::move(coord));
          if (!def.empty()) defs.emplace(def, id);
        }
        // A Coordinate inside an open face set belongs to it.
        if (!open_sets.empty() && sets_[open_sets.back()].coord < 0) sets_[open_sets.back()].coord = id;
        last_coord_ = id;
      } else if (want_ifs || want_its) {
        set.tag = lt;
        set.triangles = want_its;
        // The Coordinate seen most recently before it, unless one follows inside.
        pending_before_.push_back(last_coord_);
        sets_.push_back(std::move(set));
        if (self_closing) sets_.back().close = p;
        else open_sets.push_back(static_cast<int>(sets_.size() - 1));
      }
    }
    if (sets_.empty()) {
      if (coords_.empty()) io::fail(name_, "no IndexedFaceSet or IndexedTriangleSet");
      io::fail_line(name_, fb_, coords_[0].tag, "Coordinate without an IndexedFaceSet or IndexedTriangleSet");
    }
    if (!open_sets.empty())
      io::fail_line(name_, fb_, sets_[open_sets.back()].tag, "truncated: face set element not closed");
    return assemble();
  }

 private:
  void numbers(const char* p, const char* e, std::vector<double>& out) {
    for (;;) {
      while (p < e && (io::is_ws(*p) || *p == ',')) ++p;
      if (p >= e) return;
      double v;
      const char* r = io::parse_double(p, e, v);
      if (!r || (r < e && !io::is_ws(*r) && *r != ','))
        io::fail_line(name_, fb_, p, "non-numeric value in Coordinate point");
      if (!std::isfinite(v)) io::fail_line(name_, fb_, p, "non-finite coordinate");
      out.push_back(v);
      p = r;
    }
  }
  void integers(const char* p, const char* e, std::vector<std::int64_t>& out) {
    for (;;) {
      while (p < e && (io::is_ws(*p) || *p == ',')) ++p;
      if (p >= e) return;
      std::int64_t v;
      const char* r = io::parse_int(p, e, v);
      if (!r || (r < e && !io::is_ws(*r) && *r != ','))
        io::fail_line(name_, fb_, p, "non-integer value in a face index list");
      out.push_back(v);
      p = r;
    }
  }

  PolygonSoup assemble() {
    PolygonSoup s;
    for (std::size_t i = 0; i < sets_.size(); ++i) {
      FaceSet& f = sets_[i];
      if (f.coord < 0) f.coord = pending_before_[i];
      if (f.coord < 0)
        io::fail_line(name_, fb_, f.tag,
                      std::string(f.triangles ? "IndexedTriangleSet" : "IndexedFaceSet") +
                          " without a Coordinate node");
      Coord& c = coords_[f.coord];
      if (!c.used) {
        c.used = true;
        c.base = static_cast<std::uint32_t>(s.positions.size());
        for (std::size_t k = 0; k + 2 < c.xyz.size(); k += 3) s.positions.emplace_back(c.xyz[k], c.xyz[k + 1], c.xyz[k + 2]);
        if (s.positions.size() >= PolygonSoup::kBadIndex) io::fail(name_, "too many vertices");
      }
      const std::int64_t np = static_cast<std::int64_t>(c.xyz.size() / 3);
      auto map = [&](std::int64_t v) {
        return (v < 0 || v >= np) ? PolygonSoup::kBadIndex : c.base + static_cast<std::uint32_t>(v);
      };
      if (f.triangles) {
        if (f.index.size() % 3 != 0)
          io::fail_line(name_, fb_, f.tag, "IndexedTriangleSet index has " + std::to_string(f.index.size()) +
                                               " entries, not a multiple of 3");
        for (std::size_t k = 0; k < f.index.size(); k += 3)
          s.add_face({map(f.index[k]), map(f.index[k + 1]), map(f.index[k + 2])});
      } else {
        std::size_t n = 0;
        for (const std::int64_t v : f.index) {
          if (v == -1) {
            s.offsets.push_back(static_cast<std::uint32_t>(s.indices.size()));
            n = 0;
            continue;
          }
          s.indices.push_back(map(v));
          ++n;
        }
        if (n > 0) s.offsets.push_back(static_cast<std::uint32_t>(s.indices.size()));
      }
      if (s.indices.size() >= PolygonSoup::kBadIndex) io::fail(name_, "too many face corners");
    }
    // A face set with a Coordinate, both empty, declares an empty mesh.
    return s;
  }

  const std::string& name_;
  const char* fb_;
  const char* e_;
  std::vector<Coord> coords_;
  std::vector<FaceSet> sets_;
  std::vector<int> pending_before_;
  int last_coord_ = -1;
};

}  // namespace

PolygonSoup parse_x3d(std::string_view data, const std::string& name) { return X3dReader(data, name).run(); }

PolygonSoup read_x3d(const std::string& path) {
  const io::FileData f = io::read_whole_file(path);
  return parse_x3d(std::string_view(f.data(), f.size()), path);
}

}  // namespace detail

void x3d_save(const std::string& path, const Manifold& m) {
  const detail::PolygonSoup s = detail::compact_soup(m);
  detail::io::write_file_atomic(path, [&](detail::io::FileSink& out) {
    out.write(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        "<!DOCTYPE X3D PUBLIC \"ISO//Web3D//DTD X3D 3.3//EN\" \"http://www.web3d.org/specifications/x3d-3.3.dtd\">\n"
        "<X3D profile=\"Interchange\" version=\"3.3\">\n<Scene>\n<Shape>\n"
        "<IndexedFaceSet solid=\"false\" coordIndex=\"\n");
    detail::io::write_formatted(out, s.no_faces(), [&](std::size_t f, std::string& o) {
      for (std::uint32_t k = s.offsets[f]; k < s.offsets[f + 1]; ++k) {
        detail::io::append_uint(o, s.indices[k]);
        o += ' ';
      }
      o += "-1\n";
    });
    out.write("\">\n<Coordinate point=\"\n");
    detail::io::write_formatted(out, s.positions.size(), [&](std::size_t i, std::string& o) {
      const Vec3& p = s.positions[i];
      detail::io::append_double(o, p[0]);
      o += ' ';
      detail::io::append_double(o, p[1]);
      o += ' ';
      detail::io::append_double(o, p[2]);
      o += '\n';
    });
    out.write("\"/>\n</IndexedFaceSet>\n</Shape>\n</Scene>\n</X3D>\n");
  });
}

}  // namespace hmesh
