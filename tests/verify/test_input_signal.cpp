// Simulation inputs and measurement noise (docs/design.md §6.4): --input expressions of t, the
// --input-csv profile (zero-order hold and linear), the seeded Gaussian noise, the piecewise
// integrator behind both, and what the noise does to a simulation (the noise ball).

#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/input_signal.hpp"
#include "tsobs/verify/simulate.hpp"
#include "linear_models.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <numbers>

using namespace tsobs;
using namespace tsobs::verify;
using namespace tsobs::test;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// kA, kB, kC, kG: the reference plant of linear_models.hpp (A − GC: eigenvalues −1, −5).

/// P of (Acl + αI)ᵀP + P(Acl + αI) = −I: then He(P Acl) + 2αP = −I < 0, the certificate's
/// V' <= −2αV for e' = Acl e, solved through the Kronecker form.
Mat lyapunov_P(const Mat& Acl, double alpha) {
  const int n = static_cast<int>(Acl.rows());
  const Mat As = Acl + alpha * Mat::Identity(n, n);
  Mat K = Mat::Zero(n * n, n * n);
  const Mat I = Mat::Identity(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      // vec(AᵀP + PA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(P), column-major vec.
      K.block(j * n, i * n, n, n) += As(i, j) * I;  // (Aᵀ ⊗ I): block (j, i) = A(i, j) I
      if (i == j) K.block(i * n, i * n, n, n) += As.transpose();
    }
  const Vec p = K.fullPivLu().solve(-Vec::Map(I.data(), n * n));
  Mat P = Mat::Map(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

}  // namespace

TEST_CASE("input_from_expressions: one expression of t per input, in order or by name", "[unit][input]") {
  const TSModel m = linear_model(M(2, 2, {-1, 0, 0, -2}), M(2, 2, {1, 0, 0, 1}), kC.leftCols(2), {"torque", "v"});
  SECTION("in the model's order") {
    const InputSignal s = input_from_expressions(m, {"0.5*sin(2*t)", "3 - t^2"});
    REQUIRE(s.u);
    CHECK_FALSE(s.held);
    CHECK(s.breakpoints.empty());
    const Vec u = s.u(0.3);
    REQUIRE(u.size() == 2);
    // The tape evaluates 0.5·sin(2t) and 3 − t² in double: a few roundings of values of size ~3.
    CHECK_THAT(u(0), WithinAbs(0.5 * std::sin(0.6), 8 * kEps));
    CHECK_THAT(u(1), WithinAbs(3.0 - 0.09, 8 * 3.0 * kEps));
    CHECK_THAT(s.description, Contains("torque = 0.5*sin(2*t)") && Contains("v = 3 - t^2"));
  }
  SECTION("by name, in any order; pi and the functions of the plant-file grammar") {
    const InputSignal s = input_from_expressions(m, {"v=exp(-t)", "torque = cos(pi*t)"});
    const Vec u = s.u(1.0);
    CHECK_THAT(u(0), WithinAbs(-1.0, 4 * kEps));
    CHECK_THAT(u(1), WithinAbs(std::exp(-1.0), 4 * kEps));
  }
  SECTION("errors name the flag, the input and the position") {
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"sin(2*t", "1"}),
                        Contains("--input torque") && Contains("at position 7"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"1", "x1 + t"}), Contains("--input v") && Contains("at position 0"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"1"}), Contains("expected 2 expression(s)") && Contains("got 1"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"1", "2", "3"}), Contains("got 3"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"w=1", "v=2"}), Contains("unknown input 'w'") && Contains("torque, v"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"v=1", "v=2"}), Contains("'v' given twice"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"v=1", "torque=2", "v=3"}), Contains("'v' given twice"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"v=1", "2"}), Contains("NAME=EXPR"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"v=1"}), Contains("no expression for input 'torque'"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"", "1"}), Contains("--input torque") && Contains("empty"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"1/0", "1"}), Contains("--input torque"));
    REQUIRE_THROWS_WITH(input_from_expressions(m, {"nan", "1"}), Contains("--input torque"));
    const TSModel none = linear_model(M(1, 1, {-1}), Mat(1, 0), M(1, 1, {1}));
    REQUIRE_THROWS_WITH(input_from_expressions(none, {"1"}), Contains("no inputs"));
  }
}

