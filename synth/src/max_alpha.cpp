// The largest decay rate by safeguarded Newton steps on the margin v(α) (max_alpha.hpp).

#include "tsobs/synth/max_alpha.hpp"

#include "tsobs/model/format.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <stdexcept>

namespace tsobs::synth {
namespace {

using Clock = std::chrono::steady_clock;

/// The coefficient c with which α enters block k as c·α·P in its (1,1) corner: 2 on a rule block,
/// 2T on a discrete observer's block, 0 on a bound block (α is not in it).
double alpha_coefficient(const Formulation& f, int k) {
  auto has = [k](const std::vector<int>& v) { return std::find(v.begin(), v.end(), k) != v.end(); };
  if (has(f.bound_blocks)) return 0.0;
  return has(f.discrete_blocks) ? 2.0 * f.sample_time : 2.0;
}

/// v'(α) = 2 Σ_i tr(Z11_i P) over the rule blocks (the dual point normalised by t's coefficient,
/// Σ_i tr Z_i = 1), and 2T tr(Z11 P) over the discrete observer's blocks, where α enters as
/// 2αT·P; NaN without a dual point.
double slope_of(const DesignRun& run) {
  const Formulation& f = run.formulation;
  const std::vector<Mat>& dual = run.result.dual;
  if (dual.size() != f.problem.blocks.size() || !run.has_design) return std::nan("");
  double s = 0.0;
  for (int k = 0; k < static_cast<int>(dual.size()); ++k)
    s += alpha_coefficient(f, k) * (dual[k].topLeftCorner(f.n, f.n).cwiseProduct(run.design.P)).sum();
  return s;
}

/// The largest α' >= α at which the probe's own point (P, W_i) still holds every rule block with
/// margin ε at t = 0 (NaN when it does not hold them at α itself, or without a design). α enters
/// the rule blocks as c·α·P in the (1,1) corner (c = 2, or 2T for the discrete observer's blocks,
/// as in slope_of), so with S_k = −M_k(α) − εI ≻ 0 the step δ = α' − α is the largest with
/// S_k − c δ·diag(P, 0) ⪰ 0: δ = 1 / (c λ_max(Lᵀ [S_k⁻¹]₁₁ L)), P = LLᵀ, over the blocks. A
/// generalized eigenvalue of the point, no solve: a lower bound on α* up to rounding, used as the
/// next probe where the probe gave no slope and as a floor under the Newton steps (the probe at
/// α' is then feasible by construction, its solve only has to confirm it and give a slope).
double achieved_alpha(const DesignRun& run, double alpha, double epsilon) {
  const Formulation& f = run.formulation;
  const double nan = std::nan("");
  if (!run.has_design || f.t_var < 0 || run.result.x.size() != f.problem.num_vars() || f.n <= 0) return nan;
  Vec x = run.result.x;
  x(f.t_var) = 0.0;
  const Eigen::LLT<Mat> lp(f.P_value(x));
  if (lp.info() != Eigen::Success) return nan;
  const Mat L = lp.matrixL();
  double delta = kInf;
  for (int k = 0; k < static_cast<int>(f.problem.blocks.size()); ++k) {
    const double c = alpha_coefficient(f, k);
    if (c == 0.0) continue;  // a bound block
    const Mat M = f.problem.blocks[k].evaluate(x);
    if (M.rows() < f.n) return nan;
    const Mat S = -M - epsilon * Mat::Identity(M.rows(), M.cols());
    const Eigen::LLT<Mat> ls(S);
    if (ls.info() != Eigen::Success) return nan;  // the point does not hold this block at α
    const Mat Sinv11 = ls.solve(Mat::Identity(M.rows(), f.n)).topRows(f.n);
    const Mat K = L.transpose() * Sinv11 * L;
    const double lam = Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (K + K.transpose()), Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
    if (lam > 0.0 && c > 0.0) delta = std::min(delta, 1.0 / (c * lam));
  }
  return std::isfinite(delta) ? alpha + delta : nan;
}

/// A start for the margin solve at α from an earlier probe's point x (solved at α0 =
/// f.alpha_fixed): its P and W_i blended with the default start x_default, (1 − w)·x +
/// w·x_default (both strictly inside the bound blocks, so the blend is), and the margin t set to
/// the worst rule block at α plus one, as default_start does. A block at α is its value at α0
/// plus c(α − α0)·diag(P, 0) (alpha_coefficient): no formulation is built for it.
Vec warm_start(const Formulation& f, const Vec& x, const Vec& x_default, double alpha, double weight) {
  Vec w = (1.0 - weight) * x + weight * x_default;
  w(f.t_var) = 0.0;
  const Mat P = f.P_value(w);
  double worst = -kInf;
  for (int k = 0; k < static_cast<int>(f.problem.blocks.size()); ++k) {
    const double c = alpha_coefficient(f, k);
    if (c == 0.0) continue;  // a bound block
    Mat M = f.problem.blocks[k].evaluate(w);
    M.topLeftCorner(f.n, f.n) += c * (alpha - f.alpha_fixed) * P;
    worst = std::max(worst, Eigen::SelfAdjointEigenSolver<Mat>(M, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff());
  }
  w(f.t_var) = worst + 1.0;
  return w;
}

/// What a margin solve at α says. Feasible: a point whose rule blocks hold with margin ε (as the
/// max-alpha problem poses them). Refuted: the margin optimum t* exceeds ε, so the dual point
/// bounds every design's λ_max above zero (or phase 1 found no point at all).
AlphaProbe classify(const DesignRun& run, double alpha, double epsilon, bool checked) {
  AlphaProbe p;
  p.alpha = alpha;
  p.status = run.result.status;
  p.iterations = run.result.iterations;
  const bool finished = p.status == SolveStatus::Optimal || p.status == SolveStatus::Feasible ||
                        p.status == SolveStatus::Unbounded;
  p.feasible = finished && run.has_design && run.design.margin >= epsilon;
  // A run that stalled near its optimum (Feasible) still has a dual point and a gap bound:
  // v(α) >= t − gap, and the slope of its dual is that of a nearby optimum.
  const bool has_dual = !run.result.dual.empty();
  if ((p.status == SolveStatus::Optimal || p.status == SolveStatus::Feasible) && run.has_design && has_dual) {
    p.value = run.objective;
    p.slope = slope_of(run);
  }
  // The claim t* > ε needs t − gap > ε. With a rigorous check to follow (checked: verify proves
  // the dual point's certificate, residual and rounding included), the complementarity is the
  // gap of the candidate: the check, not the residual allowance of the stopping rule (up to
  // BarrierOptions::residual_slack times the tolerance), decides.
  const double gap = checked && std::isfinite(run.result.complementarity) ? run.result.complementarity
                     : std::isfinite(run.result.gap_bound)                 ? run.result.gap_bound
                                                                           : 0.0;
  p.refuted = has_dual && ((p.status == SolveStatus::Infeasible && run.result.dual_phase1) ||
                           (std::isfinite(p.value) && p.value - gap > epsilon));
  return p;
}

}  // namespace

void AlphaSearchSettings::validate() const {
  if (!(rel_tol > 0.0) || !std::isfinite(rel_tol) || rel_tol >= 1.0)
    throw std::invalid_argument("alpha search rel_tol must be in (0, 1), got " + fmt(rel_tol));
  if (max_solves < 2) throw std::invalid_argument("alpha search max_solves must be >= 2, got " + std::to_string(max_solves));
  if (!(warm_weight > 0.0) || !(warm_weight <= 1.0))
    throw std::invalid_argument("alpha search warm_weight must be in (0, 1], got " + fmt(warm_weight));
}

AlphaSearch search_max_alpha(const TSModel& model, const DesignSettings& settings, const std::string& backend,
                             const SolverSettings& solver, const AlphaSearchSettings& search) {
  settings.validate();
  solver.validate();
  search.validate();
  if (settings.objective != Objective::MaxAlpha)
    throw std::invalid_argument("search_max_alpha: the objective must be max-alpha, got " +
                                std::string(to_string(settings.objective)));
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  DesignSettings fs = settings;
  fs.objective = Objective::Feasible;
  const double eps = settings.epsilon;
  AlphaSearch out;

  double lo = -1.0;   // the largest feasible α (< 0: none yet)
  double hi = kInf;   // the smallest refuted α
  double top = kInf;  // the smallest α not shown feasible (refuted or neither): the search stays below
  // Value v and slope v' at α_lo and at top (NaN where the solve gave none).
  double v_lo = std::nan(""), s_lo = std::nan(""), v_top = std::nan(""), s_top = std::nan("");
  double v_lo_prev = std::nan("");  // v at the feasible end before the current one
  double a_lo = std::nan("");  // the α the design at α_lo achieves (achieved_alpha; NaN: none)
  double root = std::nan("");  // the latest Newton prediction of α* from the feasible side
  double creep = 0.0;          // the step above α_lo once that prediction is used up
  std::vector<double> widths;  // top − α_lo after each probe
  std::vector<std::pair<double, Vec>> points;  // (α, x) of every probe that converged
  // Warm starts only on a bounded problem: with a bound lifted, the margin problem's optimal face
  // reaches out along the free scale of P or W_i, and a start taken from it leads the next solve
  // further out (measured: the pendulum with --bound-w none ended at a point whose rounding bound,
  // 6.8e-4 against a margin of 1.2e-6, kept the design from verifying; from the default start,
  // 1.3e-9).
  const bool bounded = settings.bound_p && settings.bound_w;
  const bool warm = search.warm_weight < 1.0 && bounded;
  Formulation base;                            // the first such probe's formulation
  Vec base_start;                              // and its default start
  // A probe only has to classify α and give a slope: its solve may stop once its gap is half
  // the margin the linear models of the ends predict there (at most 1e-3 relative, at least the
  // solver's own tolerance). A half, not a tenth: with warm starts the probes stop close to
  // their tolerance, and a tenth cost 5 % more iterations over the example and hard models
  // (encoder nominal 205 against 135) for the same verdicts; a probe whose margin the gap then
  // does not resolve is solved again (below).
  auto tolerance_at = [&](double alpha) {
    double v = kInf;
    if (std::isfinite(v_lo) && std::isfinite(s_lo)) v = std::min(v, std::abs(v_lo + s_lo * (alpha - lo)));
    if (std::isfinite(v_top) && std::isfinite(s_top)) v = std::min(v, std::abs(v_top + s_top * (alpha - top)));
    if (!std::isfinite(v)) return std::max(solver.tolerance, 1e-3);
    return std::clamp(0.5 * v / std::max(1.0, v), solver.tolerance, std::max(solver.tolerance, 1e-3));
  };
  // tolerance: NaN, the probe's own (tolerance_at); else this one.
  std::function<void(double, double)> probe = [&](double alpha, double tolerance) {
    fs.alpha = alpha;
    SolverSettings s = solver;
    s.tolerance = std::isnan(tolerance) ? tolerance_at(alpha) : tolerance;
    s.time_limit_s = std::max(1e-3, solver.time_limit_s - elapsed());
    if (solver.progress)  // the probe's solve, named by its α and counted from the search's start
      s.progress = [&, alpha, probe_no = out.probes.size() + 1](const SolveProgress& sp) {
        SolveProgress q = sp;
        q.stage = "alpha search, probe " + std::to_string(probe_no) + " at alpha = " + fmt(alpha, 8) + ", " + sp.stage;
        q.elapsed_s = elapsed();
        solver.progress(q);
      };
    // Every probe after the first starts from the point of the converged probe nearest in α
    // (warm_start).
    if (warm && !points.empty()) {
      const auto near = std::min_element(points.begin(), points.end(), [&](const auto& a, const auto& b) {
        return std::abs(a.first - alpha) < std::abs(b.first - alpha);
      });
      s.x0 = warm_start(base, near->second, base_start, alpha, search.warm_weight);
    }
    DesignRun run = solve_design(model, fs, backend, s);
    const Formulation& rf = run.formulation;
    // Only the points of solves that converged: a stalled or unbounded run's x may have run off
    // along a direction the bounds do not close (lifted bounds: P and W_i scale freely).
    if (run.result.status == SolveStatus::Optimal && rf.t_var >= 0 && run.result.x.size() == rf.problem.num_vars() &&
        run.result.x.allFinite()) {
      if (points.empty()) {  // the same blocks at every α but its α term (warm_start)
        base = rf;
        base_start = default_start(base, fs);  // its P and W_i part is the same at every α
      }
      points.emplace_back(alpha, run.result.x);
    }
    AlphaProbe p = classify(run, alpha, eps, static_cast<bool>(search.confirm_refutation));
    if (p.feasible) p.achieved = achieved_alpha(run, alpha, eps);
    if (p.refuted && search.confirm_refutation && !search.confirm_refutation(run, alpha)) {
      p.refuted = false;  // not shown feasible either: an upper end for the steps, not a certificate
      p.unconfirmed = true;
    }
    out.probes.push_back(p);
    out.iterations += p.iterations;
    // A refutation the check did not confirm, from a solve at a looser tolerance than the
    // solver's: its dual point was too inexact to prove on the run's bounds (their κ multiplies
    // its residual). Solved again at the solver's tolerance, once, before anything else.
    if (p.unconfirmed && s.tolerance > 100.0 * solver.tolerance && elapsed() < solver.time_limit_s &&
        static_cast<int>(out.probes.size()) < search.max_solves) {
      probe(alpha, solver.tolerance);
      return;
    }
    // A margin t* > ε that the probe's gap does not resolve (its tolerance came from the ends'
    // linear models, which overestimate v just above the kink at α*): solved again, once.
    // Without it the probe would only be "not shown feasible", and the bracket would close from
    // above by probes doubling away from it. Without a rigorous check the claim is judged on the
    // gap bound, which the stopping rule lets reach residual_slack times the tolerance
    // (classify): the re-solve's tolerance is a tenth of the measured margin over that.
    if (std::isnan(tolerance) && !p.feasible && !p.refuted && !p.unconfirmed && std::isfinite(p.value) &&
        p.value > eps && s.tolerance > solver.tolerance && elapsed() < solver.time_limit_s &&
        static_cast<int>(out.probes.size()) < search.max_solves) {
      // With a rigorous check to follow, on a bounded problem, at the solver's own tolerance: the
      // check needs a dual point that accurate anyway (measured: a re-solve at a tenth of the
      // margin was then unconfirmed and solved a third time on encoder nominal). With a bound
      // lifted, a solve that tight can run off along the free scale ("unbounded": no value, no
      // slope; measured on a C = 0 model, 9 → 14 probes), so there a tenth of the margin.
      const double slack = search.confirm_refutation ? 1.0 : std::max(1.0, solver.barrier.residual_slack);
      const double tenth = std::clamp(0.1 * (p.value - eps) / std::max(1.0, p.value) / slack, solver.tolerance,
                                      std::max(solver.tolerance, 0.1 * s.tolerance));
      probe(alpha, search.confirm_refutation && bounded ? solver.tolerance : tenth);
      return;
    }
    if (p.feasible && alpha > lo) {
      lo = alpha;
      v_lo_prev = v_lo;
      v_lo = p.value;
      s_lo = p.slope;
      a_lo = p.achieved;
      out.design = std::move(run);
    } else if (!p.feasible) {
      if (alpha < top) {
        top = alpha;
        v_top = p.value;
        s_top = p.slope;
      }
      if (p.refuted && alpha < hi) {
        hi = alpha;
        out.refuted = std::move(run);
      }
    }
    if (top < kInf) widths.push_back(top - std::max(lo, 0.0));
  };
  // v is nondecreasing with a kink at α*: steep on the feasible side, where P grows to its
  // bound, and nearly linear there close to the root; shallow on the refuted side. So the step is
  // Newton's from the feasible side (it overshoots at most a little, and its prediction is kept
  // until a new feasible slope replaces it; once the feasible end has passed it, the steps above
  // α_lo double from half the tolerance), else Newton's from the top end, else the secant
  // through both ends, else bisection (also when two probes have not halved the bracket). No
  // step goes below the α the feasible end's own point achieves (achieved_alpha), which is also
  // the step when none of the others applies. A step stays half the tolerance inside the bracket.
  auto next_alpha = [&](double width) {
    const double upper = std::min(top, settings.alpha_max);
    const double vt = 0.5 * eps;  // the target level, between v <= 0 and v > ε
    // Closed at the half-tolerance below the top end: the secant and the clamps land exactly
    // there when the root is just below it, and a probe there closes the bracket when feasible.
    // (Strictly below the top end itself: at α_lo = 0 the width underflows against it.)
    auto inside = [&](double a) { return a > lo && (upper == kInf || (a < upper && a <= upper - 0.5 * width)); };
    // Everything up to the α the feasible end's own point achieves is feasible (up to rounding):
    // no step goes below it, and bisection starts from it (when it is half a tolerance above
    // α_lo: a floor within rounding of α_lo would only repeat the probe).
    const double base = std::isfinite(a_lo) && a_lo > lo + 0.5 * width && inside(a_lo) ? a_lo : lo;
    if (std::isfinite(v_lo) && std::isfinite(s_lo) && s_lo > 0.0) {
      root = lo - (v_lo - vt) / s_lo;
      creep = 0.5 * width;
    }
    double next = std::nan("");
    // The creep trusts a prediction made at the current α_lo; a feasible end without a value or
    // slope (a solve that returned no dual point) leaves only a stale one, and creeping from it
    // would crawl up from α_lo in steps of the tolerance.
    const bool lo_predicts = std::isfinite(v_lo) && std::isfinite(s_lo);
    if (std::isfinite(root) && inside(root)) {
      next = root;
      // A root within the closing width above α_lo: the probe goes halfway between it and
      // α_lo + width, above the root by up to half a width, where v is clearly above ε (the kink
      // there makes v shallow but not flat), so that its refutation closes the bracket. At the
      // root itself v ≈ ε/2, in the band (0, ε] where a probe is neither feasible nor refutable
      // (measured: encoder nominal, one such probe and two more above it).
      if (root < lo + width && inside(0.5 * (root + lo + width))) next = 0.5 * (root + lo + width);
    } else if (std::isfinite(root) && root <= lo && lo_predicts) {
      next = lo + creep;
      creep *= 2.0;
    } else if (std::isfinite(v_top) && std::isfinite(s_top) && s_top > 0.0 && inside(top - (v_top - vt) / s_top)) {
      next = top - (v_top - vt) / s_top;  // from the refuted side it lands below the root
    } else if (std::isfinite(v_lo) && std::isfinite(v_top) && v_top > v_lo && top < kInf) {
      // Both Newton steps land outside: the secant through both ends (close to the root both
      // sides are nearly linear).
      next = std::clamp(lo + (top - lo) * (vt - v_lo) / (v_top - v_lo), lo + 0.5 * width,
                        std::max(lo + 0.5 * width, top - 0.5 * width));
    }
    if (base > lo && (!std::isfinite(next) || next < base)) next = base;
    // Two probes that have not halved the bracket (far from the root the two one-sided steps
    // can both make little progress): bisection.
    // Not while the Newton steps from the feasible side converge: a step that cut |v| at the
    // feasible end tenfold is in Newton's quadratic range, and its next root is taken (measured:
    // twist nominal, v_lo −97.7 → −1.40, where the bisection this rule took instead was refuted
    // and cost a probe).
    const bool converging = next == root && std::isfinite(v_lo_prev) && std::abs(v_lo) <= 0.1 * std::abs(v_lo_prev);
    const bool slow = !converging && top < kInf && widths.size() >= 3 && (top - lo) > 0.5 * widths[widths.size() - 3];
    // Bisection on a log scale while the bracket spans more than a factor 4 (α_max = 1e3 is
    // decades above typical rates: halving from it took ten probes to reach α* ≈ 2), linear after.
    if (!std::isfinite(next) || slow || !inside(next)) {
      next = upper == kInf ? std::max(2.0 * base, base + 1.0)
             : base > 0.0 && upper > 4.0 * base ? std::sqrt(base * upper)
                                                : 0.5 * (base + upper);
      if (!inside(next)) next = 0.5 * (lo + upper);
    }
    return std::min(next, settings.alpha_max);
  };
  auto out_of_time = [&] { return elapsed() >= solver.time_limit_s; };

  probe(0.0, std::nan(""));
  if (lo < 0.0)
    out.message = hi == 0.0 ? "no design at alpha = 0: the dual point refutes every alpha >= 0"
                            : "alpha = 0 was neither feasible nor refuted (" +
                                  std::string(to_string(out.probes.back().status)) + ")";
  int tries_above = 0;  // probes above an unrefuted top end (see below)
  constexpr int kTriesAbove = 12;
  while (lo >= 0.0) {
    const double width = search.rel_tol * std::max(lo, 1e-12);
    if (hi - lo <= width) break;  // closed: both ends classified within the tolerance
    double next;
    if (top - lo <= width) {
      // Closed below a point that is neither feasible nor refuted (0 < v <= ε, a stalled solve,
      // or a refutation the check did not confirm: just above α* the margin t* is smaller than
      // what the certificate's rounding and residual terms, times the bounds, allow to prove).
      // Probes half the tolerance above it and then twice as far each time, up to 1024 times
      // the tolerance; the interval stays [α_lo, α_hi] (wider) or its upper end unknown when
      // none refutes.
      if (tries_above >= kTriesAbove || top >= hi) break;
      next = top + 0.5 * width * std::pow(2.0, tries_above++);
      if (next >= hi) break;
    } else if (static_cast<int>(out.probes.size()) >= search.max_solves || out_of_time()) {
      out.stopped = true;
      break;
    } else if (lo >= settings.alpha_max) {
      out.at_cap = true;
      break;
    } else {
      next = next_alpha(width);
    }
    probe(next, std::nan(""));
  }
  if (lo >= 0.0) out.alpha_lo = lo;
  if (hi < kInf) out.alpha_hi = hi;
  if (lo >= 0.0)
    out.message = "alpha in [" + fmt(out.alpha_lo, 10) + ", " + (hi < kInf ? fmt(hi, 10) : std::string("unknown")) +
                  "] after " + std::to_string(out.probes.size()) + " margin solves" +
                  (out.at_cap ? " (alpha_max reached: the supremum may be larger)" : "") +
                  (out.stopped ? " (stopped by the solve or time limit before the bracket closed)" : "");
  out.time_s = elapsed();
  return out;
}

}  // namespace tsobs::synth
