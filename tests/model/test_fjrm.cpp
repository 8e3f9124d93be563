// FJRM plant and its exact T-S models (docs/design.md §1–§3).
#include "tsobs/model/fjrm.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>

using namespace tsobs;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kPi = std::numbers::pi;

FjrmOptions options(FjrmCoordinates c, FjrmPremises p, std::vector<std::string> measured = {"x4"}) {
  FjrmOptions o;
  o.coordinates = c;
  o.premises = p;
  o.measured = std::move(measured);
  return o;
}

const FjrmPlant& fjrm_plant(const TSModel& m) {
  const auto* p = dynamic_cast<const FjrmPlant*>(m.plant.get());
  REQUIRE(p != nullptr);
  return *p;
}

/// A random state with deflection d; absolute angles offset by up to ±offset_scale (full).
Vec random_state(std::mt19937_64& rng, FjrmCoordinates c, double d, double offset_scale) {
  std::uniform_real_distribution<double> off(-offset_scale, offset_scale), twist(-3.0, 8.0), rate(-100.0, 100.0);
  if (c == FjrmCoordinates::Full) {
    Vec x(6);
    const double x1 = off(rng);
    x << x1, x1 - d, x1 - d - twist(rng), rate(rng), rate(rng), rate(rng);
    return x;
  }
  Vec q(5);
  q << d, twist(rng), rate(rng), rate(rng), rate(rng);
  return q;
}

const std::vector<std::pair<FjrmCoordinates, FjrmPremises>> kVariants = {
    {FjrmCoordinates::Full, FjrmPremises::Paper16},
    {FjrmCoordinates::Full, FjrmPremises::Z2},
    {FjrmCoordinates::Twist, FjrmPremises::Paper16},
    {FjrmCoordinates::Twist, FjrmPremises::Z2}};

std::string label(FjrmCoordinates c, FjrmPremises p) { return std::string(to_string(c)) + "/" + to_string(p); }

}  // namespace

TEST_CASE("FJRM defaults are valid and give the paper's model", "[unit][fjrm]") {
  REQUIRE_NOTHROW(FjrmParams{}.validate());
  const TSModel m = make_fjrm_model(FjrmOptions{});
  REQUIRE_NOTHROW(m.validate());
  CHECK(m.rules() == 16);
  CHECK(m.n() == 6);
  CHECK(m.premises.size() == 4);
  CHECK(m.states == std::vector<std::string>{"x1", "x2", "x3", "x4", "x5", "x6"});
  CHECK(m.outputs == std::vector<std::string>{"x4"});
  CHECK(m.common_b());
  // Eq 15: y = x4.
  Mat C = Mat::Zero(1, 6);
  C(0, 3) = 1.0;
  CHECK(m.C == C);
  CHECK(make_fjrm_model(options(FjrmCoordinates::Full, FjrmPremises::Z2)).rules() == 2);
}

TEST_CASE("FJRM input matrix is 1/Jm = 169.49 (not Eq 36's 151.5)", "[unit][fjrm]") {
  const TSModel m = make_fjrm_model(FjrmOptions{});
  for (const Mat& B : m.B) {
    REQUIRE(B.rows() == 6);
    REQUIRE(B.cols() == 1);
    CHECK(B(3, 0) == 1.0 / 0.0059);
    CHECK_THAT(B(3, 0), WithinAbs(169.49, 0.005));  // the value to the paper's printed precision
    CHECK((B.col(0).array() != 0.0).count() == 1);
  }
  const TSModel q = make_fjrm_model(options(FjrmCoordinates::Twist, FjrmPremises::Paper16));
  CHECK(q.B[0](2, 0) == 1.0 / 0.0059);
}

