#pragma once
// The design driver: condition -> LMI problem -> backend -> recovered gains -> gains file
// (docs/design.md §3, §4, §7). The gains file it produces is "inconclusive" until verify/ has
// certified it: a backend's success is only a claim.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/synth/backend.hpp"
#include "tsobs/synth/conditions.hpp"
#include "tsobs/synth/reduced.hpp"

#include <string>

namespace tsobs::synth {

/// The relative back-offs δ of the scalar from the reduced max-beta optimum, tried in order
/// (solve_design with DesignSettings::reduced). 0 first: the solver's point is strictly inside
/// its margin ε, which is often all the proof needs. 1e-6 keeps β* within 5e-7 relative of the
/// reduced optimum, inside the 1e-5 of a certified "optimal"; each next one raises the critical
/// rules' reduced margins about tenfold.
inline constexpr double kReducedBackoffs[] = {0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1};

struct DesignRun {
  /// The full formulation (for DesignSettings::reduced: the full one with unbounded gains, the
  /// problem the recovered design is a point of; the backend solved reduced_formulation).
  Formulation formulation;
  SolveResult result;        ///< status "not run" until solve_design ran the backend
  /// Recovered from result.x when the backend returned a finite x of the right size (whatever
  /// its status: verify decides); has_design says whether it was.
  RecoveredDesign design;
  bool has_design = false;
  double objective = kInf;   ///< cᵀx of the formulation at result.x
  std::string backend;
  double build_time_s = 0.0;
  double solve_time_s = 0.0;
  double recover_time_s = 0.0;
  double total_time_s = 0.0;
  /// DesignSettings::reduced: the W-eliminated problem (reduced.hpp) that the backend solved,
  /// its optimum cᵀx (reduced_objective: γ* for lipschitz max-beta, −β²* for structured
  /// max-beta, t* for feasible) and the relative back-off δ of γ (γ*(1 + δ)) or β² (β²*(1 − δ))
  /// at which the gains were recovered (0 for feasible, which needs none). Then result.x and
  /// objective are the full formulation's point (P, recovered W_i, backed-off scalar) and its
  /// cᵀx: the achieved objective, what the gains file reports and verify certifies.
  bool reduced = false;
  Formulation reduced_formulation;
  double reduced_objective = kInf;
  double backoff = 0.0;
  /// The recovery of the gains at that back-off (per rule: reduced margin, target margin, margin,
  /// predicted proof bound, ‖W_i‖, ‖G_i‖; reduced.hpp), or of the last back-off tried when none
  /// gave a design.
  GainRecovery recovery;
};

/// Builds the formulation (build_formulation), solves it with the named backend, recovers the
/// design. When solver.x0 is empty the start is default_start(). Throws std::invalid_argument
/// for bad settings / an unknown backend (before any solve); solver trouble is a status.
///
/// settings.reduced = true solves build_reduced_formulation instead (docs/design.md §4; valid only
/// with per-rule unbounded gains: bound_w none, not dmvt, not max-alpha — otherwise
/// std::invalid_argument naming "reduced"), then recovers the gains in closed form with
/// recover_reduced_gains. At the reduced max-beta optimum a rule block sits on its margin and the
/// gains are unbounded, so the scalar is backed off: γ = γ*(1 + δ) (lipschitz) or β² = β²*(1 − δ)
/// (structured), for δ in kReducedBackoffs in order, until every rule's recovered block keeps a
/// margin of kRecoveryProofFactor times its predicted proof bound (reduced.hpp): the smallest
/// back-off whose raise of the reduced margins carries the margin the gains need. The run reports
/// the achieved (backed-off) objective and design, plus reduced_objective, backoff and the
/// recovery (gain norms). Objective feasible needs no back-off (the margin t* < 0 leaves the
/// slack); when the slack cannot carry the proof's margin has_design is false. A recovery failure
/// at every δ leaves has_design false, result.x empty and the reasons in result.message ("no design
/// recovered (...)": the rule and the margin rounding needs).
/// When solver.x0 is given with reduced, it is a start for the reduced problem.
DesignRun solve_design(const TSModel& model, const DesignSettings& settings, const std::string& backend,
                       const SolverSettings& solver = {});

/// The gains file of a run: fingerprint of the model, condition, options, P, G, α, β*,
/// β_req (the model's certified upper bound, when it has one), margin, timings, cond(P),
/// active bounds; verdict "inconclusive" (verify decides). Throws std::invalid_argument when
/// the run has no recovered design.
GainsFile to_gains_file(const TSModel& model, const DesignSettings& settings, const DesignRun& run);

/// Bisection on α, the cross-check of the direct max-alpha NLP (docs/design.md §3). Each step solves
/// the feasibility problem (objective feasible, α fixed: minimise t with rule blocks ⪯ tI) and
/// calls α feasible when the recovered design's margin −λ_max of the rule blocks (recomputed
/// densely, without t) is >= ε, i.e. the blocks hold as posed in max-alpha. A solve that does
/// not reach that margin counts as infeasible, so the result is a lower estimate of the
/// largest α that is certified by the returned points.
///
/// Starts from [0, settings.alpha_max]; stops when hi − lo <= rel_tol·max(lo, 1e-3) or after
/// max_solves solves. Returns the largest feasible α found (alpha_max itself when that is
/// feasible), or NaN when α = 0 is infeasible. settings.objective is ignored (feasible is
/// used); β must be given for lipschitz/structured.
double bisect_max_alpha(const TSModel& model, const DesignSettings& settings, const std::string& backend,
                        const SolverSettings& solver = {}, double rel_tol = 1e-4, int max_solves = 60);

}  // namespace tsobs::synth
