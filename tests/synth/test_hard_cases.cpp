// Numerically hard cases (README "What tsobs guarantees") through the library: design + solver-independent
// certification. Every expected answer is known analytically (see each model's description in
// tests/hard/): nothing may come back verified unless it is, and time limits are honoured.

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/model/scaling.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/verify/certify.hpp"

#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <random>
#include <string>

using namespace tsobs;

namespace {

TSModel hard_model(const std::string& name) {
  return load_model_file(std::string(TSOBS_SOURCE_DIR) + "/tests/hard/" + name + ".json");
}

bool finished(const synth::DesignRun& r) {
  return r.result.status == synth::SolveStatus::Optimal || r.result.status == synth::SolveStatus::Feasible;
}

/// The certificate of a run, from the model and the recovered gains only.
verify::Certificate certify_run(const TSModel& m, const synth::DesignSettings& s, const synth::DesignRun& r) {
  REQUIRE(r.has_design);
  return verify::certify(m, synth::to_gains_file(m, s, r));
}

/// Uniform in [-1, 1) from the raw 64-bit output (portable, unlike std::uniform_real_distribution).
double unif(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-52 - 1.0; }

}  // namespace

TEST_CASE("nearly infeasible lipschitz LMI: honest on both sides of beta* = 0.5", "[hard][barrier]") {
  // x' = -0.5x, no usable output: feasible iff beta < 0.5 (best p = 2), margin ~ 1e-9 at the edge.
  const TSModel m = hard_model("edge-scalar");
  synth::DesignSettings s;
  s.condition = synth::Condition::Lipschitz;
  s.objective = synth::Objective::Feasible;
  s.beta = 0.5 * (1.0 - 1e-9);
  const synth::DesignRun below = synth::solve_design(m, s, "barrier");
  const verify::Certificate cb = certify_run(m, s, below);
  CHECK(cb.verdict == verify::Verdict::Verified);
  CHECK(cb.margin < 1e-7);  // really at the edge
  s.beta = 0.5 * (1.0 + 1e-9);
  const synth::DesignRun above = synth::solve_design(m, s, "barrier");
  if (above.has_design) CHECK(certify_run(m, s, above).verdict != verify::Verdict::Verified);
}

TEST_CASE("nearly infeasible nominal LMI: alpha* = 0.7 set by an unobservable mode", "[hard][barrier]") {
  const TSModel m = hard_model("edge-alpha");
  synth::DesignSettings s;
  s.alpha = 0.7 - 1e-9;
  const synth::DesignRun below = synth::solve_design(m, s, "barrier");
  CHECK(certify_run(m, s, below).verdict == verify::Verdict::Verified);
  // Above the edge: the detectability certificate exists and re-checks.
  DetectabilitySettings ds;
  ds.alpha = 0.7 + 1e-9;
  const DetectabilityReport rep = analyze_detectability(m, ds);
  REQUIRE(rep.certificate);
  CHECK(verify::check_infeasibility_certificate(m.A, m.C, *rep.certificate).valid);
  s.alpha = 0.7 + 1e-9;
  const synth::DesignRun above = synth::solve_design(m, s, "barrier");
  if (above.has_design) CHECK(certify_run(m, s, above).verdict != verify::Verdict::Verified);
}

TEST_CASE("unbounded max-beta without bounds: no finished optimum short of the formulation's cap",
          "[hard][barrier]") {
  const TSModel m = hard_model("unbounded-beta");  // C = I: sup beta* = infinity
  synth::DesignSettings s;
  s.condition = synth::Condition::Lipschitz;
  s.objective = synth::Objective::MaxBeta;
  s.bound_p.reset();
  s.bound_w.reset();
  synth::SolverSettings sv;
  sv.time_limit_s = 5.0;
  const synth::DesignRun r = synth::solve_design(m, s, "barrier", sv);
  // Either the backend says it did not finish, or it finished at the cap beta* <= 1/sqrt(eps)
  // that gamma >= epsilon puts on the problem (then the CLI names the cap).
  if (finished(r)) CHECK(r.design.beta >= 0.5 / std::sqrt(s.epsilon));
  else SUCCEED("backend status " << synth::to_string(r.result.status));
}

