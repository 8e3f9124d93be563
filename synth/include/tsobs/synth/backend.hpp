#pragma once
// One interface for every backend (DESIGN.md §4). A backend's "success" is only a claim:
// verify/ decides.

#include "tsobs/synth/lmi.hpp"

#include <chrono>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tsobs::synth {

enum class SolveStatus {
  NotRun,              ///< "Solve was not called."
  Optimal,             ///< converged to the backend's tolerance
  Feasible,            ///< a point satisfying every block, not proven optimal
  Infeasible,          ///< the backend reports (local) infeasibility
  Unbounded,           ///< the objective decreases without bound (or a variable diverges)
  IterationLimit,
  TimeLimit,
  NumericalError,
};
const char* to_string(SolveStatus s);

/// Why a run stopped, in the barrier's terms (docs/design.md §4); ipopt and nlopt report
/// BackendReported and name their own reason in raw_status / raw_status_name.
enum class StopReason {
  NotRun,                  ///< "Solve was not called."
  GapBelowTolerance,       ///< primal–dual: complementarity <= tolerance·max(1, |cᵀx|), gap estimate within the residual allowance
  GapBelowResidualTerm,    ///< primal–dual: complementarity below the dual-residual term at its rounding floor
  CertifiedGap,            ///< the gap bound of an exactly dual-feasible correction <= tolerance·max(1, |cᵀx|)
  BarrierParameter,        ///< primal: m/t <= tolerance·max(1, |cᵀx|) at a centred point
  FeasibilityProblem,      ///< c = 0: the strictly feasible start is optimal
  NoFreeVariables,         ///< every variable fixed: only a feasibility check was made
  Phase1Infeasible,        ///< phase 1 proved s* > 0: no point satisfies every block with margin ε
  Phase1NoStrictInterior,  ///< phase 1 converged with s* >= 0 (within tolerance of 0)
  Unbounded,               ///< cᵀx fell without bound or a variable diverged
  IterationLimit,          ///< SolverSettings::max_iterations reached
  TimeLimit,               ///< SolverSettings::time_limit_s used up
  Stalled,                 ///< no more progress (rounding): the best point is returned
  FactorizationFailed,     ///< the Newton matrix (or a start point's block) could not be factorised
  Unsupported,             ///< the problem has bilinear terms, which this backend does not take
  BackendReported,         ///< ipopt / nlopt: see raw_status and raw_status_name
};
/// snake_case name ("gap_below_tolerance", ...).
const char* to_string(StopReason r);

struct SolverSettings {
  double tolerance = 1e-8;        ///< backend convergence tolerance (relative where it applies)
  int max_iterations = 3000;
  double time_limit_s = 600.0;    ///< wall-clock limit, honoured by every backend
  bool verbose = false;
  /// Starting point (size num_vars) or empty for the backend's default.
  Vec x0;
  /// Backend-specific: ipopt "mu_strategy"... ; nlopt "algorithm" (LD_SLSQP, LD_MMA, LD_CCSAQ);
  /// barrier "primal-dual" (default, also for "") or "primal" (B&V log-barrier).
  std::string algorithm;
  void validate() const;
};

struct SolveResult {
  SolveStatus status = SolveStatus::NotRun;
  std::string message = "Solve was not called.";
  std::string backend;
  int iterations = 0;
  double time_s = 0.0;
  double objective = kInf;
  Vec x;
  /// max_k λ_max(M_k(x)) at the returned x (<= −ε when every block holds with its margin).
  double worst_lambda_max = kInf;
  int raw_status = 0;             ///< the backend's own status code, as-is
  std::string raw_status_name;

  // ---- run information (barrier; left unknown by the other backends) ----
  /// Why the run stopped (ipopt, nlopt: BackendReported once they ran).
  StopReason stop_reason = StopReason::NotRun;
  /// Objective units: the duality-gap bound or estimate the stopping rule last used — primal–dual:
  /// complementarity + residual term at the returned x, or a certified gap; primal: m/t of the last
  /// completed centring. Set when phase 2 followed the central path (also at a limit or stall), NaN
  /// otherwise.
  double gap_bound = std::numeric_limits<double>::quiet_NaN();
  /// Objective units: Σ_k tr(X_k Z_k) + Σ w·slack of the returned x and its dual iterate (X, w).
  /// Set when phase 2 ran the primal–dual method to the end (not after a fallback to the primal
  /// method), NaN otherwise.
  double complementarity = std::numeric_limits<double>::quiet_NaN();
  /// Objective units per variable unit: ‖r‖∞ of the dual residual r = c + Σ_k tr(F_k· X_k) − w_l +
  /// w_u at the returned x; set as complementarity is.
  double dual_residual = std::numeric_limits<double>::quiet_NaN();
  /// Objective units: max_j |r_j|·max(1, |x_j|), the stopping rule's estimate of the residual's
  /// effect on the gap; set as complementarity is.
  double residual_term = std::numeric_limits<double>::quiet_NaN();
  /// gap_bound is the bound of an exactly dual-feasible correction (stop_reason CertifiedGap),
  /// not an estimate.
  bool gap_certified = false;
  /// Iterations of phase 1 (included in iterations); 0 when the start was strictly feasible.
  int phase1_iterations = 0;
  /// Phase 1's s (max_k λ_max(M_k(x)) + ε is at most s) at its last iterate, when phase 1 ran.
  std::optional<double> phase1_s;
  /// A proved lower bound on phase 1's optimum s* (> 0: no point satisfies every block with
  /// margin ε); set when phase 1 ended with an infeasibility claim.
  std::optional<double> phase1_s_lower;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual SolveResult solve(const Problem& problem, const SolverSettings& settings) = 0;
};

/// "ipopt", "nlopt", "barrier". Throws std::invalid_argument for an unknown name.
std::unique_ptr<Backend> make_backend(const std::string& name);
std::vector<std::string> backend_names();

}  // namespace tsobs::synth
