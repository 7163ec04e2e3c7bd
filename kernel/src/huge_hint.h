#pragma once
// The transparent huge-page hint, shared by the components (kernel, parallel,
// accel, volume): first-touch page faults dominate large fills on virtual
// machines (measured: 200 MB of fresh 4 KiB pages took 1.4 s here, 0.05 s
// with huge pages), and a 2 MiB page needs one fault.
#include <cstddef>

namespace hmesh::detail {

/// Ask for transparent huge pages (madvise MADV_HUGEPAGE) on the 2 MiB-aligned
/// interior of the `bytes` at p, when bytes >= min_bytes. Only a hint, and
/// only useful before the memory's first touch: on this kernel a mapping
/// written to before the hint gets no huge pages.
void hint_huge_pages(const void* p, std::size_t bytes, std::size_t min_bytes = std::size_t{4} << 20);

}  // namespace hmesh::detail
