#pragma once
// The path-following workspace on one internal problem (docs/design.md §4): the iterate, its
// dual, the search directions and the Newton system. Its member functions are defined by
// concept: newton_matrix.cpp (assembly, kernels, factorisation), iterate.cpp (the point and its
// blocks, the dual iterate), step.cpp (directions, gap, step lengths, line search).

#include "linear_system.hpp"
#include "problem.hpp"
#include "refinement.hpp"
#include "tuning.hpp"

#include <span>
#include <vector>

namespace tsobs::synth::barrier {

/// Estimate of the residual's effect rᵀ(x − x*) on the gap: max_j |r_j|·max(1, |x_j|).
double residual_term(const Vec& r, const Vec& x);

enum class StepOutcome { Centered, Stepped, Stalled, Singular };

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

/// Workspace of the path-following method on one internal problem.
class Barrier {
 public:
  explicit Barrier(const IProblem& ip);

  /// Sets the point; false when it is not strictly feasible.
  bool set_point(const Vec& x);
  const Vec& x() const { return x_; }

  double value(double t) const;

  /// Gradient (gradient()) and the Newton matrix (into the CHOLMOD values) at the current point.
  void derivatives(double t);
  const Vec& gradient() const { return g_; }

  /// The Newton system's solver (tests: solve_pd_system).
  LinearSystem& system() { return sys_; }
  /// Dense copy of the Newton matrix (tests).
  Mat dense_hessian();

  /// Factorises the Newton matrix, adding a growing multiple of I when it is singular (a
  /// direction the blocks do not see, e.g. an unbounded variable). False if that fails too.
  bool factorize();
  Vec solve(const Vec& b) { return refined_solve(sys_, b); }
  /// Refactorises the assembled (primal–dual) Newton matrix with δ = kDamping·max_j B_jj added to
  /// its diagonal, for the factor only: solve() still refines against the matrix as assembled
  /// (with any multiple of I an earlier factorize() had to add). Directions of B with curvature
  /// far below δ are those it cannot resolve (see kDamping); the damped factor leaves them nearly
  /// unmoved, and solve()'s two refinement steps recover the directions with curvature well above
  /// δ (one with curvature λ keeps a relative error of about (δ/(λ + δ))³). Keeps the scale of a
  /// reused barrier matrix and the regularized() flag. False when even the damped matrix cannot be
  /// factorised.
  bool damp_factor();
  /// The effect of the current direction's linear-system residual e = B dx − rhs on the gap
  /// estimate, residual_term(e, x): after a full step the dual residual changes by e (B dx = rhs
  /// is dual feasibility of the step). Costs one sparse product.
  double direction_residual_term();
  /// Back from damp_factor to the factor of the matrix as assembled (same scale, same flags).
  bool undamp_factor() { return refactor(); }
  /// factorize() of the values as they are, keeping the scale of a reused barrier matrix and the
  /// regularized() flag (damp_factor, undamp_factor).
  bool refactor();
  /// The direction of this iteration came from damp_factor's factor (diagnostics).
  bool damped() const { return damped_; }
  /// The last factorize() needed a multiple of I (a direction no block or bound sees).
  bool regularized() const { return regularized_; }
  /// Counts factorize() calls: tells whether the factor is still the one a caller made.
  long factor_generation() const { return factor_generation_; }

  /// One damped Newton step at parameter t.
  StepOutcome newton_step(double t, double& lambda2, double& step);

  // ---- primal-dual (HKM direction, Mehrotra predictor–corrector) ----
  // Dual variables X_k ≻ 0 per block and w ≥ 0 per finite bound, with the Lagrangian
  // L = cᵀx − Σ_k tr(X_k Z_k(x)) − Σ w_l (x − l) − Σ w_u (u − x). Dual feasibility:
  // r_j = c_j + Σ_k tr(F_kj X_k) − w_l,j + w_u,j = 0; the gap cᵀx − d(X) = Σ tr(X Z) + Σ w z.

