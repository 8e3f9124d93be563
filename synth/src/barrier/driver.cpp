// Structured log-barrier backend "barrier" (docs/design.md §4): interior-point path following on
// the LMI problem of lmi.hpp, with the Newton matrix assembled sparse and factorised by CHOLMOD.
// This file is the driver: phase 1 and phase 2, and the result. Two methods share the structured
// machinery (BarrierOptions::method, as the command line names them):
//
// "primal" — the primal log-barrier method of Boyd & Vandenberghe 2004, ch. 11. Follows the
// central path of
//   f_t(x) = t cᵀx − Σ_k log det Z_k(x) − Σ_j [log(x_j − l_j) + log(u_j − x_j)],
//   Z_k(x) = −M_k(x) − εI,
// for t ← μt (μ = 10), each centring by damped Newton with a backtracking line search that
// keeps every Z_k positive definite (its Cholesky succeeds) and every finite bound strict.
// Stopping rule: after centring at t, (Z_k⁻¹/t) is dual feasible and cᵀx − p* <= m/t with
// m = Σ_k size(Z_k) + number of finite bounds (the barrier parameter; B&V §11.2.2); stop when
//   m/t <= tolerance · max(1, |cᵀx|).
// A centring ends when the Newton decrement satisfies λ²/2 <= 1e-10 (or λ² stops shrinking
// below 1e-5, the rounding floor at large t: quadratic convergence would have divided it).
//
// "primal-dual" (the default) — the same Newton matrix with the dual iterate X_k in place of
// Z_k⁻¹/t: B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹), the HKM direction with Mehrotra's
// predictor–corrector (Helmberg–Rendl–Vanderbei–Wolkowicz 1996, Kojima–Shindoh–Hara 1997,
// Monteiro 1997; what SDPA does), x kept strictly feasible. B is formed as a Gram matrix of
// H_i = L⁻¹ F_i R (Z = L Lᵀ, X = R Rᵀ) and X dZ Z⁻¹ of the direction from the same factors, so
// that near the optimum, where Z⁻¹ ~ 1/μ, B dx = rhs still means dual feasibility of the step
// up to rounding relative to those factors (gram_kernel; the first iteration of a phase, which
// reuses the barrier Hessian, is the exception, harmless at the starting μ0; so is a damped
// direction (BarrierOptions::collapse), which solves B dx = rhs only approximately). Stopping
// rule (check_termination): the gap Σ_k tr(X_k Z_k) + Σ w·slack <= tolerance·max(1, |cᵀx|) — or
// below the effect of the dual residual, once that has stopped falling — with the dual residual
// r = c + Σ_k tr(F_k· X_k) − w_l + w_u small enough that its effect, estimated as
// max_j |r_j|·max(1, |x_j|), is below 100·tolerance·max(1, |cᵀx|). A stall close to that returns
// the best point as Feasible with its gap bound; a stall far from it restarts with the primal
// method. Where the affine step collapses (< BarrierOptions::collapse of the way to the
// boundary), the direction is recomputed from a damped factor of the Newton matrix
// (BarrierOptions::damping).
// Why it is the default: the primal method's Newton steps grow with the rule count — its central
// path crawls as the gains approach their bound κ_W — while the primal–dual iterations stay
// nearly flat, each costing about one structured assembly, for the same optimum (numbers in
// benchmarks/results/barrier-notes.md). The primal method stays available ("primal"): its m/t
// needs no dual residual, and it is the fallback when the primal–dual run fails far from the
// tolerance.
//
// Phase 1 (B&V §11.4.1), with the chosen method, finds a strictly feasible start: minimise s
// subject to M_k(x) − sI ⪯ −εI, from x0 (settings.x0 or 0, pushed inside the bounds) and
// s0 = max_k λ_max(M_k(x0)) + ε + max(1, 0.1|·|). It stops as soon as x is strictly feasible
// with a margin relative to s: s < 0, or Z_k(x) ≻ s·I for every block (feasible_without_s). Its
// optimum obeys s* >= s − gap (m₁/t for primal; for primal–dual the gap Σ tr(X'Z) of an exactly
// dual-feasible correction X' of X, Barrier::certified_gap — its gap estimate only decides when
// to compute it); when that lower bound is > 0, or phase 1 has converged with s >= 0, no point
// has margin ε: Infeasible, with s* in the message, and worst_lambda_max (>= s* − ε) at the
// returned least-infeasible x.
//
// The Newton matrix's structure and cost: newton_matrix.hpp; its factorisation: linear_system.hpp
// and border.hpp.
//
// Unboundedness: cᵀx below −unbounded·(1 + ‖c‖) or ‖x‖∞ above diverged (BarrierOptions, 1e12
// and 1e15 by default) along the iterates → Unbounded;
// a variable no block sees, with c pushing it to an infinite bound, is reported up front.
// Bilinear terms (the α·P of max-alpha) make the problem non-convex: the backend returns
// NumericalError with the message "barrier backend: affine problems only; use ipopt for
// max-alpha" rather than throwing, because the problem itself is valid input — it is the call
// that cannot be served (an outcome of the call, not bad input).
// iterations = Newton steps (primal) or primal–dual iterations, phase 1 included.