TEST_CASE("FJRM T-S models are exact: sum_i h_i (A_i x + B u) = f(x, u)", "[unit][fjrm]") {
  std::mt19937_64 rng(20220513);
  for (const auto& [c, p] : kVariants) {
    SECTION(label(c, p)) {
      const TSModel m = make_fjrm_model(options(c, p));
      const FjrmPlant& plant = fjrm_plant(m);
      const double dmax = 2 * kPi;  // Table 4: |x1 − x2| <= 2π
      std::uniform_real_distribution<double> defl(-dmax, dmax), uin(-1.0, 1.0);
      const int P = static_cast<int>(m.premises.size());
      // Rounding: each A_i x carries <= n·ε·(|A_i||x|), the weighted sum adds r·ε, the
      // memberships and the vertex identity Σ h_i v_i = Q a few (P + 2)·ε relative to the
      // vertex magnitudes, all bounded by ε·(Σ h_i (|A_i||x| + |B||u|) + |f|). Factor 2 spare.
      const double factor = 2.0 * (m.n() + m.rules() + P + 4);
      double worst = 0.0;
      for (int k = 0; k < 2000; ++k) {
        // Angles up to ±1e3, and every tenth point up to ±1e6: far outside [0, 2π], the
        // model depends on the deflection only.
        const double offset = (k % 10 == 0) ? 1e6 : 1e3;
        const Vec x = random_state(rng, c, defl(rng), offset);
        const Vec u = Vec::Constant(1, uin(rng));
        const Vec f = plant.f(x, u);
        const Vec ts = m.ts_rhs(x, u);
        const Vec h = m.memberships(m.premise_values(x));
        Vec terms = f.cwiseAbs();
        for (int i = 0; i < m.rules(); ++i)
          terms += h(i) * (m.A[i].cwiseAbs() * x.cwiseAbs() + m.B[i].cwiseAbs() * u.cwiseAbs());
        for (int r = 0; r < m.n(); ++r) {
          const double tol = factor * kEps * terms(r);
          INFO("point " << k << " row " << r << " x = " << x.transpose());
          REQUIRE(std::abs(ts(r) - f(r)) <= tol);
          if (terms(r) > 0) worst = std::max(worst, std::abs(ts(r) - f(r)) / (kEps * terms(r)));
        }
      }
      INFO("worst error in units of eps*terms: " << worst);
      CHECK(worst <= factor);
    }
  }
}

TEST_CASE("FJRM T-S model is exact only on its domain", "[unit][fjrm]") {
  // Beyond the deflection range the premises are clipped: h stays a convex combination, but
  // Σ h_i A_i = A(z_max) ≠ A(z(d)). A design holds only on the domain it was made for.
  for (const auto& [c, p] : kVariants) {
    const TSModel m = make_fjrm_model(options(c, p));
    std::mt19937_64 rng(7);
    const double d = 3 * kPi;
    const Vec x = random_state(rng, c, d, 10.0);
    const Vec u = Vec::Constant(1, 0.5);
    const Vec h = m.memberships(m.premise_values(x));
    CHECK_THAT(h.sum(), WithinAbs(1.0, 16 * kEps));
    CHECK(h.minCoeff() >= 0.0);
    const Vec err = m.ts_rhs(x, u) - fjrm_plant(m).f(x, u);
    // (z(d) − z_max)·d/Jm with z(3π) − z(2π) ≈ 2.3: an error of ~1e3 in the x4 row.
    CHECK(err.cwiseAbs().maxCoeff() > 1.0);
  }
}

