// Unit tests of the design conditions (synth/src/conditions.cpp) and of the design driver
// (synth/src/design.cpp). The rule and bound blocks are compared with the dense formulas of
// docs/design.md §3, written out again here independently of the block builder.

#include "tsobs/model/model_file.hpp"
#include "tsobs/synth/conditions.hpp"
#include "tsobs/synth/design.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

using namespace tsobs;
using namespace tsobs::synth;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

Mat he(const Mat& X) { return X + X.transpose(); }

double lambda_max(const Mat& M) {
  Eigen::SelfAdjointEigenSolver<Mat> es(M, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

// n = 3, p = 1, two rules, with structured mismatch and two Jacobian vertices.
TSModel small_model() {
  TSModel m;
  m.name = "small";
  m.states = {"x1", "x2", "x3"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  Mat A1(3, 3), A2(3, 3);
  A1 << 0, 1, 0, 0, 0, 1, -1, -2, -1.5;
  A2 << 0, 1, 0, 0, 0, 1, -2, -1, -0.5;
  m.A = {A1, A2};
  m.B = {Mat::Zero(3, 1), Mat::Zero(3, 1)};
  m.C = (Mat(1, 3) << 1, 0, 0).finished();
  Mismatch mm;
  mm.H = (Mat(3, 1) << 0, 0, 1).finished();
  mm.E = (Mat(1, 3) << 1, 0, 0).finished();
  m.mismatch = mm;
  m.jacobian_vertices = {A1, A2};
  m.beta_required_upper = 0.1;
  m.beta_required_structured = 0.05;
  return m;
}

DesignSettings settings_for(Condition c, Objective o) {
  DesignSettings s;
  s.condition = c;
  s.objective = o;
  if ((c == Condition::Lipschitz || c == Condition::Structured) && o != Objective::MaxBeta) s.beta = 0.3;
  s.alpha = o == Objective::MaxAlpha ? 0.0 : 0.25;
  return s;
}

// Reads P, W_i, the scalars straight from the index maps (not through P_value).
struct Unknowns {
  Mat P;
  std::vector<Mat> W;
  double t = 0, gamma = 0, beta2 = 0, alpha = 0;
};
Unknowns read_unknowns(const Formulation& f, const Vec& x) {
  Unknowns u;
  u.P = Mat(f.n, f.n);
  for (int a = 0; a < f.n; ++a)
    for (int b = 0; b < f.n; ++b) u.P(a, b) = x(f.P_index[a][b]);
  for (const auto& Wi : f.W_index) {
    Mat W(f.n, f.p);
    for (int a = 0; a < f.n; ++a)
      for (int j = 0; j < f.p; ++j) W(a, j) = x(Wi[a][j]);
    u.W.push_back(W);
  }
  u.t = f.t_var >= 0 ? x(f.t_var) : 0.0;
  u.gamma = f.gamma_var >= 0 ? x(f.gamma_var) : f.gamma_fixed;
  u.beta2 = f.beta2_var >= 0 ? x(f.beta2_var) : f.beta2_fixed;
  u.alpha = f.alpha_var >= 0 ? x(f.alpha_var) : f.alpha_fixed;
  return u;
}

// docs/design.md §3, rule i, written densely.
Mat rule_formula(const TSModel& m, const Formulation& f, const Mat& P, const Mat& W, const Mat& A, double alpha,
                 double gamma, double beta2, double t) {
  const int n = f.n;
  const Mat X = he(P * A - W * m.C) + 2 * alpha * P;
  Mat M;
  switch (f.condition) {
    case Condition::Nominal:
    case Condition::Dmvt: M = X; break;
    case Condition::Lipschitz:
      M = Mat(2 * n, 2 * n);
      M << X + Mat::Identity(n, n), P, P, -gamma * Mat::Identity(n, n);
      break;
    case Condition::Structured: {
      const Mat& H = m.mismatch->H;
      const Mat& E = m.mismatch->E;
      const int q = static_cast<int>(H.cols());
      M = Mat(n + q, n + q);
      M << X + beta2 * E.transpose() * E, P * H, H.transpose() * P, -Mat::Identity(q, q);
      break;
    }
  }
  return M - t * Mat::Identity(M.rows(), M.cols());
}

Vec random_x(int size, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Vec x(size);
  for (int j = 0; j < size; ++j) x(j) = U(g);
  return x;
}

}  // namespace

TEST_CASE("condition and objective names round-trip", "[unit][conditions]") {
  for (Condition c : {Condition::Nominal, Condition::Lipschitz, Condition::Structured, Condition::Dmvt})
    CHECK(parse_condition(to_string(c)) == c);
  for (Objective o : {Objective::Feasible, Objective::MaxBeta, Objective::MaxAlpha})
    CHECK(parse_objective(to_string(o)) == o);
  CHECK_THROWS_WITH(parse_condition("lmi"), Contains("'lmi'") && Contains("nominal") && Contains("lipschitz") &&
                                                Contains("structured") && Contains("dmvt"));
  CHECK_THROWS_WITH(parse_objective("max_beta"),
                    Contains("'max_beta'") && Contains("feasible") && Contains("max-beta") && Contains("max-alpha"));
}

TEST_CASE("default design settings are valid", "[unit][conditions]") {
  CHECK_NOTHROW(DesignSettings{}.validate());
  DesignSettings s;
  s.condition = Condition::Lipschitz;
  s.objective = Objective::MaxBeta;
  CHECK_NOTHROW(s.validate());
}

TEST_CASE("design settings that make no sense throw, naming the option", "[unit][conditions][badinput]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto with = [](auto change) {
    DesignSettings s;
    change(s);
    return s;
  };
  CHECK_THROWS_WITH(with([](auto& s) { s.alpha = -0.1; }).validate(), Contains("alpha"));
  CHECK_THROWS_WITH(with([&](auto& s) { s.alpha = nan; }).validate(), Contains("alpha"));
  CHECK_THROWS_WITH(with([](auto& s) { s.epsilon = 0.0; }).validate(), Contains("epsilon"));
  CHECK_THROWS_WITH(with([&](auto& s) { s.epsilon = nan; }).validate(), Contains("epsilon"));
  CHECK_THROWS_WITH(with([](auto& s) { s.bound_p = 1.0; }).validate(), Contains("bound_p"));
  CHECK_THROWS_WITH(with([&](auto& s) { s.bound_p = nan; }).validate(), Contains("bound_p"));
  CHECK_THROWS_WITH(with([](auto& s) { s.bound_w = 0.0; }).validate(), Contains("bound_w"));
  CHECK_THROWS_WITH(with([&](auto& s) { s.bound_w = nan; }).validate(), Contains("bound_w"));
  CHECK_THROWS_WITH(with([&](auto& s) { s.alpha_max = nan; }).validate(), Contains("alpha_max"));
  // β where the condition has none, or missing / negative / NaN where it is needed.
  CHECK_THROWS_WITH(with([](auto& s) { s.beta = 0.1; }).validate(), Contains("beta") && Contains("nominal"));
  CHECK_THROWS_WITH(with([](auto& s) { s.condition = Condition::Lipschitz; }).validate(),
                    Contains("beta is required") && Contains("lipschitz"));
  CHECK_THROWS_WITH(with([](auto& s) {
                      s.condition = Condition::Structured;
                      s.objective = Objective::MaxAlpha;
                    }).validate(),
                    Contains("beta is required") && Contains("max-alpha"));
  CHECK_THROWS_WITH(with([](auto& s) {
                      s.condition = Condition::Lipschitz;
                      s.beta = -1.0;
                    }).validate(),
                    Contains("beta"));
  CHECK_THROWS_WITH(with([&](auto& s) {
                      s.condition = Condition::Structured;
                      s.beta = nan;
                    }).validate(),
                    Contains("beta"));
  CHECK_THROWS_WITH(with([](auto& s) {
                      s.condition = Condition::Lipschitz;
                      s.beta = 0.0;
                    }).validate(),
                    Contains("beta must be > 0"));
  // max-beta where there is no β.
  CHECK_THROWS_WITH(with([](auto& s) { s.objective = Objective::MaxBeta; }).validate(),
                    Contains("max-beta") && Contains("nominal"));
  CHECK_THROWS_WITH(with([](auto& s) {
                      s.condition = Condition::Dmvt;
                      s.objective = Objective::MaxBeta;
                    }).validate(),
                    Contains("max-beta") && Contains("dmvt"));
}

TEST_CASE("build_formulation rejects models that lack what the condition needs", "[unit][conditions][badinput]") {
  TSModel m = small_model();
  m.mismatch.reset();
  CHECK_THROWS_WITH(build_formulation(m, settings_for(Condition::Structured, Objective::Feasible)),
                    Contains("mismatch"));
  m = small_model();
  m.jacobian_vertices.clear();
  CHECK_THROWS_WITH(build_formulation(m, settings_for(Condition::Dmvt, Objective::Feasible)),
                    Contains("jacobian_vertices"));
  m = small_model();
  m.A[1] = Mat::Zero(2, 2);
  CHECK_THROWS_WITH(build_formulation(m, DesignSettings{}), Contains("model.A[1]") && Contains("3x3"));
  m = small_model();
  m.A[0](1, 1) = std::nan("");
  CHECK_THROWS_WITH(build_formulation(m, DesignSettings{}), Contains("model.A[0]") && Contains("non-finite"));
  m = small_model();
  m.C = Mat::Zero(1, 4);
  CHECK_THROWS_WITH(build_formulation(m, DesignSettings{}), Contains("model.C"));
  m = small_model();
  m.mismatch->H = Mat::Zero(2, 1);
  CHECK_THROWS_WITH(build_formulation(m, settings_for(Condition::Structured, Objective::MaxBeta)),
                    Contains("model.mismatch.H"));
}

TEST_CASE("variables: P, one W per gain, one scalar", "[unit][conditions]") {
  const TSModel m = small_model();
  const int n = 3, p = 1, r = 2;
  for (Condition c : {Condition::Nominal, Condition::Lipschitz, Condition::Structured, Condition::Dmvt}) {
    const Formulation f = build_formulation(m, settings_for(c, Objective::Feasible));
    const int gains = c == Condition::Dmvt ? 1 : r;
    INFO(to_string(c));
    CHECK(f.problem.num_vars() == n * (n + 1) / 2 + gains * n * p + 1);
    CHECK(static_cast<int>(f.W_index.size()) == gains);
    CHECK(f.common_gain == (c == Condition::Dmvt));
    CHECK(f.t_var >= 0);
    CHECK(f.problem.c(f.t_var) == 1.0);
    // Rule blocks first, then P >= I, P <= kP I and one W bound per gain.
    CHECK(static_cast<int>(f.problem.blocks.size()) == r + 2 + gains);
    CHECK(static_cast<int>(f.bound_blocks.size()) == 2 + gains);
  }
  const Formulation lb = build_formulation(m, settings_for(Condition::Lipschitz, Objective::MaxBeta));
  CHECK(lb.gamma_var >= 0);
  CHECK(lb.problem.c(lb.gamma_var) == 1.0);  // minimise γ
  CHECK(lb.problem.vars[lb.gamma_var].lower == 0.0);
  const Formulation sb = build_formulation(m, settings_for(Condition::Structured, Objective::MaxBeta));
  CHECK(sb.beta2_var >= 0);
  CHECK(sb.problem.c(sb.beta2_var) == -1.0);  // maximise β²
  DesignSettings s = settings_for(Condition::Nominal, Objective::MaxAlpha);
  s.alpha_max = 7.0;
  const Formulation ma = build_formulation(m, s);
  CHECK(ma.alpha_var >= 0);
  CHECK(ma.problem.c(ma.alpha_var) == -1.0);  // maximise α
  CHECK(ma.problem.vars[ma.alpha_var].lower == 0.0);
  CHECK(ma.problem.vars[ma.alpha_var].upper == 7.0);
  CHECK(ma.problem.has_bilinear());
  s.bound_p.reset();
  s.bound_w.reset();
  CHECK(build_formulation(m, s).problem.blocks.size() == 3);  // rules + P >= I only
}

TEST_CASE("rule blocks equal the dense formulas of docs/design.md §3", "[unit][conditions]") {
  const TSModel m = small_model();
  for (Condition c : {Condition::Nominal, Condition::Lipschitz, Condition::Structured, Condition::Dmvt})
    for (Objective o : {Objective::Feasible, Objective::MaxBeta, Objective::MaxAlpha}) {
      if (o == Objective::MaxBeta && (c == Condition::Nominal || c == Condition::Dmvt)) continue;
      const Formulation f = build_formulation(m, settings_for(c, o));
      INFO(to_string(c) << " / " << to_string(o));
      for (unsigned seed = 1; seed <= 3; ++seed) {
        const Vec x = random_x(f.problem.num_vars(), seed);
        const Unknowns u = read_unknowns(f, x);
        for (int i = 0; i < m.rules(); ++i) {
          const Mat& W = u.W[f.common_gain ? 0 : i];
          const Mat expected = rule_formula(m, f, u.P, W, f.system_matrices[i], u.alpha, u.gamma, u.beta2, u.t);
          const Mat got = f.problem.blocks[i].evaluate(x);
          REQUIRE(got.rows() == expected.rows());
          // Sums of a few dozen products of O(1) numbers: 1e3·eps is a generous rounding bound.
          CHECK((got - expected).cwiseAbs().maxCoeff() <= 1e3 * kEps);
        }
      }
    }
}

TEST_CASE("bound blocks: P >= I, P <= kP I, ||W_i|| <= kW", "[unit][conditions]") {
  const TSModel m = small_model();
  DesignSettings s;
  s.bound_p = 50.0;
  s.bound_w = 20.0;
  const Formulation f = build_formulation(m, s);
  const Vec x = random_x(f.problem.num_vars(), 7);
  const Unknowns u = read_unknowns(f, x);
  const int n = 3, p = 1;
  const auto& B = f.problem.blocks;
  const auto& bb = f.bound_blocks;
  REQUIRE(bb.size() == 4);
  CHECK(B[bb[0]].name == "P >= I");
  CHECK((B[bb[0]].evaluate(x) - (Mat::Identity(n, n) - u.P)).cwiseAbs().maxCoeff() <= 10 * kEps);
  CHECK(B[bb[1]].name == "P <= kP I");
  CHECK((B[bb[1]].evaluate(x) - (u.P - 50.0 * Mat::Identity(n, n))).cwiseAbs().maxCoeff() <= 100 * kEps);
  for (int g = 0; g < 2; ++g) {
    Mat K(n + p, n + p);
    K << 20.0 * Mat::Identity(n, n), u.W[g], u.W[g].transpose(), 20.0 * Mat::Identity(p, p);
    CHECK(B[bb[2 + g]].name == "||W_" + std::to_string(g + 1) + "|| <= kW");
    CHECK((B[bb[2 + g]].evaluate(x) + K).cwiseAbs().maxCoeff() <= 100 * kEps);
  }
}

TEST_CASE("trace normalisation eliminates the last diagonal entry of P", "[unit][conditions]") {
  const TSModel m = small_model();
  DesignSettings s = settings_for(Condition::Lipschitz, Objective::Feasible);
  s.normalisation = Normalisation::TraceEqualsN;
  const Formulation f = build_formulation(m, s);
  CHECK(f.P_index[2][2] == -1);
  CHECK(f.problem.num_vars() == 5 + 2 * 3 + 1);
  CHECK(f.problem.blocks[f.bound_blocks[0]].name == "P > 0");
  const Vec x = random_x(f.problem.num_vars(), 3);
  const Mat P = f.P_value(x);
  CHECK_THAT(P.trace(), WithinAbs(3.0, 10 * kEps));
  CHECK((P - P.transpose()).isZero(0.0));
  for (int i = 0; i < 2; ++i) {
    const Mat expected = rule_formula(m, f, P, f.W_value(x, i), m.A[i], s.alpha, f.gamma_fixed, 0.0, x(f.t_var));
    CHECK((f.problem.blocks[i].evaluate(x) - expected).cwiseAbs().maxCoeff() <= 1e3 * kEps);
  }
  CHECK((f.problem.blocks[f.bound_blocks[0]].evaluate(x) + P).cwiseAbs().maxCoeff() <= 10 * kEps);
  // Max-alpha: the bilinear α·2P also goes through the elimination.
  s.objective = Objective::MaxAlpha;
  const Formulation fa = build_formulation(m, s);
  const Vec xa = random_x(fa.problem.num_vars(), 4);
  const Mat Pa = fa.P_value(xa);
  const Mat expected = rule_formula(m, fa, Pa, fa.W_value(xa, 0), m.A[0], xa(fa.alpha_var), fa.gamma_fixed, 0.0, 0.0);
  CHECK((fa.problem.blocks[0].evaluate(xa) - expected).cwiseAbs().maxCoeff() <= 1e3 * kEps);
}

TEST_CASE("recover_design: G = P^-1 W, beta, margin without t, active bounds", "[unit][conditions]") {
  const TSModel m = small_model();
  DesignSettings s = settings_for(Condition::Lipschitz, Objective::MaxBeta);
  s.bound_p = 10.0;
  s.bound_w = 5.0;
  const Formulation f = build_formulation(m, s);
  Mat P(3, 3);
  P << 4, 1, 0, 1, 3, 0.5, 0, 0.5, 2;
  const Mat W1 = (Mat(3, 1) << 1, -2, 0.5).finished();
  const Mat W2 = (Mat(3, 1) << 0.3, 0.2, -0.1).finished();
  const double gamma = 6.25;
  Vec x = Vec::Zero(f.problem.num_vars());
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b <= a; ++b) x(f.P_index[a][b]) = P(a, b);
  for (int a = 0; a < 3; ++a) {
    x(f.W_index[0][a][0]) = W1(a);
    x(f.W_index[1][a][0]) = W2(a);
  }
  x(f.gamma_var) = gamma;
  const RecoveredDesign d = recover_design(f, x);
  CHECK((d.P - P).isZero(0.0));
  REQUIRE(d.G.size() == 2);
  // Backward-stable Cholesky solve: residual ~ eps·‖P‖·‖G‖.
  CHECK((P * d.G[0] - W1).norm() <= 100 * kEps * P.norm() * d.G[0].norm());
  CHECK((P * d.G[1] - W2).norm() <= 100 * kEps * P.norm() * d.G[1].norm());
  Eigen::SelfAdjointEigenSolver<Mat> es(P);
  CHECK_THAT(d.cond_P, WithinRel(es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff(), 1e-12));
  CHECK_THAT(d.gamma, WithinRel(gamma, 1e-15));
  CHECK_THAT(d.beta, WithinRel(0.4, 1e-15));  // 1/√6.25
  double worst = -kInf;
  for (int i = 0; i < 2; ++i)
    worst = std::max(worst, lambda_max(rule_formula(m, f, P, i == 0 ? W1 : W2, m.A[i], f.alpha_fixed, gamma, 0.0, 0.0)));
  CHECK_THAT(d.margin, WithinAbs(-worst, 1e-12));
  CHECK(d.active_bounds.empty());  // λ(P) in [1.5, 4.6], ‖W‖ <= 2.3: no bound near its limit

  // Push P to κ_P − ε (the bound as posed with the margin) and W_2 to norm κ_W − ε.
  const double eps = s.epsilon;
  const double scale = (10.0 - eps) / es.eigenvalues().maxCoeff();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b <= a; ++b) x(f.P_index[a][b]) = scale * P(a, b);
  for (int a = 0; a < 3; ++a) x(f.W_index[1][a][0]) = W2(a) * (5.0 - eps) / W2.norm();
  const RecoveredDesign d2 = recover_design(f, x);
  CHECK(d2.active_bounds == std::vector<std::string>{"P <= kP I", "||W_2|| <= kW"});

  // A margin variable t does not enter the recovered margin.
  const Formulation ft = build_formulation(m, settings_for(Condition::Nominal, Objective::Feasible));
  Vec xt = random_x(ft.problem.num_vars(), 11);
  const double m1 = recover_design(ft, xt).margin;
  xt(ft.t_var) += 5.0;
  CHECK(recover_design(ft, xt).margin == m1);
  CHECK_THROWS_AS(recover_design(ft, Vec::Zero(3)), std::invalid_argument);
}

