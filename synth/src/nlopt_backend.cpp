// The NLopt backend (docs/design.md §4 "nlopt"): a formulation different from Ipopt's Cholesky slack,
// kept as a cross-check. Each block becomes one scalar inequality on its largest eigenvalue,
//
//   minimise cᵀx   subject to   g_k(x) = λ_max(M_k(x)) + ε <= 0   (k = 1 … K),   lo <= x <= hi,
//
// handed to NLopt as a single vector-valued constraint (mconstraint: one call evaluates every
// block, the expensive part, once per point). Where λ_max is simple its gradient is
//
//   ∂λ_max/∂x_j = v_kᵀ (∂M_k/∂x_j) v_k,   ∂M_k/∂x_j = F_kj + Σ_b x_b F_kjb + Σ_a x_a F_kaj
//
// (v_k the unit top eigenvector; the bilinear term x_a x_b F contributes x_b F to ∂/∂x_a and x_a F
// to ∂/∂x_b). At a repeated top eigenvalue λ_max is not differentiable and v_kᵀ F v_k is only one
// element of the subdifferential. LMI optima usually sit exactly there (a block is active in
// several directions at once), and that is the weakness of this formulation: NLopt's methods
// assume smooth constraints. Plain SLSQP approaches such an optimum from the infeasible side and
// stalls short of it; MMA and CCSAQ keep their iterates feasible and stall above it (docs/design.md
// §4). Measured with the plain formulation (lipschitz min γ, SDP optimum by CSDP): SLSQP stopped
// 0.23 % / 1.3 % / 1.6 % above the optimum on the FJRM (2, 16 rules) and a random 16-rule model.
// It is accepted — the backend is a cross-check, not the fast path — and mitigated:
//
// 0. Smoothing continuation. Phase 2 first runs rounds with the smooth spectral function
//      f_μ(M) = λ_max + μ log Σ_i exp((λ_i − λ_max)/μ) >= λ_max
//    in place of λ_max (gradient ⟨Σ_i w_i v_i v_iᵀ, ∂M/∂x_j⟩, w = softmax(λ/μ)), μ from
//    kMuStart·(largest eigenvalue spread of a block) down by 10 per round to 1e-2·ε, then exact
//    rounds. f_μ >= λ_max, so every point feasible for a smoothed round is feasible. This took
//    the gaps above to 0.015 % / 0.35 % / 0.39 % (see kMuStart for the full table).
// 1. Phase 1. When the start violates a block, first solve  min s  s.t.  g_k(x) <= s  from
//    (x0, s0 = max_k g_k(x0)), stopping as soon as every g_k <= 0 (checked in the constraint
//    callback on the true block values: NLopt's stopval would be tested only at points SLSQP
//    deems feasible for the (x, s) problem, and it walks with s ahead of the blocks). Phase 1
//    always uses SLSQP, whatever the algorithm: it only has to reach the feasible set, which SLSQP
//    does from infeasible points, while MMA and CCSAQ stalled there (FJRM lipschitz, 2 rules:
//    max g_k still +0.04 after 1000 evaluations). If phase 1 converges with max g_k > 0 the
//    status is Infeasible — a local statement; verify/'s dual certificate is the proof.
// 2. Acceptance. A point is accepted when every g_k <= δ, i.e. λ_max <= −ε + δ, with δ = ε/100
//    (or tolerance·scale when ε = 0): strictly negative blocks whatever the solver's accuracy, and
//    an objective that undercuts the margin-ε optimum by at most δ·(multipliers) — with δ = ε/2
//    that undercut was 1.5e-6 on a problem of the shared set, above its 1e-6 tolerance.
//    NLopt is given g_k + τ <= 0 (τ of measure 4, initially 0) with tolerance δ + τ, so that the
//    optimum is the one of margin ε (not moved by δ) and NLopt's own best-point bookkeeping
//    keeps every point this backend accepts.
// 3. Restoration. SLSQP's iterates end slightly infeasible (FJRM: max g_k ≈ 5e-5 at the end), and
//    NLopt then returns the best point it counted as feasible, often the start. The backend keeps
//    the last ten gradient points and projects the least violated one back onto the blocks by
//    Polyak steps on the worst row, x ← x − (g_k + η)/‖∇g_k‖² ∇g_k (η = the initial violation,
//    aiming below 0 so the steps do not crawl along a corner), which for these convex
//    constraints moves it by about violation/‖∇g‖ — a negligible change of the objective.
// 4. Tightening. When that projection fails, the next round tightens the blocks NLopt sees by
//    τ = 2·(that violation) and starts from that iterate, so its iterates end inside the blocks.
// 5. Restarts. A stop on ftol/xtol at a nonsmooth point is often a stall. After the smoothed
//    rounds the backend restarts
//    the algorithm from the best feasible point (fresh BFGS model or MMA asymptotes) until a round
//    improves the objective by less than tolerance·max(1, |f|) (status Optimal), the evaluation or
//    time budget is spent (IterationLimit / TimeLimit, with the best feasible point), or NLopt
//    reports a failure (Feasible if the best point is feasible, else NumericalError).
//
// Unboundedness. NLopt has no notion of it: an unbounded LP-like problem just walks off. The
// backend stops (stopval) when cᵀx < −1e12·scale, and (forced stop) when ‖x‖∞ exceeds 1e12·scale,
// with scale = max(1, ‖c‖∞, ‖x_start‖∞, |cᵀx_start|); either is reported as Unbounded, never as a
// huge "optimum".
//
// So "Optimal" from this backend means "NLopt converged and a restart gained nothing", which at a
// nonsmooth optimum is a stall test, not a proof: compare objectives with another backend.
//
// Iterations are NLopt's function evaluations summed over phase 1, all rounds and restorations
// (NLopt counts evaluations, not iterations). raw_status is the nlopt::result of the last NLopt
// run, raw_status_name its NLopt name ("FTOL_REACHED", ...).