TEST_CASE("input_from_log: zero-order hold and linear interpolation of a CSV profile", "[unit][input]") {
  const TSModel m = linear_model(M(1, 1, {-1}), M(1, 1, {1}), M(1, 1, {1}), {"u"});
  // Uneven rows, a y column (ignored) and a state column are allowed in an input profile.
  const std::string text = "t,u_u,y_y1,x1\n0,1,0,0\n0.5,3,0,0\n2,-1,0,0\n";
  LogReadSettings ls;
  ls.inputs_only = true;
  const SampleLog log = parse_sample_log(text, "p.csv", m, ls);
  SECTION("zero-order hold") {
    const InputSignal s = input_from_log(m, log, Interpolation::ZeroOrderHold, 2.0);
    CHECK(s.held);
    CHECK(s.breakpoints == std::vector<double>{0.5});
    CHECK(s.u(0.0)(0) == 1.0);
    CHECK(s.u(0.4999)(0) == 1.0);
    CHECK(s.u(0.5)(0) == 3.0);
    // A row time rounded down by an ulp still starts its own interval (tolerance 1e-6 of the
    // mean spacing, 1 s here).
    CHECK(s.u(std::nextafter(0.5, 0.0))(0) == 3.0);
    CHECK(s.u(1.9)(0) == 3.0);
    CHECK(s.u(2.0)(0) == -1.0);
    CHECK_THAT(s.description, Contains("zero-order hold") && Contains("3 rows"));
  }
  SECTION("linear") {
    const InputSignal s = input_from_log(m, log, Interpolation::Linear, 1.5);
    CHECK_FALSE(s.held);
    CHECK_THAT(s.u(0.25)(0), WithinAbs(2.0, 4 * kEps));
    CHECK_THAT(s.u(1.25)(0), WithinAbs(1.0, 4 * 3 * kEps));
    CHECK(s.u(0.5)(0) == 3.0);
    CHECK_THAT(s.description, Contains("linear interpolation"));
  }
  SECTION("the rows must cover [0, t_end]") {
    REQUIRE_THROWS_WITH(input_from_log(m, log, Interpolation::Linear, 2.5),
                        Contains("--input-csv p.csv") && Contains("ends at 2 s"));
    const SampleLog late = parse_sample_log("t,u_u\n0.1,1\n3,1\n", "late.csv", m, ls);
    REQUIRE_THROWS_WITH(input_from_log(m, late, Interpolation::ZeroOrderHold, 1.0), Contains("starts at 0.1"));
  }
  SECTION("the reader's errors: missing u column, times that do not increase, bad numbers") {
    REQUIRE_THROWS_WITH(parse_sample_log("t,y_y1\n0,1\n1,1\n", "a.csv", m, ls), Contains("missing column 'u_u'"));
    REQUIRE_THROWS_WITH(parse_sample_log("t,u_u\n0,1\n1,1\n1,2\n", "b.csv", m, ls),
                        Contains("row 3") && Contains("does not increase"));
    REQUIRE_THROWS_WITH(parse_sample_log("t,u_u\n0,1\n1,nan\n", "c.csv", m, ls), Contains("'u_u'"));
    REQUIRE_THROWS_WITH(parse_sample_log("t,u_u,q\n0,1,1\n", "d.csv", m, ls), Contains("unknown column"));
    // Without inputs_only a log still needs its y columns and even rows.
    REQUIRE_THROWS_WITH(parse_sample_log("t,u_u\n0,1\n1,1\n", "e.csv", m), Contains("missing column 'y_y1'"));
  }
  REQUIRE_THROWS_WITH(parse_interpolation("cubic", "--input-interp"), Contains("--input-interp") && Contains("zoh"));
  CHECK(parse_interpolation("linear", "x") == Interpolation::Linear);
}

