// Dual certificates (docs/design.md §6.3): one-state models whose answers are known in closed form,
// so that each claim of verify::prove_infeasible and verify::bound_objective can be checked
// against the exact infimum, and certificates that must be refused.

#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/lmi_certificate.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

using namespace tsobs;
using namespace tsobs::verify;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kU = std::numeric_limits<double>::epsilon() / 2.0;

/// x' = a x, y = c x: one state, one rule.
TSModel scalar_model(double a, double c) {
  TSModel m;
  m.name = "scalar";
  m.states = {"x1"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  m.A = {Mat::Constant(1, 1, a)};
  m.B = {Mat::Constant(1, 1, 1.0)};
  m.C = Mat::Constant(1, 1, c);
  m.validate();
  return m;
}

LmiCertificate certificate(const TSModel& m, const std::string& condition, const Mat& Z) {
  LmiCertificate c;
  c.model_fingerprint = model_fingerprint(m);
  c.model_name = m.name;
  c.condition = condition;
  c.objective = "feasible";
  c.Z = {Z};
  return c;
}

Mat mat2(double a, double b, double d) {
  Mat M(2, 2);
  M << a, b, b, d;
  return M;
}

}  // namespace

TEST_CASE("certificate: an unstable mode no sensor sees is refuted for every P", "[unit][certificate]") {
  // x' = x, C = 0: He(P·1) = 2P >= 2 for every P >= I, so λ_max >= 2 whatever the design. Z = 1
  // gives S = 2 > 0 (no bound needed) and the margin bound ℓ / tr Z = 2 exactly.
  const TSModel m = scalar_model(1.0, 0.0);
  const InfeasibilityProof p = prove_infeasible(m, certificate(m, "nominal", Mat::Constant(1, 1, 1.0)));
  INFO(p.message);
  CHECK(p.proved);
  CHECK(p.all_designs);
  // ℓ = tr S = 2 up to the few roundings of forming it.
  CHECK_THAT(p.margin_lower, WithinRel(2.0, 64 * kU));
  CHECK(p.margin_lower <= 2.0);
  CHECK_THAT(p.covers, Contains("every P > 0"));
}

TEST_CASE("certificate: lipschitz with beta above its supremum is refuted for every P >= I", "[unit][certificate]") {
  // x' = −x, C = 0: [1 − 2P, P; P, −γ] ≺ 0 ⟺ P² − 2γP + γ < 0, solvable iff γ > 1 (β < 1). At
  // β = 2 (γ = 1/4): Z = [1 1; 1 1.5] makes the P coefficient −2·1 + 2·1 = 0 exactly and
  // c0 = 1 − 1.5/4 = 0.625, so every P has λ_max >= 0.625 / tr Z = 0.25 (at P = 1 it is 0.443).
  // S is zero only up to the error bound of forming it, so S ⪰ 0 cannot be proved and the claim
  // is for P ⪯ K I: with σ ~ 1e-15 (a few u) that holds up to K ~ 1e14.
  const TSModel m = scalar_model(-1.0, 0.0);
  LmiCertificate c = certificate(m, "lipschitz", mat2(1.0, 1.0, 1.5));
  c.beta = 2.0;
  const InfeasibilityProof p = prove_infeasible(m, c);
  INFO(p.message);
  CHECK(p.proved);
  CHECK_FALSE(p.all_designs);
  CHECK(p.bound_k_max > 1e12);
  // Stated at K = K_max / 2, where the bound is half of 0.25.
  CHECK_THAT(p.margin_lower, WithinRel(0.125, 1e-6));
  // With the run's bound P ⪯ 1e4 I: the margin bound is 0.25 less σ·(1e4 − 1)/tr Z ~ 1e-11.
  c.bound_p = 1e4;
  const InfeasibilityProof pb = prove_infeasible(m, c);
  INFO(pb.message);
  CHECK(pb.proved);
  CHECK_THAT(pb.margin_lower, WithinRel(0.25, 1e-9));
  CHECK(pb.margin_lower <= 0.25);
  c.bound_p.reset();
  // Below the supremum (β = 0.9, γ > 1) the same Z proves nothing: c0 = 1 − 1.5/0.81 < 0.
  c.beta = 0.9;
  CHECK_FALSE(prove_infeasible(m, c).proved);
}

