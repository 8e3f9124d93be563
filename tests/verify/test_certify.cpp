// Certification (docs/design.md §6.1–6.3): hand-made models whose answers are known in closed form,
// tampered gains, Rump's positive-definiteness test on matrices whose exact eigenvalues are known,
// and the dual-certificate checker on the FJRM's invisible angle offset.

#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/certify.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

using namespace tsobs;
using namespace tsobs::verify;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kU = std::numeric_limits<double>::epsilon() / 2.0;

Mat mat2(double a, double b, double c, double d) {
  Mat M(2, 2);
  M << a, b, c, d;
  return M;
}

// Two rules, C = [1 0], premise z = x1 (measured) on [-1, 1].
//   A1 = [0 1; -1 -1], A2 = [0 1; -2 -0.5], G = (2, -1) for both rules, P = I:
//   He(A1 − GC) = [-4 1; 1 -2] (λ = -3 ± √2),  He(A2 − GC) = [-4 0; 0 -1]  ⇒ margin exactly 1.
// PG = (2, -1) is not parallel to Cᵀ, so He(P G C) is indefinite and scaling G breaks the LMI.
TSModel two_rule_model() {
  TSModel m;
  m.name = "two-rule test";
  m.states = {"x1", "x2"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  m.A = {mat2(0, 1, -1, -1), mat2(0, 1, -2, -0.5)};
  m.B = {Vec::Unit(2, 1), Vec::Unit(2, 1)};
  m.C = Mat(1, 2);
  m.C << 1, 0;
  Premise z;
  z.name = "z";
  z.min = -1;
  z.max = 1;
  z.coeffs = Vec::Unit(2, 0);
  z.depends_on = {0};
  m.premises = {z};
  Box d;
  d.lo = Vec::Constant(2, -2);
  d.hi = Vec::Constant(2, 2);
  m.domain = d;
  m.validate();
  return m;
}

Mat good_gain() {
  Mat G(2, 1);
  G << 2, -1;
  return G;
}

GainsFile gains_for(const TSModel& m, const std::string& condition, const Mat& P, const std::vector<Mat>& G) {
  GainsFile g;
  g.model_name = m.name;
  g.model_fingerprint = model_fingerprint(m);
  g.condition = condition;
  g.objective = "feasible";
  g.P = P;
  g.G = G;
  return g;
}

GainsFile good_nominal(const TSModel& m) { return gains_for(m, "nominal", Mat::Identity(2, 2), {good_gain(), good_gain()}); }

// The FJRM's A(z) (docs/design.md §1, Table 3) at a given joint stiffness z.
Mat fjrm_A(double z) {
  const FjrmParams p;
  Mat A = Mat::Zero(6, 6);
  A(0, 3) = A(1, 4) = A(2, 5) = 1.0;
  A.row(3) << -z / p.Jm, z / p.Jm, 0, -(p.Dg + p.Fv) / p.Jm, p.Dg / p.Jm, 0;
  A.row(4) << z / p.Jg, -(z + p.Ka) / p.Jg, p.Ka / p.Jg, p.Dg / p.Jg, -(p.Dg + p.Da) / p.Jg, p.Da / p.Jg;
  A.row(5) << 0, p.Ka / p.Ja, -p.Ka / p.Ja, 0, p.Da / p.Ja, -p.Da / p.Ja;
  return A;
}

struct FjrmLike {
  std::vector<Mat> A;
  Mat C;
  Vec v;
};

FjrmLike fjrm_like() {
  const FjrmParams p;
  const double dmax = 2.0 * M_PI;  // |d| <= 2π on Table 4's box
  FjrmLike f;
  f.A = {fjrm_A(p.k1), fjrm_A(p.k1 + p.k2 * dmax + p.k3 * dmax * dmax)};
  f.C = Mat::Zero(1, 6);
  f.C(0, 3) = 1.0;  // y = x4 (Eq 15)
  f.v = Vec::Zero(6);
  f.v.head(3).setOnes();
  return f;
}

}  // namespace