#include "backends.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace tsobs::synth {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Smoothing continuation (measure 0 in the header): μ starts at kMuStart·(largest eigenvalue
/// spread of a block at the phase-2 start) and is divided by 10 each round down to 1e-2·ε.
/// Measured with SLSQP, lipschitz min γ, default settings (optimum by CSDP):
///                                   plain λ_max   kMuStart 1e-1   1e-2       1e-3
///   FJRM twist 2 rules  (13.0545)   13.085        13.0565         13.0565    13.0565
///   FJRM twist 16 rules (96.481)    97.765        96.823          96.823     96.823 (3000 evals)
///   random n=6, 16 rules (4.5758)   4.650         4.6022          4.5971     4.5936
///   problem set #6      (0.746433)  0.746931      0.7465          0.746542   0.746442
/// A slower decrease (×0.3) or a smaller floor (1e-4·ε) changed the last digits only.
constexpr double kMuStart = 1e-3;

/// Exact rounds of phase 2 at most while the last iterate keeps ending outside the blocks.
constexpr int kMaxRounds = 30;

/// NLopt's algorithm of NloptOptions::algorithm (validated).
nlopt::algorithm algorithm_of(NloptOptions::Algorithm a) {
  switch (a) {
    case NloptOptions::Algorithm::LD_SLSQP: return nlopt::LD_SLSQP;
    case NloptOptions::Algorithm::LD_MMA: return nlopt::LD_MMA;
    case NloptOptions::Algorithm::LD_CCSAQ: return nlopt::LD_CCSAQ;
  }
  return nlopt::LD_SLSQP;
}

std::string result_name(nlopt::result r) {
  const char* s = nlopt_result_to_string(static_cast<nlopt_result>(r));
  return s ? s : "UNKNOWN";
}

/// Largest eigenvalue (or its smoothed version) of every block and its gradient. Owns the
/// workspace (dense block matrices and eigen solvers): nothing is cached in the Problem.
class BlockEigen {
 public:
  explicit BlockEigen(const Problem& p) : problem_(p) {
    // Reserved so that the vectors never relocate: Eigen 3.4's SelfAdjointEigenSolver(size)
    // leaves m_info uninitialised, and moving it on reallocation loads an invalid enum value
    // (undefined behaviour, reported by UBSan in .ci/sanitize.sh).
    work_.reserve(p.blocks.size());
    solver_.reserve(p.blocks.size());
    weights_.reserve(p.blocks.size());
    for (const Block& b : p.blocks) {
      work_.emplace_back(b.size, b.size);
      solver_.emplace_back(b.size);
      weights_.emplace_back(b.size, b.size);
    }
  }

  int blocks() const { return static_cast<int>(problem_.blocks.size()); }
  int vars() const { return problem_.num_vars(); }
  /// Smoothing width μ >= 0 of f_μ (0: the exact λ_max).
  void set_mu(double mu) { mu_ = mu; }
  double mu() const { return mu_; }

