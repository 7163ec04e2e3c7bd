// PageAllocator's own mappings (hmesh/pod_vector.h).
#include <sys/mman.h>

#include <cstdint>
#include <new>

#include "hmesh/pod_vector.h"

namespace hmesh::detail {
namespace {

constexpr std::size_t kPage = 4096;
constexpr std::size_t kHuge = std::size_t{2} << 20;

std::size_t page_round(std::size_t bytes) { return (bytes + kPage - 1) & ~(kPage - 1); }

}  // namespace

bool pages_mapped_here() noexcept {
#if defined(__SANITIZE_ADDRESS__)
  return false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
  return false;
#else
  return true;
#endif
#else
  return true;
#endif
}

void* map_pages(std::size_t bytes) {
  const std::size_t len = page_round(bytes);
  if (len < bytes || len > std::size_t(-1) - kHuge) throw std::bad_alloc();
  // Map 2 MiB more than asked and give back what lies before the first 2 MiB
  // boundary and after the array.
  void* raw = ::mmap(nullptr, len + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto a = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t p = (a + kHuge - 1) & ~(std::uintptr_t{kHuge} - 1);
  if (p > a) ::munmap(raw, p - a);
  const std::uintptr_t end = a + len + kHuge;
  if (end > p + len) ::munmap(reinterpret_cast<void*>(p + len), end - (p + len));
  ::madvise(reinterpret_cast<void*>(p), len, MADV_HUGEPAGE);
  return reinterpret_cast<void*>(p);
}

void unmap_pages(void* p, std::size_t bytes) noexcept {
  if (p) ::munmap(p, page_round(bytes));
}

}  // namespace hmesh::detail
