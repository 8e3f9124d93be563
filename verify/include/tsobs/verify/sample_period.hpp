#pragma once
// The sample-period certificate (docs/design.md §12): does the error of the discrete observer
// (discrete_observer.hpp) contract, in the design's own P, at sample period T?
//
// With u and y held over the period, the error e_k = x(kT) − x̂_k obeys
//   e_{k+1} = M e_k (+ T Δ_k, the premise mismatch of the condition) + d_k,
// d_k = x_{k+1} − Φ(x_k, u_k, C x_k): the plant's motion over the period that the held map does
// not reproduce (an input, independent of e). Euler: M(h) = Σ h_i (I + T(A_i − G_iC)) (J_v − GC
// for dmvt). RK4: M is multi-affine in the four stages' convex combinations, so it is a convex
// combination of the r⁴ stage-tuple maps M_{i1 i2 i3 i4}. In both cases V = eᵀPe is matrix-convex
// in M (Jensen), so the vertex (tuple) maps suffice. Per vertex, for ρ² = 1 − T c:
//   nominal, dmvt     c P + L_i + T Q_i ≺ 0,        L_i = He(P A_i), Q_i = A_iᵀ P A_i, A_i := A_i − G_iC
//   lipschitz         c diag(P, 0) + [L_i + σβ²I + TQ_i, P + T A_iᵀP; ·, TP − σI] ≺ 0
//   structured        c diag(P, 0) + [L_i + σβ²EᵀE + TQ_i, PH + T A_iᵀPH; ·, T HᵀPH − σI] ≺ 0
// (the last two: the S-procedure on ‖Δ‖ ≤ β‖e‖ or ‖φ‖ ≤ β‖Ee‖ with multiplier τ = Tσ, σ ≥ 0 per
// vertex). Each block is rebuilt in rounding-aware arithmetic and proved with the test of the
// continuous certificate (prove_positive_definite, Rump 2006). The consequence:
//   ‖e_{k+1}‖_P ≤ ρ ‖e_k‖_P + ‖d_k‖_P,  so the error enters a ball of radius sup‖d‖_P/(1 − ρ),
// not zero. RK4 with lipschitz or structured (the mismatch enters each of the four stages) is not
// covered: the verdict is inconclusive.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/verify/certify.hpp"
#include "tsobs/verify/discrete_observer.hpp"

#include <limits>
#include <string>
#include <vector>

