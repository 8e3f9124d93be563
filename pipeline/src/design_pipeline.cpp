// The design pipeline (design_pipeline.hpp).

#include "tsobs/pipeline/design_pipeline.hpp"

#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace tsobs::pipeline {
namespace {

using Clock = std::chrono::steady_clock;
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

/// Step 2: the β the domain requires (Eq 35), on the original model: β_req is a property of the
/// plant in its own coordinates. Only tsobs's own certified bounds are recorded as "certified";
/// a number the model file gives is checked against the search's attained ratio — refused with
/// the witness when exceeded, otherwise left to verify as a named assumption.
void beta_required(const TSModel& model, const Settings& s, double time_left, Result& res) {
  const bool structured = s.design.condition == Condition::Structured;
  const std::optional<double>& known = structured ? model.beta_required_structured : model.beta_required_upper;
  const Provenance from = structured ? model.beta_required_structured_from : model.beta_required_upper_from;
  const std::string no_search = why_no_search(model);
  if (!s.compute_beta_required || !no_search.empty()) {
    if (known && from == Provenance::Computed) res.beta_required = *known;
    if (s.compute_beta_required) res.beta_note = "no global search of the required beta: " + no_search;
    return;
  }
  synth::BetaBoundSettings bs = s.beta;
  bs.structured = structured;
  // The search gets what is left of the time limit: stopping it early weakens the lower
  // estimate, never the certified upper bound.
  bs.time_limit_s = std::max(1e-3, std::min(bs.time_limit_s, time_left));
  bs.validate();
  res.beta_bound = synth::compute_beta_bound(model, bs);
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
  return design.objective == synth::Objective::MaxAlpha ? "ipopt" : "barrier";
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

  if (condition_info(settings.design.condition).has_beta) {
    t = Clock::now();
    beta_required(model, settings, settings.solver.time_limit_s - since(t0), res);
    res.timings.beta_s = since(t);
  }

  const double remaining = settings.solver.time_limit_s - since(t0);
  if (remaining > 0.0) {
    synth::SolverSettings solver = settings.solver;
    solver.time_limit_s = remaining;
    res.run = synth::solve_design(solve_model, settings.design, res.backend, solver);
  } else {
    res.run.backend = res.backend;
    res.run.result.status = synth::SolveStatus::TimeLimit;
    res.run.result.message = "the time limit was used up before the solve (by the beta search)";
    res.run.result.raw_status_name = "not run";
  }
  res.finished = res.run.result.status == synth::SolveStatus::Optimal ||
                 res.run.result.status == synth::SolveStatus::Feasible;
  if (!res.run.has_design) {
    res.outcome = Outcome::NoDesign;
    res.verdict = verify::Verdict::Inconclusive;
    res.message = "the backend returned no usable point";
    res.timings.total_s = since(t0);
    return res;
  }

  t = Clock::now();
  GainsFile g = synth::to_gains_file(solve_model, settings.design, res.run);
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
  res.verdict = res.finished ? res.certificate.verdict : verify::Verdict::Inconclusive;
  res.outcome = res.finished ? Outcome::Decided : Outcome::Stopped;
  res.message = res.finished ? res.certificate.message
                             : std::string("the run was stopped (") + synth::to_string(res.run.result.status) +
                                   ") before the backend finished; not a design";
  res.observer_proved = res.verified() && res.certificate.observer_proved();
  g.verdict = verify::to_string(res.verdict);
  g.margin = res.certificate.margin;
  res.limits = g.active_bounds;
  for (const std::string& c : formulation_caps(settings.design, g)) res.limits.push_back(c);
  res.timings.certify_s = since(t);
  res.timings.total_s = since(t0);
  g.total_time_s = res.timings.total_s;
  res.gains = std::move(g);
  return res;
}

}  // namespace tsobs::pipeline
