#include "common.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <exception>
#include <new>

#include "hmesh/errors.h"
#include "hmesh/io.h"
#include "module.h"

namespace hmesh::cli {

Manifold load_input(const std::string& path, BuildReport* report) {
  try {
    return load(path, report);
  } catch (const IoError& e) {
    throw InputError(e.what());  // already "FILE:LINE: reason"
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    // A loader should only throw IoError; anything else is still about this file.
    throw InputError(path + ": " + e.what());
  }
}

void save_output(const std::string& path, const Manifold& m) {
  try {
    save(path, m);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const IoError& e) {
    throw Failure(std::string("cannot write ") + e.what());
  } catch (const std::exception& e) {
    throw Failure("cannot write " + path + ": " + e.what());
  }
}

void check_output_extension(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  std::string ext;
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) {
    ext = path.substr(dot + 1);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  }
  for (const char* known : {"obj", "off", "ply", "x3d", "stl"})
    if (ext == known) return;
  throw UsageError("output " + path + ": unknown extension (use .obj, .off, .ply, .x3d or .stl)");
}

Json report_json(const BuildReport& r) {
  Json j = Json::object();
  j["input_vertices"] = r.input_vertices;
  j["input_faces"] = r.input_faces;
  j["dropped_bad_index"] = r.dropped_bad_index;
  j["dropped_degenerate"] = r.dropped_degenerate;
  j["dropped_duplicate"] = r.dropped_duplicate;
  j["dropped_nonmanifold"] = r.dropped_nonmanifold;
  j["flipped_faces"] = r.flipped_faces;
  j["merged_repeated_corners"] = r.merged_repeated_corners;
  j["cut_edges"] = r.cut_edges;
  j["split_vertices"] = r.split_vertices;
  j["isolated_vertices"] = r.isolated_vertices;
  j["messages"] = r.messages;
  j["changed"] = r.changed();
  return j;
}

namespace {
// Exactly one line, whatever the message holds.
void error_line(std::string msg) {
  for (char& c : msg)
    if (c == '\n' || c == '\r') c = ' ';
  std::fprintf(stderr, "hmesh: %s\n", msg.c_str());
}
}  // namespace

int report_current_exception() {
  try {
    throw;
  } catch (const UsageError& e) {
    error_line(e.what());
    return kExitUsage;
  } catch (const InputError& e) {
    error_line(e.what());
    return kExitInput;
  } catch (const Failure& e) {
    error_line(e.what());
    return kExitFailure;
  } catch (const std::bad_alloc&) {
    error_line("out of memory");
    return kExitFailure;
  } catch (const std::exception& e) {
    error_line(e.what());
    return kExitFailure;
  } catch (...) {
    error_line("unknown error");
    return kExitFailure;
  }
}

}  // namespace hmesh::cli
