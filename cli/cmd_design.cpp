// tsobs design MODEL --condition C [...]: parse the flags, run the design pipeline
// (tsobs/pipeline/design_pipeline.hpp: detectability, the β bound, the solve, verify's verdict),
// print its report, write the gains file. A gains file is written (atomically) only for a
// verified design of a finished solve; a failed run never touches an existing one.
//
// "Finished" means the backend returned Optimal or Feasible. A run stopped by --time-limit (or by
// an iteration limit, a diverging variable or numerical trouble) is not a design even when the
// point where it stopped happens to certify: that point is checked and reported ("the stopped
// point would verify"), but the verdict is "inconclusive", the exit code 1 and no gains file is
// written. Why: the user asked for a design with an objective; a point that is whatever the clock
// left is not that, and a scripted pipeline must not take it for one.
//
// --time-limit bounds the whole run: the β search gets what is left of it (at most its own 60 s)
// and the solve what is left after that. Certification after the solve is not limited (it is a
// few dense eigenvalue problems per rule: milliseconds at these sizes).
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"
#include "sample_period_report.hpp"

#include "tsobs/model/certificate_file.hpp"
#include "tsobs/model/condition.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/pipeline/design_pipeline.hpp"
#include "tsobs/pipeline/robustness.hpp"
#include "tsobs/synth/sdpa.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>

