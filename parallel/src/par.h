#pragma once
// f(i) for every i in [0, n) as uint32 ids, in parallel over blocks of `grain`;
// on the calling thread, without entering oneTBB, below the kernel's serial
// threshold (kernel/src/loops.h: waking a worker costs more than such a loop).
// Each f(i) is independent of the others (any partition of the range is
// allowed), so the results are the same bits either way.
#include <cstddef>
#include <cstdint>

#include <tbb/blocked_range.h>

#include "../../kernel/src/loops.h"

namespace hmesh::detail {

template <class F>
void par(std::size_t n, F&& f, std::size_t grain = 4096) {
  for_range(n, grain, [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) f(static_cast<std::uint32_t>(i));
  });
}

}  // namespace hmesh::detail
