#pragma once
// The barrier's steps on one internal problem (docs/design.md §4): the damped Newton step of
// the primal method with its line search; the primal–dual directions, gap measures and gap
// certificate; the step lengths to the boundary and the update. Barrier holds what they act on:
// the iterate, the current direction and the Newton matrix.

#include "iterate.hpp"
#include "newton_matrix.hpp"
#include "problem.hpp"
#include "tsobs/synth/backend.hpp"

#include <vector>

namespace tsobs::synth::barrier {

/// Estimate of the residual's effect rᵀ(x − x*) on the gap: max_j |r_j|·max(1, |x_j|).
double residual_term(const Vec& r, const Vec& x);

enum class StepOutcome { Centered, Stepped, Stalled, Singular };

/// What the primal–dual stopping rule reads of an iterate (objective units).
struct PdMeasures {
  double complementarity = 0.0;  ///< Σ_k tr(X_k Z_k) + Σ w·slack
  double dual_residual = 0.0;    ///< ‖r‖∞, r = c + Σ_k tr(F_k· X_k) − w_l + w_u
  double residual_term = 0.0;    ///< residual_term(r, x)
};

/// The blocks in the order of the step limits they set in the previous max_steps call, smallest
/// first, with those limits (+inf: did not limit).
struct BlockOrder {
  std::vector<int> order;
  std::vector<double> last;
  /// Sorts order by last (ascending, stable); sizes both for `blocks` on first use.
  void sort(std::size_t blocks);
};

/// The path-following state on one internal problem and the steps on it.
class Barrier {
 public:
  /// On ip, with the tuning of opt (a copy is kept).
  Barrier(const IProblem& ip, const BarrierOptions& opt);

  // ---- the point ----
  /// Sets the point; false when it is not strictly feasible.
  bool set_point(const Vec& x) { return pt_.set(x); }
  const Vec& x() const { return pt_.x(); }
  /// f_t at the point.
  double value(double t) const { return pt_.value(t); }
  /// PrimalIterate::feasible_without_s.
  bool feasible_without_s(double s) const { return pt_.feasible_without_s(s); }

  // ---- the Newton matrix ----
  /// Gradient (gradient()) and the barrier Hessian (into the Newton matrix) at the point.
  void derivatives(double t) { newton_.assemble_barrier(pt_, t, g_); }
  const Vec& gradient() const { return g_; }
  /// NewtonMatrix::factorize.
  bool factorize() { return newton_.factorize(); }
  Vec solve(const Vec& b) { return newton_.solve(b); }
  /// NewtonMatrix::damp_factor and undamp_factor.
  bool damp_factor() { return newton_.damp_factor(); }
  bool undamp_factor() { return newton_.undamp_factor(); }
  /// The direction of this iteration came from damp_factor's factor (diagnostics).
  bool damped() const { return newton_.damped(); }
  /// The last factorize() needed a multiple of I (a direction no block or bound sees).
  bool regularized() const { return newton_.regularized(); }
  /// Counts factorize() calls: tells whether the factor is still the one a caller made.
  long factor_generation() const { return newton_.generation(); }
  /// The Newton system's solver (tests: solve_pd_system).
  LinearSystem& system() { return newton_.system(); }
  /// Dense copy of the Newton matrix (tests).
  Mat dense_hessian() { return newton_.dense(); }

  // ---- the primal method ----
  /// One damped Newton step at parameter t.
  StepOutcome newton_step(double t, double& lambda2, double& step);

  // ---- the primal–dual method (HKM direction, Mehrotra predictor–corrector) ----
  /// Sets the dual blocks (internal order), w = 0 (tests: evaluate_pd_matrix).
  void set_dual(const std::vector<Mat>& X);
  /// X = μ0·Z⁻¹, w = μ0/slack: the central-path dual point for t = 1/μ0.
  void init_dual(double mu0);

  /// The first Newton matrix of a path without assembling it: right after init_dual(μ0)
  /// (X = μ0 Z⁻¹, w = μ0/slack) B is exactly μ0 times the barrier Hessian H at t = 0, and p is
  /// that barrier's gradient — both of which derivatives(0) + factorize() (initial_t) have just
  /// formed and factorised. So the factor of H is kept and pd_direction divides by μ0; this
  /// saves one assembly per phase. Call only when that factorisation
  /// succeeded unregularised and nothing has been factorised since (factor_generation).
  void reuse_barrier_matrix(double mu0);
  /// Assembles the primal–dual Newton matrix B and the barrier gradient p
  /// (NewtonMatrix::assemble_pd) and factorises B. False when it is not positive definite even
  /// regularised.
  bool pd_matrix();
  /// pd_matrix without the factorisation (tests: evaluate_pd_matrix).
  void assemble_pd_matrix() { newton_.assemble_pd(pt_, dual_, factors_, p_); }

  /// Direction for the target σμ: B dx = −c − σμ p (+ h, the Mehrotra second-order term from the
  /// affine direction when one is given), then dZ = −Σ dx F, and
  /// dX = σμ Z⁻¹ − X − sym(X dZ Z⁻¹) (− sym(dX_a dZ_a Z⁻¹)), dw likewise.
  bool pd_direction(double sigma_mu, const Direction* affine);
  /// The effect of the current direction's linear-system residual e = B dx − rhs on the gap
  /// estimate, residual_term(e, x): after a full step the dual residual changes by e (B dx = rhs
  /// is dual feasibility of the step). Costs one sparse product.
  double direction_residual_term();
  /// Exchanges the current direction with d (sized on first use): sets it aside — as the affine
  /// one the corrector reads, or to compare another direction with it — and puts it back.
  /// By exchanging storage, not copying: every caller computes a new direction next
  /// (pd_direction writes dx, dZ, dX and dw before it reads them) or exchanges this one back,
  /// so the current direction's storage needs no content in between, and a copy would be one
  /// more pass over all blocks' dX and dZ per call, through memory at large r.
  void exchange_direction(Direction& d);

