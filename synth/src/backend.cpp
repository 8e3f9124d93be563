#include "tsobs/synth/backend.hpp"

#include "backends.hpp"

#include <cmath>
#include <stdexcept>

namespace tsobs::synth {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::NotRun: return "not_run";
    case SolveStatus::Optimal: return "optimal";
    case SolveStatus::Feasible: return "feasible";
    case SolveStatus::Infeasible: return "infeasible";
    case SolveStatus::Unbounded: return "unbounded";
    case SolveStatus::IterationLimit: return "iteration_limit";
    case SolveStatus::TimeLimit: return "time_limit";
    case SolveStatus::NumericalError: return "numerical_error";
  }
  return "unknown";
}

const char* to_string(StopReason r) {
  switch (r) {
    case StopReason::NotRun: return "not_run";
    case StopReason::GapBelowTolerance: return "gap_below_tolerance";
    case StopReason::GapBelowResidualTerm: return "gap_below_residual_term";
    case StopReason::CertifiedGap: return "certified_gap";
    case StopReason::BarrierParameter: return "barrier_parameter";
    case StopReason::FeasibilityProblem: return "feasibility_problem";
    case StopReason::NoFreeVariables: return "no_free_variables";
    case StopReason::Phase1Infeasible: return "phase1_infeasible";
    case StopReason::Phase1NoStrictInterior: return "phase1_no_strict_interior";
    case StopReason::Unbounded: return "unbounded";
    case StopReason::IterationLimit: return "iteration_limit";
    case StopReason::TimeLimit: return "time_limit";
    case StopReason::Stalled: return "stalled";
    case StopReason::FactorizationFailed: return "factorization_failed";
    case StopReason::Unsupported: return "unsupported";
    case StopReason::BackendReported: return "backend_reported";
  }
  return "unknown";
}

void SolverSettings::validate() const {
  if (!std::isfinite(tolerance) || tolerance <= 0.0 || tolerance >= 1.0)
    throw std::invalid_argument("solver tolerance must be in (0, 1), got " + std::to_string(tolerance));
  if (max_iterations <= 0)
    throw std::invalid_argument("max_iterations must be positive, got " + std::to_string(max_iterations));
  if (!(time_limit_s > 0.0))  // also rejects NaN
    throw std::invalid_argument("time limit must be positive, got " + std::to_string(time_limit_s));
  if (!x0.allFinite()) throw std::invalid_argument("starting point x0 has non-finite entries");
}

std::vector<std::string> backend_names() { return {"ipopt", "nlopt", "barrier"}; }

std::unique_ptr<Backend> make_backend(const std::string& name) {
  if (name == "ipopt") return make_ipopt_backend();
  if (name == "nlopt") return make_nlopt_backend();
  if (name == "barrier") return make_barrier_backend();
  throw std::invalid_argument("unknown backend '" + name + "' (expected ipopt, nlopt or barrier)");
}

}  // namespace tsobs::synth
