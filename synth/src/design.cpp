// The design driver (design.hpp).

#include "tsobs/synth/design.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/model/model_file.hpp"  // model_fingerprint
#include "tsobs/synth/reduced.hpp"

#include <Eigen/Eigenvalues>

#include <chrono>
#include <cmath>
#include <algorithm>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace tsobs::synth {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The full formulation's point for P, the recovered W_i and the scalar (γ / β²); the margin
/// variable t (objective feasible) is set to the smallest value the rule blocks allow.
Vec full_point(const Formulation& full, const Mat& P, const std::vector<Mat>& W, double scalar) {
  Vec x = Vec::Zero(full.problem.num_vars());
  for (int a = 0; a < full.n; ++a)
    for (int b = 0; b <= a; ++b)
      if (full.P_index[a][b] >= 0) x(full.P_index[a][b]) = P(a, b);
  for (std::size_t i = 0; i < W.size() && i < full.W_index.size(); ++i)
    for (int a = 0; a < full.n; ++a)
      for (int j = 0; j < full.p; ++j) x(full.W_index[i][a][j]) = W[i](a, j);
  if (full.gamma_var >= 0) x(full.gamma_var) = scalar;
  if (full.beta2_var >= 0) x(full.beta2_var) = scalar;
  if (full.t_var >= 0) {
    // Rule blocks are M_k − tI ⪯ −εI: t = max_k λ_max(M_k at t = 0) + ε puts the worst on its
    // margin (the recovered gains make that <= 0).
    double worst = -kInf;
    for (int k = 0; k < static_cast<int>(full.problem.blocks.size()); ++k) {
      if (std::find(full.bound_blocks.begin(), full.bound_blocks.end(), k) != full.bound_blocks.end()) continue;
      Eigen::SelfAdjointEigenSolver<Mat> es(full.problem.blocks[k].evaluate(x), Eigen::EigenvaluesOnly);
      worst = std::max(worst, es.eigenvalues().maxCoeff());
    }
    x(full.t_var) = worst + full.problem.epsilon;
  }
  return x;
}

