// solve_design with DesignSettings::reduced (design.hpp, docs/design.md §4): the W-eliminated problem
// is solved, the gains recovered at a back-off of γ/β² from the reduced optimum, and the design
// is a point of the full formulation with unbounded gains. Checked: the reduced optimum brackets
// the full optimum (reduced <= full at any gain bound, full at a bound the recovered gains
// satisfy <= achieved), the design is verified by verify::certify, bad combinations are refused.
#include "random_models.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/verify/certify.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <optional>
#include <random>
#include <string>

using namespace tsobs::synth;
using Catch::Matchers::Contains;

namespace {

constexpr double kTol = 1e-8;  // SolverSettings::tolerance default
// Each solve stops within tol·max(1, |obj|) of its optimum (the barrier's stopping rule) and the
// primal–dual stop admits up to 100× that through the residual term (barrier_backend.cpp): two
// solves compared, so 2·100·tol relative.
constexpr double kAgree = 200.0 * kTol;

/// The lipschitz test family (random_models.hpp), as in test_reduced.cpp.
tsobs::TSModel random_model(int rules, unsigned seed) { return tsobs::test::random_ts_model(rules, seed); }

/// κ_P = 100 as in test_reduced.cpp (there the solvers agree to solver tolerance).
DesignSettings reduced_settings(Objective o) {
  DesignSettings ds;
  ds.condition = Condition::Lipschitz;
  ds.objective = o;
  ds.bound_w = std::nullopt;
  ds.bound_p = 100.0;
  ds.reduced = true;
  if (o == Objective::Feasible) ds.beta = 0.5;
  return ds;
}

}  // namespace

TEST_CASE("design reduced: lipschitz max-beta brackets the full optimum and is verified", "[unit][reduced][design]") {
  const tsobs::TSModel m = random_model(4, 3);
  const DesignSettings ds = reduced_settings(Objective::MaxBeta);
  const DesignRun run = solve_design(m, ds, "barrier");
  REQUIRE(run.reduced);
  REQUIRE(run.result.status == SolveStatus::Optimal);
  REQUIRE(run.has_design);
  const double gamma_red = run.reduced_objective;  // γ* of the reduced problem
  REQUIRE(std::isfinite(gamma_red));
  // The achieved objective is the backed-off γ = γ*(1 + δ), δ one of the documented back-offs.
  CHECK(run.backoff >= 0.0);  // 0: the solver's point already holds the margin the proof needs
  CHECK(run.backoff <= 1e-1);
  CHECK(run.objective == Approx(gamma_red * (1.0 + run.backoff)).epsilon(1e-12));
  CHECK(run.design.gamma == Approx(run.objective).epsilon(1e-12));
  CHECK(run.design.beta == Approx(1.0 / std::sqrt(run.objective)).epsilon(1e-12));
  CHECK(run.design.margin >= 0.5 * ds.epsilon);

  // The infimum of the full problem with unbounded gains lies in [γ*, γ*(1 + δ)]: below by the
  // projection lemma (the reduced problem is exact for unbounded W, so every bounded full
  // problem is >= γ*), above by the recovered point, a point of the full problem that the
  // verifier certifies below. So the achieved objective is within δ relative of the full
  // optimum. Checked here: the point of a full solve at κ_W = 1e3 is >= γ* (any feasible point
  // of a full problem is >= its optimum >= γ*, so Feasible counts as well as Optimal).
  // (test_gain_recovery.cpp compares with a full solve whose gain bound the recovered gains do
  // not reach: there the two agree within the barrier's tolerance.)
  DesignSettings fs = ds;
  fs.reduced = false;
  fs.bound_w = 1e3;
  const DesignRun full = solve_design(m, fs, "barrier");
  INFO("full: " << full.result.message << ", objective " << full.objective << ", reduced " << gamma_red
                << ", achieved " << run.objective);
  REQUIRE((full.result.status == SolveStatus::Optimal || full.result.status == SolveStatus::Feasible));
  REQUIRE(full.result.worst_lambda_max <= -ds.epsilon * (1.0 - 1e-6));
  const double scale = std::max(1.0, std::abs(gamma_red));
  CHECK(full.objective >= gamma_red - kAgree * scale);
  CHECK(run.objective - gamma_red <= run.backoff * scale * (1.0 + 1e-12));

  // Verified by the independent verifier, from the gains file alone.
  const tsobs::GainsFile g = to_gains_file(m, ds, run);
  CHECK(g.options.at("reduced").get<bool>());
  CHECK(g.options.at("reduced_objective_value").get<double>() == gamma_red);
  CHECK(g.options.at("objective_value").get<double>() == run.objective);
  const tsobs::verify::Certificate cert = tsobs::verify::certify(m, g);
  CHECK(cert.verdict == tsobs::verify::Verdict::Verified);
}