TEST_CASE("gaussian_noise: seeded, reproducible, zero for sigma 0, sample std matches sigma", "[unit][noise]") {
  const Vec sigma = (Vec(3) << 0.01, 0.0, 2.0).finished();
  const std::size_t N = 20000;
  const std::vector<Vec> a = gaussian_noise(sigma, N, 7), b = gaussian_noise(sigma, N, 7), c = gaussian_noise(sigma, N, 8);
  REQUIRE(a.size() == N);
  bool same = true, differs = false, zero = true;
  for (std::size_t k = 0; k < N; ++k) {
    same = same && a[k] == b[k];
    differs = differs || a[k](0) != c[k](0);
    zero = zero && a[k](1) == 0.0 && !std::signbit(a[k](1));
  }
  CHECK(same);     // the same seed, the same numbers, bit for bit
  CHECK(differs);  // another seed, other numbers
  CHECK(zero);     // sigma 0: exact +0.0
  for (int i : {0, 2}) {
    double s1 = 0.0, s2 = 0.0;
    for (const Vec& v : a) {
      s1 += v(i);
      s2 += v(i) * v(i);
    }
    const double n = static_cast<double>(N);
    const double mean = s1 / n, sd = std::sqrt((s2 - s1 * s1 / n) / (n - 1.0));
    // For Gaussian samples the mean has standard error sigma/sqrt(N) and the sample std
    // sigma/sqrt(2(N-1)); 5 standard errors (about 0.5 % of sigma for the std here).
    CHECK(std::abs(mean) <= 5.0 * sigma(i) / std::sqrt(n));
    CHECK(std::abs(sd - sigma(i)) <= 5.0 * sigma(i) / std::sqrt(2.0 * (n - 1.0)));
  }
  REQUIRE_THROWS_WITH(gaussian_noise((Vec(1) << -1.0).finished(), 3, 1), Contains("sigma 1"));
  REQUIRE_THROWS_AS(gaussian_noise((Vec(1) << std::nan("")).finished(), 3, 1), std::invalid_argument);
}

TEST_CASE("dopri45 piecewise: f constant on each piece integrates exactly, without rejections", "[unit][ode]") {
  // x' = c_k on piece k = (t_{k−1}, t_k]: x(t_k) = Σ c_j (t_j − t_{j−1}). The plain integrator
  // would see the jumps inside its error estimate; the piecewise one never steps across them.
  const std::vector<double> ts = {0.0, 0.3, 0.35, 1.0, 2.5};
  const std::vector<double> c = {0.0, 2.0, -40.0, 7.0, 1.0};
  OdeSettings os;
  os.max_step = 1.0;
  const OdeResult r = integrate_dopri45_piecewise(
      [&](double, const Vec&, std::size_t k) { return Vec::Constant(1, c.at(k)); }, 0.0, Vec::Zero(1), ts, os);
  REQUIRE(r.completed);
  REQUIRE(r.t.size() == ts.size());
  CHECK(r.rejected_steps == 0);
  double x = 0.0;
  for (std::size_t k = 1; k < ts.size(); ++k) {
    x += c[k] * (ts[k] - ts[k - 1]);
    // Each step adds step·(Σ b_i)·c with Σ b_i = 1 in floating point: a few roundings per step.
    CHECK_THAT(r.y[k](0), WithinAbs(x, 64 * kEps * 40.0));
  }
}

TEST_CASE("simulate: a held CSV input is exact per interval (x' = -x + u)", "[unit][simulate][input]") {
  // u holds u_k on [t_k, t_{k+1}) with row times off the 0.01 s output grid: x(t_{k+1}) =
  // e^{−Δ}x(t_k) + (1 − e^{−Δ})u_k exactly, so the end value checks that every interval saw its
  // own value (the jumps are integration breakpoints, the held value read at the midpoint).
  const TSModel m = linear_model(M(1, 1, {-1}), M(1, 1, {1}), M(1, 1, {1}), {"u"});
  const std::vector<double> ts = {0.0, 0.123, 0.5, 0.777, 1.3, 2.0};
  const std::vector<double> us = {1.0, -2.0, 0.5, 3.0, -1.0, 0.0};
  std::string text = "t,u_u\n";
  for (std::size_t k = 0; k < ts.size(); ++k) text += fmt(ts[k], 17) + "," + fmt(us[k], 17) + "\n";
  LogReadSettings ls;
  ls.inputs_only = true;
  SimulationSettings s;
  s.t_end = 2.0;
  s.rel_tol = 1e-11;
  s.abs_tol = 1e-13;
  s.input = input_from_log(m, parse_sample_log(text, "p.csv", m, ls), Interpolation::ZeroOrderHold, s.t_end);
  const SimulationResult r = simulate(m, nominal_gains(m, {M(1, 1, {1.0})}, Mat::Identity(1, 1), 0.0), s);
  INFO(r.message);
  REQUIRE(r.finite);
  double x = 0.0;
  for (std::size_t k = 0; k + 1 < ts.size(); ++k) {
    const double d = std::exp(-(ts[k + 1] - ts[k]));
    x = d * x + (1.0 - d) * us[k];
  }
  // The integration tolerance per unit time over 2 s, times 10 of slack.
  CHECK_THAT(r.x.back()(0), WithinAbs(x, 10.0 * 2.0 * (s.abs_tol + s.rel_tol * 3.0)));
  // No step straddles a jump (each would be rejected): at most the first, guessed, step is.
  CHECK(r.rejected_steps <= 1);
  // The logged input is the held value at each sample: t = 0.12 is in [0, 0.123), t = 0.13 is not.
  CHECK(r.u[12](0) == 1.0);
  CHECK(r.u[13](0) == -2.0);
}

