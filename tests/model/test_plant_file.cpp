// Plant files (docs/design.md §11): expressions, interval enclosures, the sector construction's
// exactness, the FJRM plant file against the built-in model, and the witness checks of given
// numbers.
#include "tsobs/model/expression.hpp"
#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/interval.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/model/range_bound.hpp"
#include "tsobs/model/sector_model.hpp"
#include "tsobs/model/trust_checks.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <string>

using namespace tsobs;

namespace {

const std::string kSource = TSOBS_SOURCE_DIR;
constexpr double kEps = std::numeric_limits<double>::epsilon();

std::string expect_error(const std::string& text, const SymbolSpace& sp) {
  try {
    (void)parse_expression(text, sp);
  } catch (const ExpressionError& e) {
    return e.what();
  }
  FAIL("no error for '" << text << "'");
  return "";
}

/// The model file's error message for `text`.
std::string model_error(const std::string& text) {
  try {
    (void)parse_model(text, "t.json");
  } catch (const ModelFileError& e) {
    return e.what();
  }
  FAIL("the model loaded: " << text);
  return "";
}

}  // namespace

TEST_CASE("interval enclosures contain the point values", "[unit][interval]") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  for (int t = 0; t < 2000; ++t) {
    double a = u(rng), b = u(rng);
    if (a > b) std::swap(a, b);
    const Interval X(a, b);
    // libm's sin, cos, exp, tanh are within a few ulps (glibc documents <= 2 for tanh), not
    // correctly rounded like MPFI's ends: compare with 4 ulps of slack.
    auto holds = [](const Interval& r, double v) {
      const double slack = 4.0 * kEps * std::abs(v) + 1e-300;
      return r.lo <= v + slack && v - slack <= r.hi;
    };
    for (int k = 0; k < 5; ++k) {
      const double x = std::min(b, a + (b - a) * (k / 4.0));  // the sum may round past b
      REQUIRE(holds(sin(X), std::sin(x)));
      REQUIRE(holds(cos(X), std::cos(x)));
      REQUIRE(holds(exp(X), std::exp(x)));
      REQUIRE(holds(tanh(X), std::tanh(x)));
      REQUIRE(abs(X).contains(std::abs(x)));
      // Products and sums round once per operation in double: the same 4 ulps cover them.
      REQUIRE(holds(pow(X, 2), x * x));
      REQUIRE(holds(pow(X, 3), x * x * x));
      REQUIRE(holds(sinc(X), sinc(x)));
      REQUIRE(holds(dsinc(X), dsinc(x)));
      const Interval poly = X * X - X / Interval(7.0);
      const double v = x * x - x / 7.0, slack = 4.0 * kEps * (x * x + std::abs(x) / 7.0);
      REQUIRE((poly.lo <= v + slack && v - slack <= poly.hi));
    }
  }
  CHECK(sinc(0.0) == 1.0);
  CHECK(dsinc(0.0) == 0.0);
  CHECK(sinc(Interval(0.0)).contains(1.0));
  // Outside their domain the operations give the whole line (never NaN).
  CHECK_FALSE(log(Interval(-1.0, 1.0)).bounded());
  CHECK_FALSE((Interval(1.0) / Interval(-1.0, 1.0)).bounded());
  CHECK_FALSE(sqrt(Interval(-2.0, -1.0)).bounded());
}

TEST_CASE("dsinc near 0 matches the quotient where that is accurate", "[unit][interval]") {
  for (double x : {1e-2, 2e-2, 0.1, 0.5, 1.0, 3.0}) {
    const double q = (x * std::cos(x) - std::sin(x)) / (x * x);
    // At |x| >= 1e-2 the quotient loses at most log10(1/x²) ≈ 4 digits: 1e-11 relative.
    CHECK_THAT(dsinc(x), Catch::Matchers::WithinRel(q, 1e-11));
  }
}