TEST_CASE("FJRM memberships: convex, Table 2 order", "[unit][fjrm]") {
  const TSModel m = make_fjrm_model(FjrmOptions{});
  REQUIRE(m.premises.size() == 4);
  std::vector<std::string> names;
  for (const auto& pr : m.premises) names.push_back(pr.name);
  CHECK(names == std::vector<std::string>{"Q1", "Q2", "Q3", "Q4"});

  auto vertex = [&](std::initializer_list<int> big) {
    Vec q(4);
    int j = 0;
    for (int b : big) {
      q(j) = b ? m.premises[j].max : m.premises[j].min;
      ++j;
    }
    return q;
  };
  // Rule 1 (index 0) all Small, rule 13 (index 12) = Q1 Big, Q2 Big, Q3 Small, Q4 Small,
  // rule 16 (index 15) all Big: at a vertex of the premise box exactly that rule has h = 1.
  const std::vector<std::pair<int, Vec>> cases = {
      {0, vertex({0, 0, 0, 0})}, {12, vertex({1, 1, 0, 0})}, {15, vertex({1, 1, 1, 1})}, {6, vertex({0, 1, 1, 0})}};
  for (const auto& [rule, q] : cases) {
    const Vec h = m.memberships(q);
    INFO("rule index " << rule);
    CHECK(h(rule) == 1.0);
    CHECK(h.sum() == 1.0);
  }
  CHECK(rule_bit(12, 0, 4));
  CHECK(rule_bit(12, 1, 4));
  CHECK_FALSE(rule_bit(12, 2, 4));
  CHECK_FALSE(rule_bit(12, 3, 4));
  for (int j = 0; j < 4; ++j) {
    CHECK_FALSE(rule_bit(0, j, 4));
    CHECK(rule_bit(15, j, 4));
  }

  // Interior point: h_13 = L1(Q1) L1(Q2) L2(Q3) L2(Q4) with the corrected L2 = (Max − Q)/(Max − Min).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> t(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    Vec q(4), L1(4), L2(4);
    for (int j = 0; j < 4; ++j) {
      const auto& pr = m.premises[j];
      q(j) = pr.min + t(rng) * (pr.max - pr.min);
      L1(j) = (q(j) - pr.min) / (pr.max - pr.min);
      L2(j) = (pr.max - q(j)) / (pr.max - pr.min);
      CHECK_THAT(L1(j) + L2(j), WithinAbs(1.0, 4 * kEps));
      CHECK_THAT(L1(j) * pr.max + L2(j) * pr.min,
                 WithinAbs(q(j), 8 * kEps * std::max(std::abs(pr.min), std::abs(pr.max))));
    }
    const Vec h = m.memberships(q);
    CHECK(h.minCoeff() >= 0.0);
    CHECK_THAT(h.sum(), WithinAbs(1.0, 32 * kEps));
    CHECK_THAT(h(12), WithinAbs(L1(0) * L1(1) * L2(2) * L2(3), 16 * kEps));
    CHECK_THAT(h(0), WithinAbs(L2(0) * L2(1) * L2(2) * L2(3), 16 * kEps));
  }

  // On the plant the four Q's move together with z: at d = 0 (z_min) only rule 10 (Q1 Big,
  // Q2 Small, Q3 Small, Q4 Big) is active, at |d| = 2π (z_max) only rule 7.
  Vec x = Vec::Zero(6);
  Vec h = m.memberships(m.premise_values(x));
  CHECK_THAT(h(9), WithinAbs(1.0, 16 * kEps));
  x(0) = 2 * kPi;
  h = m.memberships(m.premise_values(x));
  CHECK_THAT(h(6), WithinAbs(1.0, 16 * kEps));
  CHECK_THROWS_AS(m.memberships(Vec::Zero(3)), std::invalid_argument);
}

