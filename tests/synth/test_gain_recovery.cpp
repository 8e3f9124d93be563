// The closed-form gain recovery of the reduced formulation (synth/src/gain_recovery.cpp,
// reduced.hpp, docs/design.md §4): the projection lemma's construction on one-state models with
// a closed-form answer, its refusal beyond the reduced margin, and on a random family: the reduced
// optimum equals the full one (with a gain bound it does not reach) within the barrier's
// tolerance, and every recovered design is proved by verify from its gains file.
#include "random_models.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/synth/reduced.hpp"
#include "tsobs/verify/certify.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <limits>

using namespace tsobs::synth;
using Catch::Matchers::Contains;

namespace {

double lambda_max(const Mat& M) {
  return Eigen::SelfAdjointEigenSolver<Mat>(M, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
}

Mat mat1(double v) { return Mat::Constant(1, 1, v); }

/// Q − He(W C) in the leading n × n block.
Mat with_gain(const Mat& Q, const Mat& W, const Mat& C) {
  const int n = static_cast<int>(C.cols());
  Mat M = Q;
  M.topLeftCorner(n, n) -= W * C + C.transpose() * W.transpose();
  return M;
}

// A few ulps of the O(1)..O(10) numbers of the one-state formulas.
constexpr double kUlps = 64.0 * std::numeric_limits<double>::epsilon();

}  // namespace

TEST_CASE("gain recovery: the certify margin factor is verify's", "[unit][reduced]") {
  // synth cannot include verify (docs/design.md §9): the recovery's copy of the factor must agree.
  CHECK(kCertifyMarginFactor == tsobs::verify::CertifySettings{}.margin_factor);
}

TEST_CASE("gain recovery: one-state closed forms", "[unit][reduced]") {
  const double p = 3.0, a = -0.7, c = GENERATE(2.0, -0.5);
  INFO("c = " << c);
  SECTION("nominal: W = (p a + mu) / c, block = -2 mu") {
    // He(P A − W C) = 2pa − 2Wc; no ker C, no other rows: Y = pa + μ, the block is −2μ exactly.
    const double mu = 0.25;
    const Mat W = projection_gain(mat1(2.0 * p * a), mat1(c), mu);
    CHECK(std::abs(W(0, 0) - (p * a + mu) / c) <= kUlps * std::abs((p * a + mu) / c));
    CHECK(std::abs(with_gain(mat1(2.0 * p * a), W, mat1(c))(0, 0) + 2.0 * mu) <= kUlps);
  }
  SECTION("lipschitz: W = (2pa + 1 + p^2/(gamma - mu) + 2 mu) / (2c), margin >= mu") {
    // Q = [2pa + 1, p; p, −γ]: the reduced block is −γ (margin γ); S = p²/(γ − μ) and
    // Y = ½(2pa + 1 + S) + μ, so the block is [−S − 2μ, p; p, −γ], and block + μI has trace < 0 and
    // determinant μ(γ − μ) > 0: negative definite, the margin is above μ for every μ < γ.
    const double gamma = 2.0;
    Mat Q(2, 2);
    Q << 2.0 * p * a + 1.0, p, p, -gamma;
    for (double mu : {1e-6, 0.5, 1.9, 1.999}) {
      INFO("mu = " << mu);
      const Mat W = projection_gain(Q, mat1(c), mu);
      const double expect = (2.0 * p * a + 1.0 + p * p / (gamma - mu) + 2.0 * mu) / (2.0 * c);
      CHECK(std::abs(W(0, 0) - expect) <= kUlps * std::abs(expect));
      const Mat M = with_gain(Q, W, mat1(c));
      CHECK(lambda_max(M) <= -mu);
      // The gain stays bounded as μ → γ (the reduced margin): p²/(γ − μ) is the only growth, and
      // it comes from the −γ block, not from a singular reduced block.
    }
    // At or past the reduced margin no gain exists.
    CHECK_THROWS_WITH(projection_gain(Q, mat1(c), gamma), Contains("reduced block's margin"));
    CHECK_THROWS_WITH(projection_gain(Q, mat1(c), 0.0), Contains("mu must be"));
  }
}

TEST_CASE("gain recovery: a ker C coupling is cancelled through the other rows", "[unit][reduced]") {
  // n = 2, C = [1, 0]: x2 is unmeasured. Lipschitz-shaped Q with a P that couples x2 to the second
  // block: the reduced block holds, so every μ below its margin is reached with a finite gain,
  // and the construction's block is ⪯ −μI.
  Mat P(2, 2);
  P << 4.0, 1.0, 1.0, 2.0;
  Mat A(2, 2);
  A << -1.0, 2.0, 0.0, -3.0;
  const double gamma = 5.0;
  Mat Q = Mat::Zero(4, 4);
  Q.topLeftCorner(2, 2) = P * A + A.transpose() * P + Mat::Identity(2, 2);
  Q.topRightCorner(2, 2) = P;
  Q.bottomLeftCorner(2, 2) = P;
  Q.bottomRightCorner(2, 2) = -gamma * Mat::Identity(2, 2);
  Mat C(1, 2);
  C << 1.0, 0.0;
  Mat N = Mat::Zero(4, 3);  // ker [C, 0]
  N(1, 0) = 1.0;
  N(2, 1) = 1.0;
  N(3, 2) = 1.0;
  const double m_red = -lambda_max(N.transpose() * Q * N);
  REQUIRE(m_red > 0.0);
  for (double f : {1e-3, 0.5, 0.99, 0.999999}) {
    const double mu = f * m_red;
    const Mat W = projection_gain(Q, C, mu);
    INFO("mu = " << mu << ", ||W|| = " << W.norm());
    // −(λ_max + μ) >= −rounding: entries O(10–100), 12 ulps of them.
    CHECK(lambda_max(with_gain(Q, W, C)) <= -mu + 1e3 * std::numeric_limits<double>::epsilon() * Q.norm());
    CHECK(W.norm() < 1e3);  // finite up to the reduced margin (no 1/(m_red − μ) growth)
  }
}

TEST_CASE("gain recovery: reduced = full on a random family, every recovered design verified", "[unit][reduced]") {
  struct Case {
    Condition condition;
    Objective objective;
  };
  const Case c = GENERATE(Case{Condition::Lipschitz, Objective::MaxBeta}, Case{Condition::Structured, Objective::MaxBeta},
                          Case{Condition::Nominal, Objective::Feasible});
  for (unsigned seed : {3u, 8u, 21u}) {
    const tsobs::TSModel m = tsobs::test::random_ts_model_with_mismatch(4, seed);
    DesignSettings ds;
    ds.condition = c.condition;
    ds.objective = c.objective;
    ds.bound_p = 100.0;
    ds.bound_w = std::nullopt;
    ds.reduced = true;
    const DesignRun red = solve_design(m, ds, "barrier");
    INFO(to_string(c.condition) << " seed " << seed << ": " << red.result.message);
    REQUIRE(red.result.status == SolveStatus::Optimal);
    REQUIRE(red.has_design);
    // The full problem with a gain bound 10 times the recovered gains: not active, so its optimum
    // is the one with unbounded gains, which the reduced problem is (the projection lemma).
    DesignSettings fs = ds;
    fs.reduced = false;
    fs.bound_w = 10.0 * std::max(1.0, red.recovery.max_norm_W);
    const DesignRun full = solve_design(m, fs, "barrier");
    INFO("full: " << full.result.message);
    REQUIRE(full.result.status == SolveStatus::Optimal);
    // Two barrier solves, each within tol·max(1, |cᵀx|) of its optimum (tol = 1e-8), plus the
    // back-off δ (relative, on γ or β²) the recovery used.
    const double scale = std::max(1.0, std::abs(full.objective));
    CHECK(std::abs(red.reduced_objective - full.objective) <= 20.0 * 1e-8 * scale);
    CHECK(std::abs(red.objective - full.objective) <= (20.0 * 1e-8 + 2.0 * red.backoff) * scale);
    // Proved from the gains file alone.
    const tsobs::GainsFile g = to_gains_file(m, ds, red);
    const tsobs::verify::Certificate cert = tsobs::verify::certify(m, g);
    INFO(cert.message);
    CHECK(cert.verdict == tsobs::verify::Verdict::Verified);
    std::printf("gain recovery %-10s seed %2u: reduced %.10g full %.10g achieved %.10g, back-off %.1g, max ||W_i|| "
                "%.3g, margin/proof bound >= %.3g\n",
                to_string(c.condition), seed, red.reduced_objective, full.objective, red.objective, red.backoff,
                red.recovery.max_norm_W, red.recovery.min_margin_ratio);
  }
}
