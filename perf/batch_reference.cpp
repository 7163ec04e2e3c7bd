// hmesh_batch_reference MANIFEST [--info]: the in-process reference for the
// cost of `hmesh batch` (perf/batch_speed). Runs the same work as the batch
// runner on every item of a JSON-lines manifest ({"input", "output", "ops"}),
// one after another in this one process, through the same code the hmesh
// command uses (load_input, the operation registry, save_output): load, the
// operations in order, save. With --info it also computes the two `hmesh info`
// summaries per item that the batch log holds (before and after the
// operations). Prints one JSON line: items, failed, seconds (wall time).
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "commands.h"
#include "common.h"

namespace {

struct Item {
  std::string input, output;
  std::vector<std::string> ops;
};

std::vector<Item> read_manifest(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  auto resolve = [&](const std::string& p) {
    return p.empty() || std::filesystem::path(p).is_absolute() ? p : (dir / p).string();
  };
  std::vector<Item> items;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto j = hmesh::cli::Json::parse(line);
    Item it;
    it.input = resolve(j.at("input").get<std::string>());
    if (j.contains("output") && j["output"].is_string()) it.output = resolve(j["output"].get<std::string>());
    if (j.contains("ops"))
      for (const auto& op : j["ops"]) it.ops.push_back(op.get<std::string>());
    items.push_back(std::move(it));
  }
  return items;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3 || (argc == 3 && std::string(argv[2]) != "--info")) {
    std::fprintf(stderr, "usage: hmesh_batch_reference MANIFEST [--info]\n");
    return 2;
  }
  const bool with_info = argc == 3;
  try {
    const std::vector<Item> items = read_manifest(argv[1]);
    const hmesh::OperationRegistry registry = hmesh::cli::make_registry();
    std::size_t failed = 0;
    double info_chars = 0;  // keeps the summaries from being optimised away
    const auto t0 = std::chrono::steady_clock::now();
    for (const Item& it : items) {
      try {
        hmesh::BuildReport report;
        const auto tl = std::chrono::steady_clock::now();
        hmesh::Manifold m = hmesh::cli::load_input(it.input, &report);
        const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tl).count();
        if (with_info) info_chars += hmesh::cli::info_json(it.input, m, report, load_s).dump().size();
        for (const std::string& spec : it.ops) registry.run(m, spec);
        if (with_info) info_chars += hmesh::cli::info_json(it.output, m, report, load_s).dump().size();
        if (!it.output.empty()) {
          const auto parent = std::filesystem::path(it.output).parent_path();
          std::error_code ec;
          if (!parent.empty()) std::filesystem::create_directories(parent, ec);
          hmesh::cli::save_output(it.output, m);
        }
      } catch (const std::exception& e) {
        ++failed;
      }
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("{\"items\": %zu, \"failed\": %zu, \"seconds\": %.6f, \"info\": %s, \"info_chars\": %.0f}\n",
                items.size(), failed, s, with_info ? "true" : "false", info_chars);
    return failed ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hmesh_batch_reference: %s\n", e.what());
    return 3;
  }
}