  /// Phase 1 (blocks Z_k(x) + sI, s > 0 the value of its last variable): whether x is strictly
  /// feasible without s and not next to the boundary: every Z_k(x) = (Z_k + sI) − sI ≻ s·I, so
  /// λ_min(Z_k(x)) >= λ_min(Z_k + sI)/2 — phase 2 then starts at least half as far inside as
  /// phase 1 was (a Z_k(x) ≻ 0 barely would give X = μ0 Z⁻¹ entries ~1/λ_min). One Cholesky per
  /// block, of Z_k + sI − (2s + δ)I, δ = 1e-9·max(1, max diag) for the rounding of re-forming
  /// Z_k(x) in phase 2.
  bool feasible_without_s(double s);

  /// Sets the dual blocks (internal order), w = 0 (tests: evaluate_pd_matrix).
  void set_dual(const std::vector<Mat>& X);

  /// X = μ0·Z⁻¹, w = μ0/slack: the central-path dual point for t = 1/μ0.
  void init_dual(double mu0);

  /// Σ_k tr(X_k Z_k) + Σ w·slack (the duality gap when the dual residual is zero).
  double complementarity() const;

  Vec dual_residual() const;

  /// The per-block factors of an iteration: L⁻¹ for Z = L Lᵀ (w.llt), Z⁻¹ = L⁻ᵀ L⁻¹ from it, and
  /// the Cholesky factor R of X for the Gram kernel (w.gram false when X has lost definiteness to
  /// rounding: the product form is used for that block).
  void prepare_block(std::size_t k);

  /// The first Newton matrix of a path without assembling it: right after init_dual(μ0)
  /// (X = μ0 Z⁻¹, w = μ0/slack) B is exactly μ0 times the barrier Hessian H at t = 0, and p is
  /// that barrier's gradient — both of which derivatives(0) + factorize() (initial_t) have just
  /// formed and factorised. So the factor of H is kept and pd_direction divides by μ0; this
  /// saves one assembly per phase (2 of ~23 on the FJRM row). Call only when that factorisation
  /// succeeded unregularised and nothing has been factorised since (factor_generation).
  void reuse_barrier_matrix(double mu0);

  /// Assembles B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹) + Σ w/slack (sparse, same pattern as the
  /// barrier Hessian: X replaces Z⁻¹/t) and the barrier gradient p_j = Σ_k tr(Z_k⁻¹ F_kj) + bound
  /// terms; factorises B. False when it is not positive definite even regularised.
  bool pd_matrix();

  /// pd_matrix without the factorisation (tests: evaluate_pd_matrix).
  void assemble_pd_matrix();

  /// Direction for the target σμ: B dx = −c − σμ p (+ h, the Mehrotra second-order term from the
  /// affine direction when one is given), then dZ = −Σ dx F, and
  /// dX = σμ Z⁻¹ − X − sym(X dZ Z⁻¹) (− sym(dX_a dZ_a Z⁻¹)), dw likewise.
  bool pd_direction(double sigma_mu, const Direction* affine);

  /// dZ = −Σ dx F, dX and dw of pd_direction from the current dx; false when one of dX and dw
  /// is not finite (each block's dX is tested while it is still in cache, not in a pass of its
  /// own).
  bool direction_from_dx(double sigma_mu, const Direction* affine);

  /// The primal–dual iterate, to return to the best one when the run stalls.
  struct PdState {
    Vec x;
    std::vector<Mat> X;
    Vec wl, wu;
  };
  /// Copies the iterate into st, reusing st's storage (it is saved at most iterations).
  void save_pd_state(PdState& st) const;
  void pd_restore(const PdState& st);

  /// A gap certified by an exactly dual-feasible point: the residual r of (X, w) is removed by
  /// X' = X + X D X, D = Σ_i y_i F_i (w' likewise), with y from Σ_i y_i tr(F_j X F_i X) = −r_j —
  /// the smallest correction in the X-metric, one more sparse factorisation of the same
  /// pattern. If X' ≻ 0 and w' > 0, cᵀx − p* <= Σ tr(X' Z) + Σ w'·slack (+ the rounding-level
  /// residual of X' times ‖x‖∞). +inf when the correction leaves the cone. Leaves the Newton
  /// matrix overwritten (pd_matrix reassembles it).
  double certified_gap();

  /// Centrality (diagnostics): the extreme eigenvalues of L_kᵀ X_k L_k (Z_k = L_k L_kᵀ, the
  /// eigenvalues of X_k Z_k) over all blocks, divided by μ; also the worst block.
  void centrality(double mu, double& lo, double& hi, int& worst) const;

