#pragma once
// The subcommands of the hmesh command. Each returns an exit code or throws one
// of the errors in common.h; main() maps exceptions to exit codes.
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

}  // namespace hmesh::cli
