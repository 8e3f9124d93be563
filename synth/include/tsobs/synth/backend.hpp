#pragma once
// One interface for every backend (docs/design.md §4). A backend's "success" is only a claim:
// verify/ decides.

#include "tsobs/synth/lmi.hpp"

#include <chrono>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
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

/// The barrier backend's method and tuning (docs/design.md §4). validate() names a field out of
/// its range (NaN is out of every range).
struct BarrierOptions {
  enum class Method {
    PrimalDual,  ///< HKM direction with Mehrotra's predictor–corrector (what SDPA does)
    Primal,      ///< the log-barrier method of Boyd & Vandenberghe 2004, ch. 11
  };
  /// The path-following method. Default PrimalDual: its iterations stay nearly flat in the rule
  /// count, while the primal method's central path crawls as the gains near their bound.
  Method method = Method::PrimalDual;

  // ---- the primal method ----
  /// t ← mu·t after each centring; > 1. Default 10: the fewest Newton steps on the lipschitz family
  /// of the values B&V suggest (10–50).
  double mu = 10.0;
  /// A centring ends when λ²/2 <= newton_tolerance (λ the Newton decrement); in (0, 1). Default
  /// 1e-10: B&V's ε_newton (Algorithm 9.5).
  double newton_tolerance = 1e-10;
  /// Below this λ², a decrement that did not halve ends the centring; in (0, 1). Default 1e-5: in
  /// the quadratic region λ² at least halves per step, so a decrement that does not is rounding.
  double decrement_floor = 1e-5;
  /// Armijo fraction of the backtracking line search; in (0, 0.5). Default 0.01: the least
  /// demanding of B&V's 0.01–0.3, which cuts the fewest steps.
  double armijo = 0.01;
  /// Step factor of the backtracking line search; in (0, 1). Default 0.5: halving, the middle of
  /// B&V's 0.1–0.8.
  double backtrack = 0.5;

  // ---- the primal–dual method ----
  /// Fraction of the step to the boundary that is taken; in (0, 1). Default 0.95: SDPA uses 0.9–0.95.
  double tau = 0.95;
  /// Stalled when neither the gap nor ‖r‖∞ has fallen by 10 % in this many iterations; >= 1.
  /// Default 15: about half the iterations of a benchmark row (18–54), so that a stuck run ends
  /// long before max_iterations.
  int stall_iterations = 15;
  /// Exact dual corrections tried per path when only the residual term keeps the gap estimate
  /// above its allowance; >= 0. Default 3: each costs one assembly and factorisation.
  int certify_attempts = 3;
  /// The gap estimate may exceed tolerance·max(1, |cᵀx|) by this factor through its residual term;
  /// >= 1. Default 100: the term counts one variable at full weight, a pessimistic estimate of
  /// rᵀ(x − x*).
  double residual_slack = 100.0;
  /// Near the end of the path, an affine step shorter than this fraction of the way to the boundary
  /// is recomputed from a damped factor; in [0, 1) (0: never). Default 0.05: fewer iterations than
  /// 0.01 where it binds (31 against 36 at r = 1024 of the synthetic family).
  double collapse = 0.05;
  /// The damped factor is of B + damping·max_j B_jj·I; in (0, 1). Default 1e-14: about 45 u·max B_jj,
  /// the curvature below which the assembled B cannot resolve a direction.
  double damping = 1e-14;

  // ---- both methods ----
  /// Steps shorter than this are a stall; in (0, 1). Default 1e-14: about 45 u, a step that moves
  /// x by a few units in the last place of the direction.
  double min_step = 1e-14;
  /// A step moves no variable by more than max_move·(1 + ‖x‖∞); > 0. Default 1e3: it binds only
  /// along a singular direction of the Newton matrix, whose regularised length is arbitrary.
  double max_move = 1e3;
  /// Unbounded when cᵀx < −unbounded·(1 + ‖c‖); > 0. Default 1e12: a decrease twelve orders
  /// beyond the scale of c is taken for one without bound.
  double unbounded = 1e12;
  /// Unbounded (a variable diverges) when ‖x‖∞ > diverged; > 0. Default 1e15: beyond it x has no
  /// correct digit left below 0.1.
  double diverged = 1e15;
  /// A variable that shares a block with at least this fraction of all variables is in the
  /// Newton matrix's dense border, eliminated by its Schur complement; in (0, 1]. Default 0.5:
  /// P and γ of the observer problems meet every rule's variables.
  double border_density = 0.5;
  /// At most this many border variables (the Schur complement is dense); >= 0 (0: no border).
  /// Default 64: it holds the observer problems' border (P and γ, n(n+1)/2 + 1 variables, and phase
  /// 1's s) up to n = 10 states.
  int border_max = 64;
  /// Iterative refinement steps of each Newton solve against the assembled matrix; >= 0. Default 2:
  /// recovers the directions a damped factor damps with curvature well above the damping.
  int refinement_steps = 2;
  /// Threads for the per-block work (the Newton matrix's block kernels, the directions, the
  /// block factorisations); >= 0, 0 = every core (OpenMP's default). Each block is formed by the
  /// same code whatever thread runs it, and the sums over blocks are taken in block order after
  /// the parallel part, so the iterates are bit-identical for every thread count.
  int threads = 0;