TEST_CASE("FJRM premise bounds come from the deflection range of the domain", "[unit][fjrm]") {
  const FjrmParams p;
  const double dmax = 2 * kPi;
  const double zmin = p.k1, zmax = p.k1 + p.k2 * dmax + p.k3 * dmax * dmax;
  const TSModel m = make_fjrm_model(FjrmOptions{});
  const double tol = 4 * kEps;
  CHECK_THAT(m.premises[0].min, WithinRel(-zmax / p.Jm, tol));
  CHECK_THAT(m.premises[0].max, WithinRel(-zmin / p.Jm, tol));
  CHECK_THAT(m.premises[1].min, WithinRel(zmin / p.Jm, tol));
  CHECK_THAT(m.premises[1].max, WithinRel(zmax / p.Jm, tol));
  CHECK_THAT(m.premises[2].min, WithinRel(zmin / p.Jg, tol));
  CHECK_THAT(m.premises[2].max, WithinRel(zmax / p.Jg, tol));
  CHECK_THAT(m.premises[3].min, WithinRel(-(zmax + p.Ka) / p.Jg, tol));
  CHECK_THAT(m.premises[3].max, WithinRel(-(zmin + p.Ka) / p.Jg, tol));
  const TSModel z2 = make_fjrm_model(options(FjrmCoordinates::Full, FjrmPremises::Z2));
  CHECK_THAT(z2.premises[0].min, WithinRel(zmin, tol));
  CHECK_THAT(z2.premises[0].max, WithinRel(zmax, tol));
  CHECK(z2.premises[0].depends_on == std::vector<int>{0, 1});

  // A domain whose deflection range excludes 0: z_min = z(min |d|).
  FjrmOptions o;
  o.domain.lo(0) = 3.0;  // x1 ∈ [3, 2π], x2 ∈ [0, 1]: d ∈ [2, 2π]
  o.domain.hi(1) = 1.0;
  const TSModel shifted = make_fjrm_model(o);
  CHECK_THAT(shifted.premises[1].min, WithinRel((p.k1 + 2 * p.k2 + 4 * p.k3) / p.Jm, tol));
}

TEST_CASE("FJRM local models keep the common angle offset (A_i v = 0)", "[unit][fjrm]") {
  // docs/design.md §2: v = (1,1,1,0,0,0) is invisible from x4 in every local model.
  Vec v(6);
  v << 1, 1, 1, 0, 0, 0;
  for (FjrmPremises p : {FjrmPremises::Paper16, FjrmPremises::Z2}) {
    const TSModel m = make_fjrm_model(options(FjrmCoordinates::Full, p));
    for (int i = 0; i < m.rules(); ++i) {
      INFO(to_string(p) << " rule " << i + 1);
      CHECK((m.A[i] * v).cwiseAbs().maxCoeff() <= 4 * kEps * m.A[i].cwiseAbs().maxCoeff());
    }
    CHECK((m.C * v).norm() == 0.0);
  }
}

