// hmesh convert, hmesh process and hmesh ops.
#include <cstdio>
#include <iostream>
#include <new>
#include <utility>

#include "commands.h"
#include "common.h"

namespace hmesh::cli {
namespace {


}  // namespace

int run_convert(const ConvertOptions& o) {
  check_output_extension(o.output);
  const Manifold m = load_input(o.input, nullptr);
  save_output(o.output, m);
  return kExitOk;
}

int run_process(const ProcessOptions& o, const OperationRegistry& registry) {
  // Parse every spec before touching the input: a typo in the last operation
  // is a usage error now, not after minutes of work.
  std::vector<std::pair<const Operation*, OpArgs>> steps;
  for (const std::string& spec : o.operations) {
    try {
      steps.push_back(registry.parse(spec));
    } catch (const InvalidArgument& e) {
      throw UsageError(e.what());
    }
  }
  check_output_extension(o.output);

  Stopwatch total;
  BuildReport report;
  Stopwatch clock;
  Manifold m = load_input(o.input, &report);
  const double load_s = clock.seconds();
  if (!o.json)
    std::fprintf(stderr, "hmesh: load %s: %.3f s (%zu vertices, %zu faces)\n", o.input.c_str(),
                 load_s, m.no_vertices(), m.no_faces());

  Json ops = Json::array();
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& [op, args] = steps[i];
    const std::string shown = args.values.empty() ? op->name : op->name + ":" + args.to_string();
    Stopwatch t;
    try {
      op->run(m, args);
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::exception& e) {
      throw Failure("operation " + std::to_string(i + 1) + " (" + shown + ") failed: " + e.what());
    }
    const double s = t.seconds();
    if (o.json) {
      Json j = Json::object();
      j["name"] = op->name;
      j["args"] = args.to_string();
      j["seconds"] = s;
      j["vertices"] = m.no_vertices();
      j["faces"] = m.no_faces();
      ops.push_back(std::move(j));
    } else {
      std::fprintf(stderr, "hmesh: [%zu/%zu] %s: %.3f s (%zu vertices, %zu faces)\n", i + 1,
                   steps.size(), shown.c_str(), s, m.no_vertices(), m.no_faces());
    }
  }

  clock = Stopwatch();
  save_output(o.output, m);
  const double save_s = clock.seconds();
  if (o.json) {
    Json j = Json::object();
    j["input"] = o.input;
    j["output"] = o.output;
    j["load_seconds"] = load_s;
    j["repairs"] = report_json(report);
    j["operations"] = std::move(ops);
    j["save_seconds"] = save_s;
    j["vertices"] = m.no_vertices();
    j["faces"] = m.no_faces();
    j["total_seconds"] = total.seconds();
    std::cout << j.dump() << '\n';
    std::cout.flush();
  } else {
    std::fprintf(stderr, "hmesh: save %s: %.3f s (total %.3f s)\n", o.output.c_str(), save_s,
                 total.seconds());
  }
  return kExitOk;
}

int run_ops(const OperationRegistry& registry, bool json) {
  if (json) {
    Json list = Json::array();
    for (const Operation& op : registry.all()) {
      Json j = Json::object();
      j["name"] = op.name;
      j["help"] = op.help;
      Json params = Json::array();
      for (const OpParam& p : op.params) {
        Json pj = Json::object();
        pj["name"] = p.name;
        pj["type"] = type_name(p.type);
        pj["default"] = p.default_value.empty() ? Json(nullptr) : Json(p.default_value);
        pj["required"] = p.default_value.empty();
        pj["help"] = p.help;
        params.push_back(std::move(pj));
      }
      j["params"] = std::move(params);
      list.push_back(std::move(j));
    }
    std::cout << Json{{"operations", std::move(list)}}.dump() << '\n';
    return kExitOk;
  }
  std::printf("Operations for `hmesh process IN -o OUT OP[:key=value,...]...`:\n");
  for (const Operation& op : registry.all()) {
    std::printf("\n  %s\n      %s\n", op.name.c_str(), op.help.c_str());
    for (const OpParam& p : op.params) {
      const std::string dflt = p.default_value.empty() ? "required" : "default " + p.default_value;
      std::printf("      %s (%s, %s)%s%s\n", p.name.c_str(), type_name(p.type), dflt.c_str(),
                  p.help.empty() ? "" : ": ", p.help.c_str());
    }
  }
  return kExitOk;
}

}  // namespace hmesh::cli
