// One measured run in a child process (measure.hpp).

#include "measure.hpp"

#include "tsobs/model/format.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/pipeline/design_pipeline.hpp"
#include "tsobs/synth/design.hpp"
#include "reference_solvers.hpp"
#include "tsobs/synth/sdpa.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <regex>

namespace tsobs::bench {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The benchmark's problem: the task's condition and objective (the lipschitz grid: lipschitz,
/// max-beta; the max-alpha rows: nominal or dmvt, max-alpha with the task's alpha_max), the bounds
/// of the task, every other setting the synth default.
synth::DesignSettings bench_settings(const ChildTask& task) {
  synth::DesignSettings s;
  s.condition = synth::parse_condition(task.condition);
  s.objective = synth::parse_objective(task.objective);
  s.alpha_max = task.alpha_max;
  s.bound_p = task.bound_p > 0 ? std::optional<double>(task.bound_p) : std::nullopt;
  s.bound_w = task.bound_w > 0 ? std::optional<double>(task.bound_w) : std::nullopt;
  s.validate();
  return s;
}

/// Last match of `re` (group 1) in text, NaN if none.
double last_number(const std::string& text, const std::regex& re) {
  double v = std::numeric_limits<double>::quiet_NaN();
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
    v = std::strtod((*it)[1].str().c_str(), nullptr);
  return v;
}

/// Factorisation time where the solver's output tail (run_reference_solver keeps its last 25
/// lines) shows it: DSDP's profile line "Factor Newton Eq. <count> <seconds>"; SDPA's
/// "Cholesky bMat = <seconds>". (The iteration counts come from run_reference_solver.)
void parse_reference_factor_time(const std::string& solver, const std::string& tail, nlohmann::json& out) {
  double factor = std::numeric_limits<double>::quiet_NaN();
  if (solver == "dsdp") {
    std::smatch m;
    if (std::regex_search(tail, m, std::regex(R"(Factor Newton Eq\.\s+\d+\s+([0-9.eE+-]+))")))
      factor = std::strtod(m[1].str().c_str(), nullptr);
  }
  if (solver == "sdpa") factor = last_number(tail, std::regex(R"(Cholesky bMat\s*=\s*([0-9.eE+-]+))"));
  out["t_factor"] = json_number(factor);
}

synth::SolveStatus reference_status(const std::string& s) {
  if (s == "optimal") return synth::SolveStatus::Optimal;
  if (s == "infeasible") return synth::SolveStatus::Infeasible;
  if (s == "unbounded") return synth::SolveStatus::Unbounded;
  if (s == "time_limit") return synth::SolveStatus::TimeLimit;
  return synth::SolveStatus::NumericalError;
}

/// The verdict and its record: gains file, verify's certificate (pipeline::certify_run for a
/// reference's point; the pipeline's own for a tsobs backend), the gains file written when verified.
void record_verdict(const GainsFile* g, const verify::Certificate& cert, double t_gains, double t_certify,
                    const ChildTask& task, nlohmann::json& out) {
  out["t_gains"] = t_gains;
  out["t_certify"] = t_certify;
  if (g == nullptr) {
    out["verdict"] = "no design";
    out["t_write"] = 0.0;
    return;
  }
  out["verdict"] = g->verdict;
  out["cert_margin"] = json_number(cert.margin);
  out["cert_message"] = cert.message;
  out["beta"] = json_number(g->beta);
  out["active_bounds"] = g->active_bounds;
  const auto t = Clock::now();
  if (cert.verdict == verify::Verdict::Verified)
    write_gains_file_atomic((std::filesystem::path(task.workdir) / ("gains-" + task.solver + ".json")).string(), *g);
  out["t_write"] = since(t);
}

/// `tsobs design` as a user runs it: the program as a process, its defaults (auto backend, the
/// β search, robustness report), only the problem's condition, objective and bounds given. The
/// time is the process's wall time (start-up, model file, every stage); the stages come from its
/// --json (timings).
void run_cli(const ChildTask& task, nlohmann::json& out) {
  namespace fs = std::filesystem;
  auto bound = [](double b) { return b > 0 ? fmt(b, 17) : std::string("none"); };
  const fs::path json = fs::path(task.workdir) / "cli.json";
  const fs::path err = fs::path(task.workdir) / "cli.err";
  const bool max_alpha = task.objective == "max-alpha";
  const std::string cmd = std::string("'") + TSOBS_CLI_PATH + "' design '" + task.model_path + "' --condition " +
                          task.condition + " --objective " + task.objective +
                          (max_alpha ? " --alpha-max " + fmt(task.alpha_max, 17) : std::string()) + " --bound-p " +
                          bound(task.bound_p) + " --bound-w " + bound(task.bound_w) + " --time-limit " +
                          fmt(task.time_limit_s, 17) + " --output '" +
                          (fs::path(task.workdir) / "gains-cli.json").string() + "' --json > '" + json.string() +
                          "' 2> '" + err.string() + "'";
  const auto t = Clock::now();
  const int rc = std::system(cmd.c_str());
  out["t_solve"] = since(t);  // the whole process: what the user waits for
  out["exit_code"] = rc;
  nlohmann::json j;
  try {
    std::ifstream in(json);
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    out["status"] = "error";
    std::ifstream in(err);
    std::string msg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    out["message"] = "tsobs design exit " + std::to_string(rc) + ": " + msg.substr(0, 500);
    return;
  }
  out["status"] = j.value("status", "error");
  out["raw_status"] = j.value("raw_status_name", "");
  out["iterations"] = j.value("iterations", -1);
  out["objective"] = j.contains("objective") ? j["objective"] : nlohmann::json(nullptr);
  out["verdict"] = j.value("verdict", "inconclusive");
  out["beta"] = j.contains("beta") ? j["beta"] : nlohmann::json(nullptr);
  // The certified interval: the report's objective_lower/upper, in its units (beta for max-beta,
  // alpha for max-alpha; the upper end re-checked by verify).
  out["interval_lower"] = j.contains("objective_lower") ? j["objective_lower"] : nlohmann::json(nullptr);
  out["interval_upper"] = j.contains("objective_upper") ? j["objective_upper"] : nlohmann::json(nullptr);
  out["interval_rel_width"] =
      j.contains("objective_relative_width") ? j["objective_relative_width"] : nlohmann::json(nullptr);
  auto text = [&](const char* key) { return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : ""; };
  out["interval_units"] = text("objective_units");
  out["optimality"] = text("optimality");
  if (max_alpha) {
    // The α of the design (the search's verified end) is the objective of a max-alpha row.
    out["objective"] = j.contains("alpha") ? j["alpha"] : nlohmann::json(nullptr);
    if (j.contains("alpha_search")) {
      const nlohmann::json& as = j["alpha_search"];
      out["alpha_lo"] = as.contains("alpha_lo") ? as["alpha_lo"] : nlohmann::json(nullptr);
      out["alpha_hi"] = as.contains("alpha_hi") ? as["alpha_hi"] : nlohmann::json(nullptr);
      out["solves"] = as.value("solves", -1);
    }
  }
  if (j.contains("timings")) {
    const nlohmann::json& tm = j["timings"];
    out["t_detectability"] = tm.value("detectability_s", 0.0);
    out["t_beta"] = tm.value("beta_s", 0.0);
    out["t_certify"] = tm.value("certify_s", 0.0);
    out["t_robustness"] = tm.value("robustness_s", 0.0);
  }
  out["t_build"] = 0.0;
  out["t_export"] = 0.0;
  out["t_parse"] = 0.0;
  out["t_recover"] = 0.0;
  out["t_gains"] = 0.0;
  out["t_write"] = 0.0;
  out["t_factor"] = nullptr;
  out["message"] = "tsobs design exit " + std::to_string(rc);
}

/// The step budget of a bisection: far more than it needs (doubling from 1 to α_max = 1e3 is 10
/// steps, halving [0, 1e3] down to 1e-5 relative at α ≈ 0.3 is 29), so it stops runaway halving only.
constexpr int kMaxBisectionSteps = 60;

/// One step of a bisection on α: the margin problem at α (objective feasible, α fixed: minimise t
/// s.t. M_i(α) − tI ⪯ −εI, the bounds hard — the problem `tsobs export-sdpa --objective feasible
/// --alpha A` writes and each probe of tsobs's α search solves), solved once.
struct AlphaStep {
  bool feasible = false;
  bool has_point = false;  ///< the solver wrote its x (a design can be recovered at this α)
  synth::DesignRun run;    ///< formulation and x (a reference's point is recovered only at the end)
  nlohmann::json rec;
};

/// The decision rule (docs/design.md §8, max-alpha rows): α is feasible when the solver finished —
/// a reference "optimal" or "not_optimal" (stopped short of its accuracy), the barrier "optimal" or
/// "feasible" (the same for it) — with its margin variable t = cᵀx <= 0: cᵀx of the x it wrote, or
/// its printed objective where it writes none (run_reference_solver reads CSDP's and DSDP's x only
/// when they report optimal; DSDP's printed objective is that of its dual iterate y = our x, which
/// on the step checked by hand — "Terminated Due to Indefinite Schur Complement" — had "D
/// Infeasible: 0.00e+00" and a relative gap of 1e-6). The rule blocks then hold with margin ε, up to the solver's
/// primal accuracy. Everything else is infeasible: clearly when the solver reports optimal (or
/// infeasible) with t > 0; every other step is marked "clear": false (stopped short, time limit,
/// failure) and decided by the same rule.
AlphaStep alpha_step(const TSModel& model, const ChildTask& task, synth::DesignSettings fs, double alpha,
                     double time_left_s) {
  AlphaStep st;
  nlohmann::json& j = st.rec;
  fs.alpha = alpha;
  j["alpha"] = alpha;
  std::string status;
  double t = std::numeric_limits<double>::quiet_NaN();
  bool has_point = false;
  if (is_reference(task.solver)) {
    auto c = Clock::now();
    st.run.formulation = synth::build_formulation(model, fs);
    j["t_build"] = since(c);
    const std::string dat = (std::filesystem::path(task.workdir) / ("problem-" + task.solver + ".dat-s")).string();
    c = Clock::now();
    synth::export_sdpa(st.run.formulation.problem, dat, "tsobs_bench " + model.name + " alpha " + fmt(alpha, 17));
    j["t_export"] = since(c);
    c = Clock::now();
    const synth::ReferenceResult rr = synth::run_reference_solver(task.solver, dat, std::max(1e-3, time_left_s));
    const double t_call = since(c);
    std::filesystem::remove(dat);
    j["t_solve"] = rr.wall_time_s;
    j["t_parse"] = std::max(0.0, t_call - rr.wall_time_s);
    j["t_recover"] = 0.0;
    status = rr.status;
    j["raw_status"] = rr.raw_status;
    j["iterations"] = rr.iterations;
    t = rr.objective;
    has_point = rr.x.size() == st.run.formulation.problem.num_vars() && rr.x.allFinite();
    if (has_point) {
      st.run.result.x = rr.x;
      st.run.result.status = reference_status(rr.status);
      st.run.result.message = rr.message;
      st.run.result.raw_status = rr.exit_code;
      st.run.result.raw_status_name = rr.raw_status;
      st.run.backend = task.solver;
    }
    if (status != "optimal") j["message"] = rr.message;
  } else {  // barrier-bisect: tsobs's barrier, one solve per step, the same rule
    synth::SolverSettings ss;
    ss.time_limit_s = std::max(1e-3, time_left_s);
    st.run = synth::solve_design(model, fs, "barrier", ss);
    j["t_build"] = st.run.build_time_s;
    j["t_export"] = 0.0;
    j["t_solve"] = st.run.solve_time_s;
    j["t_parse"] = 0.0;
    j["t_recover"] = st.run.recover_time_s;
    status = synth::to_string(st.run.result.status);
    j["raw_status"] = st.run.result.raw_status_name;
    j["iterations"] = st.run.result.iterations;
    t = st.run.objective;
    has_point = st.run.has_design;
  }
  const bool finished = status == "optimal" || status == "not_optimal" || status == "feasible";
  j["status"] = status;
  j["has_point"] = has_point;
  j["t"] = json_number(t);
  st.feasible = finished && std::isfinite(t) && t <= 0.0;
  st.has_point = has_point;
  j["decision"] = st.feasible ? "feasible" : "infeasible";
  j["clear"] = status == "optimal" || status == "infeasible";
  return st;
}

/// A reference (or barrier-bisect) finds max-alpha by bisection on the fixed-α margin problem
/// (alpha_step): from the bracket task.alpha_bracket — "doubling": α = 1 (or alpha_max if smaller),
/// then doubling while feasible (up to alpha_max) or halving while infeasible, until one feasible and
/// one infeasible α are known; "fixed": [0, alpha_max], neither end probed — then midpoints until
/// (α_hi − α_lo) <= alpha_rel_tol·α_hi. The time is everything in this child: the model file, every
/// step's build + export + solver process + parse, and the recovery, gains file and verify of the
/// design at the final α_lo; the sums of the stages are reported beside it.
void run_alpha_bisection(const TSModel& model, const ChildTask& task, Clock::time_point t0, nlohmann::json& out) {
  synth::DesignSettings fs = bench_settings(task);
  fs.objective = synth::Objective::Feasible;
  const double amax = task.alpha_max;
  const double tol = task.alpha_rel_tol;
  nlohmann::json steps = nlohmann::json::array();
  double lo = std::numeric_limits<double>::quiet_NaN();  // the largest α decided feasible (with its run)
  double hi = std::numeric_limits<double>::quiet_NaN();  // the smallest α decided infeasible
  synth::DesignRun best;  // the run at design_alpha: the largest feasible α whose step wrote its x
  double design_alpha = std::numeric_limits<double>::quiet_NaN();
  bool out_of_time = false;
  auto can_step = [&] {
    if (task.time_limit_s - since(t0) <= 0.0) out_of_time = true;
    return !out_of_time && static_cast<int>(steps.size()) < kMaxBisectionSteps;
  };
  auto decide = [&](double alpha) {
    AlphaStep st = alpha_step(model, task, fs, alpha, task.time_limit_s - since(t0));
    st.rec["step"] = static_cast<int>(steps.size()) + 1;
    steps.push_back(st.rec);
    if (st.feasible && !(alpha <= lo)) lo = alpha;
    if (st.feasible && st.has_point && !(alpha <= design_alpha)) {
      design_alpha = alpha;
      best = std::move(st.run);
    } else if (!st.feasible && !(alpha >= hi)) {
      hi = alpha;
    }
    return st.feasible;
  };
  double bl = 0.0, bh = amax;  // the bracket the bisection starts from
  if (task.alpha_bracket == "fixed") {
    // [0, alpha_max] as given: 0 stands for "feasible", alpha_max for "not above"; neither probed.
  } else {
    double a = std::min(1.0, amax);
    if (can_step() && decide(a)) {
      while (lo < amax && can_step() && decide(std::min(2.0 * lo, amax))) {
      }
    } else {
      while (!std::isfinite(lo) && can_step() && !decide(0.5 * hi)) {
      }
    }
    bl = std::isfinite(lo) ? lo : 0.0;
    bh = std::isfinite(hi) ? hi : amax;
  }
  const int bracket_steps = static_cast<int>(steps.size());
  const bool at_cap = std::isfinite(lo) && lo >= amax;
  while (!at_cap && (std::isfinite(lo) || task.alpha_bracket == "fixed") && bh - bl > tol * bh && can_step()) {
    const double mid = 0.5 * (bl + bh);
    if (decide(mid)) bl = mid;
    else bh = mid;
  }
  const bool converged = std::isfinite(lo) && std::isfinite(hi) && hi - lo <= tol * hi;
  out["status"] = converged             ? "converged"
                  : at_cap              ? "at_cap"
                  : out_of_time         ? "time_limit"
                  : !std::isfinite(lo)  ? "no_feasible_alpha"
                                        : "max_steps";
  out["steps"] = steps;
  out["bracket_steps"] = bracket_steps;
  out["solves"] = static_cast<int>(steps.size());
  out["alpha_lo"] = json_number(lo);
  out["alpha_hi"] = json_number(hi);
  out["objective"] = json_number(lo);  // the reference's answer: the α of its design
  int unclear = 0, iterations = 0;
  std::map<std::string, int> statuses;
  double sums[5] = {0, 0, 0, 0, 0};
  const char* keys[5] = {"t_build", "t_export", "t_solve", "t_parse", "t_recover"};
  for (const auto& s : steps) {
    if (!s.value("clear", false)) ++unclear;
    iterations += std::max(0, s.value("iterations", 0));
    ++statuses[s.value("status", "?")];
    for (int k = 0; k < 5; ++k) sums[k] += s.value(keys[k], 0.0);
  }
  for (int k = 0; k < 5; ++k) out[keys[k]] = sums[k];
  out["unclear_steps"] = unclear;
  out["iterations"] = iterations;
  std::string st_text;
  for (const auto& [k, v] : statuses) st_text += (st_text.empty() ? "" : ", ") + k + " " + std::to_string(v);
  out["raw_status"] = st_text;
  out["message"] = "bisection (" + task.alpha_bracket + " bracket): " + std::to_string(steps.size()) + " steps, " +
                   st_text + (unclear > 0 ? "; " + std::to_string(unclear) + " unclear step(s) decided by the rule" : "");
  out["design_alpha"] = json_number(design_alpha);
  if (!std::isfinite(design_alpha)) {
    record_verdict(nullptr, {}, 0.0, 0.0, task, out);
    return;
  }
  out["vars"] = best.formulation.problem.num_vars();
  out["blocks"] = static_cast<int>(best.formulation.problem.blocks.size());
  // The design at design_alpha (α_lo unless that step wrote no x): recovered from the reference's
  // x (the barrier's is already), its gains file made and certified as for every other row.
  auto c = Clock::now();
  if (is_reference(task.solver)) {
    best.design = synth::recover_design(best.formulation, best.result.x);
    best.has_design = true;
    best.objective = best.formulation.problem.c.dot(best.result.x);
    best.result.worst_lambda_max = best.formulation.problem.worst_violation(best.result.x) - best.formulation.problem.epsilon;
  }
  out["t_recover"] = out["t_recover"].get<double>() + since(c);
  out["worst_lambda_max"] = json_number(best.result.worst_lambda_max);
  fs.alpha = design_alpha;
  c = Clock::now();
  const pipeline::Certified cert = pipeline::certify_run(model, fs, best);
  record_verdict(&cert.gains, cert.certificate, 0.0, since(c), task, out);
}

}  // namespace

bool is_reference(const std::string& solver) { return solver == "sdpa" || solver == "csdp" || solver == "dsdp"; }

nlohmann::json run_task(const ChildTask& task) {
  nlohmann::json out;
  out["solver"] = task.solver;
  out["kind"] = is_reference(task.solver) ? "reference" : (task.solver == "none" ? "none" : "tsobs");
  const auto t0 = Clock::now();
  try {
    const TSModel model = load_model_file(task.model_path);
    out["t_model"] = since(t0);
    out["rules"] = model.rules();
    if (task.solver == "none") {
      out["status"] = "model_only";
      out["t_total"] = since(t0);
      return out;
    }
    const synth::DesignSettings settings = bench_settings(task);
    if (task.solver == "cli") {
      run_cli(task, out);
    } else if (settings.objective == synth::Objective::MaxAlpha &&
               (is_reference(task.solver) || task.solver == "barrier-bisect")) {
      run_alpha_bisection(model, task, t0, out);
    } else if (!is_reference(task.solver)) {
      // The design pipeline as the command line runs it, without the β search (the problem's β
      // is optimised; the benchmark measures model in → verified gains out of the solve path).
      pipeline::Settings ps;
      ps.design = settings;
      // barrier-reduced: the barrier on the W-eliminated problem, gains recovered in closed form
      // (docs/design.md §4); refused by the pipeline unless bound_w is none. barrier-1t: one thread.
      ps.design.reduced = task.solver == "barrier-reduced";
      ps.backend = ps.design.reduced || task.solver == "barrier-1t" ? "barrier" : task.solver;
      if (task.solver == "barrier-1t") ps.solver.barrier.threads = 1;
      ps.solver.time_limit_s = task.time_limit_s;
      ps.compute_beta_required = false;
      const pipeline::Result r = pipeline::run_design(model, ps);
      const synth::DesignRun& run = r.run;
      out["status"] = synth::to_string(run.result.status);
      out["raw_status"] = run.result.raw_status_name;
      out["message"] = run.result.message;
      out["iterations"] = run.result.iterations;
      out["t_detectability"] = r.timings.detectability_s;
      out["t_build"] = run.build_time_s;
      out["t_export"] = 0.0;
      out["t_parse"] = 0.0;
      out["t_solve"] = run.solve_time_s;
      out["t_recover"] = run.recover_time_s;
      out["t_factor"] = nullptr;  // not exposed by the backends
      out["objective"] = json_number(run.objective);
      out["worst_lambda_max"] = json_number(run.result.worst_lambda_max);
      // The problem the backend solved (the reduced one for barrier-reduced).
      const synth::Problem& solved = run.reduced ? run.reduced_formulation.problem : run.formulation.problem;
      out["vars"] = solved.num_vars();
      out["blocks"] = static_cast<int>(solved.blocks.size());
      if (r.alpha_search) {
        // max-alpha: the α of the verified design (the search's feasible end), the search's bracket
        // and the certified interval (lower: the verified design; upper: α_hi, whose dual
        // certificate verify re-checked; none when it could not).
        const synth::AlphaSearch& as = *r.alpha_search;
        out["objective"] = r.gains ? json_number(r.gains->alpha) : nlohmann::json(nullptr);
        out["alpha_lo"] = json_number(as.alpha_lo);
        out["alpha_hi"] = json_number(as.alpha_hi);
        out["solves"] = static_cast<int>(as.probes.size());
        out["alpha_message"] = as.message;
      }
      // The certified interval of every objective (docs/design.md §6.6), in its units (beta for
      // max-beta: the objective column is gamma = 1/beta²); the rows count by it (main.cpp).
      out["optimality"] = r.optimality;
      out["interval_lower"] = r.interval ? json_number(r.interval->lower) : nlohmann::json(nullptr);
      out["interval_upper"] = r.interval ? json_number(r.interval->upper) : nlohmann::json(nullptr);
      out["interval_rel_width"] = r.interval ? json_number(r.interval->relative_width) : nlohmann::json(nullptr);
      out["interval_units"] = r.interval ? r.interval->units : std::string();
      if (run.reduced) {
        out["reduced_objective"] = json_number(run.reduced_objective);
        out["backoff"] = run.has_design ? json_number(run.backoff) : nlohmann::json(nullptr);
        out["max_norm_W"] = json_number(run.recovery.max_norm_W);
      }
      record_verdict(r.gains ? &*r.gains : nullptr, r.certificate, r.timings.gains_s, r.timings.certify_s, task, out);
    } else {
      synth::DesignRun run;
      auto t = Clock::now();
      run.formulation = synth::build_formulation(model, settings);
      run.build_time_s = since(t);
      out["t_build"] = run.build_time_s;
      const std::string dat = (std::filesystem::path(task.workdir) / ("problem-" + task.solver + ".dat-s")).string();
      t = Clock::now();
      synth::export_sdpa(run.formulation.problem, dat, "tsobs_bench " + model.name);
      out["t_export"] = since(t);
      t = Clock::now();
      const synth::ReferenceResult rr = synth::run_reference_solver(task.solver, dat, task.time_limit_s);
      // solve = the solver process (start-up, file read, solve, solution write); parse = reading its
      // output back in run_reference_solver (regexes over the text): both are in the end to end.
      const double t_call = since(t);
      out["t_solve"] = rr.wall_time_s;
      out["t_parse"] = std::max(0.0, t_call - rr.wall_time_s);
      out["status"] = rr.status;
      out["raw_status"] = rr.raw_status;
      out["message"] = rr.message;
      out["objective"] = json_number(rr.objective);
      out["iterations"] = rr.iterations >= 0 ? nlohmann::json(rr.iterations) : nlohmann::json(nullptr);
      parse_reference_factor_time(task.solver, rr.output_tail, out);
      if (rr.status != "optimal") out["output_tail"] = rr.output_tail;
      t = Clock::now();
      run.backend = task.solver;
      run.result.status = reference_status(rr.status);
      run.result.message = rr.message;
      run.result.raw_status = rr.exit_code;
      run.result.raw_status_name = rr.raw_status;
      if (rr.x.size() == run.formulation.problem.num_vars() && rr.x.allFinite()) {
        run.design = synth::recover_design(run.formulation, rr.x);
        run.has_design = true;
        run.objective = run.formulation.problem.c.dot(rr.x);
        run.result.x = rr.x;
        run.result.worst_lambda_max = run.formulation.problem.worst_violation(rr.x) - run.formulation.problem.epsilon;
        out["worst_lambda_max"] = json_number(run.result.worst_lambda_max);
      }
      run.recover_time_s = since(t);
      out["t_recover"] = run.recover_time_s;
      std::filesystem::remove(dat);
      out["vars"] = run.formulation.problem.num_vars();
      out["blocks"] = static_cast<int>(run.formulation.problem.blocks.size());
      if (run.has_design) {
        t = Clock::now();
        const pipeline::Certified c = pipeline::certify_run(model, settings, run);
        // certify_run makes the gains file and certifies it: both in one stage here.
        record_verdict(&c.gains, c.certificate, 0.0, since(t), task, out);
      } else {
        record_verdict(nullptr, {}, 0.0, 0.0, task, out);
      }
    }
  } catch (const std::exception& e) {
    out["status"] = "error";
    out["message"] = e.what();
  }
  out["t_total"] = since(t0);
  return out;
}

int child_main(int argc, char** argv) {
  // argv: tsobs_bench --child MODEL SOLVER TIME_LIMIT WORKDIR RESULT BOUND_P BOUND_W
  //       [CONDITION OBJECTIVE ALPHA_MAX ALPHA_REL_TOL ALPHA_BRACKET]
  if (argc != 9 && argc != 14) return 2;
  ChildTask task;
  task.model_path = argv[2];
  task.solver = argv[3];
  task.time_limit_s = std::strtod(argv[4], nullptr);
  task.workdir = argv[5];
  task.result_path = argv[6];
  task.bound_p = std::strtod(argv[7], nullptr);
  task.bound_w = std::strtod(argv[8], nullptr);
  if (argc == 14) {
    task.condition = argv[9];
    task.objective = argv[10];
    task.alpha_max = std::strtod(argv[11], nullptr);
    task.alpha_rel_tol = std::strtod(argv[12], nullptr);
    task.alpha_bracket = argv[13];
  }
  const nlohmann::json out = run_task(task);
  std::ofstream(task.result_path) << out.dump() << "\n";
  return 0;
}

}  // namespace tsobs::bench