TEST_CASE("structured beta is the square root of the beta2 variable", "[unit][conditions]") {
  const TSModel m = small_model();
  const Formulation f = build_formulation(m, settings_for(Condition::Structured, Objective::MaxBeta));
  Vec x = random_x(f.problem.num_vars(), 5);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b <= a; ++b) x(f.P_index[a][b]) = a == b ? 2.0 : 0.0;
  x(f.beta2_var) = 0.09;
  CHECK_THAT(recover_design(f, x).beta, WithinRel(0.3, 1e-15));
  const Formulation fn = build_formulation(m, DesignSettings{});
  Vec xn = Vec::Zero(fn.problem.num_vars());
  for (int a = 0; a < 3; ++a) xn(fn.P_index[a][a]) = 1.0;
  CHECK(std::isnan(recover_design(fn, xn).beta));  // nominal has no β
}

TEST_CASE("default_start is strictly inside every block where it can be", "[unit][conditions]") {
  const TSModel m = small_model();
  for (Condition c : {Condition::Nominal, Condition::Lipschitz, Condition::Structured, Condition::Dmvt}) {
    const DesignSettings s = settings_for(c, Objective::Feasible);
    const Formulation f = build_formulation(m, s);
    const Vec x0 = default_start(f, s);
    INFO(to_string(c));
    // t0 = 1 + the largest λ_max of the rule blocks: every rule block starts at λ_max <= −1,
    // and P = 2I lies strictly inside [I, κ_P I]; W = 0 inside its bound.
    CHECK(f.problem.worst_violation(x0) - f.problem.epsilon <= -1.0 + 1e-12);
  }
}