TEST_CASE("expression errors name the position", "[unit][expression]") {
  const SymbolSpace sp({"x1", "x2", "u"}, {"g"});
  CHECK_THAT(expect_error("-9.81*sin(x3)/x1", sp), Catch::Contains("unknown name 'x3'") && Catch::Contains("position 10"));
  CHECK_THAT(expect_error("x1 +* x2", sp), Catch::Contains("position 4"));
  CHECK_THAT(expect_error("sin(x1", sp), Catch::Contains("expected ')'") && Catch::Contains("position 6"));
  CHECK_THAT(expect_error("x1/0", sp), Catch::Contains("division by zero") && Catch::Contains("position 3"));
  CHECK_THAT(expect_error("x1/(2-2)", sp), Catch::Contains("division by zero"));
  CHECK_THAT(expect_error("nan*x1", sp), Catch::Contains("non-finite constant"));
  CHECK_THAT(expect_error("1e999*x1", sp), Catch::Contains("overflows"));
  CHECK_THAT(expect_error("x1^x2", sp), Catch::Contains("exponent must be a constant"));
  CHECK_THAT(expect_error("zeta(x1)", sp), Catch::Contains("unknown function 'zeta'"));
  CHECK_THAT(expect_error("2 x1", sp), Catch::Contains("unexpected 'x'"));
  CHECK_THAT(expect_error("", sp), Catch::Contains("empty"));
  CHECK_THAT(expect_error(std::string(100, '(') + "x1" + std::string(100, ')'), sp), Catch::Contains("nested deeper"));
  CHECK_THAT(expect_error("log(1-1)", sp), Catch::Contains("undefined"));
  // Big constants never make GiNaC compute huge exact numbers: 9^9^9 folds in double and overflows.
  CHECK_THAT(expect_error("9^9^9*x1", sp), Catch::Contains("overflows"));
}

TEST_CASE("sin(u)/u is the sinc primitive: exact at 0, bounded there", "[unit][expression]") {
  const SymbolSpace sp({"x1"}, {});
  for (const char* text : {"sin(x1)/x1", "-9.81*sin(x1)/x1", "sin(2*x1)/x1", "tan(x1)/x1"}) {
    const Expression e = parse_expression(text, sp);
    const Tape t = compile(e, sp, {});
    const double zero = 0.0;
    CHECK(std::isfinite(t.eval(&zero)));
    const Interval box(-1.0, 1.0);
    const RangeResult r = certified_range(t, {box});
    CHECK(r.certified.bounded());
    CHECK(r.certified.contains(t.eval(&zero)));
  }
  const Tape t = compile(parse_expression("sin(2*x1)/x1", sp), sp, {});
  const double zero = 0.0;
  CHECK(t.eval(&zero) == 2.0);
  // A removable singularity that is not recognised is refused, not evaluated wrongly.
  const RangeResult bad = certified_range(compile(parse_expression("(exp(x1) - 1)/x1", sp), sp, {}), {Interval(-1.0, 1.0)});
  CHECK_FALSE(bad.certified.bounded());
}

TEST_CASE("certified ranges enclose the sampled ones and are tight on smooth functions", "[unit][range]") {
  const SymbolSpace sp({"x1", "x2"}, {"mu"});
  // sin(x1·x2) attains 1 along a curve: first-order enclosures need ever more boxes there, so
  // the budget runs out; the range is then wider, never narrower, than the attained one.
  const Tape wide = compile(parse_expression("mu*(1 - x1^2/2) + sin(x1*x2)", sp), sp, {1.0});
  const RangeResult rw = certified_range(wide, {Interval(-2.0, 2.0), Interval(-3.0, 3.0)});
  CHECK(rw.certified.lo <= rw.sampled_lo);
  CHECK(rw.certified.hi >= rw.sampled_hi);
  CHECK(rw.certified.hi - rw.sampled_hi <= 1e-3 * (rw.sampled_hi - rw.sampled_lo));
  // Each variable occurring once, monotone: the enclosures are tight and the search converges,
  // each end within rel_tolerance·width (+ rounding) of an attained value.
  const Tape t = compile(parse_expression("mu*exp(x1/4) + tanh(x2)", sp), sp, {1.0});
  const RangeResult r = certified_range(t, {Interval(-2.0, 2.0), Interval(-3.0, 3.0)});
  CHECK(r.certified.lo <= r.sampled_lo);
  CHECK(r.certified.hi >= r.sampled_hi);
  CHECK(r.converged);
  const double w = r.sampled_hi - r.sampled_lo;
  CHECK(r.sampled_lo - r.certified.lo <= 1e-6 * w + 1e-12);
  CHECK(r.certified.hi - r.sampled_hi <= 1e-6 * w + 1e-12);
}