TEST_CASE("FJRM twist model is the full model in q = T x", "[unit][fjrm]") {
  const Mat T = fjrm_twist_matrix();
  Vec v(6);
  v << 1, 1, 1, 0, 0, 0;
  CHECK((T * v).norm() == 0.0);
  for (FjrmPremises p : {FjrmPremises::Paper16, FjrmPremises::Z2}) {
    SECTION(to_string(p)) {
      const TSModel full = make_fjrm_model(options(FjrmCoordinates::Full, p));
      const TSModel tw = make_fjrm_model(options(FjrmCoordinates::Twist, p));
      REQUIRE(tw.n() == 5);
      CHECK(tw.states == std::vector<std::string>{"d12", "d23", "x4", "x5", "x6"});
      REQUIRE(tw.rules() == full.rules());
      for (int i = 0; i < full.rules(); ++i) {
        const Mat lhs = T * full.A[i], rhs = tw.A[i] * T;
        INFO("rule " << i + 1);
        CHECK((lhs - rhs).cwiseAbs().maxCoeff() <= 4 * kEps * lhs.cwiseAbs().maxCoeff());
        CHECK(((T * full.B[i]) - tw.B[i]).norm() == 0.0);
      }
      CHECK((tw.C * T - full.C).norm() == 0.0);
      for (std::size_t j = 0; j < full.premises.size(); ++j) {
        CHECK(tw.premises[j].min == full.premises[j].min);
        CHECK(tw.premises[j].max == full.premises[j].max);
        CHECK(tw.premises[j].depends_on == std::vector<int>{0});
      }
      // Mismatch and DMVT data map the same way; the β bounds are the same numbers.
      CHECK((T * full.mismatch->H - tw.mismatch->H).norm() == 0.0);
      CHECK((tw.mismatch->E * T - full.mismatch->E).norm() == 0.0);
      REQUIRE(tw.jacobian_vertices.size() == 2);
      for (int k = 0; k < 2; ++k) {
        const Mat lhs = T * full.jacobian_vertices[k], rhs = tw.jacobian_vertices[k] * T;
        CHECK((lhs - rhs).cwiseAbs().maxCoeff() <= 4 * kEps * lhs.cwiseAbs().maxCoeff());
      }
      CHECK(*tw.beta_required_structured == *full.beta_required_structured);
      // ‖E‖ = √2 in full coordinates, 1 in twist coordinates.
      CHECK_THAT(*full.beta_required_upper / *tw.beta_required_upper, WithinRel(std::sqrt(2.0), 4 * kEps));
      // Twist domain: d12 ∈ [−2π, 2π], d23 ∈ [−π/2, 2π], rates as given.
      CHECK_THAT(tw.domain->lo(0), WithinAbs(-2 * kPi, 0.0));
      CHECK_THAT(tw.domain->hi(0), WithinAbs(2 * kPi, 0.0));
      CHECK_THAT(tw.domain->lo(1), WithinAbs(-kPi / 2, 0.0));
      CHECK_THAT(tw.domain->hi(1), WithinAbs(2 * kPi, 0.0));
      CHECK(tw.domain->hi(4) == 60.0);

      // The plants agree: T f(x, u) = f_q(T x, u), and the premises are the same.
      std::mt19937_64 rng(11);
      std::uniform_real_distribution<double> defl(-2 * kPi, 2 * kPi);
      for (int k = 0; k < 200; ++k) {
        const Vec x = random_state(rng, FjrmCoordinates::Full, defl(rng), 1e3);
        const Vec u = Vec::Constant(1, std::sin(k));
        const Vec a = T * full.plant->f(x, u), b = tw.plant->f(T * x, u);
        CHECK((a - b).cwiseAbs().maxCoeff() <= 64 * kEps * (1.0 + a.cwiseAbs().maxCoeff()) * 1e3);
        CHECK((full.premise_values(x) - tw.premise_values(T * x)).cwiseAbs().maxCoeff() <=
              64 * kEps * 1e3 * full.premise_values(x).cwiseAbs().maxCoeff());
      }
    }
  }
}

TEST_CASE("FJRM analytic Jacobian matches central differences", "[unit][fjrm]") {
  std::mt19937_64 rng(5);
  for (FjrmCoordinates c : {FjrmCoordinates::Full, FjrmCoordinates::Twist}) {
    const TSModel m = make_fjrm_model(options(c, FjrmPremises::Paper16));
    const FjrmPlant& plant = fjrm_plant(m);
    std::uniform_real_distribution<double> defl(-2 * kPi, 2 * kPi);
    for (int k = 0; k < 200; ++k) {
      double d = defl(rng);
      if (std::abs(d) < 1e-2) d = 0.5;  // τ_g'' jumps at d = 0: keep the stencil on one side
      const Vec x = random_state(rng, c, d, 10.0);
      const Vec u = Vec::Constant(1, 0.3);
      const Mat J = plant.jacobian(x, u);
      // h = ε^(1/3)·scale balances truncation (h²/6·|f'''|, f''' ~ 6k3/Jm ≈ 21) and rounding
      // (ε|f|/h, |f| <= ~1e4 here): both below 1e-6, the tolerance.
      Mat Jfd(m.n(), m.n());
      for (int j = 0; j < m.n(); ++j) {
        const double h = std::cbrt(kEps) * std::max(1.0, std::abs(x(j)));
        Vec xp = x, xm = x;
        xp(j) += h;
        xm(j) -= h;
        Jfd.col(j) = (plant.f(xp, u) - plant.f(xm, u)) / (xp(j) - xm(j));
      }
      INFO(to_string(c) << " point " << k);
      CHECK((J - Jfd).cwiseAbs().maxCoeff() <= 1e-6 * std::max(1.0, J.cwiseAbs().maxCoeff()));
      // J = A(τ_g'(d)).
      CHECK((J - plant.A_of_z(plant.joint_slope(d))).cwiseAbs().maxCoeff() <= 1e-12 * J.cwiseAbs().maxCoeff());
    }
  }
}