  /// value[k] = f_μ(M_k(x)) + shift, with
  ///   f_μ(M) = λ_max + μ·log Σ_i exp((λ_i − λ_max)/μ)   (f_0 = λ_max; λ_max <= f_μ <= λ_max + μ log s),
  /// and, when grad is non-null, grad[k·stride + j] = ∂f_μ/∂x_j = ⟨G_k, ∂M_k/∂x_j⟩ for j < num_vars
  /// (the caller owns any further columns, e.g. phase 1's s), where G_k = Σ_i w_i v_i v_iᵀ with
  /// the softmax weights w_i ∝ exp(λ_i/μ) (μ = 0: G_k = v v_ᵀ of the top eigenvector).
  void evaluate(const double* x, double shift, double* value, double* grad, int stride) {
    const int n = vars();
    for (int k = 0; k < blocks(); ++k) {
      const Block& b = problem_.blocks[static_cast<std::size_t>(k)];
      Mat& M = work_[static_cast<std::size_t>(k)];
      Mat& G = weights_[static_cast<std::size_t>(k)];
      M.setZero();
      // Only the lower triangle is filled: SelfAdjointEigenSolver reads only that.
      for (const Coef& c : b.coefs) M(c.row, c.col) += c.var < 0 ? c.value : c.value * x[c.var];
      for (const BilinearCoef& c : b.bilinear) M(c.row, c.col) += c.value * x[c.var_a] * x[c.var_b];
      if (b.size == 1) {
        value[k] = M(0, 0) + shift;
        G(0, 0) = 1.0;
      } else {
        auto& es = solver_[static_cast<std::size_t>(k)];
        es.compute(M, grad ? Eigen::ComputeEigenvectors : Eigen::EigenvaluesOnly);
        if (es.info() != Eigen::Success) {  // a failed decomposition counts as violated
          value[k] = kInf;
          if (grad) std::fill(grad + static_cast<std::ptrdiff_t>(k) * stride, grad + static_cast<std::ptrdiff_t>(k) * stride + n, 0.0);
          continue;
        }
        const auto& lam = es.eigenvalues();  // ascending
        const double top = lam(b.size - 1);
        if (mu_ <= 0.0) {
          value[k] = top + shift;
          if (grad) G.noalias() = es.eigenvectors().col(b.size - 1) * es.eigenvectors().col(b.size - 1).transpose();
        } else {
          double sum = 0.0;
          for (int i = 0; i < b.size; ++i) sum += std::exp((lam(i) - top) / mu_);
          value[k] = top + mu_ * std::log(sum) + shift;
          if (grad) {
            G.setZero();
            for (int i = 0; i < b.size; ++i) {
              const double w = std::exp((lam(i) - top) / mu_) / sum;
              if (w > 1e-17) G.noalias() += w * es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose();
            }
          }
        }
      }
      if (!grad) continue;
      double* g = grad + static_cast<std::ptrdiff_t>(k) * stride;
      std::fill(g, g + n, 0.0);
      // ⟨G, E_rc⟩ for the symmetric unit pair at (r, c): G_rr on the diagonal, 2 G_rc off it.
      auto weight = [&](int r, int c) { return r == c ? G(r, r) : 2.0 * G(r, c); };
      for (const Coef& c : b.coefs)
        if (c.var >= 0) g[c.var] += c.value * weight(c.row, c.col);
      for (const BilinearCoef& c : b.bilinear) {
        const double w = c.value * weight(c.row, c.col);
        g[c.var_a] += w * x[c.var_b];  // ∂(x_a x_b)/∂x_a = x_b (gives 2 x_a when a == b)
        g[c.var_b] += w * x[c.var_a];
      }
    }
  }

  /// max_k λ_max(M_k(x)), exact whatever μ (−∞ without blocks).
  double worst(const Vec& x) {
    if (blocks() == 0) return -kInf;
    std::vector<double> v(static_cast<std::size_t>(blocks()));
    const double keep = mu_;
    mu_ = 0.0;
    evaluate(x.data(), 0.0, v.data(), nullptr, 0);
    mu_ = keep;
    return *std::max_element(v.begin(), v.end());
  }

