// Unit tests of the barrier backend (synth/src/barrier/, docs/design.md §4), for both its
// algorithms (primal log-barrier, primal–dual): problems with a closed-form optimum, phase-1
// infeasibility, unboundedness, limits, bad input, the barrier Hessian against finite
// differences of the gradient (and against the dense formula), agreement with SDPA on an
// exported problem, and the structured lipschitz max-beta family of build_formulation with solve
// times (r = 16, 64; 256 and 1024 are in the hidden [barrier-timing] case).
#include "random_models.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/synth/backend.hpp"
#include "tsobs/synth/barrier.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/synth/conditions.hpp"
#include "reference_solvers.hpp"
#include "tsobs/synth/sdpa.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

using namespace tsobs::synth;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kEps = 1e-6;   // block margin ε (as DesignSettings::epsilon)
constexpr double kTol = 1e-8;   // SolverSettings::tolerance default
// The stopping rule guarantees cᵀx − p* <= m/t <= tol·max(1, |cᵀx|) at an exactly centred point;
// the centring stops at λ²/2 <= 1e-10, which perturbs the bound by a factor 1 + O(λ) (B&V
// §11.5.3): a factor 10 leaves room for that and for rounding of the closed-form optimum.
constexpr double kGapSlack = 10.0;

Variable var(const std::string& n, double lo = -kInf, double hi = kInf) {
  Variable v;
  v.name = n;
  v.lower = lo;
  v.upper = hi;
  return v;
}

SolveResult run(const Problem& p, const std::string& algorithm, SolverSettings s = {}) {
  set_algorithm(s, "barrier", algorithm);
  return make_backend("barrier")->solve(p, s);
}

#define BARRIER_ALGORITHM() GENERATE(as<std::string>{}, "primal", "primal-dual")

/// Optimal-status checks shared by the closed-form cases: p* <= cᵀx (strictly feasible x) and
/// cᵀx − p* within the stopping rule.
void require_optimum(const SolveResult& r, double optimum) {
  INFO(r.message);
  REQUIRE(r.status == SolveStatus::Optimal);
  const double bound = kGapSlack * kTol * std::max(1.0, std::abs(optimum));
  CHECK(r.objective >= optimum - 1e3 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::abs(optimum)));
  CHECK(r.objective <= optimum + bound);
  CHECK(r.worst_lambda_max < -kEps);  // a barrier iterate is strictly inside every margin
}

/// min −λ  s.t.  λI − A ⪯ −εI: λ* = λ_min(A) − ε.
Problem min_eig_problem(const Mat& A) {
  Problem p;
  p.vars = {var("lambda")};
  Block b;
  b.name = "lambda I - A";
  b.size = static_cast<int>(A.rows());
  for (int c = 0; c < b.size; ++c)
    for (int r = c; r < b.size; ++r) {
      if (A(r, c) != 0.0) b.coefs.push_back({-1, r, c, -A(r, c)});
      if (r == c) b.coefs.push_back({0, r, c, 1.0});
    }
  p.blocks = {b};
  p.c = -Vec::Ones(1);
  p.epsilon = kEps;
  return p;
}

/// min x1 + x2  s.t.  [−x1, 1; 1, −x2] ⪯ −εI ⟺ (x1 − ε)(x2 − ε) >= 1: optimum 2 + 2ε.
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

/// diag(x + 1, 1 − x) ⪯ −εI has no solution: the phase-1 optimum is s* = 1 + ε at x = 0 (every x
/// has max λ = 1 + |x|).
Problem infeasible_diag_problem() {
  Problem p;
  p.vars = {var("x")};
  Block b;
  b.name = "diag(x+1, 1-x)";
  b.size = 2;
  b.coefs = {{0, 0, 0, 1.0}, {-1, 0, 0, 1.0}, {0, 1, 1, -1.0}, {-1, 1, 1, 1.0}};
  p.blocks = {b};
  p.c = Vec::Zero(1);
  p.epsilon = kEps;
  return p;
}

Mat random_symmetric(std::mt19937& rng, int n, double density) {
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Mat M = Mat::Zero(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = c; r < n; ++r)
      if (u(rng) < density) M(r, c) = M(c, r) = g(rng);
  return M;
}

void add_dense(Block& b, int var, const Mat& M) {
  for (int c = 0; c < b.size; ++c)
    for (int r = c; r < b.size; ++r)
      if (M(r, c) != 0.0) b.coefs.push_back({var, r, c, M(r, c)});
}

/// Random blocks over overlapping variable subsets, F_0 = −shift·I so that x = 0 is inside,
/// plus finite bounds on some variables: exercises the sparse assembly across blocks.
Problem random_structured_problem(std::mt19937& rng) {
  Problem p;
  p.vars = {var("a"), var("b"), var("c"), var("d", -1.0, 2.0), var("e", -3.0)};
  const std::vector<std::vector<int>> touches = {{0, 1, 2}, {1, 2, 3, 4}, {0, 4}};
  const int sizes[] = {3, 4, 2};
  for (std::size_t k = 0; k < touches.size(); ++k) {
    Block b;
    b.name = "random " + std::to_string(k);
    b.size = sizes[k];
    add_dense(b, -1, -4.0 * Mat::Identity(b.size, b.size));
    for (int v : touches[k]) add_dense(b, v, random_symmetric(rng, b.size, 0.6));
    p.blocks.push_back(b);
  }
  p.c = (Vec(5) << 1.0, -0.5, 0.25, 2.0, -1.0).finished();
  p.epsilon = kEps;
  return p;
}

/// The random family of random_models.hpp with y2 = x4 alone.
tsobs::TSModel random_ts_model(int rules, unsigned seed) { return tsobs::test::random_ts_model(rules, seed, 0.0); }

DesignSettings lipschitz_max_beta_settings(std::optional<double> bound_w) {
  DesignSettings ds;
  ds.condition = Condition::Lipschitz;
  ds.objective = Objective::MaxBeta;
  ds.bound_w = bound_w;
  return ds;
}

}  // namespace