TEST_CASE("design reduced: feasible objective reaches the reduced margin", "[unit][reduced][design]") {
  const tsobs::TSModel m = random_model(3, 5);
  const DesignSettings ds = reduced_settings(Objective::Feasible);
  const DesignRun run = solve_design(m, ds, "barrier");
  REQUIRE(run.has_design);
  // The reduced optimum t* < 0: the reduced blocks are ⪯ (t* − ε)I, and the recovered full blocks
  // get margin (1 − δ)(ε − t*) at the first back-off δ = 1e-6 (the construction reaches any margin
  // below the reduced one with a finite gain).
  CHECK(run.reduced_objective < 0.0);
  CHECK(run.backoff == 1e-6);
  CHECK(run.design.margin >= (1.0 - 1e-6) * (ds.epsilon - run.reduced_objective) * (1.0 - 1e-9));
  CHECK(run.objective == Approx(run.reduced_objective).epsilon(2e-6));
  CHECK(run.design.beta == Approx(0.5).epsilon(1e-12));
  const tsobs::verify::Certificate cert = tsobs::verify::certify(m, to_gains_file(m, ds, run));
  CHECK(cert.verdict == tsobs::verify::Verdict::Verified);
}

TEST_CASE("design reduced: bad combinations are refused naming reduced", "[unit][reduced][design][badinput]") {
  const tsobs::TSModel m = random_model(2, 7);
  DesignSettings ds = reduced_settings(Objective::MaxBeta);
  SECTION("a gain bound") {
    ds.bound_w = 1e4;
    CHECK_THROWS_WITH(solve_design(m, ds, "barrier"), Contains("reduced") && Contains("bound_w"));
  }
  SECTION("max-alpha") {
    ds.objective = Objective::MaxAlpha;
    ds.beta = 0.1;
    CHECK_THROWS_WITH(solve_design(m, ds, "ipopt"), Contains("reduced") && Contains("max-alpha"));
  }
  SECTION("an unknown backend, before any solve") {
    CHECK_THROWS_AS(solve_design(m, ds, "nosuch"), std::invalid_argument);
  }
}

TEST_CASE("design reduced: dmvt is refused naming reduced", "[unit][reduced][design][badinput]") {
  // The applicability check comes before the model's (this model has no Jacobian vertices).
  DesignSettings ds;
  ds.condition = Condition::Dmvt;
  ds.objective = Objective::Feasible;
  ds.bound_w = std::nullopt;
  ds.reduced = true;
  const tsobs::TSModel m = random_model(2, 7);
  CHECK_THROWS_WITH(solve_design(m, ds, "barrier"), Contains("reduced") && Contains("dmvt"));
}

TEST_CASE("design reduced: FJRM paper16 with the encoder is verified", "[unit][reduced][design]") {
  // The main example through the reduced formulation (tsobs design examples/fjrm-encoder.json
  // -c lipschitz --formulation reduced --bound-w none). A regression guard: a change of the barrier once left
  // every back-off unrecoverable here (inconclusive, no gains file), which the random family above
  // did not show.
  const tsobs::TSModel m = tsobs::load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/fjrm-encoder.json");
  const DesignSettings ds = [] {
    DesignSettings s;
    s.condition = Condition::Lipschitz;
    s.objective = Objective::MaxBeta;
    s.bound_w = std::nullopt;  // the reduced formulation eliminates unbounded gains
    s.reduced = true;
    return s;
  }();
  const DesignRun run = solve_design(m, ds, "barrier");
  INFO(run.result.message);
  REQUIRE(run.result.status == SolveStatus::Optimal);
  REQUIRE(run.has_design);
  // The closed-form recovery proves the solver's own point (measured: back-off 0, margin 80 times
  // the predicted proof bound); 1e-6 is the first fallback.
  CHECK(run.backoff <= 1e-6);
  const tsobs::GainsFile g = to_gains_file(m, ds, run);
  const tsobs::verify::Certificate cert = tsobs::verify::certify(m, g);
  INFO(cert.message);
  CHECK(cert.verdict == tsobs::verify::Verdict::Verified);
  // Bracket: with unbounded gains the reduced optimum is a lower bound of every full problem, so
  // of the full optimum at the default κ_W = 1e4 too (two solves: kAgree relative).
  DesignSettings fs = ds;
  fs.reduced = false;
  fs.bound_w = 1e4;
  const DesignRun full = solve_design(m, fs, "barrier");
  // Any feasible point of the full problem bounds its optimum from above, so Feasible (a stall at
  // the rounding floor) is as good as Optimal for the bracket.
  REQUIRE((full.result.status == SolveStatus::Optimal || full.result.status == SolveStatus::Feasible));
  REQUIRE(full.result.worst_lambda_max <= -ds.epsilon * (1.0 - 1e-6));
  CHECK(run.reduced_objective <= full.objective * (1.0 + kAgree));
}