  /// max_k (λ_max − λ_min)(M_k(x)): the eigenvalue spread that sets the first smoothing width.
  double spread(const Vec& x) {
    double sp = 0.0;
    for (int k = 0; k < blocks(); ++k) {
      const Mat M = problem_.blocks[static_cast<std::size_t>(k)].evaluate(x);
      if (M.rows() < 2) continue;
      Eigen::SelfAdjointEigenSolver<Mat> es(M, Eigen::EigenvaluesOnly);
      if (es.info() == Eigen::Success) sp = std::max(sp, es.eigenvalues().maxCoeff() - es.eigenvalues().minCoeff());
    }
    return sp;
  }

 private:
  const Problem& problem_;
  std::vector<Mat> work_;
  std::vector<Eigen::SelfAdjointEigenSolver<Mat>> solver_;
  std::vector<Mat> weights_;
  double mu_ = 0.0;
};

/// State shared with the NLopt callbacks of one run.
struct CallbackData {
  BlockEigen* eig = nullptr;
  const Vec* c = nullptr;       ///< objective (phase 2)
  int n = 0;                    ///< number of problem variables (phase 1 has n + 1)
  bool phase1 = false;
  double shift = 0.0;           ///< added to f_μ: ε (phase 1) or ε + τ (phase 2)
  double diverge_limit = kInf;  ///< ‖x‖∞ above this: forced stop, reported as Unbounded
  bool diverged = false;
  long evaluations = 0;
  /// Phase 1: stop as soon as max_k λ_max + ε <= 0 (see the header comment, measure 1).
  bool reached = false;
  /// Phase 1: the point with the smallest max_k g_k seen; phase 2: the last gradient point.
  Vec tracked;
  double tracked_value = kInf;
  /// Phase 2: the tightening τ included in shift, and the last ten gradient points (iterates
  /// and trial points) with their max_k g_k without it (measures 3 and 4).
  double tightening = 0.0;
  std::vector<std::pair<double, Vec>> late;
};

double objective_cb(unsigned nv, const double* x, double* grad, void* data) {
  auto* d = static_cast<CallbackData*>(data);
  ++d->evaluations;
  for (int j = 0; j < d->n; ++j) {
    if (!(std::abs(x[j]) <= d->diverge_limit)) {  // also catches NaN
      d->diverged = true;
      throw nlopt::forced_stop();
    }
  }
  if (d->phase1) {
    if (grad) {
      std::fill(grad, grad + nv, 0.0);
      grad[d->n] = 1.0;
    }
    return x[d->n];
  }
  double f = 0.0;
  for (int j = 0; j < d->n; ++j) f += (*d->c)(j) * x[j];
  if (grad)
    for (int j = 0; j < d->n; ++j) grad[j] = (*d->c)(j);
  return f;
}

void constraint_cb(unsigned m, double* result, unsigned nv, const double* x, double* grad,
                   void* data) {
  auto* d = static_cast<CallbackData*>(data);
  const int stride = static_cast<int>(nv);
  d->eig->evaluate(x, d->shift, result, grad, stride);
  const double worst = m ? *std::max_element(result, result + m) : -kInf;
  if (d->phase1) {
    if (worst < d->tracked_value) {
      d->tracked_value = worst;
      d->tracked = Eigen::Map<const Vec>(x, d->n);
    }
    if (worst <= 0.0) {
      d->reached = true;
      throw nlopt::forced_stop();
    }
    for (unsigned k = 0; k < m; ++k) {  // g_k(x) − s
      result[k] -= x[d->n];
      if (grad) grad[static_cast<std::ptrdiff_t>(k) * stride + d->n] = -1.0;
    }
  } else if (grad) {
    d->tracked = Eigen::Map<const Vec>(x, d->n);
    d->tracked_value = worst;
    if (d->late.size() == 10) d->late.erase(d->late.begin());
    d->late.emplace_back(worst - d->tightening, d->tracked);
  }
}

/// One NLopt run. Catches NLopt's exceptions (roundoff-limited, forced stop, failure): x keeps
/// the point NLopt reported and the raw result is kept as-is.
struct RunOutcome {
  nlopt::result result = nlopt::FAILURE;
  std::string error;  ///< what NLopt threw, if anything
};

