#pragma once
/// The exceptions hmesh throws: IoError for unreadable or malformed files,
/// InvalidArgument for bad ids, shapes or values passed by the caller.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace hmesh {

/// A file could not be read or written. what() reads "FILE:LINE: reason"
/// (or "FILE: byte OFFSET: reason", or "FILE: reason" where no place applies).
class IoError : public std::runtime_error {
 public:
  IoError(std::string file, std::string reason, std::uint64_t line = 0,
          std::uint64_t byte_offset = kNoOffset);
  static constexpr std::uint64_t kNoOffset = ~std::uint64_t{0};
  const std::string& file() const noexcept { return file_; }
  const std::string& reason() const noexcept { return reason_; }
  /// 1-based line, or 0 where the format has no lines or no line applies.
  std::uint64_t line() const noexcept { return line_; }
  /// Byte offset into the file, or kNoOffset.
  std::uint64_t byte_offset() const noexcept { return offset_; }

 private:
  std::string file_, reason_;
  std::uint64_t line_, offset_;
};

/// A caller passed an id that is not in use, an array of the wrong shape,
/// a non-finite value or a parameter outside its range.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace hmesh

#if defined(HMESH_ENABLE_ASSERTS) || !defined(NDEBUG)
#include <cstdio>
#include <cstdlib>
#define HMESH_ASSERT(cond)                                                          \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: hmesh assertion failed: %s\n", __FILE__, __LINE__, \
                   #cond);                                                          \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)
#else
#define HMESH_ASSERT(cond) ((void)0)
#endif