#include "../backends.hpp"
#include "path.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs::synth {
namespace barrier {
namespace {

/// raw_status of the barrier backend.
enum class BarrierCode : int {
  Converged = 0,            ///< gap bound below tolerance
  PhaseOneInfeasible = 1,   ///< phase-1 lower bound s* > 0
  NoStrictInterior = 2,     ///< phase 1 converged with s* >= 0 (within tolerance of 0)
  Unbounded = 3,            ///< cᵀx below −unbounded·(1 + ‖c‖) or a variable diverges
  IterationLimit = 4,
  TimeLimit = 5,
  Stalled = 6,              ///< the line search found no decrease (rounding at large t)
  FactorizationFailed = 7,  ///< Newton matrix not positive definite even when regularised
  BilinearUnsupported = 8,
  TrivialProblem = 9,       ///< no free variable: only a feasibility check was made
};

const char* code_name(BarrierCode c) {
  switch (c) {
    case BarrierCode::Converged: return "converged";
    case BarrierCode::PhaseOneInfeasible: return "phase1_infeasible";
    case BarrierCode::NoStrictInterior: return "no_strict_interior";
    case BarrierCode::Unbounded: return "unbounded";
    case BarrierCode::IterationLimit: return "iteration_limit";
    case BarrierCode::TimeLimit: return "time_limit";
    case BarrierCode::Stalled: return "line_search_stalled";
    case BarrierCode::FactorizationFailed: return "factorization_failed";
    case BarrierCode::BilinearUnsupported: return "bilinear_unsupported";
    case BarrierCode::TrivialProblem: return "no_free_variables";
  }
  return "unknown";
}

/// Start point strictly inside the bounds: x0 where it is, else a step in from the violated
/// bound (scaled to the bound's magnitude, at most half the interval).
Vec interior_start(const Problem& pb, const Vec& x0) {
  Vec x = x0.size() == pb.num_vars() ? x0 : Vec::Zero(pb.num_vars());
  for (int j = 0; j < pb.num_vars(); ++j) {
    const double l = pb.vars[j].lower;
    const double u = pb.vars[j].upper;
    if (l == u) {
      x(j) = l;
      continue;
    }
    const double half = 0.5 * (u - l);  // +inf when a bound is infinite
    if (!(x(j) > l)) x(j) = l + std::min(std::max(1.0, 1e-3 * std::abs(l)), half);
    if (!(x(j) < u)) x(j) = u - std::min(std::max(1.0, 1e-3 * std::abs(u)), half);
  }
  return x;
}

/// The stop reason of a raw code; Converged has several (the caller sets it).
StopReason reason_of(BarrierCode c) {
  switch (c) {
    case BarrierCode::Converged: return StopReason::NotRun;
    case BarrierCode::PhaseOneInfeasible: return StopReason::Phase1Infeasible;
    case BarrierCode::NoStrictInterior: return StopReason::Phase1NoStrictInterior;
    case BarrierCode::Unbounded: return StopReason::Unbounded;
    case BarrierCode::IterationLimit: return StopReason::IterationLimit;
    case BarrierCode::TimeLimit: return StopReason::TimeLimit;
    case BarrierCode::Stalled: return StopReason::Stalled;
    case BarrierCode::FactorizationFailed: return StopReason::FactorizationFailed;
    case BarrierCode::BilinearUnsupported: return StopReason::Unsupported;
    case BarrierCode::TrivialProblem: return StopReason::NoFreeVariables;
  }
  return StopReason::NotRun;
}

void set_status(SolveResult& r, SolveStatus s, BarrierCode code, std::string message) {
  r.status = s;
  r.stop_reason = reason_of(code);
  r.raw_status = static_cast<int>(code);
  r.raw_status_name = code_name(code);
  r.message = std::move(message);
}

/// Phase 2's run information: the gap bound where the path reports one, and the primal–dual
/// measures of the returned iterate when its dual iterate is the primal–dual method's.
void record_phase2(SolveResult& res, const PathReport& rep, const Barrier& bar, bool primal_dual) {
  switch (rep.outcome) {
    case PathOutcome::Converged:
    case PathOutcome::IterationLimit:
    case PathOutcome::TimeLimit:
    case PathOutcome::Stalled:
    case PathOutcome::Singular: res.gap_bound = rep.gap; break;
    default: break;
  }
  res.gap_certified = rep.outcome == PathOutcome::Converged && rep.reason == StopReason::CertifiedGap;
  if (!primal_dual) return;
  const PdMeasures m = bar.pd_measures();
  res.complementarity = m.complementarity;
  res.dual_residual = m.dual_residual;
  res.residual_term = m.residual_term;
}

/// One call of the backend: phase 1 when the start is not strictly feasible, then phase 2, and
/// the result. Each phase that ends the call sets res_ and returns false.
class Solve {
 public:
  Solve(const Problem& problem, const SolverSettings& settings, Clock::time_point start)
      : problem_(problem),
        settings_(settings),
        start_(start),
        primal_dual_(settings.barrier.method == BarrierOptions::Method::PrimalDual),
        run_{settings, start},
        in_block_(problem.num_vars(), 0) {
    res_.backend = "barrier";
    // Which variables the blocks see; a variable no block sees only matters through c.
    for (const Block& b : problem.blocks)
      for (const Coef& cf : b.coefs)
        if (cf.var >= 0) in_block_[cf.var] = 1;
  }

