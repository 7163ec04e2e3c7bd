// The entry point of hmesh_cli_module.so (module.h): the commands that need
// Embree or OpenVDB, run on options that the hmesh binary has parsed.
#include <cstdio>
#include <cstring>

#include "commands.h"
#include "common.h"
#include "module.h"

extern "C" __attribute__((visibility("default"))) int hmesh_cli_module_run(int abi, const char* version,
                                                                           const char* command,
                                                                           const void* options) {
  using namespace hmesh::cli;
  try {
    // Options structs are only meaningful between sources of one build.
    if (abi != kModuleAbi || version == nullptr || std::strcmp(version, HMESH_VERSION) != 0)
      throw Failure(std::string(kModuleFile) + " is version " + HMESH_VERSION + " (module interface " +
                    std::to_string(kModuleAbi) + "), the hmesh command " + (version ? version : "?") +
                    " (" + std::to_string(abi) + "): reinstall hmesh");
    const std::string c = command ? command : "";
    if (c == "distance") return run_distance(*static_cast<const DistanceOptions*>(options));
    if (c == "isocontour") return run_isocontour(*static_cast<const IsoOptions*>(options));
    if (c == "level-set") return run_level_set(*static_cast<const LevelSetOptions*>(options));
    throw Failure(std::string(kModuleFile) + " has no command '" + c + "'");
  } catch (...) {
    return report_current_exception();
  }
}
