#pragma once
// The Newton matrix of the barrier (docs/design.md §4): its sparse pattern, the per-block
// kernels that form each block's dense contribution, the assembly into the linear system's values,
// and the factorisation with its regularisation and damping.
//
// Block k touches a subset of v_k variables (P touches every rule block, W_i only the blocks of
// rule i): its contribution is a dense v_k × v_k matrix on that subset, and the Newton matrix is
// the sparse union of these (an arrowhead: the shared P, γ are a dense border, the per-rule W_i
// diagonal blocks). The pattern is fixed, so it is analysed once per phase and factorised
// numerically at each Newton step. A block's contribution costs O(v_k·nnz(F)·n_k) to form
// G_kj = Z_k⁻¹ F_kj (and X_k F_kj) and 2 v_k² n_k² for [tr(G_ki G_kj)] (one GEMM) — never the
// O(v_k² n_k³) of forming Z⁻¹F_iZ⁻¹ — so the cost of a Newton step is linear in the number of
// rules.

#include "iterate.hpp"
#include "linear_system.hpp"
#include "problem.hpp"
#include "tsobs/synth/backend.hpp"

#include <vector>

namespace tsobs::synth::barrier {

class NewtonMatrix {
 public:
  /// The pattern of ip's blocks; damping, refinement and border as `opt` says.
  NewtonMatrix(const IProblem& ip, const BarrierOptions& opt);

  /// The barrier Hessian ∇²f_t at the point (t enters only the gradient) and the gradient g of
  /// f_t (tsobs/synth/barrier.hpp).
  void assemble_barrier(const PrimalIterate& pt, double t, Vec& g);
  /// B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹) + Σ w/slack (the barrier Hessian's pattern, X in place of
  /// Z⁻¹/t) and the barrier gradient p_j = Σ_k tr(Z_k⁻¹ F_kj) + bound terms; forms every
  /// block's factors (prepare_factors) on the way.
  void assemble_pd(const PrimalIterate& pt, const DualIterate& dual, std::vector<BlockFactors>& factors, Vec& p);
  /// [tr(F_i X F_j X)] + diag(w_l² + w_u²): the metric of the exact dual correction.
  void assemble_dual_metric(const DualIterate& dual);

  /// Factorises the matrix, adding a growing multiple of I when it is singular (a direction the
  /// blocks do not see, e.g. an unbounded variable). False if that fails too.
  bool factorize();
  /// Refactorises the assembled (primal–dual) matrix with δ = damping·max_j B_jj added to its
  /// diagonal (BarrierOptions::damping), for the factor only: solve() still refines against the
  /// matrix as assembled (with any multiple of I an earlier factorize() had to add). Directions of
  /// B with curvature far below δ are those it cannot resolve; the damped factor leaves them nearly
  /// unmoved, and solve()'s refinement steps recover the directions with curvature well above δ
  /// (one with curvature λ keeps a relative error of about (δ/(λ + δ))³ after two). Keeps the scale
  /// and the regularized() flag. False when even the damped matrix cannot be factorised.
  bool damp_factor();
  /// Back from damp_factor to the factor of the matrix as assembled (same scale, same flags).
  bool undamp_factor() { return refactor(); }
  /// Declares the current factor to be of B / scale (a reused barrier Hessian, see
  /// Barrier::reuse_barrier_matrix); until the next factorize().
  void set_scale(double scale) { state_.scale = scale; }
  /// The factorised matrix is B / scale().
  double scale() const { return state_.scale; }
  /// The factor's solve, refined against the assembled matrix (refinement.hpp).
  Vec solve(const Vec& b);
  /// The assembled matrix times x.
  Vec multiply(const Vec& x) { return sys_.multiply(x); }

  /// The current factor is damp_factor's.
  bool damped() const { return state_.damped; }
  /// The last factorize() needed a multiple of I (a direction no block or bound sees).
  bool regularized() const { return state_.regularized; }
  /// Counts factorize() calls: tells whether the factor is still the one a caller made.
  long generation() const { return state_.generation; }

