#pragma once
// The β mismatch bound (docs/design.md §5; paper Eqs 34–35). With e = x − x̂ and ẑ = z(x̂),
//
//   Δ(x, x̂, u) = Σ_i (h_i(z) − h_i(ẑ)) (A_i x + B_i u),    β_req = sup ‖Δ‖ / ‖x − x̂‖
//
// over x, x̂ in model.domain (and u in model.input_range when the B_i differ; with a common B
// the input term cancels because Σ_i h_i = Σ_i ĥ_i = 1). Two numbers come out:
//   lower  a global-search estimate: an attained ratio at a reported pair (x, x̂), so a true lower
//          bound of β_req; seeded and reproducible;
//   upper  a certified bound: the model's closed form (model.beta_required_upper, e.g. the FJRM's
//          ‖H‖(k2 + 2k3·dmax)·dmax·‖E‖), or, for premises linear in the state, the bound derived
//          in beta_bound.cpp; +∞ when neither applies.
// A design passes Eq 34 only if its tolerable β* >= upper. For the structured condition
// (Δ = Hφ, ‖φ‖ <= β_s‖E e‖) the same is done for sup ‖φ‖/‖E e‖ with φ = H⁺Δ (least squares),
// against model.beta_required_structured.

#include "tsobs/model/ts_model.hpp"

#include <chrono>
#include <functional>
#include <limits>
#include <optional>
#include <string>

namespace tsobs::synth {

struct BetaBoundSettings {
  /// Seed of NLopt's random numbers (GN_DIRECT_L_RAND, G_MLSL_LDS); the default search
  /// GN_DIRECT_L is deterministic anyway. Same seed and settings → the same result.
  unsigned seed = 1;
  /// Objective evaluations per search (the Δ ratio, and again the structured ratio), > 0.
  /// 20000 gets the FJRM within 0.1 % of its closed form (measured; see beta_bound.cpp).
  int max_evaluations = 20000;
  /// Wall-clock limit for the whole computation [s], > 0.
  double time_limit_s = 60.0;
  /// Global search: "GN_DIRECT_L" (default), "GN_DIRECT_L_RAND", or "G_MLSL_LDS" (multi-level
  /// single linkage on a low-discrepancy sequence, local LD_LBFGS with central-difference
  /// gradients). Unknown names throw std::invalid_argument.
  std::string algorithm = "GN_DIRECT_L";
  /// Share of max_evaluations spent on a local derivative-free polish (LN_BOBYQA) from the best
  /// point of the global search, in [0, 1). The supremum often lies on the domain's boundary,
  /// which DIRECT only approaches (it samples box centres).
  double polish_fraction = 0.2;
  /// Smallest step ‖x − x̂‖ searched, relative to the domain's diagonal, in (0, 1). The ratio is
  /// 0/0 at x = x̂; for the FJRM its supremum is approached as x̂ → x, so the step is searched
  /// on a log scale down to this (the ratio's relative change over it is O(min_step)).
  double min_step = 1e-6;
  /// The search stops once its attained ratio is within this relative distance below the
  /// certified upper bound, in [0, 1): the guarantee compares β* with the certified bound only,
  /// so more evaluations would change only the printed lower estimate (0: spend them all). Not
  /// applied when the model file gives its own bound, which the search must try to contradict.
  double tight_relative = 1e-3;
  /// Also estimate the structured ratio ‖φ‖/‖E e‖ when the model has a mismatch (H, E).
  bool structured = true;
  /// The β the design tolerates (β*), asked once, during the scouting round of the search whose
  /// ratio the guarantee compares with β* (the Δ ratio; the structured ratio when `structured`).
  /// The search ends after the round's global part, or after its polish, as soon as its verdict
  /// no longer depends on it: the attained ratio already
  /// exceeds β* (the guarantee is not proved, and no bound could prove it), the certified upper
  /// bound is at most β* (proved), or β* is NaN (no design to judge). More evaluations would
  /// only tighten the printed lower estimate. Not applied when the model file gives its own
  /// bound (the search must try to contradict it), nor below 1250 evaluations (no scouting
  /// round). Empty (the default): the whole search. The answer must not depend on timing (the
  /// pipeline passes the solve's result, waited for), or the search is not reproducible.
  std::function<double()> tolerable_beta;
  /// Wall-clock end of the whole computation, waits for tolerable_beta included (the run's time
  /// limit): every stage stops there, whatever is left of time_limit_s, which counts the
  /// search's own time only. Empty: time_limit_s alone.
  std::optional<std::chrono::steady_clock::time_point> deadline;
  /// Throws std::invalid_argument naming the field (non-positive, NaN, out of range, unknown).
  void validate() const;
};

enum class BetaBoundStatus {
  NotRun,            ///< "compute_beta_bound was not called."
  Ok,                ///< lower and a certified upper, lower <= upper
  NoCertifiedUpper,  ///< lower only: no closed form and premises not linear (upper = +∞)
  UpperBelowLower,   ///< the "certified" bound is below an attained ratio: it is wrong
};
const char* to_string(BetaBoundStatus s);

struct BetaBound {
  BetaBoundStatus status = BetaBoundStatus::NotRun;
  std::string message = "compute_beta_bound was not called.";

