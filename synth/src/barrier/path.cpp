#include "path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

namespace tsobs::synth::barrier {

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

namespace {

/// Initial t (B&V §11.3.1): minimises ‖t c + ∇φ(x)‖ in the H⁻¹ norm, falling back to 1 (also
/// when H is singular: the regularised H⁻¹ of a direction no block sees makes the ratio
/// meaningless, e.g. the phase-1 line x + d·1, s + d of a block λI − A).
double initial_t(Barrier& bar, const IProblem& ip, bool* factorised = nullptr) {
  if (factorised) *factorised = false;
  bar.derivatives(0.0);
  if (!bar.factorize() || bar.regularized()) return 1.0;
  if (factorised) *factorised = true;
  const Vec hc = bar.solve(ip.c);
  const Vec hg = bar.solve(bar.gradient());
  const double den = ip.c.dot(hc);
  const double t = -ip.c.dot(hg) / den;
  if (!std::isfinite(t) || !(den > 0.0) || t <= 0.0) return 1.0;
  return std::clamp(t, 1e-8, 1e8);
}

/// The Optimal message of a primal–dual stop: the test that passed, with its numbers.
std::string converged_message(const StopDecision& d, double gap, double bound, double residual_slack) {
  if (d.reason == StopReason::CertifiedGap)
    return "duality-gap bound of an exactly dual-feasible correction = " + fmt(bound) + " <= tolerance·max(1, |cᵀx|)";
  return "gap tr(XZ) + w·slack = " + fmt(gap) +
         (d.reason == StopReason::GapBelowTolerance ? " <= tolerance·max(1, |cᵀx|)" : " <= the dual-residual term") +
         "; with that term the duality-gap estimate is " + fmt(bound) + " <= " + fmt(residual_slack) +
         "·tolerance·max(1, |cᵀx|)";
}

/// The limits every step of either loop is subject to, tested before it: the iteration count of
/// the whole solve and its wall-clock time. Not after the step: the stopping rule must see the
/// last iterate first (a step that converges within the limit is a converged run).
std::optional<PathOutcome> limit_reached(const Run& run) {
  if (run.iterations >= run.settings.max_iterations) return PathOutcome::IterationLimit;
  if (run.time_up()) return PathOutcome::TimeLimit;
  return std::nullopt;
}

/// After a step of either loop: counts it, then tests the phase's early stop and divergence
/// (cᵀx below −unbounded·(1 + ‖c‖), or ‖x‖∞ above diverged: BarrierOptions).
std::optional<PathOutcome> after_step(Run& run, const Barrier& bar, const IProblem& ip,
                                      const StopAfterStep& stop_after_step) {
  ++run.iterations;
  const Vec& x = bar.x();
  if (stop_after_step && stop_after_step(x)) return PathOutcome::Stopped;
  const BarrierOptions& opt = run.settings.barrier;
  if (ip.c.dot(x) < -opt.unbounded * (1.0 + ip.c.norm()) || x.lpNorm<Eigen::Infinity>() > opt.diverged)
    return PathOutcome::Unbounded;
  return std::nullopt;
}

/// Phase 1's infeasibility claim at the iterate with gap estimate `bound`: its message, or empty.
/// A claim from the gap (phase 1: "no strictly feasible point") needs a true bound, and `bound` is
/// one only when r = 0: its residual term assumes x* near x, which fails far from the optimum (a
/// feasible problem with large gains would be declared infeasible from x = 0). So a claim is made
/// only if it survives the gap of an exactly dual-feasible correction (certified_gap).
std::string infeasibility_claim(Barrier& bar, const AfterCenter& after_center, double bound, bool verbose,
                                const char* phase) {
  std::string msg = after_center(bar.x(), bound);
  if (msg.empty()) return msg;
  const double cert = bar.certified_gap();
  if (verbose)
    std::fprintf(stderr, "barrier %s (primal-dual):   claim from the gap estimate; certified gap = %.3e\n", phase, cert);
  return std::isfinite(cert) ? after_center(bar.x(), cert) : std::string();
}

/// Step collapse near the end of the path ("Step collapse" at follow_path_pd): the affine
/// direction of the damped factor replaces the current one, with its steps ap and ad, if it goes
/// further and the dual residual it leaves (B dx − rhs, weighted as in the gap estimate) is within
/// what the stopping rule accepts (damped directions that leave more, with the gains near κ_W,
/// turn a converging run into a stall); the corrector then solves with the same factor. Else the
/// plain direction and its factor come back (damp_factor replaced it, also when its own
/// factorisation failed). False when that factor cannot be restored.
bool try_damped_affine(Barrier& bar, Direction& kept, const BarrierOptions& opt, double target, bool verbose,
                       const char* phase, double& ap, double& ad) {
  const double ap0 = ap, ad0 = ad;
  bar.exchange_direction(kept);
  bool better = false;
  if (bar.damp_factor() && bar.pd_direction(0.0, nullptr)) {
    bar.max_steps(ap, ad, 1.0 / opt.tau);
    const double e = bar.direction_residual_term();
    if (verbose)
      std::fprintf(stderr, "barrier %s (primal-dual):   damped affine direction: steps %.3e %.3e (plain %.3e %.3e), residual term %.3e\n",
                   phase, ap, ad, ap0, ad0, e);
    better = std::min(ap, ad) > std::min(ap0, ad0) && e <= opt.residual_slack * target;
  }
  if (better) return true;
  if (!bar.undamp_factor()) return false;
  bar.exchange_direction(kept);
  ap = ap0;
  ad = ad0;
  return true;
}

/// Safeguard of the corrector (Mehrotra 1992 §7; Gondzio 1996; SDPT3 does the same): the
/// second-order term is a guess from the affine direction, and far from the central path it can
/// point almost straight out of the cone, for tiny steps at a nearly constant gap. When the
/// corrected steps (ap, ad) are less than half the affine ones, the plain centred direction (same
/// σμ, no second-order term) is taken instead if it goes further.
void safeguard_corrector(Barrier& bar, Direction& kept, const BarrierOptions& opt, double sigma_mu, double ap_aff,
                         double ad_aff, double& ap, double& ad) {
  if (!(std::min(ap, ad) < 0.5 * std::min({1.0, ap_aff, ad_aff}))) return;
  const double ap_c = ap, ad_c = ad;
  bar.exchange_direction(kept);
  if (bar.pd_direction(sigma_mu, nullptr)) {
    bar.max_steps(ap, ad, 1.0 / opt.tau);
    if (std::min(ap, ad) > std::min(ap_c, ad_c)) return;
  }
  bar.exchange_direction(kept);
  ap = ap_c;
  ad = ad_c;
}

/// SolverSettings::progress, when set.
void report_progress(const Run& run, const char* phase, double objective, double gap) {
  if (!run.settings.progress) return;
  SolveProgress p;
  p.stage = phase;
  p.iteration = run.iterations;
  p.objective = objective;
  p.gap = gap;
  p.elapsed_s = std::chrono::duration<double>(Clock::now() - run.start).count();
  run.settings.progress(p);
}

/// The verbose line of a primal–dual step.
void log_pd_step(const Barrier& bar, const IProblem& ip, const char* phase, double mu, double sigma, double ap,
                 double ad, double ap_aff, double ad_aff) {
  double clo = 0.0, chi = 0.0;
  int cw = -1;
  bar.centrality(mu, clo, chi, cw);
  std::fprintf(stderr, "barrier %s (primal-dual):   sigma = %.2e  step primal = %.3e  dual = %.3e  aff %.3e %.3e  xz/mu in [%.2e, %.2e] worst block %d (size %d) reg %d damped %d\n", phase,
               sigma, ap, ad, ap_aff, ad_aff, clo, chi, cw, cw >= 0 ? ip.blocks[cw].size : 0, int(bar.regularized()),
               int(bar.damped()));
}

}  // namespace

StopDecision check_termination(const StopInput& in, double tolerance, double residual_slack) {
  StopDecision d;
  d.target = tolerance * std::max(1.0, std::abs(in.objective));
  if (in.kind != GapKind::Estimate) {
    if (in.gap <= d.target)
      d.reason = in.kind == GapKind::Certified ? StopReason::CertifiedGap : StopReason::BarrierParameter;
    return d;
  }
  const double res_term = in.bound - in.gap;
  if (in.bound <= residual_slack * d.target && (in.gap <= d.target || (in.residual_floor && in.gap <= res_term))) {
    d.reason = in.gap <= d.target ? StopReason::GapBelowTolerance : StopReason::GapBelowResidualTerm;
    return d;
  }
  d.certify = in.gap <= d.target && in.bound > residual_slack * d.target;
  return d;
}

PathReport follow_path(Barrier& bar, const IProblem& ip, Run& run, const StopAfterStep& stop_after_step,
                       const AfterCenter& after_center, const char* phase) {
  const BarrierOptions& opt = run.settings.barrier;
  PathReport rep;
  double t = initial_t(bar, ip);
  for (;;) {
    double prev_lambda2 = kInf;
    for (;;) {
      if (const auto limit = limit_reached(run)) {
        rep.outcome = *limit;
        return rep;
      }
      double lambda2 = 0.0;
      double step = 0.0;
      const StepOutcome so = bar.newton_step(t, lambda2, step);
      if (run.settings.verbose)
        std::fprintf(stderr, "barrier %s:   t = %.3e  lambda^2 = %.3e  step = %.3e\n", phase, t, lambda2, step);
      if (so == StepOutcome::Centered) break;
      if (so == StepOutcome::Singular) {
        rep.outcome = PathOutcome::Singular;
        rep.detail = "Newton step not computable (matrix singular or ill-conditioned) at t = " + fmt(t);
        return rep;
      }
      if (so == StepOutcome::Stalled) {
        rep.outcome = PathOutcome::Stalled;
        rep.detail = "line search stalled at t = " + std::to_string(t) +
                     ", Newton decrement² = " + std::to_string(lambda2);
        return rep;
      }
      if (const auto end = after_step(run, bar, ip, stop_after_step)) {
        rep.outcome = *end;
        return rep;
      }
      if (lambda2 < opt.decrement_floor && lambda2 >= 0.5 * prev_lambda2) break;  // rounding floor
      prev_lambda2 = lambda2;
    }
    rep.gap = ip.barrier_parameter / t;
    const double obj = ip.c.dot(bar.x());
    if (run.settings.verbose)
      std::fprintf(stderr, "barrier %s: t = %.3e  c'x = %.10e  gap bound = %.3e  newton steps = %d\n",
                   phase, t, obj, rep.gap, run.iterations);
    report_progress(run, phase, obj, rep.gap);
    if (after_center) {
      std::string msg = after_center(bar.x(), rep.gap);
      if (!msg.empty()) {
        rep.outcome = PathOutcome::Infeasible;
        rep.detail = std::move(msg);
        return rep;
      }
    }
    const StopDecision stop = check_termination({GapKind::BarrierParameter, obj, rep.gap, rep.gap}, run.settings.tolerance, opt.residual_slack);
    if (stop.stop()) {
      rep.outcome = PathOutcome::Converged;
      rep.reason = stop.reason;
      return rep;
    }
    t *= opt.mu;
  }
}

int precenter(Barrier& bar, const IProblem& ip, Run& run, int max_steps, const char* phase) {
  const double t = initial_t(bar, ip);
  int taken = 0;
  while (taken < max_steps && !limit_reached(run)) {
    double lambda2 = 0.0, step = 0.0;
    const StepOutcome so = bar.newton_step(t, lambda2, step);
    if (run.settings.verbose)
      std::fprintf(stderr, "barrier %s (centring before the restart):   t = %.3e  lambda^2 = %.3e  step = %.3e\n", phase,
                   t, lambda2, step);
    if (so != StepOutcome::Stepped) break;
    ++run.iterations;
    ++taken;
    if (lambda2 < 1.0) break;
  }
  return taken;
}

PathReport follow_path_pd(Barrier& bar, const IProblem& ip, Run& run, const StopAfterStep& stop_after_step,
                          const AfterCenter& after_center, const char* phase) {
  PathReport rep;
  bool factorised = false;
  const double t0 = initial_t(bar, ip, &factorised);
  bar.init_dual(1.0 / t0);
  // The first iteration uses the factor initial_t left (reuse_barrier_matrix), unless a gap
  // certificate (certified_gap) has factorised its own matrix since.
  bool first = factorised;
  const long initial_factor = bar.factor_generation();
  const double m = ip.barrier_parameter;
  const BarrierOptions& opt = run.settings.barrier;
  double best_gap = kInf, best_res = kInf;
  int since_best = 0, certify_attempts = 0;
  double best_bound = kInf;
  double prev_res_term = kInf;  // the residual term one iteration earlier
  bool last_damped = false;     // the last step came from a damped factor ("Step collapse")
  SavedIterate best;
  Direction affine;  // the predictor direction of the iteration, which the corrector reads
  Direction kept;    // a direction set aside while another is tried
  // On a stall or failure: back to the iterate with the smallest gap bound.
  auto give_up = [&](PathOutcome outcome, std::string detail) {
    if (std::isfinite(best_bound)) {
      bar.restore(best);
      rep.gap = best_bound;
    }
    rep.outcome = outcome;
    rep.detail = std::move(detail);
    return rep;
  };
  for (;;) {
    const PdMeasures measures = bar.pd_measures();
    const double gap = measures.complementarity;
    const double bound = gap + measures.residual_term;
    const double obj = ip.c.dot(bar.x());
    rep.gap = bound;
    if (run.settings.verbose)
      std::fprintf(stderr, "barrier %s (primal-dual): c'x = %.10e  gap = %.3e  |r|_inf = %.3e  bound = %.3e  steps = %d\n",
                   phase, obj, gap, measures.dual_residual, bound, run.iterations);
    report_progress(run, phase, obj, bound);
    if (after_center) {
      std::string msg = infeasibility_claim(bar, after_center, bound, run.settings.verbose, phase);
      if (!msg.empty()) {
        rep.outcome = PathOutcome::Infeasible;
        rep.detail = std::move(msg);
        return rep;
      }
    }
    // The residual term has stopped falling when it is at least half what it was one iteration
    // earlier; then the complementarity need not go below the tolerance, which it reaches only
    // many iterations later, if at all, at a larger bound. The residual branch is not taken in
    // phase 1 (stop_after_step: there "converged" means no feasible point was reached) nor right
    // after a damped step ("Step collapse" at follow_path_pd), whose residual δ·dx is spread over
    // many variables, where the max-based residual term underestimates its effect.
    const double res_term = bound - gap;
    const bool residual_floor = !stop_after_step && !last_damped && res_term >= 0.5 * prev_res_term;
    prev_res_term = res_term;
    const StopDecision stop =
        check_termination({GapKind::Estimate, obj, gap, bound, residual_floor}, run.settings.tolerance, opt.residual_slack);
    if (stop.stop()) {
      rep.outcome = PathOutcome::Converged;
      rep.reason = stop.reason;
      rep.converged_by = converged_message(stop, gap, bound, opt.residual_slack);
      return rep;
    }
    if (bound < best_bound) {
      best_bound = bound;
      bar.save(best);
    }
    if (stop.certify && certify_attempts++ < opt.certify_attempts) {
      const double cert = bar.certified_gap();
      if (run.settings.verbose)
        std::fprintf(stderr, "barrier %s (primal-dual):   certified gap after the dual correction = %.3e\n", phase, cert);
      const StopDecision certified =
          check_termination({GapKind::Certified, obj, cert, cert}, run.settings.tolerance, opt.residual_slack);
      if (certified.stop()) {
        rep.gap = cert;
        rep.outcome = PathOutcome::Converged;
        rep.reason = certified.reason;
        rep.converged_by = converged_message(certified, cert, cert, opt.residual_slack);
        return rep;
      }
    }
    const double res = measures.dual_residual;
    if (gap < 0.9 * best_gap || res < 0.9 * best_res) {  // progress in either
      best_gap = std::min(best_gap, gap);
      best_res = std::min(best_res, res);
      since_best = 0;
    } else if (++since_best >= opt.stall_iterations) {
      return give_up(PathOutcome::Stalled, "primal-dual made no progress in " + std::to_string(opt.stall_iterations) +
                                               " iterations; best gap bound " + fmt(best_bound));
    }
    if (const auto limit = limit_reached(run)) {
      rep.outcome = *limit;
      return rep;
    }
    const double mu = gap / m;
    bool matrix_ok = true;
    if (first && bar.factor_generation() == initial_factor)
      bar.reuse_barrier_matrix(1.0 / t0);
    else
      matrix_ok = bar.pd_matrix();
    first = false;
    if (!matrix_ok || !bar.pd_direction(0.0, nullptr))
      return give_up(PathOutcome::Singular, "primal-dual Newton matrix singular; best gap bound " + fmt(best_bound));
    double ap = 0.0, ad = 0.0;
    bar.max_steps(ap, ad, 1.0 / opt.tau);
    const bool late = gap <= std::sqrt(run.settings.tolerance) * std::max(1.0, std::abs(obj));
    if (std::min(ap, ad) < opt.collapse && late &&
        !try_damped_affine(bar, kept, opt, stop.target, run.settings.verbose, phase, ap, ad))
      return give_up(PathOutcome::Singular, "primal-dual Newton matrix singular; best gap bound " + fmt(best_bound));
    const double ap_aff = ap, ad_aff = ad;
    const double mu_aff = bar.complementarity_after(std::min(1.0, ap), std::min(1.0, ad)) / m;
    const double sigma = std::clamp(std::pow(std::max(mu_aff, 0.0) / mu, 3.0), 0.0, 1.0);
    bar.exchange_direction(affine);
    if (!bar.pd_direction(sigma * mu, &affine))
      return give_up(PathOutcome::Singular, "primal-dual corrector not finite; best gap bound " + fmt(best_bound));
    bar.max_steps(ap, ad, 1.0 / opt.tau);
    safeguard_corrector(bar, kept, opt, sigma * mu, ap_aff, ad_aff, ap, ad);
    ap = std::min({1.0, opt.tau * ap, bar.max_primal_move()});
    ad = std::min(1.0, opt.tau * ad);
    if (run.settings.verbose) log_pd_step(bar, ip, phase, mu, sigma, ap, ad, ap_aff, ad_aff);
    last_damped = bar.damped();
    if (!(ap > opt.min_step) || !bar.pd_update(ap, ad))
      return give_up(PathOutcome::Stalled, "primal-dual step vanished; best gap bound " + fmt(best_bound));
    if (const auto end = after_step(run, bar, ip, stop_after_step)) {
      rep.outcome = *end;
      return rep;
    }
  }
}

}  // namespace tsobs::synth::barrier
