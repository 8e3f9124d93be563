// The design pipeline (design_pipeline.hpp).

#include "tsobs/pipeline/design_pipeline.hpp"

#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/synth/certificates.hpp"

#include <chrono>
#include <cmath>
#include <functional>
#include <future>
#include <limits>
#include <stdexcept>

namespace tsobs::pipeline {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// Caps of the formulation itself (not the user's bounds, which recover_design reports).
std::vector<std::string> formulation_caps(const synth::DesignSettings& s, const GainsFile& g) {
  std::vector<std::string> caps;
  // α is a variable in [0, alpha_max]; 1e-6 relative: two decades above the default solver
  // tolerance, as for the bound blocks (conditions.hpp).
  if (s.objective == synth::Objective::MaxAlpha && g.alpha >= s.alpha_max * (1.0 - 1e-6))
    caps.push_back("alpha <= alpha_max = " + fmt(s.alpha_max) + " (--alpha-max)");
  // lipschitz max-beta: the (2,2) block -γI <= -εI makes γ >= ε, so β* <= 1/√ε. Within a
  // factor 2 of that cap the optimum is the cap's.
  if (s.objective == synth::Objective::MaxBeta && s.condition == Condition::Lipschitz && std::isfinite(g.beta) &&
      g.beta >= 0.5 / std::sqrt(s.epsilon))
    caps.push_back("gamma >= epsilon, i.e. beta* <= 1/sqrt(epsilon) = " + fmt(1.0 / std::sqrt(s.epsilon)) +
                   " (--epsilon)");
  return caps;
}

/// verify::certify, with a point that is not a usable design (e.g. β* = 0 for structured)
/// taken as the solver outcome it is: inconclusive, not a bad input.
verify::Certificate certify_or_inconclusive(const TSModel& model, const GainsFile& g,
                                            const verify::CertifySettings& settings) {
  try {
    return verify::certify(model, g, settings);
  } catch (const std::invalid_argument& e) {
    verify::Certificate cert;
    cert.verdict = verify::Verdict::Inconclusive;
    cert.message = std::string("the solver's point is not a usable design: ") + e.what();
    cert.margin = std::nan("");
    cert.guarantee = "no design to prove";
    return cert;
  }
}

/// Step 1: detectability of the condition's matrices; true when a re-checked certificate ends
/// the run.
bool detectability_decides(const TSModel& model, const Settings& s, Result& res) {
  const ConditionInfo& info = condition_info(s.design.condition);
  DetectabilitySettings ds;
  ds.alpha = s.design.objective == synth::Objective::MaxAlpha ? 0.0 : s.design.alpha;
  res.detectability = info.on_jacobian_vertices
                          ? analyze_detectability(model.jacobian_vertices, model.C, model.states, model.outputs, ds)
                          : analyze_detectability(model, ds);
  if (!res.detectability.certificate) return false;
  const std::vector<Mat>& sys = info.on_jacobian_vertices ? model.jacobian_vertices : model.A;
  res.detectability_check = verify::check_infeasibility_certificate(sys, model.C, *res.detectability.certificate);
  if (!res.detectability_check->valid) return false;
  res.outcome = Outcome::NotDetectable;
  res.verdict = verify::Verdict::Infeasible;
  res.message = "no observer with a common Lyapunov matrix exists for this sensor set: " +
                res.detectability.certificate->reason;
  return true;
}

std::string point(const TSModel& m, const Vec& x) {
  std::string s = "(";
  for (Eigen::Index i = 0; i < x.size(); ++i) s += (i ? ", " : "") + m.states[static_cast<std::size_t>(i)] + " = " + fmt(x(i), 8);
  return s + ")";
}

/// The global search needs a domain and memberships it can evaluate (premises, or one rule), and
/// the input range when the B_i differ.
std::string why_no_search(const TSModel& m) {
  if (!m.domain) return "the model has no domain";
  if (m.rules() > 1 && m.premises.empty()) return "the model has no premises (its memberships cannot be evaluated)";
  if (!m.common_b() && m.m() > 0 && !m.input_range) return "the B_i differ and the model has no input range";
  return "";
}

/// What step 2 adds to the result (kept apart so that it can run beside the solve).
struct BetaPart {
  std::optional<synth::BetaBound> beta_bound;
  double beta_required = std::numeric_limits<double>::quiet_NaN();
  double beta_required_lower = std::numeric_limits<double>::quiet_NaN();
  std::string beta_note;
  double time_s = 0.0;
};

/// Step 2: the β the domain requires (Eq 35), on the original model: β_req is a property of the
/// plant in its own coordinates. Only tsobs's own certified bounds are recorded as "certified";
/// a number the model file gives is checked against the search's attained ratio — refused with
/// the witness when exceeded, otherwise left to verify as a named assumption.
BetaPart beta_required(const TSModel& model, const Settings& s, double time_left, std::function<double()> tolerable_beta) {
  const auto t0 = Clock::now();
  BetaPart res;
  const bool structured = s.design.condition == Condition::Structured;
  const std::optional<double>& known = structured ? model.beta_required_structured : model.beta_required_upper;
  const Provenance from = structured ? model.beta_required_structured_from : model.beta_required_upper_from;
  const std::string no_search = why_no_search(model);
  if (!s.compute_beta_required || !no_search.empty()) {
    if (known && from == Provenance::Computed) res.beta_required = *known;
    if (s.compute_beta_required) res.beta_note = "no global search of the required beta: " + no_search;
    return res;
  }
  synth::BetaBoundSettings bs = s.beta;
  bs.structured = structured;
  // The search gets what is left of the time limit: stopping it early weakens the lower
  // estimate, never the certified upper bound.
  bs.time_limit_s = std::max(1e-3, std::min(bs.time_limit_s, time_left));
  bs.deadline = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(time_left));
  if (!s.full_beta_search) bs.tolerable_beta = std::move(tolerable_beta);
  bs.validate();
  const auto tc = Clock::now();
  res.beta_bound = synth::compute_beta_bound(model, bs);
  const double waited = since(tc) - res.beta_bound->time_s;  // for the solve's β* (tolerable_beta)
  const synth::BetaBound& bb = *res.beta_bound;
  if (!structured && bb.given_upper_contradicted)
    throw std::invalid_argument("beta_required: the model file gives beta_req <= " + fmt(*bb.given_upper) +
                                ", but ||Delta|| / ||e|| = " + fmt(bb.lower) + " is attained at x = " + point(model, bb.x) +
                                ", x^ = " + point(model, bb.x_hat) +
                                " (global search): the given bound is wrong for this model");
  if (structured) {
    // Δ must lie in range(H) for the structured condition to mean anything: the search's
    // residual ‖Δ − Hφ‖/‖Δ‖ is ~1e-16 when it does; 1e-6 is far above that rounding.
    if (bb.structured_residual > 1e-6)
      throw std::invalid_argument("mismatch.H: the mismatch Delta is not in the range of H (||Delta - H phi|| / ||Delta|| = " +
                                  fmt(bb.structured_residual) + " at points of the global search): the structured "
                                  "condition would prove nothing for this model");
    if (bb.given_structured_contradicted)
      throw std::invalid_argument("mismatch.beta: the model file gives beta_s = " + fmt(*bb.given_structured) +
                                  ", but ||phi|| / ||E e|| = " + fmt(*bb.structured_lower) + " is attained at x = " +
                                  point(model, bb.structured_x) + ", x^ = " + point(model, bb.structured_x_hat) +
                                  " (global search): the given bound is wrong for this model");
    if (bb.structured_upper) res.beta_required = *bb.structured_upper;
    if (bb.structured_lower) res.beta_required_lower = *bb.structured_lower;
  } else {
    if (std::isfinite(bb.upper)) res.beta_required = bb.upper;
    res.beta_required_lower = bb.lower;
  }
  res.time_s = since(t0) - waited;
  return res;
}

