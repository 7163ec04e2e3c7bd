#pragma once
// f(i) for every i in [0, n) as uint32 ids, in parallel over blocks of `grain`.
#include <cstddef>
#include <cstdint>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace hmesh::detail {

template <class F>
void par(std::size_t n, F&& f, std::size_t grain = 4096) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) f(static_cast<std::uint32_t>(i));
                    });
}

}  // namespace hmesh::detail