TEST_CASE("FJRM mismatch bounds hold on sampled pairs of the domain", "[unit][fjrm]") {
  const FjrmParams p;
  const double dmax = 2 * kPi;
  std::mt19937_64 rng(17);
  for (const auto& [c, ps] : kVariants) {
    const TSModel m = make_fjrm_model(options(c, ps));
    const FjrmPlant& plant = fjrm_plant(m);
    const double beta_s = (p.k2 + 2 * p.k3 * dmax) * dmax;
    REQUIRE(m.beta_required_structured);
    CHECK_THAT(*m.beta_required_structured, WithinRel(beta_s, 4 * kEps));
    CHECK_THAT(*m.beta_required_upper,
               WithinRel(m.mismatch->H.norm() * beta_s * m.mismatch->E.norm(), 4 * kEps));
    const Box& dom = *m.domain;
    std::uniform_real_distribution<double> t(0.0, 1.0);
    auto sample = [&] {
      Vec x(m.n());
      for (int j = 0; j < m.n(); ++j) x(j) = dom.lo(j) + t(rng) * (dom.hi(j) - dom.lo(j));
      return x;
    };
    const Vec u = Vec::Constant(1, 0.7);
    double worst_ratio = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const Vec x = sample();
      Vec xh = sample();
      if (k % 2 == 0) xh = x + 1e-3 * (xh - x);  // close pairs probe the Lipschitz constant
      if (plant.deflection(xh) < -dmax || plant.deflection(xh) > dmax) continue;  // twist box corners
      if (plant.deflection(x) < -dmax || plant.deflection(x) > dmax) continue;
      const Vec e = x - xh;
      // Δ = Σ_i (h_i(z) − h_i(ẑ)) (A_i x + B u), evaluated from the T-S model itself.
      const Vec hz = m.memberships(m.premise_values(x)), hh = m.memberships(m.premise_values(xh));
      Vec delta = Vec::Zero(m.n());
      for (int i = 0; i < m.rules(); ++i) delta += (hz(i) - hh(i)) * (m.A[i] * x + m.B[i] * u);
      // Δ = H φ with |φ| <= β_s |E e|.
      const Mat& H = m.mismatch->H;
      const double phi = H.col(0).dot(delta) / H.col(0).squaredNorm();
      CHECK((delta - H * phi).norm() <= 1e-9 * (1.0 + delta.norm()));
      const double Ee = std::abs((m.mismatch->E * e)(0));
      CHECK(std::abs(phi) <= beta_s * Ee * (1 + 1e-9) + 1e-12);
      CHECK(delta.norm() <= *m.beta_required_upper * e.norm() * (1 + 1e-9) + 1e-12);
      if (e.norm() > 0) worst_ratio = std::max(worst_ratio, delta.norm() / e.norm());
    }
    INFO(label(c, ps) << ": sampled max ||Δ||/||e|| = " << worst_ratio << ", bound " << *m.beta_required_upper);
    CHECK(worst_ratio > 0.0);
    CHECK(worst_ratio <= *m.beta_required_upper);
  }
}