TEST_CASE("solve_design times its stages and recovers the design (ipopt)", "[conditions][design][ipopt]") {
  const TSModel m = small_model();
  DesignSettings s = settings_for(Condition::Lipschitz, Objective::MaxBeta);
  s.bound_p = 100.0;
  s.bound_w = 100.0;
  const DesignRun run = solve_design(m, s, "ipopt");
  INFO(run.result.message);
  REQUIRE(run.result.status == SolveStatus::Optimal);
  REQUIRE(run.has_design);
  CHECK(run.backend == "ipopt");
  CHECK(run.build_time_s >= 0.0);
  CHECK(run.solve_time_s > 0.0);
  CHECK(run.recover_time_s >= 0.0);
  CHECK(run.build_time_s + run.solve_time_s + run.recover_time_s <= run.total_time_s);
  CHECK(run.objective == run.formulation.problem.c.dot(run.result.x));
  // The rule blocks hold with the margin ε (minus the solver's constraint tolerance 1e-8).
  CHECK(run.design.margin >= s.epsilon - 1e-8);
  CHECK_THAT(run.design.beta, WithinRel(1.0 / std::sqrt(run.objective), 1e-12));
  // Every recovered A_i − G_i C is Hurwitz (He(P(A_i − G_i C)) ≺ 0 implies it).
  for (int i = 0; i < 2; ++i) {
    const Mat Acl = m.A[i] - run.design.G[i] * m.C;
    CHECK(Acl.eigenvalues().real().maxCoeff() < 0.0);
  }

  const GainsFile g = to_gains_file(m, s, run);
  CHECK(g.model_fingerprint == model_fingerprint(m));
  CHECK(g.condition == "lipschitz");
  CHECK(g.objective == "max-beta");
  CHECK(g.verdict == "inconclusive");
  CHECK(g.backend == "ipopt");
  CHECK(g.G.size() == 2);
  CHECK_FALSE(g.common_gain);
  CHECK((g.P - run.design.P).isZero(0.0));
  CHECK(g.beta == run.design.beta);
  CHECK(g.beta_required == 0.1);
  CHECK(g.options.at("bound_p") == 100.0);
  CHECK(g.options.at("epsilon") == s.epsilon);
  CHECK_NOTHROW(g.validate(3, 1, 2));

  DesignRun empty;
  CHECK_THROWS_WITH(to_gains_file(m, s, empty), Contains("no recovered design"));
  CHECK_THROWS_AS(solve_design(m, s, "cvxopt"), std::invalid_argument);
  DesignSettings r = s;
  r.reduced = true;
  CHECK_THROWS_WITH(solve_design(m, r, "ipopt"), Contains("reduced"));
}

