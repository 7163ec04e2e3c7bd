// Finding and loading hmesh_cli_module.so (module.h) from the hmesh binary.
#include <dlfcn.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "common.h"
#include "module.h"

#ifndef HMESH_MODULE_RELDIR
#define HMESH_MODULE_RELDIR "../lib/hmesh"  // relative to the binary's folder
#endif

namespace hmesh::cli {
namespace {

// The folder of the running binary (through /proc/self/exe, so symlinks to it
// and relative invocations do not matter); empty if unknown.
std::string exe_dir() {
  std::vector<char> buf(4096);
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) return {};
  std::string p(buf.data(), static_cast<std::size_t>(n));
  const auto slash = p.find_last_of('/');
  return slash == std::string::npos ? std::string() : p.substr(0, slash);
}

ModuleEntry load_entry() {
  const std::string dir = exe_dir();
  if (dir.empty()) throw Failure(std::string("cannot find ") + kModuleFile + ": /proc/self/exe unreadable");
  // Installed layout first (<prefix>/bin/hmesh, <prefix>/<libdir>/hmesh/...),
  // then a build tree, where the module sits beside the binary.
  const std::string candidates[] = {dir + "/" HMESH_MODULE_RELDIR "/" + kModuleFile,
                                    dir + "/" + kModuleFile};
  std::string tried;
  for (const std::string& path : candidates) {
    if (::access(path.c_str(), F_OK) != 0) {
      tried += (tried.empty() ? "" : ", ") + path;
      continue;
    }
    // RTLD_LOCAL: its copies of the libraries' symbols stay its own.
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* err = ::dlerror();
      throw Failure(std::string("cannot load ") + path + ": " + (err ? err : "unknown error"));
    }
    void* sym = ::dlsym(handle, kModuleEntry);
    if (!sym) throw Failure(path + " has no " + kModuleEntry);
    return reinterpret_cast<ModuleEntry>(sym);
  }
  throw Failure(std::string("this command needs ") + kModuleFile + ", not found (looked for " + tried + ")");
}

}  // namespace

int run_module_command(const char* command, const void* options) {
  static const ModuleEntry entry = load_entry();
  return entry(kModuleAbi, HMESH_VERSION, command, options);
}

}  // namespace hmesh::cli