TEST_CASE("certify settings: defaults valid, bad values rejected", "[unit][badinput]") {
  CertifySettings s;
  REQUIRE_NOTHROW(s.validate());
  s.margin_factor = std::nan("");
  REQUIRE_THROWS_AS(s.validate(), std::invalid_argument);
  s = CertifySettings{};
  s.margin_factor = 0.5;
  REQUIRE_THROWS_WITH(s.validate(), Contains("margin_factor"));
  s = CertifySettings{};
  s.random_combinations = -1;
  REQUIRE_THROWS_WITH(s.validate(), Contains("random_combinations"));
  REQUIRE(std::string(to_string(Verdict::Verified)) == "verified");
}

TEST_CASE("certify: a hand-made stable 2-rule observer verifies", "[unit]") {
  const TSModel m = two_rule_model();
  const Certificate c = certify(m, good_nominal(m));
  INFO(c.message);
  REQUIRE(c.verdict == Verdict::Verified);
  // Exact margin 1 (rule 2 and P > 0); eigenvalue solver error ~ n·u·‖M‖ ≈ 1e-15.
  CHECK_THAT(c.margin, WithinAbs(1.0, 1e-13));
  REQUIRE(c.blocks.size() == 3);
  CHECK_THAT(c.blocks[0].lambda_max, WithinAbs(-3.0 + std::sqrt(2.0), 1e-13));
  CHECK(c.blocks[2].name == "P > 0");
  for (const auto& b : c.blocks) {
    CHECK(b.proved);
    // The proof bound is a rounding bound: tens of u times the block's size, far below the margin.
    CHECK(b.proof_bound > 0.0);
    CHECK(b.proof_bound < 1e3 * kU * 10.0);
  }
  // A1 − GC = [-2 1; 0 -1]: eigenvalues -2, -1; A2 − GC = [-2 1; -1 -0.5]: -1.25 ± 0.66i.
  CHECK_THAT(c.max_real_eig_rules, WithinAbs(-1.0, 1e-12));
  // Every convex combination M has He(M) ⪯ −I (common P = I, margin 1), so Re λ <= −1/2; its
  // trace is in [−3, −2.5], so max Re λ >= −1.5.
  CHECK(c.max_real_eig_combinations <= -0.5);
  CHECK(c.max_real_eig_combinations >= -1.5);
  CHECK(c.covers_observer);  // premise z = x1 is measured
  CHECK_THAT(c.message, Contains("verified"));
}

TEST_CASE("certify: the LMI is homogeneous in P, so 7P verifies with 7 times the margin", "[unit]") {
  const TSModel m = two_rule_model();
  const Certificate c = certify(m, gains_for(m, "nominal", 7.0 * Mat::Identity(2, 2), {good_gain(), good_gain()}));
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK_THAT(c.margin, WithinAbs(7.0, 1e-12));
}

TEST_CASE("certify: decay rate alpha up to the margin, and not at the boundary", "[unit]") {
  const TSModel m = two_rule_model();
  GainsFile g = good_nominal(m);
  g.alpha = 0.4;  // adds 0.8 I: margin 0.2
  Certificate c = certify(m, g);
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK_THAT(c.margin, WithinAbs(0.2, 1e-13));
  // α = 0.5: rule 2's block becomes [-3 0; 0 0], exactly singular. Never "verified".
  g.alpha = 0.5;
  c = certify(m, g);
  INFO(c.message);
  CHECK(c.verdict == Verdict::Inconclusive);
  CHECK_FALSE(c.covers_observer);
  CHECK_THAT(c.message, Contains("rule 2"));
  // A margin of a few ulps is within rounding: inconclusive too.
  g.alpha = 0.5 - 4e-16;
  c = certify(m, g);
  INFO(c.message);
  CHECK(c.verdict == Verdict::Inconclusive);
}

