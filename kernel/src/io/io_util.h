#pragma once
// Internal helpers shared by the mesh file readers and writers: the whole-file
// buffer, error construction (line numbers are computed only when an error is
// thrown), bounds-checked scanning primitives over [p, end) and number parsing
// with fast_float / std::from_chars. Nothing here allocates per token.
#include <algorithm>
#include <charconv>

#include "../huge_hint.h"
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

#include <fast_float/fast_float.h>

#include "hmesh/errors.h"

namespace hmesh::detail::io {

/// A whole file, memory-mapped read-only (or empty). Parsers must stay within
/// [begin(), end()): there is no sentinel after the last byte. Caveat of any
/// mapping: a file truncated by another process while it is being parsed
/// raises SIGBUS; files are expected to be stable while they load.
class FileData {
 public:
  FileData() = default;
  /// d: n bytes mapped by mmap (mapped) or allocated with operator new[]
  /// (otherwise, when not null); freed the same way.
  FileData(const char* d, std::size_t n, bool mapped) : data_(d), size_(n), mapped_(mapped) {}
  FileData(FileData&& o) noexcept : data_(o.data_), size_(o.size_), mapped_(o.mapped_) {
    o.data_ = nullptr;
    o.size_ = 0;
    o.mapped_ = false;
  }
  FileData(const FileData&) = delete;
  FileData& operator=(const FileData&) = delete;
  FileData& operator=(FileData&&) = delete;
  ~FileData();
  const char* data() const { return data_; }
  const char* begin() const { return data_; }
  const char* end() const { return data_ + size_; }
  std::size_t size() const { return size_; }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  bool mapped_ = false;
};

/// Ask for transparent huge pages on the 2 MiB-aligned interior of a fresh
/// (not yet touched) allocation of >= 4 MiB. First-touch page faults dominate
/// big loads on virtual machines (measured: 200 MB of fresh 4 KiB pages took
/// 1.4 s here, 0.05 s with huge pages); this is only a hint.
using detail::hint_huge_pages;  // kernel/src/huge_hint.h

/// reserve(n), then hint_huge_pages on the new storage (before it is touched).
template <class V>
void reserve_huge(V& v, std::size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  hint_huge_pages(v.data(), n * sizeof(typename V::value_type));
}
/// resize(n) of a vector whose storage gets the huge-page hint first.
template <class V>
void resize_huge(V& v, std::size_t n) {
  reserve_huge(v, n);
  v.resize(n);
}

/// Files up to this size are read into the heap, larger ones mapped. (A
/// fresh process pays a first-touch fault per 4 KiB of a heap buffer, a
/// mapping only one per 64 KiB of file: loading a 2.7 MB file once took
/// 15-35 % longer read than mapped; a loop over 226 KB files, whose buffers
/// the heap reuses, 20-40 % less wall time read.)
inline constexpr std::size_t kReadBelow = std::size_t{1} << 20;

/// The contents of path, read (small files) or mapped into memory.
/// @throws IoError if it cannot be opened, read or mapped.
FileData read_whole_file(const std::string& path);

/// 1-based line number of p within [begin, p].
inline std::uint64_t line_of(const char* begin, const char* p) {
  std::uint64_t line = 1;
  for (const char* q = begin; q < p;) {
    const void* nl = std::memchr(q, '\n', static_cast<std::size_t>(p - q));
    if (!nl) break;
    ++line;
    q = static_cast<const char*>(nl) + 1;
  }
  return line;
}

[[noreturn]] inline void fail(const std::string& file, std::string reason) {
  throw IoError(file, std::move(reason));
}
[[noreturn]] inline void fail_line(const std::string& file, const char* begin, const char* p,
                                   std::string reason) {
  throw IoError(file, std::move(reason), line_of(begin, p));
}
/// For "ran out of data" errors at p: names the line of the last token, not
/// the empty line after a final newline.
[[noreturn]] inline void fail_eof(const std::string& file, const char* begin, const char* p,
                                  std::string reason) {
  while (p > begin && (p[-1] == '\n' || p[-1] == '\r' || p[-1] == ' ' || p[-1] == '\t')) --p;
  throw IoError(file, std::move(reason), line_of(begin, p));
}
[[noreturn]] inline void fail_byte(const std::string& file, std::uint64_t offset,
                                   std::string reason) {
  throw IoError(file, std::move(reason), 0, offset);
}

/// Checks every text format makes first: empty or whitespace-only content,
/// UTF-16 (by byte order mark or by NULs in every other byte), NUL bytes.
/// Returns where parsing should start (after a UTF-8 byte order mark).
/// @throws IoError naming the line of a NUL byte.
const char* check_text(const std::string& file, const char* begin, const char* end);
/// Only the UTF-16 / empty checks (for formats that may be binary).
void check_not_utf16(const std::string& file, const char* begin, const char* end);

// ------------------------------------------------------------------ scanning
/// Blank within a line (newline excluded). '\r' counts as blank so CRLF files
/// need no special case.
inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool is_ws(char c) { return is_blank(c) || c == '\n'; }

inline const char* skip_blank(const char* p, const char* e) {
  while (p < e && is_blank(*p)) ++p;
  return p;
}
inline const char* skip_ws(const char* p, const char* e) {
  while (p < e && is_ws(*p)) ++p;
  return p;
}
/// Past the next '\n' (or e).
inline const char* skip_line(const char* p, const char* e) {
  // Parsers usually call this right at the line end ("\n" or "\r\n").
  if (p < e && *p == '\n') return p + 1;
  if (e - p >= 2 && p[0] == '\r' && p[1] == '\n') return p + 2;
  if (p >= e) return e;
  const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(e - p));
  return nl ? static_cast<const char*>(nl) + 1 : e;
}
/// Skip whitespace (newlines included) and '#' comments up to the end of their line.
inline const char* skip_ws_hash(const char* p, const char* e) {
  for (;;) {
    p = skip_ws(p, e);
    if (p < e && *p == '#') {
      p = skip_line(p, e);
      continue;
    }
    return p;
  }
}
/// End of the token starting at p (first whitespace or e).
inline const char* token_end(const char* p, const char* e) {
  while (p < e && !is_ws(*p)) ++p;
  return p;
}

