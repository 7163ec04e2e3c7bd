#include "hmesh/threads.h"

#include <memory>
#include <mutex>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

namespace hmesh {

namespace {
// The single process-wide limit; oneTBB's global_control is itself global state,
// so this is the one place that owns it.
std::mutex g_mutex;
std::unique_ptr<tbb::global_control> g_control;
}  // namespace

void set_num_threads(int n) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_control.reset();
  if (n > 0)
    g_control = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n));
}

int num_threads() {
  const int arena = tbb::this_task_arena::max_concurrency();
  const auto global = static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  return arena < global ? arena : global;
}

void with_threads(int n, const std::function<void()>& f) {
  tbb::task_arena arena(n > 0 ? n : tbb::task_arena::automatic);
  arena.execute([&] { f(); });
}

}  // namespace hmesh
