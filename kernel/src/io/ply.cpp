// PLY (Stanford polygon file format): ASCII, binary little- and big-endian.
//
// The header is parsed into elements and properties of any scalar type
// (char/uchar/short/ushort/int/uint/float/double and the int8..float64 names),
// in any order. Only the first `vertex` element (x, y, z) and the first `face`
// element (list `vertex_indices` or `vertex_index`) are used; every other
// element and property, list-valued ones included, is skipped by its layout.
//
// Declared counts are checked against the bytes that remain before anything
// is reserved: a binary record has a fixed minimum size, an ASCII scalar needs
// at least 2 bytes ("0 "). Binary vertex records without lists are decoded by
// a parallel loop over a precomputed record layout; a face element whose lists
// are all triangles (checked by a parallel strided scan) likewise. Everything
// else goes through a bounds-checked serial path.
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "hmesh/io.h"
#include "io/io_util.h"
#include "io/readers.h"

namespace hmesh {
namespace detail {
namespace {

enum class PType : std::uint8_t { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

std::size_t type_size(PType t) {
  switch (t) {
    case PType::kI8: case PType::kU8: return 1;
    case PType::kI16: case PType::kU16: return 2;
    case PType::kI32: case PType::kU32: case PType::kF32: return 4;
    case PType::kF64: return 8;
  }
  return 1;
}

bool parse_type(std::string_view s, PType& t) {
  struct Name { const char* n; PType t; };
  static constexpr Name names[] = {
      {"char", PType::kI8},    {"int8", PType::kI8},     {"uchar", PType::kU8},   {"uint8", PType::kU8},
      {"short", PType::kI16},  {"int16", PType::kI16},   {"ushort", PType::kU16}, {"uint16", PType::kU16},
      {"int", PType::kI32},    {"int32", PType::kI32},   {"uint", PType::kU32},   {"uint32", PType::kU32},
      {"float", PType::kF32},  {"float32", PType::kF32}, {"double", PType::kF64}, {"float64", PType::kF64}};
  for (const Name& n : names)
    if (s == n.n) {
      t = n.t;
      return true;
    }
  return false;
}

template <class V>
V load(const char* p, bool swap) {
  if constexpr (sizeof(V) == 1) {
    V v;
    std::memcpy(&v, p, 1);
    return v;
  } else {
    using U = std::conditional_t<sizeof(V) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(V) == 4, std::uint32_t, std::uint64_t>>;
    U u;
    std::memcpy(&u, p, sizeof u);
    if (swap) {
      if constexpr (sizeof(V) == 2) u = __builtin_bswap16(u);
      else if constexpr (sizeof(V) == 4) u = __builtin_bswap32(u);
      else u = __builtin_bswap64(u);
    }
    return std::bit_cast<V>(u);
  }
}

double get_double(const char* p, PType t, bool swap) {
  switch (t) {
    case PType::kI8: return load<std::int8_t>(p, swap);
    case PType::kU8: return load<std::uint8_t>(p, swap);
    case PType::kI16: return load<std::int16_t>(p, swap);
    case PType::kU16: return load<std::uint16_t>(p, swap);
    case PType::kI32: return load<std::int32_t>(p, swap);
    case PType::kU32: return load<std::uint32_t>(p, swap);
    case PType::kF32: return load<float>(p, swap);
    case PType::kF64: return load<double>(p, swap);
  }
  return 0;
}

/// Integer value; floats are truncated, non-finite or huge ones give -1.
std::int64_t get_int(const char* p, PType t, bool swap) {
  switch (t) {
    case PType::kI8: return load<std::int8_t>(p, swap);
    case PType::kU8: return load<std::uint8_t>(p, swap);
    case PType::kI16: return load<std::int16_t>(p, swap);
    case PType::kU16: return load<std::uint16_t>(p, swap);
    case PType::kI32: return load<std::int32_t>(p, swap);
    case PType::kU32: return load<std::uint32_t>(p, swap);
    case PType::kF32:
    case PType::kF64: {
      const double d = get_double(p, t, swap);
      return (std::isfinite(d) && std::fabs(d) < 9e18) ? static_cast<std::int64_t>(d) : -1;
    }
  }
  return -1;
}

struct Prop {
  std::string name;
  PType type = PType::kU8;
  bool list = false;
  PType count_type = PType::kU8;
};

struct Elem {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Prop> props;
  const char* line = nullptr;  // header line, for messages
  bool has_list() const {
    for (const Prop& p : props)
      if (p.list) return true;
    return false;
  }
  int find(std::string_view n) const {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == n) return static_cast<int>(i);
    return -1;
  }
};

enum class Format { kAscii, kLittle, kBig };

/// Split one header line into words (at most 8 kept).
struct Words {
  std::string_view w[8];
  int n = 0;
};
Words split_words(const char* p, const char* e) {
  Words r;
  for (;;) {
    p = io::skip_blank(p, e);
    if (p >= e) break;
    const char* q = p;
    while (q < e && !io::is_blank(*q)) ++q;
    if (r.n < 8) r.w[r.n] = std::string_view(p, static_cast<std::size_t>(q - p));
    ++r.n;
    p = q;
  }
  return r;
}

class PlyReader {
 public:
  PlyReader(std::string_view data, const std::string& name)
      : name_(name), fb_(data.data()), e_(data.data() + data.size()) {}