  /// Exchanges the current direction with d (sized on first use): sets it aside — as the affine
  /// one the corrector reads, or to compare another direction with it — and puts it back.
  /// By exchanging storage, not copying: every caller computes a new direction next
  /// (pd_direction writes dx, dZ, dX and dw before it reads them) or exchanges this one back,
  /// so the current direction's storage needs no content in between. At r = 2048 a copy was
  /// one more pass over all blocks' dX and dZ per call, through memory.
  void exchange_direction(Direction& d);

  /// Largest steps keeping Z ≻ 0 (primal) and X ≻ 0, w > 0 (dual), each capped at `cap` (the
  /// callers never take more than a fraction kTau of the step to the boundary, capped at 1, so
  /// they pass 1/kTau: beyond it the exact length does not matter).
  /// Why a cap: a block whose A + cap·D is positive definite (one Cholesky) cannot limit the step
  /// below cap (the α with A + αD ≻ 0 form an interval containing 0), so the eigenvalue problem
  /// of max_step is solved only for the few blocks that limit it — it took a quarter of all
  /// instructions when solved for every block.
  void max_steps(double& ap, double& ad, double cap);

  /// Complementarity after steps (ap, ad) along the current direction.
  double complementarity_after(double ap, double ad) const;

  /// Primal step cap of kMaxMove (see there).
  double max_primal_move() const { return max_move(all_vars_); }

  /// Takes the steps; the primal one is halved if rounding makes a Cholesky fail.
  bool pd_update(double ap, double ad);

 private:
  struct BlockWork {
    Mat Z;                ///< lower triangle
    Eigen::LLT<Mat> llt;
    double logdet = 0.0;
    std::vector<int> hpos;
    // primal–dual only
    Mat S;                ///< Z⁻¹
    Mat X;
    Mat T;
    Mat C;                ///< corrector term dX_a dZ_a Z⁻¹ of the current iteration
    Mat C2;               ///< scratch of the Gram-form X dZ Z⁻¹
    Mat R;                ///< Cholesky factor of X (pd_matrix)
    Mat Rt;               ///< Rᵀ (its columns are R's rows, contiguous)
    Mat Li;               ///< L⁻¹ for Z = L Lᵀ (pd_matrix)
    bool gram = false;    ///< the Newton matrix was formed by gram_kernel
  };

  /// Largest step along dir_.dx that keeps every move within kMaxMove·(1 + ‖x‖∞).
  double max_move(const std::vector<int>& vars) const;

  /// tr(A Z) for symmetric A (full) and symmetric Z given by its lower triangle.
  static double trace_lower(const Mat& A, const Mat& Zlower) {
    const Eigen::Index n = A.rows();
    double d = 0.0, off = 0.0;
    for (Eigen::Index c = 0; c < n; ++c) {
      d += A(c, c) * Zlower(c, c);
      for (Eigen::Index r = c + 1; r < n; ++r) off += A(r, c) * Zlower(r, c);
    }
    return d + 2.0 * off;
  }

  /// tr(F T) for F given by its lower entries (symmetric) and any square T.
  static double trace_product(std::span<const Entry> F, const Mat& T) {
    double s = 0.0;
    for (const Entry& e : F) s += e.value * (e.row == e.col ? T(e.row, e.row) : T(e.row, e.col) + T(e.col, e.row));
    return s;
  }

  /// Largest α with A + αD ≻ 0 given A = LLᵀ: 1/max(0, −λ_min(L⁻¹ D L⁻ᵀ)).
  static double max_step(const Eigen::LLT<Mat>& llt, const Mat& D);

  /// order = the block indices sorted by last (ascending, stable); sizes them on first use.
  void order_by_last_step(std::vector<int>& order, std::vector<double>& last) const;

  /// PD kernel of block k (all its variables): traces tr_(i) = tr(R F_i) and
  /// h_ = [tr(F_i L F_j R)] = [vec(L F_i)ᵀ vec((R F_j)ᵀ)], one GEMM as in block_kernel
  /// (L = X, R = Z⁻¹ for the Newton matrix; L = R = X for the dual correction).
  void pd_kernel(std::size_t k, int count, const Mat& left, const Mat& right);