  /// Attained ‖Δ‖/‖x − x̂‖ at (x, x_hat, u): a lower bound of β_req.
  double lower = std::numeric_limits<double>::quiet_NaN();
  Vec x, x_hat, u;
  /// Certified upper bound of β_req (+∞ when none), and where it came from: tsobs's own (a closed
  /// form the model computed, the sector bound of a plant file, the linear-premise bound), never
  /// a number the model file gives.
  double upper = std::numeric_limits<double>::infinity();
  std::string upper_source;
  /// The model file's own beta_required (Provenance::Given), and whether an attained ratio
  /// exceeds it beyond rounding (then it is wrong, and the pipeline refuses the model).
  std::optional<double> given_upper;
  bool given_upper_contradicted = false;

  /// Structured ratio ‖φ‖/‖E e‖ (φ = H⁺Δ), when the model has a mismatch and it was asked for.
  std::optional<double> structured_lower;
  Vec structured_x, structured_x_hat;
  /// model.beta_required_structured when tsobs computed it (the FJRM's closed form).
  std::optional<double> structured_upper;
  /// The model file's mismatch.beta (Provenance::Given), and whether an attained ratio exceeds it.
  std::optional<double> given_structured;
  bool given_structured_contradicted = false;
  /// Largest ‖Δ − Hφ‖/‖Δ‖ over the structured search: ~1e-16 when Δ lies in range(H) as the
  /// mismatch claims; anything large means the model's H is wrong.
  double structured_residual = 0.0;

  /// Why the decisive search ended within its scouting round (BetaBoundSettings::tolerable_beta),
  /// with β*; empty when it did not.
  std::string ended_early;
  long evaluations = 0;  ///< objective evaluations, all searches
  double time_s = 0.0;   ///< wall time of the searches, without waiting for tolerable_beta
};

/// Lower estimate and certified upper bound of β_req (and of the structured β_s). Throws
/// std::invalid_argument naming the field when the model has no domain, needs an input range
/// it does not have, or cannot evaluate its memberships; settings.validate() is called.
BetaBound compute_beta_bound(const TSModel& model, const BetaBoundSettings& settings = {});

/// The certified bound of a plant file's sector model, SectorForm::beta_upper (sector_model.hpp,
/// derived in sector_model.cpp; in model/ because verify re-proves designs on rebuilt models):
///   β_req <= ‖ Σ_j G_j (|A^(j)| x̄ + |B^(j)| ū) ‖₂,   G_j = certified sup ‖∇z_j‖₂ over the domain,
/// A(z) = A0 + Σ_j z_j A^(j); nullopt without a sector form, +∞ when a G_j is unbounded (or a
/// B^(j) is not 0 and there is no input range).
std::optional<double> sector_beta_upper(const TSModel& model);

/// The certified bound for premises linear in the state (beta_bound.cpp):
///   β_req <= Σ_j 2‖c_j‖/(max_j − min_j) · max_i ‖ |A_i − Ā| x̄ + |B_i − B̄| ū ‖
/// (Ā, B̄ the entrywise mid-range of the rules, x̄_j = max(|lo_j|, |hi_j|) over the domain, ū
/// likewise over the input range, the B term only when the B_i differ). nullopt when a premise
/// is not linear (no coeffs), or the model has no domain (or needs but has no input range).
std::optional<double> linear_premise_beta_upper(const TSModel& model);

}  // namespace tsobs::synth