TEST_CASE("certify: tampered gains do not verify", "[unit]") {
  const TSModel m = two_rule_model();
  const GainsFile good = good_nominal(m);
  REQUIRE(certify(m, good).verdict == Verdict::Verified);

  SECTION("G scaled by 100") {
    GainsFile g = good;
    for (auto& G : g.G) G *= 100.0;
    const Certificate c = certify(m, g);
    INFO(c.message);
    CHECK(c.verdict != Verdict::Verified);
    CHECK(c.margin < 0.0);
  }
  SECTION("G scaled by -1") {
    GainsFile g = good;
    for (auto& G : g.G) G *= -1.0;
    const Certificate c = certify(m, g);
    CHECK(c.verdict != Verdict::Verified);
    CHECK(c.max_real_eig_rules > 0.0);  // A1 + GC is unstable
  }
  SECTION("one entry perturbed in one rule") {
    GainsFile g = good;
    g.G[0](1, 0) += 5.0;  // rule 1: He = [-4 -4; -4 -2] is indefinite
    const Certificate c = certify(m, g);
    INFO(c.message);
    CHECK(c.verdict != Verdict::Verified);
    CHECK_FALSE(c.blocks[0].proved);
    CHECK(c.blocks[1].proved);
    CHECK_THAT(c.message, Contains("rule 1"));
  }
  SECTION("sign of P flipped") {
    GainsFile g = good;
    g.P = -g.P;
    const Certificate c = certify(m, g);
    INFO(c.message);
    CHECK(c.verdict != Verdict::Verified);
    CHECK_FALSE(c.blocks.back().proved);
    CHECK_FALSE(c.covers_observer);
  }
  SECTION("tiny perturbations keep the verdict (the margin is 1)") {
    GainsFile g = good;
    g.G[1](0, 0) += 1e-9;
    CHECK(certify(m, g).verdict == Verdict::Verified);
  }
}

TEST_CASE("certify: verdict_only gives the same verdict and guarantee, without the information", "[unit]") {
  const TSModel m = two_rule_model();
  const GainsFile good = good_nominal(m);
  std::vector<GainsFile> cases;
  for (double alpha : {0.0, 0.4, 0.5 - 1e-9, 0.5 - 4e-16, 0.5, 0.7}) {  // across the boundary α = 0.5
    GainsFile g = good;
    g.alpha = alpha;
    cases.push_back(g);
  }
  GainsFile bad_first = good;
  bad_first.G[0](1, 0) += 5.0;  // rule 1 fails: the rest is not checked
  cases.push_back(bad_first);
  GainsFile flipped = good;
  flipped.P = -flipped.P;  // only "P > 0", the last block, fails
  cases.push_back(flipped);
  CertifySettings quick;
  quick.verdict_only = true;
  for (const GainsFile& g : cases) {
    const Certificate full = certify(m, g);
    const Certificate fast = certify(m, g, quick);
    INFO("alpha " << g.alpha << ": " << full.message);
    CHECK(fast.verdict == full.verdict);
    CHECK(fast.covers_observer == full.covers_observer);
    CHECK(fast.guarantee == full.guarantee);
    CHECK(fast.blocks.size() <= full.blocks.size());
    CHECK(std::isnan(fast.max_real_eig_rules));
    if (full.verdict == Verdict::Verified) CHECK(fast.margin == full.margin);  // every block checked
  }
  CHECK(certify(m, bad_first, quick).blocks.size() == 1);
}

TEST_CASE("certify: a gains file for another model is a GainsFileError", "[unit][badinput]") {
  const TSModel m = two_rule_model();
  GainsFile g = good_nominal(m);
  TSModel other = m;
  other.A[1](1, 0) = -2.5;  // different data, different fingerprint
  REQUIRE_THROWS_AS(certify(other, g), GainsFileError);
  REQUIRE_THROWS_WITH(certify(other, g), Contains("model_fingerprint"));

  GainsFile wrong = g;
  wrong.G[0] = Mat::Ones(3, 1);
  REQUIRE_THROWS_AS(certify(m, wrong), GainsFileError);
  wrong = g;
  wrong.G.pop_back();
  REQUIRE_THROWS_AS(certify(m, wrong), GainsFileError);
  wrong = g;
  wrong.condition = "structured";  // the model has no mismatch H, E
  wrong.beta = 1.0;
  REQUIRE_THROWS_AS(certify(m, wrong), GainsFileError);
  wrong = g;
  wrong.condition = "lipschitz";  // needs β
  REQUIRE_THROWS_WITH(certify(m, wrong), Contains("beta"));
}