  /// Largest steps keeping Z ≻ 0 (primal) and X ≻ 0, w > 0 (dual), each capped at `cap` (the
  /// callers never take more than a fraction τ of the step to the boundary, capped at 1, so they
  /// pass 1/τ, BarrierOptions::tau: beyond it the exact length does not matter).
  /// Why a cap: a block whose A + cap·D is positive definite (one Cholesky) cannot limit the step
  /// below cap (the α with A + αD ≻ 0 form an interval containing 0), so the eigenvalue problem
  /// of max_step is solved only for the few blocks that limit it (solved for every block, it
  /// dominates the iteration).
  void max_steps(double& ap, double& ad, double cap);
  /// Complementarity after steps (ap, ad) along the current direction.
  double complementarity_after(double ap, double ad) const;
  /// Largest step along the current dx that keeps every move within max_move·(1 + ‖x‖∞)
  /// (BarrierOptions::max_move). It only binds where the Newton matrix is singular (a line in
  /// the domain, e.g. the phase-1 direction λ = s of a block λI − A − sI), whose regularised
  /// direction has an arbitrary, huge length; any well-posed step is far shorter.
  double max_primal_move() const;
  /// Takes the steps; the primal one is halved if rounding makes a Cholesky fail.
  bool pd_update(double ap, double ad);

  // ---- gap measures ----
  /// Σ_k tr(X_k Z_k) + Σ w·slack (the duality gap when the dual residual is zero).
  double complementarity() const;
  /// r = c + Σ_k tr(F_k· X_k) − w_l + w_u.
  Vec dual_residual() const;
  /// The complementarity and the dual residual's two measures at the iterate.
  PdMeasures pd_measures() const;
  /// A gap certified by an exactly dual-feasible point: the residual r of (X, w) is removed by
  /// X' = X + X D X, D = Σ_i y_i F_i (w' likewise), with y from Σ_i y_i tr(F_j X F_i X) = −r_j —
  /// the smallest correction in the X-metric, one more sparse factorisation of the same
  /// pattern. If X' ≻ 0 and w' > 0, cᵀx − p* <= Σ tr(X' Z) + Σ w'·slack (+ the rounding-level
  /// residual of X' times ‖x‖∞). +inf when the correction leaves the cone. Leaves the Newton
  /// matrix overwritten (pd_matrix reassembles it).
  double certified_gap();
  /// The dual iterate with its residual removed as certified_gap does (the iterate itself is
  /// unchanged); false when the correction leaves the cone (then `out` is not a dual point).
  /// Leaves the Newton matrix overwritten.
  bool corrected_dual(DualIterate& out);
  /// The dual iterate (internal block order).
  const DualIterate& dual() const { return dual_; }
  /// Centrality (diagnostics): the extreme eigenvalues of L_kᵀ X_k L_k (Z_k = L_k L_kᵀ, the
  /// eigenvalues of X_k Z_k) over all blocks, divided by μ; also the worst block.
  void centrality(double mu, double& lo, double& hi, int& worst) const;

  /// Copies the primal–dual iterate into st, reusing st's storage (it is saved at most
  /// iterations), and back.
  void save(SavedIterate& st) const;
  void restore(const SavedIterate& st);

 private:
  /// dZ = −Σ dx F, dX and dw of pd_direction from the current dx; false when one of dX and dw
  /// is not finite (each block's dX is tested while it is still in cache, not in a pass of its
  /// own).
  bool direction_from_dx(double sigma_mu, const Direction* affine);
  /// Replaces the dual iterate by its correction X' = X + X D X (see certified_gap); false when
  /// a matrix or factorisation fails or the correction leaves the cone.
  bool correct_dual();
  /// Largest α with A + αD ≻ 0 given A = LLᵀ: 1/max(0, −λ_min(L⁻¹ D L⁻ᵀ)).
  static double max_step(const Eigen::LLT<Mat>& llt, const Mat& D);
  /// f(x + s·dx) − f(x), computed from differences (log det per block, log1p for bounds) so that
  /// the large t·cᵀx does not swamp the decrease; false when infeasible.
  bool trial(double t, double s, double& df);
  /// Damped Newton step along the current dx, then the update.
  StepOutcome line_search(double t, double lambda2, double& step);

  const IProblem& ip_;
  BarrierOptions opt_;
  NewtonMatrix newton_;
  PrimalIterate pt_;
  DualIterate dual_;
  std::vector<BlockFactors> factors_;  ///< per block, of the current primal–dual iteration
  Direction dir_;                      ///< the current search direction
  Vec g_;                              ///< gradient of f_t (derivatives)
  Vec p_;                              ///< barrier gradient of the primal–dual matrix
  Vec rhs_;                            ///< the right-hand side dir_.dx solved for
  Eigen::LLT<Mat> trial_llt_;          ///< scratch: trial points' blocks
  Eigen::LLT<Mat> xllt_;               ///< scratch: dual blocks
  BlockOrder primal_order_, dual_order_;  ///< max_steps
};

}  // namespace tsobs::synth::barrier