namespace tsobs::cli {
namespace {

struct DesignCommand {
  DesignOptions d;
  std::string backend = "auto";
  std::string output;
  std::string report_path;
  std::string certificate;
  bool json = false;
  bool verbose = false;
  double time_limit = 600.0;
  double tolerance = 1e-8;
  std::string algorithm;
  int beta_evaluations = 20000;
  bool full_beta_search = false;
  std::uint64_t seed = 1;
  std::string formulation = "auto";
  std::string scale_states = "none";
  bool robustness = true;
  int threads = 0;
  bool quiet = false;
};

/// Progress of a long solve on stderr (the report itself goes to stdout): nothing during the first
/// 2 s, then a line at most every 2 s — stage, iteration, objective, gap bound, elapsed.
std::function<void(const synth::SolveProgress&)> progress_printer() {
  using Clock = std::chrono::steady_clock;
  auto last = std::make_shared<Clock::time_point>(Clock::now());
  const auto start = Clock::now();
  return [last, start](const synth::SolveProgress& p) {
    const auto now = Clock::now();
    if (now - start < std::chrono::seconds(2) || now - *last < std::chrono::seconds(2)) return;
    *last = now;
    std::cerr << "tsobs design: " << p.stage << ", iteration " << p.iteration << ", objective " << fmt(p.objective, 8)
              << ", gap bound " << fmt(p.gap, 3) << ", "
              << fmt_fixed(std::chrono::duration<double>(now - start).count(), 1) << " s\n";
  };
}

/// How far each physical parameter can move with the design still proved (robustness.hpp); returns
/// the time it took [s].
double report_robustness(std::ostream& rep, nlohmann::json& j, const TSModel& model, const pipeline::Result& r,
                       const pipeline::Settings& s) {
  pipeline::RobustnessSettings rs;
  rs.threads = s.solver.barrier.threads;  // --threads: 0, every core
  const pipeline::Robustness rb = pipeline::parameter_robustness(model, *r.gains, s.certify, rs);
  if (rb.parameters.empty()) return rb.time_s;
  rep << "Robustness (one parameter at a time: the model rebuilt with the changed value, the same gains re-proved by verify"
      << (rb.observer ? ", the LMI and the observer guarantee" : ", the LMI") << "; each end shown was itself re-proved, "
      << "values in between are not each proved; " << rb.proofs << " proofs, " << fmt(rb.time_s, 3) << " s):\n";
  j["robustness"] = nlohmann::json::array();
  for (const auto& p : rb.parameters) {
    auto end = [](double v, bool at_limit) { return fmt(100.0 * v, 4) + " %" + (at_limit ? " (the search's limit)" : ""); };
    rep << "  " << p.name << " = " << fmt(p.value) << ": proved from -" << end(p.down, p.down_at_limit) << " to +"
        << end(p.up, p.up_at_limit) << "\n";
    if (!p.down_reason.empty()) rep << "      below: " << p.down_reason << "\n";
    if (!p.up_reason.empty()) rep << "      above: " << p.up_reason << "\n";
    j["robustness"].push_back({{"parameter", p.name}, {"value", p.value}, {"down", p.down}, {"up", p.up},
                               {"down_at_limit", p.down_at_limit}, {"up_at_limit", p.up_at_limit},
                               {"down_reason", p.down_reason}, {"up_reason", p.up_reason}});
  }
  if (!rb.complete) rep << "  (time limit: some parameters were not searched)\n";
  return rb.time_s;
}

void print_certificate(std::ostream& os, const InfeasibilityCertificate& cert, bool vertices) {
  os << "  dual certificate (Z_i >= 0, C Z_i = 0, sum_i (A_i Z_i + Z_i A_i' + 2 alpha Z_i) >= 0):\n";
  int shown = 0;
  for (std::size_t i = 0; i < cert.Z.size(); ++i) {
    if (cert.Z[i].norm() == 0.0) continue;
    if (++shown > 2) {
      os << (vertices ? "    ... (same Z for the other vertices)\n" : "    ... (same Z for the other rules)\n");
      break;
    }
    os << "    Z_" << i + 1 << (vertices ? " (vertex " : " (rule ") << i + 1 << ") =\n";
    Eigen::IOFormat f(6, 0, "  ", "\n", "      [", "]");
    os << cert.Z[i].format(f) << "\n";
  }
}

/// dmvt works on the Jacobian vertices: the detectability text, written for rules, says "vertex".
std::string vertex_wording(std::string t) {
  const std::pair<const char*, const char*> words[] = {{"rules", "vertices"}, {"rule", "vertex"}};
  for (const auto& [from, to] : words) {
    const std::string f = from;
    for (std::size_t pos = 0; (pos = t.find(f, pos)) != std::string::npos;) {
      const bool start = pos == 0 || !std::isalpha(static_cast<unsigned char>(t[pos - 1]));
      const bool end = pos + f.size() >= t.size() || !std::isalpha(static_cast<unsigned char>(t[pos + f.size()]));
      if (start && end) {
        t.replace(pos, f.size(), to);
        pos += std::string(to).size();
      } else {
        pos += f.size();
      }
    }
  }
  return t;
}

/// The pipeline's settings from the flags; throws std::invalid_argument naming the flag.
pipeline::Settings to_pipeline_settings(const DesignCommand& o) {
  pipeline::Settings s;
  s.design = to_settings(o.d);
  if (o.formulation != "full" && o.formulation != "reduced" && o.formulation != "auto")
    throw std::invalid_argument("--formulation: expected full, reduced or auto, got '" + o.formulation + "'");
  s.design.reduced = o.formulation == "reduced" ||
                     (o.formulation == "auto" && pipeline::auto_reduced(s.design, o.backend));
  if (o.scale_states != "none" && o.scale_states != "auto")
    throw std::invalid_argument("--scale-states: expected auto or none, got '" + o.scale_states + "'");
  s.scale_states = o.scale_states == "auto";
  s.backend = o.backend;
  s.solver.time_limit_s = o.time_limit;
  s.solver.tolerance = o.tolerance;
  s.solver.verbose = o.verbose;
  s.solver.barrier.threads = o.threads;
  if (!o.json && !o.quiet && !o.verbose) s.solver.progress = progress_printer();
  // --algorithm names an algorithm of the backend that will run (auto resolved first).
  synth::set_algorithm(s.solver, pipeline::resolve_backend(o.backend, s.design), o.algorithm);
  s.beta.seed = static_cast<unsigned>(o.seed);
  s.beta.max_evaluations = o.beta_evaluations;
  s.full_beta_search = o.full_beta_search;
  s.validate();
  return s;
}

/// The report of a run that the detectability certificate decided.
void report_not_detectable(std::ostream& rep, nlohmann::json& j, const pipeline::Result& r, const DesignCommand& o,
                           bool dmvt) {
  auto wording = [&](const std::string& t) { return dmvt ? vertex_wording(t) : t; };
  const verify::CertificateCheck& chk = *r.detectability_check;
  rep << "Verdict: INFEASIBLE - no observer with a common Lyapunov matrix exists for this sensor set.\n";
  rep << "  why: " << wording(r.detectability.certificate->reason) << "\n";
  print_certificate(rep, *r.detectability.certificate, dmvt);
  rep << "  certificate re-checked: min eig Z = " << fmt(chk.min_eig_Z, 3) << ", max |C Z| = " << fmt(chk.max_CZ, 3)
      << ", min eig of the sum = " << fmt(chk.min_eig_sum, 3) << " (tolerance " << fmt(chk.tolerance, 3) << ")\n";
  rep << "  The solver was not run: the certificate settles the question.\n";
  rep << "What does work:\n"
      << "  - the observable quotient: `tsobs analyze " << o.d.model_path
      << " --write-quotient Q.json`, then design Q.json (for the FJRM: examples/fjrm-twist.json,\n"
      << "    the twist model, estimable from the motor velocity alone; absolute angles are then\n"
      << "    known only up to their initial values, x1 = x1(0) + integral of y);\n"
      << "  - or a sensor that sees the mode (for the FJRM: a motor encoder, examples/fjrm-encoder.json).\n";
  if (!o.output.empty()) rep << "Gains file not written (" << o.output << " left untouched).\n";
  j["status"] = "not_run";
  j["finished"] = false;
  j["reason"] = wording(r.detectability.certificate->reason);
  j["certificate_check"] = {{"min_eig_Z", chk.min_eig_Z}, {"max_CZ", chk.max_CZ}, {"min_eig_sum", chk.min_eig_sum},
                            {"tolerance", chk.tolerance}};
  for (const char* k : {"objective", "alpha", "beta", "beta_required", "margin"}) j[k] = nullptr;
  j["iterations"] = 0;
}

/// The verdict lines of an infeasibility certificate (re-checked by verify).
void report_infeasibility(std::ostream& rep, const verify::InfeasibilityProof& p) {
  rep << "Verdict: INFEASIBLE - " << p.message << "\n";
  rep << "  dual (Farkas) certificate of the barrier, re-checked by verify from the model and the certificate: it "
         "covers "
      << p.covers << (p.all_designs ? "" : " (not: every P and every gain)") << "\n";
}

/// A dual certificate that verify proves only for a smaller common K than the run's bounds: no
/// verdict (the run's own problem may be feasible), said as such.
void report_partial_infeasibility(std::ostream& rep, const pipeline::Result& r) {
  if (!r.infeasibility || !r.infeasibility->proved || r.infeasibility->covers_own_set) return;
  rep << "  the run's dual point proves less than the run's problem: " << r.infeasibility->message
      << " - a smaller set than the run's bounds, so no verdict (a tighter --tolerance gives a better dual point)\n";
}

/// The certificate's JSON (`certificate` of design and verify).
nlohmann::json infeasibility_json(const verify::InfeasibilityProof& p) {
  return {{"kind", "farkas"},
          {"proved", p.proved},
          {"covers", p.covers},
          {"all_designs", p.all_designs},
          {"bound_p", json_number(p.bound_p)},
          {"bound_w", json_number(p.bound_w)},
          {"bound_k_max", json_number(p.bound_k_max)},
          {"covers_run_bounds", p.covers_own_set},
          {"margin_lower", json_number(p.margin_lower)},
          {"message", p.message}};
}

/// The report of the design a backend returned (finished or stopped).
/// solver: the "Solver: ..." lines, printed after the verdict when the verdict is infeasible (the
/// backend's status and the point it ended at are details of the proof then, not the result).
void report_design(std::ostream& rep, nlohmann::json& j, const pipeline::Result& r, const pipeline::Settings& s,
                   const std::string& solver) {
  const GainsFile& g = *r.gains;
  const verify::Certificate& cert = r.certificate;
  const bool infeasible = r.verdict == verify::Verdict::Infeasible && r.infeasibility;
  if (infeasible) {
    report_infeasibility(rep, *r.infeasibility);
    rep << "  " << solver;
    rep << "  the point the backend ended at is not a design: alpha = " << fmt(g.alpha, 10) << ", beta* = "
        << fmt(g.beta, 10) << ", cond(P) = " << fmt(g.cond_P, 4) << "; " << cert.message << "\n";
  } else {
    rep << solver;
    if (!r.finished)
      rep << "  The backend did not finish (" << synth::to_string(r.run.result.status)
          << "); the point below is what it stopped at, checked anyway:\n";
    rep << (r.finished ? "Design" : "Stopped at") << ": alpha = " << fmt(g.alpha, 10) << ", beta* = " << fmt(g.beta, 10)
        << ", cond(P) = " << fmt(g.cond_P, 4) << ", max Re eig(A_i - G_i C) = " << fmt(cert.max_real_eig_rules)
        << " (random convex combinations: " << fmt(cert.max_real_eig_combinations) << ")\n";
  }
  if (!r.limits.empty() && !infeasible) {
    rep << "  active bounds (the optimum is limited by them, not by the plant):";
    for (const auto& b : r.limits) rep << " [" << b << "]";
    rep << "\n";
  }
  if (s.design.objective != synth::Objective::Feasible && r.verified()) {
    const bool user_bounds = s.design.bound_p || s.design.bound_w;
    if (!r.limits.empty())
      rep << "Optimum: at the bounds listed above - the plant's supremum may be larger (or unbounded); the "
             "value is certified only as reached, not as the supremum.\n";
    else if (!user_bounds)
      rep << "Optimum: as the backend reports it, without bounds on P and W_i - where the supremum is only "
             "approached as the gains grow, the backend may stop short of it; the value above is what is "
             "certified.\n";
  }
  if (condition_info(s.design.condition).has_beta && std::isfinite(r.beta_required) && r.verdict != verify::Verdict::Infeasible)
    rep << "  beta* / beta_required = " << fmt(g.beta / r.beta_required, 4) << "\n";
  if (r.scaled_certificate)
    rep << "  in the scaled coordinates: " << verify::to_string(r.scaled_certificate->verdict) << ", margin "
        << fmt(r.scaled_certificate->margin, 4) << " (exactly congruent to the original blocks; the verdict below is "
        << "the original coordinates')\n";
  if (r.scaled_certificate && r.scaled_certificate->verdict == verify::Verdict::Verified && !r.point_verified)
    rep << "  hint: the unscaled blocks are D^-1 M~ D^-1 (cond(D)^2 = 2^"
        << 2 * (*std::max_element(r.scaling->exponents.begin(), r.scaling->exponents.end()) -
                *std::min_element(r.scaling->exponents.begin(), r.scaling->exponents.end()))
        << "); a smaller --bound-p (a better conditioned P~) may keep them provable in the original "
           "coordinates\n";
  if (infeasible) {
    // the verdict came first
  } else if (r.finished) {
    rep << "Verdict: " << verify::to_string(r.verdict) << " - " << cert.message << "\n";
  } else {
    rep << "Verdict: inconclusive - the run was stopped (" << synth::to_string(r.run.result.status)
        << ") before the backend finished; not a design. The stopped point "
        << (r.point_verified ? "would verify" : "does not verify either") << " (" << cert.message << ")\n";
  }
  if (!infeasible) report_partial_infeasibility(rep, r);
  rep << "  margin " << fmt(cert.margin, 4) << " against a rounding bound of " << fmt(cert.proof_bound, 3) << "\n";
  if (r.interval) {
    const pipeline::ObjectiveInterval& iv = *r.interval;
    rep << "Optimum: " << iv.units << "* in [" << fmt(iv.lower, 10) << ", " << fmt(iv.upper, 10)
        << "] (certified; relative width " << fmt(iv.relative_width, 3) << "): " << r.optimality
        << (r.optimality == "contradicted" ? " - the backend reported optimal, the certified bound says otherwise" : "")
        << "\n    the upper bound holds for " << iv.covers
        << (iv.bounded_subset ? " - a set the run did not bound: designs outside it are not covered" : "") << "\n";
  } else if (r.verified() && r.optimality == "unbounded") {
    rep << "Optimum: unbounded - the problem is homogeneous without bounds (every margin is reached by scaling P "
           "and the gains); the design above is the first point that verifies\n";
  } else if (r.verified() && s.design.objective != synth::Objective::Feasible) {
    rep << "Optimum: " << r.optimality << " - no certified bound on the other side (the run has no dual point that verify can re-check)\n";
  }
  rep << "Observer guarantee: " << (r.verified() && r.finished ? cert.headline() : std::string("NOT proved")) << " - "
      << (r.verdict == verify::Verdict::Infeasible ? std::string("no design exists")
          : r.finished                              ? cert.guarantee
                                                    : std::string("nothing is claimed for a stopped run"))
      << "\n";
  j["alpha"] = g.alpha;
  j["beta"] = json_number(g.beta);
  j["margin"] = cert.margin;
  j["proof_bound"] = cert.proof_bound;
  j["max_real_eig"] = cert.max_real_eig_rules;
  j["cond_P"] = json_number(g.cond_P);
  j["active_bounds"] = r.limits;
  j["guarantee"] = cert.guarantee;
  j["assumptions"] = cert.assumptions;
  j["message"] = cert.message;
  j["stopped_point_verdict"] = verify::to_string(cert.verdict);
  if (r.scaled_certificate) j["scaled_verdict"] = verify::to_string(r.scaled_certificate->verdict);
  j["optimality"] = r.optimality;
  j["objective_lower"] = r.interval ? json_number(r.interval->lower) : nlohmann::json(nullptr);
  j["objective_upper"] = r.interval ? json_number(r.interval->upper) : nlohmann::json(nullptr);
  j["objective_relative_width"] = r.interval ? json_number(r.interval->relative_width) : nlohmann::json(nullptr);
  j["objective_units"] = r.interval ? nlohmann::json(r.interval->units) : nlohmann::json(nullptr);
  j["objective_upper_covers"] = r.interval ? nlohmann::json(r.interval->covers) : nlohmann::json(nullptr);
  j["objective_upper_bounded_subset"] = r.interval ? nlohmann::json(r.interval->bounded_subset) : nlohmann::json(nullptr);
}

/// The discrete observer of a verified design (docs/design.md §12): designed for (its Euler vertex
/// blocks were part of the problem) or not, the period is certified from the gains alone. True
/// when certified (or not asked for).
bool report_sample_period(std::ostream& rep, nlohmann::json& j, const TSModel& model, const pipeline::Result& r,
                          const DesignCommand& o) {
  if (!o.d.sample_time) return true;
  if (!r.verified()) {
    rep << "Sample period: not certified (the design is not verified)\n";
    j["sample_time_verdict"] = verify::to_string(verify::Verdict::Inconclusive);
    j["max_sample_time"] = nullptr;
    return false;
  }
  const SamplePeriodReport sp =
      run_sample_period(model, *r.gains, *o.d.sample_time, verify::parse_discrete_method(o.d.method, "--method"));
  rep << (o.d.designs_for_sample_time()
              ? "Sample period: designed for (the Euler vertex blocks M_i'PM_i <= (1 - 2 alpha T)P were part of the "
                "problem), certified from the gains:\n"
              : "Sample period: not designed for (the discrete blocks are LMIs for Euler with nominal or dmvt only), "
                "certified after the design:\n");
  j["designed_for_sample_time"] = o.d.designs_for_sample_time();
  print_sample_period(rep, sp);
  j.update(sample_period_json(sp));
  return sp.at.verdict == verify::Verdict::Verified;
}

int run_design(const DesignCommand& o) {
  const TSModel model = load_model_file(o.d.model_path);
  const pipeline::Settings settings = to_pipeline_settings(o);
  if (!o.output.empty()) check_output_path(o.output, "--output");
  if (!o.report_path.empty()) check_output_path(o.report_path, "--report");
  if (!o.certificate.empty()) check_output_path(o.certificate, "--certificate");
  const pipeline::Result r = pipeline::run_design(model, settings);
  const synth::DesignSettings& ds = settings.design;
  const ConditionInfo& info = condition_info(ds.condition);

  std::ostringstream rep;
  nlohmann::json j;
  double robustness_s = 0.0;
  j["model"] = model.name;
  j["condition"] = info.name;
  j["objective_kind"] = synth::to_string(ds.objective);
  j["backend"] = r.backend;
  j["formulation"] = o.formulation;
  j["formulation_used"] = ds.reduced ? "reduced" : "full";
  // nominal proves the observer only when its premises are measured: say which this model's are.
  const std::string premise_note =
      ds.condition != Condition::Nominal ? std::string()
      : model.premises_measured()        ? std::string("; premises measured")
                                         : std::string("; premises NOT measured: it proves the local error dynamics, "
                                                       "not the observer");
  rep << "Design: " << model.name << ", condition " << info.name << " (" << info.inequality << premise_note
      << "), objective " << synth::to_string(ds.objective) << ", backend " << r.backend
      << (ds.reduced ? (o.formulation == "auto" ? ", reduced formulation (auto)" : ", reduced formulation") : "")
      << "\n";
  rep << "  " << model.rules() << " rules, " << model.n() << " states, " << model.p() << " output(s); epsilon "
      << fmt(ds.epsilon, 3) << ", bounds P <= " << (ds.bound_p ? fmt(*ds.bound_p) : "none")
      << " I, ||W_i|| <= " << (ds.bound_w ? fmt(*ds.bound_w) : "none") << "\n";
  if (settings.scale_states) {
    j["state_scaling"] = r.scaling ? nlohmann::json(r.scaling->exponents) : nlohmann::json(nullptr);
    if (r.scaling)
      rep << "State scaling: " << r.scaling->describe(model.states) << " (x = D x~, D = diag of powers of 2, exact);\n"
          << "  entry spread of the rule matrices " << fmt(r.scaling->spread_before, 3) << " -> "
          << fmt(r.scaling->spread_after, 3)
          << "; the bounds above hold in the scaled coordinates; P and G are mapped back and certified in the "
             "original ones\n";
    else
      rep << "State scaling: identity (balancing found nothing to scale)\n";
  }

  bool sampled_ok = !o.d.sample_time;  // a period asked for must be certified too
  if (r.outcome == pipeline::Outcome::NotDetectable) {
    report_not_detectable(rep, j, r, o, info.on_jacobian_vertices);
  } else {
    if (!r.detectability.detectable) {
      const std::string why = describe_unobservable(r.detectability, model);
      rep << "Warning: the model is not detectable (" << (info.on_jacobian_vertices ? vertex_wording(why) : why)
          << ") but no certificate passed its re-check; solving anyway.\n";
    }
    if (r.beta_bound) {
      const bool structured = ds.condition == Condition::Structured;
      rep << "Required beta (Eq 35" << (structured ? ", structured channel ||phi|| / ||E e||" : ", ||Delta|| / ||e||")
          << "): certified upper bound " << fmt(r.beta_required) << ", global-search lower estimate "
          << fmt(r.beta_required_lower) << " (" << r.beta_bound->evaluations << " evaluations, seed " << o.seed << ", "
          << fmt(r.beta_bound->time_s, 3) << " s)\n";
      if (!r.beta_bound->ended_early.empty())
        rep << "  the search ended early: " << r.beta_bound->ended_early
            << " (--full-beta-search spends all " << o.beta_evaluations << " evaluations on the estimate)\n";
      const auto& given = structured ? r.beta_bound->given_structured : r.beta_bound->given_upper;
      if (given)
        rep << "  the model file gives " << (structured ? "mismatch.beta = " : "beta_required = ") << fmt(*given)
            << ": not contradicted by the search (attained " << fmt(r.beta_required_lower)
            << "), not proved by tsobs - an assumption of the guarantee below\n";
    }
    if (!r.beta_note.empty()) rep << "Required beta: " << r.beta_note << "\n";
    const synth::SolveResult& sr = r.run.result;
    std::ostringstream solver;
    solver << "Solver: " << synth::to_string(sr.status) << " (" << sr.raw_status_name << ", code " << sr.raw_status
           << "), " << sr.iterations << " iterations, " << fmt(r.run.solve_time_s, 3) << " s; objective "
           << fmt(r.run.objective, 10) << "\n";
    if (!sr.message.empty()) solver << "  " << sr.message << "\n";
    j["status"] = synth::to_string(sr.status);
    j["finished"] = r.finished;
    j["raw_status"] = sr.raw_status;
    j["raw_status_name"] = sr.raw_status_name;
    j["objective"] = json_number(r.run.objective);
    j["iterations"] = sr.iterations;
    j["solve_time_s"] = r.run.solve_time_s;
    j["beta_required"] = json_number(r.beta_required);
    j["beta_required_lower"] = json_number(r.beta_required_lower);
    if (r.beta_bound)
      j["beta_search"] = {{"evaluations", r.beta_bound->evaluations},
                          {"ended_early", r.beta_bound->ended_early.empty() ? nlohmann::json(nullptr)
                                                                            : nlohmann::json(r.beta_bound->ended_early)}};
    if (r.run.reduced) {
      // The reduced optimum, the back-off at which the gains were recovered and their sizes
      // (synth/design.hpp, reduced.hpp); the text report has them in the solver's message.
      const synth::GainRecovery& rec = r.run.recovery;
      j["reduced"] = {{"objective", json_number(r.run.reduced_objective)},
                      {"recovered", r.run.has_design},
                      {"backoff", r.run.has_design ? json_number(r.run.backoff) : nlohmann::json(nullptr)},
                      {"max_norm_W", json_number(rec.max_norm_W)},
                      {"max_norm_G", json_number(rec.max_norm_G)},
                      {"min_margin_over_proof_bound", json_number(rec.min_margin_ratio)},
                      {"why_not", rec.ok ? nlohmann::json(nullptr) : nlohmann::json(rec.why)}};
    }
    if (r.outcome == pipeline::Outcome::NoDesign && r.verdict == verify::Verdict::Infeasible) {
      report_infeasibility(rep, *r.infeasibility);  // the verdict leads, the solver's status is a detail of it
      rep << "  " << solver.str();
      for (const char* k : {"alpha", "beta", "margin"}) j[k] = nullptr;
      if (!o.output.empty()) rep << "Gains file not written (" << o.output << " left untouched).\n";
    } else if (r.outcome == pipeline::Outcome::NoDesign) {
      rep << solver.str() << "Verdict: INCONCLUSIVE - the backend returned no usable point.\n";
      report_partial_infeasibility(rep, r);
      for (const char* k : {"alpha", "beta", "margin"}) j[k] = nullptr;
      if (!o.output.empty()) rep << "Gains file not written (" << o.output << " left untouched).\n";
    } else {
      report_design(rep, j, r, settings, solver.str());
      if (r.verified() && o.robustness) robustness_s = report_robustness(rep, j, model, r, settings);
      sampled_ok = report_sample_period(rep, j, model, r, o);
      if (r.verified() && sampled_ok && !o.output.empty()) {
        write_gains_file_atomic(o.output, *r.gains);
        rep << "Gains written to " << o.output << "\n";
        j["gains_file"] = o.output;
      } else if (!o.output.empty()) {
        rep << "Gains file not written: "
            << (!r.finished    ? "the run did not finish"
                : !r.verified() ? "the design is not verified"
                                : "the sample period asked for is not certified")
            << " (" << o.output << " left untouched).\n";
      }
    }
  }
  if (r.infeasibility) j["certificate"] = infeasibility_json(*r.infeasibility);
  if (r.alpha_search) {
    nlohmann::json probes = nlohmann::json::array();
    for (const synth::AlphaProbe& p : r.alpha_search->probes)
      probes.push_back({{"alpha", p.alpha}, {"value", json_number(p.value)}, {"slope", json_number(p.slope)},
                        {"achieved_alpha", json_number(p.achieved)}, {"feasible", p.feasible},
                        {"refuted", p.refuted}, {"refutation_unconfirmed", p.unconfirmed},
                        {"status", synth::to_string(p.status)},
                        {"iterations", p.iterations}});
    j["alpha_search"] = {{"alpha_lo", json_number(r.alpha_search->alpha_lo)},
                         {"alpha_hi", json_number(r.alpha_search->alpha_hi)},
                         {"solves", r.alpha_search->probes.size()},
                         {"message", r.alpha_search->message},
                         {"probes", probes}};
  }
  if (!o.certificate.empty()) {
    if (r.dual_certificate) {
      write_certificate_file_atomic(o.certificate, *r.dual_certificate);
      rep << "Dual certificate written to " << o.certificate << " (re-check: tsobs verify " << o.d.model_path << " "
          << o.certificate << ")\n";
      j["certificate_file"] = o.certificate;
    } else {
      rep << "Dual certificate not written: the run has none (" << o.certificate << " left untouched).\n";
    }
  }
  j["verdict"] = verify::to_string(r.verdict);
  j["observer_proved"] = r.observer_proved;
  j["time_s"] = r.timings.total_s;
  // Where the time went [s]; the β search ran beside the solve (design_pipeline.cpp), so the
  // stages may sum to more than the total.
  j["timings"] = {{"detectability_s", r.timings.detectability_s}, {"beta_s", r.timings.beta_s},
                  {"solve_s", r.run.solve_time_s},           {"certify_s", r.timings.certify_s},
                  {"robustness_s", robustness_s},           {"total_s", r.timings.total_s}};
  if (o.json) std::cout << j.dump(2) << "\n"; else std::cout << rep.str();
  if (!o.report_path.empty()) write_text_file_atomic(o.report_path, rep.str());
  return r.verified() && sampled_ok ? kExitOk : kExitNotVerified;
}

struct ExportCommand {
  DesignOptions d;
  std::string output;
};

int run_export(const ExportCommand& o) {
  const TSModel model = load_model_file(o.d.model_path);
  const synth::DesignSettings settings = to_settings(o.d);
  check_output_path(o.output, "--output");
  const synth::Formulation f = synth::build_formulation(model, settings);
  synth::export_sdpa(f.problem, o.output,
                     "tsobs " TSOBS_VERSION ": " + model.name + ", condition " + synth::to_string(settings.condition) +
                         ", objective " + synth::to_string(settings.objective));
  std::cout << "Wrote " << o.output << ": " << f.problem.num_vars() << " variables, " << f.problem.blocks.size()
            << " blocks (minimise c'x; the objective that `tsobs design --json` reports)\n";
  return kExitOk;
}

}  // namespace

Runner add_design(CLI::App& app) {
  auto o = std::make_shared<DesignCommand>();
  add_design_options(app, o->d);
  app.add_option("--backend,-b", o->backend, "auto | ipopt | nlopt | barrier (auto, the default: the barrier for every condition and objective)");
  app.add_option("--output", o->output, "Gains file to write (only when the design is verified)");
  app.add_option("--report", o->report_path, "Also write the text report to this file");
  app.add_option("--certificate", o->certificate,
                 "Write the run's dual certificate (the proof of an infeasible verdict, or the bound of the certified "
                 "interval) to this file; `tsobs verify MODEL FILE` re-checks it");
  app.add_flag("--json", o->json, "Print one JSON object instead of the text report");
  app.add_flag("--verbose", o->verbose, "Let the backend print its iterations");
  app.add_option("--time-limit", o->time_limit,
                 "Wall-clock limit of the run [s]: the beta search and the solve share it. A run stopped by it "
                 "is not a design (exit 1, no gains file written)")
      ->check(finite_number("the time limit in seconds", 0.0, true));
  app.add_option("--tolerance", o->tolerance, "Backend convergence tolerance")
      ->check(finite_number("the backend tolerance", 0.0, true, 1.0));
  app.add_option("--formulation", o->formulation,
                 "auto | full | reduced: reduced eliminates the gains by the projection lemma and recovers them "
                 "in closed form (needs --bound-w none, per-rule gains: not dmvt, not max-alpha); auto (the "
                 "default) is reduced where it applies and the backend is the barrier (measured faster there, "
                 "docs/design.md §4), full otherwise");
  app.add_option("--scale-states", o->scale_states,
                 "none | auto: balance the states by a power-of-2 diagonal scaling x = D x~ before solving "
                 "(exact for nominal, dmvt, structured; refused for lipschitz); the gains file is in the original "
                 "coordinates and certified there");
  app.add_option("--algorithm", o->algorithm,
                 "Backend algorithm (barrier: primal-dual | primal; ipopt: monotone | adaptive; nlopt: LD_SLSQP | "
                 "LD_MMA | LD_CCSAQ)");
  app.add_option("--beta-evaluations", o->beta_evaluations, "Evaluations of the global search for beta_required")
      ->check(integer_at_least("the number of evaluations", 1));
  app.add_flag("--full-beta-search", o->full_beta_search,
               "Spend all --beta-evaluations on the lower estimate of beta_required; by default the search ends "
               "within its scouting round (a tenth) when that already decides the observer guarantee against the "
               "design's beta* (the same verdict, a looser printed estimate)");
  app.add_option("--seed", o->seed, "Seed of the global search")->check(integer_at_least("the seed", 0));
  app.add_flag("--quiet,-q", o->quiet, "No progress lines on stderr during long solves (--json never prints them)");
  app.add_option("--threads", o->threads,
                 "Threads of the barrier's per-rule work and of the robustness re-proofs (0: every core, the default; the result is bit-identical "
                 "for every count)")
      ->check(integer_at_least("the number of threads", 0));
  app.add_flag("!--no-robustness", o->robustness,
               "Skip the robustness report (how far each physical parameter of a plant file or the FJRM can move with "
               "the design still proved)");
  return [o] { return run_design(*o); };
}

Runner add_export_sdpa(CLI::App& app) {
  auto o = std::make_shared<ExportCommand>();
  add_design_options(app, o->d);
  app.add_option("--output", o->output, "SDPA sparse file (.dat-s) to write")->required();
  return [o] { return run_export(*o); };
}

}  // namespace tsobs::cli
