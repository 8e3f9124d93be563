// Unit tests of the NLopt backend (synth/src/nlopt_backend.cpp): small LMI problems whose optimum
// is known in closed form, phase 1, unboundedness, infeasibility, limits and bad input.
// The problem set shared by every backend is tests/synth/test_problem_set.cpp.
#include "tsobs/synth/backend.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <string>
#include <vector>

using namespace tsobs::synth;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kEps = 1e-6;  // block margin ε of every problem here (as DesignSettings::epsilon)

// The backend stops on ftol_rel = xtol_rel = SolverSettings::tolerance (1e-8). That is a test on
// the last step, not an error bound: SLSQP converges superlinearly on these smooth problems, so
// the error is of the order of the last step and 1e-6 relative leaves two orders of headroom.
// At a nonsmooth optimum (repeated top eigenvalue) SLSQP's BFGS model is worse; 1e-5 there.
constexpr double kRelSmooth = 1e-6;
constexpr double kRelNonsmooth = 1e-5;

Variable var(const std::string& n, double lo = -kInf, double hi = kInf) {
  Variable v;
  v.name = n;
  v.lower = lo;
  v.upper = hi;
  return v;
}

/// min t  s.t.  diag(a) − t I ⪯ −ε I: optimum t* = max(a) + ε (t bounded below by t_lower).
Problem diag_problem(const std::vector<double>& a, double t_lower = -kInf) {
  Problem p;
  p.vars = {var("t", t_lower)};
  Block b;
  b.name = "diag(a) - tI";
  b.size = static_cast<int>(a.size());
  for (int i = 0; i < b.size; ++i) {
    b.coefs.push_back({-1, i, i, a[static_cast<std::size_t>(i)]});
    b.coefs.push_back({0, i, i, -1.0});
  }
  // a little off-diagonal coupling would change the optimum; keep it diagonal so t* is exact
  p.blocks = {b};
  p.c = Vec::Ones(1);
  p.epsilon = kEps;
  return p;
}

/// min x1 + x2  s.t.  [−x1, 1; 1, −x2] ⪯ −ε I  ⟺  (x1 − ε)(x2 − ε) >= 1, x_i > ε:
/// optimum 2 + 2ε at x1 = x2 = 1 + ε.
Problem hyperbola_problem() {
  Problem p;
  p.vars = {var("x1"), var("x2")};
  Block b;
  b.name = "[-x1 1; 1 -x2]";
  b.size = 2;
  b.coefs = {{0, 0, 0, -1.0}, {1, 1, 1, -1.0}, {-1, 1, 0, 1.0}};
  p.blocks = {b};
  p.c = Vec::Ones(2);
  p.epsilon = kEps;
  return p;
}

/// min trace P  s.t.  AᵀP + PA + Q ⪯ −ε I  (P = [p0 p1; p1 p2]). For Hurwitz A the optimum is the
/// Lyapunov solution of AᵀP + PA = −(Q + εI) (any feasible P exceeds it by ∫ e^{Aᵀt} S e^{At} dt,
/// S ⪰ 0). At the optimum the block is the zero matrix: both eigenvalues coincide (nonsmooth).
Problem lyapunov_problem(const Mat& A, const Mat& Q, double* optimum) {
  Problem p;
  p.vars = {var("p0"), var("p1"), var("p2")};
  // E_v: P's basis matrices
  const Mat E0 = (Mat(2, 2) << 1, 0, 0, 0).finished();
  const Mat E1 = (Mat(2, 2) << 0, 1, 1, 0).finished();
  const Mat E2 = (Mat(2, 2) << 0, 0, 0, 1).finished();
  const Mat Es[3] = {E0, E1, E2};
  Block b;
  b.name = "A'P + PA + Q";
  b.size = 2;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c <= r; ++c) {
      b.coefs.push_back({-1, r, c, Q(r, c)});
      for (int v = 0; v < 3; ++v) {
        const Mat F = A.transpose() * Es[v] + Es[v] * A;
        if (F(r, c) != 0.0) b.coefs.push_back({v, r, c, F(r, c)});
      }
    }
  p.blocks = {b};
  p.c = (Vec(3) << 1.0, 0.0, 1.0).finished();
  p.epsilon = kEps;
  // Lyapunov equation by Kronecker products: (I⊗Aᵀ + Aᵀ⊗I) vec P = −vec(Q + εI)
  const Mat I2 = Mat::Identity(2, 2);
  Mat K(4, 4);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) K.block(2 * i, 2 * j, 2, 2) = I2(i, j) * A.transpose() + A(j, i) * I2;
  const Mat R = -(Q + kEps * I2);
  const Vec vecR = Eigen::Map<const Vec>(R.data(), 4);
  const Vec vecP = K.fullPivLu().solve(vecR);
  *optimum = vecP(0) + vecP(3);
  return p;
}

