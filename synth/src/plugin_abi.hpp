#pragma once
// Private: the interface between the synth library and the ipopt plugin (docs/design.md §9).
//
// The ipopt backend is built as a plugin, libtsobs_ipopt.so, that backend.cpp loads the first
// time the backend is asked for. Linked into every program, Ipopt and what it pulls in (MUMPS,
// SCOTCH, METIS, gfortran: ten shared libraries) cost each start of the program several
// milliseconds of dynamic loading, for a backend the default path (the barrier) never uses.
//
// The plugin exports two C functions, everything else in it is hidden (-fvisibility=hidden), so
// its own copies of lmi.cpp and solver_settings.cpp never interpose the program's:
//   const char* tsobs_plugin_build_id();   the TSOBS_BUILD_ID of the build that made it;
//   tsobs::synth::Backend* tsobs_make_ipopt_backend();   a new backend, deleted by the caller
//                                                         through its virtual destructor.
// The loader accepts a plugin only when its build id is the program's own: a plugin of another
// build (another source, other flags, another Eigen layout) would share objects of a different
// layout. The build id is made once per build tree (CMakeLists.txt) and kept in its cache.
#include "tsobs/synth/backend.hpp"

#define TSOBS_PLUGIN_EXPORT __attribute__((visibility("default")))

namespace tsobs::synth::plugin {
using BuildIdFn = const char* (*)();
using MakeBackendFn = Backend* (*)();
inline constexpr const char* kBuildIdSymbol = "tsobs_plugin_build_id";
inline constexpr const char* kMakeIpoptSymbol = "tsobs_make_ipopt_backend";
}  // namespace tsobs::synth::plugin
