#pragma once
// Diagonal state scaling of a T-S model for badly scaled plants (docs/design.md §3).
//
//   x = D x~,  D = diag(2^e_1, ..., 2^e_n)  (integer exponents: every product with D or D^-1 is
//   exact in binary floating point unless it over- or underflows, which scale_model checks).
//
// In the scaled coordinates every rule, Jacobian vertex and the mismatch channel transform as
//   A~_i = D^-1 A_i D,  B~_i = D^-1 B_i,  C~ = C D,  J~_v = D^-1 J_v D,
//   H~ = D^-1 H,  E~ = E D  (Δ~ = D^-1 Δ = H~ φ with the same φ, ‖φ‖ <= β‖E e‖ = β‖E~ e~‖),
//   premise coefficients c~ = D c (Q = cᵀx = c~ᵀx~),  domain box lo~ = D^-1 lo, hi~ = D^-1 hi,
// and a design (P~, G~_i) of the scaled model maps back to the original coordinates as
//   P = D^-1 P~ D^-1,  G_i = D G~_i   (so A_i − G_i C = D (A~_i − G~_i C~) D^-1).
//
// For which conditions this is exact (docs/design.md §3), with M~ the scaled block:
//   nominal, dmvt   He(P(A − GC)) + 2αP = D^-1 [He(P~(A~ − G~C~)) + 2αP~] D^-1: a congruence, so
//                   the original block is negative definite iff the scaled one is; same α.
//   structured      blkdiag(D^-1, I) M~ blkdiag(D^-1, I) = [He(P(A − GC)) + 2αP + β²EᵀE, PH;
//                   HᵀP, −I]: exact, same β (φ and its bound are untouched by x = D x~).
//   lipschitz       Eq 34 bounds ‖Δ‖ <= β‖e‖ in the Euclidean norm of the ORIGINAL coordinates.
//                   The congruence of the scaled block gives [He(..) + 2αP + D^-2, P; P, −γD^-2],
//                   a different (weighted-norm) condition from the one verify rebuilds
//                   ([.. + I, P; P, −γI]); a β~ of the scaled model is worth only β~/cond(D) in
//                   the original norm. Not exact unless D is a multiple of I: refused.
// The bounds P~ ⪯ κ_P I and ‖W~_i‖ <= κ_W of a scaled design hold in the scaled coordinates.

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"

#include <string>
#include <vector>

namespace tsobs {

struct ScalingSettings {
  /// Balancing sweeps over the states (Osborne / Parlett–Reinsch iteration, radix 2). Each sweep
  /// that changes anything reduces Σ_k (c_k + r_k) by at least 5 %, so a few tens suffice.
  int max_sweeps = 100;
  /// |e_k| <= max_exponent keeps D and D^-1 far from overflow and from the subnormal range for
  /// data of ordinary size (2^±200 ≈ 1e±60).
  int max_exponent = 200;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct StateScaling {
  std::vector<int> exponents;  ///< d_k = 2^exponents[k]; empty means "not computed"
  /// max |entry| / min |entry| over the nonzero entries of the rule matrices (and Jacobian
  /// vertices), before and after scaling: the spread the balancing is meant to reduce.
  double spread_before = 0.0;
  double spread_after = 0.0;
  int sweeps = 0;
  Vec d() const;                ///< the diagonal of D
  bool identity() const;        ///< every exponent 0 (after normalisation: D is a multiple of I)
  /// "x1 = 2^-13 x~1, x2 = x~2, ..." (identity entries omitted).
  std::string describe(const std::vector<std::string>& state_names) const;
};

/// Radix-2 balancing of M = Σ_i |A_i| + Σ_v |J_v| (off-diagonal row and column sums equalised,
/// LAPACK xGEBAL's scaling step applied to the family), so that D^-1 A_i D have entries of
/// comparable size. The exponents are shifted so that their median is 0 (a common factor of D
/// changes no A~_i) and exponents that are all equal become 0. Throws std::invalid_argument for
/// an invalid model or settings.
StateScaling balance_states(const TSModel& model, const ScalingSettings& settings = {});

/// Empty when a design of the scaled model maps back exactly to a design of `condition`
/// ("nominal", "lipschitz", "structured", "dmvt") for the original model; otherwise the reason
/// (see the table above). The identity scaling is exact for every condition.
std::string scaling_refusal(const std::string& condition, const StateScaling& scaling);

/// The scaled model (x = D x~). Throws std::invalid_argument when the scaling does not fit the
/// model or is not exact in floating point (an entry overflows or underflows: the round trip
/// D (D^-1 A D) D^-1 == A, etc., is checked bit for bit). The name gets " (scaled)"; the plant,
/// when there is one, is wrapped (f~(x~, u) = D^-1 f(D x~, u)). beta_required_upper is dropped
/// (it bounds ‖Δ‖/‖e‖ in the original norm; lipschitz is refused anyway);
/// beta_required_structured is kept (φ is unchanged).
TSModel scale_model(const TSModel& model, const StateScaling& scaling);

/// P = D^-1 P~ D^-1 (D diagonal, so D^-T = D^-1).
Mat unscale_lyapunov(const Mat& P_scaled, const StateScaling& scaling);
/// G = D G~.
Mat unscale_gain(const Mat& G_scaled, const StateScaling& scaling);
/// The gains file of a scaled design, in the ORIGINAL coordinates: P and every G mapped back,
/// the original model's name and fingerprint, cond(P) recomputed, options.state_scaling recorded
/// (exponents, and that the bounds hold in the scaled coordinates). Verdict and margin are reset
/// ("inconclusive", NaN): the caller certifies the result against the original model.
GainsFile unscale_gains(const GainsFile& scaled, const TSModel& original, const StateScaling& scaling);

}  // namespace tsobs