  PolygonSoup run() {
    io::check_not_utf16(name_, fb_, e_);
    parse_header();
    const char* p = body_;
    if (format_ == Format::kAscii) {
      if (const void* z = std::memchr(p, '\0', static_cast<std::size_t>(e_ - p)))
        io::fail_line(name_, fb_, static_cast<const char*>(z), "NUL byte in an ASCII PLY body");
      check_ascii_counts();
    } else {
      check_binary_counts();
    }
    bool seen_vertex = false, seen_face = false;
    for (const Elem& el : elems_) {
      const bool is_vertex = !seen_vertex && el.name == "vertex";
      const bool is_face = !seen_face && el.name == "face";
      seen_vertex |= is_vertex;
      seen_face |= is_face;
      if (format_ == Format::kAscii)
        p = ascii_element(el, p, is_vertex, is_face);
      else
        p = binary_element(el, p, is_vertex, is_face);
    }
    // Structural errors come first; a non-finite coordinate is reported last.
    if (bad_vertex_ != kNone) {
      if (format_ == Format::kAscii)
        io::fail_line(name_, fb_, bad_pos_, "non-finite coordinate at vertex " + std::to_string(bad_vertex_));
      io::fail_byte(name_, static_cast<std::uint64_t>(bad_pos_ - fb_),
                    "non-finite coordinate at vertex " + std::to_string(bad_vertex_));
    }
    // An explicit "element vertex 0" declares an empty mesh; no vertex element is an error.
    if (!seen_vertex) io::fail(name_, "no vertex element in the header");
    return std::move(soup_);
  }

