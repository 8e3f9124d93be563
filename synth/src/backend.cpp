#include "tsobs/synth/backend.hpp"

#include "backends.hpp"
#include "plugin_abi.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs::synth {

namespace {

/// Where libtsobs_ipopt.so may be (plugin_abi.hpp, README "Using tsobs from CMake"):
///  - $TSOBS_PLUGIN_DIR alone when it is set: the user's explicit choice (a program of their own,
///    an install moved after the build) is never replaced by another plugin behind their back;
///  - otherwise, in this order: next to the running program as installed (<bindir>/../<libdir>/tsobs),
///    the build tree that compiled this library, the install directory it was configured for.
/// A candidate that exists but is not this build's plugin is skipped and named in the error.
std::vector<std::string> plugin_candidates() {
  namespace fs = std::filesystem;
  std::vector<std::string> dirs;
  if (const char* dir = std::getenv("TSOBS_PLUGIN_DIR"); dir && *dir)
    return {(fs::path(dir) / TSOBS_IPOPT_PLUGIN_NAME).string()};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) dirs.push_back((exe.parent_path() / TSOBS_PLUGIN_EXE_RELDIR).lexically_normal().string());
  dirs.emplace_back(TSOBS_PLUGIN_BUILD_DIR);
  dirs.emplace_back(TSOBS_PLUGIN_INSTALL_DIR);
  std::vector<std::string> files;
  for (const std::string& d : dirs) {
    const std::string f = (fs::path(d) / TSOBS_IPOPT_PLUGIN_NAME).string();
    bool seen = false;
    for (const std::string& g : files) seen = seen || g == f;
    if (!seen) files.push_back(f);
  }
  return files;
}

plugin::MakeBackendFn load_ipopt_plugin() {
  std::string tried;
  for (const std::string& file : plugin_candidates()) {
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) {
      tried += "\n  " + file + ": not there";
      continue;
    }
    // RTLD_LOCAL: Ipopt's symbols stay the plugin's. Never closed once accepted: the backends it
    // makes run its code.
    void* h = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = dlerror();
      tried += "\n  " + file + ": " + (e ? e : "dlopen failed");
      continue;
    }
    auto id = reinterpret_cast<plugin::BuildIdFn>(dlsym(h, plugin::kBuildIdSymbol));
    auto make = reinterpret_cast<plugin::MakeBackendFn>(dlsym(h, plugin::kMakeIpoptSymbol));
    if (!id || !make) {
      tried += "\n  " + file + ": not a tsobs ipopt plugin (no " + plugin::kBuildIdSymbol + " / " +
               plugin::kMakeIpoptSymbol + ")";
      dlclose(h);
      continue;
    }
    if (std::strcmp(id(), TSOBS_BUILD_ID) != 0) {
      tried += "\n  " + file + ": made by another tsobs build (build id " + id() + ", this program's is " +
               TSOBS_BUILD_ID + ")";
      dlclose(h);
      continue;
    }
    return make;
  }
  throw BackendUnavailable(std::string("backend 'ipopt' is not available: its plugin ") + TSOBS_IPOPT_PLUGIN_NAME +
                           " was not loaded (TSOBS_PLUGIN_DIR names the directory that holds the one of this build; "
                           "tried:" + tried + ")");
}

/// ipopt_backend.cpp, through the plugin: loaded once, on first use (a failed load is retried).
std::unique_ptr<Backend> make_ipopt_backend() {
  static const plugin::MakeBackendFn make = load_ipopt_plugin();
  return std::unique_ptr<Backend>(make());
}

}  // namespace

std::vector<std::string> backend_names() { return {"ipopt", "nlopt", "barrier"}; }

std::unique_ptr<Backend> make_backend(const std::string& name) {
  if (name == "ipopt") return make_ipopt_backend();
  if (name == "nlopt") return make_nlopt_backend();
  if (name == "barrier") return make_barrier_backend();
  throw std::invalid_argument("unknown backend '" + name + "' (expected ipopt, nlopt or barrier)");
}

}  // namespace tsobs::synth