// ------------------------------------------------------------------- numbers
/// Parse a double at p (a leading '+' is accepted). Returns the end of the
/// number, or nullptr if none is there. Overflow (1e400) yields an infinity,
/// so the caller's finiteness check rejects it.
inline const char* parse_double(const char* p, const char* e, double& v) {
  if (p < e && *p == '+') ++p;
  const auto r = fast_float::from_chars(p, e, v);
  if (r.ec == std::errc::result_out_of_range) {
    v = std::numeric_limits<double>::infinity();
    return r.ptr;
  }
  if (r.ec != std::errc()) return nullptr;
  return r.ptr;
}
/// Parse a decimal integer at p (a leading '+' is accepted). Values beyond
/// int64 saturate. Returns the end, or nullptr if no integer is there.
inline const char* parse_int(const char* p, const char* e, std::int64_t& v) {
  if (p < e && *p == '+') ++p;
  const auto r = std::from_chars(p, e, v);
  if (r.ec == std::errc::result_out_of_range) {
    v = (*p == '-') ? std::numeric_limits<std::int64_t>::min()
                    : std::numeric_limits<std::int64_t>::max();
    return r.ptr;
  }
  if (r.ec != std::errc()) return nullptr;
  return r.ptr;
}

/// kBadIndex for anything that is not a valid 0-based uint32 index.
inline std::uint32_t to_index(std::int64_t v) {
  return (v < 0 || v >= 0xffffffffLL) ? 0xffffffffu : static_cast<std::uint32_t>(v);
}