TEST_CASE("certify: nominal with unmeasured premises certifies the LMI, not the observer", "[unit]") {
  TSModel m = two_rule_model();
  m.premises[0].coeffs = Vec::Unit(2, 1);  // z = x2, not measured by C = [1 0]
  m.premises[0].depends_on = {1};
  const Certificate c = certify(m, good_nominal(m));
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK_FALSE(c.covers_observer);
  CHECK_THAT(c.guarantee, Contains("use lipschitz, structured or dmvt"));
}

TEST_CASE("certify: lipschitz block, beta* against the certified beta_req", "[unit]") {
  // P = 2I: Schur complement of [2He + I, 2I; 2I, -γI] is 2He + (1 + 4β²)I, λ_max = -2 + 1 + 4β².
  // β = 0.25: -0.75 < 0. The 4x4 block's λ_max is then negative too.
  const TSModel m = two_rule_model();
  GainsFile g = gains_for(m, "lipschitz", 2.0 * Mat::Identity(2, 2), {good_gain(), good_gain()});
  g.beta = 0.25;
  g.beta_required = 0.2;
  Certificate c = certify(m, g);
  INFO(c.message);
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK(c.blocks[0].lambda_max < 0.0);
  CHECK(c.covers_observer);
  CHECK_THAT(c.guarantee, Contains("1.25"));  // ratio β*/β_req
  g.beta_required = 0.3;
  c = certify(m, g);
  CHECK(c.verdict == Verdict::Verified);
  CHECK_FALSE(c.covers_observer);
  CHECK_THAT(c.guarantee, Contains("NOT proved"));
  // β = 0.5 makes the Schur complement singular for rule 2: not verified.
  g.beta = 0.5;
  c = certify(m, g);
  CHECK(c.verdict != Verdict::Verified);
  // The model's own closed-form bound wins when it is larger than the recorded one.
  TSModel mb = m;
  mb.beta_required_upper = 0.24;
  GainsFile gb = g;
  gb.model_fingerprint = model_fingerprint(mb);
  gb.beta = 0.25;
  gb.beta_required = 0.1;
  c = certify(mb, gb);
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK(c.covers_observer);
  CHECK_THAT(c.guarantee, Contains("0.24"));
}

TEST_CASE("certify: structured block with the model's structured bound", "[unit]") {
  // H = (0, 1), E = (1, 0), P = I/2: Schur complement He(P(A_i − GC)) + β²EᵀE + HHᵀ/4;
  // rule 1: [-2+β² .5; .5 -.75] ≺ 0 iff β² < 5/3; rule 2: diag(-2+β², -0.25). β = 1 passes.
  TSModel m = two_rule_model();
  Mismatch mm;
  mm.H = Vec::Unit(2, 1);
  mm.E = Mat(1, 2);
  mm.E << 1, 0;
  m.mismatch = mm;
  m.beta_required_structured = 0.9;
  GainsFile g = gains_for(m, "structured", 0.5 * Mat::Identity(2, 2), {good_gain(), good_gain()});
  g.beta = 1.0;
  g.beta_required = 5.0;  // an Eq-35 number; the structured bound is the model's β_s
  Certificate c = certify(m, g);
  INFO(c.message);
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK(c.covers_observer);
  CHECK_THAT(c.guarantee, Contains("0.9"));
  g.beta = 1.3;  // β² = 1.69 > 5/3
  c = certify(m, g);
  CHECK(c.verdict != Verdict::Verified);
  CHECK_FALSE(c.blocks[0].proved);
}

