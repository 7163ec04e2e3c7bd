#pragma once
// The commands that need Embree or OpenVDB (distance, isocontour, level-set)
// live in a separate shared module, hmesh_cli_module.so, that the hmesh
// command loads with dlopen only when one of them runs. Loading OpenVDB and
// Embree costs about 60 ms of relocations and page faults at start-up, which
// every other command (and every `hmesh batch`) would otherwise pay.
//
// The command line of these commands is parsed in the hmesh binary (so help
// text and usage errors need no module); the parsed options cross into the
// module as one of the structs below. Both sides are built from these sources
// in one build, and the module checks kModuleAbi and the version string.
#include <string>

namespace hmesh::cli {

/// Bumped whenever an options struct or the entry point changes.
inline constexpr int kModuleAbi = 1;

/// The module's file name; installed in <libdir>/hmesh, and found beside the
/// hmesh binary in a build tree.
inline constexpr const char* kModuleFile = "hmesh_cli_module.so";

/// The one exported symbol of the module (extern "C"):
///   int hmesh_cli_module_run(int abi, const char* version, const char* command,
///                            const void* options);
/// command is "distance" (options: DistanceOptions), "isocontour"
/// (IsoOptions) or "level-set" (LevelSetOptions). It returns the command's
/// exit code; errors have already been printed as the one "hmesh: ..." line.
inline constexpr const char* kModuleEntry = "hmesh_cli_module_run";
using ModuleEntry = int (*)(int abi, const char* version, const char* command, const void* options);

// hmesh isocontour VOLUME -o MESH ... (volume_cmd.cpp).
struct IsoOptions {
  std::string input, output, dims, dtype;
  double tau = 0.0;
  bool dual = false, quads = false, low_inside = false, high_inside = false;
};

// hmesh level-set MESH -o GRID.vdb --voxel S [--half-width W] (volume_cmd.cpp).
struct LevelSetOptions {
  std::string input, output;
  double voxel = 0.0, half_width = 3.0;
};

// In the module (volume_cmd.cpp); they throw the errors of common.h.
int run_isocontour(const IsoOptions& o);
int run_level_set(const LevelSetOptions& o);

/// In the hmesh binary (module_loader.cpp): load the module (once) and run
/// command in it. Throws Failure when the module cannot be found or loaded,
/// or was built from other sources.
int run_module_command(const char* command, const void* options);

/// Print the current exception as the one "hmesh: ..." line and return its
/// exit code (UsageError 2, InputError 3, everything else 1). Call only
/// inside a catch block. Shared by main() and the module's entry point.
int report_current_exception();

}  // namespace hmesh::cli
