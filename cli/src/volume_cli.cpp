// The command line of `hmesh isocontour` and `hmesh level-set` (see
// volume_cmd.cpp for what they do). They run in hmesh_cli_module.so (module.h),
// so that the hmesh binary does not load OpenVDB.
#include <memory>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "module.h"

namespace hmesh::cli {

std::function<int()> add_volume_commands(CLI::App& app, const std::function<void(CLI::App*)>& add_threads) {
  auto iso = std::make_shared<IsoOptions>();
  CLI::App* iso_cmd = app.add_subcommand("isocontour", "Polygonize an isosurface of a volume (.vdb or raw)");
  iso_cmd->add_option("volume", iso->input, "A .vdb file, or a raw file with --dims and --dtype")->required();
  iso_cmd->add_option("-o,--output", iso->output, "Output mesh; format from its extension")->required();
  iso_cmd->add_option("--tau", iso->tau, "Isovalue (default 0)");
  iso_cmd->add_flag("--dual", iso->dual, "Dual connectivity (one vertex per cell) instead of marching cubes");
  iso_cmd->add_flag("--quads", iso->quads, "Keep polygons (quads in --dual mode) instead of triangles");
  iso_cmd->add_flag("--low-inside", iso->low_inside, "Values below tau are inside (default for level sets)");
  iso_cmd->add_flag("--high-inside", iso->high_inside, "Values above tau are inside (default for raw volumes)");
  iso_cmd->add_option("--dims", iso->dims, "Raw volume size X,Y,Z (x fastest)");
  iso_cmd->add_option("--dtype", iso->dtype, "Raw voxel type: uint8, uint16, float32 or float64 (little-endian)");
  add_threads(iso_cmd);

  auto ls = std::make_shared<LevelSetOptions>();
  CLI::App* ls_cmd = app.add_subcommand("level-set", "Make a narrow-band signed distance .vdb of a closed mesh");
  ls_cmd->add_option("mesh", ls->input, "Input mesh file")->required();
  ls_cmd->add_option("-o,--output", ls->output, "Output .vdb file")->required();
  ls_cmd->add_option("--voxel", ls->voxel, "Voxel size in mesh units")->required();
  ls_cmd->add_option("--half-width", ls->half_width, "Band half width in voxels (default 3)");
  add_threads(ls_cmd);

  return [iso, iso_cmd, ls, ls_cmd]() -> int {
    if (*iso_cmd) return run_module_command("isocontour", iso.get());
    if (*ls_cmd) return run_module_command("level-set", ls.get());
    return -1;
  };
}

}  // namespace hmesh::cli
