#pragma once
// The function the barrier backend minimises (docs/design.md §4; Boyd & Vandenberghe 2004, ch. 11),
// exposed for tests and diagnostics. For an affine Problem and a parameter t >= 0,
//
//   f_t(x) = t cᵀx − Σ_k log det(−M_k(x) − εI) − Σ_j [log(x_j − l_j) + log(u_j − x_j)]
//
// (only finite bounds enter). With S_k = (−M_k(x) − εI)⁻¹ and F_kj = ∂M_k/∂x_j:
//   ∂f/∂x_j    = t c_j + Σ_k tr(S_k F_kj)             + bound terms
//   ∂²f/∂x_i∂x_j = Σ_k tr(S_k F_ki S_k F_kj)          + bound terms (diagonal)
// The Hessian returned is a dense copy of the sparse matrix the backend hands to CHOLMOD.

#include "tsobs/synth/lmi.hpp"

namespace tsobs::synth {

struct BarrierEvaluation {
  /// Every block has −M_k(x) − εI ≻ 0 (its Cholesky succeeds) and every finite bound is strict.
  /// When false the other fields are not computed.
  bool feasible = false;
  double value = kInf;  ///< f_t(x)
  Vec gradient;         ///< size num_vars
  Mat hessian;          ///< num_vars × num_vars, symmetric
};

/// Evaluates f_t at x with every variable free (a variable with lower == upper has no interior:
/// then feasible is false). Throws std::invalid_argument when x has the wrong size, t is negative
/// or not finite, or the problem has bilinear terms (the barrier backend is affine only).
BarrierEvaluation evaluate_barrier(const Problem& problem, const Vec& x, double t);

/// The primal–dual Newton matrix of the default algorithm, B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹)
/// with Z_k = −M_k(x) − εI (block terms only: bound multipliers zero), as the backend assembles
/// it for CHOLMOD (dense copy). X holds one symmetric matrix per block of the problem (blocks
/// without variables are ignored). Throws std::invalid_argument for wrong sizes, bilinear terms,
/// or an x that is not strictly inside every block and bound.
Mat evaluate_pd_matrix(const Problem& problem, const Vec& x, const std::vector<Mat>& X);

/// That Newton matrix B factorised and B·dx = rhs solved as the backend does it: CHOLMOD, with
/// a dense border (a few variables sharing a block with at least half of all the others, at
/// most a quarter of the variables) eliminated by its Schur complement.
struct PdSystemSolve {
  bool factorized = false;  ///< the factorisation met no zero pivot
  int border = 0;           ///< variables in the eliminated border (0: one factor of all of B)
  Vec unrefined;            ///< the factor's solve alone
  Vec solution;             ///< after the backend's iterative refinement against B
};
/// Throws std::invalid_argument as evaluate_pd_matrix does, and for an rhs of the wrong size.
PdSystemSolve solve_pd_system(const Problem& problem, const Vec& x, const std::vector<Mat>& X, const Vec& rhs);

}  // namespace tsobs::synth