TEST_CASE("the pendulum plant file loads as written and its T-S model is exact on the domain", "[unit][plant]") {
  const TSModel m = load_model_file(kSource + "/examples/pendulum.json");
  REQUIRE(m.rules() == 2);
  REQUIRE(m.premises.size() == 1);
  REQUIRE(m.sector);
  CHECK(m.premises_measured());
  // z1 = -9.81 sin(x1)/x1 on |x1| <= 1.5707963: [-9.81·sin(b)/b, -9.81].
  const double b = 1.5707963;
  CHECK_THAT(m.premises[0].min, Catch::Matchers::WithinRel(-9.81, 1e-6));
  CHECK_THAT(m.premises[0].max, Catch::Matchers::WithinRel(-9.81 * std::sin(b) / b, 1e-6));
  CHECK(m.premises[0].min <= -9.81);
  CHECK(m.premises[0].max >= -9.81 * std::sin(b) / b);
  // Exactness: Σ h_i(z(x))(A_i x + B_i u) = A(x)x + B(x)u. Each rule entry is a vertex value
  // (one rounding), the memberships round ~4 times and the sums n+1 terms: 16·ε·(|A||x| + |B||u|)
  // per component covers it with room.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const Vec& x : domain_samples(*m.domain, 200)) {
    const Vec u = Vec::Constant(1, 2.0 * unit(rng) - 1.0);
    const Vec ts = m.ts_rhs(x, u), f = m.plant->f(x, u);
    const double scale = 9.81 * x.cwiseAbs().sum() + 0.5 * std::abs(x(1)) + std::abs(u(0));
    CHECK((ts - f).cwiseAbs().maxCoeff() <= 16.0 * kEps * scale + 1e-300);
  }
  // The plant at the removable singularity.
  const Vec f0 = m.plant->f(Vec::Zero(2), Vec::Zero(1));
  CHECK(f0.allFinite());
  const Mat J0 = m.plant->jacobian(Vec::Zero(2), Vec::Zero(1));
  CHECK_THAT(J0(1, 0), Catch::Matchers::WithinAbs(-9.81, 1e-14));
}

TEST_CASE("the Van der Pol plant file: two premises, four exact rules, a Jacobian box that holds", "[unit][plant]") {
  const TSModel m = load_model_file(kSource + "/examples/vanderpol.json");
  REQUIRE(m.rules() == 4);
  REQUIRE(m.premises.size() == 2);
  CHECK_FALSE(m.premises_measured());  // z1 depends on x2, not measured
  Mat lo = m.jacobian_vertices.at(0), hi = lo;
  for (const Mat& J : m.jacobian_vertices) {
    lo = lo.cwiseMin(J);
    hi = hi.cwiseMax(J);
  }
  for (const Vec& x : domain_samples(*m.domain, 300)) {
    const Vec u = Vec::Constant(1, 0.3);
    const Vec ts = m.ts_rhs(x, u), f = m.plant->f(x, u);
    const double scale = 4.0 * x.cwiseAbs().sum() + 1.0;
    CHECK((ts - f).cwiseAbs().maxCoeff() <= 16.0 * kEps * scale);
    const Mat J = m.plant->jacobian(x, u);
    CHECK((J.array() >= lo.array()).all());
    CHECK((J.array() <= hi.array()).all());
  }
}

TEST_CASE("the FJRM plant file gives the built-in paper16 model", "[unit][plant][fjrm]") {
  const TSModel p = load_model_file(kSource + "/examples/fjrm-plant.json");
  const TSModel b = load_model_file(kSource + "/examples/fjrm-paper.json");
  REQUIRE(p.rules() == 16);
  REQUIRE(b.rules() == 16);
  REQUIRE(p.premises.size() == 4);
  // Premise bounds: the built-in's closed form and the certified enclosure agree to a few ulps
  // (the enclosure is outward-rounded, the closed form rounded to nearest): 64 ε relative.
  for (std::size_t j = 0; j < 4; ++j) {
    CHECK(p.premises[j].name == b.premises[j].name);
    CHECK_THAT(p.premises[j].min, Catch::Matchers::WithinRel(b.premises[j].min, 64 * kEps));
    CHECK_THAT(p.premises[j].max, Catch::Matchers::WithinRel(b.premises[j].max, 64 * kEps));
    CHECK(p.premises[j].depends_on == b.premises[j].depends_on);
  }
  // The rules: the same vertices, averaged the same way; entries formed by a few operations on
  // the bounds, so equal to 64 ε relative to the rule's largest entry.
  for (int i = 0; i < 16; ++i) {
    const double scale = b.A[i].cwiseAbs().maxCoeff();
    CHECK((p.A[i] - b.A[i]).cwiseAbs().maxCoeff() <= 64 * kEps * scale);
    CHECK((p.B[i] - b.B[i]).cwiseAbs().maxCoeff() <= 4 * kEps * b.B[i].cwiseAbs().maxCoeff());
  }
  CHECK(p.C == b.C);
  CHECK(p.domain->lo == b.domain->lo);
  CHECK(p.domain->hi == b.domain->hi);
  // The plant: f = A(x)x + Bu is the FJRM's Eqs 9-14.
  for (const Vec& x : domain_samples(*b.domain, 100)) {
    const Vec u = Vec::Constant(1, 0.7);
    const Vec fp = p.plant->f(x, u), fb = b.plant->f(x, u);
    CHECK((fp - fb).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + fb.cwiseAbs().maxCoeff()));
    CHECK((p.plant->jacobian(x, u) - b.plant->jacobian(x, u)).cwiseAbs().maxCoeff() <= 1e-10);
  }
  // The certified Jacobian box contains the built-in's two vertices (it is per entry, 2^4
  // vertices: the built-in uses that one scalar drives all four entries, docs/design.md §11).
  Mat lo = p.jacobian_vertices.at(0), hi = lo;
  for (const Mat& J : p.jacobian_vertices) {
    lo = lo.cwiseMin(J);
    hi = hi.cwiseMax(J);
  }
  for (const Mat& J : b.jacobian_vertices) {
    CHECK((J.array() >= lo.array() - 1e-9).all());
    CHECK((J.array() <= hi.array() + 1e-9).all());
  }
  // Different fingerprints: a plant file is not the built-in model, whatever its rules.
  CHECK(model_fingerprint(p) != model_fingerprint(b));
}