TEST_CASE("barrier: closed-form optima", "[unit][barrier]") {
  const std::string algo = BARRIER_ALGORITHM();
  INFO("algorithm " << algo);
  SECTION("min eigenvalue (one block, one variable)") {
    std::mt19937 rng(7);
    const Mat A = random_symmetric(rng, 5, 1.0);
    Eigen::SelfAdjointEigenSolver<Mat> es(A);
    require_optimum(run(min_eig_problem(A), algo), -(es.eigenvalues().minCoeff() - kEps));
  }
  SECTION("hyperbola (curved boundary)") {
    const SolveResult r = run(hyperbola_problem(), algo);
    require_optimum(r, 2.0 + 2.0 * kEps);
    CHECK(r.iterations > 0);
    // The start x = 0 is infeasible: phase 1 ran, and ended at a strictly feasible point.
    CHECK(r.phase1_iterations > 0);
    CHECK(r.phase1_iterations < r.iterations);
    CHECK(r.phase1_s.has_value());
    CHECK(!r.phase1_s_lower.has_value());
    // The stopping rule's bound is within the tolerance (of max(1, |cᵀx|), here cᵀx summed over
    // the same two variables as the rule: no rounding between them).
    CHECK(r.gap_bound >= 0.0);
    CHECK(r.gap_bound <= kTol * std::max(1.0, std::abs(r.objective)) * (algo == "primal" ? 1.0 : 100.0));
    if (algo == "primal") {
      CHECK(r.stop_reason == StopReason::BarrierParameter);
      CHECK(std::isnan(r.complementarity));  // the primal method has no dual iterate
    } else {
      CHECK((r.stop_reason == StopReason::GapBelowTolerance || r.stop_reason == StopReason::GapBelowResidualTerm ||
             r.stop_reason == StopReason::CertifiedGap));
      CHECK(r.complementarity >= 0.0);
      CHECK(r.complementarity <= r.gap_bound);
    }
  }
  SECTION("an active variable bound and a fixed variable") {
    // min −x  s.t.  x + y − 6 <= −ε, y ∈ [2, 2] fixed, x <= 10: x* = 4 − ε.
    Problem p;
    p.vars = {var("x", -kInf, 10.0), var("y", 2.0, 2.0)};
    Block b;
    b.name = "x + y - 6";
    b.size = 1;
    b.coefs = {{0, 0, 0, 1.0}, {1, 0, 0, 1.0}, {-1, 0, 0, -6.0}};
    p.blocks = {b};
    p.c = (Vec(2) << -1.0, 0.0).finished();
    p.epsilon = kEps;
    const SolveResult r = run(p, algo);
    require_optimum(r, -(4.0 - kEps));
    CHECK(r.x(1) == 2.0);
    // The same with the bound tighter than the block: x* = 3.
    p.vars[0].upper = 3.0;
    require_optimum(run(p, algo), -3.0);
  }
  SECTION("a strictly feasible x0 skips phase 1 and reaches the same optimum") {
    SolverSettings s;
    s.x0 = (Vec(2) << 3.0, 3.0).finished();
    require_optimum(run(hyperbola_problem(), algo, s), 2.0 + 2.0 * kEps);
  }
  SECTION("a feasibility problem (c = 0) returns a strictly feasible point") {
    Problem p = hyperbola_problem();
    p.c.setZero();
    const SolveResult r = run(p, algo);
    REQUIRE(r.status == SolveStatus::Optimal);
    CHECK(r.stop_reason == StopReason::FeasibilityProblem);
    CHECK(r.worst_lambda_max < -kEps);
  }
}

TEST_CASE("barrier: infeasible problems are detected in phase 1", "[unit][barrier]") {
  const std::string algo = BARRIER_ALGORITHM();
  INFO("algorithm " << algo);
  SECTION("diag(x + 1, 1 − x): s* = 1 + ε") {
    const SolveResult r = run(infeasible_diag_problem(), algo);
    INFO(r.message);
    REQUIRE(r.status == SolveStatus::Infeasible);
    CHECK(r.stop_reason == StopReason::Phase1Infeasible);
    CHECK_THAT(r.message, Contains("s*"));
    // A lower bound on s* = 1 + ε (proved up to the centring tolerance that kGapSlack covers),
    // below phase 1's last s; phase 2 did not run.
    REQUIRE(r.phase1_s_lower.has_value());
    REQUIRE(r.phase1_s.has_value());
    CHECK(*r.phase1_s_lower > 0.0);
    CHECK(*r.phase1_s_lower <= (1.0 + kEps) * (1.0 + kGapSlack * kTol));
    CHECK(*r.phase1_s_lower <= *r.phase1_s);
    CHECK(r.phase1_iterations == r.iterations);
    CHECK(std::isnan(r.gap_bound));
    // Every x has max λ = 1 + |x| >= 1: the returned point cannot do better, and phase 1 has
    // moved from the start's 1 + |x0| towards it.
    CHECK(r.worst_lambda_max >= 1.0 - 1e-12);
    CHECK(r.worst_lambda_max <= 2.0);
  }
  SECTION("no Lyapunov matrix for an unstable A: He(P A) ⪯ −εI, P ⪰ I with A = I") {
    // He(P) = 2P ⪰ 2I can never be ⪯ −εI.
    Problem p;
    p.vars = {var("p0"), var("p1"), var("p2")};
    Block lyap;
    lyap.name = "2P";
    lyap.size = 2;
    lyap.coefs = {{0, 0, 0, 2.0}, {1, 1, 0, 2.0}, {2, 1, 1, 2.0}};
    Block pos;
    pos.name = "I - P";
    pos.size = 2;
    pos.coefs = {{-1, 0, 0, 1.0}, {-1, 1, 1, 1.0}, {0, 0, 0, -1.0}, {1, 1, 0, -1.0}, {2, 1, 1, -1.0}};
    p.blocks = {lyap, pos};
    p.c = Vec::Zero(3);
    p.epsilon = kEps;
    const SolveResult r = run(p, algo);
    INFO(r.message);
    CHECK(r.status == SolveStatus::Infeasible);
    CHECK(r.worst_lambda_max > 0.0);
  }
}

