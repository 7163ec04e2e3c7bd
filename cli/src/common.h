#pragma once
// Shared pieces of the hmesh command: exit codes, the errors that map to them,
// loading and saving with the right error class, timing, JSON helpers.
#include <chrono>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "hmesh/build.h"
#include "hmesh/manifold.h"

namespace hmesh::cli {

// Exit codes (documented in the README).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // an operation threw, or the output could not be written
inline constexpr int kExitUsage = 2;    // bad command line, unknown operation or parameter
inline constexpr int kExitInput = 3;    // unreadable or malformed input file

/// Bad command line content found after CLI11 parsing (exit 2).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// The input could not be read; what() is "FILE:LINE: reason" (exit 3).
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// Processing failed (exit 1); what() says which step.
struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Key order in our JSON is the documented order, not alphabetical.
using Json = nlohmann::ordered_json;

/// hmesh::load, with every error turned into InputError (bad_alloc passes).
Manifold load_input(const std::string& path, BuildReport* report);
/// hmesh::save, with every error turned into Failure (bad_alloc passes).
void save_output(const std::string& path, const Manifold& m);
/// UsageError unless path ends in an extension hmesh::save knows, so that a
/// long pipeline does not run only to fail at the end.
void check_output_extension(const std::string& path);

/// The BuildReport as a JSON object: every counter, messages, changed.
Json report_json(const BuildReport& r);

/// What `hmesh info --json` prints for mesh m loaded from file (shared with
/// `hmesh batch`, whose info_before/info_after have exactly these keys).
Json info_json(const std::string& file, const Manifold& m, const BuildReport& report,
               double load_seconds);

class Stopwatch {
 public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }
 private:
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

}  // namespace hmesh::cli