  SolveResult run() {
    x_ = interior_start(problem_, settings_.x0);
    if (problem_.has_bilinear()) {
      set_status(res_, SolveStatus::NumericalError, BarrierCode::BilinearUnsupported,
                 "barrier backend: affine problems only; use ipopt for max-alpha");
      return finish();
    }
    if (unbounded_outside_blocks() && phase1()) phase2();
    return finish();
  }

 private:
  /// A variable no block sees, with c pushing it to an infinite bound: Unbounded, up front.
  /// False then (res_ is set).
  bool unbounded_outside_blocks() {
    for (int j = 0; j < problem_.num_vars(); ++j) {
      const Variable& v = problem_.vars[j];
      if (in_block_[j] || v.lower == v.upper) continue;
      const double cj = problem_.c(j);
      if ((cj > 0.0 && !std::isfinite(v.lower)) || (cj < 0.0 && !std::isfinite(v.upper))) {
        set_status(res_, SolveStatus::Unbounded, BarrierCode::Unbounded,
                   "variable '" + v.name + "' is in no block, has c = " + fmt(cj) +
                       " and no bound in its descent direction");
        return false;
      }
    }
    return true;
  }

  /// The chosen method on one phase's problem. Primal–dual is finished by the primal method from
  /// its (strictly feasible) start when it stalls far from the tolerance: the primal stopping
  /// rule needs no dual residual.
  PathReport follow(Barrier& bar, const IProblem& ip, const StopAfterStep& stop, const AfterCenter& after,
                    const char* phase) {
    fell_back_ = false;
    if (!primal_dual_) return follow_path(bar, ip, run_, stop, after, phase);
    const Vec start = bar.x();
    PathReport rep = follow_path_pd(bar, ip, run_, stop, after, phase);
    if (rep.outcome != PathOutcome::Stalled && rep.outcome != PathOutcome::Singular) return rep;
    // A stall close to the tolerance is rounding at the end of the path (the dual residual
    // stops falling once Z is ill-conditioned): keep the best point with its gap bound, a
    // Feasible result. A stall far from it is a failure of the method: the primal method
    // from the start point (its stopping rule needs no dual residual).
    if (rep.gap <= std::sqrt(settings_.tolerance) * std::max(1.0, std::abs(ip.c.dot(bar.x())))) return rep;
    const std::string why = rep.detail;
    // First the primal–dual method again, from the start point moved towards the central path
    // by a few primal Newton steps: its stall is typically a dual residual that the start's
    // μ·S⁻¹ left large and short dual steps could not reduce. Measured on the FJRM z2 dmvt
    // margin problem at α = 0: 37 stalled iterations, then 10 centring steps and 20
    // primal–dual iterations with a dual point, against 91 of the primal method without one.
    if (!bar.set_point(start)) return rep;
    const int centred = precenter(bar, ip, run_, kRestartCentring, phase);
    const Vec restart = bar.x();
    rep = follow_path_pd(bar, ip, run_, stop, after, phase);
    if (rep.outcome != PathOutcome::Stalled && rep.outcome != PathOutcome::Singular) {
      rep.detail = why + "; the primal-dual method again after " + std::to_string(centred) + " centring steps" +
                   (rep.detail.empty() ? "" : ": " + rep.detail);
      return rep;
    }
    if (rep.gap <= std::sqrt(settings_.tolerance) * std::max(1.0, std::abs(ip.c.dot(bar.x())))) return rep;
    fell_back_ = true;
    if (!bar.set_point(restart) && !bar.set_point(start)) return rep;
    rep = follow_path(bar, ip, run_, stop, after, phase);
    rep.detail = why + "; the primal method from the start point" + (rep.detail.empty() ? "" : ": " + rep.detail);
    return rep;
  }