  /// Gram form of the PD kernel for the Newton matrix: with Z = L Lᵀ and X = R Rᵀ (w.Li = L⁻¹,
  /// w.R = R), tr(F_i X F_j Z⁻¹) = ⟨H_i, H_j⟩ for H_i = L⁻¹ F_i R, so h_ = HᵀH (half a GEMM)
  /// and tr_(i) = tr(F_i Z⁻¹). Why not pd_kernel's [vec(X F_i)ᵀ vec(F_j Z⁻¹)]: near the optimum
  /// Z⁻¹ has entries ~1/μ, and that product sums terms of that size to get the O(1) part of B —
  /// absolute error u/μ, the same order as B's small eigenvalues. As a Gram matrix B is formed
  /// from factors whose rounding is relative to |L⁻¹||F_i||R|, positive semidefinite up to the
  /// rounding of one product. Measured on the benchmark's lipschitz family (f8601ad → 5a18561):
  /// r = 128 / 256 / 512 / 4096 took 29 / 66 / 38 / 67 iterations with the product form and
  /// 25 / 29 / 29 / 54 with this one; r = 1024 and 2048 went from stalls ("feasible" at 69 and 82)
  /// to optimal at 61 and 45; same optima. pd_direction forms X dZ Z⁻¹ from the same factors.
  void gram_kernel(std::size_t k, int count, const BlockWork& w);

  bool refresh_block(std::size_t k);

  void bound_terms(int j, double& g, double& h) const;

  /// For the block's local variables cols[0..count): traces tr_(i) = tr(S F_i) and
  /// h_ = [tr(S F_i S F_j)], from G_i = S F_i (O(nnz(F_i)·n) each) and one GEMM
  /// (2·count²·n² flops): H_ij = Σ_pq G_i(p,q) G_j(q,p) = vec(G_i)ᵀ vec(G_jᵀ).
  void block_kernel(std::size_t k, const int* cols, int count);

  /// f(x + s·dx) − f(x) over the given variables and blocks (dir_.dx is zero elsewhere), computed
  /// from differences (log det per block, log1p for bounds) so that the large t·cᵀx does not
  /// swamp the decrease; false when infeasible.
  bool trial(double t, double s, const std::vector<int>& vars, const std::vector<int>& blocks, double& df);

  /// Damped Newton step along dir_.dx (restricted to vars / blocks), then the update.
  StepOutcome line_search(double t, double lambda2, const std::vector<int>& vars,
                          const std::vector<int>& blocks, double& step);

  const IProblem& ip_;
  LinearSystem sys_;
  std::vector<BlockWork> work_;
  // Eigen's alignment (not malloc's 16 bytes): the kernels map these buffers as matrices, and
  // Eigen's vectorised products and reductions split their loops at the first aligned element,
  // so with malloc's alignment the rounding, and with it the iterates, depended on where the heap
  // happened to put them (measured: an unrelated change of allocations moved the gap estimate
  // of the FJRM row in its 4th digit at the end of the path).
  std::vector<double, Eigen::aligned_allocator<double>> g_buf_;
  std::vector<double, Eigen::aligned_allocator<double>> gt_buf_;
  std::vector<int> diag_pos_;
  std::vector<int> identity_cols_;
  std::vector<int> all_vars_;
  std::vector<int> all_blocks_;
  Eigen::LLT<Mat> trial_llt_;
  Mat S_;
  Vec u_, v_;                    ///< gram_kernel scratch
  std::vector<int> dense_vars_;  ///< gram_kernel: the variables without a low-rank form
  Mat h_;
  Vec tr_;
  Vec x_;
  Vec g_;
  Direction dir_;  ///< the current search direction
  Vec rhs_;  ///< the right-hand side dir_.dx solved for (direction_residual_term)
  bool regularized_ = false;
  bool damped_ = false;
  long factor_generation_ = 0;
  double matrix_scale_ = 1.0;  ///< the factorised matrix is B / matrix_scale_ (reuse_barrier_matrix)
  Vec p_;
  Vec wl_, wu_;
  Eigen::LLT<Mat> xllt_;
  std::vector<int> primal_order_, dual_order_;   ///< max_steps: block order
  std::vector<double> primal_last_, dual_last_;  ///< max_steps: last step limit per block
};

}  // namespace tsobs::synth::barrier
