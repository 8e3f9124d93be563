#pragma once
// The reduced formulation (docs/design.md §4 "reduced formulation (elimination)"): the per-rule gains
// W_i are eliminated exactly by the projection lemma (Gahinet & Apkarian 1994) / Finsler's lemma.
//
// A rule block of conditions.hpp is Q_i(P, γ|β², t) − He(U W_i V) with U = [I_n; 0] and
// V = [C, 0] (the −He(W_i C) of its (1,1) block). With N_C an orthonormal basis of ker C and
// N_V = blkdiag(N_C, I) (a basis of ker V):
//
//   ∃ W_i: Q_i − He(U W_i V) ⪯ −εI   ⟺   N_Vᵀ Q_i N_V ⪯ −εI   (strictly: ≺ −εI ⟹ ∃ W_i)
//
// The N_U condition of the lemma (N_U = [0; I], giving the (2,2) block −γI or −I) is implied:
// N_U = N_V·[0; I] is a compression of N_V, so it is not added. For lipschitz at n = 6, p = 2 the
// rule blocks shrink from 12×12 to 10×10 and the variables from 22 + 12r to 22 (P and γ).
//
// The gains are then recovered rule by rule, with P and the scalar fixed, in closed form by the
// constructive proof of the lemma (gain_recovery.cpp). In the orthonormal basis [N_C, I_b, R]
// (N_C = ker C, b the block's rows beyond the state, R = range(Cᵀ)) the full block is
//   [Qtt, Qtb, Qtr − X; Qbt, Qbb, Qbr; ·, ·, Qrr − He(Y)]
// with X = N_Cᵀ K, Y = Rᵀ K free (K = W·U_C·Σ_C, so W C = K Rᵀ), and the reduced block is its
// (t, b) part. With L_b = −Qbb − μI ≻ 0, X = Qtr + Qtb L_b⁻¹ Qbr and
// Y = ½(Qrr + Qbrᵀ L_b⁻¹ Qbr) + μI make block + μI congruent to
// blkdiag(reduced block + μI, −μI), so the block is ⪯ −μI for every μ below the reduced block's
// margin m_i = −λ_max(N_Vᵀ Q_i N_V), and the gain stays bounded as μ → m_i (it depends on μ only
// through L_b, far from singular: Qbb = −γI or −I). So the full problem with unbounded gains
// attains the reduced optimum. μ is not ε: it is the smallest margin >= ε that verify's
// rounding-aware test can prove at the gain it needs (margin >= 2·10·the predicted proof bound,
// 10 the certify margin factor, 2 for what the prediction leaves out), found by a monotone
// fixed-point iteration on μ. When the reduced margin itself is too small for that (at the
// max-beta optimum m_i ≈ ε for the critical rules, and the proof bound grows with ‖P‖ and ‖G‖),
// the scalar is backed off (γ(1 + δ), β²(1 − δ)): that raises m_i, and the recovery turns the
// raise into the margin the proof needs.
//
// How solve_design uses it (DesignSettings::reduced; design.hpp): when
//   settings.bound_w == nullopt, the condition has per-rule gains (not dmvt) and the objective
//   is not max-alpha,
// solve build_reduced_formulation(model, settings).problem with any backend, read P with
// Formulation::P_value(x) and γ = x(gamma_var) (lipschitz max-beta), β² = x(beta2_var)
// (structured max-beta) or the fixed 1/β², β², then call recover_reduced_gains(model, settings,
// P, gamma_or_beta2, settings.alpha) for W_i and G_i = P⁻¹ W_i. The Formulation has no W
// variables (W_index is empty): do not pass it to recover_design.

#include "tsobs/model/ts_model.hpp"
#include "tsobs/synth/conditions.hpp"

#include <vector>

namespace tsobs::synth {

/// The reduced problem: variables P (and γ, β² or t as in build_formulation, remapped), rule
/// blocks N_Vᵀ M_i N_V, the P bounds unchanged. Throws std::invalid_argument saying why when the
/// elimination does not apply: settings.bound_w set (the ‖W_i‖ bound couples W_i to P's block),
/// condition dmvt (one common gain for all vertices), objective max-alpha (the bilinear α·P),
/// and for everything build_formulation rejects.
Formulation build_reduced_formulation(const TSModel& model, const DesignSettings& settings);

/// verify::CertifySettings{}.margin_factor: verify calls a block proved only when its margin is at
/// least this many times its proof bound (synth does not include verify; a test checks the two agree).
constexpr double kCertifyMarginFactor = 10.0;
/// The margin the recovery aims at, in units of the predicted proof bound: the certify factor
/// times 2 for the terms the prediction leaves out (second-order rounding terms, summation order).
constexpr double kRecoveryProofFactor = 2.0 * kCertifyMarginFactor;

/// W with Q − He(U W V) ⪯ −μI, U = [I_n; 0], V = [C, 0] (n = C.cols()), by the projection lemma's
/// construction above (reduced.hpp header). Q is a rule block without its gain term (size × size,
/// size >= n). Throws std::invalid_argument when Q or C has the wrong shape or non-finite entries,
/// μ is not finite and > 0, or μ is not below the reduced block's margin −λ_max(N_Vᵀ Q N_V) (no
/// gain gives margin μ).
Mat projection_gain(const Mat& Q, const Mat& C, double mu);

/// One rule of a recovery.
struct RuleGain {
  Mat W;                      ///< n × p
  double reduced_margin = 0;  ///< m_i = −λ_max(N_Vᵀ Q_i N_V): the supremum of the full block's margin
  double target = 0;          ///< μ_i: the block is ⪯ −μ_i I by construction
  double margin = 0;          ///< −λ_max(Q_i − He(W_i C)), computed
  double proof_bound = 0;     ///< predicted bound of verify's rounding-aware test at this gain
  double norm_W = 0;          ///< ‖W_i‖₂
  double norm_G = 0;          ///< ‖P⁻¹W_i‖₂
  int iterations = 0;         ///< steps of the fixed-point iteration on μ
};

/// The gains of all rules at one (P, scalar).
struct GainRecovery {
  std::vector<RuleGain> rules;  ///< one per rule (fewer when a rule failed: the rest is not tried)
  /// Every rule reached margin >= max(ε, kRecoveryProofFactor·proof_bound).
  bool ok = false;
  /// When not ok: the rule, its reduced margin and the margin its gain would need.
  std::string why;
  double max_norm_W = 0;              ///< max_i ‖W_i‖₂
  double max_norm_G = 0;              ///< max_i ‖G_i‖₂
  double min_margin_ratio = kInf;     ///< min_i margin_i / proof_bound_i
  std::vector<Mat> gains() const;     ///< the W_i
};

/// W_i (n × p, one per rule) with Q_i(P, γ|β², α) − He(W_i C) ⪯ −μ_i I, μ_i >= max(ε, min_margin)
/// and large enough for verify's proof (above). gamma_or_beta2 is γ for lipschitz, β² for
/// structured, ignored for nominal; alpha is the decay rate in the blocks. For Objective::Feasible
/// the scalar is the fixed one (1/β², β²) and min_margin the margin to reach (the reduced optimum's,
/// backed off). A rule whose reduced margin cannot carry the margin its gain needs ends the
/// recovery with ok = false and the reason (an outcome: back off further). Throws
/// std::invalid_argument for the cases build_reduced_formulation rejects, wrong sizes of P or A_i,
/// and non-finite values.
GainRecovery recover_reduced_gains(const TSModel& model, const DesignSettings& settings, const Mat& P,
                                   double gamma_or_beta2, double alpha, double min_margin = 0.0);

}  // namespace tsobs::synth