TEST_CASE("barrier: unbounded problems", "[unit][barrier]") {
  const std::string algo = BARRIER_ALGORITHM();
  INFO("algorithm " << algo);
  SECTION("min −x s.t. −x <= −ε") {
    Problem p;
    p.vars = {var("x")};
    Block b;
    b.name = "-x";
    b.size = 1;
    b.coefs = {{0, 0, 0, -1.0}};
    p.blocks = {b};
    p.c = -Vec::Ones(1);
    p.epsilon = kEps;
    const SolveResult r = run(p, algo);
    INFO(r.message);
    CHECK(r.status == SolveStatus::Unbounded);
    CHECK(r.stop_reason == StopReason::Unbounded);
  }
  SECTION("a variable no block sees, with c pointing to an infinite bound") {
    Problem p = hyperbola_problem();
    p.vars.push_back(var("free"));
    p.c = (Vec(3) << 1.0, 1.0, 1.0).finished();
    const SolveResult r = run(p, algo);
    INFO(r.message);
    CHECK(r.status == SolveStatus::Unbounded);
    CHECK_THAT(r.message, Contains("free"));
  }
}

TEST_CASE("barrier: bilinear problems are refused as a status", "[unit][barrier]") {
  Problem p = hyperbola_problem();
  p.blocks[0].bilinear.push_back({0, 1, 1, 0, 0.5});
  const SolveResult r = run(p, BARRIER_ALGORITHM());
  CHECK(r.status == SolveStatus::NumericalError);
  CHECK(r.message == "barrier backend: affine problems only; use ipopt for max-alpha");
  CHECK(r.raw_status_name == "bilinear_unsupported");
  CHECK(r.stop_reason == StopReason::Unsupported);
  Vec x = Vec::Ones(2);
  CHECK_THROWS_AS(evaluate_barrier(p, x, 1.0), std::invalid_argument);
}

TEST_CASE("barrier: limits and bad input", "[unit][barrier][badinput]") {
  const std::string algo = BARRIER_ALGORITHM();
  INFO("algorithm " << algo);
  SECTION("iteration limit") {
    SolverSettings s;
    s.max_iterations = 1;
    const SolveResult r = run(hyperbola_problem(), algo, s);
    CHECK(r.status == SolveStatus::IterationLimit);
    CHECK(r.stop_reason == StopReason::IterationLimit);
    CHECK(r.iterations <= 1);
  }
  SECTION("time limit") {
    SolverSettings s;
    s.time_limit_s = 1e-9;  // expires before the first Newton step
    const SolveResult r = run(hyperbola_problem(), algo, s);
    CHECK(r.status == SolveStatus::TimeLimit);
    CHECK(r.stop_reason == StopReason::TimeLimit);
  }
  SECTION("x0 of the wrong size") {
    SolverSettings s;
    s.x0 = Vec::Zero(3);
    CHECK_THROWS_AS(run(hyperbola_problem(), algo, s), std::invalid_argument);
  }
  SECTION("an algorithm name the barrier does not have") {
    CHECK_THROWS_WITH(run(hyperbola_problem(), "LD_MMA"), Contains("--algorithm") && Contains("primal-dual or primal"));
  }
  SECTION("an invalid problem") {
    Problem p = hyperbola_problem();
    p.c = Vec::Zero(1);
    CHECK_THROWS_AS(run(p, algo), std::invalid_argument);
  }
}

TEST_CASE("solver settings: the backends' options validate their defaults and name a bad field",
          "[unit][barrier][badinput]") {
  CHECK_NOTHROW(SolverSettings{}.validate());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Every real field: NaN and a value just outside its documented range are refused by name.
  struct RealCase {
    const char* field;
    double BarrierOptions::*member;
    double outside;
  };
  const RealCase reals[] = {
      {"mu", &BarrierOptions::mu, 1.0},
      {"newton_tolerance", &BarrierOptions::newton_tolerance, 0.0},
      {"decrement_floor", &BarrierOptions::decrement_floor, 1.0},
      {"armijo", &BarrierOptions::armijo, 0.5},
      {"backtrack", &BarrierOptions::backtrack, 1.0},
      {"tau", &BarrierOptions::tau, 1.0},
      {"residual_slack", &BarrierOptions::residual_slack, 0.5},
      {"collapse", &BarrierOptions::collapse, -0.01},
      {"damping", &BarrierOptions::damping, 0.0},
      {"min_step", &BarrierOptions::min_step, 0.0},
      {"max_move", &BarrierOptions::max_move, kInf},
      {"unbounded", &BarrierOptions::unbounded, 0.0},
      {"diverged", &BarrierOptions::diverged, -1.0},
      {"border_density", &BarrierOptions::border_density, 1.5},
  };
  for (const RealCase& c : reals) {
    const std::string name = std::string("BarrierOptions::") + c.field;
    INFO(name);
    for (const double v : {nan, c.outside}) {
      SolverSettings s;
      s.barrier.*c.member = v;
      CHECK_THROWS_WITH(s.validate(), Contains(name));
    }
  }
  struct IntCase {
    const char* field;
    int BarrierOptions::*member;
    int outside;
  };
  const IntCase ints[] = {{"stall_iterations", &BarrierOptions::stall_iterations, 0},
                          {"certify_attempts", &BarrierOptions::certify_attempts, -1},
                          {"border_max", &BarrierOptions::border_max, -1},
                          {"refinement_steps", &BarrierOptions::refinement_steps, -1}};
  for (const IntCase& c : ints) {
    const std::string name = std::string("BarrierOptions::") + c.field;
    INFO(name);
    BarrierOptions o;
    o.*c.member = c.outside;
    CHECK_THROWS_WITH(o.validate(), Contains(name));
  }
  BarrierOptions o;
  o.method = static_cast<BarrierOptions::Method>(5);  // not an enumerator
  CHECK_THROWS_WITH(o.validate(), Contains("BarrierOptions::method"));
  IpoptOptions io;
  io.mu_strategy = static_cast<IpoptOptions::MuStrategy>(5);
  CHECK_THROWS_WITH(io.validate(), Contains("IpoptOptions::mu_strategy"));
  // The barrier refuses bad options before any work, as bad input.
  SolverSettings bad;
  bad.barrier.tau = 1.0;
  CHECK_THROWS_WITH(make_backend("barrier")->solve(hyperbola_problem(), bad), Contains("BarrierOptions::tau"));
}

