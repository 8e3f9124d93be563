// A plugin of "another build" for tests/cli/plugin.sh: the two entry points of the ipopt plugin
// (synth/src/plugin_abi.hpp) with a build id no tsobs build has. The loader must refuse it before
// calling anything else in it; the maker aborts so that a loader which did not would fail loudly.
#include <cstdlib>

extern "C" __attribute__((visibility("default"))) const char* tsobs_plugin_build_id() { return "foreign-build"; }
extern "C" __attribute__((visibility("default"))) void* tsobs_make_ipopt_backend() { std::abort(); }
