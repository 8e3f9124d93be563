#pragma once
// The largest decay rate α (docs/design.md §3, §4): a quasi-convex generalized-eigenvalue problem
// (αP is bilinear), solved as a sequence of affine problems at fixed α. For each α the margin
// problem v(α) = min t s.t. M_i(α) − tI ⪯ −εI (objective feasible) is solved; v is nondecreasing
// in α (P ≻ 0: M_i(α') = M_i(α) + 2(α' − α)P), and α* = sup{α : v(α) <= 0}. Its derivative comes
// from the dual point for free (the envelope theorem): v'(α) = Σ_i tr(Z_i ∂M_i/∂α) = 2 Σ_i tr(Z11_i P)
// with Σ_i tr Z_i = 1, so the root is found by Newton steps, safeguarded by the bracket
// [α_lo, α_hi] of the points classified so far (bisection where a step leaves it or no
// derivative is known). Both ends are kept: α_lo with its design (margin >= ε), α_hi with the run
// whose dual point refutes it (its certificate is re-checked by verify: the interval's upper
// end). Any backend that solves affine problems serves; the barrier returns the dual points.

#include "tsobs/model/ts_model.hpp"
#include "tsobs/synth/design.hpp"

#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace tsobs::synth {

struct AlphaSearchSettings {
  /// Stop when α_hi − α_lo <= rel_tol·α_lo (both ends classified). 1e-6: ten times finer than the
  /// 1e-5 of a certified optimum (pipeline::Settings::optimal_width), so rounding at the ends
  /// leaves room.
  double rel_tol = 1e-6;
  /// At most this many solves (each one margin problem).
  int max_solves = 40;
  /// Warm start: every probe after the first starts from the point x of the converged probe
  /// nearest in α, blended with the default start as (1 − w)·x + w·x_default (w = warm_weight; the margin t
  /// raised to be strictly feasible at the new α). The blend keeps the start away from the
  /// bound blocks that x nearly touches; 1: every probe from the default start. Only with both
  /// bounds (bound_p and bound_w) set: without one, every probe starts from the default start.
  double warm_weight = 0.2;
  /// A rigorous check of a refutation (the pipeline's: verify proves the probe's dual certificate
  /// on the run's own bounds). A probe the solver calls refuted counts as refuted only when this
  /// confirms it; otherwise it is only "not shown feasible" (AlphaProbe::unconfirmed). Empty: the
  /// solver's claim (t* − gap > ε with a dual point) is taken as it is.
  std::function<bool(const DesignRun& run, double alpha)> confirm_refutation;
  void validate() const;
};

/// One α the search classified.
struct AlphaProbe {
  double alpha = 0.0;
  double value = std::numeric_limits<double>::quiet_NaN();  ///< v(α) = t* (NaN: not solved to optimum)
  double slope = std::numeric_limits<double>::quiet_NaN();  ///< v'(α) from the dual point (NaN: none)
  bool feasible = false;  ///< a point with rule-block margin >= ε
  /// Feasible probes: the largest α at which the probe's own (P, W_i) still holds the rule blocks
  /// with margin ε (a generalized eigenvalue of the point, no solve; NaN: not computed). The
  /// search steps no lower than this.
  double achieved = std::numeric_limits<double>::quiet_NaN();
  bool refuted = false;   ///< v(α) > 0 with a dual point (a certificate candidate), or phase 1 Infeasible
  /// The solver claimed a refutation that AlphaSearchSettings::confirm_refutation did not confirm
  /// (refuted is then false).
  bool unconfirmed = false;
  SolveStatus status = SolveStatus::NotRun;
  int iterations = 0;
};

struct AlphaSearch {
  std::string message = "search_max_alpha was not called.";
  /// The run at alpha_lo (objective feasible, α fixed) whose design has margin >= ε; has_design
  /// false when no α >= 0 was feasible.
  DesignRun design;
  double alpha_lo = std::numeric_limits<double>::quiet_NaN();
  /// The run at alpha_hi whose dual point refutes it (its status Optimal with t* > 0, or
  /// Infeasible in phase 1); alpha_hi NaN when none was found (then the upper end is unknown).
  DesignRun refuted;
  double alpha_hi = std::numeric_limits<double>::quiet_NaN();
  /// alpha_lo is the formulation's cap alpha_max (feasible there: the supremum may be larger).
  bool at_cap = false;
  /// The search stopped by its solve or time limit before the bracket closed.
  bool stopped = false;
  std::vector<AlphaProbe> probes;
  int iterations = 0;  ///< backend iterations, all solves
  double time_s = 0.0;
};

/// Searches α* for settings (objective max-alpha; α is what it optimises, β fixed where the
/// condition has one). solver.time_limit_s bounds the whole search. Throws std::invalid_argument
/// for bad settings (as solve_design); solver trouble shows in the probes.
AlphaSearch search_max_alpha(const TSModel& model, const DesignSettings& settings, const std::string& backend,
                             const SolverSettings& solver = {}, const AlphaSearchSettings& search = {});

}  // namespace tsobs::synth