namespace tsobs::verify {

struct SamplePeriodSettings {
  DiscreteMethod method = DiscreteMethod::Euler;
  /// A block's margin must exceed this many times its proof bound (as CertifySettings).
  double margin_factor = 10.0;
  /// The contraction proved is ρ² = 1 − T·c with c = rate_fraction·ĉ, ĉ the best c the design's
  /// P allows at T (computed); the remaining (1 − rate_fraction)·ĉ is the margin that rounding
  /// must not eat. In (0, 1).
  double rate_fraction = 0.99;
  /// RK4 checks r⁴ stage tuples: more than this is not covered (inconclusive). 65536 = 16 rules.
  long max_rk4_tuples = 65536;
  /// max_sample_time: RK4's bisection evaluates every tuple at each trial period; above this
  /// many tuples it is not run (a single period can still be certified).
  long max_rk4_search_tuples = 4096;
  /// max_sample_time: the bisection stops when hi/lo − 1 falls below this.
  double relative_precision = 1e-4;
  /// The model is not the one the gains were designed for (`verify --against`): as
  /// CertifySettings::other_model, its fingerprint may differ and the model's own bounds are used.
  bool other_model = false;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct SamplePeriodCertificate {
  /// Verified: every vertex (tuple) block proved at ρ < 1; Inconclusive otherwise (never
  /// "infeasible": another P could still work).
  Verdict verdict = Verdict::Inconclusive;
  std::string message = "certify_sample_period() was not called.";
  double sample_time = std::numeric_limits<double>::quiet_NaN();
  DiscreteMethod method = DiscreteMethod::Euler;
  /// Proved contraction per sample: ‖e_{k+1}‖_P <= rho ‖e_k‖_P + ‖d_k‖_P (NaN when not proved;
  /// 1 when only strict contraction, ρ < 1 unquantified, was proved).
  double rho = std::numeric_limits<double>::quiet_NaN();
  /// −ln(rho)/T [1/s]: the decay rate of ‖e‖_P the discrete map guarantees; compare with α.
  double decay_rate = std::numeric_limits<double>::quiet_NaN();
  /// The best ρ the design's P allows at T (computed, not proved).
  double rho_best = std::numeric_limits<double>::quiet_NaN();
  double margin = 0.0;       ///< min over the vertex blocks of −λ_max
  double proof_bound = 0.0;  ///< max over the vertex blocks of the rounding bound
  long vertices = 0;         ///< vertex maps (Euler: rules or Jacobian vertices; RK4: tuples)
  /// The worst blocks (at most 20, the largest λ_max first): every block is checked.
  std::vector<BlockCheck> blocks;
  /// The proof covers the observer (not only the error map), with the same conditions as the
  /// continuous guarantee (measured premises, β* >= β_req, the Jacobian box's domain).
  bool covers_observer = false;
  std::string guarantee;
  /// The continuous guarantee's assumptions (Certificate::assumptions: numbers the model file
  /// gives that tsobs neither proved nor contradicted), which the sampled one rests on as well.
  std::vector<std::string> assumptions;
  /// Verified, covering the observer, without assumptions: the only state reported as proved.
  bool observer_proved() const { return verdict == Verdict::Verified && covers_observer && assumptions.empty(); }
  /// How the plant's motion between samples enters (the ball the error converges to).
  std::string defect_note;
};

/// The certificate at sample period T. Throws std::invalid_argument (GainsFileError) when the
/// gains file does not belong to the model, or T is not finite and > 0.
SamplePeriodCertificate certify_sample_period(const TSModel& model, const GainsFile& gains, double sample_time,
                                              const SamplePeriodSettings& settings = {});

struct MaxSampleTime {
  /// Verified when a period > 0 was proved; max_sample_time is then that period.
  Verdict verdict = Verdict::Inconclusive;
  std::string message = "max_sample_time() was not called.";
  DiscreteMethod method = DiscreteMethod::Euler;
  /// The largest period at which the discrete error map is proved to contract (ρ < 1); NaN
  /// when none was proved.
  double max_sample_time = std::numeric_limits<double>::quiet_NaN();
  /// Where the computed best ρ reaches 1 (the bisection's upper end; not proved).
  double boundary_estimate = std::numeric_limits<double>::quiet_NaN();
  /// Euler: every period in (0, max_sample_time] contracts (the vertex blocks are T·(N + T K)
  /// with K ⪰ 0, so a proof at T covers every smaller T). RK4: false, proved at that period only.
  bool interval = false;
  int trials = 0;  ///< periods evaluated by the bisection
};

/// The largest certified period by bisection on the computed contraction, then a proof just
/// below the boundary (docs/design.md §12).
MaxSampleTime max_sample_time(const TSModel& model, const GainsFile& gains, const SamplePeriodSettings& settings = {});

/// The certificate's consequence checked on a sampled run: x_k (true states), x̂_k, u_k, y_k.
/// With d_k = x_{k+1} − Φ(x_k, u_k, y_k), ‖e_k‖_P must stay below
///   b_k = ρ^k ‖e_0‖_P + Σ_{j<k} ρ^{k−1−j} (‖d_j‖_P + δ_j),
/// δ_j a bound of the rounding of the two floating-point map evaluations of step j.
struct DefectEnvelope {
  double max_defect = 0.0;   ///< sup_k ‖d_k‖_P
  double ball_radius = 0.0;  ///< sup‖d‖_P/(1 − ρ): where the error settles
  double worst_ratio = 0.0;  ///< max_k ‖e_k‖_P / b_k (<= 1: the run obeys the certificate)
  double final_error = 0.0;  ///< ‖e_N‖_P
  int samples = 0;
};
DefectEnvelope check_defect_envelope(const DiscreteObserver& observer, const Mat& P, double rho,
                                     const std::vector<Vec>& x, const std::vector<Vec>& xhat,
                                     const std::vector<Vec>& u, const std::vector<Vec>& y);

}  // namespace tsobs::verify
