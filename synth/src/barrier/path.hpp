#pragma once
// The barrier's path-following loops (docs/design.md §4): the primal log-barrier method and the
// primal–dual method, on one internal problem from a strictly feasible point.

#include "step.hpp"
#include "tsobs/synth/backend.hpp"

#include <chrono>
#include <functional>
#include <string>

namespace tsobs::synth::barrier {

using Clock = std::chrono::steady_clock;

/// The limits of a solve and its iteration count, shared by its phases.
struct Run {
  const SolverSettings& settings;
  Clock::time_point start;
  int iterations = 0;
  bool time_up() const {
    return std::chrono::duration<double>(Clock::now() - start).count() > settings.time_limit_s;
  }
};

/// Phase 1's early stop, tested after every step: x is strictly feasible.
using StopAfterStep = std::function<bool(const Vec&)>;
/// Phase 1's infeasibility claim from a gap bound at x: a message, or empty for none.
using AfterCenter = std::function<std::string(const Vec&, double gap)>;

enum class PathOutcome { Converged, Stopped, Unbounded, IterationLimit, TimeLimit, Stalled, Singular, Infeasible };

struct PathReport {
  PathOutcome outcome = PathOutcome::Converged;
  double gap = kInf;    ///< m/t at the last completed centring (primal–dual: the gap estimate, a bound when r = 0)
  StopReason reason = StopReason::NotRun;  ///< Converged: which test passed
  std::string converged_by;  ///< primal–dual Converged: which test passed, with its numbers
  std::string detail;
};

/// The kind of gap the stopping rule is given.
enum class GapKind {
  BarrierParameter,  ///< primal: m/t at a centred point, a bound
  Estimate,          ///< primal–dual: complementarity plus the dual-residual term
  Certified,         ///< the bound of an exactly dual-feasible correction
};

/// What the stopping rule reads of an iterate, in objective units.
struct StopInput {
  GapKind kind = GapKind::Estimate;
  double objective = 0.0;       ///< cᵀx
  double gap = kInf;            ///< m/t, the complementarity, or the certified bound
  double bound = kInf;          ///< the gap bound: gap plus (Estimate) the residual term
  bool residual_floor = false;  ///< Estimate: the residual term has stopped falling and may stop the run
};

/// The stopping rule's decision.
struct StopDecision {
  StopReason reason = StopReason::NotRun;  ///< NotRun: go on
  double target = 0.0;    ///< tolerance·max(1, |cᵀx|), what the gap was compared with
  bool certify = false;   ///< Estimate, going on: the complementarity is within the tolerance and
                          ///< only the residual term is not, so an exact dual correction may close it
  bool stop() const { return reason != StopReason::NotRun; }
};

/// The one stopping rule of both loops (docs/design.md §4), given the iterate's measures.
/// BarrierParameter and Certified: stop when the gap is <= tolerance·max(1, |cᵀx|) (B&V §11.2.2:
/// m/t bounds cᵀx − p* at a centred point). Estimate: stop once the bound is within the residual
/// allowance (residual_slack times that target) and the complementarity is no longer what limits
/// it: below the target (GapBelowTolerance), or below the residual term bound − gap once that term
/// has stopped falling (GapBelowResidualTerm; at the rounding floor of r it does not fall with the
/// gap, so further iterations cannot lower the bound below it).
StopDecision check_termination(const StopInput& in, double tolerance, double residual_slack);

/// v with 6 significant digits (the messages' numbers).
std::string fmt(double v);

/// The path-following loop on one internal problem from a strictly feasible point.
/// `stop_after_step` ends the run early (phase 1: x strictly feasible); `after_center` may declare
/// infeasibility (phase 1: the lower bound s − m/t > 0) by returning a message.
PathReport follow_path(Barrier& bar, const IProblem& ip, Run& run, const StopAfterStep& stop_after_step,
                       const AfterCenter& after_center, const char* phase);

/// Primal–dual path following (HKM direction with Mehrotra's predictor–corrector; Helmberg,
/// Rendl, Vanderbei & Wolkowicz 1996, Kojima et al. 1997, Monteiro 1997 — what SDPA does) on the
/// same structured Newton matrix: B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹) is the barrier Hessian with
/// the dual iterate X_k in place of Z_k⁻¹/t, so sparsity, CHOLMOD and per-block cost are the
/// same. The primal iterate stays strictly feasible (step to a fraction τ of the boundary).
///
/// Gap estimate. With the dual residual r = c + Σ tr(F X) − w_l + w_u, for any feasible x*
///   cᵀx − p* <= Σ tr(X Z) + Σ w·slack + rᵀ(x − x*).
/// The run uses  bound = Σ tr(XZ) + Σ w·slack + max_j |r_j|·max(1, |x_j|) (residual_term), a
/// bound when r = 0 and an estimate otherwise: the residual term counts one variable at full
/// weight, each residual paired with its own variable (a sum over all of them would ask for
/// residuals below the rounding of r itself; ‖r‖∞·max(1, ‖x‖∞) would pair the residual of a
/// size-1 variable with a gain near its bound, and put the stop on a knife edge where the residual
/// is at its rounding floor). It stops (check_termination) when bound <= 100·tolerance·s,
/// s = max(1, |cᵀx|), and the gap Σ tr(XZ) + Σ w·slack is at most max(tolerance·s, bound − gap):
/// once the gap is below the residual term, which at the residual's rounding floor does not fall
/// with it, more iterations cannot lower the bound (that second branch only in phase 2, with the
/// term at least half its previous value and the last step not damped). When only the residual
/// term is too large it first tries an exact dual correction (Barrier::certified_gap). A plain
/// relative residual test is not enough: with P or the gains near 1e4 a small relative residual
/// still moves the claimed optimum far beyond the tolerance.
/// The run reports Stalled when neither the gap nor ‖r‖∞ has dropped by 10 % in
/// BarrierOptions::stall_iterations iterations, or the steps vanish; the backend then runs it once
/// more from a centred start (precenter) and, if that stalls too, finishes with the primal method.
///
/// Step collapse. When the affine direction can go less than BarrierOptions::collapse of the way
/// to the boundary, it is recomputed from the factor of B + δI, δ = damping·max_j B_jj (the
/// proximal or primal regularisation of Altman & Gondzio 1999), and kept if it goes further. Why:
/// near the optimum B has eigenvalues from ~1/μ (active blocks) down to ~μ/κ_P² (the flat face of
/// the optimum along P, with the gains following it, seen only by the far bound P ⪯ κ_P I);
/// rounding of the right-hand side along those directions is amplified by 1/curvature, and the
/// steps collapse at a constant gap. Directions with curvature below δ are numerically null in the
/// assembled B. Damping every iteration would leave a residual δ·dx spread over all variables,
/// which moves the objective beyond what the gap estimate says, so it is only the fallback, and the
/// stopping rule does not take its residual branch right after a damped step. Only near the end of
/// the path, gap <= sqrt(tolerance)·max(1, |cᵀx|), where the rounding floor is: a collapse far
/// from it is another matter, where damped directions leave a dual residual far above the
/// tolerance in the gains near κ_W (hence also the residual check where the direction is chosen).
/// When the damped direction is not kept, the plain direction and a fresh factor of B are used.
PathReport follow_path_pd(Barrier& bar, const IProblem& ip, Run& run, const StopAfterStep& stop_after_step,
                          const AfterCenter& after_center, const char* phase);

/// Damped Newton steps of the primal method at the start's t (initial_t) towards that point of
/// the central path: at most `max_steps`, fewer when the Newton decrement² falls below 1 or a
/// step is not taken; counted as iterations. What the primal–dual restart after a stall starts
/// from: the dual it then sets, μ·S⁻¹, has a far smaller residual than at a point that is not
/// centred. Returns the steps taken.
int precenter(Barrier& bar, const IProblem& ip, Run& run, int max_steps, const char* phase);

}  // namespace tsobs::synth::barrier