 private:
  // ------------------------------------------------------------- header
  void parse_header() {
    if (e_ - fb_ < 3 || std::memcmp(fb_, "ply", 3) != 0 ||
        !(e_ - fb_ == 3 || fb_[3] == '\n' || fb_[3] == '\r'))
      io::fail_line(name_, fb_, fb_, "not a PLY file (no 'ply' magic on the first line)");
    // Find the end_header line first, so a missing one is reported as such.
    const char* end_line = nullptr;
    for (const char* p = io::skip_line(fb_, e_); p < e_; p = io::skip_line(p, e_)) {
      if (e_ - p >= 10 && std::memcmp(p, "end_header", 10) == 0 &&
          (e_ - p == 10 || p[10] == '\n' || p[10] == '\r' || io::is_blank(p[10]))) {
        end_line = p;
        break;
      }
    }
    if (!end_line)
      io::fail(name_, "truncated or malformed header: no end_header line");
    body_ = io::skip_line(end_line, e_);
    if (const void* z = std::memchr(fb_, '\0', static_cast<std::size_t>(end_line - fb_)))
      io::fail_line(name_, fb_, static_cast<const char*>(z), "NUL byte in the PLY header");
    bool have_format = false;
    for (const char* p = io::skip_line(fb_, e_); p < end_line;) {
      const char* le = p;
      while (le < end_line && *le != '\n') ++le;
      const Words w = split_words(p, le);
      const char* line = p;
      p = io::skip_line(p, e_);
      if (w.n == 0 || w.w[0] == "comment" || w.w[0] == "obj_info") continue;
      if (w.w[0] == "format") {
        if (w.n < 2) io::fail_line(name_, fb_, line, "bad format line");
        if (w.w[1] == "ascii") format_ = Format::kAscii;
        else if (w.w[1] == "binary_little_endian") format_ = Format::kLittle;
        else if (w.w[1] == "binary_big_endian") format_ = Format::kBig;
        else io::fail_line(name_, fb_, line, "unknown PLY format '" + std::string(w.w[1].substr(0, 40)) + "'");
        have_format = true;
      } else if (w.w[0] == "element") {
        if (w.n < 3) io::fail_line(name_, fb_, line, "bad element line");
        std::int64_t c;
        const char* ce = w.w[2].data() + w.w[2].size();
        const char* r = io::parse_int(w.w[2].data(), ce, c);
        if (!r || r != ce) io::fail_line(name_, fb_, line, "bad count for element '" + std::string(w.w[1]) + "'");
        if (c < 0)
          io::fail_line(name_, fb_, line, "negative count for element '" + std::string(w.w[1]) + "'");
        Elem el;
        el.name = std::string(w.w[1]);
        el.count = static_cast<std::uint64_t>(c);
        el.line = line;
        elems_.push_back(std::move(el));
      } else if (w.w[0] == "property") {
        if (elems_.empty()) io::fail_line(name_, fb_, line, "property before any element");
        Prop pr;
        if (w.n >= 2 && w.w[1] == "list") {
          if (w.n < 5 || !parse_type(w.w[2], pr.count_type) || !parse_type(w.w[3], pr.type))
            io::fail_line(name_, fb_, line, "bad list property line");
          if (pr.count_type == PType::kF32 || pr.count_type == PType::kF64)
            io::fail_line(name_, fb_, line, "list count type must be an integer type");
          pr.list = true;
          pr.name = std::string(w.w[4]);
        } else {
          if (w.n < 3 || !parse_type(w.w[1], pr.type))
            io::fail_line(name_, fb_, line, "bad property line (unknown type?)");
          pr.name = std::string(w.w[2]);
        }
        elems_.back().props.push_back(std::move(pr));
      } else {
        io::fail_line(name_, fb_, line, "unknown header line '" + std::string(w.w[0].substr(0, 40)) + "'");
      }
    }
    if (!have_format) io::fail(name_, "header has no format line");
    swap_ = (format_ == Format::kBig) != (std::endian::native == std::endian::big);
  }

  struct Roles {
    int x = -1, y = -1, z = -1, idx = -1;
  };
  Roles roles(const Elem& el, bool is_vertex, bool is_face) const {
    Roles r;
    if (is_vertex) {
      r.x = el.find("x");
      r.y = el.find("y");
      r.z = el.find("z");
      if (r.x < 0 || r.y < 0 || r.z < 0 || el.props[r.x].list || el.props[r.y].list || el.props[r.z].list)
        io::fail_line(name_, fb_, el.line, "element 'vertex' has no scalar x, y, z properties");
      if (el.count >= PolygonSoup::kBadIndex) io::fail_line(name_, fb_, el.line, "too many vertices");
    }
    if (is_face) {
      r.idx = el.find("vertex_indices");
      if (r.idx < 0) r.idx = el.find("vertex_index");
      if (r.idx < 0 || !el.props[r.idx].list)
        io::fail_line(name_, fb_, el.line, "element 'face' has no list property vertex_indices");
    }
    return r;
  }

  // -------------------------------------------------------------- ascii
  void check_ascii_counts() const {
    // Each scalar or list count is a token of >= 1 char plus a separator.
    const auto body = static_cast<std::uint64_t>(e_ - body_);
    std::uint64_t need = 0;
    for (const Elem& el : elems_) {
      const std::uint64_t per = 2 * std::max<std::size_t>(el.props.size(), 1);
      if (el.count > (body + 1) / per || need + el.count * per > body + 1)
        io::fail_line(name_, fb_, el.line,
                      "element '" + el.name + "' declares " + std::to_string(el.count) +
                          " records but the body has only " + std::to_string(body) +
                          " bytes (truncated file or wrong count)");
      need += el.count * per;
    }
  }