TEST_CASE("certify: dmvt with a common gain over the Jacobian vertices", "[unit]") {
  TSModel m = two_rule_model();
  m.jacobian_vertices = m.A;
  GainsFile g = gains_for(m, "dmvt", Mat::Identity(2, 2), {good_gain()});
  g.common_gain = true;
  const Certificate c = certify(m, g);
  INFO(c.message);
  REQUIRE(c.verdict == Verdict::Verified);
  CHECK(c.blocks[0].name == "vertex 1");
  CHECK(c.covers_observer);
  CHECK_THAT(c.guarantee, Contains("domain"));
  // dmvt with per-rule gains is a malformed gains file.
  GainsFile bad = gains_for(m, "dmvt", Mat::Identity(2, 2), {good_gain(), good_gain()});
  REQUIRE_THROWS_AS(certify(m, bad), GainsFileError);
}

TEST_CASE("prove_positive_definite: identity and well-conditioned matrices prove", "[unit][rump]") {
  for (int n : {1, 2, 6, 12}) {
    const double c = prove_positive_definite(Mat::Identity(n, n));
    INFO("n = " << n);
    REQUIRE(c > 0.0);
    // The shift is at least Rump's γ_{n+1}/(1 − γ_{n+1})·tr and only a few ulps per unit of trace.
    const double g = (n + 1) * kU / (1 - (n + 1) * kU);
    CHECK(c >= g / (1 - g) * n);
    CHECK(c < 10.0 * g * n);
  }
  Mat S(3, 3);
  S << 4, 1, 0, 1, 3, 1, 0, 1, 2;
  CHECK(prove_positive_definite(S) > 0.0);
  // The extra error bound counts: λ_min(I) = 1.
  CHECK(prove_positive_definite(Mat::Identity(3, 3), 0.5) > 0.5);
  CHECK(prove_positive_definite(Mat::Identity(3, 3), 1.0) < 0.0);
}

TEST_CASE("prove_positive_definite: tiny negative eigenvalue must not prove", "[unit][rump]") {
  // S = ¼[1 1; 1 1−2⁻⁵³] is exactly representable, det = −2⁻⁵⁷, λ_min ≈ −2⁻⁵⁷/(½) ≈ −1.4e-17.
  const double c53 = 1.0 - std::ldexp(1.0, -53);
  Mat S = 0.25 * mat2(1.0, 1.0, 1.0, c53);
  REQUIRE(S(1, 1) == 0.25 * c53);  // no rounding in the construction
  CHECK(prove_positive_definite(S) < 0.0);
  // Embedded in a larger, otherwise well-conditioned matrix.
  Mat B = Mat::Identity(6, 6);
  B.block(2, 2, 2, 2) = S;
  CHECK(prove_positive_definite(B) < 0.0);
  // A tiny POSITIVE eigenvalue (≈ +2.8e-17) is below the rounding level: not provable either
  // (the test is sufficient, not necessary).
  const Mat Sp = 0.25 * mat2(1.0, 1.0, 1.0, 1.0 + std::ldexp(1.0, -52));
  CHECK(prove_positive_definite(Sp) < 0.0);
  // Negative diagonal, NaN, asymmetric: no proof.
  CHECK(prove_positive_definite(mat2(1, 0, 0, -1e-300)) < 0.0);
  CHECK(prove_positive_definite(mat2(1, 0, 0, std::nan(""))) < 0.0);
  CHECK(prove_positive_definite(mat2(2, 1, 0.5, 2)) < 0.0);
}

TEST_CASE("prove_positive_definite: bad arguments throw", "[unit][badinput][rump]") {
  REQUIRE_THROWS_AS(prove_positive_definite(Mat::Ones(2, 3)), std::invalid_argument);
  REQUIRE_THROWS_AS(prove_positive_definite(Mat::Identity(2, 2), -1.0), std::invalid_argument);
  REQUIRE_THROWS_AS(prove_positive_definite(Mat::Identity(2, 2), std::nan("")), std::invalid_argument);
}