TEST_CASE("certificate: a gain residual needs the gain bound, and the claim says so", "[unit][certificate]") {
  // x' = x, y = x: 2P − 2W ≺ 0 needs W > P >= 1. With ||W|| <= 0.5 that is impossible: Z = 1 gives
  // ⟨P, 2⟩ >= 2 and ⟨W, −2⟩ >= −2·0.5, so λ_max >= 1. Without the bound a design exists (W = 2P).
  const TSModel m = scalar_model(1.0, 1.0);
  LmiCertificate c = certificate(m, "nominal", Mat::Constant(1, 1, 1.0));
  c.bound_w = 0.5;
  const InfeasibilityProof p = prove_infeasible(m, c);
  INFO(p.message);
  CHECK(p.proved);
  CHECK_FALSE(p.all_designs);
  // The norm bound of the gain term is enlarged by 1e-6 relative (the safety of bounds evaluated
  // in floating point, tracked.hpp): 2 − 1·(1 + 1e-6), never above the exact 1.
  CHECK_THAT(p.margin_lower, WithinRel(1.0, 2e-6));
  CHECK(p.margin_lower <= 1.0);
  CHECK(p.bound_w == 0.5);
  CHECK_THAT(p.covers, Contains("||W_i|| = ||P G_i|| <= 0.5"));
  c.bound_w.reset();
  const InfeasibilityProof q = prove_infeasible(m, c);
  INFO(q.message);
  CHECK_FALSE(q.proved);
}

TEST_CASE("certificate: the lower bound of gamma is the exact infimum", "[unit][certificate]") {
  // As above (x' = −x, C = 0), max-beta: γ* = 1 (β* = 1). Z = [1 1; 1 1 + δ] (positive definite
  // for δ > 0): c0 = 1, S = 0, g = −(1 + δ), so γ >= 1 / (1 + δ), less σ n (κ_P − 1) with the
  // proved shift σ of the zero S (a few u) and κ_P = 1e4: about 1e-11. Without κ_P: no bound.
  const TSModel m = scalar_model(-1.0, 0.0);
  const double delta = 1e-9;
  LmiCertificate c = certificate(m, "lipschitz", mat2(1.0, 1.0, 1.0 + delta));
  c.purpose = "objective_bound";
  c.objective = "max-beta";
  CHECK_FALSE((bound_objective(m, c).valid && bound_objective(m, c).gamma_lower > 0.0));
  c.bound_p = 1e4;
  const ObjectiveBound b = bound_objective(m, c);
  INFO(b.message);
  REQUIRE(b.valid);
  CHECK(b.gamma_lower <= 1.0);
  // δ plus the roundings of forming the bound (a few u).
  CHECK_THAT(b.gamma_lower, WithinRel(1.0, delta + 1e-10));
  CHECK(b.beta_upper >= 1.0);
  CHECK_THAT(b.beta_upper, WithinRel(1.0, delta + 1e-10));
}

TEST_CASE("certificate: the P-coefficient pays its negative eigenvalues, not n times the most negative", "[unit][certificate]") {
  // x' = diag(1, −δ) x, C = 0, Z = I: S = He(A) = diag(2, −2δ), and the exact minimum of ⟨P, S⟩
  // over I ⪯ P ⪯ κ I is 2 − 2δκ (P = diag(1, κ)). A shift σI would pay n·2δ·(κ − 1), here 0.04;
  // the negative part pays 2δ·(κ − 1) = 0.02 and the widening that makes it provable, a few u·κ.
  const double delta = 1e-6, kappa = 1e4;
  TSModel m = scalar_model(1.0, 0.0);
  m.states = {"x1", "x2"};
  m.A = {Mat::Zero(2, 2)};
  m.A[0](0, 0) = 1.0;
  m.A[0](1, 1) = -delta;
  m.B = {Mat::Constant(2, 1, 1.0)};
  m.C = Mat::Zero(1, 2);
  m.validate();
  LmiCertificate c = certificate(m, "nominal", Mat::Identity(2, 2));
  c.bound_p = kappa;
  const InfeasibilityProof p = prove_infeasible(m, c);
  INFO(p.message);
  CHECK(p.proved);
  // margin ℓ / tr Z = (2 − 2δκ) / 2 = 0.99, less the 1e-6 relative safety of the bound of tr M
  // (kBoundSafety, tracked.hpp) on the 0.02 it pays: 1e-8 absolute; the widening, ~1e-11.
  const double exact = (2.0 - 2.0 * delta * kappa) / 2.0;
  CHECK(p.margin_lower <= exact);
  CHECK_THAT(p.margin_lower, WithinRel(exact, 3e-8));
  // The shift σI would have given (2 − 2δ − 2·2δ(κ − 1)) / 2 = 0.98: clearly below.
  CHECK(p.margin_lower > 0.985);
}

