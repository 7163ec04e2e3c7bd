// Mesh file I/O: dispatch by extension, whole-file reading, the atomic write
// helper and the compacted view of a mesh that every saver writes.
#include "hmesh/io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include <tbb/parallel_for.h>

#include "io/io_util.h"
#include "io/readers.h"

namespace hmesh {
namespace detail {
namespace io {

FileData::~FileData() {
  if (mapped_)
    ::munmap(const_cast<char*>(data_), size_);
  else
    delete[] data_;
}

FileData read_whole_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(path, std::string("cannot open: ") + std::strerror(errno));
  struct ::stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail(path, "not a regular file");
  }
  const auto n = static_cast<std::size_t>(st.st_size);
  if (n == 0) {
    ::close(fd);
    return FileData(nullptr, 0, false);
  }
  // A small file is read into the heap: a mapping's set-up, page faults and
  // unmapping (a TLB flush) cost more than copying it, and the heap's pages
  // are reused from file to file (hmesh batch, a user's loop over files).
  if (n <= kReadBelow) {
    std::unique_ptr<char[]> buf;
    try {
      buf.reset(new char[n]);
    } catch (...) {
      ::close(fd);
      throw;
    }
    std::size_t got = 0;
    while (got < n) {
      const ssize_t r = ::read(fd, buf.get() + got, n - got);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        const int err = r < 0 ? errno : 0;
        ::close(fd);
        fail(path, err ? std::string("read failed: ") + std::strerror(err)
                       : std::string("the file got shorter while it was read"));
      }
      got += static_cast<std::size_t>(r);
    }
    ::close(fd);
    return FileData(buf.release(), n, false);
  }
  void* m = ::mmap(nullptr, n, PROT_READ, MAP_PRIVATE, fd, 0);
  const int err = errno;
  ::close(fd);
  if (m == MAP_FAILED) fail(path, std::string("cannot map the file: ") + std::strerror(err));
  ::madvise(m, n, MADV_WILLNEED);
  return FileData(static_cast<const char*>(m), n, true);
}

void check_not_utf16(const std::string& file, const char* b, const char* e) {
  const auto n = static_cast<std::size_t>(e - b);
  if (n == 0) fail(file, "empty file");
  const auto u0 = static_cast<unsigned char>(b[0]);
  const auto u1 = n > 1 ? static_cast<unsigned char>(b[1]) : 0u;
  if ((u0 == 0xff && u1 == 0xfe) || (u0 == 0xfe && u1 == 0xff))
    fail(file, "looks like UTF-16 (byte order mark); save it as ASCII or UTF-8");
  // UTF-16 without a mark: every other byte of the start is NUL.
  const std::size_t m = std::min<std::size_t>(n, 64) & ~std::size_t{1};
  if (m >= 4) {
    std::size_t even = 0, odd = 0;
    for (std::size_t i = 0; i < m; i += 2) {
      even += b[i] == '\0';
      odd += b[i + 1] == '\0';
    }
    if ((odd == m / 2 && even == 0) || (even == m / 2 && odd == 0))
      fail(file, "looks like UTF-16 (NUL in every other byte); save it as ASCII or UTF-8");
  }
}

const char* check_text(const std::string& file, const char* b, const char* e) {
  check_not_utf16(file, b, e);
  if (skip_ws(b, e) == e) fail(file, "no vertices or faces (only whitespace)");
  if (const void* z = std::memchr(b, '\0', static_cast<std::size_t>(e - b)))
    fail_line(file, b, static_cast<const char*>(z), "NUL byte in a text file (binary or corrupt data)");
  if (e - b >= 3 && static_cast<unsigned char>(b[0]) == 0xef &&
      static_cast<unsigned char>(b[1]) == 0xbb && static_cast<unsigned char>(b[2]) == 0xbf)
    return b + 3;  // UTF-8 byte order mark
  return b;
}

void FileSink::write(const void* data, std::size_t n) {
  if (n == 0) return;
  if (std::fwrite(data, 1, n, f_) != n)
    throw IoError(path_, std::string("write failed: ") + std::strerror(errno));
}

void write_file_atomic(const std::string& path, const std::function<void(FileSink&)>& body) {
  static std::atomic<unsigned> counter{0};
  namespace fs = std::filesystem;
  const fs::path target(path);
  // Built by appends: GCC 12 warns (-Wrestrict, a false positive) on
  // "." + std::string.
  std::string tmp_name = ".";
  tmp_name += target.filename().string();
  tmp_name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const fs::path tmp = target.parent_path() / tmp_name;
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f)
    throw IoError(path, "cannot create temporary file " + tmp.string() + ": " + std::strerror(errno));
  std::setvbuf(f, nullptr, _IOFBF, std::size_t{1} << 20);
  try {
    FileSink sink(f, path);
    body(sink);
  } catch (...) {
    std::fclose(f);
    std::remove(tmp.c_str());
    throw;
  }
  if (std::fclose(f) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw IoError(path, std::string("write failed: ") + std::strerror(err));
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw IoError(path, "cannot replace the file: " + ec.message());
  }
}

}  // namespace io

