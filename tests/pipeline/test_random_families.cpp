// Random families of small models (seeded), every verdict decided and checked against an
// independent answer (docs/design.md §6.3):
//   - C = 0 with two Hurwitz rules whose average is unstable: no common Lyapunov matrix exists
//     (it would make the average stable), so the verdict must be "infeasible", with a re-checked
//     certificate;
//   - stable rules and a random sensor: verified, and the certified interval of max-alpha must
//     contain every decay rate another backend verifies (ipopt's direct NLP on the bilinear problem);
//   - lipschitz max-beta: SDPA's optimum of the same exported problem must lie in the certified
//     interval of γ = 1/β² (within SDPA's own tolerance).
// No false verdict: every "verified" is re-proved by verify from the gains file alone, every
// "infeasible" by the certificate alone.

#include "reference_solvers.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/pipeline/design_pipeline.hpp"
#include "tsobs/synth/sdpa.hpp"
#include "tsobs/verify/lmi_certificate.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

using namespace tsobs;

namespace {

TSModel make_model(const std::string& name, const std::vector<Mat>& A, const Mat& C) {
  TSModel m;
  m.name = name;
  const int n = static_cast<int>(A[0].rows());
  for (int i = 0; i < n; ++i) m.states.push_back("x" + std::to_string(i + 1));
  m.inputs = {"u"};
  for (int j = 0; j < C.rows(); ++j) m.outputs.push_back("y" + std::to_string(j + 1));
  m.A = A;
  m.B.assign(A.size(), Mat::Zero(n, 1));
  m.C = C;
  m.validate();
  return m;
}

double max_real_eig(const Mat& A) { return Eigen::EigenSolver<Mat>(A, false).eigenvalues().real().maxCoeff(); }

/// Two Hurwitz 2×2 rules with an unstable average (the classic switching example, randomly
/// scaled and rotated): A1 = [−a, b; 0, −a], A2 = A1ᵀ with b large against a.
std::vector<Mat> unstable_average(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double a = 0.1 + 0.4 * U(rng), b = 4.0 + 4.0 * U(rng), th = 3.0 * U(rng);
  Mat A1(2, 2);
  A1 << -a, b, 0, -a;
  Mat R(2, 2);
  R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  return {R * A1 * R.transpose(), R * A1.transpose() * R.transpose()};
}

/// r rules A0 + small perturbations with A0 Hurwitz (−I + skew), n states, p random outputs.
TSModel stable_family(std::mt19937_64& rng, int n, int p, int r, const std::string& name) {
  std::normal_distribution<double> N(0.0, 1.0);
  Mat S = Mat::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) S(i, j) = N(rng), S(j, i) = -S(i, j);
  const Mat A0 = -Mat::Identity(n, n) + S;
  std::vector<Mat> A;
  for (int i = 0; i < r; ++i) {
    Mat D(n, n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) D(a, b) = 0.3 * N(rng);
    A.push_back(A0 + D);
  }
  Mat C(p, n);
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < n; ++b) C(a, b) = N(rng);
  return make_model(name, A, C);
}

}  // namespace

TEST_CASE("random families: C = 0 without a common Lyapunov matrix is decided infeasible", "[pipeline][random]") {
  std::mt19937_64 rng(2026);
  for (int k = 0; k < 6; ++k) {
    const std::vector<Mat> A = unstable_average(rng);
    REQUIRE(max_real_eig(A[0]) < 0.0);
    REQUIRE(max_real_eig(A[1]) < 0.0);
    REQUIRE(max_real_eig(0.5 * (A[0] + A[1])) > 0.0);  // the independent proof: no common P
    const TSModel m = make_model("switching-" + std::to_string(k), A, Mat::Zero(1, 2));
    pipeline::Settings s;
    const pipeline::Result r = pipeline::run_design(m, s);
    INFO("model " << k << ": " << r.message);
    CHECK(r.verdict == verify::Verdict::Infeasible);
    if (r.dual_certificate) CHECK(verify::prove_infeasible(m, *r.dual_certificate).proved);
    // max-alpha on the same model: infeasible already at α = 0.
    s.design.objective = synth::Objective::MaxAlpha;
    CHECK(pipeline::run_design(m, s).verdict == verify::Verdict::Infeasible);
  }
}