TEST_CASE("simulate: noise of 0 is the noiseless run bit for bit, and seeded noise is reproducible", "[unit][simulate][noise]") {
  const TSModel m = linear_model(kA, kB, kC);
  const GainsFile g = nominal_gains(m, {kG}, Mat::Identity(2, 2), 0.0);
  for (const double T : {0.0, 0.01}) {
    DYNAMIC_SECTION("sample_time " << T) {
      SimulationSettings s;
      s.t_end = 3.0;
      s.sample_time = T;
      s.input = input_from_expressions(m, {"0.5*sin(2*t)"});
      const SimulationResult clean = simulate(m, g, s);
      s.noise_sigma = Vec::Zero(1);
      const SimulationResult zero = simulate(m, g, s);
      REQUIRE(clean.t == zero.t);
      CHECK(clean.x == zero.x);
      CHECK(clean.xhat == zero.xhat);
      CHECK(clean.y == zero.y);
      CHECK(zero.noise_max == 0.0);

      s.noise_sigma = Vec::Constant(1, 0.05);
      s.noise_seed = 3;
      const SimulationResult a = simulate(m, g, s), b = simulate(m, g, s);
      CHECK(a.xhat == b.xhat);
      CHECK(a.y == b.y);
      // The noise is on the measurement only: the plant is the same, bit for bit when it is
      // integrated alone (sampled), else to the integration tolerance (the step sizes are chosen
      // for plant and observer together): rel_tol·|x| per unit time over 3 s, times 10.
      double dx = 0.0;
      for (std::size_t k = 0; k < a.x.size(); ++k) dx = std::max(dx, (a.x[k] - clean.x[k]).cwiseAbs().maxCoeff());
      if (T > 0.0) CHECK(dx == 0.0);
      else CHECK(dx <= 10.0 * 3.0 * (s.abs_tol + s.rel_tol * 1.0));
      CHECK(a.xhat != clean.xhat);
      s.noise_seed = 4;
      CHECK(simulate(m, g, s).y != a.y);
      // y − Cx is the noise: N(0, 0.05²) per sample (one draw per 0.01 s = per sample here).
      double s1 = 0.0, s2 = 0.0;
      for (std::size_t k = 0; k < a.t.size(); ++k) {
        const double v = a.y[k](0) - (m.C * a.x[k])(0);
        s1 += v;
        s2 += v * v;
      }
      const double n = static_cast<double>(a.t.size());
      const double sd = std::sqrt((s2 - s1 * s1 / n) / (n - 1.0));
      // 301 samples: the sample std's standard error is sigma/sqrt(2·300) ≈ 4 %; 5 of them.
      CHECK(std::abs(sd - 0.05) <= 5.0 * 0.05 / std::sqrt(2.0 * (n - 1.0)));
      CHECK_THAT(a.noise_std(0), WithinRel(sd, 0.05));
    }
  }
}

