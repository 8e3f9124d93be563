// tsobs design MODEL --condition C [...]: detectability first (a re-checked certificate ends
// the run as "infeasible"), the β mismatch bound for lipschitz/structured, the solve, then the
// solver-independent certificate of verify/ decides the verdict. A gains file is written
// (atomically) only for a verified design of a finished solve; a failed run never touches an
// existing one.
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

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/model/scaling.hpp"
#include "tsobs/synth/beta_bound.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/synth/sdpa.hpp"
#include "tsobs/verify/certify.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace tsobs::cli {
namespace {

struct DesignCommand {
  DesignOptions d;
  /// auto: barrier for affine problems (measured 100x faster than ipopt on the FJRM lipschitz
  /// design, and it converges at the default bounds where ipopt does not), ipopt for max-alpha,
  /// whose bilinear alpha*P the barrier cannot take.
  std::string backend = "auto";
  std::string output;
  std::string report_path;
  bool json = false;
  bool verbose = false;
  double time_limit = 600.0;
  double tolerance = 1e-8;
  std::string algorithm;
  int beta_evaluations = 20000;
  std::uint64_t seed = 1;
  std::string formulation = "full";
  std::string scale_states = "none";
};

using Clock = std::chrono::steady_clock;

bool condition_has_beta(synth::Condition c) {
  return c == synth::Condition::Lipschitz || c == synth::Condition::Structured;
}

const char* condition_description(synth::Condition c) {
  switch (c) {
    case synth::Condition::Nominal: return "He(P A_i - W_i C) + 2 alpha P < 0 (measured premises)";
    case synth::Condition::Lipschitz: return "[He(P A_i - W_i C) + 2 alpha P + I, P; P, -gamma I] < 0, beta = gamma^(-1/2) (Eq 34)";
    case synth::Condition::Structured: return "[He(P A_i - W_i C) + 2 alpha P + beta^2 E'E, P H; H'P, -I] < 0";
    case synth::Condition::Dmvt: return "He(P J_v - W C) + 2 alpha P < 0 over the Jacobian vertices (common gain)";
  }
  return "";
}

std::string vertex_wording(std::string t);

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

/// Caps of the formulation itself (not the user's bounds, which recover_design reports): an
/// optimum at one of them is the formulation's limit, not the plant's supremum.
std::vector<std::string> formulation_caps(const synth::DesignSettings& s, const GainsFile& g) {
  std::vector<std::string> caps;
  // α is a variable in [0, alpha_max]; 1e-6 relative: two decades above the default solver
  // tolerance, as for the bound blocks (conditions.hpp).
  if (s.objective == synth::Objective::MaxAlpha && g.alpha >= s.alpha_max * (1.0 - 1e-6))
    caps.push_back("alpha <= alpha_max = " + fmt(s.alpha_max) + " (--alpha-max)");
  // lipschitz max-beta: the (2,2) block -gamma I <= -epsilon I makes gamma >= epsilon, so
  // beta* <= 1/sqrt(epsilon). Within a factor 2 of that cap the optimum is the cap's.
  if (s.objective == synth::Objective::MaxBeta && s.condition == synth::Condition::Lipschitz &&
      std::isfinite(g.beta) && g.beta >= 0.5 / std::sqrt(s.epsilon))
    caps.push_back("gamma >= epsilon, i.e. beta* <= 1/sqrt(epsilon) = " + fmt(1.0 / std::sqrt(s.epsilon)) +
                   " (--epsilon)");
  return caps;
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

int run_design(const DesignCommand& opts) {
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  const TSModel model = load_model_file(opts.d.model_path);
  synth::DesignSettings settings = to_settings(opts.d);
  if (opts.formulation != "full" && opts.formulation != "reduced")
    throw std::invalid_argument("--formulation: expected full or reduced, got '" + opts.formulation + "'");
  settings.reduced = opts.formulation == "reduced";
  if (opts.scale_states != "none" && opts.scale_states != "auto")
    throw std::invalid_argument("--scale-states: expected auto or none, got '" + opts.scale_states + "'");
  DesignCommand o = opts;
  if (o.backend == "auto") o.backend = settings.objective == synth::Objective::MaxAlpha ? "ipopt" : "barrier";
  synth::SolverSettings solver;
  solver.time_limit_s = o.time_limit;
  solver.tolerance = o.tolerance;
  solver.verbose = o.verbose;
  synth::set_algorithm(solver, o.backend, o.algorithm);
  solver.validate();
  (void)synth::make_backend(o.backend);  // unknown backend: bad input before any work
  // Build once to reject a condition that lacks its data (structured without H/E, ...) early.
  (void)synth::build_formulation(model, settings);
  if (!o.output.empty()) check_output_path(o.output, "--output");
  if (!o.report_path.empty()) check_output_path(o.report_path, "--report");
  const bool dmvt = settings.condition == synth::Condition::Dmvt;

  // State scaling (scaling.hpp): refused, before any work, where it would not be exact.
  std::optional<StateScaling> scaling;
  if (o.scale_states == "auto") {
    StateScaling sc = balance_states(model);
    const std::string why = scaling_refusal(synth::to_string(settings.condition), sc);
    if (!why.empty()) throw std::invalid_argument("--scale-states auto: " + why);
    if (!sc.identity()) scaling = sc;
  }
  const TSModel scaled = scaling ? scale_model(model, *scaling) : TSModel{};
  const TSModel& solve_model = scaling ? scaled : model;

  std::ostringstream rep;
  nlohmann::json j;
  j["model"] = model.name;
  j["condition"] = synth::to_string(settings.condition);
  j["objective_kind"] = synth::to_string(settings.objective);
  j["backend"] = o.backend;
  j["formulation"] = o.formulation;
  rep << "Design: " << model.name << ", condition " << synth::to_string(settings.condition) << " ("
      << condition_description(settings.condition) << "), objective " << synth::to_string(settings.objective)
      << ", backend " << o.backend << (settings.reduced ? ", reduced formulation" : "") << "\n";
  rep << "  " << model.rules() << " rules, " << model.n() << " states, " << model.p() << " output(s); epsilon "
      << fmt(settings.epsilon, 3) << ", bounds P <= " << (settings.bound_p ? fmt(*settings.bound_p) : "none")
      << " I, ||W_i|| <= " << (settings.bound_w ? fmt(*settings.bound_w) : "none") << "\n";
  if (o.scale_states == "auto") {
    j["state_scaling"] = scaling ? nlohmann::json(scaling->exponents) : nlohmann::json(nullptr);
    if (scaling)
      rep << "State scaling: " << scaling->describe(model.states) << " (x = D x~, D = diag of powers of 2, exact);\n"
          << "  entry spread of the rule matrices " << fmt(scaling->spread_before, 3) << " -> "
          << fmt(scaling->spread_after, 3)
          << "; the bounds above hold in the scaled coordinates; P and G are mapped back and certified in the "
             "original ones\n";
    else
      rep << "State scaling: identity (balancing found nothing to scale)\n";
  }

  // 1. Detectability of the matrices the condition uses: a re-checked certificate proves that
  //    no common-P design exists, whatever the solver would say.
  DetectabilitySettings ds;
  ds.alpha = settings.objective == synth::Objective::MaxAlpha ? 0.0 : settings.alpha;
  const DetectabilityReport det =
      dmvt ? analyze_detectability(model.jacobian_vertices, model.C, model.states, model.outputs, ds)
           : analyze_detectability(model, ds);
  auto wording = [&](const std::string& t) { return dmvt ? vertex_wording(t) : t; };
  if (det.certificate) {
    const std::vector<Mat>& sys = dmvt ? model.jacobian_vertices : model.A;
    const verify::CertificateCheck chk = verify::check_infeasibility_certificate(sys, model.C, *det.certificate);
    if (chk.valid) {
      rep << "Verdict: INFEASIBLE - no observer with a common Lyapunov matrix exists for this sensor set.\n";
      rep << "  why: " << wording(det.certificate->reason) << "\n";
      print_certificate(rep, *det.certificate, dmvt);
      rep << "  certificate re-checked: min eig Z = " << fmt(chk.min_eig_Z, 3) << ", max |C Z| = "
          << fmt(chk.max_CZ, 3) << ", min eig of the sum = " << fmt(chk.min_eig_sum, 3) << " (tolerance "
          << fmt(chk.tolerance, 3) << ")\n";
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
      j["verdict"] = "infeasible";
      j["reason"] = wording(det.certificate->reason);
      j["certificate_check"] = {{"min_eig_Z", chk.min_eig_Z}, {"max_CZ", chk.max_CZ},
                                {"min_eig_sum", chk.min_eig_sum}, {"tolerance", chk.tolerance}};
      for (const char* k : {"objective", "alpha", "beta", "beta_required", "margin"}) j[k] = nullptr;
      j["iterations"] = 0;
      j["time_s"] = elapsed();
      if (o.json) std::cout << j.dump(2) << "\n"; else std::cout << rep.str();
      if (!o.report_path.empty()) write_text_file_atomic(o.report_path, rep.str());
      return kExitNotVerified;
    }
  }
  if (!det.detectable)
    rep << "Warning: the model is not detectable (" << wording(describe_unobservable(det, model))
        << ") but no certificate passed its re-check; solving anyway.\n";

  // 2. The β the domain requires (Eq 35), for the conditions that tolerate a mismatch. Always
  //    on the original model: β_req is a property of the plant in its own coordinates.
  double beta_req = std::nan(""), beta_req_lower = std::nan("");
  if (condition_has_beta(settings.condition)) {
    const bool structured = settings.condition == synth::Condition::Structured;
    synth::BetaBoundSettings bs;
    bs.seed = static_cast<unsigned>(o.seed);
    bs.max_evaluations = o.beta_evaluations;
    bs.structured = structured;
    // The search gets what is left of --time-limit (it is a lower estimate: stopping it early
    // weakens the estimate, never the certified closed-form upper bound).
    bs.time_limit_s = std::max(1e-3, std::min(bs.time_limit_s, o.time_limit - elapsed()));
    bs.validate();
    const synth::BetaBound bb = synth::compute_beta_bound(model, bs);
    if (structured) {
      if (bb.structured_upper) beta_req = *bb.structured_upper;
      if (bb.structured_lower) beta_req_lower = *bb.structured_lower;
    } else {
      beta_req = bb.upper;
      beta_req_lower = bb.lower;
    }
    rep << "Required beta (Eq 35" << (structured ? ", structured channel ||phi|| / ||E e||" : ", ||Delta|| / ||e||")
        << "): certified upper bound " << fmt(beta_req) << ", global-search lower estimate " << fmt(beta_req_lower)
        << " (" << bb.evaluations << " evaluations, seed " << o.seed << ", " << fmt(bb.time_s, 3) << " s)\n";
  }

  // 3. Solve, within what is left of --time-limit.
  synth::DesignRun run;
  const double remaining = o.time_limit - elapsed();
  if (remaining > 0.0) {
    solver.time_limit_s = remaining;
    run = synth::solve_design(solve_model, settings, o.backend, solver);
  } else {
    run.result.status = synth::SolveStatus::TimeLimit;
    run.result.message = "the time limit was used up before the solve (by the beta search)";
    run.result.raw_status_name = "not run";
  }
  rep << "Solver: " << synth::to_string(run.result.status) << " (" << run.result.raw_status_name << ", code "
      << run.result.raw_status << "), " << run.result.iterations << " iterations, " << fmt(run.solve_time_s, 3)
      << " s; objective " << fmt(run.objective, 10) << "\n";
  if (!run.result.message.empty()) rep << "  " << run.result.message << "\n";
  const bool finished =
      run.result.status == synth::SolveStatus::Optimal || run.result.status == synth::SolveStatus::Feasible;
  j["status"] = synth::to_string(run.result.status);
  j["finished"] = finished;
  j["raw_status"] = run.result.raw_status;
  j["raw_status_name"] = run.result.raw_status_name;
  j["objective"] = num_or_null(run.objective);
  j["iterations"] = run.result.iterations;
  j["solve_time_s"] = run.solve_time_s;
  j["beta_required"] = num_or_null(beta_req);
  j["beta_required_lower"] = num_or_null(beta_req_lower);

  std::string verdict = "inconclusive";
  bool observer_proved = false;
  if (!run.has_design) {
    rep << "Verdict: INCONCLUSIVE - the backend returned no usable point.\n";
    for (const char* k : {"alpha", "beta", "margin"}) j[k] = nullptr;
    if (!o.output.empty()) rep << "Gains file not written (" << o.output << " left untouched).\n";
  } else {
    GainsFile g = synth::to_gains_file(solve_model, settings, run);
    g.beta_required = beta_req;
    g.beta_required_lower = beta_req_lower;
    // Scaled design: the certificate in the scaled coordinates is information (it is exactly
    // congruent to the original one); the verdict is the original coordinates' certificate,
    // the one `tsobs verify` will reproduce from the gains file.
    std::optional<verify::Certificate> scaled_cert;
    if (scaling) {
      try {
        scaled_cert = verify::certify(scaled, g);
      } catch (const std::invalid_argument&) {
        scaled_cert.reset();
      }
      g = unscale_gains(g, model, *scaling);
    }
    // 4. The verdict comes from verify/, from the model and the recovered gains only.
    verify::Certificate cert;
    try {
      cert = verify::certify(model, g);
    } catch (const std::invalid_argument& e) {
      // The backend's point does not even make a well-formed design (e.g. beta* = 0 for
      // structured): a solver outcome, so "inconclusive", not a bad input.
      cert.verdict = verify::Verdict::Inconclusive;
      cert.message = std::string("the solver's point is not a usable design: ") + e.what();
      cert.margin = std::nan("");
      cert.guarantee = "no design to prove";
    }
    const bool point_verified = cert.verdict == verify::Verdict::Verified;
    verdict = finished ? verify::to_string(cert.verdict) : "inconclusive";
    g.verdict = verdict;
    g.margin = cert.margin;
    g.total_time_s = elapsed();
    observer_proved = verdict == "verified" && cert.covers_observer;
    if (!finished)
      rep << "  The backend did not finish (" << synth::to_string(run.result.status)
          << "); the point below is what it stopped at, checked anyway:\n";
    rep << (finished ? "Design" : "Stopped at") << ": alpha = " << fmt(g.alpha, 10) << ", beta* = " << fmt(g.beta, 10)
        << ", cond(P) = " << fmt(g.cond_P, 4) << ", max Re eig(A_i - G_i C) = " << fmt(cert.max_real_eig_rules)
        << " (random convex combinations: " << fmt(cert.max_real_eig_combinations) << ")\n";
    std::vector<std::string> limits = g.active_bounds;
    for (const std::string& c : formulation_caps(settings, g)) limits.push_back(c);
    if (!limits.empty()) {
      rep << "  active bounds (the optimum is limited by them, not by the plant):";
      for (const auto& b : limits) rep << " [" << b << "]";
      rep << "\n";
    }
    if (settings.objective != synth::Objective::Feasible && finished) {
      const bool user_bounds = settings.bound_p || settings.bound_w;
      if (!limits.empty())
        rep << "Optimum: at the bounds listed above - the plant's supremum may be larger (or unbounded); the "
               "value is certified only as reached, not as the supremum.\n";
      else if (!user_bounds)
        rep << "Optimum: as the backend reports it, without bounds on P and W_i - where the supremum is only "
               "approached as the gains grow, the backend may stop short of it; the value above is what is "
               "certified.\n";
    }
    if (condition_has_beta(settings.condition) && std::isfinite(beta_req))
      rep << "  beta* / beta_required = " << fmt(g.beta / beta_req, 4) << "\n";
    if (scaled_cert)
      rep << "  in the scaled coordinates: " << verify::to_string(scaled_cert->verdict) << ", margin "
          << fmt(scaled_cert->margin, 4) << " (exactly congruent to the original blocks; the verdict below is the "
          << "original coordinates')\n";
    if (scaled_cert && scaled_cert->verdict == verify::Verdict::Verified && !point_verified)
      rep << "  hint: the unscaled blocks are D^-1 M~ D^-1 (cond(D)^2 = 2^"
          << 2 * (*std::max_element(scaling->exponents.begin(), scaling->exponents.end()) -
                  *std::min_element(scaling->exponents.begin(), scaling->exponents.end()))
          << "); a smaller --bound-p (a better conditioned P~) may keep them provable in the original "
             "coordinates\n";
    if (finished) {
      rep << "Verdict: " << verdict << " - " << cert.message << "\n";
    } else {
      rep << "Verdict: inconclusive - the run was stopped (" << synth::to_string(run.result.status)
          << ") before the backend finished; not a design. The stopped point "
          << (point_verified ? "would verify" : "does not verify either") << " (" << cert.message << ")\n";
    }
    rep << "  margin " << fmt(cert.margin, 4) << " against a rounding bound of " << fmt(cert.proof_bound, 3) << "\n";
    rep << "Observer guarantee: " << (observer_proved ? "PROVED" : "NOT proved") << " - "
        << (finished ? cert.guarantee : std::string("nothing is claimed for a stopped run")) << "\n";
    j["alpha"] = g.alpha;
    j["beta"] = num_or_null(g.beta);
    j["margin"] = cert.margin;
    j["proof_bound"] = cert.proof_bound;
    j["max_real_eig"] = cert.max_real_eig_rules;
    j["cond_P"] = num_or_null(g.cond_P);
    j["active_bounds"] = limits;
    j["guarantee"] = cert.guarantee;
    j["message"] = cert.message;
    j["stopped_point_verdict"] = verify::to_string(cert.verdict);
    if (scaled_cert) j["scaled_verdict"] = verify::to_string(scaled_cert->verdict);
    if (verdict == "verified" && !o.output.empty()) {
      write_gains_file_atomic(o.output, g);
      rep << "Gains written to " << o.output << "\n";
      j["gains_file"] = o.output;
    } else if (!o.output.empty()) {
      rep << "Gains file not written: " << (finished ? "the design is not verified" : "the run did not finish")
          << " (" << o.output << " left untouched).\n";
    }
  }
  j["verdict"] = verdict;
  j["observer_proved"] = observer_proved;
  j["time_s"] = elapsed();
  if (o.json) std::cout << j.dump(2) << "\n"; else std::cout << rep.str();
  if (!o.report_path.empty()) write_text_file_atomic(o.report_path, rep.str());
  return verdict == "verified" ? kExitOk : kExitNotVerified;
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
  app.add_option("--backend,-b", o->backend, "auto | ipopt | nlopt | barrier (auto: barrier, or ipopt for max-alpha)");
  app.add_option("--output", o->output, "Gains file to write (only when the design is verified)");
  app.add_option("--report", o->report_path, "Also write the text report to this file");
  app.add_flag("--json", o->json, "Print one JSON object instead of the text report");
  app.add_flag("--verbose", o->verbose, "Let the backend print its iterations");
  app.add_option("--time-limit", o->time_limit,
                 "Wall-clock limit of the run [s]: the beta search and the solve share it. A run stopped by it "
                 "is not a design (exit 1, no gains file written)")
      ->check(finite_number("the time limit in seconds", 0.0, true));
  app.add_option("--tolerance", o->tolerance, "Backend convergence tolerance")
      ->check(finite_number("the backend tolerance", 0.0, true, 1.0));
  app.add_option("--formulation", o->formulation,
                 "full | reduced (gains eliminated by the projection lemma where the condition allows it, "
                 "DESIGN.md 4)");
  app.add_option("--scale-states", o->scale_states,
                 "none | auto: balance the states by a power-of-2 diagonal scaling x = D x~ before solving "
                 "(exact for nominal, dmvt, structured; refused for lipschitz); the gains file is in the original "
                 "coordinates and certified there");
  app.add_option("--algorithm", o->algorithm,
                 "Backend algorithm (barrier: primal-dual | primal; ipopt: monotone | adaptive; nlopt: LD_SLSQP | "
                 "LD_MMA | LD_CCSAQ)");
  app.add_option("--beta-evaluations", o->beta_evaluations, "Evaluations of the global search for beta_required")
      ->check(integer_at_least("the number of evaluations", 1));
  app.add_option("--seed", o->seed, "Seed of the global search")->check(integer_at_least("the seed", 0));
  return [o] { return run_design(*o); };
}

Runner add_export_sdpa(CLI::App& app) {
  auto o = std::make_shared<ExportCommand>();
  add_design_options(app, o->d);
  app.add_option("--output", o->output, "SDPA sparse file (.dat-s) to write")->required();
  return [o] { return run_export(*o); };
}

}  // namespace tsobs::cli