/// The run's dual certificate candidate for `purpose`, made provable (provable_psd on each
/// multiplier), or nullopt when the run has no dual point that verify can re-check (synth::dual_certificate).
std::optional<LmiCertificate> provable_certificate(const TSModel& model, const Settings& s, const synth::DesignRun& run,
                                                   synth::CertificatePurpose purpose) {
  std::optional<LmiCertificate> c = synth::dual_certificate(model, s.design, run, purpose);
  if (!c) return c;
  for (Mat& Z : c->Z) Z = verify::provable_psd(Z);
  for (Mat* Y : {&c->Z_normalisation, &c->Z_bound_p})
    if (Y->size() > 0) *Y = verify::provable_psd(*Y);
  for (Mat& Y : c->Z_bound_w) Y = verify::provable_psd(Y);
  return c;
}

/// max-alpha by the α search (max_alpha.hpp) on the barrier, whose dual points give the slopes
/// and the refutation; the other backends solve the bilinear problem directly.
bool uses_alpha_search(const Settings& s, const std::string& backend) {
  return s.design.objective == synth::Objective::MaxAlpha && backend == "barrier";
}

/// A run without a bound on P or on the W_i (homogeneous in those directions).
bool lifted_bounds(const synth::DesignSettings& d) { return !d.bound_p || !d.bound_w; }