TEST_CASE("FJRM DMVT vertices bound the mean-value Jacobian", "[unit][fjrm]") {
  const FjrmParams p;
  const double dmax = 2 * kPi;
  const double smin = p.k1, smax = p.k1 + 2 * p.k2 * dmax + 3 * p.k3 * dmax * dmax;
  const TSModel m = make_fjrm_model(FjrmOptions{});
  const FjrmPlant& plant = fjrm_plant(m);
  REQUIRE(m.jacobian_vertices.size() == 2);
  CHECK((m.jacobian_vertices[0] - plant.A_of_z(smin)).norm() == 0.0);
  CHECK((m.jacobian_vertices[1] - plant.A_of_z(smax)).norm() == 0.0);
  // f(x) − f(x̂) = A(s) e with s the secant slope of τ_g, which lies in [smin, smax].
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> defl(-dmax, dmax);
  const Vec u = Vec::Constant(1, -0.2);
  for (int k = 0; k < 500; ++k) {
    const Vec x = random_state(rng, FjrmCoordinates::Full, defl(rng), 10.0);
    const Vec xh = random_state(rng, FjrmCoordinates::Full, defl(rng), 10.0);
    const double d = plant.deflection(x), dh = plant.deflection(xh);
    const double s = (plant.joint_torque(d) - plant.joint_torque(dh)) / (d - dh);
    CHECK(s >= smin * (1 - 1e-12));
    CHECK(s <= smax * (1 + 1e-12));
    const Vec lhs = plant.f(x, u) - plant.f(xh, u), rhs = plant.A_of_z(s) * (x - xh);
    CHECK((lhs - rhs).cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + lhs.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("FJRM premises are measured only when the deflection is", "[unit][fjrm]") {
  CHECK_FALSE(make_fjrm_model(FjrmOptions{}).premises_measured());
  CHECK_FALSE(make_fjrm_model(options(FjrmCoordinates::Full, FjrmPremises::Paper16, {"x1", "x4"})).premises_measured());
  CHECK(make_fjrm_model(options(FjrmCoordinates::Full, FjrmPremises::Z2, {"x1", "x2"})).premises_measured());
  CHECK(make_fjrm_model(options(FjrmCoordinates::Twist, FjrmPremises::Z2, {"d12", "x4"})).premises_measured());
  CHECK_FALSE(make_fjrm_model(options(FjrmCoordinates::Twist, FjrmPremises::Z2, {"x4"})).premises_measured());
}

TEST_CASE("FJRM bad options throw naming the field", "[badinput][fjrm]") {
  auto throws_with = [](const FjrmOptions& o, const std::string& field) {
    try {
      make_fjrm_model(o);
      FAIL("no exception for " << field);
    } catch (const std::invalid_argument& e) {
      CHECK_THAT(e.what(), Contains(field));
    }
  };
  throws_with(options(FjrmCoordinates::Full, FjrmPremises::Paper16, {"x7"}), "measured");
  throws_with(options(FjrmCoordinates::Twist, FjrmPremises::Paper16, {"x1"}), "measured");
  throws_with(options(FjrmCoordinates::Full, FjrmPremises::Paper16, {}), "measured");
  throws_with(options(FjrmCoordinates::Full, FjrmPremises::Paper16, {"x4", "x4"}), "measured");
  FjrmOptions o;
  o.params.Jm = -1.0;
  throws_with(o, "parameters.Jm");
  o = FjrmOptions{};
  o.params.k2 = std::nan("");
  throws_with(o, "parameters.k2");
  o = FjrmOptions{};
  o.domain.hi(2) = -1.0;
  throws_with(o, "domain.x3");
  o = FjrmOptions{};
  o.domain.lo.resize(5);
  throws_with(o, "domain");
  o = FjrmOptions{};
  o.u_min = 2.0;
  throws_with(o, "input_range");
  o = FjrmOptions{};
  o.params.k2 = 0.0;
  o.params.k3 = 0.0;  // linear joint: z constant, no premise bounds
  throws_with(o, "domain");
  CHECK_THROWS_AS(FjrmPlant(FjrmParams{}, FjrmCoordinates::Full, FjrmPremises::Z2).f(Vec::Zero(5), Vec::Zero(1)),
                  std::invalid_argument);
}
