// The backends' shared vocabulary (backend.hpp): the status names and the validation of the
// settings. Compiled into the ipopt plugin too (synth/CMakeLists.txt), which uses the same checks.
#include "tsobs/synth/backend.hpp"

#include <cmath>
#include <initializer_list>
#include <sstream>
#include <utility>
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

namespace {

/// Throws std::invalid_argument "<field> must be <range>, got <value>" unless ok (every
/// comparison with NaN is false, so the callers' tests reject it).
void require(bool ok, const char* field, const char* range, double value) {
  if (ok) return;
  std::ostringstream os;
  os << field << " must be " << range << ", got " << value;
  throw std::invalid_argument(os.str());
}

/// Sets `field` to the choice called `name`; throws naming --algorithm and the choices.
template <class E>
void choose(E& field, const std::string& name, const std::string& backend,
            std::initializer_list<std::pair<const char*, E>> choices) {
  std::string accepted;
  std::size_t i = 0;
  for (const auto& [choice, value] : choices) {
    if (name == choice) {
      field = value;
      return;
    }
    accepted += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + std::string(choice);
    ++i;
  }
  throw std::invalid_argument("--algorithm '" + name + "' is not one of the " + backend + " backend's algorithms (expected " +
                              accepted + ")");
}

}  // namespace

void BarrierOptions::validate() const {
  require(method == Method::PrimalDual || method == Method::Primal, "BarrierOptions::method",
          "PrimalDual or Primal", static_cast<double>(method));
  require(mu > 1.0 && mu < kInf, "BarrierOptions::mu", "> 1 and finite", mu);
  require(newton_tolerance > 0.0 && newton_tolerance < 1.0, "BarrierOptions::newton_tolerance", "in (0, 1)", newton_tolerance);
  require(decrement_floor > 0.0 && decrement_floor < 1.0, "BarrierOptions::decrement_floor", "in (0, 1)", decrement_floor);
  require(armijo > 0.0 && armijo < 0.5, "BarrierOptions::armijo", "in (0, 0.5)", armijo);
  require(backtrack > 0.0 && backtrack < 1.0, "BarrierOptions::backtrack", "in (0, 1)", backtrack);
  require(tau > 0.0 && tau < 1.0, "BarrierOptions::tau", "in (0, 1)", tau);
  require(stall_iterations >= 1, "BarrierOptions::stall_iterations", ">= 1", stall_iterations);
  require(certify_attempts >= 0, "BarrierOptions::certify_attempts", ">= 0", certify_attempts);
  require(residual_slack >= 1.0 && residual_slack < kInf, "BarrierOptions::residual_slack", ">= 1 and finite", residual_slack);
  require(collapse >= 0.0 && collapse < 1.0, "BarrierOptions::collapse", "in [0, 1)", collapse);
  require(damping > 0.0 && damping < 1.0, "BarrierOptions::damping", "in (0, 1)", damping);
  require(min_step > 0.0 && min_step < 1.0, "BarrierOptions::min_step", "in (0, 1)", min_step);
  require(max_move > 0.0 && max_move < kInf, "BarrierOptions::max_move", "> 0 and finite", max_move);
  require(unbounded > 0.0 && unbounded < kInf, "BarrierOptions::unbounded", "> 0 and finite", unbounded);
  require(diverged > 0.0 && diverged < kInf, "BarrierOptions::diverged", "> 0 and finite", diverged);
  require(border_density > 0.0 && border_density <= 1.0, "BarrierOptions::border_density", "in (0, 1]", border_density);
  require(border_max >= 0, "BarrierOptions::border_max", ">= 0", border_max);
  require(refinement_steps >= 0, "BarrierOptions::refinement_steps", ">= 0", refinement_steps);
  require(threads >= 0 && threads <= 4096, "BarrierOptions::threads", "in [0, 4096] (0: every core)", threads);
}

void IpoptOptions::validate() const {
  require(mu_strategy == MuStrategy::Monotone || mu_strategy == MuStrategy::Adaptive, "IpoptOptions::mu_strategy",
          "Monotone or Adaptive", static_cast<double>(mu_strategy));
}

void NloptOptions::validate() const {
  require(algorithm == Algorithm::LD_SLSQP || algorithm == Algorithm::LD_MMA || algorithm == Algorithm::LD_CCSAQ,
          "NloptOptions::algorithm", "LD_SLSQP, LD_MMA or LD_CCSAQ", static_cast<double>(algorithm));
}

void set_algorithm(SolverSettings& settings, const std::string& backend, const std::string& name) {
  if (name.empty()) return;
  using M = BarrierOptions::Method;
  using Mu = IpoptOptions::MuStrategy;
  using A = NloptOptions::Algorithm;
  if (backend == "barrier")
    choose(settings.barrier.method, name, backend, {{"primal-dual", M::PrimalDual}, {"primal", M::Primal}});
  else if (backend == "ipopt")
    choose(settings.ipopt.mu_strategy, name, backend, {{"monotone", Mu::Monotone}, {"adaptive", Mu::Adaptive}});
  else if (backend == "nlopt")
    choose(settings.nlopt.algorithm, name, backend,
           {{"LD_SLSQP", A::LD_SLSQP}, {"LD_MMA", A::LD_MMA}, {"LD_CCSAQ", A::LD_CCSAQ}});
  else
    throw std::invalid_argument("--algorithm '" + name + "' given for the unknown backend '" + backend +
                                "' (expected ipopt, nlopt or barrier)");
}

void SolverSettings::validate() const {
  if (!std::isfinite(tolerance) || tolerance <= 0.0 || tolerance >= 1.0)
    throw std::invalid_argument("solver tolerance must be in (0, 1), got " + std::to_string(tolerance));
  if (max_iterations <= 0)
    throw std::invalid_argument("max_iterations must be positive, got " + std::to_string(max_iterations));
  if (!(time_limit_s > 0.0))  // also rejects NaN
    throw std::invalid_argument("time limit must be positive, got " + std::to_string(time_limit_s));
  if (!x0.allFinite()) throw std::invalid_argument("starting point x0 has non-finite entries");
  barrier.validate();
  ipopt.validate();
  nlopt.validate();
}

}  // namespace tsobs::synth