  /// Phase 1 (only when the start is not strictly feasible): moves x_ strictly inside. False
  /// when it ends the call.
  bool phase1() {
    const int N = problem_.num_vars();
    const double v0 = worst_lambda_max(problem_, x_) + problem_.epsilon;
    if (v0 < 0.0) return true;
    std::vector<int> to_int(N, -1);
    int nv = 0;
    for (int j = 0; j < N; ++j)
      if (in_block_[j] && problem_.vars[j].lower != problem_.vars[j].upper) to_int[j] = nv++;
    Vec c1 = Vec::Zero(nv + 1);
    c1(nv) = 1.0;
    const IProblem ip1 = build_internal(problem_, to_int, x_, true, c1);
    Barrier bar1(ip1, settings_.barrier);
    Vec xi(nv + 1);
    for (int j = 0; j < N; ++j)
      if (to_int[j] >= 0) xi(to_int[j]) = x_(j);
    xi(nv) = v0 + std::max(1.0, 0.1 * std::abs(v0));
    if (!bar1.set_point(xi)) {
      set_status(res_, SolveStatus::NumericalError, BarrierCode::FactorizationFailed,
                 "phase 1: the shifted start point is not strictly feasible (rounding)");
      return false;
    }
    double s_lower = -kInf;
    // Stop as soon as x itself is strictly feasible with a margin: s < 0 implies it, but s
    // bounds the worst block's λ_max + ε from above, so x is often well inside while s > 0
    // (s is only a slack; phase 2 starts from x).
    auto stop = [&](const Vec& z) { return z(nv) < 0.0 || bar1.feasible_without_s(z(nv)); };
    // s* >= s − gap when gap is a true bound. The primal–dual path calls this first with its
    // gap estimate and, when that would make a claim, again with a certified gap; so only the
    // call that returns a claim sets s_lower (no maximum over estimates).
    auto infeasible = [&](const Vec& z, double gap) -> std::string {
      const double s = z(nv);
      const double lower = s - gap;
      if (lower > 0.0) {
        s_lower = lower;
        return "phase 1: no point satisfies every block with margin ε; optimum s* in [" +
               fmt(s_lower) + ", " + fmt(s) + "] > 0 (s* = min over x of max_k λ_max(M_k) + ε)";
      }
      if (s >= 0.0 && gap <= settings_.tolerance * std::max(1.0, std::abs(s))) {
        s_lower = lower;
        return "phase 1: converged to s* = " + fmt(s) + " (lower bound " + fmt(s_lower) +
               "): no strictly feasible point with margin ε";
      }
      return {};
    };
    const PathReport rep = follow(bar1, ip1, stop, infeasible, "phase 1");
    for (int j = 0; j < N; ++j)
      if (to_int[j] >= 0) x_(j) = bar1.x()(to_int[j]);
    const double s = bar1.x()(nv);
    res_.iterations = run_.iterations;
    res_.phase1_iterations = run_.iterations;
    res_.phase1_s = s;
    if (s_lower > -kInf) res_.phase1_s_lower = s_lower;
    if (rep.outcome == PathOutcome::Infeasible && primal_dual_ && !fell_back_) {
      export_dual(bar1, ip1);
      res_.dual_phase1 = true;
    }
    return phase1_outcome(rep, s, s_lower);
  }

