// The Euler discrete observer's blocks in the design problem (DesignSettings::sample_time,
// docs/design.md §12.8): the block against its dense formula, the settings it refuses, a design
// for a period that the continuous design alone does not reach, and the largest decay rate with
// the blocks, each checked by verify's independent sample-period certificate.

#include "tsobs/model/model_file.hpp"
#include "tsobs/synth/conditions.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/synth/max_alpha.hpp"
#include "tsobs/verify/sample_period.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>

using namespace tsobs;
using Catch::Matchers::Contains;

namespace {

TSModel two_rule() { return load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/two-rule.json"); }

const synth::Block& block_named(const synth::Problem& pb, const std::string& name) {
  for (const auto& b : pb.blocks)
    if (b.name == name) return b;
  FAIL("no block " << name);
  return pb.blocks.front();
}

}  // namespace

TEST_CASE("discrete design block: -[[(1 - 2 alpha T) P, (P M)'], [P M, P]], P M = P + T(P A - W C)", "[unit][discrete]") {
  const TSModel m = two_rule();
  synth::DesignSettings s;
  s.condition = synth::Condition::Nominal;
  s.alpha = 0.3;
  s.sample_time = 0.07;
  const synth::Formulation f = synth::build_formulation(m, s);
  std::mt19937 g(5);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Vec x(f.problem.num_vars());
  for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = U(g);
  const Mat P = f.P_value(x);
  for (int i = 0; i < m.rules(); ++i) {
    const Mat W = f.W_value(x, i);
    const Mat PM = P + s.sample_time * (P * m.A[i] - W * m.C);
    Mat expect(4, 4);
    expect << -(1.0 - 2.0 * s.alpha * s.sample_time) * P, -PM.transpose(), -PM, -P;
    expect -= x(f.t_var) * Mat::Identity(4, 4);  // feasible: the margin variable t, as the rule blocks
    const Mat got = block_named(f.problem, "discrete rule " + std::to_string(i + 1)).evaluate(x);
    CHECK((got - expect).cwiseAbs().maxCoeff() <= 1e-14 * (1.0 + expect.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("discrete design blocks: what they refuse", "[unit][discrete]") {
  synth::DesignSettings s;
  s.sample_time = -1.0;
  CHECK_THROWS_WITH(s.validate(), Contains("sample_time"));
  s.sample_time = std::nan("");
  CHECK_THROWS_WITH(s.validate(), Contains("sample_time"));
  s.sample_time = 0.01;
  s.condition = synth::Condition::Lipschitz;
  s.objective = synth::Objective::MaxBeta;
  CHECK_THROWS_WITH(s.validate(), Contains("nominal and dmvt only"));
  s.condition = synth::Condition::Nominal;
  s.objective = synth::Objective::Feasible;
  s.reduced = true;
  s.bound_w = std::nullopt;
  CHECK_THROWS_WITH(s.validate(), Contains("reduced"));
}

TEST_CASE("discrete design: a period the continuous design does not reach, certified by verify", "[problem][discrete]") {
  // examples/two-rule.json, nominal, alpha = 0.5, the default bounds: the continuous design's gains
  // run to the ||W_i|| bound and its Euler observer contracts only below ~0.2 ms. Designed for
  // T = 50 ms, verify proves the period, at a rate of at least alpha (rho^2 <= 1 - 2 alpha T).
  const TSModel m = two_rule();
  synth::DesignSettings s;
  s.condition = synth::Condition::Nominal;
  s.alpha = 0.5;
  const double T = 0.05;
  auto certified_at = [&](const synth::DesignSettings& ds) {
    const synth::DesignRun run = synth::solve_design(m, ds, "barrier");
    REQUIRE(run.has_design);
    GainsFile gains = synth::to_gains_file(m, ds, run);
    REQUIRE(verify::certify(m, gains).verdict == verify::Verdict::Verified);
    return verify::certify_sample_period(m, gains, T);
  };
  const verify::SamplePeriodCertificate plain = certified_at(s);
  CHECK(plain.verdict == verify::Verdict::Inconclusive);
  s.sample_time = T;
  const verify::SamplePeriodCertificate designed = certified_at(s);
  INFO(designed.message);
  REQUIRE(designed.verdict == verify::Verdict::Verified);
  // The design's blocks give rho^2 <= 1 - 2 alpha T with margin epsilon; the certificate proves
  // 0.99 of the best rate of the design's P, so at least 0.99 * 2 alpha.
  CHECK(1.0 - designed.rho * designed.rho >= 0.99 * 2.0 * s.alpha * T);
}

TEST_CASE("discrete design: max-alpha with the discrete blocks closes its bracket, verify certifies the period",
          "[problem][discrete]") {
  // The margin's slope on a discrete block is 2T tr(Z11 P) (alpha enters as 2 alpha T P there),
  // not the rule blocks' 2 tr(Z11 P): with the rule blocks' slope the Newton steps from the
  // feasible side are ~1/T too short and the search creeps until its 40 solves run out. With it,
  // two-rule at T = 0.05 s closes in 17 solves at alpha* ~ 8.75 (20 continuous-only).
  const TSModel m = two_rule();
  synth::DesignSettings s;
  s.condition = synth::Condition::Nominal;
  s.objective = synth::Objective::MaxAlpha;
  const double T = 0.05;
  s.sample_time = T;
  const synth::AlphaSearch a = synth::search_max_alpha(m, s, "barrier");
  INFO(a.message);
  REQUIRE(a.design.has_design);
  CHECK_FALSE(a.stopped);
  REQUIRE(std::isfinite(a.alpha_hi));
  // Closed to the width of a certified optimum (pipeline::Settings::optimal_width, 1e-5 relative):
  // the search aims at 1e-6 but may end just above a probe that was neither feasible nor refuted.
  CHECK(a.alpha_hi - a.alpha_lo <= 1e-5 * a.alpha_lo);
  CHECK(a.probes.size() <= 30);
  // The blocks cap alpha below 1/(2T) (rho^2 = 1 - 2 alpha T >= 0) and below the continuous alpha*.
  CHECK(a.alpha_lo < 1.0 / (2.0 * T));
  synth::DesignSettings fs = s;
  fs.objective = synth::Objective::Feasible;
  fs.alpha = a.alpha_lo;
  GainsFile gains = synth::to_gains_file(m, fs, a.design);
  REQUIRE(verify::certify(m, gains).verdict == verify::Verdict::Verified);
  const verify::SamplePeriodCertificate sp = verify::certify_sample_period(m, gains, T);
  INFO(sp.message);
  REQUIRE(sp.verdict == verify::Verdict::Verified);
  CHECK(1.0 - sp.rho * sp.rho >= 0.99 * 2.0 * a.alpha_lo * T);
}
