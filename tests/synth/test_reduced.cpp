// Unit tests of the reduced formulation (synth/src/reduced.cpp, docs/design.md §4): the projected
// blocks are N_Vᵀ M_i N_V, the reduced optimum is the full optimum with unbounded gains
// (reduced <= full at every gain bound κ_W, and the recovered gains attain it), the
// recovered gains make every full block negative definite, bad input, and solve times. The
// closed-form recovery itself is tested in test_gain_recovery.cpp.
#include "random_models.hpp"
#include "tsobs/synth/backend.hpp"
#include "tsobs/synth/conditions.hpp"
#include "tsobs/synth/reduced.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <string>
#include <vector>

using namespace tsobs::synth;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kTol = 1e-8;  // SolverSettings::tolerance default
// Two solves, each within tol·max(1, |obj|) of its optimum (the barrier's stopping rule), plus
// inexact centring: 10·tol per solve.
constexpr double kAgree = 20.0 * kTol;

tsobs::TSModel random_model(int rules, unsigned seed) { return tsobs::test::random_ts_model_with_mismatch(rules, seed); }

/// κ_P = 100 rather than the default 1e4: with the gains eliminated the optimum drives cond(P)
/// up to the bound (8e3 at κ_P = 1e4 on the 4-rule problem), where SDPA, CSDP and the barrier
/// agree to 1e-5 only; at κ_P = 100 they agree to 1e-7 (SDPA's own tolerance) and the barrier's
/// two algorithms to 3e-9, which is what a solver-tolerance comparison needs.
DesignSettings settings_for(Condition c, Objective o, std::optional<double> bound_w) {
  DesignSettings ds;
  ds.condition = c;
  ds.objective = o;
  ds.bound_w = bound_w;
  ds.bound_p = 100.0;
  if (o != Objective::MaxBeta && c != Condition::Nominal) ds.beta = 0.5;
  return ds;
}

double objective_var(const Formulation& f, const Vec& x) {
  if (f.gamma_var >= 0) return x(f.gamma_var);
  if (f.beta2_var >= 0) return x(f.beta2_var);
  return x(f.t_var);
}

SolveResult solve(const Formulation& f, const DesignSettings& ds) {
  SolverSettings s;
  s.x0 = default_start(f, ds);
  return make_backend("barrier")->solve(f.problem, s);
}

/// The full problem's x for P, the scalar and the recovered W_i.
Vec full_point(const Formulation& full, const Mat& P, const std::vector<Mat>& W, double scalar) {
  Vec x = Vec::Zero(full.problem.num_vars());
  for (int a = 0; a < full.n; ++a)
    for (int b = 0; b <= a; ++b)
      if (full.P_index[a][b] >= 0) x(full.P_index[a][b]) = P(a, b);
  for (std::size_t i = 0; i < W.size(); ++i)
    for (int a = 0; a < full.n; ++a)
      for (int j = 0; j < full.p; ++j) x(full.W_index[i][a][j]) = W[i](a, j);
  if (full.gamma_var >= 0) x(full.gamma_var) = scalar;
  if (full.beta2_var >= 0) x(full.beta2_var) = scalar;
  if (full.t_var >= 0) x(full.t_var) = scalar;
  return x;
}

}  // namespace

TEST_CASE("reduced: block sizes and variables", "[unit][reduced]") {
  const tsobs::TSModel m = random_model(4, 3);
  const Formulation red = build_reduced_formulation(m, settings_for(Condition::Lipschitz, Objective::MaxBeta, std::nullopt));
  // 21 entries of P and γ, whatever r; rule blocks 2n − p = 10, then P ⪰ I and P ⪯ κ_P I.
  CHECK(red.problem.num_vars() == 22);
  REQUIRE(red.problem.blocks.size() == 6);
  for (int i = 0; i < 4; ++i) CHECK(red.problem.blocks[i].size == 10);
  CHECK(red.bound_blocks.size() == 2);
  CHECK(red.W_index.empty());
  CHECK(red.gamma_var >= 0);
}