  void check_binary_counts() const {
    const auto body = static_cast<std::uint64_t>(e_ - body_);
    std::uint64_t need = 0;
    for (const Elem& el : elems_) {
      std::uint64_t rec = 0;
      for (const Prop& pr : el.props) rec += pr.list ? type_size(pr.count_type) : type_size(pr.type);
      if (rec == 0) continue;
      if (el.count > body / rec || need + el.count * rec > body)
        io::fail_byte(name_, static_cast<std::uint64_t>(body_ - fb_),
                      "element '" + el.name + "' declares " + std::to_string(el.count) + " records of >= " +
                          std::to_string(rec) + " bytes but the body has only " + std::to_string(body) +
                          " bytes (truncated file or wrong count)");
      need += el.count * rec;
    }
  }

  void note_bad_vertex(std::uint64_t i, const char* where) {
    if (bad_vertex_ == kNone || i < bad_vertex_) {
      bad_vertex_ = i;
      bad_pos_ = where;
    }
  }

  const char* ascii_element(const Elem& el, const char* p, bool is_vertex, bool is_face) {
    const Roles ro = roles(el, is_vertex, is_face);
    if (is_vertex) io::resize_huge(soup_.positions, el.count);
    if (is_face) io::reserve_huge(soup_.offsets, el.count + 1);
    auto token = [&](std::uint64_t rec) {
      p = io::skip_ws(p, e_);
      if (p == e_)
        io::fail_eof(name_, fb_, p, "truncated: element '" + el.name + "' ends at record " + std::to_string(rec) +
                                         " of " + std::to_string(el.count));
      const char* b = p;
      p = io::token_end(p, e_);
      return std::string_view(b, static_cast<std::size_t>(p - b));
    };
    auto as_int = [&](std::string_view t, std::int64_t& v) {
      const char* te = t.data() + t.size();
      const char* r = io::parse_int(t.data(), te, v);
      if (r == te) return true;
      double d;  // integers written as 3.0
      r = io::parse_double(t.data(), te, d);
      if (r != te || !std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9e18) return false;
      v = static_cast<std::int64_t>(d);
      return true;
    };
    for (std::uint64_t i = 0; i < el.count; ++i) {
      double xyz[3] = {0, 0, 0};
      for (int j = 0; j < static_cast<int>(el.props.size()); ++j) {
        const Prop& pr = el.props[j];
        if (!pr.list) {
          const std::string_view t = token(i);
          const int axis = j == ro.x ? 0 : j == ro.y ? 1 : j == ro.z ? 2 : -1;
          if (axis >= 0) {
            const char* te = t.data() + t.size();
            const char* r = io::parse_double(t.data(), te, xyz[axis]);
            if (r != te) io::fail_line(name_, fb_, t.data(), "non-numeric coordinate at vertex " + std::to_string(i));
            if (!std::isfinite(xyz[axis])) note_bad_vertex(i, t.data());
          }
          continue;
        }
        const std::string_view ct = token(i);
        std::int64_t n = 0;
        if (!as_int(ct, n)) io::fail_line(name_, fb_, ct.data(), "bad list count in element '" + el.name + "'");
        if (n < 0) io::fail_line(name_, fb_, ct.data(), "negative list count in element '" + el.name + "'");
        if (static_cast<std::uint64_t>(n) > static_cast<std::uint64_t>(e_ - p) / 2 + 1)
          io::fail_line(name_, fb_, ct.data(), "truncated: list of " + std::to_string(n) +
                                                   " items is longer than the rest of the file");
        const bool indices = j == ro.idx;
        for (std::int64_t k = 0; k < n; ++k) {
          const std::string_view t = token(i);
          if (!indices) continue;
          std::int64_t v = 0;
          if (!as_int(t, v)) io::fail_line(name_, fb_, t.data(), "bad vertex index in face " + std::to_string(i));
          soup_.indices.push_back(io::to_index(v));
        }
        if (indices) {
          if (soup_.indices.size() >= PolygonSoup::kBadIndex) io::fail(name_, "too many face corners");
          soup_.offsets.push_back(static_cast<std::uint32_t>(soup_.indices.size()));
        }
      }
      if (is_vertex) soup_.positions[i] = Vec3(xyz[0], xyz[1], xyz[2]);
    }
    return p;
  }