TEST_CASE("plant-file errors name the entry", "[unit][plant][badinput]") {
  const std::string head = R"J({"states": ["x1", "x2"], "inputs": ["u"], "C": [[1, 0]], "B": [[0], [1]],
    "domain": {"x1": [-1, 1], "x2": [-2, 2]}, )J";
  CHECK_THAT(model_error(head + R"J("A": [["0", "1"], ["-sin(x3)", 0]]})J"), Catch::Contains("A[1][0]") && Catch::Contains("x3"));
  CHECK_THAT(model_error(head + R"J("A": [["0", "1"], ["x1 +", 0]]})J"), Catch::Contains("A[1][0]") && Catch::Contains("position"));
  CHECK_THAT(model_error(head + R"J("A": [["0", "1"], ["1/x1", 0]]})J"), Catch::Contains("A[1][0]") && Catch::Contains("not bounded"));
  CHECK_THAT(model_error(head + R"J("A": [["0", "1"], ["0"]]})J"), Catch::Contains("A: row 1 has 1 entries"));
  CHECK_THAT(model_error(head + R"J("A": [["0", "1"], ["u*x1", 0]]})J"), Catch::Contains("A[1][0]") && Catch::Contains("inputs"));
  CHECK_THAT(model_error(R"J({"states": ["x1"], "inputs": [], "C": [[1]], "A": [["-x1^2"]], "domain": {"x2": [0, 1]}})J"),
             Catch::Contains("domain.x2"));
}

TEST_CASE("given numbers the plant contradicts are refused with the witness", "[unit][trust]") {
  // A premise range that does not cover the domain: z = x1 reaches ±π/2 on it.
  const std::string narrow = R"J({"states": ["x1", "x2"], "inputs": ["u"], "C": [[1, 0]],
    "rules": [{"A": [[0, 1], [-9.81, -0.5]], "B": [[0], [1]]}, {"A": [[0, 1], [-6.2, -0.5]], "B": [[0], [1]]}],
    "premises": [{"name": "z", "min": -1, "max": 1, "coeffs": {"x1": 1}}],
    "domain": {"x1": [-1.5707963, 1.5707963], "x2": [-4, 4]}})J";
  CHECK_THAT(model_error(narrow), Catch::Contains("premises[0]") && Catch::Contains("1.5707963") && Catch::Contains("outside"));
  // Jacobian vertices of [-1, 0] for a plant whose Jacobian entry (2,1) ranges over about [-11.6, -4.5].
  const std::string jv = R"J({"states": ["x1", "x2"], "inputs": ["u"], "C": [[1, 0]],
    "rules": [{"A": [[0, 1], [-9.81, -0.5]], "B": [[0], [1]]}, {"A": [[0, 1], [-6.2, -0.5]], "B": [[0], [1]]}],
    "premises": [{"name": "z", "min": -1.6, "max": 1.6, "coeffs": {"x1": 1}}],
    "domain": {"x1": [-1.5707963, 1.5707963], "x2": [-4, 4]},
    "jacobian_vertices": [[[0, 1], [-1, -0.5]], [[0, 1], [0, -0.5]]]})J";
  CHECK_THAT(model_error(jv), Catch::Contains("jacobian_vertices") && Catch::Contains("(2,1)") && Catch::Contains("x1 ="));
}