TEST_CASE("reduced: the blocks are N_Vᵀ M_i N_V", "[unit][reduced]") {
  // At any point (feasible or not), the reduced block equals the projection of the full block:
  // an independent check of the coefficient projection (dense evaluation on both sides).
  const tsobs::TSModel m = random_model(3, 9);
  const DesignSettings ds = settings_for(Condition::Lipschitz, Objective::MaxBeta, std::nullopt);
  const Formulation full = build_formulation(m, ds);
  const Formulation red = build_reduced_formulation(m, ds);
  std::mt19937 rng(1);
  std::normal_distribution<double> g;
  Vec xf(full.problem.num_vars());
  for (int j = 0; j < xf.size(); ++j) xf(j) = g(rng);
  Vec xr(red.problem.num_vars());
  for (int a = 0; a < full.n; ++a)
    for (int b = 0; b <= a; ++b) xr(red.P_index[a][b]) = xf(full.P_index[a][b]);
  xr(red.gamma_var) = xf(full.gamma_var);
  Eigen::JacobiSVD<Mat> svd(m.C, Eigen::ComputeFullV);
  const Mat NC = svd.matrixV().rightCols(4);
  Mat NV = Mat::Zero(12, 10);
  NV.topLeftCorner(6, 4) = NC;
  NV.bottomRightCorner(6, 6).setIdentity();
  for (int i = 0; i < 3; ++i) {
    const Mat projected = NV.transpose() * full.problem.blocks[i].evaluate(xf) * NV;
    const Mat reduced = red.problem.blocks[i].evaluate(xr);
    // Same products in another order: rounding of 12-term sums of O(10) entries.
    CHECK((projected - reduced).cwiseAbs().maxCoeff() <= 1e3 * std::numeric_limits<double>::epsilon() *
                                                            std::max(1.0, projected.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("reduced: optimum = full optimum with unbounded gains, gains recovered", "[unit][reduced]") {
  struct Case {
    Condition condition;
    Objective objective;
  };
  const Case c = GENERATE(Case{Condition::Lipschitz, Objective::MaxBeta}, Case{Condition::Structured, Objective::MaxBeta},
                          Case{Condition::Nominal, Objective::Feasible});
  INFO("condition " << to_string(c.condition) << ", objective " << to_string(c.objective));
  const tsobs::TSModel m = random_model(4, 17);
  const DesignSettings ds = settings_for(c.condition, c.objective, std::nullopt);
  const Formulation red = build_reduced_formulation(m, ds);
  const SolveResult rr = solve(red, ds);
  INFO(rr.message);
  REQUIRE(rr.status == SolveStatus::Optimal);
  const double reduced_opt = rr.objective;

  // (1) Every full point projects onto a reduced one: reduced <= full at any gain bound κ_W, for
  //     any strictly feasible full point (so a Feasible status, a point without an optimality
  //     claim, is as good here), and the full optimum decreases towards it as κ_W is relaxed.
  std::vector<SolveResult> full_runs;
  for (double kw : {1e2, 1e3}) {
    const DesignSettings dsb = settings_for(c.condition, c.objective, kw);
    const SolveResult fr = solve(build_formulation(m, dsb), dsb);
    INFO("kW = " << kw << ": " << fr.message);
    REQUIRE((fr.status == SolveStatus::Optimal || fr.status == SolveStatus::Feasible));
    CHECK(fr.worst_lambda_max < -ds.epsilon);
    CHECK(fr.objective >= reduced_opt - kAgree * std::max(1.0, std::abs(reduced_opt)));
    full_runs.push_back(fr);
  }
  if (full_runs[0].status == SolveStatus::Optimal && full_runs[1].status == SolveStatus::Optimal)
    CHECK(full_runs[1].objective <= full_runs[0].objective + kAgree * std::max(1.0, std::abs(full_runs[0].objective)));
  std::printf("reduced %-10s %-9s r=4: reduced optimum %.10g, full %.10g (kW = 1e2, %s), %.10g (kW = 1e3, %s)\n",
              to_string(c.condition), to_string(c.objective), reduced_opt, full_runs[0].objective,
              to_string(full_runs[0].status), full_runs[1].objective, to_string(full_runs[1].status));

  // (2) The recovered gains put the reduced optimum's P, with the scalar backed off by a relative
  //     kBackOff, into the full problem with every rule block ⪯ −εI: the full problem with
  //     unbounded gains comes within kBackOff of the reduced optimum, for any kBackOff > 0, with
  //     gains that stay bounded as kBackOff → 0 (the construction of reduced.hpp). So the two
  //     optima are equal.
  constexpr double kBackOff = 1e-4;
  const Mat P = red.P_value(rr.x);
  double scalar = objective_var(red, rr.x);
  if (c.objective == Objective::MaxBeta) scalar *= c.condition == Condition::Lipschitz ? 1.0 + kBackOff : 1.0 - kBackOff;
  const double gb2 = c.condition == Condition::Lipschitz
                         ? (red.gamma_var >= 0 ? scalar : 1.0 / (*ds.beta * *ds.beta))
                         : (red.beta2_var >= 0 ? scalar : (ds.beta ? *ds.beta * *ds.beta : 0.0));
  if (c.objective == Objective::Feasible) {
    // The gains target the margin ε itself; the reduced optimum t* < 0 leaves room.
    REQUIRE(scalar < 0.0);
  }
  const GainRecovery rec = recover_reduced_gains(m, ds, P, gb2, ds.alpha);
  INFO(rec.why);
  REQUIRE(rec.ok);
  const std::vector<Mat> W = rec.gains();
  REQUIRE(W.size() == 4);
  const Formulation full = build_formulation(m, ds);
  const Vec xf = full_point(full, P, W, c.objective == Objective::Feasible ? 0.0 : scalar);
  // The recovery builds each block ⪯ −μ_i I with μ_i >= ε, so the check is λ_max < −ε up to the
  // rounding of evaluating the block: an entry
  // sums at most K = #coefficients terms, so |fl(M) − M| <= γ_K·T entrywise with
  // T = Σ |coef·x|, and the eigensolver adds about size·u·‖M‖; in the 2-norm
  // rho = (K + size)·u·(‖T‖_F + ‖M‖_F) (u = eps/2, γ_K ≈ K·u), a bound, not a tolerance picked
  // to pass. It is 1e-9 or less for gains up to ~1e4 and grows with them.
  constexpr double u = 0.5 * std::numeric_limits<double>::epsilon();
  double worst_excess = -kInf, worst = -kInf, rho_max = 0.0, gain = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Block& blk = full.problem.blocks[k];
    const Mat M = blk.evaluate(xf);
    Mat T = Mat::Zero(blk.size, blk.size);
    for (const Coef& cf : blk.coefs) T(cf.row, cf.col) += std::abs(cf.value * (cf.var < 0 ? 1.0 : xf(cf.var)));
    const double rho = (static_cast<double>(blk.coefs.size()) + blk.size) * u * (T.norm() + M.norm());
    Eigen::SelfAdjointEigenSolver<Mat> es(M, Eigen::EigenvaluesOnly);
    const double lmax = es.eigenvalues().maxCoeff();
    worst = std::max(worst, lmax);
    worst_excess = std::max(worst_excess, lmax + ds.epsilon - rho);
    rho_max = std::max(rho_max, rho);
    gain = std::max(gain, W[k].norm());
  }
  std::printf("reduced %-10s recovered gains: max ||W_i|| = %.3g, worst full rule block lambda_max = %.10g "
              "(rounding bound %.2g)\n",
              to_string(c.condition), gain, worst, rho_max);
  CHECK(worst_excess < 0.0);  // λ_max < −ε + rho for every block
  // And the margin is resolved against that rounding: the recovery aims every block at 20 times
  // its predicted proof bound (reduced.hpp), which covers rho.
  CHECK(-worst > 10.0 * rho_max);
  // And P's bound blocks (after the 4 rule blocks) hold with their margin: their entries are
  // P's, O(1e2) at most, so rounding is far below ε here.
  for (std::size_t k = 4; k < full.problem.blocks.size(); ++k) {
    Eigen::SelfAdjointEigenSolver<Mat> es(full.problem.blocks[k].evaluate(xf), Eigen::EigenvaluesOnly);
    INFO("block " << full.problem.blocks[k].name);
    CHECK(es.eigenvalues().maxCoeff() < -ds.epsilon);
  }
}

TEST_CASE("reduced: bad input", "[unit][reduced][badinput]") {
  const tsobs::TSModel m = random_model(2, 5);
  SECTION("a gain bound") {
    CHECK_THROWS_WITH(build_reduced_formulation(m, settings_for(Condition::Lipschitz, Objective::MaxBeta, 1e4)),
                      Contains("bound_w"));
  }
  SECTION("a common gain (dmvt)") {
    tsobs::TSModel mv = m;
    mv.jacobian_vertices = m.A;
    CHECK_THROWS_WITH(build_reduced_formulation(mv, settings_for(Condition::Dmvt, Objective::Feasible, std::nullopt)),
                      Contains("dmvt"));
  }
  SECTION("the bilinear max-alpha") {
    CHECK_THROWS_WITH(build_reduced_formulation(m, settings_for(Condition::Nominal, Objective::MaxAlpha, std::nullopt)),
                      Contains("max-alpha"));
  }
  SECTION("recovery: P of the wrong size, and a P for which no gain exists") {
    const DesignSettings ds = settings_for(Condition::Lipschitz, Objective::MaxBeta, std::nullopt);
    CHECK_THROWS_WITH(recover_reduced_gains(m, ds, Mat::Identity(5, 5), 1.0, 0.0), Contains("P is 5x5"));
    // γ → 0 makes P²/γ dominate: the reduced block cannot hold, an outcome (not bad input).
    const GainRecovery rec = recover_reduced_gains(m, ds, Mat::Identity(6, 6), 1e-6, 0.0);
    CHECK_FALSE(rec.ok);
    CHECK_THAT(rec.why, Contains("rule 1") && Contains("reduced block's margin"));
  }
}

namespace {

/// require_optimal: the visible sizes must converge; at r >= 256 the barrier's primal–dual run
/// can stall short of 1e-8 and end with a strictly feasible point and a rigorous but larger gap
/// bound (status Feasible, see barrier_backend.cpp): the timing case reports it.
void time_reduced(int rules, bool require_optimal) {
  const tsobs::TSModel m = random_model(rules, 2024);
  const DesignSettings ds = settings_for(Condition::Lipschitz, Objective::MaxBeta, std::nullopt);
  const Formulation red = build_reduced_formulation(m, ds);
  const SolveResult r = solve(red, ds);
  INFO(r.message);
  std::printf("reduced lipschitz max-beta n=6 p=2 r=%4d: %s %.3f s  %d steps  gamma* = %.10g  vars = %d\n", rules,
              to_string(r.status), r.time_s, r.iterations, r.x.size() ? r.x(red.gamma_var) : kInf,
              red.problem.num_vars());
  if (require_optimal) REQUIRE(r.status == SolveStatus::Optimal);
  else REQUIRE((r.status == SolveStatus::Optimal || r.status == SolveStatus::Feasible));
  CHECK(r.worst_lambda_max < -ds.epsilon);
}

}  // namespace

TEST_CASE("reduced: lipschitz solve times", "[unit][reduced]") {
  time_reduced(16, true);
  time_reduced(64, true);
}

TEST_CASE("reduced: lipschitz solve times at r = 256, 1024", "[.][reduced-timing]") {
  time_reduced(256, false);
  time_reduced(1024, false);
}