/// Bilinear: min −α  s.t.  [−1, α p; α p, −1] ⪯ −ε I,  p ∈ [1, 2]  ⟺  |α p| <= 1 − ε:
/// optimum α* = 1 − ε at p = 1.
Problem bilinear_problem() {
  Problem p;
  p.vars = {var("alpha"), var("p", 1.0, 2.0)};
  Block b;
  b.name = "[-1 ap; ap -1]";
  b.size = 2;
  b.coefs = {{-1, 0, 0, -1.0}, {-1, 1, 1, -1.0}};
  b.bilinear = {{0, 1, 1, 0, 1.0}};
  p.blocks = {b};
  p.c = (Vec(2) << -1.0, 0.0).finished();
  p.epsilon = kEps;
  return p;
}

SolveResult solve(const Problem& p, const std::string& algorithm = "", Vec x0 = Vec()) {
  auto backend = make_backend("nlopt");
  SolverSettings s;
  set_algorithm(s, "nlopt", algorithm);
  s.x0 = std::move(x0);
  return backend->solve(p, s);
}

}  // namespace

TEST_CASE("nlopt backend: name and not-run result", "[unit][nlopt]") {
  auto b = make_backend("nlopt");
  CHECK(b->name() == "nlopt");
  SolveResult r;
  CHECK(r.status == SolveStatus::NotRun);
}

TEST_CASE("nlopt backend: diag(a) - tI has t* = max(a) + eps", "[unit][nlopt]") {
  SECTION("simple top eigenvalue") {
    const SolveResult r = solve(diag_problem({-1.0, 2.0, 0.5}));
    REQUIRE(r.status == SolveStatus::Optimal);
    CHECK(r.backend == "nlopt");
    CHECK_THAT(r.objective, WithinRel(2.0 + kEps, kRelSmooth));
    CHECK(r.worst_lambda_max <= -0.5 * kEps);  // the backend accepts λ_max <= −ε/2 at worst
    CHECK(r.raw_status_name != "");
    CHECK(r.iterations > 0);
  }
  SECTION("repeated top eigenvalue (nonsmooth λ_max)") {
    const SolveResult r = solve(diag_problem({3.0, -1.0, 3.0}));
    REQUIRE(r.status == SolveStatus::Optimal);
    CHECK_THAT(r.objective, WithinRel(3.0 + kEps, kRelNonsmooth));
    CHECK(r.worst_lambda_max <= -0.5 * kEps);
  }
  SECTION("an active variable bound") {
    const SolveResult r = solve(diag_problem({-1.0, 2.0}, 5.0));
    REQUIRE(r.status == SolveStatus::Optimal);
    CHECK(r.x(0) >= 5.0);  // NLopt keeps iterates inside the bounds
    CHECK_THAT(r.objective, WithinRel(5.0, kRelSmooth));
  }
}