  // ------------------------------------------------------------- binary
  [[noreturn]] void truncated(const Elem& el, std::uint64_t rec, const char* where) const {
    io::fail_byte(name_, static_cast<std::uint64_t>(where - fb_),
                  "truncated binary data in element '" + el.name + "' at record " + std::to_string(rec) +
                      " of " + std::to_string(el.count));
  }

  const char* binary_element(const Elem& el, const char* p, bool is_vertex, bool is_face) {
    const Roles ro = roles(el, is_vertex, is_face);
    const auto remaining = static_cast<std::uint64_t>(e_ - p);
    const std::uint64_t offset = static_cast<std::uint64_t>(p - fb_);
    // Minimum record size: scalars plus list counts.
    std::uint64_t min_rec = 0;
    for (const Prop& pr : el.props) min_rec += pr.list ? type_size(pr.count_type) : type_size(pr.type);
    if (min_rec > 0 && el.count > remaining / min_rec)
      io::fail_byte(name_, offset,
                    "element '" + el.name + "' declares " + std::to_string(el.count) + " records of >= " +
                        std::to_string(min_rec) + " bytes but only " + std::to_string(remaining) +
                        " bytes remain (truncated file or wrong count)");
    if (!el.has_list()) {
      if (is_vertex) vertices_fixed(el, ro, p, min_rec);
      return p + el.count * min_rec;
    }
    if (is_face) {
      if (const char* q = faces_triangles(el, ro, p)) return q;
    }
    if (is_vertex) io::resize_huge(soup_.positions, el.count);
    if (is_face) {
      soup_.offsets.assign(1, 0);
      soup_.indices.clear();
      io::reserve_huge(soup_.offsets, el.count + 1);
    }
    for (std::uint64_t i = 0; i < el.count; ++i) {
      const char* const rec_start = p;
      double xyz[3] = {0, 0, 0};
      for (int j = 0; j < static_cast<int>(el.props.size()); ++j) {
        const Prop& pr = el.props[j];
        if (!pr.list) {
          const std::size_t sz = type_size(pr.type);
          if (static_cast<std::size_t>(e_ - p) < sz) truncated(el, i, p);
          const int axis = j == ro.x ? 0 : j == ro.y ? 1 : j == ro.z ? 2 : -1;
          if (axis >= 0) xyz[axis] = get_double(p, pr.type, swap_);
          p += sz;
          continue;
        }
        const std::size_t csz = type_size(pr.count_type), isz = type_size(pr.type);
        if (static_cast<std::size_t>(e_ - p) < csz) truncated(el, i, p);
        const std::int64_t n = get_int(p, pr.count_type, swap_);
        if (n < 0)
          io::fail_byte(name_, static_cast<std::uint64_t>(p - fb_),
                        "negative list count " + std::to_string(n) + " in element '" + el.name + "' record " +
                            std::to_string(i));
        p += csz;
        if (static_cast<std::uint64_t>(n) > static_cast<std::uint64_t>(e_ - p) / isz)
          io::fail_byte(name_, static_cast<std::uint64_t>(p - csz - fb_),
                        "truncated list (count " + std::to_string(n) + ") in element '" + el.name +
                            "' record " + std::to_string(i));
        if (j == ro.idx) {
          for (std::int64_t k = 0; k < n; ++k) soup_.indices.push_back(io::to_index(get_int(p + k * isz, pr.type, swap_)));
          if (soup_.indices.size() >= PolygonSoup::kBadIndex) io::fail(name_, "too many face corners");
          soup_.offsets.push_back(static_cast<std::uint32_t>(soup_.indices.size()));
        }
        p += static_cast<std::size_t>(n) * isz;
      }
      if (is_vertex) {
        if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) note_bad_vertex(i, rec_start);
        soup_.positions[i] = Vec3(xyz[0], xyz[1], xyz[2]);
      }
    }
    return p;
  }

