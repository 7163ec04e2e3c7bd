#pragma once
// The subcommands of the hmesh command. Each returns an exit code or throws one
// of the errors in common.h; main() maps exceptions to exit codes.
#include <functional>
#include <string>
#include <vector>

#include "hmesh/operations.h"

namespace hmesh::cli {

/// Every operation of every component, in one registry. Adding a component's
/// operations is one line in registry.cpp.
OperationRegistry make_registry();

struct InfoOptions {
  std::string file;
  bool json = false;
};
int run_info(const InfoOptions& o);

struct ConvertOptions {
  std::string input, output;
};
int run_convert(const ConvertOptions& o);

struct ProcessOptions {
  std::string input, output;
  std::vector<std::string> operations;
  bool json = false;
};
int run_process(const ProcessOptions& o, const OperationRegistry& registry);

int run_ops(const OperationRegistry& registry, bool json);

struct BatchOptions {
  std::string manifest, log;
  int jobs = 1;             // children at once; 0 = one per core
  int threads = -1;         // oneTBB threads per child; -1 = cores / jobs
  std::string shard;        // "I/N", empty = all items
  bool resume = false;
  double timeout = 0;       // seconds per item; 0 = none
  std::vector<std::string> ops;  // for items without "ops" (text manifests)
};
/// Exit 0 if every item ran, 1 if any failed or timed out, 128 + signal when
/// interrupted by SIGINT/SIGTERM.
int run_batch(const BatchOptions& o, const OperationRegistry& registry);

// hmesh distance (accel component): distances or inside flags of points.
struct DistanceOptions {
  std::string mesh, points, output;
  bool signed_distance = false;
  bool inside = false;
  int rays = 3;
  double upper = 1e30;
};
int run_distance(const DistanceOptions& o);

}  // namespace hmesh::cli

namespace CLI {
class App;
}
namespace hmesh::cli {

/// `hmesh isocontour` and `hmesh level-set` (volume_cmd.cpp): adds both
/// subcommands to app; the returned function, called after parsing, runs the
/// chosen one and returns its exit code, or -1 if neither was chosen.
std::function<int()> add_volume_commands(CLI::App& app, const std::function<void(CLI::App*)>& add_threads);

}  // namespace hmesh::cli