  /// Phase 1's path outcome: true to go on to phase 2, else sets the result.
  bool phase1_outcome(const PathReport& rep, double s, double s_lower) {
    switch (rep.outcome) {
      case PathOutcome::Stopped: return true;
      case PathOutcome::Infeasible:
        set_status(res_, SolveStatus::Infeasible,
                   s_lower > 0.0 ? BarrierCode::PhaseOneInfeasible : BarrierCode::NoStrictInterior, rep.detail);
        return false;
      case PathOutcome::Converged:  // gap closed with s >= 0 is handled by `infeasible`
      case PathOutcome::Stalled:
        set_status(res_, SolveStatus::NumericalError, BarrierCode::Stalled,
                   "phase 1 stopped without a feasible point (s = " + fmt(s) +
                       (rep.detail.empty() ? std::string(")") : "): " + rep.detail));
        return false;
      case PathOutcome::Unbounded:
        set_status(res_, SolveStatus::NumericalError, BarrierCode::Unbounded,
                   "phase 1 diverged (a variable grew beyond " + fmt(settings_.barrier.diverged) + ") with s = " + fmt(s));
        return false;
      case PathOutcome::IterationLimit:
        set_status(res_, SolveStatus::IterationLimit, BarrierCode::IterationLimit,
                   "iteration limit in phase 1 (s = " + fmt(s) + ")");
        return false;
      case PathOutcome::TimeLimit:
        set_status(res_, SolveStatus::TimeLimit, BarrierCode::TimeLimit, "time limit in phase 1 (s = " + fmt(s) + ")");
        return false;
      case PathOutcome::Singular:
        set_status(res_, SolveStatus::NumericalError, BarrierCode::FactorizationFailed, "phase 1: " + rep.detail);
        return false;
    }
    return false;
  }

  /// Phase 2 from the strictly feasible x_: the central path of the problem's own objective.
  void phase2() {
    const int N = problem_.num_vars();
    std::vector<int> to_int(N, -1);
    int nv = 0;
    for (int j = 0; j < N; ++j) {
      const Variable& v = problem_.vars[j];
      if (v.lower != v.upper && (in_block_[j] || problem_.c(j) != 0.0)) to_int[j] = nv++;
    }
    if (nv == 0) {
      const bool ok = worst_lambda_max(problem_, x_) + problem_.epsilon < 0.0;
      set_status(res_, ok ? SolveStatus::Optimal : SolveStatus::Infeasible, BarrierCode::TrivialProblem,
                 ok ? "no free variable; every block holds" : "no free variable and a block fails");
      return;
    }
    Vec c2(nv);
    Vec xi(nv);
    for (int j = 0; j < N; ++j)
      if (to_int[j] >= 0) {
        c2(to_int[j]) = problem_.c(j);
        xi(to_int[j]) = x_(j);
      }
    const IProblem ip2 = build_internal(problem_, to_int, x_, false, c2);
    Barrier bar2(ip2, settings_.barrier);
    if (!bar2.set_point(xi)) {
      set_status(res_, SolveStatus::NumericalError, BarrierCode::FactorizationFailed,
                 "the phase-1 point is not strictly feasible for phase 2 (rounding)");
      return;
    }
    if (c2.isZero(0.0)) {  // a feasibility problem: any strictly feasible point is optimal
      set_status(res_, SolveStatus::Optimal, BarrierCode::Converged, "feasible point found (c = 0)");
      res_.stop_reason = StopReason::FeasibilityProblem;
      return;
    }
    const PathReport rep = follow(bar2, ip2, nullptr, nullptr, "phase 2");
    for (int j = 0; j < N; ++j)
      if (to_int[j] >= 0) x_(j) = bar2.x()(to_int[j]);
    res_.iterations = run_.iterations;
    record_phase2(res_, rep, bar2, primal_dual_ && !fell_back_);
    phase2_outcome(rep);
    if ((res_.status == SolveStatus::Optimal || res_.status == SolveStatus::Feasible) && primal_dual_ && !fell_back_)
      export_dual(bar2, ip2);
  }