  /// Fixed-size vertex records: parallel decode over the precomputed layout.
  void vertices_fixed(const Elem& el, const Roles& ro, const char* p, std::uint64_t rec) {
    std::size_t off[3] = {0, 0, 0};
    PType ty[3] = {};
    std::size_t acc = 0;
    for (int j = 0; j < static_cast<int>(el.props.size()); ++j) {
      const int axis = j == ro.x ? 0 : j == ro.y ? 1 : j == ro.z ? 2 : -1;
      if (axis >= 0) {
        off[axis] = acc;
        ty[axis] = el.props[j].type;
      }
      acc += type_size(el.props[j].type);
    }
    const std::size_t n = el.count;
    io::resize_huge(soup_.positions, n);
    std::atomic<std::uint64_t> first_bad{~std::uint64_t{0}};
    const bool swap = swap_;
    Vec3* out = soup_.positions.data();
    detail::for_range(std::size_t{n}, 16384, [&](const tbb::blocked_range<std::size_t>& r) {
      std::uint64_t bad = ~std::uint64_t{0};
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const char* q = p + i * rec;
        const Vec3 x(get_double(q + off[0], ty[0], swap), get_double(q + off[1], ty[1], swap),
                     get_double(q + off[2], ty[2], swap));
        if (!(std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2])) && bad == ~std::uint64_t{0}) bad = i;
        out[i] = x;
      }
      std::uint64_t cur = first_bad.load();
      while (bad < cur && !first_bad.compare_exchange_weak(cur, bad)) {
      }
    });
    const std::uint64_t bad = first_bad.load();
    if (bad != ~std::uint64_t{0}) note_bad_vertex(bad, p + bad * rec);
  }

  /// Faces that are all triangles with one list and fixed-size other
  /// properties: checked and decoded in parallel. nullptr if not applicable.
  const char* faces_triangles(const Elem& el, const Roles& ro, const char* p) {
    std::size_t pre = 0, post = 0;
    for (int j = 0; j < static_cast<int>(el.props.size()); ++j) {
      if (j == ro.idx) continue;
      if (el.props[j].list) return nullptr;
      (j < ro.idx ? pre : post) += type_size(el.props[j].type);
    }
    const Prop& L = el.props[ro.idx];
    const std::size_t csz = type_size(L.count_type), isz = type_size(L.type);
    const std::size_t rec = pre + csz + 3 * isz + post;
    const std::size_t n = el.count;
    if (n == 0 || n > static_cast<std::uint64_t>(e_ - p) / rec) return nullptr;
    if (3 * n >= PolygonSoup::kBadIndex) return nullptr;
    const bool swap = swap_;
    const PType ct = L.count_type, it = L.type;
    const bool all3 = detail::reduce_range(
        n, 65536, true,
        [&](const tbb::blocked_range<std::size_t>& r, bool ok) {
          for (std::size_t i = r.begin(); ok && i != r.end(); ++i) ok = get_int(p + i * rec + pre, ct, swap) == 3;
          return ok;
        },
        [](bool a, bool b) { return a && b; });
    if (!all3) return nullptr;
    io::resize_huge(soup_.offsets, n + 1);
    io::resize_huge(soup_.indices, 3 * n);
    std::uint32_t* idx = soup_.indices.data();
    std::uint32_t* ofs = soup_.offsets.data();
    detail::for_range(std::size_t{n}, 16384, [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const char* q = p + i * rec + pre + csz;
        if (it == PType::kI32 || it == PType::kU32) {
          for (int k = 0; k < 3; ++k) {
            const std::uint32_t u = load<std::uint32_t>(q + 4 * k, swap);
            idx[3 * i + k] = (it == PType::kI32 && static_cast<std::int32_t>(u) < 0) ? PolygonSoup::kBadIndex : u;
          }
        } else {
          for (int k = 0; k < 3; ++k) idx[3 * i + k] = io::to_index(get_int(q + isz * k, it, swap));
        }
        ofs[i + 1] = static_cast<std::uint32_t>(3 * (i + 1));
      }
    });
    ofs[0] = 0;
    return p + n * rec;
  }

  const std::string& name_;
  const char* fb_;
  const char* e_;
  const char* body_ = nullptr;
  Format format_ = Format::kAscii;
  bool swap_ = false;
  std::vector<Elem> elems_;
  PolygonSoup soup_;
  static constexpr std::uint64_t kNone = ~std::uint64_t{0};
  std::uint64_t bad_vertex_ = kNone;  // first vertex with a non-finite coordinate
  const char* bad_pos_ = nullptr;
};

}  // namespace