TEST_CASE("solver settings: set_algorithm names --algorithm and the values of the backend", "[unit][barrier][badinput]") {
  SolverSettings s;
  set_algorithm(s, "barrier", "primal");
  CHECK(s.barrier.method == BarrierOptions::Method::Primal);
  set_algorithm(s, "barrier", "");  // empty: the settings as they are
  CHECK(s.barrier.method == BarrierOptions::Method::Primal);
  set_algorithm(s, "barrier", "primal-dual");
  CHECK(s.barrier.method == BarrierOptions::Method::PrimalDual);
  set_algorithm(s, "ipopt", "adaptive");
  CHECK(s.ipopt.mu_strategy == IpoptOptions::MuStrategy::Adaptive);
  set_algorithm(s, "nlopt", "LD_MMA");
  CHECK(s.nlopt.algorithm == NloptOptions::Algorithm::LD_MMA);
  CHECK_THROWS_WITH(set_algorithm(s, "ipopt", "LD_MMA"), Contains("--algorithm") && Contains("monotone or adaptive"));
  CHECK_THROWS_WITH(set_algorithm(s, "barrier", "monotone"), Contains("--algorithm") && Contains("primal-dual or primal"));
  CHECK_THROWS_WITH(set_algorithm(s, "cplex", "primal"), Contains("cplex"));
  CHECK_THROWS_AS(set_algorithm(s, "nlopt", "ld_mma"), std::invalid_argument);  // names are exact
}

TEST_CASE("barrier: the result says not run until it ran", "[unit][barrier]") {
  const SolveResult fresh;
  CHECK(fresh.status == SolveStatus::NotRun);
  CHECK(fresh.stop_reason == StopReason::NotRun);
  CHECK(std::isnan(fresh.gap_bound));
  const SolveResult r = make_backend("barrier")->solve(hyperbola_problem(), SolverSettings{});  // default algorithm
  CHECK(r.backend == "barrier");
  CHECK(r.raw_status_name == "converged");
  CHECK(r.stop_reason != StopReason::NotRun);
  CHECK(r.time_s >= 0.0);
  // The other backends name their reason in raw_status_name.
  for (const std::string backend : {"ipopt", "nlopt"}) {
    INFO(backend);
    CHECK(make_backend(backend)->solve(hyperbola_problem(), SolverSettings{}).stop_reason == StopReason::BackendReported);
  }
}

TEST_CASE("barrier: every stop reason has its own name", "[unit][barrier]") {
  std::set<std::string> names;
  const int last = static_cast<int>(StopReason::BackendReported);
  for (int i = 0; i <= last; ++i) {
    const std::string name = to_string(static_cast<StopReason>(i));
    INFO(i << " " << name);
    CHECK(name != "unknown");
    CHECK(names.insert(name).second);
  }
  CHECK(std::string(to_string(StopReason::GapBelowTolerance)) == "gap_below_tolerance");
}

TEST_CASE("barrier: gradient and Hessian against finite differences", "[unit][barrier]") {
  std::mt19937 rng(11);
  const Problem p = random_structured_problem(rng);
  const double t = 3.0;
  Vec x(5);
  x << 0.1, -0.2, 0.15, 0.5, -0.3;
  const BarrierEvaluation ev = evaluate_barrier(p, x, t);
  REQUIRE(ev.feasible);
  const int nv = p.num_vars();

  // Central differences: truncation O(h²·|f'''|) and rounding O(eps·|f|/h). With |f| ~ 10 and
  // third derivatives O(10) here, h = 1e-5 makes both <= 1e-9; 1e-6 relative leaves headroom.
  const double h = 1e-5;
  const double rel = 1e-6;
  Mat Hfd(nv, nv);
  for (int j = 0; j < nv; ++j) {
    Vec xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    const BarrierEvaluation ep = evaluate_barrier(p, xp, t);
    const BarrierEvaluation em = evaluate_barrier(p, xm, t);
    REQUIRE(ep.feasible);
    REQUIRE(em.feasible);
    CHECK_THAT(ev.gradient(j), WithinAbs((ep.value - em.value) / (2 * h), rel * std::max(1.0, std::abs(ev.gradient(j)))));
    Hfd.col(j) = (ep.gradient - em.gradient) / (2 * h);
  }
  const double scale = std::max(1.0, ev.hessian.cwiseAbs().maxCoeff());
  CHECK((ev.hessian - Hfd).cwiseAbs().maxCoeff() <= rel * scale);
  CHECK((ev.hessian - ev.hessian.transpose()).cwiseAbs().maxCoeff() == 0.0);

  // The dense formula, from Block::derivative (independent of the sparse coefficient lists):
  // H_ij = Σ_k tr(S_k F_ki S_k F_kj) + bound terms, g_j = t c_j + Σ_k tr(S_k F_kj) + bound terms.
  Mat Hd = Mat::Zero(nv, nv);
  Vec gd = t * p.c;
  for (const Block& b : p.blocks) {
    const Mat Z = -b.evaluate(x) - p.epsilon * Mat::Identity(b.size, b.size);
    const Mat S = Z.inverse();
    for (int i = 0; i < nv; ++i) {
      const Mat Fi = b.derivative(x, i);
      gd(i) += (S * Fi).trace();
      for (int j = 0; j < nv; ++j) Hd(i, j) += (S * Fi * S * b.derivative(x, j)).trace();
    }
  }
  for (int j = 0; j < nv; ++j) {
    if (std::isfinite(p.vars[j].lower)) {
      const double d = 1.0 / (x(j) - p.vars[j].lower);
      gd(j) -= d;
      Hd(j, j) += d * d;
    }
    if (std::isfinite(p.vars[j].upper)) {
      const double d = 1.0 / (p.vars[j].upper - x(j));
      gd(j) += d;
      Hd(j, j) += d * d;
    }
  }
  // Same quantity computed in a different order: rounding only, ~1e3 eps of the scale.
  CHECK((ev.hessian - Hd).cwiseAbs().maxCoeff() <= 1e3 * std::numeric_limits<double>::epsilon() * scale);
  CHECK((ev.gradient - gd).cwiseAbs().maxCoeff() <= 1e3 * std::numeric_limits<double>::epsilon() * std::max(1.0, gd.cwiseAbs().maxCoeff()));

  // And the pattern is the structure: variables 0 and 3 share no block, so H(0, 3) is exactly 0.
  CHECK(ev.hessian(0, 3) == 0.0);
  // Outside the domain nothing is computed.
  Vec out = x;
  out(3) = 2.5;  // beyond the upper bound 2
  CHECK_FALSE(evaluate_barrier(p, out, t).feasible);
}