RunOutcome run(nlopt::opt& opt, std::vector<double>& x) {
  RunOutcome out;
  double f = 0.0;
  try {
    out.result = opt.optimize(x, f);
  } catch (const nlopt::roundoff_limited&) {
    out.result = nlopt::ROUNDOFF_LIMITED;
    out.error = "roundoff limited";
  } catch (const nlopt::forced_stop&) {
    out.result = nlopt::FORCED_STOP;
  } catch (const std::bad_alloc&) {
    out.result = nlopt::OUT_OF_MEMORY;
    out.error = "out of memory";
  } catch (const std::invalid_argument& e) {
    out.result = nlopt::INVALID_ARGS;
    out.error = e.what();
  } catch (const std::runtime_error& e) {
    out.result = nlopt::FAILURE;
    out.error = e.what();
  }
  return out;
}

bool converged(nlopt::result r) {
  return r == nlopt::SUCCESS || r == nlopt::FTOL_REACHED || r == nlopt::XTOL_REACHED;
}

class NloptBackend final : public Backend {
 public:
  std::string name() const override { return "nlopt"; }
  SolveResult solve(const Problem& problem, const SolverSettings& settings) override;
};

/// Everything one solve needs, so that the phases are readable member functions.
class Solver {
 public:
  Solver(const Problem& p, const SolverSettings& s, nlopt::algorithm algo)
      : problem_(p), settings_(s), algo_(algo), eig_(p), n_(p.num_vars()), K_(eig_.blocks()) {
    lo_.resize(static_cast<std::size_t>(n_));
    hi_.resize(static_cast<std::size_t>(n_));
    for (int j = 0; j < n_; ++j) {  // ±HUGE_VAL is NLopt's "no bound"; kInf is HUGE_VAL
      lo_[static_cast<std::size_t>(j)] = p.vars[static_cast<std::size_t>(j)].lower;
      hi_[static_cast<std::size_t>(j)] = p.vars[static_cast<std::size_t>(j)].upper;
    }
  }

  SolveResult solve(Clock::time_point t0);

 private:
  double g_worst(const Vec& x) { return eig_.worst(x) + problem_.epsilon; }  // max_k g_k
  bool acceptable(const Vec& x) { return g_worst(x) <= delta_; }
  void clamp(Vec& x) const {
    for (int j = 0; j < n_; ++j)
      x(j) = std::clamp(x(j), lo_[static_cast<std::size_t>(j)], hi_[static_cast<std::size_t>(j)]);
  }
  int evals_left() const { return settings_.max_iterations - static_cast<int>(evaluations_); }
  double time_left() const { return settings_.time_limit_s - seconds_since(t0_); }
  bool budget_spent() const { return evals_left() <= 0 || time_left() <= 0.0; }
  void set_common(nlopt::opt& o, const std::vector<double>& lo, const std::vector<double>& hi) const {
    o.set_lower_bounds(lo);
    o.set_upper_bounds(hi);
    o.set_ftol_rel(settings_.tolerance);
    o.set_xtol_rel(settings_.tolerance);
    o.set_maxeval(std::max(1, evals_left()));
    o.set_maxtime(std::max(1e-9, time_left()));
  }
  /// Phase 1: returns the NLopt result of its last run; x is the best point found.
  nlopt::result phase1(Vec& x, bool& diverged);
  /// Polyak projection of x onto {g_k <= 0}; true (and x moved) when it got there, else x is kept.
  bool restore(Vec& x);
  SolveResult finish(SolveStatus st, const std::string& msg, const Vec& x);

  const Problem& problem_;
  const SolverSettings& settings_;
  nlopt::algorithm algo_;
  BlockEigen eig_;
  int n_, K_;
  std::vector<double> lo_, hi_;
  Clock::time_point t0_;
  double delta_ = 0.0;
  double diverge_limit_ = kInf;
  long evaluations_ = 0;
  nlopt::result last_result_ = nlopt::SUCCESS;
  std::ostringstream log_;
};

SolveResult Solver::finish(SolveStatus st, const std::string& msg, const Vec& x) {
  SolveResult res;
  res.backend = "nlopt";
  res.status = st;
  res.x = x;
  res.objective = problem_.c.dot(x);
  res.worst_lambda_max = eig_.worst(x);
  res.iterations = static_cast<int>(std::min<long>(evaluations_, std::numeric_limits<int>::max()));
  res.raw_status = static_cast<int>(last_result_);
  res.raw_status_name = result_name(last_result_);
  res.stop_reason = StopReason::BackendReported;
  res.time_s = seconds_since(t0_);
  std::ostringstream m;
  m << nlopt_algorithm_to_string(static_cast<nlopt_algorithm>(algo_)) << log_.str() << "; " << msg
    << "; objective " << res.objective << ", max λ_max + ε = " << res.worst_lambda_max + problem_.epsilon;
  res.message = m.str();
  if (settings_.verbose)
    std::cerr << "[nlopt] " << to_string(st) << ": " << res.message << " (" << res.time_s << " s)\n";
  return res;
}

