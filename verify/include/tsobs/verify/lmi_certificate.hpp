#pragma once
// Re-checking a dual certificate of a design condition (docs/design.md §6.3), from the model and
// the certificate alone: verify rebuilds every block's adjoint itself (it never includes synth).
//
// The Lagrangian bound. For rule blocks M_i(x) of the condition (x = P, W_i and the free scalar
// θ: γ for lipschitz, β² for structured, when β is not fixed) and Z_i ⪰ 0,
//   L(x) = Σ_i tr(Z_i M_i(x)) + Σ_b tr(Y_b B_b(x)) = c0 + ⟨P, S⟩ + Σ_g ⟨W_g, R_g⟩ + g·θ,
// where B_b are the design set's bound constraints (P − κ_P I ⪯ 0, −[κ_W I, W; Wᵀ, κ_W I] ⪯ 0)
// with multipliers Y_b ⪰ 0 (each B_b ⪯ 0 on the design set, so they only lower L; the
// normalisation I ⪯ P, or tr P = n, is used exactly, not through its multiplier). On the design
// set 𝔻 = {I ⪯ P ⪯ κ_P I (or tr P = n, P ⪰ 0), ‖W_g‖₂ ≤ κ_W}:
//   ⟨P, S⟩ ≥ tr S − (κ_P − 1) tr M   when M ⪰ 0 and S + M ⪰ 0 are proved, M close to S's negative
//                                    part (the exact minimum over 𝔻 when M is exactly that part;
//                                    tr P = n: ≥ n(ν − σ) for S − νI + σI ⪰ 0),
//   ⟨W_g, R_g⟩ ≥ −κ_W ‖R_g‖_* ≥ −κ_W √min(n, p) ‖R_g‖_F,
// so L(x) ≥ ℓ + g·θ with ℓ computed in floating point with an a-priori error bound (tracked.hpp)
// and every Z_i, Y_b proved positive semidefinite by Rump's test. Then, for x ∈ 𝔻:
//   - infeasibility: if the rule blocks held with margin m (M_i ⪯ −mI), L ≤ −m Σ tr Z_i, so
//     max_i λ_max(M_i(x)) ≥ s_lower = ℓ / Σ tr Z_i (θ free needs g ≥ 0); s_lower > 0: no design;
//   - a bound on the optimum: a design (margin 0) has L ≤ 0, so g·θ ≤ −ℓ: γ ≥ ℓ/|g| (lipschitz,
//     g = −Σ tr Z22 < 0), β² ≤ −ℓ/g (structured, g = Σ tr(Z11 EᵀE) > 0), t ≥ ℓ/Σ tr Z for the margin.
// Without a bound (κ_P or κ_W absent) the corresponding term must vanish: M = 0 (S ≻ 0 proved, or
// the trace normalisation) and R_g exactly zero (every product of Z_i Cᵀ with a zero factor).
// Dropping the κ-dependent multipliers, ℓ is affine in κ_P = κ_W = K, and the largest K with a
// positive margin bound is reported: the claim then covers every design with P ⪯ K I, ‖W_g‖ ≤ K.

#include "tsobs/model/certificate_file.hpp"
#include "tsobs/model/ts_model.hpp"

#include <limits>
#include <string>

namespace tsobs::verify {

/// The rigorous Lagrangian bound of a certificate on a design set (see above).
struct LagrangianBound {
  bool valid = false;   ///< Z_i, Y_b proved ⪰ 0, data consistent, every needed term finite
  std::string message;  ///< why not, or what was used
  double ell = -std::numeric_limits<double>::infinity();  ///< ℓ: L(x) ≥ ℓ + g·θ on the design set
  double g_lo = 0.0, g_hi = 0.0;  ///< the free scalar's coefficient g ∈ [g_lo, g_hi] (0 when θ is fixed)
  double trace_lo = 0.0, trace_hi = 0.0;  ///< Σ_i tr Z_i over the rule blocks, enclosed
  double sigma = 0.0;    ///< the P-coefficient's proved deficit: tr M / n (S + σI ⪰ 0 after ν for tr P = n)
  double residual_w = 0.0;  ///< Σ_g √min(n,p) ‖R_g‖_F, upper bound
  bool uses_bound_p = false, uses_bound_w = false;  ///< whether ℓ depends on κ_P / κ_W
};

/// ℓ on the certificate's own design set (its bound_p, bound_w; its Y_b used).
LagrangianBound lagrangian_bound(const TSModel& model, const LmiCertificate& cert);

/// What an infeasibility certificate proves.
struct InfeasibilityProof {
  bool proved = false;   ///< s_lower > 0 on the stated design set: no design there, at any margin
  std::string message;
  /// Every design of the set has a rule block with λ_max >= margin_lower (−inf when not valid).
  double margin_lower = -std::numeric_limits<double>::infinity();
  /// No design with margin ε (the run's): margin_lower > −ε (weaker than `proved`).
  bool excludes_margin_epsilon = false;
  /// The design set the claim covers: bounds used (NaN: none needed), or the largest common K.
  double bound_p = std::numeric_limits<double>::quiet_NaN();
  double bound_w = std::numeric_limits<double>::quiet_NaN();
  /// The claim holds for every K up to this (κ_P = κ_W = K, the κ-multipliers dropped); +inf:
  /// no bound needed at all.
  double bound_k_max = 0.0;
  bool all_designs = false;  ///< no bound on P or W_i needed (beyond the normalisation)
  /// The claim holds on the certificate's own design set (its bound_p, bound_w: the run's), or on
  /// a larger one. False when it is proved only for a smaller common K: then no design exists in
  /// that smaller set, but the run's own problem is not shown infeasible.
  bool covers_own_set = false;
  std::string covers;        ///< the design set, in words
};
InfeasibilityProof prove_infeasible(const TSModel& model, const LmiCertificate& cert);

/// A certified bound of the run's optimum from a dual point (purpose "objective_bound"), in the
/// objective's own units: lipschitz max-beta β* <= upper (from γ >= lower); structured max-beta
/// β* <= upper; feasible: the optimal margin t* >= lower. NaN when nothing can be proved.
struct ObjectiveBound {
  bool valid = false;
  std::string message;
  double beta_upper = std::numeric_limits<double>::quiet_NaN();
  double gamma_lower = std::numeric_limits<double>::quiet_NaN();
  double margin_lower = std::numeric_limits<double>::quiet_NaN();  ///< t* >= this (feasible objective)
  std::string covers;
};
ObjectiveBound bound_objective(const TSModel& model, const LmiCertificate& cert);

/// Z ⪰ 0 proved: its exactly-zero rows (and, by exact symmetry, columns) dropped, the rest
/// proved positive definite by Rump's test (an all-zero Z is positive semidefinite).
bool proved_psd(const Mat& Z);
/// Z, or Z + δI on its nonzero rows and columns with the smallest δ of a ladder that makes
/// proved_psd succeed: what a producer does to an interior-point dual whose smallest
/// eigenvalues are below the rounding of Rump's test (a valid multiplier stays valid when it
/// grows, the bound it gives changes by δ·tr M). Exactly-zero rows stay zero.
Mat provable_psd(const Mat& Z);

}  // namespace tsobs::verify
