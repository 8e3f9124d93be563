#pragma once
// Private: one maker per backend, each defined in its own source file.
#include "tsobs/synth/backend.hpp"

namespace tsobs::synth {
// ipopt: a plugin (plugin_abi.hpp, ipopt/ipopt_backend.cpp), loaded by backend.cpp.
std::unique_ptr<Backend> make_nlopt_backend();    // nlopt_backend.cpp
std::unique_ptr<Backend> make_barrier_backend();  // barrier_backend.cpp
}  // namespace tsobs::synth