/// solve_design for DesignSettings::reduced (design.hpp).
DesignRun solve_reduced(const TSModel& model, const DesignSettings& settings, Backend& be, const std::string& backend,
                        const SolverSettings& solver, Clock::time_point t0) {
  DesignRun run;
  run.backend = backend;
  run.reduced = true;
  run.reduced_formulation = build_reduced_formulation(model, settings);  // refuses bound_w, dmvt, max-alpha
  DesignSettings full_settings = settings;
  full_settings.reduced = false;
  run.formulation = build_formulation(model, full_settings);  // bound_w is none: W_i unbounded
  run.build_time_s = seconds_since(t0);
  const Formulation& red = run.reduced_formulation;
  const Formulation& full = run.formulation;

  SolverSettings s = solver;
  if (s.x0.size() == 0) s.x0 = default_start(red, settings);
  const auto t1 = Clock::now();
  run.result = be.solve(red.problem, s);
  run.solve_time_s = seconds_since(t1);

  const auto t2 = Clock::now();
  const Vec xr = run.result.x;
  std::string why;
  if (xr.size() == red.problem.num_vars() && xr.allFinite()) {
    run.reduced_objective = red.problem.c.dot(xr);
    const Mat P = red.P_value(xr);
    const bool max_beta = settings.objective == Objective::MaxBeta;
    double scalar = 0.0;  // γ (lipschitz) or β² (structured) at the reduced solution
    if (red.gamma_var >= 0) scalar = xr(red.gamma_var);
    else if (red.beta2_var >= 0) scalar = xr(red.beta2_var);
    else if (settings.condition == Condition::Lipschitz) scalar = red.gamma_fixed;
    else if (settings.condition == Condition::Structured) scalar = red.beta2_fixed;
    // Feasible: the scalar is fixed and the objective is the margin t*: the reduced blocks are
    // ⪯ (t* − ε)I, so the full ones can be given margin (1 − δ)(ε − t*) (the construction reaches
    // any margin below the reduced one), backed off as max-beta's scalar is (from 1e-6: the
    // solver's point has no slack beyond t* itself).
    std::vector<double> deltas(std::begin(kReducedBackoffs) + (max_beta ? 0 : 1), std::end(kReducedBackoffs));
    const double reduced_margin = max_beta ? 0.0 : settings.epsilon - run.reduced_objective;
    for (double delta : deltas) {
      const double backed = !max_beta ? scalar
                            : settings.condition == Condition::Lipschitz ? scalar * (1.0 + delta)
                                                                         : scalar * (1.0 - delta);
      run.recovery = recover_reduced_gains(model, settings, P, backed, red.alpha_fixed, (1.0 - delta) * reduced_margin);
      const std::string at = "at back-off " + fmt(delta, 3) + ": ";
      if (!run.recovery.ok) {
        why += (why.empty() ? "" : "; ") + at + run.recovery.why;
        continue;
      }
      const Vec xf = full_point(full, P, run.recovery.gains(), backed);
      RecoveredDesign d = recover_design(full, xf);
      bool finite = true;
      for (const Mat& G : d.G) finite = finite && G.allFinite();
      // Every block was built ⪯ −μ_i I with μ_i >= ε and checked at margin >= ε; the dense
      // re-evaluation through the full formulation must agree up to its rounding (far below ε/2:
      // the recovery's margin is 20 times the predicted proof bound), else the construction is wrong.
      if (!finite || !(d.margin >= 0.5 * settings.epsilon)) {
        why += (why.empty() ? "" : "; ") + at + "the full formulation's rule-block margin " + fmt(d.margin, 3) +
               " is below epsilon at the recovered gains";
        continue;
      }
      run.design = std::move(d);
      run.has_design = true;
      run.backoff = delta;
      run.result.x = xf;
      run.objective = full.problem.c.dot(xf);
      run.result.objective = run.objective;
      run.result.worst_lambda_max = full.problem.worst_violation(xf) - full.problem.epsilon;
      run.result.message += "; reduced formulation: optimum " + fmt(run.reduced_objective, 10) +
                            ", gains recovered at the back-off delta = " + fmt(delta, 3) +
                            ", achieved objective " + fmt(run.objective, 10) + ", max ||W_i|| = " +
                            fmt(run.recovery.max_norm_W, 3) + ", max ||G_i|| = " + fmt(run.recovery.max_norm_G, 3) +
                            ", margin >= " + fmt(run.recovery.min_margin_ratio, 3) + " x its predicted proof bound" +
                            (why.empty() ? "" : " (before: " + why + ")");
      break;
    }
  } else {
    why = "the backend returned no point";
  }
  if (!run.has_design) {
    run.result.x = Vec();  // a reduced point is not a point of run.formulation
    run.result.message += "; reduced formulation: no design recovered (" + why + ")";
  }
  run.recover_time_s = seconds_since(t2);
  run.total_time_s = seconds_since(t0);
  return run;
}
}  // namespace

DesignRun solve_design(const TSModel& model, const DesignSettings& settings, const std::string& backend,
                       const SolverSettings& solver) {
  const auto t0 = Clock::now();
  solver.validate();
  if (settings.reduced) {
    settings.validate();
    std::unique_ptr<Backend> be = make_backend(backend);  // unknown names throw before any work
    return solve_reduced(model, settings, *be, backend, solver, t0);
  }

  std::unique_ptr<Backend> be = make_backend(backend);  // unknown names throw before any work
  DesignRun run;
  run.backend = backend;
  run.formulation = build_formulation(model, settings);
  run.build_time_s = seconds_since(t0);

  SolverSettings s = solver;
  if (s.x0.size() == 0) s.x0 = default_start(run.formulation, settings);
  const auto t1 = Clock::now();
  run.result = be->solve(run.formulation.problem, s);
  run.solve_time_s = seconds_since(t1);

  const auto t2 = Clock::now();
  const Vec& x = run.result.x;
  if (x.size() == run.formulation.problem.num_vars() && x.allFinite()) {
    run.design = recover_design(run.formulation, x);
    run.has_design = true;
    run.objective = run.formulation.problem.c.dot(x);
  }
  run.recover_time_s = seconds_since(t2);
  run.total_time_s = seconds_since(t0);
  return run;
}

