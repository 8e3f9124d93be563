#pragma once
// Runner of the reference SDP solvers SDPA, CSDP and DSDP on an exported .dat-s file
// (docs/design.md §4 "export", §8), for the tests and the benchmark: not part of tsobs' public
// API (tsobs itself never calls an external solver).
//
// Sign conventions of the reference solvers on such a file (pinned by tests on tiny problems
// with known optima, tests/synth/test_problem_set.cpp):
//   SDPA  "objValPrimal" = cᵀx; optimal only when "phase.value = pdOPT" (run with a relative
//         gap of 1e-6, see reference_solvers.cpp for the parameters and why).
//   CSDP  reads the file as its dual (min aᵀy with a = c, y = x): "Dual objective value" = cᵀx
//         (at optimum the primal value tr(F_0 X) is the same number); exit code 0 = solved.
//   DSDP  maximises −cᵀx: "DSDP Solution" = −cᵀx; optimal only on "DSDP Converged" with its
//         "P Infeasible" and "D Infeasible" <= 1e-6 (it also says Converged when stopped at its
//         bound on y with an infeasible primal, i.e. on some unbounded problems of ours).
// Where the solver writes its solution vector (SDPA xVec, CSDP and DSDP y), the objective is
// recomputed as cᵀx at full precision (CSDP prints 8 significant digits only).

#include "tsobs/synth/lmi.hpp"

#include <limits>
#include <string>

namespace tsobs::synth {

struct ReferenceResult {
  std::string solver;               ///< sdpa | csdp | dsdp
  /// optimal | infeasible | unbounded | not_optimal (finished without claiming optimality) |
  /// time_limit | failed (could not run, crashed, or output not understood) | not_run
  std::string status = "not_run";
  std::string raw_status;           ///< SDPA phase.value, CSDP exit code and message, DSDP's line
  int exit_code = -1;
  /// cᵀx of our problem (signs converted as in the header comment). NaN when unknown.
  double objective = std::numeric_limits<double>::quiet_NaN();
  /// The objective values as the solver printed them, in its own conventions.
  double printed_primal = std::numeric_limits<double>::quiet_NaN();
  double printed_dual = std::numeric_limits<double>::quiet_NaN();
  Vec x;                            ///< the solver's x (empty when it wrote none)
  /// Interior-point iterations as the solver printed them: SDPA's "Iteration =", CSDP's last
  /// "Iter:" line, the last line of DSDP's iteration log. −1 when it printed none.
  int iterations = -1;
  double wall_time_s = 0.0;         ///< including process start-up and file reading
  std::string command;
  std::string message = "Reference solver was not run.";
  std::string output_tail;          ///< last lines of the solver's output, for diagnosis
};

/// Runs `sdpa`, `csdp` or `dsdp` (binary dsdp5) on a .dat-s file in a private temporary
/// directory (so no param.sdpa / param.csdp of the caller's directory interferes), killed
/// after time_limit_s by `timeout`. DSDP runs with `ulimit -s unlimited` (Debian's dsdp5
/// overflows the default 8 MB stack on large files). The solvers run single-threaded
/// (OMP_NUM_THREADS=1) so that timings compare with the single-threaded backends.
/// Throws std::invalid_argument for an unknown solver name, a missing file or a time limit
/// <= 0; everything that goes wrong while running is a status, never an exception.
ReferenceResult run_reference_solver(const std::string& solver, const std::string& dat_s_path, double time_limit_s);

}  // namespace tsobs::synth