TEST_CASE("certificate: the normalisation's multiplier never weakens the bound", "[unit][certificate]") {
  // The lipschitz case above (x' = −x, C = 0, β = 2, Z = [1 1; 1 1.5]: S = 0, bound 0.25) with a
  // multiplier Y = 0.5 of I − P ⪯ 0 as well: through Y the P-coefficient would be −0.5 and, with
  // P ⪯ 1e4 I, cost 0.5·(1e4 − 1). The normalisation is used exactly, so the bound is Y's alone.
  const TSModel m = scalar_model(-1.0, 0.0);
  LmiCertificate c = certificate(m, "lipschitz", mat2(1.0, 1.0, 1.5));
  c.beta = 2.0;
  c.bound_p = 1e4;
  const InfeasibilityProof without = prove_infeasible(m, c);
  c.Z_normalisation = Mat::Constant(1, 1, 0.5);
  const InfeasibilityProof with = prove_infeasible(m, c);
  INFO(with.message);
  CHECK(with.proved);
  CHECK(with.margin_lower == without.margin_lower);
  CHECK_THAT(with.margin_lower, WithinRel(0.25, 1e-9));
}

TEST_CASE("certificate: matrices that are not certificates are refused", "[unit][certificate]") {
  const TSModel m = scalar_model(1.0, 0.0);
  // Not positive semidefinite.
  const InfeasibilityProof neg = prove_infeasible(m, certificate(m, "nominal", Mat::Constant(1, 1, -1.0)));
  CHECK_FALSE(neg.proved);
  CHECK_THAT(neg.message, Contains("not proved positive semidefinite"));
  // Zero: proves nothing.
  CHECK_FALSE(prove_infeasible(m, certificate(m, "nominal", Mat::Zero(1, 1))).proved);
  // A stable mode: Z = 1 gives S = −2, and no shift without a bound on P makes that a proof.
  const TSModel stable = scalar_model(-1.0, 0.0);
  CHECK_FALSE(prove_infeasible(stable, certificate(stable, "nominal", Mat::Constant(1, 1, 1.0))).proved);
  // Another model's certificate, wrong sizes, NaN: bad input naming the field.
  LmiCertificate other = certificate(m, "nominal", Mat::Constant(1, 1, 1.0));
  CHECK_THROWS_WITH(prove_infeasible(stable, other), Contains("model_fingerprint"));
  LmiCertificate wrong = certificate(m, "lipschitz", Mat::Constant(1, 1, 1.0));
  wrong.beta = 2.0;
  CHECK_THROWS_WITH(prove_infeasible(m, wrong), Contains("Z[0]"));
  LmiCertificate nan = certificate(m, "nominal", Mat::Constant(1, 1, std::nan("")));
  CHECK_THROWS_WITH(prove_infeasible(m, nan), Contains("Z[0]"));
}

TEST_CASE("certificate file: round trip, and bad files name the field", "[unit][certificate]") {
  const TSModel m = scalar_model(1.0, 0.0);
  LmiCertificate c = certificate(m, "lipschitz", mat2(1.0, 1.0, 1.5));
  c.beta = 2.0;
  c.bound_p = 1e4;
  c.Z_normalisation = Mat::Constant(1, 1, 0.5);
  const nlohmann::json j = certificate_to_json(c);
  CHECK(is_certificate_json(j));
  const LmiCertificate back = certificate_from_json(j);
  CHECK(back.Z[0] == c.Z[0]);
  CHECK(back.beta == c.beta);
  CHECK(back.bound_p == c.bound_p);
  CHECK_FALSE(back.bound_w);
  CHECK(back.Z_normalisation == c.Z_normalisation);
  nlohmann::json bad = j;
  bad["surprise"] = 1;
  CHECK_THROWS_WITH(certificate_from_json(bad), Contains("surprise"));
  bad = j;
  bad["schema_version"] = 99;
  CHECK_THROWS_WITH(certificate_from_json(bad), Contains("schema_version"));
  bad = j;
  bad["bound_p"] = -1;
  CHECK_THROWS_WITH(certificate_from_json(bad), Contains("bound_p"));
}
