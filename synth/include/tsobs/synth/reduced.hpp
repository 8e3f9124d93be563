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
// The gains are then recovered rule by rule with P fixed, by Finsler's explicit choice
// W_i = (σ_i/2) Cᵀ: He(W_i C) = σ_i CᵀC, so the full block is Q_i − σ_i VᵀV, negative definite
// with margin ε for every σ_i above the smallest generalised eigenvalue computed in reduced.cpp,
// then refined to the least-norm gain by a small per-rule LMI problem. Near the reduced optimum
// (a rule block at its margin) the gain grows without bound: the full problem's optimum with
// unbounded gains is then an infimum, approached as W → ∞.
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

/// W_i (n × p, one per rule) with Q_i(P, γ|β², α) − He(W_i C) ⪯ −εI (ε = settings.epsilon).
/// First Finsler's W_i = (σ_i/2)Cᵀ with the smallest σ_i >= 0 that gives the margin (plus a
/// relative 1e-3 so that rounding does not put the block back on its boundary); then, because
/// that direction can need a far larger gain than necessary, the gain of least norm,
/// min ‖W_i‖ s.t. the block holds — a small LMI problem per rule solved by the barrier backend
/// from W = 0, or from the Finsler gain if that fails (kept only if the block holds).
/// gamma_or_beta2 is γ for lipschitz, β² for structured, ignored for nominal; alpha is the decay rate in the blocks. At the reduced
/// optimum itself a block sits on its margin and the gain is unbounded: back the scalar off
/// (γ(1 + δ), β²(1 − δ)) to get a finite gain, growing like 1/δ.
/// For Objective::Feasible the gains target the margin ε itself, not the optimised t.
/// Throws std::invalid_argument for the cases build_reduced_formulation rejects, wrong sizes
/// of P, non-finite values, and when (P, γ|β²) violates a reduced rule block (no W_i exists;
/// the message names the rule and its λ_max).
std::vector<Mat> recover_reduced_gains(const TSModel& model, const DesignSettings& settings, const Mat& P,
                                       double gamma_or_beta2, double alpha);

}  // namespace tsobs::synth