TEST_CASE("nlopt backend: 2x2 LMI with optimum 2 + 2 eps", "[unit][nlopt]") {
  SECTION("infeasible start (phase 1)") {
    const SolveResult r = solve(hyperbola_problem());  // default start 0 violates the block
    REQUIRE(r.status == SolveStatus::Optimal);
    CHECK_THAT(r.objective, WithinRel(2.0 + 2.0 * kEps, kRelSmooth));
    CHECK_THAT(r.x(0), WithinRel(1.0 + kEps, 1e-3));  // x is determined only to √(ftol)
    CHECK(r.message.find("phase 1") != std::string::npos);
  }
  SECTION("feasible start (no phase 1)") {
    const SolveResult r = solve(hyperbola_problem(), "", (Vec(2) << 3.0, 4.0).finished());
    REQUIRE(r.status == SolveStatus::Optimal);
    CHECK_THAT(r.objective, WithinRel(2.0 + 2.0 * kEps, kRelSmooth));
    CHECK(r.message.find("phase 1") == std::string::npos);
  }
}

TEST_CASE("nlopt backend: Lyapunov LMI, min trace P", "[unit][nlopt]") {
  const Mat A = (Mat(2, 2) << 0.0, 1.0, -2.0, -3.0).finished();  // eigenvalues −1, −2
  double opt = 0.0;
  const Problem p = lyapunov_problem(A, Mat::Identity(2, 2), &opt);
  const SolveResult r = solve(p);
  REQUIRE(r.status == SolveStatus::Optimal);
  CHECK_THAT(r.objective, WithinRel(opt, kRelNonsmooth));
  CHECK(r.worst_lambda_max <= -0.5 * kEps);
}

TEST_CASE("nlopt backend: bilinear term alpha*p", "[unit][nlopt]") {
  const SolveResult r = solve(bilinear_problem());
  REQUIRE(r.status == SolveStatus::Optimal);
  CHECK_THAT(r.objective, WithinRel(-(1.0 - kEps), kRelSmooth));
  CHECK_THAT(r.x(1), WithinAbs(1.0, 1e-6));  // p at its lower bound (bounds are kept exactly)
}

TEST_CASE("nlopt backend: the three algorithms agree where they converge", "[unit][nlopt]") {
  const Mat A = (Mat(2, 2) << -1.0, 2.0, 0.0, -3.0).finished();
  double lyap = 0.0;
  const Problem lp = lyapunov_problem(A, Mat::Identity(2, 2), &lyap);
  struct Case {
    std::string name;
    Problem p;
    double optimum;
  };
  const std::vector<Case> cases = {{"diag", diag_problem({-1.0, 2.0, 0.5}), 2.0 + kEps},
                                   {"hyperbola", hyperbola_problem(), 2.0 + 2.0 * kEps},
                                   {"lyapunov", lp, lyap},
                                   {"bilinear", bilinear_problem(), -(1.0 - kEps)}};
  for (const std::string algo : {"LD_SLSQP", "LD_MMA", "LD_CCSAQ"}) {
    for (const Case& c : cases) {
      INFO(algo << " on " << c.name);
      const SolveResult r = solve(c.p, algo);
      INFO(r.message);
      // MMA and CCSAQ may stop short at a nonsmooth optimum (docs/design.md §4); whatever they return
      // as Optimal or Feasible must satisfy the blocks and lie above the optimum (a minimum).
      if (algo == "LD_SLSQP") REQUIRE(r.status == SolveStatus::Optimal);
      if (r.status == SolveStatus::Optimal || r.status == SolveStatus::Feasible) {
        CHECK(r.worst_lambda_max <= -0.5 * kEps);
        CHECK(r.objective >= c.optimum - kRelSmooth * std::abs(c.optimum));
      }
      if (r.status == SolveStatus::Optimal) {
        // MMA/CCSAQ: their ftol test stops on slow progress, measured 1e-5..1e-3 above; allow 1e-2
        const double rel = algo == "LD_SLSQP" ? kRelNonsmooth : 1e-2;
        CHECK_THAT(r.objective, WithinRel(c.optimum, rel));
      }
    }
  }
}