TEST_CASE("barrier: primal-dual Newton matrix against the dense formula", "[unit][barrier]") {
  // The backend forms B_ij = Σ_k tr(F_ki X_k F_kj Z_k⁻¹) as a Gram matrix of H_i = L⁻¹ F_i R
  // (Z = L Lᵀ, X = R Rᵀ), H_i from a low-rank form of F_i when F_i has few pivot rows and as a
  // dense product otherwise. The coefficients below cover each form: one pivot (e_a gᵀ + g e_aᵀ,
  // a W coefficient of a lipschitz rule block), two pivots (a P coefficient), a single
  // off-diagonal entry (a gain-bound block), a diagonal (γ I: n pivots, dense) and a random
  // dense matrix, over two blocks sharing variables.
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  auto pivot_matrix = [&](int n, const std::vector<int>& pivots) {
    Mat F = Mat::Zero(n, n);
    for (int s : pivots) {
      Vec v(n);
      for (int i = 0; i < n; ++i) v(i) = g(rng);
      F.row(s) += v.transpose();
      F.col(s) += v;
    }
    return F;
  };
  Problem p;
  p.vars = {var("one pivot"), var("two pivots"), var("entry"), var("diagonal"), var("dense")};
  const int sizes[] = {10, 6};
  for (int k = 0; k < 2; ++k) {
    const int n = sizes[k];
    Block b;
    b.name = "structured " + std::to_string(k);
    b.size = n;
    add_dense(b, -1, -6.0 * Mat::Identity(n, n));
    add_dense(b, 0, pivot_matrix(n, {k + 1}));
    add_dense(b, 1, pivot_matrix(n, {0, n - 1}));
    Mat E = Mat::Zero(n, n);
    E(n - 1, 2) = E(2, n - 1) = 1.5;
    add_dense(b, 2, E);
    if (k == 0) add_dense(b, 3, Mat::Identity(n, n));
    add_dense(b, 4, random_symmetric(rng, n, 0.8));
    p.blocks.push_back(b);
  }
  p.c = Vec::Ones(5);
  p.epsilon = kEps;
  Vec x(5);
  x << 0.05, -0.04, 0.1, 0.2, -0.03;
  std::vector<Mat> X;
  for (const Block& b : p.blocks) {
    Mat A(b.size, b.size);
    for (int i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
    X.push_back(A * A.transpose() + Mat::Identity(b.size, b.size));
  }
  const Mat B = evaluate_pd_matrix(p, x, X);
  Mat Bd = Mat::Zero(5, 5);
  for (std::size_t k = 0; k < p.blocks.size(); ++k) {
    const Block& b = p.blocks[k];
    const Mat Z = -b.evaluate(x) - p.epsilon * Mat::Identity(b.size, b.size);
    REQUIRE(Eigen::LLT<Mat>(Z).info() == Eigen::Success);
    const Mat S = Z.inverse();
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) Bd(i, j) += (b.derivative(x, i) * X[k] * b.derivative(x, j) * S).trace();
  }
  INFO("B =\n" << B << "\ndense formula =\n" << Bd);
  // Z ≈ 6I here (cond < 10) and X well-conditioned: both are sums of O(n³) products of O(1)
  // terms, so they agree to rounding, ~1e3 eps of the scale as in the Hessian test above.
  const double scale = std::max(1.0, Bd.cwiseAbs().maxCoeff());
  CHECK((B - Bd).cwiseAbs().maxCoeff() <= 1e3 * std::numeric_limits<double>::epsilon() * scale);
  // Variable 3 only touches block 0; the "entry" coefficient is genuinely coupled to it there.
  CHECK(B(3, 2) != 0.0);
  // Bad input is an exception naming what is wrong.
  CHECK_THROWS_WITH(evaluate_pd_matrix(p, x, {X[0]}), Catch::Contains("blocks"));
  Vec outside = x;
  outside(3) = 10.0;
  CHECK_THROWS_WITH(evaluate_pd_matrix(p, outside, X), Catch::Contains("strictly inside"));
}