GainsFile to_gains_file(const TSModel& model, const DesignSettings& settings, const DesignRun& run) {
  if (!run.has_design)
    throw std::invalid_argument(std::string("run: no recovered design (backend status ") +
                                to_string(run.result.status) + ": " + run.result.message + ")");
  GainsFile g;
#ifdef TSOBS_VERSION
  g.tool_version = TSOBS_VERSION;
#endif
  g.model_name = model.name;
  g.model_fingerprint = model_fingerprint(model);
  g.condition = to_string(settings.condition);
  g.objective = to_string(settings.objective);
  auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  g.options = {
      {"alpha", settings.alpha},
      {"beta", opt(settings.beta)},
      {"bound_p", opt(settings.bound_p)},
      {"bound_w", opt(settings.bound_w)},
      {"alpha_max", settings.alpha_max},
      {"epsilon", settings.epsilon},
      {"normalisation", settings.normalisation == Normalisation::TraceEqualsN ? "trace" : "P>=I"},
      {"reduced", settings.reduced},
      {"backend_status", to_string(run.result.status)},
      {"backend_raw_status", run.result.raw_status},
      {"backend_raw_status_name", run.result.raw_status_name},
      {"objective_value", run.objective},
  };
  if (settings.sample_time > 0.0) {
    // Designed for the Euler discrete observer at this period too (conditions.hpp).
    g.options["sample_time"] = settings.sample_time;
    g.options["sample_method"] = "euler";
  }
  if (run.reduced) {
    // The reduced optimum and the back-off at which the gains were recovered (design.hpp).
    g.options["reduced_objective_value"] = run.reduced_objective;
    g.options["reduced_backoff"] = run.backoff;
  }
  g.P = run.design.P;
  g.G = run.design.G;
  g.common_gain = run.formulation.common_gain;
  g.alpha = run.design.alpha;
  g.beta = run.design.beta;
  // β* and β_req in the same units: structured's β bounds ‖φ‖/‖Ee‖, the others ‖Δ‖/‖e‖.
  const std::optional<double>& req =
      settings.condition == Condition::Structured ? model.beta_required_structured : model.beta_required_upper;
  g.beta_required = req ? *req : std::numeric_limits<double>::quiet_NaN();
  g.margin = run.design.margin;
  g.verdict = "inconclusive";
  g.backend = run.backend;
  g.solve_time_s = run.solve_time_s;
  g.total_time_s = run.total_time_s;
  g.iterations = run.result.iterations;
  // A singular or indefinite P has no finite condition number: unknown (NaN), verify decides.
  g.cond_P = std::isfinite(run.design.cond_P) && run.design.cond_P > 0.0 ? run.design.cond_P
                                                                        : std::numeric_limits<double>::quiet_NaN();
  g.active_bounds = run.design.active_bounds;
  return g;
}

double bisect_max_alpha(const TSModel& model, const DesignSettings& settings, const std::string& backend,
                        const SolverSettings& solver, double rel_tol, int max_solves) {
  if (!(rel_tol > 0.0) || !std::isfinite(rel_tol))
    throw std::invalid_argument("rel_tol must be a finite number > 0");
  if (max_solves < 2) throw std::invalid_argument("max_solves must be >= 2");
  DesignSettings s = settings;
  s.objective = Objective::Feasible;
  s.validate();
  int solves = 0;
  auto feasible = [&](double alpha) {
    ++solves;
    s.alpha = alpha;
    const DesignRun run = solve_design(model, s, backend, solver);
    return run.has_design && run.design.margin >= s.epsilon;
  };
  if (!feasible(0.0)) return std::numeric_limits<double>::quiet_NaN();
  double lo = 0.0, hi = s.alpha_max;
  if (feasible(hi)) return hi;
  while (solves < max_solves && hi - lo > rel_tol * std::max(lo, 1e-3)) {
    const double mid = 0.5 * (lo + hi);
    if (feasible(mid)) lo = mid;
    else hi = mid;
  }
  return lo;
}

}  // namespace tsobs::synth
