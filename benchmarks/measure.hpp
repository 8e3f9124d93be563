#pragma once
// One measured run, executed in a fresh child process (tsobs_bench --child ...) so that its peak
// resident set (wait4's ru_maxrss, which covers the child and the reference solver it waits for)
// belongs to this run alone.
//
// End to end = model in -> verified gains out, for every solver:
//   tsobs backend:  load model file, build_formulation, solve, recover (solve_design), gains file,
//                   certify (verify/), write the gains file when verified
//   reference:      load model file, build_formulation, export .dat-s, run_reference_solver
//                   (process start, file read, solve, output parse), recover_design from the
//                   solver's x, gains file, certify, write when verified
// The CLI's extra steps (detectability analysis, β_req search) are not part of it: they do not
// depend on the solver.

#include <nlohmann/json.hpp>

#include <string>

namespace tsobs::bench {

struct ChildTask {
  std::string model_path;
  /// ipopt | nlopt | barrier | barrier-1t | barrier-reduced | cli | sdpa | csdp | dsdp | none (model
  /// only); for max-alpha also barrier-bisect (the barrier on the references' bisection)
  std::string solver;
  double time_limit_s = 300.0;
  std::string workdir;      ///< where the .dat-s and the gains file go
  std::string result_path;  ///< the JSON result is written here
  /// DesignSettings::bound_p / bound_w; <= 0 means none (no bound).
  double bound_p = 1e4;
  double bound_w = 1e4;
  /// The problem: condition and objective (the lipschitz grid: lipschitz, max-beta; the max-alpha
  /// rows of alpha.hpp: nominal or dmvt, max-alpha).
  std::string condition = "lipschitz";
  std::string objective = "max-beta";
  /// max-alpha only: α <= alpha_max (DesignSettings::alpha_max, the CLI's --alpha-max); the
  /// bisections (references, barrier-bisect) stop when (α_hi − α_lo) <= alpha_rel_tol·α_hi and
  /// start from the bracket alpha_bracket ("doubling" from α = 1, or "fixed" [0, alpha_max]).
  double alpha_max = 1e3;
  double alpha_rel_tol = 1e-5;
  std::string alpha_bracket = "doubling";
};

/// True for sdpa, csdp, dsdp.
bool is_reference(const std::string& solver);

/// Runs the task in this process and returns its result (also on failure: "status": "error").
nlohmann::json run_task(const ChildTask& task);

/// Entry point of `tsobs_bench --child MODEL SOLVER TIME_LIMIT WORKDIR RESULT BOUND_P BOUND_W
/// [CONDITION OBJECTIVE ALPHA_MAX ALPHA_REL_TOL ALPHA_BRACKET]`.
int child_main(int argc, char** argv);

}  // namespace tsobs::bench