TEST_CASE("barrier: the Newton system is solved to rounding with and without a dense border", "[unit][barrier]") {
  // An arrowhead like the observer problems': every block has three variables of its own (the
  // W_i) and shares two with all other blocks (P, γ). With 12 blocks the two shared variables
  // meet all 38 and are eliminated as a dense border by their Schur complement; with 2 blocks
  // every variable meets at least half of the 8 and the whole matrix is one CHOLMOD factor.
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (const int blocks : {12, 2}) {
    Problem p;
    p.vars = {var("shared 0"), var("shared 1")};
    for (int k = 0; k < blocks; ++k) {
      Block b;
      b.name = "rule " + std::to_string(k);
      b.size = 6;
      add_dense(b, -1, -6.0 * Mat::Identity(6, 6));
      add_dense(b, 0, random_symmetric(rng, 6, 0.8));
      add_dense(b, 1, random_symmetric(rng, 6, 0.8));
      for (int a = 0; a < 3; ++a) {
        p.vars.push_back(var("local " + std::to_string(k) + "." + std::to_string(a)));
        add_dense(b, static_cast<int>(p.vars.size()) - 1, random_symmetric(rng, 6, 0.5));
      }
      p.blocks.push_back(b);
    }
    const int n = static_cast<int>(p.vars.size());
    p.c = Vec::Ones(n);
    p.epsilon = kEps;
    const Vec x = 0.01 * Vec::Random(n);  // Z ≈ 6I: well inside every block
    std::vector<Mat> X;
    for (const Block& b : p.blocks) {
      Mat A(b.size, b.size);
      for (int i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
      X.push_back(A * A.transpose() + Mat::Identity(b.size, b.size));
    }
    Vec rhs(n);
    for (int i = 0; i < n; ++i) rhs(i) = g(rng);
    INFO(blocks << " blocks, " << n << " variables");
    const PdSystemSolve sol = solve_pd_system(p, x, X, rhs);
    REQUIRE(sol.factorized);
    CHECK(sol.border == (blocks == 12 ? 2 : 0));
    const Mat B = evaluate_pd_matrix(p, x, X);
    const Vec dense = B.ldlt().solve(rhs);
    // A backward-stable factorisation of this well-conditioned B (Z ≈ 6I, X ≻ I) leaves a
    // residual of a few n·eps of ‖B‖‖x‖ (n <= 38 here): 1e3 eps is that bound with room, and a
    // wrong Schur complement or a wrong border permutation leaves O(1).
    const double eps = std::numeric_limits<double>::epsilon();
    const auto tol = [&](const Vec& v) {
      return 1e3 * eps * (B.cwiseAbs().rowwise().sum().maxCoeff() * v.lpNorm<Eigen::Infinity>() + rhs.lpNorm<Eigen::Infinity>());
    };
    CHECK((B * sol.unrefined - rhs).lpNorm<Eigen::Infinity>() <= tol(sol.unrefined));
    CHECK((B * sol.solution - rhs).lpNorm<Eigen::Infinity>() <= tol(sol.solution));
    // And it is the solution: cond(B) is small, so the two solves agree to about cond·(that).
    const double cond = [&] {
      Eigen::SelfAdjointEigenSolver<Mat> es(B);
      return es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff();
    }();
    REQUIRE(cond < 1e6);
    CHECK((sol.solution - dense).lpNorm<Eigen::Infinity>() <= 1e3 * eps * cond * dense.lpNorm<Eigen::Infinity>());
    CHECK_THROWS_WITH(solve_pd_system(p, x, X, Vec::Zero(n + 1)), Contains("rhs has"));
  }
}

TEST_CASE("barrier: primal and primal-dual agree on a random structured problem", "[unit][barrier]") {
  // Random blocks over overlapping variable subsets, every variable in [−5, 5]: a compact
  // feasible set (x = 0 strictly inside), so a finite optimum that the two algorithms must agree
  // on. They share the Newton-matrix assembly but not the path, the steps or the stopping rule.
  std::mt19937 rng(5);
  Problem p = random_structured_problem(rng);
  for (Variable& v : p.vars) {
    v.lower = std::max(v.lower, -5.0);
    v.upper = std::min(v.upper, 5.0);
  }
  const SolveResult a = run(p, "primal");
  const SolveResult b = run(p, "primal-dual");
  INFO(a.message << " / " << b.message);
  REQUIRE(a.status == SolveStatus::Optimal);
  REQUIRE(b.status == SolveStatus::Optimal);
  CHECK_THAT(a.objective, WithinAbs(b.objective, 2.0 * kGapSlack * kTol * std::max(1.0, std::abs(b.objective))));
}

namespace {

struct FamilyRun {
  SolveResult result;
  Formulation formulation;
  double gamma = 0.0;
};

/// bound_w: κ_W of ‖W_i‖ <= κ_W (DesignSettings default 1e4).
FamilyRun solve_family(int rules, bool default_x0, const std::string& algorithm = "primal-dual",
                       std::optional<double> bound_w = DesignSettings{}.bound_w, double tolerance = kTol) {
  const tsobs::TSModel m = random_ts_model(rules, 2024);
  const DesignSettings ds = lipschitz_max_beta_settings(bound_w);
  FamilyRun fr;
  fr.formulation = build_formulation(m, ds);
  SolverSettings s;
  set_algorithm(s, "barrier", algorithm);
  s.tolerance = tolerance;
  if (default_x0) s.x0 = default_start(fr.formulation, ds);
  fr.result = make_backend("barrier")->solve(fr.formulation.problem, s);
  fr.gamma = fr.result.x.size() ? fr.result.x(fr.formulation.gamma_var) : kInf;
  std::printf("barrier/%-11s lipschitz max-beta n=6 p=2 r=%4d (%s start): %-8s %8.3f s  %4d steps  "
              "gamma* = %.10g  vars = %d  blocks = %zu\n",
              algorithm.c_str(), rules, default_x0 ? "default" : "zero", to_string(fr.result.status),
              fr.result.time_s, fr.result.iterations, fr.gamma, fr.formulation.problem.num_vars(),
              fr.formulation.problem.blocks.size());
  return fr;
}

void check_family_run(const FamilyRun& fr) {
  INFO(fr.result.message);
  REQUIRE(fr.result.status == SolveStatus::Optimal);
  CHECK(fr.result.worst_lambda_max < -kEps);
  CHECK(fr.gamma > 0.0);
}

}  // namespace

TEST_CASE("barrier: structured lipschitz max-beta family (build_formulation)", "[unit][barrier]") {
  const FamilyRun r16 = solve_family(16, true);
  check_family_run(r16);
  const FamilyRun r16z = solve_family(16, false);  // through phase 1
  check_family_run(r16z);
  // Two starts, one optimum (the optimal value is unique even when the point is not).
  CHECK_THAT(r16z.gamma, WithinRel(r16.gamma, kGapSlack * kTol));
  // The primal method reaches it along another path.
  const FamilyRun r16p = solve_family(16, true, "primal");
  check_family_run(r16p);
  CHECK_THAT(r16p.gamma, WithinRel(r16.gamma, 2.0 * kGapSlack * kTol));
  const FamilyRun r64 = solve_family(64, true);
  check_family_run(r64);
  // The 64-rule family contains the 16 rules: more constraints, min γ cannot decrease.
  CHECK(r64.gamma >= r16.gamma * (1.0 - kGapSlack * kTol));
}

TEST_CASE("barrier: the primal-dual stop reason and its measures satisfy the stopping rule", "[unit][barrier]") {
  // follow_path_pd stops when the gap estimate B = G + R (complementarity G, dual-residual term R)
  // is <= 100·tol·s, s = max(1, |cᵀx|), and G <= tol·s (GapBelowTolerance) or (phase 2, the
  // residual term at its floor, no damped step just before) G <= B − G (GapBelowResidualTerm).
  // The result carries G and B as the rule computed them (G recomputed at the same iterate by the
  // same operations: the same double), so the rule's inequalities hold exactly. r = 16 and 64 stop
  // on G <= tol·s; the residual branch is reached only at r >= 2048 of the benchmark family.
  const double eps = std::numeric_limits<double>::epsilon();
  for (int rules : {16, 64}) {
    const FamilyRun fr = solve_family(rules, true);
    check_family_run(fr);
    const SolveResult& res = fr.result;
    INFO(res.message);
    // The rule's s is of cᵀx over the free variables, the result's objective over all of them:
    // the same nonzero terms in another grouping, within N·u relative (N variables; the error
    // bound of a dot product) — s is taken that much larger.
    const double s = std::max(1.0, std::abs(res.objective)) * (1.0 + fr.formulation.problem.num_vars() * eps);
    const double G = res.complementarity, B = res.gap_bound;
    CHECK(G >= 0.0);
    CHECK(res.residual_term >= 0.0);
    CHECK(res.dual_residual >= 0.0);
    CHECK(!res.gap_certified);
    CHECK(G <= B);  // B = fl(G + R) with R >= 0
    CHECK(B <= 100.0 * kTol * s);
    if (res.stop_reason == StopReason::GapBelowTolerance) {
      CHECK_THAT(res.message, Contains("<= tolerance·max(1, |cᵀx|);"));
      CHECK(G <= kTol * s);
    } else {
      REQUIRE(res.stop_reason == StopReason::GapBelowResidualTerm);
      CHECK_THAT(res.message, Contains("<= the dual-residual term;"));
      CHECK(G <= B - G);  // the rule's own difference, of the same doubles
    }
    // The estimate against a true bound: the primal method's optimum, within its m/t (kGapSlack
    // covers the centring tolerance, see there), must lie within B of the primal–dual objective.
    const FamilyRun pr = solve_family(rules, true, "primal");
    check_family_run(pr);
    CHECK(pr.result.stop_reason == StopReason::BarrierParameter);
    CHECK(std::abs(fr.result.objective - pr.result.objective) <= B + kGapSlack * kTol * s);
  }
}

TEST_CASE("barrier: a tolerance below the rounding floor ends Feasible with a sound gap bound", "[unit][barrier]") {
  // At tol = 1e-14 the stopping rule cannot be met: the dual residual stops falling at its
  // rounding floor (measured on this family at r = 16: Optimal at 1e-12 after 38 steps, Feasible
  // at 1e-13 and 1e-14 at the same best point). The run must say Feasible, not Optimal, and return
  // the iterate with the smallest gap bound B — and that bound must be a sound one: with the
  // default run's optimum x_d and its bound B_d, p* lies in [cᵀx_d − B_d, cᵀx_d], so the tight
  // run's cᵀx must lie in [cᵀx_d − B_d, cᵀx_d + B].
  const FamilyRun ref = solve_family(16, true);
  check_family_run(ref);
  const double b_ref = ref.result.gap_bound;
  const FamilyRun tight = solve_family(16, true, "primal-dual", DesignSettings{}.bound_w, 1e-14);
  INFO(ref.result.message << "\n" << tight.result.message);
  REQUIRE(tight.result.status == SolveStatus::Feasible);
  CHECK(tight.result.stop_reason == StopReason::Stalled);
  const double b_tight = tight.result.gap_bound;
  CHECK(b_tight > 0.0);
  // The bounds are of cᵀx over the free variables, the objectives summed over all of them: N·u
  // relative apart at most (the error bound of a dot product of N terms).
  const double rounding = ref.formulation.problem.num_vars() * std::numeric_limits<double>::epsilon() *
                          std::max(1.0, std::abs(ref.result.objective));
  CHECK(tight.result.objective >= ref.result.objective - b_ref - rounding);
  CHECK(tight.result.objective <= ref.result.objective + b_tight + rounding);
  // The smallest bound of the path: no larger than the one the default tolerance stopped at (the
  // two runs share their iterates up to that stop, and compute that iterate's bound by the same
  // operations: besides stopping and the gap certificate, which does not move the iterate, the
  // tolerance enters only the damped-direction test of follow_path_pd, which neither run reaches
  // here).
  CHECK(b_tight <= b_ref);
}

namespace {

ReferenceResult reference(const std::string& solver, const Problem& problem, const std::string& name) {
  const std::string path = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") +
                           "/tsobs_test_barrier_" + name + ".dat-s";
  export_sdpa(problem, path, "barrier test " + name);
  ReferenceResult ref = run_reference_solver(solver, path, 120.0);
  std::remove(path.c_str());
  return ref;
}

}  // namespace

TEST_CASE("barrier: agrees with SDPA and CSDP on exported lipschitz problems", "[unit][barrier][sdpa]") {
  SECTION("SDPA, r = 16, κ_W = 100") {
    const FamilyRun fr = solve_family(16, true, "primal-dual", 100.0);
    check_family_run(fr);
    const ReferenceResult ref = reference("sdpa", fr.formulation.problem, "r16_kw100");
    INFO(ref.message << "\n" << ref.output_tail);
    REQUIRE(ref.status == "optimal");
    // SDPA stops at a relative gap of 1e-6 (sdpa.cpp), the barrier at 1e-8.
    CHECK_THAT(fr.result.objective, WithinRel(ref.objective, 1e-6));
  }
  SECTION("CSDP, r = 16, default κ_W = 1e4") {
    // With the gains at κ_W = 1e4 the references are less accurate than their gap tolerances
    // suggest, because dual residuals of ~1e-9 multiply gains of 1e4: SDPA reports pdOPT at
    // 0.7024396, 6.8e-5 above the strictly feasible point the barrier returns (0.7023921, checked
    // feasible in the exported problem too), and CSDP's own x (its dual y) gives cᵀx = 0.7023781,
    // 2e-5 below but infeasible by 1.3e-9 relative. CSDP's primal objective tr(F_0 X) (8 printed
    // digits) is the value the barrier must match.
    const FamilyRun fr = solve_family(16, true);
    check_family_run(fr);
    const ReferenceResult ref = reference("csdp", fr.formulation.problem, "r16");
    INFO(ref.message << "\n" << ref.output_tail);
    REQUIRE(ref.status == "optimal");
    // 8 printed digits and CSDP's 1e-8 gap: 1e-6 relative leaves a factor 100.
    CHECK_THAT(fr.result.objective, WithinRel(ref.printed_primal, 1e-6));
  }
}

TEST_CASE("barrier: lipschitz family timing at r = 256, 1024", "[.][barrier-timing]") {
  const FamilyRun r64p = solve_family(64, true, "primal");
  check_family_run(r64p);
  const FamilyRun r256 = solve_family(256, true);
  check_family_run(r256);
  const FamilyRun r1024 = solve_family(1024, true);
  check_family_run(r1024);
  CHECK(r1024.gamma >= r256.gamma * (1.0 - kGapSlack * kTol));
  CHECK_THAT(r64p.gamma, WithinRel(solve_family(64, true).gamma, 2.0 * kGapSlack * kTol));
}

TEST_CASE("barrier: the iterates do not depend on the thread count", "[unit][barrier]") {
  // BarrierOptions::threads: each block is formed by the same code in every thread, and the sums
  // over blocks are taken in block order, so every bit of the result must agree — tolerance 0.
  // 67 rules: the chunks of 8·threads blocks do not divide it, so the last chunk is partial; both
  // algorithms, and a start through phase 1 (the zero start) as well as the default start.
  // One and three threads (chunks of 8 and 24 blocks: both partial at the end, and 3 does not
  // divide the block count); two threads added nothing but a third of the time (224 s of the
  // sanitizer stage for the three counts).
  const tsobs::TSModel m = random_ts_model(67, 7);
  const DesignSettings ds = lipschitz_max_beta_settings(DesignSettings{}.bound_w);
  const Formulation f = build_formulation(m, ds);
  for (const std::string algorithm : {"primal-dual", "primal"}) {
    for (bool default_x0 : {true, false}) {
      SolveResult first;
      for (int threads : {1, 3}) {
        SolverSettings s;
        set_algorithm(s, "barrier", algorithm);
        s.barrier.threads = threads;
        if (default_x0) s.x0 = default_start(f, ds);
        const SolveResult r = make_backend("barrier")->solve(f.problem, s);
        INFO(algorithm << ", " << (default_x0 ? "default" : "zero") << " start, " << threads << " threads: " << r.message);
        REQUIRE(r.status == SolveStatus::Optimal);
        if (threads == 1) {
          first = r;
          continue;
        }
        CHECK(r.iterations == first.iterations);
        CHECK(r.objective == first.objective);
        REQUIRE(r.x.size() == first.x.size());
        CHECK((r.x.array() == first.x.array()).all());
        REQUIRE(r.dual.size() == first.dual.size());
        for (std::size_t k = 0; k < r.dual.size(); ++k) CHECK((r.dual[k].array() == first.dual[k].array()).all());
      }
    }
  }
}

TEST_CASE("barrier: the thread count is validated", "[unit][barrier]") {
  for (int bad : {-1, 5000}) {
    SolverSettings s;
    s.barrier.threads = bad;
    CHECK_THROWS_WITH(make_backend("barrier")->solve(hyperbola_problem(), s), Contains("BarrierOptions::threads"));
  }
}

TEST_CASE("barrier: progress is reported once per outer iteration, in order", "[unit][barrier]") {
  const tsobs::TSModel m = random_ts_model(8, 3);
  const DesignSettings ds = lipschitz_max_beta_settings(DesignSettings{}.bound_w);
  const Formulation f = build_formulation(m, ds);
  std::vector<SolveProgress> seen;
  SolverSettings s;  // zero start: phase 1, then phase 2
  s.progress = [&](const SolveProgress& p) { seen.push_back(p); };
  const SolveResult r = make_backend("barrier")->solve(f.problem, s);
  INFO(r.message);
  REQUIRE(r.status == SolveStatus::Optimal);
  REQUIRE(!seen.empty());
  CHECK(seen.front().stage == "phase 1");
  CHECK(seen.back().stage == "phase 2");
  for (std::size_t k = 1; k < seen.size(); ++k) {
    CHECK(seen[k].iteration >= seen[k - 1].iteration);
    CHECK(seen[k].elapsed_s >= seen[k - 1].elapsed_s);
  }
  CHECK(seen.back().iteration <= r.iterations);
  // The last report is of the returned point: its objective is the result's (same cᵀx).
  CHECK(seen.back().objective == r.objective);
}

TEST_CASE("barrier: a primal-dual stall far from the tolerance restarts primal-dual from a centred start",
          "[unit][barrier]") {
  // The FJRM z2 dmvt margin problem at alpha = 0 (P, W_i pushed to their bounds 1e4 from P = 2I):
  // the first primal-dual run stalls with a dual residual its short dual steps cannot reduce.
  // The restart (driver.cpp follow) ends with a dual point, which the alpha search needs for its
  // slope; the primal method, the last fallback, gives none.
  const tsobs::TSModel m = tsobs::load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/fjrm-z2.json");
  DesignSettings d;
  d.condition = Condition::Dmvt;
  d.objective = Objective::Feasible;
  SolverSettings pd;
  const DesignRun a = solve_design(m, d, "barrier", pd);
  INFO(a.result.message);
  REQUIRE(a.result.status == SolveStatus::Optimal);
  CHECK_FALSE(a.result.dual.empty());
  // The same optimum as the primal method's: both stop within the tolerance 1e-8 of the optimum
  // relative to max(1, |t*|) (the primal-dual estimate within 100 times that, path.hpp); 1e-5
  // leaves room for both.
  SolverSettings primal;
  set_algorithm(primal, "barrier", "primal");
  const DesignRun b = solve_design(m, d, "barrier", primal);
  REQUIRE(b.result.status == SolveStatus::Optimal);
  CHECK(std::abs(a.objective - b.objective) <= 1e-5 * std::max(1.0, std::abs(b.objective)));
}
