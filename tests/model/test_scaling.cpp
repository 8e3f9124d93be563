// Diagonal state scaling (scaling.hpp): balancing recovers a planted power-of-2 scaling, the
// transformation is exact (bit for bit), designs map back by congruence, and the conditions
// where it is not exact are refused.

#include "tsobs/model/model_file.hpp"
#include "tsobs/model/scaling.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>

using namespace tsobs;
using Catch::Matchers::Contains;

namespace {

/// A well-scaled 3-state, 2-rule model (A0, C0) seen in coordinates x = D0 x~, D0 = diag(2^e).
TSModel planted(const std::vector<int>& e, TSModel* well_scaled = nullptr) {
  TSModel m;
  m.name = "planted";
  m.states = {"x1", "x2", "x3"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  Mat A1(3, 3), A2(3, 3);
  A1 << -1, 2, 0, 1, -3, 1, 0, 1, -2;
  A2 << -0.8, 1.5, 0.5, 1.3, -2.7, 1, 0.2, 0.9, -2.2;
  m.A = {A1, A2};
  m.B = {Mat::Constant(3, 1, 1.0), Mat::Constant(3, 1, 1.0)};
  m.C = Mat(1, 3);
  m.C << 1, 0, 0;
  m.jacobian_vertices = {A1, A2};
  m.mismatch = Mismatch{Mat::Constant(3, 1, 1.0), Mat::Constant(1, 3, 1.0)};
  if (well_scaled) *well_scaled = m;
  Vec d(3);
  for (int k = 0; k < 3; ++k) d(k) = std::ldexp(1.0, e[static_cast<std::size_t>(k)]);
  for (Mat& A : m.A) A = d.asDiagonal() * A * d.cwiseInverse().asDiagonal();
  for (Mat& J : m.jacobian_vertices) J = d.asDiagonal() * J * d.cwiseInverse().asDiagonal();
  for (Mat& B : m.B) B = d.asDiagonal() * B;
  m.C = m.C * d.cwiseInverse().asDiagonal();
  m.mismatch->H = d.asDiagonal() * m.mismatch->H;
  m.mismatch->E = m.mismatch->E * d.cwiseInverse().asDiagonal();
  return m;
}

}  // namespace

TEST_CASE("balancing recovers a planted power-of-2 scaling exactly", "[unit][scaling]") {
  TSModel well;
  const TSModel m = planted({-10, 0, 10}, &well);
  const StateScaling s = balance_states(m);
  // The balanced family is the well-scaled one again (up to a common factor, centred away).
  CHECK(s.exponents == std::vector<int>{-10, 0, 10});
  CHECK(s.spread_before > 1e11);
  CHECK(s.spread_after < 100.0);
  const TSModel sm = scale_model(m, s);
  // Multiplications by powers of two are exact: the scaled model is the well-scaled one bit for bit.
  for (int i = 0; i < 2; ++i) {
    CHECK((sm.A[static_cast<std::size_t>(i)].array() == well.A[static_cast<std::size_t>(i)].array()).all());
    CHECK((sm.B[static_cast<std::size_t>(i)].array() == well.B[static_cast<std::size_t>(i)].array()).all());
    CHECK((sm.jacobian_vertices[static_cast<std::size_t>(i)].array() ==
           well.jacobian_vertices[static_cast<std::size_t>(i)].array()).all());
  }
  CHECK((sm.C.array() == well.C.array()).all());
  CHECK((sm.mismatch->H.array() == well.mismatch->H.array()).all());
  CHECK((sm.mismatch->E.array() == well.mismatch->E.array()).all());
}

TEST_CASE("a balanced model is left alone", "[unit][scaling]") {
  TSModel well;
  (void)planted({0, 0, 0}, &well);
  const StateScaling s = balance_states(well);
  CHECK(s.identity());
  // Equal exponents are a multiple of I: normalised to the identity, exact for every condition.
  for (const char* c : {"nominal", "lipschitz", "structured", "dmvt"}) CHECK(scaling_refusal(c, s).empty());
}

TEST_CASE("only the conditions where x = D x~ is exact are accepted", "[unit][scaling]") {
  const StateScaling s = balance_states(planted({-4, 0, 4}));
  REQUIRE_FALSE(s.identity());
  CHECK(scaling_refusal("nominal", s).empty());
  CHECK(scaling_refusal("dmvt", s).empty());
  CHECK(scaling_refusal("structured", s).empty());
  CHECK_THAT(scaling_refusal("lipschitz", s), Contains("Euclidean norm"));
  CHECK_THROWS_AS(scaling_refusal("foo", s), std::invalid_argument);
}

TEST_CASE("a scaled design maps back by congruence: same sign of every block", "[unit][scaling]") {
  TSModel well;
  const TSModel m = planted({-3, 1, 5}, &well);
  const StateScaling s = balance_states(m);
  const TSModel sm = scale_model(m, s);
  // Any P~ > 0, G~ in the scaled coordinates: the original block equals D^-1 M~ D^-1 (exactly in
  // exact arithmetic), so its inertia is the same and, entrywise, it is the congruence.
  Mat Pt(3, 3);
  Pt << 4, 1, 0.5, 1, 3, 0.2, 0.5, 0.2, 2;
  Mat Gt(3, 1);
  Gt << 3, 1, -0.5;
  const Mat P = unscale_lyapunov(Pt, s);
  const Mat G = unscale_gain(Gt, s);
  const Vec d = s.d();
  for (std::size_t i = 0; i < 2; ++i) {
    const Mat Mt = Pt * (sm.A[i] - Gt * sm.C);
    const Mat M = P * (m.A[i] - G * m.C);
    const Mat back = d.cwiseInverse().asDiagonal() * Mt * d.cwiseInverse().asDiagonal();
    // Relative rounding of 3x3 products of entries of similar size: a few u per entry.
    CHECK((M - back).cwiseAbs().maxCoeff() <= 1e-13 * back.cwiseAbs().maxCoeff());
  }
  // The closed loop is similar: same eigenvalues.
  const Mat cl = m.A[0] - G * m.C, clt = sm.A[0] - Gt * sm.C;
  CHECK((d.cwiseInverse().asDiagonal() * cl * d.asDiagonal() - clt).cwiseAbs().maxCoeff() <= 1e-13 * clt.norm());
}

TEST_CASE("unscale_gains writes a gains file for the original model", "[unit][scaling]") {
  const TSModel m = planted({-6, 0, 6});
  const StateScaling s = balance_states(m);
  const TSModel sm = scale_model(m, s);
  GainsFile g;
  g.model_name = sm.name;
  g.model_fingerprint = model_fingerprint(sm);
  g.condition = "nominal";
  g.P = Mat::Identity(3, 3);
  g.G = {Mat::Ones(3, 1), Mat::Ones(3, 1)};
  g.active_bounds = {"P <= kP I"};
  const GainsFile o = unscale_gains(g, m, s);
  CHECK(o.model_fingerprint == model_fingerprint(m));
  CHECK(o.model_name == m.name);
  CHECK(o.P(0, 0) == std::ldexp(1.0, 12));   // D^-1 I D^-1 = diag(2^12, 1, 2^-12)
  CHECK(o.P(2, 2) == std::ldexp(1.0, -12));
  CHECK(o.G[0](0, 0) == std::ldexp(1.0, -6));  // D G~
  CHECK(o.options["state_scaling"]["exponents"] == nlohmann::json({-6, 0, 6}));
  CHECK_THAT(o.active_bounds[0], Contains("scaled coordinates"));
  CHECK(o.verdict == "inconclusive");
  CHECK(o.cond_P == Approx(std::ldexp(1.0, 24)).epsilon(1e-12));
}

TEST_CASE("scaling that over- or underflows is refused", "[unit][scaling][badinput]") {
  TSModel m = planted({0, 0, 0});
  m.A[0](0, 1) = 1e-300;  // 1e-300 * 2^-100 is subnormal: not exact
  StateScaling s;
  s.exponents = {100, 0, 0};
  CHECK_THROWS_WITH(scale_model(m, s), Contains("rules[0].A"));
  s.exponents = {0, 0};
  CHECK_THROWS_WITH(scale_model(m, s), Contains("exponents"));
  ScalingSettings bad;
  bad.max_sweeps = 0;
  CHECK_THROWS_AS(balance_states(m, bad), std::invalid_argument);
}
