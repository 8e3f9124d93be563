#pragma once
// The barrier's iterate (docs/design.md §4): the primal point with its factorised blocks, the
// dual iterate, the per-block factors a primal–dual iteration forms from the two, and a search
// direction.
//
// Dual variables are X_k ≻ 0 per block and w ≥ 0 per finite bound, with the Lagrangian
// L = cᵀx − Σ_k tr(X_k Z_k(x)) − Σ w_l (x − l) − Σ w_u (u − x). Dual feasibility:
// r_j = c_j + Σ_k tr(F_kj X_k) − w_l,j + w_u,j = 0; the gap cᵀx − d(X) = Σ tr(X Z) + Σ w z.

#include "problem.hpp"

#include <cstddef>
#include <vector>

namespace tsobs::synth::barrier {

/// One block at the primal point: Z(x) = Z0 − Σ_a x_a F_a (lower triangle), its Cholesky factor
/// and log det Z.
struct BlockPoint {
  Mat Z;
  Eigen::LLT<Mat> llt;
  double logdet = 0.0;
};

/// The primal iterate x with every block's Z(x) factorised: strictly feasible after a
/// successful set() or refresh of every block.
class PrimalIterate {
 public:
  explicit PrimalIterate(const IProblem& ip) : ip_(ip), blocks_(ip.blocks.size()) {}

  /// Sets the point; false when it is not strictly inside every bound and block.
  bool set(const Vec& x);
  const Vec& x() const { return x_; }
  /// The point, for a step to move it; refresh_block every block it changes.
  Vec& x() { return x_; }
  /// Re-forms and factorises block k at x; false when Z_k(x) is not positive definite.
  bool refresh_block(std::size_t k);
  const BlockPoint& block(std::size_t k) const { return blocks_[k]; }

  /// f_t(x) of tsobs/synth/barrier.hpp (blocks without variables left out).
  double value(double t) const;
  /// Adds the finite bounds' barrier terms of variable j to its gradient g and Hessian h.
  void bound_terms(int j, double& g, double& h) const;

  /// Phase 1 (blocks Z_k(x) + sI, s > 0 the value of its last variable): whether x is strictly
  /// feasible without s and not next to the boundary: every Z_k(x) = (Z_k + sI) − sI ≻ s·I, so
  /// λ_min(Z_k(x)) >= λ_min(Z_k + sI)/2 — phase 2 then starts at least half as far inside as
  /// phase 1 was (a Z_k(x) ≻ 0 barely would give X = μ0 Z⁻¹ entries ~1/λ_min). One Cholesky per
  /// block, of Z_k + sI − (2s + δ)I, δ = 1e-9·max(1, max diag) for the rounding of re-forming
  /// Z_k(x) in phase 2.
  bool feasible_without_s(double s) const;

 private:
  const IProblem& ip_;
  Vec x_;
  std::vector<BlockPoint> blocks_;
};

/// The dual iterate: X_k per block (internal order), w_l and w_u per variable (zero where the
/// bound is infinite).
struct DualIterate {
  std::vector<Mat> X;
  Vec wl, wu;
};

/// The factors of one block in a primal–dual iteration, formed with its Newton matrix, and the
/// block's scratch.
struct BlockFactors {
  Mat S;              ///< Z⁻¹
  Mat Li;             ///< L⁻¹ for Z = L Lᵀ
  Mat R;              ///< Cholesky factor of X (when gram)
  Mat Rt;             ///< Rᵀ (its columns are R's rows, contiguous)
  bool gram = false;  ///< X = R Rᵀ exists: the Newton matrix was formed by the Gram kernel
  Mat C;              ///< corrector term dX_a dZ_a Z⁻¹ of the current iteration
  Mat T;              ///< scratch
  Mat C2;             ///< scratch of the Gram-form X dZ Z⁻¹
};

/// The per-block factors of an iteration: L⁻¹ for Z = L Lᵀ (from the block's factor), Z⁻¹ =
/// L⁻ᵀ L⁻¹ from it, and the Cholesky factor R of X for the Gram kernel (gram false when X has lost
/// definiteness to rounding: the product form is used for that block). `scratch` holds X's
/// factorisation.
void prepare_factors(const BlockPoint& p, const Mat& X, BlockFactors& f, Eigen::LLT<Mat>& scratch);

/// A search direction: dx and the bound multipliers' dw_l, dw_u, and per block dZ = −Σ dx F
/// (primal: lower triangle; primal–dual: full) and the dual block's dX (primal–dual only).
struct Direction {
  Vec dx, dwl, dwu;
  std::vector<Mat> dX, dZ;
  void swap(Direction& o) noexcept {
    dx.swap(o.dx);
    dwl.swap(o.dwl);
    dwu.swap(o.dwu);
    dX.swap(o.dX);
    dZ.swap(o.dZ);
  }
};

/// A copy of the primal–dual iterate, to return to the best one when the run stalls.
struct SavedIterate {
  Vec x;
  DualIterate dual;
};

}  // namespace tsobs::synth::barrier