  /// res_.dual from the barrier's dual iterate: corrected to dual feasibility where the
  /// correction stays in the cone (certified_gap), as it is otherwise; per problem block.
  void export_dual(Barrier& bar, const IProblem& ip) {
    DualIterate d;
    if (!bar.corrected_dual(d)) d = bar.dual();
    res_.dual.assign(problem_.blocks.size(), Mat());
    for (std::size_t k = 0; k < problem_.blocks.size(); ++k)
      res_.dual[k] = Mat::Zero(problem_.blocks[k].size, problem_.blocks[k].size);
    for (std::size_t k = 0; k < ip.blocks.size(); ++k) res_.dual[ip.blocks[k].original] = d.X[k];
  }

  /// Phase 2's path outcome as the result's status and message.
  void phase2_outcome(const PathReport& rep) {
    const bool pd = primal_dual_ && !fell_back_;
    const std::string gap =
        (pd ? "duality-gap bound tr(XZ) + w·slack (+ residual term) = " : "duality-gap bound m/t = ") + fmt(rep.gap);
    switch (rep.outcome) {
      case PathOutcome::Converged:
        set_status(res_, SolveStatus::Optimal, BarrierCode::Converged,
                   pd ? rep.converged_by
                      : gap + " <= tolerance·max(1, |cᵀx|)" + (fell_back_ ? " (" + rep.detail + ")" : ""));
        res_.stop_reason = rep.reason;
        break;
      case PathOutcome::Unbounded:
        set_status(res_, SolveStatus::Unbounded, BarrierCode::Unbounded,
                   "cᵀx = " + fmt(problem_.c.dot(x_)) + " or a variable diverged along the central path");
        break;
      case PathOutcome::IterationLimit:
        set_status(res_, SolveStatus::IterationLimit, BarrierCode::IterationLimit,
                   "iteration limit (feasible point, " + gap + ")");
        break;
      case PathOutcome::TimeLimit:
        set_status(res_, SolveStatus::TimeLimit, BarrierCode::TimeLimit, "time limit (feasible point, " + gap + ")");
        break;
      case PathOutcome::Stalled:
        set_status(res_, SolveStatus::Feasible, BarrierCode::Stalled, rep.detail + "; feasible point, last " + gap);
        break;
      case PathOutcome::Singular:
        set_status(res_, SolveStatus::Feasible, BarrierCode::FactorizationFailed,
                   rep.detail + "; feasible point, last " + gap);
        break;
      case PathOutcome::Stopped:
      case PathOutcome::Infeasible:  // not produced without callbacks
        set_status(res_, SolveStatus::NumericalError, BarrierCode::Stalled, "unexpected path outcome");
        break;
    }
  }

  /// The result at x_.
  SolveResult finish() {
    res_.x = x_;
    res_.objective = problem_.c.dot(x_);
    res_.worst_lambda_max = worst_lambda_max(problem_, x_);
    res_.time_s = std::chrono::duration<double>(Clock::now() - start_).count();
    return res_;
  }

  const Problem& problem_;
  const SolverSettings& settings_;
  Clock::time_point start_;
  bool primal_dual_;
  bool fell_back_ = false;  ///< the last follow() finished with the primal method
  /// Primal Newton steps before the primal–dual restart after a stall (precenter).
  static constexpr int kRestartCentring = 10;
  Run run_;
  SolveResult res_;
  Vec x_;
  std::vector<char> in_block_;  ///< per variable: some block sees it
};

class BarrierBackend final : public Backend {
 public:
  std::string name() const override { return "barrier"; }

  SolveResult solve(const Problem& problem, const SolverSettings& settings) override {
    const auto start = Clock::now();
    settings.validate();
    problem.validate();
    if (settings.x0.size() != 0 && settings.x0.size() != problem.num_vars())
      throw std::invalid_argument("x0 has " + std::to_string(settings.x0.size()) + " entries, the problem has " +
                                  std::to_string(problem.num_vars()) + " variables");
    return Solve(problem, settings, start).run();
  }
};

}  // namespace
}  // namespace barrier

std::unique_ptr<Backend> make_barrier_backend() { return std::make_unique<barrier::BarrierBackend>(); }

}  // namespace tsobs::synth