TEST_CASE("nlopt backend: unbounded problem is reported as Unbounded", "[unit][nlopt]") {
  // min x1 s.t. [x1, 1; 1, −1] ⪯ −ε I: feasible for every x1 <= −1/(1 − ε) − ε, so no minimum.
  Problem p;
  p.vars = {var("x1")};
  Block b;
  b.name = "[x1 1; 1 -1]";
  b.size = 2;
  b.coefs = {{0, 0, 0, 1.0}, {-1, 1, 0, 1.0}, {-1, 1, 1, -1.0}};
  p.blocks = {b};
  p.c = Vec::Ones(1);
  p.epsilon = kEps;
  for (const std::string algo : {"LD_SLSQP", "LD_MMA", "LD_CCSAQ"}) {
    INFO(algo);
    const SolveResult r = solve(p, algo);
    INFO(r.message);
    CHECK(r.status == SolveStatus::Unbounded);
  }
}

TEST_CASE("nlopt backend: infeasible problem is reported as Infeasible", "[unit][nlopt]") {
  // diag(x, 1 − x) ⪯ −ε I has no solution (the two entries sum to 1); phase 1 ends at s = 1/2 + ε.
  Problem p;
  p.vars = {var("x", 0.0, 1.0)};
  Block b;
  b.name = "diag(x, 1-x)";
  b.size = 2;
  b.coefs = {{0, 0, 0, 1.0}, {-1, 1, 1, 1.0}, {0, 1, 1, -1.0}};
  p.blocks = {b};
  p.c = Vec::Zero(1);
  p.epsilon = kEps;
  const SolveResult r = solve(p);
  INFO(r.message);
  CHECK(r.status == SolveStatus::Infeasible);
  CHECK(r.worst_lambda_max > 0.0);
}

TEST_CASE("nlopt backend: limits are honoured and reported", "[unit][nlopt]") {
  const Mat A = (Mat(2, 2) << 0.0, 1.0, -2.0, -3.0).finished();
  double opt = 0.0;
  const Problem p = lyapunov_problem(A, Mat::Identity(2, 2), &opt);
  auto backend = make_backend("nlopt");
  SECTION("max_iterations") {
    SolverSettings s;
    s.max_iterations = 3;
    const SolveResult r = backend->solve(p, s);
    CHECK(r.status == SolveStatus::IterationLimit);
    CHECK(r.iterations <= 3);
    CHECK(r.raw_status_name == "MAXEVAL_REACHED");
  }
  SECTION("time limit") {
    SolverSettings s;
    s.time_limit_s = 1e-9;  // expires before the first evaluation returns
    const SolveResult r = backend->solve(p, s);
    CHECK(r.status == SolveStatus::TimeLimit);
  }
}

TEST_CASE("nlopt backend: bad input throws naming the setting", "[unit][nlopt][badinput]") {
  auto backend = make_backend("nlopt");
  const Problem p = diag_problem({1.0, 2.0});
  SolverSettings s;
  // An algorithm NLopt has but this backend does not offer: refused by name, listing the three.
  CHECK_THROWS_WITH(set_algorithm(s, "nlopt", "LN_COBYLA"), Catch::Contains("--algorithm") && Catch::Contains("LD_CCSAQ"));
  s.nlopt.algorithm = static_cast<NloptOptions::Algorithm>(7);  // not an enumerator
  CHECK_THROWS_WITH(backend->solve(p, s), Catch::Contains("NloptOptions::algorithm"));
  s.nlopt = NloptOptions{};
  s.x0 = Vec::Zero(3);
  CHECK_THROWS_WITH(backend->solve(p, s), Catch::Contains("x0"));
  s.x0 = Vec();
  s.tolerance = std::nan("");
  CHECK_THROWS_AS(backend->solve(p, s), std::invalid_argument);
}