PolygonSoup parse_ply(std::string_view data, const std::string& name) {
  return PlyReader(data, name).run();
}

PolygonSoup read_ply(const std::string& path) {
  const io::FileData f = io::read_whole_file(path);
  return parse_ply(std::string_view(f.data(), f.size()), path);
}

}  // namespace detail

void ply_save(const std::string& path, const Manifold& m, bool binary) {
  const detail::PolygonSoup s = detail::compact_soup(m);
  const std::size_t nv = s.positions.size(), nf = s.no_faces();
  std::uint32_t max_deg = 0;
  for (std::size_t f = 0; f < nf; ++f) max_deg = std::max(max_deg, s.offsets[f + 1] - s.offsets[f]);
  const bool wide = max_deg > 255;  // uchar counts unless a face is bigger
  std::string head = "ply\nformat ";
  head += binary ? "binary_little_endian" : "ascii";
  head += " 1.0\ncomment written by hmesh\nelement vertex ";
  detail::io::append_uint(head, nv);
  head += "\nproperty double x\nproperty double y\nproperty double z\nelement face ";
  detail::io::append_uint(head, nf);
  head += wide ? "\nproperty list int int vertex_indices\nend_header\n"
               : "\nproperty list uchar int vertex_indices\nend_header\n";
  detail::io::write_file_atomic(path, [&](detail::io::FileSink& out) {
    out.write(head);
    if (!binary) {
      detail::io::write_formatted(out, nv, [&](std::size_t i, std::string& o) {
        const Vec3& p = s.positions[i];
        detail::io::append_xyz(o, "", p[0], p[1], p[2]);
      });
      detail::io::write_formatted(out, nf, [&](std::size_t f, std::string& o) {
        detail::io::append_face(o, 0, s.indices.data() + s.offsets[f], s.offsets[f + 1] - s.offsets[f], 0);
      });
      return;
    }
    auto put32 = [](char* q, std::uint32_t v) {
      if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap32(v);
      std::memcpy(q, &v, 4);
    };
    auto put64 = [](char* q, double d) {
      auto v = std::bit_cast<std::uint64_t>(d);
      if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap64(v);
      std::memcpy(q, &v, 8);
    };
    // Vertex block: 24 bytes per vertex, which on a little-endian host is
    // exactly the compacted position array.
    if constexpr (std::endian::native == std::endian::little && sizeof(Vec3) == 24) {
      out.write(s.positions.data(), nv * 24);
    } else {
      std::unique_ptr<char[]> buf(new char[nv * 24 + 1]);
      char* b = buf.get();
      detail::for_range(std::size_t{nv}, 16384, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          for (int k = 0; k < 3; ++k) put64(b + 24 * i + 8 * k, s.positions[i][k]);
      });
      out.write(b, nv * 24);
    }
    // Face block: count (1 or 4 bytes) and int32 indices.
    {
      const std::size_t cs = wide ? 4 : 1;
      const std::size_t bytes = nf * cs + 4 * std::size_t{s.offsets[nf]};
      std::unique_ptr<char[]> buf(new char[bytes + 1]);
      char* b = buf.get();
      detail::io::hint_huge_pages(b, bytes + 1);
      detail::for_range(std::size_t{nf}, 16384, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t f = r.begin(); f != r.end(); ++f) {
          char* q = b + f * cs + 4 * std::size_t{s.offsets[f]};
          const std::uint32_t d = s.offsets[f + 1] - s.offsets[f];
          if (wide) {
            put32(q, d);
          } else {
            *q = static_cast<char>(d);
          }
          q += cs;
          for (std::uint32_t k = s.offsets[f]; k < s.offsets[f + 1]; ++k, q += 4) put32(q, s.indices[k]);
        }
      });
      out.write(b, bytes);
    }
  });
}

}  // namespace hmesh