PolygonSoup compact_soup(const Manifold& m) {
  PolygonSoup s;
  const std::size_t nva = m.no_allocated_vertices(), nfa = m.no_allocated_faces();
  std::vector<std::uint32_t> vmap;
  io::resize_huge(vmap, nva);
  std::uint32_t k = 0;
  for (std::size_t i = 0; i < nva; ++i)
    vmap[i] = m.vertex_in_use(VertexID{static_cast<std::uint32_t>(i)}) ? k++ : PolygonSoup::kBadIndex;
  io::resize_huge(s.positions, k);
  detail::for_range(nva, 16384, [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i)
                        if (vmap[i] != PolygonSoup::kBadIndex)
                          s.positions[vmap[i]] = m.pos(VertexID{static_cast<std::uint32_t>(i)});
                    });
  // Faces in fixed blocks of allocated ids: count live faces and corners per
  // block, scan the blocks, then each block writes its own range.
  constexpr std::size_t kBlock = 16384;
  const std::size_t nb = (nfa + kBlock - 1) / kBlock;
  std::vector<std::uint64_t> bf(nb + 1, 0), bc(nb + 1, 0);
  detail::for_each_piece(nb, nfa, [&](std::size_t b) {
    std::uint64_t faces = 0, corners = 0;
    for (std::size_t i = b * kBlock, e = std::min(nfa, i + kBlock); i < e; ++i) {
      const FaceID f{static_cast<std::uint32_t>(i)};
      if (!m.face_in_use(f)) continue;
      ++faces;
      m.for_each_face_halfedge(f, [&](HalfEdgeID) { ++corners; });
    }
    bf[b + 1] = faces;
    bc[b + 1] = corners;
  });
  for (std::size_t b = 0; b < nb; ++b) {
    bf[b + 1] += bf[b];
    bc[b + 1] += bc[b];
  }
  if (bc[nb] >= PolygonSoup::kBadIndex) throw InvalidArgument("compact_soup: too many face corners");
  io::resize_huge(s.indices, bc[nb]);
  io::resize_huge(s.offsets, bf[nb] + 1);
  s.offsets[0] = 0;
  detail::for_each_piece(nb, nfa, [&](std::size_t b) {
    std::uint32_t* out = s.indices.data() + bc[b];
    std::uint32_t* ofs = s.offsets.data() + bf[b] + 1;
    auto c = static_cast<std::uint32_t>(bc[b]);
    for (std::size_t i = b * kBlock, e = std::min(nfa, i + kBlock); i < e; ++i) {
      const FaceID f{static_cast<std::uint32_t>(i)};
      if (!m.face_in_use(f)) continue;
      m.for_each_face_halfedge(f, [&](HalfEdgeID h) {
        *out++ = vmap[m.vert(h).index()];
        ++c;
      });
      *ofs++ = c;
    }
  });
  return s;
}

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

PolygonSoup read_soup(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".obj") return read_obj(path);
  if (ext == ".off") return read_off(path);
  if (ext == ".ply") return read_ply(path);
  if (ext == ".x3d") return read_x3d(path);
  if (ext == ".stl") return read_stl(path);
  throw IoError(path, "unknown mesh file extension '" + ext + "' (expected .obj .off .ply .x3d .stl)");
}

/// Shared tail of every loader: run the builder, turning its argument errors
/// into IoError naming the file.
Manifold build_from_file(const std::string& path, PolygonSoup&& soup, BuildReport* report) {
  BuildReport local;
  try {
    return build_manifold(std::move(soup), report ? *report : local);
  } catch (const InvalidArgument& e) {
    throw IoError(path, e.what());
  }
}

}  // namespace detail

Manifold load(const std::string& path, BuildReport* report) {
  return detail::build_from_file(path, detail::read_soup(path), report);
}
Manifold obj_load(const std::string& path, BuildReport* report) {
  return detail::build_from_file(path, detail::read_obj(path), report);
}
Manifold off_load(const std::string& path, BuildReport* report) {
  return detail::build_from_file(path, detail::read_off(path), report);
}
Manifold ply_load(const std::string& path, BuildReport* report) {
  return detail::build_from_file(path, detail::read_ply(path), report);
}
Manifold x3d_load(const std::string& path, BuildReport* report) {
  return detail::build_from_file(path, detail::read_x3d(path), report);
}
Manifold stl_load(const std::string& path, BuildReport* report) {
  return detail::build_from_file(path, detail::read_stl(path), report);
}

void save(const std::string& path, const Manifold& m) {
  const std::string ext = detail::lower_extension(path);
  if (ext == ".obj") return obj_save(path, m);
  if (ext == ".off") return off_save(path, m);
  if (ext == ".ply") return ply_save(path, m, true);
  if (ext == ".x3d") return x3d_save(path, m);
  if (ext == ".stl") return stl_save(path, m, true);
  throw IoError(path, "unknown mesh file extension '" + ext + "' (expected .obj .off .ply .x3d .stl)");
}

}  // namespace hmesh

namespace hmesh::detail {

void hint_huge_pages(const void* p, std::size_t bytes, std::size_t min_bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < min_bytes) return;
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (a + kHuge - 1) & ~(kHuge - 1), hi = (a + bytes) & ~(kHuge - 1);
  if (hi > lo) ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

}  // namespace hmesh::detail