TEST_CASE("simulate: with noise the error settles in the certificate's ball", "[unit][simulate][noise]") {
  const TSModel m = linear_model(kA, kB, kC);
  const double alpha = 0.5;  // below −max Re eig(A − GC) = 1
  const Mat P = lyapunov_P(kA - kG * kC, alpha);
  REQUIRE(Eigen::SelfAdjointEigenSolver<Mat>(P).eigenvalues().minCoeff() > 0.0);
  const GainsFile g = nominal_gains(m, {kG}, P, alpha);
  SimulationSettings s;
  s.t_end = 20.0;
  s.noise_sigma = Vec::Constant(1, 0.02);
  s.noise_dt = 0.05;
  const SimulationResult r = simulate(m, g, s);
  INFO(r.message);
  REQUIRE(r.finite);
  REQUIRE(std::isfinite(r.noise_ball));
  // R = max‖P^{1/2}G‖·max|v| / (α·sqrt(λ_min P)), from the same numbers.
  const Eigen::SelfAdjointEigenSolver<Mat> es(P);
  const Mat Ph = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  const double R = (Ph * kG).norm() * r.noise_max / (alpha * std::sqrt(es.eigenvalues()(0)));
  CHECK_THAT(r.noise_ball, WithinRel(R, 1e-12));
  CHECK(r.noise_envelope_ratio <= 1.0);
  CHECK(r.noise_envelope_ratio > 0.0);
  CHECK((r.x.back() - r.xhat.back()).norm() <= r.noise_ball);
  CHECK((r.x.back() - r.xhat.back()).norm() > 0.0);  // but not 0: the noise keeps it off
  // 401 noise draws over 20 s, |v| up to a few sigma.
  CHECK(r.noise_max > 0.02);
  CHECK(r.noise_max < 0.02 * 6.0);
  // Without decay rate there is no ball; the discrete observer reports the defect instead.
  CHECK(std::isnan(simulate(m, nominal_gains(m, {kG}, P, 0.0), s).noise_ball));
  s.noise_dt = 0.0;
  s.sample_time = 0.01;
  const SimulationResult d = simulate(m, g, s);
  CHECK(std::isnan(d.noise_ball));
  CHECK_THAT(d.noise_bound_note, Contains("discrete"));
  s.noise_dt = 0.05;
  REQUIRE_THROWS_WITH(simulate(m, g, s), Contains("noise_dt"));
  s = SimulationSettings{};
  s.noise_sigma = Vec::Constant(2, 0.1);
  REQUIRE_THROWS_WITH(simulate(m, g, s), Contains("noise: expected 1 standard deviation"));
  s.noise_sigma = Vec::Constant(1, -0.1);
  REQUIRE_THROWS_WITH(simulate(m, g, s), Contains("noise"));
}

TEST_CASE("simulate: the estimate's own exit from the domain is reported", "[unit][simulate]") {
  TSModel m = linear_model(kA, kB, kC);
  Box d;
  d.lo = Vec::Constant(2, -1.0);
  d.hi = Vec::Constant(2, 1.0);
  m.domain = d;
  SimulationSettings s;
  s.t_end = 5.0;
  s.input = input_from_expressions(m, {"0"});
  s.error0 = (Vec(2) << 0.0, 1.5).finished();  // x̂(0) = (0, −1.5): outside, the plant at rest inside
  const SimulationResult r = simulate(m, nominal_gains(m, {kG}, Mat::Identity(2, 2), 0.0), s);
  REQUIRE(r.finite);
  CHECK(r.first_exit_time == -1.0);
  CHECK(r.time_in_domain == 1.0);
  CHECK(r.estimate_first_exit_time == 0.0);
  CHECK(r.estimate_time_in_domain < 1.0);
  CHECK(r.estimate_time_in_domain > 0.0);  // the error decays: x̂ comes back in
  CHECK_THAT(r.message, Contains("estimate inside for") && Contains("first left it at t = 0"));
}

TEST_CASE("simulate: an input that is not finite at a sample is refused before the run", "[unit][simulate][input]") {
  const TSModel m = linear_model(kA, kB, kC);
  SimulationSettings s;
  s.t_end = 2.0;
  s.input = input_from_expressions(m, {"sqrt(t - 1)"});  // NaN for t < 1
  REQUIRE_THROWS_WITH(simulate(m, nominal_gains(m, {kG}, Mat::Identity(2, 2), 0.0), s),
                      Contains("input u1: not finite at t = 0 s"));
}