/// The α search; `run` becomes its design run (the margin problem at α_lo), or the run that
/// refuted α = 0 when there is no design. Its status: Optimal when the bracket closed or the
/// cap was reached, the stopping status otherwise (a stopped search is not a design).
void run_alpha_search(const TSModel& model, const Settings& s, const synth::SolverSettings& solver, Result& res) {
  // A probe counts as refuted only when verify proves its certificate on the run's own bounds:
  // the solver's claim (t* > 0 within its gap estimate) can be wrong at a probe's loose tolerance,
  // and a wrong refutation would close the bracket below α*.
  synth::AlphaSearchSettings search;
  search.confirm_refutation = [&model, &s](const synth::DesignRun& run, double alpha) {
    Settings at = s;
    at.design.objective = synth::Objective::Feasible;
    at.design.alpha = alpha;
    const std::optional<LmiCertificate> c =
        provable_certificate(model, at, run, synth::CertificatePurpose::Infeasibility);
    if (!c) return false;
    const verify::InfeasibilityProof proof = verify::prove_infeasible(model, *c);
    return proof.proved && (proof.covers_own_set || lifted_bounds(s.design));  // as certify_alpha_interval
  };
  synth::AlphaSearch as = synth::search_max_alpha(model, s.design, res.backend, solver, search);
  // Optimal: the bracket closed within its tolerance (or α reached its cap); a wider bracket is a
  // feasible point whose optimality the interval states.
  const bool closed = std::isfinite(as.alpha_hi) &&
                      as.alpha_hi - as.alpha_lo <= synth::AlphaSearchSettings{}.rel_tol * std::max(as.alpha_lo, 1e-12);
  const bool decided = !as.stopped && (closed || as.at_cap);
  res.run = as.design.has_design ? as.design : as.refuted;
  res.run.backend = res.backend;
  res.run.result.iterations = as.iterations;
  res.run.solve_time_s = as.time_s;
  if (as.design.has_design) {
    res.run.result.status = decided      ? synth::SolveStatus::Optimal
                            : !as.stopped ? synth::SolveStatus::Feasible
                            : as.probes.back().status == synth::SolveStatus::TimeLimit ? synth::SolveStatus::TimeLimit
                                                                                       : synth::SolveStatus::IterationLimit;
    res.run.result.message = "alpha search: " + as.message;
  }
  res.alpha_search = std::move(as);
}

/// The interval [α_lo, α_hi] of an α search, α_hi proved by the refuted run's certificate.
void certify_alpha_interval(const TSModel& model, const Settings& s, const GainsFile& g, Result& res) {
  const synth::AlphaSearch& as = *res.alpha_search;
  ObjectiveInterval iv;
  iv.units = "alpha";
  iv.lower = g.alpha;
  if (as.at_cap) {
    iv.upper = kInf;
    iv.upper_by = "nothing: alpha_max was reached";
  } else if (std::isfinite(as.alpha_hi)) {
    synth::DesignSettings at_hi = s.design;
    at_hi.objective = synth::Objective::Feasible;
    at_hi.alpha = as.alpha_hi;
    Settings sh = s;
    sh.design = at_hi;
    std::optional<LmiCertificate> c = provable_certificate(model, sh, as.refuted, synth::CertificatePurpose::Infeasibility);
    if (!c) return;
    const verify::InfeasibilityProof proof = verify::prove_infeasible(model, *c);
    // Only a proof on the run's own bounds bounds the run's α*: one for a smaller K than the
    // run's does not. A run without bounds gets the smaller set's bound, said as such (every
    // design would need the unbounded directions' coefficients exactly 0).
    if (!proof.proved || !(proof.covers_own_set || lifted_bounds(s.design))) return;
    iv.bounded_subset = !proof.covers_own_set;
    iv.upper = as.alpha_hi;
    iv.upper_by = "a dual certificate that no design exists at alpha = " + fmt(as.alpha_hi, 10) + ", re-checked by verify";
    iv.covers = proof.covers;
    res.dual_certificate = std::move(c);
  } else {
    return;
  }
  iv.relative_width = (iv.upper - iv.lower) / std::max(std::abs(iv.upper), std::numeric_limits<double>::min());
  res.interval = iv;
}

