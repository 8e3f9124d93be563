// The β mismatch bound (docs/design.md §5; beta_bound.hpp): global search for the lower estimate,
// closed-form or linear-premise certified upper bound.
//
// ---- Search (lower estimate) -----------------------------------------------------------------
// The ratio ‖Δ‖/‖x − x̂‖ is 0/0 at x = x̂, and for the FJRM its supremum is approached exactly
// there (d̂ → d at |d| = dmax: the ratio tends to the derivative of z(d)·d's mismatch). So x̂ is
// not searched directly. The search variables are
//   x ∈ domain,  a direction w ∈ [−1, 1]ⁿ,  t = log10 ρ ∈ [log10(min_step·diag), log10(diag)]
//   (and u ∈ input_range when the B_i differ),
// with x̂ = clamp(x − ρ w/‖w‖, domain) and e = x − x̂ recomputed after the clamp, so every
// evaluated pair lies in the domain and the ratio is an attained one (a true lower bound).
// Points with ‖e‖ below half the smallest step (a degenerate w, or the clamp undoing the step)
// score 0. The direction is scale-free, so DIRECT's trisection centres (w_j ∈ {0, ±2/3, …})
// already contain the FJRM's worst direction (1, −1, 0, …). The best ratio over *all* evaluations
// is kept (global search, polish, finite-difference probes alike).
// Then a local polish (LN_BOBYQA, polish_fraction of the budget) from the best point: the
// supremum sits on the domain's boundary (the FJRM: x1 = 2π, x2 = 0), which DIRECT, sampling
// box centres, only approaches geometrically.
//
// Measured (FJRM, Tables 3/4, full coordinates: 13 search variables; closed form
// β = ‖H‖(k2 + 2k3·dmax)·dmax·‖E‖ = 445.601, β_s = (k2 + 2k3·dmax)·dmax = 1.783757):
//   max_evaluations     1000     3000     10000    20000 (default)   50000
//   1 − lower/upper     1.7e-2   4.1e-3   5.0e-4   1.1e-4            3.2e-5
//   (evaluations over both searches 2000 … 90440; 0.15 s at the default)
// Without the polish (polish_fraction = 0, 20000) DIRECT alone stops 1.1e-1 short.
// GN_DIRECT_L_RAND 1.7e-5, G_MLSL_LDS 8.6e-6 (seed 1, 20000); twist coordinates 1.7e-5.
// The structured ratio gets within 1.7e-5 of β_s: the floor ‖E e‖ >= ½·min_step·diag·‖E‖ costs
// that much (the ratio falls off linearly in |d − d̂| from its limit), and no more is possible
// in double precision: below it z(d) − z(d̂) cancels to noise.
//
// ---- Certified upper bound for premises linear in the state ----------------------------------
// Rules come from P premises Q_j = c_jᵀx with Big/Small grades L_j = clip((Q_j − min_j)/(max_j −
// min_j), 0, 1), 1 − L_j, and h_i = Π_j (L_j or 1 − L_j) (Eqs 17–27, ts_model.hpp).
//  (a) Σ_i h_i = Σ_i ĥ_i = 1, so for any Ā, B̄:
//        Δ = Σ_i (h_i − ĥ_i)((A_i − Ā)x + (B_i − B̄)u).
//  (b) Hence ‖Δ‖ <= (Σ_i |h_i − ĥ_i|) · R,  R = max_i max_{x,u} ‖(A_i − Ā)x + (B_i − B̄)u‖
//        <= max_i ‖ |A_i − Ā| x̄ + |B_i − B̄| ū ‖  (entrywise |·|; |(Mx)_r| <= Σ_c |M_rc| x̄_c with
//      x̄_c = max(|lo_c|, |hi_c|) over the domain box, ū likewise over the input range).
//      Ā, B̄ = the entrywise mid-range (max_i + min_i)/2, which minimises max_i |A_i − Ā|
//      entry by entry. With a common B the B term is 0 (B_i − B̄ = 0).
//  (c) h = ⊗_j p_j is a product of the two-point distributions p_j = (1 − L_j, L_j), and for
//      probability vectors ‖a⊗b − â⊗b̂‖₁ <= ‖a − â‖₁‖b‖₁ + ‖â‖₁‖b − b̂‖₁ = ‖a − â‖₁ + ‖b − b̂‖₁, so
//        Σ_i |h_i − ĥ_i| <= Σ_j ‖p_j − p̂_j‖₁ = Σ_j 2|L_j − L̂_j|.
//  (d) clip is 1-Lipschitz: |L_j − L̂_j| <= |Q_j − Q̂_j|/(max_j − min_j) = |c_jᵀe|/(max_j − min_j)
//        <= ‖c_j‖‖e‖/(max_j − min_j).
//  Together: ‖Δ‖ <= R · Σ_j 2‖c_j‖/(max_j − min_j) · ‖e‖  for all x, x̂ in the domain, u in range.
// For one premise and two rules the chain is tight when R is attained with e ∥ c (the unit test's
// model): then lower → upper.

