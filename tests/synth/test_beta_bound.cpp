// Unit tests of the β mismatch bound (synth/src/beta_bound.cpp, docs/design.md §5): analytic
// suprema on hand-made linear-premise models, reproducibility, lower <= upper, the FJRM's closed
// form, detection of a wrong "certified" bound, bad input.
#include "tsobs/synth/beta_bound.hpp"

#include "tsobs/model/fjrm.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>

using namespace tsobs;
using namespace tsobs::synth;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinRel;

namespace {

/// Two rules, one premise Q = x1 ∈ [−1, 1] on the box [−1, 1]², A_2 − A_1 = D = [1 2; 0 1],
/// common B. Δ = (h_2 − ĥ_2) D x = (e1/2) D x, so ‖Δ‖/‖e‖ = |e1|/(2‖e‖)·‖Dx‖ and
///   sup = max_box ‖Dx‖/2 = ‖(3, 1)‖/2 = √10/2, attained at x = (1, 1), e ∥ (1, 0).
/// The linear-premise bound is 2‖c‖/(max − min)·‖|D|/2·(1, 1)‖ = ‖(1.5, 0.5)‖ = √10/2 too.
TSModel two_rule_model() {
  TSModel m;
  m.name = "two-rule";
  m.states = {"x1", "x2"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  Mat A1(2, 2), D(2, 2);
  A1 << -1.0, 0.0, 0.0, -2.0;
  D << 1.0, 2.0, 0.0, 1.0;
  m.A = {A1, A1 + D};
  m.B = {Mat::Ones(2, 1), Mat::Ones(2, 1)};
  m.C = Mat(1, 2);
  m.C << 1.0, 0.0;
  Premise q;
  q.name = "Q";
  q.min = -1.0;
  q.max = 1.0;
  q.coeffs = Vec(2);
  q.coeffs << 1.0, 0.0;
  q.depends_on = {0};
  m.premises = {q};
  Box d;
  d.lo = Vec::Constant(2, -1.0);
  d.hi = Vec::Constant(2, 1.0);
  m.domain = d;
  return m;
}

/// A premise the bound does not cover: Q = x1² from a plant (no coeffs).
class SquarePremisePlant final : public Plant {
 public:
  explicit SquarePremisePlant(const TSModel& m) : m_(m) {}
  int states() const override { return 2; }
  int inputs() const override { return 1; }
  Vec f(const Vec& x, const Vec& u) const override { return m_.ts_rhs(x, u); }
  Mat jacobian(const Vec&, const Vec&) const override { return Mat::Zero(2, 2); }
  Vec premises(const Vec& x) const override { return Vec::Constant(1, x(0) * x(0)); }

 private:
  TSModel m_;  // copy without plant: its ts_rhs uses coeffs, not this premise (f is unused here)
};

/// The search with its whole budget: these tests measure how close it gets to the supremum, so
/// the default stop within tight_relative = 1e-3 of the certified bound is turned off.
BetaBoundSettings exhaustive() {
  BetaBoundSettings s;
  s.tight_relative = 0.0;
  return s;
}

}  // namespace

TEST_CASE("beta bound: defaults are valid and the result starts as not run", "[unit][beta]") {
  CHECK_NOTHROW(BetaBoundSettings{}.validate());
  for (double bad : {-1e-3, 1.0, std::numeric_limits<double>::quiet_NaN()}) {
    BetaBoundSettings s;
    s.tight_relative = bad;
    CHECK_THROWS_WITH(s.validate(), Catch::Contains("tight_relative"));
  }
  BetaBound b;
  CHECK(b.status == BetaBoundStatus::NotRun);
  CHECK(std::string(to_string(b.status)) == "not_run");
}

TEST_CASE("beta bound: two-rule linear premise, analytic supremum", "[unit][beta]") {
  const TSModel m = two_rule_model();
  const double sup = std::sqrt(10.0) / 2.0;
  // The bound is a closed formula here: only rounding separates it from √10/2.
  const auto ub = linear_premise_beta_upper(m);
  REQUIRE(ub);
  CHECK_THAT(*ub, WithinRel(sup, 1e-14));

  const BetaBound b = compute_beta_bound(m, exhaustive());
  INFO(b.message);
  CHECK(b.status == BetaBoundStatus::Ok);
  CHECK_THAT(b.upper, WithinRel(sup, 1e-14));
  // The supremum is attained (not only approached): DIRECT plus the BOBYQA polish reach the
  // corner x = (1, 1) to within their xtol; 1e-4 is far above that and far below any design use.
  CHECK_THAT(b.lower, WithinRel(sup, 1e-4));
  CHECK(b.lower <= b.upper * (1.0 + 1e-9));
  REQUIRE(b.x.size() == 2);
  REQUIRE(b.x_hat.size() == 2);
  CHECK(m.domain->contains(b.x));
  CHECK(m.domain->contains(b.x_hat));
  CHECK(std::abs(std::abs(b.x(0)) - 1.0) < 1e-3);  // the maximiser is a corner ±(1, 1)
  CHECK(b.evaluations > 0);
  CHECK_FALSE(b.structured_lower);  // no mismatch in this model
}

TEST_CASE("beta bound: the default search stops within tight_relative of the certified bound", "[unit][beta]") {
  const TSModel m = two_rule_model();
  const BetaBound full = compute_beta_bound(m, exhaustive());
  const BetaBound quick = compute_beta_bound(m);
  INFO(quick.message);
  CHECK(quick.status == BetaBoundStatus::Ok);
  CHECK(quick.upper == full.upper);  // the certified bound does not depend on the search
  // Stopped as soon as a ratio >= upper·(1 − 1e-3) was attained: never below that, never above
  // the certified bound (beyond the slack of compute_beta_bound's own check), fewer evaluations.
  CHECK(quick.lower >= quick.upper * (1.0 - BetaBoundSettings{}.tight_relative));
  CHECK(quick.lower <= quick.upper * (1.0 + 1e-9));
  CHECK(quick.evaluations < full.evaluations);
  // Seeded and counted by evaluations: the same settings give the same point.
  const BetaBound again = compute_beta_bound(m);
  CHECK(again.lower == quick.lower);
  CHECK(again.evaluations == quick.evaluations);
}

TEST_CASE("beta bound: rule-dependent B searches the input", "[unit][beta]") {
  // Same A in both rules, B_2 − B_1 = (b, 0)ᵀ: Δ = (e1/2)(b u, 0), sup = |b|·max|u|/2 = 3/2·2/2.
  TSModel m = two_rule_model();
  m.A[1] = m.A[0];
  m.B[1] = m.B[0];
  m.B[1](0, 0) += 1.5;
  SECTION("without an input range it is bad input") {
    CHECK_THROWS_WITH(compute_beta_bound(m), Catch::Contains("input_range"));
  }
  SECTION("with the input range [-2, 1]") {
    Box ur;
    ur.lo = Vec::Constant(1, -2.0);
    ur.hi = Vec::Constant(1, 1.0);
    m.input_range = ur;
    const double sup = 1.5 * 2.0 / 2.0;
    const BetaBound b = compute_beta_bound(m, exhaustive());
    INFO(b.message);
    CHECK(b.status == BetaBoundStatus::Ok);
    CHECK_THAT(b.upper, WithinRel(sup, 1e-14));
    CHECK_THAT(b.lower, WithinRel(sup, 1e-4));  // as above: attained, polish tolerance
    REQUIRE(b.u.size() == 1);
    CHECK_THAT(b.u(0), WithinRel(-2.0, 1e-3));
  }
}

TEST_CASE("beta bound: same seed, same result", "[unit][beta]") {
  const TSModel m = two_rule_model();
  for (const std::string algo : {"GN_DIRECT_L", "GN_DIRECT_L_RAND", "G_MLSL_LDS"}) {
    INFO(algo);
    BetaBoundSettings s;
    s.algorithm = algo;
    s.seed = 7;
    s.max_evaluations = 3000;
    const BetaBound a = compute_beta_bound(m, s);
    const BetaBound b = compute_beta_bound(m, s);
    CHECK(a.lower == b.lower);
    CHECK(a.x == b.x);
    CHECK(a.x_hat == b.x_hat);
    CHECK(a.lower <= a.upper * (1.0 + 1e-9));
  }
}

TEST_CASE("beta bound: no certified upper for a nonlinear plant premise", "[unit][beta]") {
  TSModel m = two_rule_model();
  m.premises[0].coeffs = Vec();
  m.premises[0].min = 0.0;
  m.premises[0].max = 1.0;
  m.plant = std::make_shared<SquarePremisePlant>(two_rule_model());
  CHECK_FALSE(linear_premise_beta_upper(m));
  BetaBoundSettings s;
  s.max_evaluations = 3000;
  const BetaBound b = compute_beta_bound(m, s);
  INFO(b.message);
  CHECK(b.status == BetaBoundStatus::NoCertifiedUpper);
  CHECK(std::isinf(b.upper));
  // Q = x1² ∈ [0, 1] is its own Big grade, so Δ = (x1² − x̂1²) D x and the ratio is
  // |e1||x1 + x̂1|/‖e‖·‖Dx‖ <= 2·max ‖Dx‖ = 2√10, approached as x̂ -> x = (1, 1).
  const double sup = 2.0 * std::sqrt(10.0);
  CHECK(b.lower <= sup * (1.0 + 1e-9));
  CHECK(b.lower >= sup * (1.0 - 1e-3));  // approached at the floor ‖e‖ = min_step·diag: 1e-6
}

TEST_CASE("beta bound: a wrong closed form is caught", "[unit][beta]") {
  TSModel m = two_rule_model();
  m.beta_required_upper = 0.5 * std::sqrt(10.0) / 2.0;  // half the true supremum
  BetaBoundSettings s;
  s.max_evaluations = 3000;
  const BetaBound b = compute_beta_bound(m, s);
  CHECK(b.status == BetaBoundStatus::UpperBelowLower);
  CHECK(b.upper_source == "model (closed form)");
  CHECK(b.message.find("WRONG") != std::string::npos);
}

TEST_CASE("beta bound: FJRM lower estimate approaches the closed form", "[unit][beta]") {
  for (const auto coords : {FjrmCoordinates::Full, FjrmCoordinates::Twist}) {
    FjrmOptions o;
    o.coordinates = coords;
    const TSModel m = make_fjrm_model(o);
    REQUIRE(m.beta_required_upper);
    REQUIRE(m.beta_required_structured);
    const BetaBound b = compute_beta_bound(m);
    INFO(to_string(coords) << ": " << b.message);
    CHECK(b.status == BetaBoundStatus::Ok);
    CHECK(b.upper == *m.beta_required_upper);
    // The supremum is only approached (d̂ -> d at |d| = dmax). Measured with the defaults:
    // 1.1e-4 (full) and 1.7e-5 (twist) below the closed form; 1e-3 leaves a margin.
    CHECK(b.lower <= b.upper);
    CHECK(b.lower >= b.upper * (1.0 - 1e-3));
    // The maximiser has the largest deflection, |d| = dmax = 2π.
    const double d = coords == FjrmCoordinates::Full ? b.x(0) - b.x(1) : b.x(0);
    CHECK(std::abs(d) > 2.0 * M_PI * (1.0 - 1e-3));
    // Structured: ‖φ‖/‖E e‖ against β_s = (k2 + 2k3·dmax)·dmax; Δ lies in range(H) exactly.
    REQUIRE(b.structured_lower);
    REQUIRE(b.structured_upper);
    CHECK(*b.structured_lower <= *b.structured_upper * (1.0 + 1e-9));
    CHECK(*b.structured_lower >= *b.structured_upper * (1.0 - 1e-3));
    CHECK(b.structured_residual < 1e-6);  // measured ~2e-9: rounding of Δ's cancelling terms
  }
}

TEST_CASE("beta bound: tolerable_beta ends the search after its scouting round only where that decides",
          "[unit][beta]") {
  const TSModel m = make_fjrm_model(FjrmOptions{});
  REQUIRE(m.beta_required_upper);
  const double upper = *m.beta_required_upper;
  // The lipschitz condition's search (the Δ ratio): `structured` off, else the structured
  // ratio would be the decisive one.
  BetaBoundSettings delta;
  delta.structured = false;
  const BetaBound full = compute_beta_bound(m, delta);  // the default search, no β* to compare with
  CHECK(full.ended_early.empty());
  int asked = 0;
  // The search on `model` with `s`, told β* (counting how often it asks).
  auto with = [&](double beta_star, const TSModel& model, BetaBoundSettings s) {
    s.tolerable_beta = [&asked, beta_star] {
      ++asked;
      return beta_star;
    };
    return compute_beta_bound(model, s);
  };
  SECTION("beta* below the attained ratio: not proved whatever the bound") {
    const BetaBound b = with(0.1, m, delta);
    CHECK(asked == 1);
    CHECK_THAT(b.ended_early, Contains("exceeds beta*"));
    CHECK(b.lower > 0.1);
    CHECK(b.lower <= full.lower);  // a part of the same search: never a better estimate
    CHECK(b.evaluations < full.evaluations);
    CHECK(b.upper == full.upper);  // the certified bound does not depend on the search
  }
  SECTION("beta* at least the certified bound: proved whatever the estimate") {
    const BetaBound b = with(2.0 * upper, m, delta);
    CHECK(asked == 1);
    CHECK_THAT(b.ended_early, Contains("certified upper bound"));
    CHECK(b.evaluations < full.evaluations);
  }
  SECTION("no design (NaN)") {
    const BetaBound b = with(std::numeric_limits<double>::quiet_NaN(), m, delta);
    CHECK_THAT(b.ended_early, Contains("no design"));
  }
  SECTION("beta* between the estimate and the bound: the whole search, exactly as without it") {
    // The scouting round ends about 1.4e-3 below the closed form (measured 444.979 of 445.601);
    // 1e-4 below the bound lies between, and the default search stops within 1e-3 of it.
    const BetaBound b = with(upper * (1.0 - 1e-4), m, delta);
    CHECK(asked == 1);
    CHECK(b.ended_early.empty());
    CHECK(b.lower == full.lower);
    CHECK(b.evaluations == full.evaluations);
  }
  SECTION("a bound the model file gives is searched in full (the search must try to contradict it)") {
    TSModel given = m;
    given.beta_required_upper_from = Provenance::Given;
    const BetaBound b = with(0.1, given, delta);
    CHECK(asked == 0);
    CHECK(b.ended_early.empty());
  }
  SECTION("too small a budget has no scouting round: nothing is asked") {
    BetaBoundSettings s = delta;
    s.max_evaluations = 1000;  // a global share of 800 < 1000
    const BetaBound b = with(0.1, m, s);
    CHECK(asked == 0);
    CHECK(b.ended_early.empty());
  }
}

TEST_CASE("beta bound: bad input throws naming the field", "[unit][beta][badinput]") {
  TSModel m = two_rule_model();
  BetaBoundSettings s;
  s.max_evaluations = 0;
  CHECK_THROWS_WITH(compute_beta_bound(m, s), Catch::Contains("max_evaluations"));
  s = {};
  s.algorithm = "GN_ISRES";
  CHECK_THROWS_WITH(compute_beta_bound(m, s), Catch::Contains("algorithm"));
  s = {};
  s.polish_fraction = 1.0;
  CHECK_THROWS_WITH(s.validate(), Catch::Contains("polish_fraction"));
  s = {};
  s.time_limit_s = std::nan("");
  CHECK_THROWS_WITH(s.validate(), Catch::Contains("time_limit_s"));
  s = {};
  s.min_step = 0.0;
  CHECK_THROWS_WITH(s.validate(), Catch::Contains("min_step"));
  m.domain.reset();
  CHECK_THROWS_WITH(compute_beta_bound(m), Catch::Contains("domain"));
}