/// An infeasible verdict from the run's dual point (phase 1's, or the margin objective's at t* >= 0),
/// when verify proves it.
void decide_infeasible(const TSModel& model, const Settings& s, Result& res) {
  // A scaled run's dual is of the scaled problem, whose bounds are not the original's: no claim.
  if (res.scaling) return;
  std::optional<LmiCertificate> c = provable_certificate(model, s, res.run, synth::CertificatePurpose::Infeasibility);
  if (!c) return;
  const verify::InfeasibilityProof proof = verify::prove_infeasible(model, *c);
  res.infeasibility = proof;
  // A proof for a smaller common K than the run's bounds excludes designs there only: the run's
  // own problem may be feasible (a loose tolerance's dual point does this), so it is no verdict.
  if (!proof.proved || !proof.covers_own_set) return;
  res.dual_certificate = std::move(c);
  res.verdict = verify::Verdict::Infeasible;
  res.outcome = Outcome::Decided;
  res.observer_proved = false;
  res.message = "infeasible: " + proof.message;
}

/// The certified interval of a verified design's objective from the run's dual point.
void certify_interval(const TSModel& model, const Settings& s, const GainsFile& g, Result& res) {
  const synth::Objective obj = s.design.objective;
  if (res.scaling) return;  // the dual is of the scaled problem (see decide_infeasible)
  // A backend without dual points (ipopt, nlopt): the other side comes from the barrier on the
  // same problem, so that a backend's "optimal" can be contradicted.
  const bool borrowed = res.backend != "barrier";
  if (obj == synth::Objective::MaxAlpha) {
    if (!res.alpha_search && borrowed) res.alpha_search = synth::search_max_alpha(model, s.design, "barrier", s.solver);
    if (res.alpha_search) certify_alpha_interval(model, s, g, res);
    return;
  }
  synth::DesignRun barrier_run;
  if (borrowed) barrier_run = synth::solve_design(model, s.design, "barrier", s.solver);
  std::optional<LmiCertificate> c =
      provable_certificate(model, s, borrowed ? barrier_run : res.run, synth::CertificatePurpose::ObjectiveBound);
  if (!c) return;
  const verify::ObjectiveBound b = verify::bound_objective(model, *c);
  if (!b.valid) return;
  ObjectiveInterval iv;
  iv.covers = b.covers;
  iv.upper_by = borrowed ? "the dual bound of a barrier solve of the same problem, re-checked by verify"
                         : "the dual bound of the run's dual point, re-checked by verify";
  if (obj == synth::Objective::MaxBeta) {
    iv.units = "beta";
    iv.lower = g.beta;
    iv.upper = b.beta_upper;
  } else {
    // The margin m = −max λ_max of the rule blocks: the design's, less its rounding bound, is
    // certified; the dual bounds every design's max λ_max from below.
    iv.units = "margin";
    iv.lower = res.certificate.margin - res.certificate.proof_bound;
    iv.upper = -b.margin_lower;
  }
  if (!(iv.upper >= iv.lower)) return;  // a bound below a verified value would be wrong: say nothing
  iv.relative_width = (iv.upper - iv.lower) / std::max(std::abs(iv.upper), std::numeric_limits<double>::min());
  res.interval = iv;
  res.dual_certificate = std::move(c);
}

/// The optimality word of a decided run (Result::optimality).
std::string optimality(const Settings& s, const Result& res) {
  if (!res.verified()) return "unknown";
  // A certified interval this narrow proves the optimum to its width whatever the solver's status
  // (an α search that ended in the gray zone above α_lo, a max-β run that stalled at the optimum).
  if (res.interval && res.interval->relative_width <= s.optimal_width)
    return res.interval->bounded_subset ? "optimal within bounds" : "optimal";
  if (s.design.objective != synth::Objective::Feasible && res.run.result.status != synth::SolveStatus::Optimal)
    return "not optimal";
  if (!res.interval) return "unknown";
  if (res.run.result.status == synth::SolveStatus::Optimal && res.interval->relative_width > 1e-3) return "contradicted";
  return "not optimal";
}

}  // namespace

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::NotRun: return "not_run";
    case Outcome::NotDetectable: return "not_detectable";
    case Outcome::NoDesign: return "no_design";
    case Outcome::Stopped: return "stopped";
    case Outcome::Decided: return "decided";
  }
  return "unknown";
}

