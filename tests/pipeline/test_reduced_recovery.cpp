// The reduced formulation end to end (docs/design.md §4 "reduced formulation"): random lipschitz
// models with the bounds lifted (no P bound, no gain bound), solved with the gains eliminated and
// recovered by the projection lemma's construction (reduced.hpp). Every model the reduced solve
// finds feasible must end with a design that verify proves from the gains file alone, or with an
// honest "no design recovered" naming the rule whose rounding cannot be decided. The regression
// of a review: the recovery used to aim every rule block at the margin ε alone, so at every back-off
// the recovered margin stayed ~2e-6 against a rounding bound ~1.5e-5, and 9 of 15 such models
// ended without a design.

#include "tsobs/pipeline/design_pipeline.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

using namespace tsobs;

namespace {

/// r rules A0 + D_i (A0 = −I + skew, D_i with entries N(0, 0.3²)), n states, p random outputs:
/// feasible for lipschitz max-beta when a common quadratic observer exists, which the reduced
/// solve decides.
TSModel random_lipschitz_model(std::mt19937_64& rng, int n, int p, int r, const std::string& name) {
  std::normal_distribution<double> N(0.0, 1.0);
  Mat S = Mat::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) S(i, j) = N(rng), S(j, i) = -S(i, j);
  const Mat A0 = -Mat::Identity(n, n) + S;
  TSModel m;
  m.name = name;
  for (int i = 0; i < n; ++i) m.states.push_back("x" + std::to_string(i + 1));
  m.inputs = {"u"};
  for (int j = 0; j < p; ++j) m.outputs.push_back("y" + std::to_string(j + 1));
  for (int i = 0; i < r; ++i) {
    Mat D(n, n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) D(a, b) = 0.3 * N(rng);
    m.A.push_back(A0 + D);
    m.B.push_back(Mat::Zero(n, 1));
  }
  m.C = Mat(p, n);
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < n; ++b) m.C(a, b) = N(rng);
  m.validate();
  return m;
}

}  // namespace

TEST_CASE("reduced recovery: random lipschitz models with the bounds lifted are verified", "[pipeline][reduced]") {
  std::mt19937_64 rng(20);
  int feasible = 0, verified = 0;
  for (int k = 0; k < 15; ++k) {
    const int n = 3 + k % 4, p = 1 + k % 2, r = 2 + k % 7;
    const TSModel m = random_lipschitz_model(rng, n, p, r, "lip-" + std::to_string(k));
    pipeline::Settings s;
    s.design.condition = Condition::Lipschitz;
    s.design.objective = synth::Objective::MaxBeta;
    s.design.bound_p = std::nullopt;
    s.design.bound_w = std::nullopt;
    s.design.reduced = true;
    s.compute_beta_required = false;
    const pipeline::Result res = pipeline::run_design(m, s);
    const synth::DesignRun& run = res.run;
    INFO("model " << k << " (n = " << n << ", p = " << p << ", r = " << r << "): " << run.result.message << " / "
                  << res.message);
    // Feasible: the reduced solve found its optimum (the reduced problem is the full problem with
    // unbounded gains, docs/design.md §4).
    if (run.result.status != synth::SolveStatus::Optimal && !run.has_design) continue;
    ++feasible;
    if (res.verified()) {
      ++verified;
      // Re-proved from the gains file alone, and β* within the back-off of the reduced optimum.
      CHECK(verify::certify(m, *res.gains).verdict == verify::Verdict::Verified);
      const double beta_red = 1.0 / std::sqrt(run.reduced_objective);
      CHECK(res.gains->beta <= beta_red * (1.0 + 1e-12));
      CHECK(res.gains->beta >= beta_red / std::sqrt(1.0 + run.backoff) * (1.0 - 1e-12));
      std::printf("reduced recovery lip-%-2d n=%d p=%d r=%d: beta %.10g (reduced %.10g), back-off %.1g, "
                  "max ||W_i|| %.3g, max ||G_i|| %.3g, margin/proof bound >= %.3g\n",
                  k, n, p, r, res.gains->beta, beta_red, run.backoff, run.recovery.max_norm_W,
                  run.recovery.max_norm_G, run.recovery.min_margin_ratio);
    } else {
      // Not verified: only an honest "no design recovered" with the rounding named is allowed.
      CHECK(!run.has_design);
      CHECK(run.result.message.find("no design recovered") != std::string::npos);
      CHECK(run.result.message.find("rounding") != std::string::npos);
    }
  }
  std::printf("reduced recovery: %d of %d feasible random lipschitz models verified\n", verified, feasible);
  CHECK(feasible >= 10);
  CHECK(verified == feasible);
}

TEST_CASE("reduced recovery: the formulation auto chooses", "[pipeline][reduced]") {
  synth::DesignSettings d;
  d.condition = Condition::Lipschitz;
  d.objective = synth::Objective::MaxBeta;
  // The default gain bound keeps W in the problem: full.
  CHECK_FALSE(pipeline::auto_reduced(d, "auto"));
  d.bound_w = std::nullopt;
  CHECK(pipeline::auto_reduced(d, "auto"));
  CHECK(pipeline::auto_reduced(d, "barrier"));
  CHECK_FALSE(pipeline::auto_reduced(d, "ipopt"));  // measured on the barrier only
  d.objective = synth::Objective::MaxAlpha;         // bilinear: not eliminated
  CHECK_FALSE(pipeline::auto_reduced(d, "auto"));
  d.objective = synth::Objective::Feasible;
  d.beta = 0.1;
  d.condition = Condition::Dmvt;  // one common gain
  CHECK_FALSE(pipeline::auto_reduced(d, "auto"));
  d.condition = Condition::Nominal;
  CHECK(pipeline::auto_reduced(d, "auto"));
}

TEST_CASE("reduced recovery: a reduced run's dual gives the certified interval", "[pipeline][reduced]") {
  // The reduced problem's multipliers mapped to the full blocks (Z = N_V Z_r N_Vᵀ, certificates.cpp)
  // are re-checked by verify like any other: the design's β* and the dual bound bracket the optimum.
  // With unbounded gains the mapped multiplier must annihilate the gain terms exactly (C Z = 0):
  // so here C measures states (rows of I, an exact basis of ker C), as the FJRM's encoder and
  // velocity do; for a general C the residual is at rounding level and no bound covers every W.
  std::mt19937_64 rng(5);
  for (int k = 0; k < 3; ++k) {
    TSModel m = random_lipschitz_model(rng, 4, 2, 3, "lip-dual-" + std::to_string(k));
    m.C.setZero();
    m.C(0, k % 4) = 1.0;
    m.C(1, (k + 2) % 4) = 1.0;
    pipeline::Settings s;
    s.design.condition = Condition::Lipschitz;
    s.design.objective = synth::Objective::MaxBeta;
    s.design.bound_p = 100.0;
    s.design.bound_w = std::nullopt;
    s.design.reduced = true;
    s.compute_beta_required = false;
    const pipeline::Result res = pipeline::run_design(m, s);
    INFO("model " << k << ": " << res.run.result.message << " / " << res.message);
    REQUIRE(res.verified());
    REQUIRE(res.interval);
    CHECK(res.interval->lower == res.gains->beta);
    CHECK(res.interval->upper >= res.interval->lower);
    // The barrier's gap 1e-8 relative on γ, plus the back-off: the interval is narrow.
    CHECK(res.interval->relative_width <= 1e-5 + res.run.backoff);
    CHECK(res.optimality != "contradicted");
  }
}