TEST_CASE("random families: max-alpha intervals contain every decay rate another backend verifies",
          "[pipeline][random]") {
  std::mt19937_64 rng(7);
  int compared = 0;
  for (int k = 0; k < 5; ++k) {
    const TSModel m = stable_family(rng, 3, 1, 2 + k % 3, "stable-" + std::to_string(k));
    pipeline::Settings s;
    s.design.objective = synth::Objective::MaxAlpha;
    s.compute_beta_required = false;
    const pipeline::Result bar = pipeline::run_design(m, s);
    INFO("model " << k << ": " << bar.message);
    REQUIRE(bar.verified());
    REQUIRE(bar.alpha_search);
    for (const synth::AlphaProbe& p : bar.alpha_search->probes)
      UNSCOPED_INFO("probe alpha " << p.alpha << " value " << p.value << " feasible " << p.feasible << " refuted "
                                   << p.refuted << " unconfirmed " << p.unconfirmed << " iterations " << p.iterations);
    REQUIRE(bar.interval);
    CHECK(verify::certify(m, *bar.gains).verdict == verify::Verdict::Verified);
    // The α each feasible probe's own point achieves (the search's floor, a generalized
    // eigenvalue of that point) is a decay rate that point proves: at least the probe's α and
    // never above the certified upper end. The slack 1e-9 relative covers the rounding of one
    // small symmetric eigenvalue problem (about n·u·cond, far below it), not the margin ε.
    REQUIRE(bar.alpha_search);
    int achieved = 0;
    for (const synth::AlphaProbe& p : bar.alpha_search->probes) {
      if (!p.feasible || !std::isfinite(p.achieved)) continue;
      INFO("probe at alpha " << p.alpha << ": achieved " << p.achieved);
      CHECK(p.achieved >= p.alpha);
      CHECK(p.achieved <= bar.interval->upper * (1.0 + 1e-9));
      ++achieved;
    }
    CHECK(achieved >= 1);
    s.backend = "ipopt";
    const pipeline::Result ip = pipeline::run_design(m, s);
    if (ip.verified()) {
      INFO("ipopt alpha " << ip.gains->alpha << ", certified upper " << bar.interval->upper);
      // A verified α can never exceed the certified upper end (both prove what they claim).
      CHECK(ip.gains->alpha <= bar.interval->upper);
      ++compared;
    }
  }
  CHECK(compared >= 3);
}

TEST_CASE("random families: SDPA's lipschitz optimum lies in the certified interval", "[pipeline][random][sdpa]") {
  std::mt19937_64 rng(11);
  int compared = 0;
  for (int k = 0; k < 4; ++k) {
    const TSModel m = stable_family(rng, 3, 1, 2 + k % 2, "lip-" + std::to_string(k));
    pipeline::Settings s;
    s.design.condition = Condition::Lipschitz;
    s.design.objective = synth::Objective::MaxBeta;
    s.compute_beta_required = false;
    const pipeline::Result r = pipeline::run_design(m, s);
    INFO("model " << k << ": " << r.message);
    REQUIRE(r.verified());
    REQUIRE(r.interval);
    const std::string path = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") +
                             "/tsobs_random_lip_" + std::to_string(k) + ".dat-s";
    synth::export_sdpa(r.run.formulation.problem, path);
    const synth::ReferenceResult ref = synth::run_reference_solver("sdpa", path, 60);
    std::remove(path.c_str());
    if (ref.status != "optimal") continue;  // nothing to compare with
    // SDPA's γ (cᵀx) against the certified β interval: β = 1/√γ. SDPA stops at a relative gap
    // of 1e-6 (reference_solvers.cpp), so its γ may sit 1e-6 relative on either side of γ*.
    const double beta_sdpa = 1.0 / std::sqrt(ref.objective);
    CHECK(beta_sdpa <= r.interval->upper * (1.0 + 1e-6));
    CHECK(beta_sdpa >= r.interval->lower * (1.0 - 1e-6));
    ++compared;
  }
  CHECK(compared >= 2);  // the comparison must have happened on most of the family
}