  void validate() const;
};

/// The ipopt backend's options.
struct IpoptOptions {
  enum class MuStrategy { Monotone, Adaptive };
  /// Ipopt's mu_strategy. Default Monotone: on this formulation (bounds L_jj >= 0) adaptive
  /// stopped at non-optimal points and took far more iterations (ipopt_backend.cpp, mu_strategy_name).
  MuStrategy mu_strategy = MuStrategy::Monotone;
  void validate() const;
};

/// The nlopt backend's options.
struct NloptOptions {
  enum class Algorithm { LD_SLSQP, LD_MMA, LD_CCSAQ };
  /// NLopt's local gradient algorithm for phase 2 (phase 1 always uses SLSQP). Default LD_SLSQP:
  /// the only one of the three that also reaches the feasible set from infeasible points.
  Algorithm algorithm = Algorithm::LD_SLSQP;
  void validate() const;
};

/// Where a running solve is, for a progress display (SolverSettings::progress).
struct SolveProgress {
  std::string stage;    ///< "phase 1", "phase 2" (barrier), or what the caller set (the α search)
  int iteration = 0;    ///< iterations of this solve so far
  double objective = 0.0;  ///< cᵀx at the current point
  double gap = 0.0;     ///< the barrier's gap bound (NaN where the backend has none)
  double elapsed_s = 0.0;  ///< since this solve started
};

struct SolverSettings {
  double tolerance = 1e-8;        ///< backend convergence tolerance (relative where it applies)
  int max_iterations = 3000;
  double time_limit_s = 600.0;    ///< wall-clock limit, honoured by every backend
  bool verbose = false;
  /// Called once per iteration by the barrier (from the thread that called solve); empty: none.
  /// It must not throw. The command line prints from it on stderr for long runs.
  std::function<void(const SolveProgress&)> progress;
  /// Starting point (size num_vars) or empty for the backend's default.
  Vec x0;
  BarrierOptions barrier;  ///< read by the barrier backend only
  IpoptOptions ipopt;      ///< read by the ipopt backend only
  NloptOptions nlopt;      ///< read by the nlopt backend only
  /// Throws std::invalid_argument naming the first field out of range (also the options').
  void validate() const;
};

/// Sets the algorithm of `backend` named as on the command line: barrier "primal-dual" |
/// "primal", ipopt "monotone" | "adaptive" (mu_strategy), nlopt "LD_SLSQP" | "LD_MMA" |
/// "LD_CCSAQ". An empty name leaves the settings as they are. Throws std::invalid_argument,
/// naming --algorithm and the accepted values, for another name, or naming the backend when it is
/// unknown.
void set_algorithm(SolverSettings& settings, const std::string& backend, const std::string& name);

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
  /// The dual point behind the result, one symmetric matrix per block of the problem
  /// (Problem::blocks order; a zero matrix for a block without variables): the barrier's
  /// primal–dual X_k, with its dual residual removed (the correction of the certified gap) where
  /// that stays in the cone. Phase 1's (Σ_k tr X_k = 1, its s-coefficient) when the run ended
  /// Infeasible in phase 1 (dual_phase1), phase 2's at the returned x when it ended Optimal or
  /// Feasible. Empty when there is none: ipopt, nlopt, the primal method, a stopped run. A
  /// certificate built from it is only a candidate: verify re-checks it.
  std::vector<Mat> dual;
  bool dual_phase1 = false;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual SolveResult solve(const Problem& problem, const SolverSettings& settings) = 0;
};

/// make_backend's error for a backend that exists but cannot run here: ipopt's plugin is missing,
/// not a library, or of another build (the message names every file tried). Not bad input, so
/// not std::invalid_argument (the CLI's exit 2); the CLI reports it as an error with exit 3.
struct BackendUnavailable : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// "ipopt", "nlopt", "barrier". Throws std::invalid_argument for an unknown name and
/// BackendUnavailable when ipopt's plugin cannot be loaded.
std::unique_ptr<Backend> make_backend(const std::string& name);
std::vector<std::string> backend_names();

}  // namespace tsobs::synth