void Settings::validate() const {
  design.validate();
  solver.validate();
  beta.validate();
  certify.validate();
  if (backend != "auto") (void)synth::make_backend(backend);  // unknown names throw, naming them
}

std::string resolve_backend(const std::string& backend, const synth::DesignSettings& design) {
  if (backend != "auto") return backend;
  (void)design;  // every condition and objective runs on the barrier (max-alpha by the α search)
  return "barrier";
}

bool auto_reduced(const synth::DesignSettings& design, const std::string& backend) {
  return !design.bound_w && !condition_info(design.condition).common_gain &&
         design.objective != synth::Objective::MaxAlpha && resolve_backend(backend, design) == "barrier";
}

Certified certify_run(const TSModel& model, const synth::DesignSettings& design, const synth::DesignRun& run,
                      const verify::CertifySettings& settings) {
  Certified c{synth::to_gains_file(model, design, run), {}};
  c.certificate = certify_or_inconclusive(model, c.gains, settings);
  c.gains.verdict = verify::to_string(c.certificate.verdict);
  c.gains.margin = c.certificate.margin;
  return c;
}

Result run_design(const TSModel& model, const Settings& settings) {
  const auto t0 = Clock::now();
  settings.validate();
  Result res;
  res.backend = resolve_backend(settings.backend, settings.design);
  (void)synth::make_backend(res.backend);
  // Build once to reject a condition that lacks its data (structured without H/E, ...) early.
  (void)synth::build_formulation(model, settings.design);

  // State scaling (scaling.hpp): refused, before any work, where it would not be exact.
  if (settings.scale_states) {
    StateScaling sc = balance_states(model);
    const std::string why = scaling_refusal(to_string(settings.design.condition), sc);
    if (!why.empty()) throw std::invalid_argument("scale_states: " + why);
    if (!sc.identity()) res.scaling = sc;
  }
  const TSModel scaled = res.scaling ? scale_model(model, *res.scaling) : TSModel{};
  const TSModel& solve_model = res.scaling ? scaled : model;

  auto t = Clock::now();
  const bool not_detectable = detectability_decides(model, settings, res);
  res.timings.detectability_s = since(t);
  if (not_detectable) {
    res.timings.total_s = since(t0);
    return res;
  }

  // Step 2 beside step 3: the β search reads only the model, the solve only its rule matrices, and
  // neither needs the other's result, so the search runs on a second thread while the solve runs
  // (the user's wall time is the longer of the two, not their sum). Not beside nlopt, whose
  // random-number state the search would share (nlopt::srand). The results do not depend on
  // the thread: the search is seeded and stops by evaluation counts (its wall-clock limit, the
  // run's time left, is a safeguard far above them). A model number the search contradicts is
  // now refused after the solve instead of before it: the same message and exit code, and still
  // before anything is written.
  //
  // The search needs the solve's result once: after its scouting round it asks for the β the
  // design tolerates and ends there when that decides the guarantee (synth::BetaBoundSettings::
  // tolerable_beta; Settings::full_beta_search turns it off). It waits for that answer, so the
  // result is the same however the two threads are timed. beta_star is declared after beta_job:
  // on an exception it is destroyed first (a broken promise reads as "no design"), before
  // beta_job's destructor waits for the search.
  std::future<BetaPart> beta_job;
  struct BetaStar {
    std::promise<double> promise;
    bool given = false;
    void give(double b) {
      if (given) return;
      promise.set_value(b);
      given = true;
    }
  } beta_star;
  std::shared_future<double> beta_star_value = beta_star.promise.get_future().share();
  auto take_beta = [&] {
    if (!beta_job.valid()) return;
    BetaPart b = beta_job.get();  // rethrows a refused model number (the witness is in the message)
    res.beta_bound = std::move(b.beta_bound);
    res.beta_required = b.beta_required;
    res.beta_required_lower = b.beta_required_lower;
    res.beta_note = std::move(b.beta_note);
    res.timings.beta_s = b.time_s;
  };
  if (condition_info(settings.design.condition).has_beta) {
    const double left = settings.solver.time_limit_s - since(t0);
    const bool beside = res.backend != "nlopt";
    std::function<double()> tolerable;
    if (beside)
      tolerable = [beta_star_value] {
        try {
          return beta_star_value.get();
        } catch (const std::future_error&) {  // the run ended without a design (an exception)
          return std::numeric_limits<double>::quiet_NaN();
        }
      };
    beta_job = std::async(beside ? std::launch::async : std::launch::deferred, [&model, &settings, left, tolerable] {
      return beta_required(model, settings, left, tolerable);
    });
    if (!beside) take_beta();
  }
  // If the solve throws, the search is still joined (a std::async future's destructor waits).

  const double remaining = settings.solver.time_limit_s - since(t0);
  if (remaining > 0.0) {
    synth::SolverSettings solver = settings.solver;
    solver.time_limit_s = remaining;
    if (uses_alpha_search(settings, res.backend))
      run_alpha_search(solve_model, settings, solver, res);
    else
      res.run = synth::solve_design(solve_model, settings.design, res.backend, solver);
  } else {
    res.run.backend = res.backend;
    res.run.result.status = synth::SolveStatus::TimeLimit;
    res.run.result.message = "the time limit was used up before the solve (by the beta search)";
    res.run.result.raw_status_name = "not run";
  }
  const synth::SolveStatus status = res.run.result.status;
  // Finished: the backend decided (an optimum, a feasible point it could not improve, or
  // infeasibility); anything else is a stopped run, never a design.
  res.finished = status == synth::SolveStatus::Optimal || status == synth::SolveStatus::Feasible ||
                 status == synth::SolveStatus::Infeasible;
  if (!res.run.has_design) {
    beta_star.give(std::numeric_limits<double>::quiet_NaN());
    take_beta();
    res.outcome = Outcome::NoDesign;
    res.verdict = verify::Verdict::Inconclusive;
    res.message = "the backend returned no usable point";
    decide_infeasible(model, settings, res);
    res.timings.total_s = since(t0);
    return res;
  }

  t = Clock::now();
  GainsFile g = synth::to_gains_file(solve_model, settings.design, res.run);
  beta_star.give(g.beta);  // state scaling leaves β unchanged (scaling.hpp: refused where it would not)
  take_beta();
  g.beta_required = res.beta_required;
  g.beta_required_lower = res.beta_required_lower;
  res.timings.gains_s = since(t);
  t = Clock::now();
  if (res.scaling) {
    // The certificate in the scaled coordinates is information (exactly congruent to the
    // original one); the verdict is the original coordinates', the one `tsobs verify` will
    // reproduce from the gains file.
    res.scaled_certificate = certify_or_inconclusive(scaled, g, settings.certify);
    g = unscale_gains(g, model, *res.scaling);
  }
  res.certificate = certify_or_inconclusive(model, g, settings.certify);
  res.point_verified = res.certificate.verdict == verify::Verdict::Verified;
  // The margin objective of a homogeneous problem without bounds (nominal, dmvt) is unbounded:
  // every margin is reached by scaling P and W, so the first point that verifies is the answer.
  const bool homogeneous_unbounded = settings.design.objective == synth::Objective::Feasible &&
                                     status == synth::SolveStatus::Unbounded && res.point_verified &&
                                     !condition_info(settings.design.condition).has_beta;
  if (homogeneous_unbounded) res.finished = true;
  res.verdict = res.finished ? res.certificate.verdict : verify::Verdict::Inconclusive;
  res.outcome = res.finished ? Outcome::Decided : Outcome::Stopped;
  res.message = res.finished ? res.certificate.message
                             : std::string("the run was stopped (") + synth::to_string(status) +
                                   ") before the backend finished; not a design";
  res.observer_proved = res.verified() && res.certificate.observer_proved();
  if (res.verified() && homogeneous_unbounded) {
    res.optimality = "unbounded";
  } else if (res.verified()) {
    certify_interval(model, settings, g, res);
    res.optimality = optimality(settings, res);
  } else if (res.finished) {
    decide_infeasible(model, settings, res);
  }
  g.verdict = verify::to_string(res.verdict);
  g.margin = res.certificate.margin;
  res.limits = g.active_bounds;
  for (const std::string& c : formulation_caps(settings.design, g)) res.limits.push_back(c);
  // The gains file carries what is known of the optimum (options: no schema change).
  g.options["optimality"] = res.optimality;
  if (res.interval)
    g.options["objective_interval"] = {{"units", res.interval->units},
                                       {"lower", json_number(res.interval->lower)},
                                       {"upper", json_number(res.interval->upper)},
                                       {"relative_width", json_number(res.interval->relative_width)}};
  res.timings.certify_s = since(t);
  res.timings.total_s = since(t0);
  g.total_time_s = res.timings.total_s;
  res.gains = std::move(g);
  return res;
}

}  // namespace tsobs::pipeline