nlopt::result Solver::phase1(Vec& x, bool& diverged) {
  eig_.set_mu(0.0);
  std::vector<double> lo1 = lo_, hi1 = hi_;
  lo1.push_back(-HUGE_VAL);
  hi1.push_back(HUGE_VAL);
  nlopt::result r = nlopt::FAILURE;
  long evals = 0;
  // Up to 3 runs: a converged SLSQP run that is still infeasible is restarted once or twice from
  // its best point with a fresh quasi-Newton model before the problem is called infeasible.
  for (int attempt = 0; attempt < 3 && !budget_spent(); ++attempt) {
    nlopt::opt o(nlopt::LD_SLSQP, static_cast<unsigned>(n_ + 1));
    set_common(o, lo1, hi1);
    CallbackData d;
    d.eig = &eig_;
    d.n = n_;
    d.phase1 = true;
    d.shift = problem_.epsilon;
    d.diverge_limit = diverge_limit_;
    o.set_min_objective(objective_cb, &d);
    o.add_inequality_mconstraint(constraint_cb, &d, std::vector<double>(static_cast<std::size_t>(K_), 0.0));
    std::vector<double> z(x.data(), x.data() + n_);
    z.push_back(g_worst(x));  // (x, s0) is feasible for phase 1 by construction
    const RunOutcome out = run(o, z);
    r = out.result;
    evaluations_ += d.evaluations;
    evals += d.evaluations;
    if (d.tracked.size() == n_ && d.tracked_value < g_worst(x)) x = d.tracked;
    diverged = d.diverged;
    if (d.reached || diverged || !converged(r)) break;
  }
  last_result_ = r;
  log_ << "; phase 1 (SLSQP): " << evals << " evaluations, max g " << (acceptable(x) ? "reached 0" : "stuck at ")
       << (acceptable(x) ? std::string() : std::to_string(g_worst(x)));
  return r;
}

bool Solver::restore(Vec& x_io) {
  Vec x = x_io;  // x_io changes only on success
  const double keep_mu = eig_.mu();
  eig_.set_mu(0.0);
  struct Reset {
    BlockEigen& e;
    double mu;
    ~Reset() { e.set_mu(mu); }
  } reset{eig_, keep_mu};
  std::vector<double> v(static_cast<std::size_t>(K_));
  std::vector<double> G(static_cast<std::size_t>(K_) * static_cast<std::size_t>(n_));
  // 200 steps: each moves the worst block by its linearised violation; for the small violations
  // left by SLSQP one or two steps per active block suffice.
  double overshoot = delta_;
  for (int it = 0; it < 200 && !budget_spent(); ++it) {
    eig_.evaluate(x.data(), problem_.epsilon, v.data(), G.data(), n_);
    ++evaluations_;
    const auto worst = std::max_element(v.begin(), v.end());
    if (*worst <= 0.0) {
      x_io = x;
      return true;
    }
    if (!std::isfinite(*worst)) return false;
    if (it == 0) overshoot = std::max(delta_, *worst);
    const Eigen::Map<const Vec> g(G.data() + (worst - v.begin()) * n_, n_);
    const double gg = g.squaredNorm();
    if (!(gg > 0.0)) return false;
    x -= ((*worst + overshoot) / gg) * g;  // aim below 0: the steps do not crawl along a corner
    clamp(x);
  }
  if (g_worst(x) > 0.0) return false;
  x_io = x;
  return true;
}