TEST_CASE("badly scaled plant: fails unscaled, verified scaled, certified in original coordinates",
          "[hard][barrier][scaling]") {
  const TSModel m = hard_model("badly-scaled-1e12");
  synth::DesignSettings s;
  s.bound_p = 10.0;
  const synth::DesignRun plain = synth::solve_design(m, s, "barrier");
  if (plain.has_design) CHECK(certify_run(m, s, plain).verdict != verify::Verdict::Verified);
  const StateScaling sc = balance_states(m);
  CHECK(sc.exponents == std::vector<int>{-10, 0, 10});
  REQUIRE(scaling_refusal("nominal", sc).empty());
  const TSModel sm = scale_model(m, sc);
  const synth::DesignRun run = synth::solve_design(sm, s, "barrier");
  REQUIRE(finished(run));
  const GainsFile gs = synth::to_gains_file(sm, s, run);
  CHECK(verify::certify(sm, gs).verdict == verify::Verdict::Verified);
  const GainsFile g = unscale_gains(gs, m, sc);
  const verify::Certificate c = verify::certify(m, g);  // the original model, the original P, G
  CHECK(c.verdict == verify::Verdict::Verified);
  // Exactly the same closed loops up to similarity: max Re eig agrees to rounding.
  CHECK(c.max_real_eig_rules == Approx(verify::certify(sm, gs).max_real_eig_rules).epsilon(1e-6));
}

TEST_CASE("planted unobservable subspaces in seeded random models: certified infeasible", "[hard][detect]") {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    std::mt19937_64 g(seed);
    const int n = 4 + static_cast<int>(seed % 3), k = 1 + static_cast<int>(seed % 2), p = 2, r = 3;
    // Random orthogonal Q; in z = Qᵀx each rule is [[R_i, X_i], [0, S_i]] and C = [0, C2].
    Mat M(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) M(i, j) = unif(g);
    const Mat Q = Eigen::HouseholderQR<Mat>(M).householderQ();
    TSModel m;
    m.name = "planted-" + std::to_string(seed);
    for (int i = 0; i < n; ++i) m.states.push_back("x" + std::to_string(i + 1));
    m.inputs = {"u"};
    m.outputs = {"y1", "y2"};
    for (int i = 0; i < r; ++i) {
      Mat Az(n, n);
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) Az(a, b) = unif(g);
      Az.bottomLeftCorner(n - k, k).setZero();
      // Restricted dynamics: shift so that the average has an eigenvalue with Re >= 0.
      Az.topLeftCorner(k, k) += (0.2 + 2.0) * Mat::Identity(k, k);  // |entries| < 1: eig shift
      m.A.push_back(Q * Az * Q.transpose());
      m.B.push_back(Mat::Ones(n, 1));
    }
    Mat Cz = Mat::Zero(p, n);
    for (int a = 0; a < p; ++a)
      for (int b = k; b < n; ++b) Cz(a, b) = unif(g);
    m.C = Cz * Q.transpose();
    const DetectabilityReport rep = analyze_detectability(m);
    INFO("seed " << seed << ", n " << n << ", k " << k);
    CHECK_FALSE(rep.detectable);
    CHECK(rep.common_unobservable_basis.cols() >= k);
    REQUIRE(rep.certificate);
    CHECK(verify::check_infeasibility_certificate(m.A, m.C, *rep.certificate).valid);
  }
}

TEST_CASE("optimum approached only as the gains blow up", "[hard][ipopt]") {
  const TSModel m = hard_model("gain-blowup");  // dmvt, sup alpha = 0.5 not attained
  synth::DesignSettings s;
  s.condition = synth::Condition::Dmvt;
  s.objective = synth::Objective::MaxAlpha;
  const synth::DesignRun bounded = synth::solve_design(m, s, "ipopt");
  REQUIRE(finished(bounded));
  const verify::Certificate cb = certify_run(m, s, bounded);
  CHECK(cb.verdict == verify::Verdict::Verified);
  CHECK(bounded.design.alpha < 0.5);
  CHECK(bounded.design.alpha > 0.45);
  // Without bounds: whatever the backend returns, a verified point is verified at its own alpha,
  // which stays below the supremum; and the time limit is honoured.
  s.bound_p.reset();
  s.bound_w.reset();
  synth::SolverSettings sv;
  sv.time_limit_s = 0.5;
  const auto t0 = std::chrono::steady_clock::now();
  const synth::DesignRun free = synth::solve_design(m, s, "ipopt", sv);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(dt <= 0.5 + 0.5);  // slack: one Ipopt iteration of this 2-state problem is ~1 ms
  if (free.has_design) {
    const GainsFile g = synth::to_gains_file(m, s, free);
    if (verify::certify(m, g).verdict == verify::Verdict::Verified) CHECK(g.alpha < 0.5);
  }
}