  /// Dense copy of the matrix (tests).
  Mat dense();
  /// The linear system (tests: solve_pd_system).
  LinearSystem& system() { return sys_; }

 private:
  /// factorize() of the values as they are, keeping the scale and the regularized() flag.
  bool refactor();
  /// h's lower triangle added at the block's positions in the values.
  void add_lower(std::size_t k, int count);

  /// Barrier kernel of block b (all its variables): traces tr(i) = tr(S F_i) and
  /// h = [tr(S F_i S F_j)], S = Z⁻¹ from llt, from G_i = S F_i (O(nnz(F_i)·n) each) and one GEMM
  /// (2·count²·n² flops): H_ij = Σ_pq G_i(p,q) G_j(q,p) = vec(G_i)ᵀ vec(G_jᵀ).
  void block_kernel(const IBlock& b, const Eigen::LLT<Mat>& llt, int count);
  /// Product-form primal–dual kernel of block b: traces tr(i) = tr(R F_i) and
  /// h = [tr(F_i L F_j R)] = [vec(L F_i)ᵀ vec((R F_j)ᵀ)], one GEMM as in block_kernel
  /// (L = X, R = Z⁻¹ for the Newton matrix; L = R = X for the dual correction).
  void pd_kernel(const IBlock& b, int count, const Mat& left, const Mat& right);
  /// Gram form of the primal–dual kernel for the Newton matrix: with Z = L Lᵀ and X = R Rᵀ
  /// (f.Li = L⁻¹, f.R = R), tr(F_i X F_j Z⁻¹) = ⟨H_i, H_j⟩ for H_i = L⁻¹ F_i R, so h = HᵀH (half
  /// a GEMM) and tr(i) = tr(F_i Z⁻¹). Why not pd_kernel's [vec(X F_i)ᵀ vec(F_j Z⁻¹)]: near the
  /// optimum Z⁻¹ has entries ~1/μ, and that product sums terms of that size to get the O(1) part
  /// of B — absolute error u/μ, the same order as B's small eigenvalues. As a Gram matrix B is
  /// formed from factors whose rounding is relative to |L⁻¹||F_i||R|, positive semidefinite up to
  /// the rounding of one product: fewer iterations, and no stalls at large r, for the same optima.
  /// Barrier::pd_direction forms X dZ Z⁻¹ from the same factors.
  void gram_kernel(const IBlock& b, int count, const BlockFactors& f);

  /// The kernels' scratch and output.
  struct Kernels {
    // Eigen's alignment (not malloc's 16 bytes): the kernels map these buffers as matrices, and
    // Eigen's vectorised products and reductions split their loops at the first aligned element,
    // so with malloc's alignment the rounding, and with it the iterates, would depend on where
    // the heap happens to put them.
    std::vector<double, Eigen::aligned_allocator<double>> g_buf;
    std::vector<double, Eigen::aligned_allocator<double>> gt_buf;
    Mat S;                        ///< block_kernel: Z⁻¹
    Vec u, v;                     ///< gram_kernel scratch
    std::vector<int> dense_vars;  ///< gram_kernel: the variables without a low-rank form
    Mat h;                        ///< the block's contribution (lower triangle at least)
    Vec tr;                       ///< the block's gradient terms
  };
  struct FactorState {
    bool regularized = false;
    bool damped = false;
    long generation = 0;
    double scale = 1.0;  ///< the factorised matrix is B / scale
  };

  const IProblem& ip_;
  double damping_;        ///< BarrierOptions::damping
  int refinement_steps_;  ///< BarrierOptions::refinement_steps
  LinearSystem sys_;
  std::vector<std::vector<int>> hpos_;  ///< per block: the values' positions of its pairs
  std::vector<int> diag_pos_;           ///< per variable: its diagonal entry's position
  Kernels k_;
  FactorState state_;
  Eigen::LLT<Mat> xllt_;  ///< prepare_factors scratch
};

}  // namespace tsobs::synth::barrier