#include "tsobs/synth/beta_bound.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/sector_model.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace tsobs::synth {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

nlopt::algorithm parse_search(const std::string& name) {
  if (name == "GN_DIRECT_L") return nlopt::GN_DIRECT_L;
  if (name == "GN_DIRECT_L_RAND") return nlopt::GN_DIRECT_L_RAND;
  if (name == "G_MLSL_LDS") return nlopt::G_MLSL_LDS;
  throw std::invalid_argument("beta bound setting 'algorithm' must be GN_DIRECT_L, GN_DIRECT_L_RAND or G_MLSL_LDS, got '" +
                              name + "'");
}

/// What a search maximises.
enum class Ratio { Delta, Structured };

/// One search of sup ratio over (x, w, t[, u]). Owns its workspace and its best point.
class RatioSearch {
 public:
  RatioSearch(const TSModel& m, Ratio kind, double min_step) : m_(m), kind_(kind) {
    n_ = m.n();
    dom_ = *m.domain;
    use_u_ = !m.common_b() && m.m() > 0;
    if (use_u_) ur_ = *m.input_range;
    const double diag = (dom_.hi - dom_.lo).norm();
    t_lo_ = std::log10(min_step * diag);
    t_hi_ = std::log10(diag);
    rho_floor_ = 0.5 * min_step * diag;
    if (kind == Ratio::Structured) {
      H_ = m.mismatch->H;
      E_ = m.mismatch->E;
      Hpinv_ = H_.completeOrthogonalDecomposition().pseudoInverse();
      // ‖E e‖ below the smallest step (scaled by ‖E‖) scores 0: there z(d) − z(d̂) cancels to
      // rounding noise (FJRM: |d − d̂| = 6e-8 gave a ratio 3e-8 above the closed form).
      e_floor_ = rho_floor_ * E_.norm();
      for (const Mat& A : m.A) a_scale_ = std::max(a_scale_, A.norm());
    }
    // Variable layout: x (n), w (n), t (1), u (m when used).
    const int D = dims();
    lb_.resize(static_cast<std::size_t>(D));
    ub_.resize(static_cast<std::size_t>(D));
    for (int j = 0; j < n_; ++j) {
      lb_[j] = dom_.lo(j);
      ub_[j] = dom_.hi(j);
      lb_[n_ + j] = -1.0;
      ub_[n_ + j] = 1.0;
    }
    lb_[2 * n_] = t_lo_;
    ub_[2 * n_] = t_hi_;
    for (int j = 0; use_u_ && j < m.m(); ++j) {
      lb_[2 * n_ + 1 + j] = ur_.lo(j);
      ub_[2 * n_ + 1 + j] = ur_.hi(j);
    }
  }

  int dims() const { return 2 * n_ + 1 + (use_u_ ? m_.m() : 0); }
  const std::vector<double>& lower_bounds() const { return lb_; }
  const std::vector<double>& upper_bounds() const { return ub_; }

