#pragma once
/// The vector type of the mesh's connectivity arrays (MeshArrays, the
/// Manifold's next/prev/vert/face/out/last arrays): a std::vector of a
/// trivially copyable type with PageAllocator, which
///  - leaves new elements uninitialised where no value is given: resize(n)
///    and PodVector<T>(n) do not write the memory (pass a value to fill it);
///  - takes large arrays (32 MiB and up, the size above which glibc's malloc
///    maps every block afresh anyway) straight from the kernel, aligned to
///    2 MiB and hinted for transparent huge pages, so that growing one can
///    move its pages into the larger array instead of copying them (see
///    grow_by_moving_pages() in parallel/src/huge_pages.h).
/// Everything else is std::vector's.
#include <cstddef>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace hmesh {
namespace detail {

/// Arrays of this many bytes or more are mapped by PageAllocator itself.
inline constexpr std::size_t kPageAllocMin = std::size_t{32} << 20;

/// An anonymous mapping of `bytes` (rounded up to 4 KiB) at a 2 MiB boundary,
/// with the huge-page hint; throws std::bad_alloc when the kernel has no room.
void* map_pages(std::size_t bytes);
/// Unmap what map_pages(bytes) returned (holes moved out of it are fine).
void unmap_pages(void* p, std::size_t bytes) noexcept;
/// True when PageAllocator maps arrays itself in this build (not under
/// AddressSanitizer, whose checks need its own allocator).
bool pages_mapped_here() noexcept;

template <class T>
struct PageAllocator {
  static_assert(std::is_trivially_copyable_v<T>, "PageAllocator holds trivially copyable types");
  static_assert(alignof(T) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__);
  using value_type = T;
  PageAllocator() noexcept = default;
  template <class U>
  PageAllocator(const PageAllocator<U>&) noexcept {}

  static bool mapped(std::size_t n) noexcept {
    return n >= kPageAllocMin / sizeof(T) && pages_mapped_here();
  }
  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    if (mapped(n)) return static_cast<T*>(map_pages(n * sizeof(T)));
    return static_cast<T*>(::operator new(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (mapped(n))
      unmap_pages(p, n * sizeof(T));
    else
      ::operator delete(p);
  }
  /// Default-initialisation: no write for the trivial types held here.
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  template <class U>
  bool operator==(const PageAllocator<U>&) const noexcept {
    return true;
  }
};

}  // namespace detail

template <class T>
using PodVector = std::vector<T, detail::PageAllocator<T>>;

}  // namespace hmesh