TEST_CASE("infeasibility certificate: the FJRM's common angle offset", "[unit][certificate]") {
  const FjrmLike f = fjrm_like();
  // A v = 0 in exact arithmetic (each row sums to zero); the stored A_i only up to rounding,
  // which the checker's tolerance (64 n u ‖A‖‖Z‖) absorbs.
  for (const Mat& A : f.A) REQUIRE((A * f.v).norm() <= 8 * kU * A.norm() * f.v.norm());
  InfeasibilityCertificate cert;
  cert.Z = {f.v * f.v.transpose(), f.v * f.v.transpose()};
  cert.reason = "x1 + x2 + x3";
  SECTION("accepted as is, also with alpha > 0") {
    CertificateCheck chk = check_infeasibility_certificate(f.A, f.C, cert);
    INFO(chk.message);
    CHECK(chk.valid);
    CHECK(chk.tolerance > 0.0);
    CHECK(chk.max_CZ == 0.0);
    cert.alpha = 0.5;
    chk = check_infeasibility_certificate(f.A, f.C, cert);
    CHECK(chk.valid);
    CHECK(chk.min_eig_sum >= -chk.tolerance);  // Σ = 2α·2vvᵀ: PSD, rank one
  }
  SECTION("C Z != 0 rejected") {
    Vec w = f.v;
    w(3) = 1.0;
    cert.Z[1] = w * w.transpose();
    const CertificateCheck chk = check_infeasibility_certificate(f.A, f.C, cert);
    CHECK_FALSE(chk.valid);
    CHECK_THAT(chk.message, Contains("C Z"));
  }
  SECTION("Z with a negative eigenvalue rejected") {
    cert.Z[0] -= 1e-3 * Mat::Identity(6, 6);
    const CertificateCheck chk = check_infeasibility_certificate(f.A, f.C, cert);
    CHECK_FALSE(chk.valid);
    CHECK(chk.min_eig_Z < 0.0);
  }
  SECTION("sum with a negative eigenvalue rejected") {
    // Z = e1 e1ᵀ: C Z = 0 but A e1 ⟂ e1, so A Z + Z Aᵀ = a e1ᵀ + e1 aᵀ is indefinite.
    const Mat Z = Vec::Unit(6, 0) * Vec::Unit(6, 0).transpose();
    cert.Z = {Z, Z};
    const CertificateCheck chk = check_infeasibility_certificate(f.A, f.C, cert);
    CHECK_FALSE(chk.valid);
    CHECK(chk.min_eig_sum < -chk.tolerance);
  }
  SECTION("zero certificate and wrong count rejected") {
    cert.Z = {Mat::Zero(6, 6), Mat::Zero(6, 6)};
    CHECK_FALSE(check_infeasibility_certificate(f.A, f.C, cert).valid);
    cert.Z = {f.v * f.v.transpose()};
    CHECK_FALSE(check_infeasibility_certificate(f.A, f.C, cert).valid);
  }
}

TEST_CASE("certify: FJRM with y = x4 is infeasible with a re-checked certificate", "[unit][certificate][fjrm]") {
  FjrmOptions o;
  o.premises = FjrmPremises::Z2;
  const TSModel m = make_fjrm_model(o);
  GainsFile g;
  g.model_name = m.name;
  g.model_fingerprint = model_fingerprint(m);
  g.condition = "nominal";
  g.objective = "feasible";
  g.P = Mat::Identity(6, 6);
  Mat G = Mat::Zero(6, 1);
  G(3, 0) = 10.0;
  g.G.assign(static_cast<std::size_t>(m.rules()), G);
  const Certificate c = certify(m, g);
  INFO(c.message);
  CHECK(c.verdict == Verdict::Infeasible);
  CHECK_FALSE(c.covers_observer);
  // The offset mode has eigenvalue 0 in every rule, whatever the gain.
  CHECK(c.max_real_eig_rules > -1e-9);
}