  /// The ratio at search point y; tracks the best.
  double operator()(const double* y) {
    ++evaluations_;
    const Eigen::Map<const Vec> x(y, n_);
    const Eigen::Map<const Vec> w(y + n_, n_);
    const double wn = w.norm();
    if (!(wn > 0.0)) return 0.0;
    const double rho = std::pow(10.0, y[2 * n_]);
    Vec xh = (x - (rho / wn) * w).cwiseMax(dom_.lo).cwiseMin(dom_.hi);
    const Vec e = x - xh;
    const double en = e.norm();
    if (!(en >= rho_floor_)) return 0.0;
    Vec u = Vec::Zero(m_.m());
    if (use_u_) u = Eigen::Map<const Vec>(y + 2 * n_ + 1, m_.m());
    const Vec h = m_.memberships(m_.premise_values(x));
    const Vec hh = m_.memberships(m_.premise_values(xh));
    Vec delta = Vec::Zero(n_);
    for (int i = 0; i < m_.rules(); ++i) {
      const double dh = h(i) - hh(i);
      if (dh == 0.0) continue;
      delta += dh * m_.A[static_cast<std::size_t>(i)] * x;
      if (use_u_) delta += dh * m_.B[static_cast<std::size_t>(i)] * u;
    }
    double r = 0.0;
    if (kind_ == Ratio::Delta) {
      r = delta.norm() / en;
    } else {
      const double een = (E_ * e).norm();
      if (!(een >= e_floor_)) return 0.0;
      const Vec phi = Hpinv_ * delta;
      const double dn = delta.norm();
      // Relative to ‖Δ‖ plus the rounding level of its terms (‖A_i x‖·1e-12): where h − ĥ is at
      // rounding level, Δ is noise and says nothing about range(H).
      const double noise = 1e-12 * a_scale_ * x.norm();
      if (dn > noise) residual_ = std::max(residual_, (delta - H_ * phi).norm() / (dn + noise));
      r = phi.norm() / een;
    }
    if (!std::isfinite(r)) return 0.0;
    if (r > best_) {
      best_ = r;
      best_y_.assign(y, y + dims());
      best_x_ = x;
      best_xh_ = xh;
      best_u_ = u;
    }
    return r;
  }

  long evaluations() const { return evaluations_; }
  double best() const { return best_; }
  const std::vector<double>& best_y() const { return best_y_; }
  const Vec& best_x() const { return best_x_; }
  const Vec& best_x_hat() const { return best_xh_; }
  const Vec& best_u() const { return best_u_; }
  double residual() const { return residual_; }

 private:
  const TSModel& m_;
  Ratio kind_;
  int n_ = 0;
  Box dom_, ur_;
  bool use_u_ = false;
  double t_lo_ = 0.0, t_hi_ = 0.0, rho_floor_ = 0.0, e_floor_ = 0.0, a_scale_ = 0.0;
  Mat H_, E_, Hpinv_;
  std::vector<double> lb_, ub_;
  long evaluations_ = 0;
  double best_ = 0.0;
  std::vector<double> best_y_;
  Vec best_x_, best_xh_, best_u_;
  double residual_ = 0.0;
};

/// NLopt objective: the ratio, with central-difference gradients when a local LD solver asks
/// (step 1e-7 of each variable's range, one-sided at a bound).
double nlopt_ratio(unsigned D, const double* y, double* grad, void* data) {
  auto* s = static_cast<RatioSearch*>(data);
  const double f = (*s)(y);
  if (grad) {
    std::vector<double> z(y, y + D);
    for (unsigned j = 0; j < D; ++j) {
      const double h = 1e-7 * (s->upper_bounds()[j] - s->lower_bounds()[j]);
      const double up = std::min(y[j] + h, s->upper_bounds()[j]);
      const double dn = std::max(y[j] - h, s->lower_bounds()[j]);
      if (!(up > dn)) {
        grad[j] = 0.0;
        continue;
      }
      z[j] = up;
      const double fu = (*s)(z.data());
      z[j] = dn;
      const double fd = (*s)(z.data());
      z[j] = y[j];
      grad[j] = (fu - fd) / (up - dn);
    }
  }
  return f;
}

void run_nlopt(nlopt::opt& o, std::vector<double>& y) {
  double f = 0.0;
  try {
    o.optimize(y, f);
  } catch (const std::exception&) {
    // roundoff / forced stop / failure: the search keeps its best point regardless
  }
}

/// One global search of at most `evals` evaluations from the box's centre.
void global_stage(RatioSearch& s, nlopt::algorithm algo, int evals, double time_s, double stop) {
  const auto D = static_cast<unsigned>(s.dims());
  nlopt::opt g(algo, D);
  g.set_lower_bounds(s.lower_bounds());
  g.set_upper_bounds(s.upper_bounds());
  g.set_max_objective(nlopt_ratio, &s);
  g.set_maxeval(std::max(1, evals));
  g.set_maxtime(std::max(1e-3, time_s));
  if (std::isfinite(stop)) g.set_stopval(stop);
  if (algo == nlopt::G_MLSL_LDS) {
    nlopt::opt local(nlopt::LD_LBFGS, D);
    local.set_xtol_rel(1e-8);
    local.set_maxeval(100);
    g.set_local_optimizer(local);
  }
  std::vector<double> y(D);
  for (unsigned j = 0; j < D; ++j) y[j] = 0.5 * (s.lower_bounds()[j] + s.upper_bounds()[j]);
  run_nlopt(g, y);
}

