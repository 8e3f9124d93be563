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
#include <optional>
#include <regex>

namespace tsobs::bench {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The benchmark's problem: lipschitz, max-beta, the bounds of the task, every other setting the
/// synth default.
synth::DesignSettings bench_settings(const ChildTask& task) {
  synth::DesignSettings s;
  s.condition = synth::Condition::Lipschitz;
  s.objective = synth::Objective::MaxBeta;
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
  const std::string cmd = std::string("'") + TSOBS_CLI_PATH + "' design '" + task.model_path +
                          "' --condition lipschitz --objective max-beta --bound-p " + bound(task.bound_p) + " --bound-w " +
                          bound(task.bound_w) + " --time-limit " + fmt(task.time_limit_s, 17) + " --output '" +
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
  if (argc != 9) return 2;
  ChildTask task;
  task.model_path = argv[2];
  task.solver = argv[3];
  task.time_limit_s = std::strtod(argv[4], nullptr);
  task.workdir = argv[5];
  task.result_path = argv[6];
  task.bound_p = std::strtod(argv[7], nullptr);
  task.bound_w = std::strtod(argv[8], nullptr);
  const nlohmann::json out = run_task(task);
  std::ofstream(task.result_path) << out.dump() << "\n";
  return 0;
}

}  // namespace tsobs::bench