TEST_CASE("dmvt gains file carries one common gain (ipopt)", "[conditions][design][ipopt]") {
  const TSModel m = small_model();
  DesignSettings s = settings_for(Condition::Dmvt, Objective::Feasible);
  s.bound_p = 100.0;
  s.bound_w = 100.0;
  const DesignRun run = solve_design(m, s, "ipopt");
  INFO(run.result.message);
  REQUIRE(run.has_design);
  const GainsFile g = to_gains_file(m, s, run);
  CHECK(g.common_gain);
  CHECK(g.G.size() == 1);
}

TEST_CASE("max-alpha: direct NLP, bisection and the closed form agree (ipopt)", "[conditions][design][ipopt]") {
  // n = 1: 2Pa − 2Wc + 2αP <= −ε with 1 + ε <= P, |W| <= κ_W − ε. The best is P = 1 + ε,
  // W = (κ_W − ε) sign(c):  α* = −a + ((κ_W − ε)|c| − ε/2) / (1 + ε).
  TSModel m;
  m.name = "scalar";
  m.states = {"x"};
  m.outputs = {"y"};
  m.A = {Mat::Constant(1, 1, 1.0)};
  m.B = {Mat::Zero(1, 0)};
  m.C = Mat::Constant(1, 1, 1.0);
  DesignSettings s;
  s.objective = Objective::MaxAlpha;
  s.bound_p = 100.0;
  s.bound_w = 10.0;
  const double eps = s.epsilon;
  const double expected = -1.0 + ((10.0 - eps) - eps / 2) / (1.0 + eps);
  const DesignRun run = solve_design(m, s, "ipopt");
  INFO(run.result.message);
  REQUIRE(run.result.status == SolveStatus::Optimal);
  // Ipopt's tolerance 1e-8 on an objective of size 9: 1e-7 relative leaves a decade of room.
  CHECK_THAT(run.design.alpha, WithinRel(expected, 1e-7));
  CHECK(run.design.active_bounds == std::vector<std::string>{"P >= I", "||W_1|| <= kW"});
  const double bis = bisect_max_alpha(m, s, "ipopt", {}, 1e-5);
  // Bisection returns a certified-feasible lower estimate within its relative tolerance.
  CHECK(bis <= expected * (1 + 1e-7));
  CHECK(bis >= expected * (1 - 2e-5));

  // α = 0 infeasible (A = +1, C = 0: nothing can stabilise): bisection says NaN.
  m.C = Mat::Zero(1, 1);
  CHECK(std::isnan(bisect_max_alpha(m, s, "ipopt")));
}

TEST_CASE("max-alpha on a 3-state model: direct NLP agrees with bisection (ipopt)", "[conditions][design][ipopt]") {
  const TSModel m = small_model();
  DesignSettings s = settings_for(Condition::Nominal, Objective::MaxAlpha);
  s.bound_p = 100.0;
  s.bound_w = 100.0;
  s.alpha_max = 50.0;
  const DesignRun run = solve_design(m, s, "ipopt");
  INFO(run.result.message);
  REQUIRE(run.result.status == SolveStatus::Optimal);
  const double bis = bisect_max_alpha(m, s, "ipopt", {}, 1e-5);
  INFO("direct " << run.design.alpha << " bisection " << bis);
  REQUIRE(std::isfinite(bis));
  // Both are within their tolerances of the same α*: the direct one to ~1e-7 (Ipopt), the
  // bisection from below to 1e-5.
  CHECK(bis <= run.design.alpha * (1 + 1e-6));
  CHECK(bis >= run.design.alpha * (1 - 2e-5));
}