/// A local derivative-free polish (LN_BOBYQA) from the best point so far, at most `evals`.
void polish_stage(RatioSearch& s, long evals, double time_s, double stop) {
  const auto D = static_cast<unsigned>(s.dims());
  if (evals <= 2 * static_cast<long>(D) + 2 || !(time_s > 0.0) || s.best_y().empty() || s.best() >= stop) return;
  nlopt::opt p(nlopt::LN_BOBYQA, D);
  p.set_lower_bounds(s.lower_bounds());
  p.set_upper_bounds(s.upper_bounds());
  p.set_max_objective(nlopt_ratio, &s);
  p.set_maxeval(static_cast<int>(std::min<long>(evals, std::numeric_limits<int>::max())));
  p.set_maxtime(time_s);
  p.set_xtol_rel(1e-12);
  if (std::isfinite(stop)) p.set_stopval(stop);
  // Initial trust region: 5 % of each range, enough to reach a nearby boundary quickly.
  std::vector<double> step(D);
  for (unsigned j = 0; j < D; ++j) step[j] = 0.05 * (s.upper_bounds()[j] - s.lower_bounds()[j]);
  p.set_initial_step(step);
  std::vector<double> y = s.best_y();
  run_nlopt(p, y);
}

/// Global search, then local polish, within max_evaluations and time_s; every stage stops as soon
/// as a ratio >= stop is attained. With a finite stop or a `decided` test, a short scouting round
/// comes first (a tenth of the global budget, then a polish): the supremum often lies where the
/// polish reaches it long before the global search does. The search ends after the round when it
/// reached `stop` or when decided(best) says the rest cannot change a verdict; otherwise the full
/// search follows as without it (the round's evaluations are counted against the budget).
/// Returns whether `decided` ended it.
bool search(RatioSearch& s, const BetaBoundSettings& st, double time_s, double stop,
            const std::function<bool(double)>& decided = {}) {
  auto t0 = Clock::now();
  const nlopt::algorithm algo = parse_search(st.algorithm);
  const int global_evals = std::max(1, static_cast<int>(std::lround((1.0 - st.polish_fraction) * st.max_evaluations)));
  const long polish_evals = st.max_evaluations - global_evals;
  // decided() may wait for the solve's β*: that wait is not the search's time (t0 moves past it).
  auto decides = [&] {
    const auto before = Clock::now();
    const bool d = decided(s.best());
    t0 += Clock::now() - before;
    return d;
  };
  // A stage's time: what it asks for, at most what is left until the deadline.
  auto within = [&](double want) {
    if (!st.deadline) return want;
    return std::min(want, std::chrono::duration<double>(*st.deadline - Clock::now()).count());
  };
  if ((std::isfinite(stop) || decided) && global_evals >= 1000) {
    global_stage(s, algo, global_evals / 10, within(time_s * 0.1), stop);
    // Decided already? The polish costs several times the global part per evaluation (BOBYQA's
    // own algebra in 2n+1 variables: measured on the FJRM 13 µs against 2 µs).
    if (s.best() < stop && decided && decides()) return true;
    polish_stage(s, polish_evals / 4, within(time_s * 0.1 - seconds_since(t0)), stop);
    if (s.best() >= stop) return false;
    if (decided && decides()) return true;
  }
  global_stage(s, algo, static_cast<int>(std::max<long>(1, st.max_evaluations - polish_evals - s.evaluations())),
               std::max(1e-3, within(time_s * (1.0 - st.polish_fraction) - seconds_since(t0))), stop);
  polish_stage(s, st.max_evaluations - s.evaluations(), within(time_s - seconds_since(t0)), stop);
  return false;
}

}  // namespace

const char* to_string(BetaBoundStatus s) {
  switch (s) {
    case BetaBoundStatus::NotRun: return "not_run";
    case BetaBoundStatus::Ok: return "ok";
    case BetaBoundStatus::NoCertifiedUpper: return "no_certified_upper";
    case BetaBoundStatus::UpperBelowLower: return "upper_below_lower";
  }
  return "unknown";
}

