// The hmesh command: batch processing of mesh files.
//
//   hmesh info FILE [--json]
//   hmesh convert IN OUT
//   hmesh process IN -o OUT [OP[:key=value,...]]...  [--json]
//   hmesh ops [--json]
//   hmesh distance MESH POINTS -o OUT [--signed | --inside [--rays N]] [--upper U]
//   hmesh batch MANIFEST --log RESULTS.jsonl [--jobs N] [--shard I/N] [--resume]
//               [--timeout S] [--ops OP...]
//   hmesh isocontour VOLUME -o MESH [--tau T] [--dual] [--quads]   (volume_cmd.cpp)
//   hmesh level-set MESH -o GRID.vdb --voxel S
//
// Exit codes: 0 success, 1 processing failure, 2 usage error, 3 unreadable or
// malformed input. No exception leaves main(); errors are one line on stderr
// starting with "hmesh: ".
#include <cstdio>
#include <exception>
#include <new>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "common.h"
#include "hmesh/threads.h"
#include "module.h"

namespace {

using namespace hmesh::cli;

int run(int argc, char** argv) {
  const hmesh::OperationRegistry registry = make_registry();

  CLI::App app{"hmesh: halfedge mesh batch processing (info, convert, process, ops, batch)", "hmesh"};
  app.set_version_flag("--version", HMESH_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 processing failure, 2 usage error, 3 unreadable or malformed "
      "input.");

  int threads = -1;  // not given: oneTBB's default (all cores)
  auto add_threads = [&](CLI::App* sub) {
    sub->add_option("--threads", threads, "Worker threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
  };
  add_threads(&app);

  InfoOptions info;
  CLI::App* info_cmd = app.add_subcommand("info", "Summarize a mesh file");
  info_cmd->add_option("file", info.file, "Mesh file (.obj .off .ply .x3d .stl)")->required();
  info_cmd->add_flag("--json", info.json, "Print one JSON object instead of text");
  add_threads(info_cmd);

  ConvertOptions convert;
  CLI::App* convert_cmd = app.add_subcommand("convert", "Convert a mesh file to another format");
  convert_cmd->add_option("input", convert.input, "Input mesh file")->required();
  convert_cmd->add_option("output", convert.output, "Output file; format from its extension")
      ->required();
  add_threads(convert_cmd);

  ProcessOptions process;
  CLI::App* process_cmd =
      app.add_subcommand("process", "Load a mesh, run operations in order, save the result");
  process_cmd->add_option("input", process.input, "Input mesh file")->required();
  process_cmd->add_option("-o,--output", process.output, "Output file; format from its extension")
      ->required();
  process_cmd->add_option("operations", process.operations,
                          "Operations to run in order: NAME or NAME:key=value,key=value "
                          "(see `hmesh ops`)");
  process_cmd->add_flag("--json", process.json,
                        "Print a JSON summary (timings, counts) on stdout instead of the log "
                        "on stderr");
  add_threads(process_cmd);

  bool ops_json = false;
  CLI::App* ops_cmd = app.add_subcommand("ops", "List the operations `process` can run");
  ops_cmd->add_flag("--json", ops_json, "Print the list as JSON");
  add_threads(ops_cmd);

  BatchOptions batch;
  CLI::App* batch_cmd = app.add_subcommand(
      "batch", "Run operations on every mesh of a manifest, each in its own process");
  batch_cmd->add_option("manifest", batch.manifest,
                        "JSON lines {\"input\": PATH, \"output\": PATH, \"ops\": [...]}, or "
                        "one path per line; relative paths are relative to its folder")
      ->required();
  batch_cmd->add_option("--log", batch.log, "Results, one JSON line per item")->required();
  batch_cmd->add_option("-j,--jobs", batch.jobs, "Items run at once (0 = one per core)")
      ->check(CLI::NonNegativeNumber);
  batch_cmd->add_option("--shard", batch.shard, "I/N: only items whose index % N == I");
  batch_cmd->add_flag("--resume", batch.resume,
                      "Skip items already in the log and append to it (else it is truncated)");
  batch_cmd->add_option("--timeout", batch.timeout, "Seconds per item, then killed (0 = none)")
      ->check(CLI::NonNegativeNumber);
  batch_cmd->add_option("--ops", batch.ops,
                        "Operations for items that list none (text manifests)");
  add_threads(batch_cmd);

  DistanceOptions distance;
  CLI::App* distance_cmd = app.add_subcommand(
      "distance", "Distance (or inside flag) of every point of a file to a mesh");
  distance_cmd->add_option("mesh", distance.mesh, "Mesh file")->required();
  distance_cmd->add_option("points", distance.points, "Points: text lines \"x y z\" or .npy N x 3 float32/float64")
      ->required();
  distance_cmd->add_option("-o,--output", distance.output, "One value per line, or .npy by the extension")
      ->required();
  distance_cmd->add_flag("--signed", distance.signed_distance, "Signed distance (negative inside)");
  distance_cmd->add_flag("--inside", distance.inside, "1 inside, 0 outside, by ray casting");
  distance_cmd->add_option("--rays", distance.rays, "Rays per point for --inside (default 3)");
  distance_cmd->add_option("--upper", distance.upper, "Distances beyond this are clamped to it");
  add_threads(distance_cmd);

  const std::function<int()> run_volume = add_volume_commands(app, add_threads);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help/version to stdout, errors to stderr
    return rc == 0 ? kExitOk : kExitUsage;
  }

  // batch forks its children before any oneTBB use; they set the thread count.
  if (*batch_cmd) {
    batch.threads = threads;
    return run_batch(batch, registry);
  }
  if (threads >= 0) hmesh::set_num_threads(threads);

  if (*info_cmd) return run_info(info);
  if (*convert_cmd) return run_convert(convert);
  if (*process_cmd) return run_process(process, registry);
  if (*ops_cmd) return run_ops(registry, ops_json);
  if (*distance_cmd) return run_module_command("distance", &distance);  // module.h
  if (const int rc = run_volume(); rc >= 0) return rc;
  return kExitUsage;  // unreachable: require_subcommand(1)
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (...) {
    return report_current_exception();
  }
}