SolveResult Solver::solve(Clock::time_point t0) {
  t0_ = t0;
  const double eps = problem_.epsilon;
  // Start: x0, or 0; projected into the bounds (NLopt rejects a start outside them).
  Vec x = settings_.x0.size() == n_ ? settings_.x0 : Vec::Zero(n_);
  clamp(x);

  const double scale = std::max({1.0, problem_.c.size() ? problem_.c.lpNorm<Eigen::Infinity>() : 0.0,
                                 n_ ? x.lpNorm<Eigen::Infinity>() : 0.0, std::abs(problem_.c.dot(x))});
  const double unbounded_limit = 1e12 * scale;
  diverge_limit_ = unbounded_limit;
  double block_scale = 1.0;
  for (const Block& b : problem_.blocks)
    for (const Coef& c : b.coefs) block_scale = std::max(block_scale, std::abs(c.value));
  delta_ = eps > 0.0 ? 1e-2 * eps : settings_.tolerance * block_scale;  // measure 2

  if (n_ == 0)  // nothing to optimise: the constant blocks either hold or not
    return finish(acceptable(x) ? SolveStatus::Optimal : SolveStatus::Infeasible,
                  "no variables; the constant blocks were checked", x);

  // ---- phase 1 ---------------------------------------------------------------------------
  if (K_ > 0 && g_worst(x) > 0.0) {
    bool diverged = false;
    const nlopt::result r = phase1(x, diverged);
    if (diverged) return finish(SolveStatus::Unbounded, "a variable diverged in phase 1", x);
    if (!acceptable(x) && restore(x)) log_ << ", restored";
    if (!acceptable(x)) {
      if (r == nlopt::MAXEVAL_REACHED || evals_left() <= 0)
        return finish(SolveStatus::IterationLimit, "no feasible point within max_iterations", x);
      if (r == nlopt::MAXTIME_REACHED || time_left() <= 0.0)
        return finish(SolveStatus::TimeLimit, "no feasible point within the time limit", x);
      if (converged(r))
        return finish(SolveStatus::Infeasible, "phase 1 converged with a block violated (local infeasibility)", x);
      return finish(SolveStatus::NumericalError, "phase 1 failed: " + result_name(r), x);
    }
  }

  // ---- phase 2: rounds of NLopt runs, restoration, restarts --------------------------------
  Vec best = x;
  bool best_ok = acceptable(best);
  double f_best = problem_.c.dot(best);
  const double f_start = f_best;
  int rounds = 0;
  long evals2 = 0;
  // Extra tightening τ of the blocks as NLopt sees them (measure 4).
  double tau = 0.0;
  // Smoothing continuation (measure 0): μ from kMuStart·spread down to 1e-2·ε (or the solver's
  // tolerance on the block scale when ε = 0), then exact rounds.
  const double mu_min = eps > 0.0 ? 1e-2 * eps : settings_.tolerance;
  double mu = K_ > 0 ? kMuStart * eig_.spread(best) : 0.0;
  if (!(mu >= mu_min)) mu = 0.0;
  int smoothing_rounds = 0;
  Vec start = best;
  SolveStatus status = SolveStatus::NumericalError;
  std::string why;
  for (;;) {
    if (budget_spent()) {
      status = evals_left() <= 0 ? SolveStatus::IterationLimit : SolveStatus::TimeLimit;
      why = "budget spent";
      break;
    }
    ++rounds;
    eig_.set_mu(mu);
    if (mu > 0.0) ++smoothing_rounds;
    nlopt::opt o(algo_, static_cast<unsigned>(n_));
    set_common(o, lo_, hi_);
    CallbackData d;
    d.eig = &eig_;
    d.c = &problem_.c;
    d.n = n_;
    d.shift = eps + tau;
    d.tightening = tau;
    d.diverge_limit = diverge_limit_;
    o.set_min_objective(objective_cb, &d);
    // Tolerance δ + τ: NLopt's own best-point bookkeeping then keeps every point this backend
    // accepts (g_k <= δ), while its iterates aim at the tightened blocks.
    if (K_ > 0)
      o.add_inequality_mconstraint(constraint_cb, &d, std::vector<double>(static_cast<std::size_t>(K_), delta_ + tau));
    o.set_stopval(-unbounded_limit);
    std::vector<double> z(start.data(), start.data() + n_);
    const RunOutcome out = run(o, z);
    last_result_ = out.result;
    evaluations_ += d.evaluations;
    evals2 += d.evaluations;
    const Vec xn = Eigen::Map<const Vec>(z.data(), n_);
    if (d.diverged || out.result == nlopt::STOPVAL_REACHED || problem_.c.dot(xn) < -unbounded_limit)
      return finish(SolveStatus::Unbounded,
                    std::string(d.diverged ? "a variable diverged" : "objective below -1e12·scale") +
                        " in phase 2 round " + std::to_string(rounds),
                    xn);
    // Candidates: NLopt's answer, and the last iterate projected back onto the blocks.
    const double f_prev = f_best;
    auto offer = [&](const Vec& c) {
      if (!acceptable(c)) return;
      const double fc = problem_.c.dot(c);
      if (!best_ok || fc < f_best) {
        best = c;
        f_best = fc;
        best_ok = true;
      }
    };
    offer(xn);
    // NLopt's answer may itself violate a block slightly (CCSA accepts a point its conservative
    // model deems feasible); project it back.
    if (!acceptable(xn) && problem_.c.dot(xn) < f_best) {
      Vec xr = xn;
      if (restore(xr)) offer(xr);
    }
    // Late gradient points that satisfy the blocks are candidates too.
    for (const auto& [viol, xl] : d.late)
      if (viol <= delta_) offer(xl);
    // The least violated of the last ten gradient points stands for SLSQP's final iterate (the
    // very last one may be a rejected trial step). Project it back (measure 3); if that fails,
    // tighten the blocks by twice its violation and start the next round there (measure 4).
    bool unrestored = false;
    start = best;
    if (!d.late.empty()) {
      const auto it = std::min_element(d.late.begin(), d.late.end(),
                                       [](const auto& a, const auto& b) { return a.first < b.first; });
      if (it->first > delta_ && problem_.c.dot(it->second) < f_best) {
        Vec xr = it->second;
        if (restore(xr)) {
          offer(xr);
        } else {
          unrestored = true;
          tau = std::max(tau, 2.0 * it->first);
          start = it->second;
        }
      }
    }
    const double gain = f_prev - f_best;
    if (settings_.verbose)
      std::cerr << "[nlopt] round " << rounds << ": mu " << mu << ", tau " << tau << ", " << d.evaluations
                << " evaluations, " << result_name(out.result) << ", best objective " << f_best << "\n";
    if (out.result == nlopt::MAXEVAL_REACHED) {
      status = SolveStatus::IterationLimit;
      why = "max_iterations reached";
      break;
    }
    if (out.result == nlopt::MAXTIME_REACHED) {
      status = SolveStatus::TimeLimit;
      why = "time limit reached";
      break;
    }
    if (mu > 0.0) {  // next width; the stopping tests below are for the exact rounds
      mu = 0.1 * mu >= mu_min ? 0.1 * mu : 0.0;
      continue;
    }
    if (!converged(out.result)) {  // roundoff, failure: nothing more to expect from NLopt
      status = best_ok ? SolveStatus::Feasible : SolveStatus::NumericalError;
      why = "NLopt stopped with " + result_name(out.result) + (out.error.empty() ? "" : " (" + out.error + ")");
      if (gain > settings_.tolerance * std::max(1.0, std::abs(f_best))) continue;  // but it still made progress
      break;
    }
    if (unrestored && rounds < kMaxRounds + smoothing_rounds) continue;
    if (unrestored) {
      status = best_ok ? SolveStatus::Feasible : SolveStatus::Infeasible;
      why = std::to_string(kMaxRounds) + " rounds without getting the last iterate back onto the blocks";
      break;
    }
    if (gain <= settings_.tolerance * std::max(1.0, std::abs(f_best))) {
      status = best_ok ? SolveStatus::Optimal : SolveStatus::Infeasible;
      why = best_ok ? "converged: a restart gained less than tolerance" : "converged to a point violating the blocks";
      break;
    }
  }
  eig_.set_mu(0.0);
  log_ << "; phase 2: " << rounds << " round(s) (" << smoothing_rounds << " smoothed), " << evals2
       << " evaluations, objective " << f_start << " -> " << f_best;
  if (tau > 0.0) log_ << " (blocks tightened by " << tau << " for the iterates)";
  if (status == SolveStatus::IterationLimit || status == SolveStatus::TimeLimit) {
    if (!best_ok) why += ", no feasible point";
  }
  return finish(status, why, best);
}

SolveResult NloptBackend::solve(const Problem& problem, const SolverSettings& settings) {
  const auto t0 = Clock::now();
  problem.validate();
  settings.validate();
  const nlopt::algorithm algo = algorithm_of(settings.nlopt.algorithm);
  const int n = problem.num_vars();
  if (settings.x0.size() != 0 && settings.x0.size() != n)
    throw std::invalid_argument("solver setting 'x0' has " + std::to_string(settings.x0.size()) +
                                " entries, the problem has " + std::to_string(n) + " variables");
  Solver solver(problem, settings, algo);
  return solver.solve(t0);
}

}  // namespace

std::unique_ptr<Backend> make_nlopt_backend() { return std::make_unique<NloptBackend>(); }

}  // namespace tsobs::synth