void BetaBoundSettings::validate() const {
  if (max_evaluations <= 0)
    throw std::invalid_argument("beta bound setting 'max_evaluations' must be positive, got " + std::to_string(max_evaluations));
  if (!(time_limit_s > 0.0) || !std::isfinite(time_limit_s))
    throw std::invalid_argument("beta bound setting 'time_limit_s' must be positive and finite, got " + fmt(time_limit_s));
  if (!(polish_fraction >= 0.0 && polish_fraction < 1.0))
    throw std::invalid_argument("beta bound setting 'polish_fraction' must be in [0, 1), got " + fmt(polish_fraction));
  if (!(tight_relative >= 0.0 && tight_relative < 1.0))
    throw std::invalid_argument("beta bound setting 'tight_relative' must be in [0, 1), got " + fmt(tight_relative));
  if (!(min_step > 0.0 && min_step < 1.0))
    throw std::invalid_argument("beta bound setting 'min_step' must be in (0, 1), got " + fmt(min_step));
  parse_search(algorithm);
}

std::optional<double> sector_beta_upper(const TSModel& model) {
  if (!model.sector || !model.domain) return std::nullopt;
  return model.sector->beta_upper;  // sector_model.cpp: the derivation and the enclosures
}

std::optional<double> linear_premise_beta_upper(const TSModel& model) {
  const int n = model.n();
  const int r = model.rules();
  if (r <= 1) return 0.0;  // one rule: h ≡ 1, Δ ≡ 0
  if (!model.domain || model.premises.empty()) return std::nullopt;
  for (const Premise& p : model.premises)
    if (p.coeffs.size() != n || !(p.max > p.min)) return std::nullopt;
  const bool use_u = !model.common_b() && model.m() > 0;
  if (use_u && !model.input_range) return std::nullopt;
  // A plant may compute the premises differently from coeffs·x: then coeffs do not describe
  // them and the bound would not hold. Check at the domain's centre and two corners.
  {
    const Box& d = *model.domain;
    for (const Vec& x : {Vec(0.5 * (d.lo + d.hi)), d.lo, d.hi}) {
      const Vec q = model.premise_values(x);
      for (std::size_t j = 0; j < model.premises.size(); ++j) {
        const double lin = model.premises[j].coeffs.dot(x);
        if (std::abs(q(static_cast<Eigen::Index>(j)) - lin) > 1e-9 * std::max(1.0, std::abs(lin))) return std::nullopt;
      }
    }
  }
  // (c), (d): Σ_j 2‖c_j‖/(max_j − min_j)
  double L = 0.0;
  for (const Premise& p : model.premises) L += 2.0 * p.coeffs.norm() / (p.max - p.min);
  // (b): entrywise mid-range and max_i ‖|A_i − Ā| x̄ + |B_i − B̄| ū‖
  auto midrange = [&](const std::vector<Mat>& Ms) {
    Mat lo = Ms[0], hi = Ms[0];
    for (const Mat& M : Ms) {
      lo = lo.cwiseMin(M);
      hi = hi.cwiseMax(M);
    }
    return Mat(0.5 * (lo + hi));
  };
  const Box& d = *model.domain;
  const Vec xbar = d.lo.cwiseAbs().cwiseMax(d.hi.cwiseAbs());
  const Mat Abar = midrange(model.A);
  Vec ubar;
  Mat Bbar;
  if (use_u) {
    ubar = model.input_range->lo.cwiseAbs().cwiseMax(model.input_range->hi.cwiseAbs());
    Bbar = midrange(model.B);
  }
  double R = 0.0;
  for (int i = 0; i < r; ++i) {
    Vec v = (model.A[static_cast<std::size_t>(i)] - Abar).cwiseAbs() * xbar;
    if (use_u) v += (model.B[static_cast<std::size_t>(i)] - Bbar).cwiseAbs() * ubar;
    R = std::max(R, v.norm());
  }
  return L * R;
}