// -------------------------------------------------------------------- writing
/// Sequential writer over a FILE*; write() throws IoError on failure.
class FileSink {
 public:
  FileSink(std::FILE* f, const std::string& path) : f_(f), path_(path) {}
  void write(const void* data, std::size_t n);
  void write(std::string_view s) { write(s.data(), s.size()); }

 private:
  std::FILE* f_;
  const std::string& path_;
};

/// Write path atomically: body writes into a temporary file in the same
/// folder, which is then renamed over path. On any failure the temporary is
/// removed, path is left as it was and IoError is thrown.
void write_file_atomic(const std::string& path, const std::function<void(FileSink&)>& body);

/// Append the shortest round-trip decimal form of v.
/// Write v at p as std::to_chars(double) does (the same bytes, about twice as
/// fast: see format_double.cpp); returns the end, at most kDoubleChars on.
inline constexpr std::size_t kDoubleChars = 32;
char* put_double(char* p, double v);
/// Write v in decimal at p; returns the end (at most 20 characters on).
inline char* put_uint(char* p, std::uint64_t v) { return std::to_chars(p, p + 20, v).ptr; }

inline void append_double(std::string& out, double v) {
  char buf[kDoubleChars];
  out.append(buf, put_double(buf, v));
}

/// The text writers' vertex line: lead ("v " or ""), x y z separated by
/// single spaces, '\n'; formatted in a local buffer and appended at once.
inline void append_xyz(std::string& out, std::string_view lead, double x, double y, double z) {
  char buf[8 + 3 * kDoubleChars];
  char* p = buf;
  const std::size_t nl = std::min<std::size_t>(lead.size(), 8);
  std::memcpy(p, lead.data(), nl);
  p += nl;
  p = put_double(p, x);
  *p++ = ' ';
  p = put_double(p, y);
  *p++ = ' ';
  p = put_double(p, z);
  *p++ = '\n';
  out.append(buf, p);
}

/// The text writers' face line: lead ('f' for OBJ; 0 for OFF and PLY, which
/// start with the degree n), then ' ' and idx[k] + add for each corner, '\n'.
inline void append_face(std::string& out, char lead, const std::uint32_t* idx, std::size_t n, std::uint32_t add) {
  char buf[256];
  char* p = buf;
  if (lead)
    *p++ = lead;
  else
    p = put_uint(p, n);
  for (std::size_t k = 0; k < n; ++k) {
    if (p > buf + sizeof buf - 22) {  // a long polygon: what is there goes first
      out.append(buf, p);
      p = buf;
    }
    *p++ = ' ';
    p = put_uint(p, std::uint64_t{idx[k]} + add);
  }
  *p++ = '\n';
  out.append(buf, p);
}
inline void append_uint(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace hmesh::detail::io

// ------------------------------------------------------- parallel formatting
#include <vector>

#include "../loops.h"

namespace hmesh::detail::io {

/// Format items [0, n) as text: fmt(i, out) appends item i to out. Blocks of
/// items are formatted in parallel, each into its own string, and written in
/// block order, a bounded group at a time, so the bytes never depend on the
/// thread count and memory stays at a few MB.
template <class Fmt>
void write_formatted(FileSink& sink, std::size_t n, Fmt&& fmt) {
  constexpr std::size_t kBlock = 8192, kGroup = 64;
  std::vector<std::string> blocks(kGroup);
  for (std::size_t base = 0; base < n; base += kBlock * kGroup) {
    const std::size_t nb = std::min(kGroup, (n - base + kBlock - 1) / kBlock);
    for_each_piece(nb, std::min(n - base, kBlock * kGroup), [&](std::size_t b) {
      std::string& out = blocks[b];
      out.clear();
      const std::size_t lo = base + b * kBlock, hi = std::min(n, lo + kBlock);
      for (std::size_t i = lo; i < hi; ++i) fmt(i, out);
    });
    for (std::size_t b = 0; b < nb; ++b) sink.write(blocks[b]);
  }
}

}  // namespace hmesh::detail::io
