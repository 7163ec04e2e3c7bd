#pragma once
/// The one place that sets how many threads hmesh's oneTBB loops may use.
#include <functional>

namespace hmesh {

/// Limit oneTBB to n worker threads for the whole process (n <= 0 restores the
/// default: all cores). Backed by a tbb::global_control; thread-safe.
void set_num_threads(int n);

/// The number of threads parallel loops may use now.
int num_threads();

/// Run f inside a tbb::task_arena of n threads: parallel loops called by f use
/// at most n threads; nothing outside is affected. Used by the determinism tests.
void with_threads(int n, const std::function<void()>& f);

}  // namespace hmesh