BetaBound compute_beta_bound(const TSModel& model, const BetaBoundSettings& settings) {
  const auto t0 = Clock::now();
  settings.validate();
  model.validate();
  if (!model.domain) throw std::invalid_argument("model.domain: the β bound needs the design domain (none given)");
  const int n = model.n();
  if (model.domain->lo.size() != n || model.domain->hi.size() != n)
    throw std::invalid_argument("model.domain: has " + std::to_string(model.domain->lo.size()) + " bounds, the model has " +
                                std::to_string(n) + " states");
  if (!(model.domain->lo.array() <= model.domain->hi.array()).all() || !model.domain->lo.allFinite() ||
      !model.domain->hi.allFinite())
    throw std::invalid_argument("model.domain: bounds must be finite with lo <= hi");
  if (!((model.domain->hi - model.domain->lo).norm() > 0.0))
    throw std::invalid_argument("model.domain: the box is a single point");
  const bool use_u = !model.common_b() && model.m() > 0;
  if (use_u && (!model.input_range || model.input_range->lo.size() != model.m() || model.input_range->hi.size() != model.m()))
    throw std::invalid_argument("model.input_range: the B_i differ between rules, so the β bound needs the input range (" +
                                std::to_string(model.m()) + " inputs)");
  try {  // the memberships must be computable (premise variables, plant or linear coeffs)
    model.memberships(model.premise_values(0.5 * (model.domain->lo + model.domain->hi)));
  } catch (const std::logic_error& e) {
    throw std::invalid_argument(std::string("model.premises: ") + e.what());
  }

  nlopt::srand(settings.seed);
  BetaBound out;
  const bool structured = settings.structured && model.mismatch && model.mismatch->H.cols() > 0;
  const double time_per_search = settings.time_limit_s / (structured ? 2.0 : 1.0);

  if (model.beta_required_upper && model.beta_required_upper_from == Provenance::Given) out.given_upper = model.beta_required_upper;
  if (model.beta_required_upper && model.beta_required_upper_from == Provenance::Computed) {
    out.upper = *model.beta_required_upper;
    out.upper_source = "model (closed form)";
  } else if (const auto sb = sector_beta_upper(model)) {
    out.upper = *sb;
    out.upper_source = "sector bound: || sum_j G_j (|A^(j)| xbar + |B^(j)| ubar) ||, G_j = certified sup ||grad z_j|| (interval enclosure)";
  } else if (const auto b = linear_premise_beta_upper(model)) {
    out.upper = *b;
    out.upper_source = "linear premises: sum_j 2||c_j||/(max_j - min_j) * max_i || |A_i - Abar| xbar + |B_i - Bbar| ubar ||";
  } else {
    out.upper = std::numeric_limits<double>::infinity();
    out.upper_source = "none (premises not linear and no closed form in the model)";
  }

  // The guarantee compares β* with the certified bound only: once the search has come within
  // tight_relative of it, further evaluations change only the printed estimate.
  auto stop_at = [&](const std::optional<double>& up) {
    return up && std::isfinite(*up) && *up > 0.0 && settings.tight_relative > 0.0 ? *up * (1.0 - settings.tight_relative)
                                                                                  : std::numeric_limits<double>::infinity();
  };
  // BetaBoundSettings::tolerable_beta: after the scouting round, the decisive search ends when
  // its attained ratio exceeds β*, its certified bound is at most β*, or there is no design.
  double waited = 0.0;
  auto decides = [&](const std::optional<double>& up, const std::optional<double>& given) -> std::function<bool(double)> {
    if (!settings.tolerable_beta || given) return {};
    return [&out, &settings, &waited, up, known = std::optional<double>{}](double best) mutable {
      if (!known) {  // asked once; it may wait for the solve, which is not the search's time
        const auto asked = Clock::now();
        known = settings.tolerable_beta();
        waited += seconds_since(asked);
      }
      const double b = *known;
      std::ostringstream why;
      if (std::isnan(b))
        why << "no design to judge";
      else if (best > b)
        why << "its attained ratio " << fmt(best) << " already exceeds beta* = " << fmt(b)
            << ": the domain's own mismatch is larger than the design tolerates, so no better bound could prove "
               "the guarantee";
      else if (up && *up <= b)
        why << "the certified upper bound " << fmt(*up) << " is already at most beta* = " << fmt(b)
            << ", so the guarantee holds whatever the estimate";
      else
        return false;
      out.ended_early = why.str();
      return true;
    };
  };
  RatioSearch s(model, Ratio::Delta, settings.min_step);
  search(s, settings, time_per_search, out.given_upper ? std::numeric_limits<double>::infinity() : stop_at(out.upper),
         !structured ? decides(out.upper, out.given_upper) : std::function<bool(double)>{});
  out.evaluations = s.evaluations();
  out.lower = s.best();
  out.x = s.best_x();
  out.x_hat = s.best_x_hat();
  out.u = s.best_u();

  if (model.beta_required_structured) {
    if (model.beta_required_structured_from == Provenance::Computed)
      out.structured_upper = model.beta_required_structured;
    else
      out.given_structured = model.beta_required_structured;
  }
  if (structured) {
    RatioSearch ss(model, Ratio::Structured, settings.min_step);
    search(ss, settings, std::max(1e-3, settings.time_limit_s - (seconds_since(t0) - waited)),
           out.given_structured ? std::numeric_limits<double>::infinity() : stop_at(out.structured_upper),
           decides(out.structured_upper, out.given_structured));
    out.evaluations += ss.evaluations();
    out.structured_lower = ss.best();
    out.structured_x = ss.best_x();
    out.structured_x_hat = ss.best_x_hat();
    out.structured_residual = ss.residual();
  }

  // An attained ratio above a certified bound means the bound is wrong — beyond rounding. The
  // ratio's rounding error is dominated by the cancellation in the grades, Q_j − Q̂_j: relative
  // error about eps·κ with κ = max_j max(|Q_j|, |Q̂_j|, |min_j|, |max_j|)/|Q_j − Q̂_j| at the
  // maximiser; the slack is 1e-9 + 100·eps·κ.
  auto slack = [&](const Vec& x, const Vec& xh) {
    if (x.size() != n || xh.size() != n) return 1e-9;
    const Vec q = model.premise_values(x), qh = model.premise_values(xh);
    double kappa = 1.0;
    for (Eigen::Index j = 0; j < q.size(); ++j) {
      double big = std::max(std::abs(q(j)), std::abs(qh(j)));
      if (static_cast<std::size_t>(j) < model.premises.size())
        big = std::max({big, std::abs(model.premises[static_cast<std::size_t>(j)].min),
                        std::abs(model.premises[static_cast<std::size_t>(j)].max)});
      const double diff = std::abs(q(j) - qh(j));
      if (diff > 0.0) kappa = std::max(kappa, big / diff);
    }
    return 1e-9 + 100.0 * std::numeric_limits<double>::epsilon() * kappa;
  };
  auto above = [](double lo, double up, double rel) { return lo > up * (1.0 + rel); };
  std::ostringstream msg;
  msg << "beta_req in [" << fmt(out.lower) << ", " << fmt(out.upper) << "]";
  if (out.upper > 0.0 && std::isfinite(out.upper)) msg << " (lower/upper = " << fmt(out.lower / out.upper) << ")";
  msg << ", upper from " << out.upper_source;
  if (out.structured_lower) {
    msg << "; structured beta_s in [" << fmt(*out.structured_lower) << ", "
        << (out.structured_upper ? fmt(*out.structured_upper) : std::string("none")) << "], residual ||D - H phi||/||D|| <= "
        << fmt(out.structured_residual);
  }
  msg << "; " << out.evaluations << " evaluations (" << settings.algorithm << " + LN_BOBYQA polish)";
  if (out.given_upper && above(out.lower, *out.given_upper, slack(out.x, out.x_hat))) {
    out.given_upper_contradicted = true;
    msg << "; the attained ratio exceeds the model file's beta_required = " << fmt(*out.given_upper);
  }
  if (out.given_structured && out.structured_lower &&
      above(*out.structured_lower, *out.given_structured, slack(out.structured_x, out.structured_x_hat))) {
    out.given_structured_contradicted = true;
    msg << "; the attained structured ratio exceeds the model file's mismatch.beta = " << fmt(*out.given_structured);
  }
  if (above(out.lower, out.upper, slack(out.x, out.x_hat)) ||
      (out.structured_lower && out.structured_upper &&
       above(*out.structured_lower, *out.structured_upper, slack(out.structured_x, out.structured_x_hat)))) {
    out.status = BetaBoundStatus::UpperBelowLower;
    msg << "; an attained ratio exceeds the certified bound: the bound is WRONG for this model";
  } else if (!std::isfinite(out.upper)) {
    out.status = BetaBoundStatus::NoCertifiedUpper;
  } else {
    out.status = BetaBoundStatus::Ok;
  }
  out.message = msg.str();
  out.time_s = seconds_since(t0) - waited;  // without the wait for β* (tolerable_beta)
  return out;
}

}  // namespace tsobs::synth
