// The discrete observer and its sample-period certificate (docs/design.md §12): the maps against
// closed forms (Euler and RK4 on linear error dynamics), the certified periods against the exact
// boundaries of problems where they are known (scalar, normal 2×2, the S-lemma for lipschitz),
// necessary conditions on the committed FJRM designs, and the certificate's consequence on a
// sampled simulation; the log reader and the replay of a simulation by `estimate`.

#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/discrete_observer.hpp"
#include "tsobs/verify/estimate.hpp"
#include "tsobs/verify/log_csv.hpp"
#include "tsobs/verify/sample_period.hpp"
#include "tsobs/verify/simulate.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <string>

using namespace tsobs;
using namespace tsobs::verify;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

/// One rule x' = A x + B u, y = C x, with a gains file (nominal or lipschitz) of P and G.
struct Linear {
  TSModel model;
  GainsFile gains;
};

Linear linear(const Mat& A, const Mat& C, const Mat& G, const Mat& P, const std::string& condition = "nominal",
              double beta = std::nan("")) {
  Linear l;
  TSModel& m = l.model;
  m.name = "linear";
  for (int i = 0; i < A.rows(); ++i) m.states.push_back("x" + std::to_string(i + 1));
  m.inputs = {"u"};
  for (int i = 0; i < C.rows(); ++i) m.outputs.push_back("y" + std::to_string(i + 1));
  m.A = {A};
  m.B = {Mat::Zero(A.rows(), 1)};
  m.C = C;
  m.validate();
  GainsFile& g = l.gains;
  g.model_name = m.name;
  g.model_fingerprint = model_fingerprint(m);
  g.condition = condition;
  g.objective = "feasible";
  g.P = P;
  g.G = {G};
  g.beta = beta;
  return l;
}

Mat M1(double v) { return Mat::Constant(1, 1, v); }

/// |R(z)| = 1 boundary of classical RK4 on the negative real axis (R(z) = Σ_{k<=4} z^k/k!): the
/// root of R(−x) = 1 near 2.785 (Hairer & Wanner, Solving ODE II, §IV.2; R(−x) stays positive).
double rk4_real_boundary() {
  double lo = 2.0, hi = 3.0;
  for (int it = 0; it < 200; ++it) {
    const double x = 0.5 * (lo + hi);
    const double r = 1.0 - x + x * x / 2.0 - x * x * x / 6.0 + x * x * x * x / 24.0;
    (r < 1.0 ? lo : hi) = x;
  }
  return lo;
}

std::complex<double> rk4_R(std::complex<double> z) { return 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0; }

/// Largest T with |R(Tλ)| < 1, R = Euler or RK4, by bisection (λ stable).
double stability_boundary(std::complex<double> lambda, DiscreteMethod method) {
  auto ok = [&](double T) {
    const std::complex<double> z = T * lambda;
    return std::abs(method == DiscreteMethod::Euler ? 1.0 + z : rk4_R(z)) < 1.0;
  };
  double lo = 0.0, hi = 1.0;
  while (ok(hi)) hi *= 2.0;
  for (int it = 0; it < 200; ++it) (ok(0.5 * (lo + hi)) ? lo : hi) = 0.5 * (lo + hi);
  return lo;
}

TSModel load_example(const std::string& name) {
  return load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/" + name + ".json");
}
GainsFile load_example_gains(const std::string& name) {
  return load_gains_file(std::string(TSOBS_SOURCE_DIR) + "/examples/" + name + ".gains.json");
}

}  // namespace

TEST_CASE("discrete observer: Euler and RK4 maps of a linear observer", "[unit][discrete]") {
  // A − GC = [[-3, 1], [4, -3]] (the continuous simulation tests' pair); with u = 0 and y = 0
  // (the true state at rest) the step is the error map itself: I + T·Acl, or RK4's polynomial.
  Mat A(2, 2), C(1, 2), G(2, 1);
  A << 0, 1, -2, -3;
  C << 1, 0;
  G << 3, -6;
  const Linear l = linear(A, C, G, Mat::Identity(2, 2));
  const Mat Acl = A - G * C;
  const double T = 0.05;
  Vec x(2);
  x << 0.3, -0.7;
  const Vec u = Vec::Zero(1), y = Vec::Zero(1);
  const Mat I = Mat::Identity(2, 2), Z = T * Acl;
  const Vec euler = DiscreteObserver(l.model, l.gains, T, DiscreteMethod::Euler).step(x, u, y);
  const Vec rk4 = DiscreteObserver(l.model, l.gains, T, DiscreteMethod::Rk4).step(x, u, y);
  const Vec euler_ref = (I + Z) * x;
  const Vec rk4_ref = (I + Z + Z * Z / 2.0 + Z * Z * Z / 6.0 + Z * Z * Z * Z / 24.0) * x;
  // A handful of roundings of O(1) numbers: 16 ulps of the largest term is generous.
  for (int i = 0; i < 2; ++i) {
    CHECK_THAT(euler(i), WithinAbs(euler_ref(i), 16 * 2.2e-16));
    CHECK_THAT(rk4(i), WithinAbs(rk4_ref(i), 16 * 2.2e-16));
  }
  CHECK_THROWS_WITH(DiscreteObserver(l.model, l.gains, 0.0, DiscreteMethod::Euler), Contains("sample_time"));
  CHECK_THROWS_WITH(DiscreteObserver(l.model, l.gains, std::nan(""), DiscreteMethod::Euler), Contains("sample_time"));
  CHECK_THROWS_WITH(parse_discrete_method("rk5", "--method"), Contains("--method: expected euler or rk4"));
}

TEST_CASE("sample period: scalar error dynamics, the exact boundaries", "[unit][discrete]") {
  // e' = −a e: Euler contracts iff |1 − aT| < 1 (T < 2/a), RK4 iff |R(−aT)| < 1.
  const double a = 4.0;
  const Linear l = linear(M1(-a), M1(1.0), M1(0.0), M1(1.0));
  for (const DiscreteMethod method : {DiscreteMethod::Euler, DiscreteMethod::Rk4}) {
    SamplePeriodSettings s;
    s.method = method;
    const double exact = method == DiscreteMethod::Euler ? 2.0 / a : rk4_real_boundary() / a;
    const MaxSampleTime mx = max_sample_time(l.model, l.gains, s);
    INFO(to_string(method) << ": " << mx.message);
    REQUIRE(mx.verdict == Verdict::Verified);
    // Proved below the boundary, and within the bisection's precision plus the proof's back-off.
    CHECK(mx.max_sample_time < exact);
    CHECK_THAT(mx.max_sample_time, WithinRel(exact, 1e-3));
    CHECK(mx.interval == (method == DiscreteMethod::Euler));
    // Beyond the boundary nothing is proved (the map expands).
    CHECK(certify_sample_period(l.model, l.gains, 1.01 * exact, s).verdict == Verdict::Inconclusive);
    // Inside, the proved ρ bounds the true contraction |R(−aT)| from above, and closely.
    const double T = 0.3 * exact;
    const SamplePeriodCertificate c = certify_sample_period(l.model, l.gains, T, s);
    REQUIRE(c.verdict == Verdict::Verified);
    const double z = -a * T;
    const double true_rho = std::abs(method == DiscreteMethod::Euler ? 1.0 + z : rk4_R(z).real());
    CHECK(c.rho >= true_rho);
    if (method == DiscreteMethod::Rk4) CHECK_THAT(exact * a, WithinAbs(2.785293563405282, 1e-9));
    // ρ² = 1 − T·0.99·ĉ with ĉ = (1 − true_rho²)/T: ρ² − true_rho² = 0.01·(1 − true_rho²).
    CHECK_THAT(c.rho * c.rho, WithinAbs(true_rho * true_rho + 0.01 * (1.0 - true_rho * true_rho), 1e-9));
    CHECK_THAT(c.decay_rate, WithinRel(-std::log(c.rho) / T, 1e-12));
    CHECK(c.covers_observer);  // one rule: the premises are "measured"
  }
}

TEST_CASE("sample period: a normal 2x2 error matrix, Euler and RK4 against |R(T lambda)| = 1", "[unit][discrete]") {
  // Acl = [[-s, w], [-w, -s]] is normal with λ = −s ± iw; in P = I the map contracts iff
  // |R(Tλ)| < 1 (spectral norm of a normal matrix). Lightly damped (w >> s), as the FJRM's
  // flexible modes: Euler's boundary 2s/(s² + w²) is far below RK4's.
  const double s = 0.5, w = 20.0;
  Mat A(2, 2);
  A << -s, w, -w, -s;
  const Linear l = linear(A, Mat::Identity(1, 2), Mat::Zero(2, 1), Mat::Identity(2, 2));
  for (const DiscreteMethod method : {DiscreteMethod::Euler, DiscreteMethod::Rk4}) {
    SamplePeriodSettings st;
    st.method = method;
    const double exact = stability_boundary({-s, w}, method);
    if (method == DiscreteMethod::Euler) CHECK_THAT(exact, WithinRel(2.0 * s / (s * s + w * w), 1e-12));
    const MaxSampleTime mx = max_sample_time(l.model, l.gains, st);
    INFO(to_string(method) << ": " << mx.message);
    REQUIRE(mx.verdict == Verdict::Verified);
    CHECK(mx.max_sample_time < exact);
    CHECK_THAT(mx.max_sample_time, WithinRel(exact, 1e-3));
  }
}

TEST_CASE("sample period: lipschitz, the S-lemma boundary of a scalar mismatch", "[unit][discrete]") {
  // e⁺ = (1 − aT) e + T Δ with |Δ| <= β|e|: the worst case contracts iff |1 − aT| + Tβ < 1, i.e.
  // T < 2/(a + β) when β < a. One quadratic constraint: the S-procedure is lossless (S-lemma), so
  // the certified boundary is that one. Continuous block at P = 1: [−2a + 1, 1; 1, −1/β²] ≺ 0.
  const double a = 2.0, beta = 0.5;
  const Linear l = linear(M1(-a), M1(1.0), M1(0.0), M1(1.0), "lipschitz", beta);
  REQUIRE(certify(l.model, l.gains).verdict == Verdict::Verified);
  const MaxSampleTime mx = max_sample_time(l.model, l.gains);
  INFO(mx.message);
  REQUIRE(mx.verdict == Verdict::Verified);
  CHECK(mx.max_sample_time < 2.0 / (a + beta));
  CHECK_THAT(mx.max_sample_time, WithinRel(2.0 / (a + beta), 1e-3));
  // RK4 with a mismatch is not covered: inconclusive, saying so.
  SamplePeriodSettings rk4;
  rk4.method = DiscreteMethod::Rk4;
  const SamplePeriodCertificate c = certify_sample_period(l.model, l.gains, 0.1, rk4);
  CHECK(c.verdict == Verdict::Inconclusive);
  CHECK_THAT(c.message, Contains("not covered"));
}

TEST_CASE("sample period: the committed FJRM designs obey the eigenvalue bounds", "[problem][discrete]") {
  // Contraction in any norm needs the spectral radius below 1: for Euler |1 + Tλ| < 1 for every
  // eigenvalue λ of every vertex's A_v − GC; for RK4 the constant tuples (v, v, v, v) are R(T A_cl).
  // The proved max_sample_time must respect both, and every vertex must contract at it.
  for (const std::string name : {"fjrm-twist", "fjrm-encoder", "fjrm-z2"}) {
    const TSModel model = load_example(name);
    const GainsFile gains = load_example_gains(name);
    const std::vector<Mat>& sys = gains.condition == "dmvt" ? model.jacobian_vertices : model.A;
    for (const DiscreteMethod method : {DiscreteMethod::Euler, DiscreteMethod::Rk4}) {
      SamplePeriodSettings st;
      st.method = method;
      const MaxSampleTime mx = max_sample_time(model, gains, st);
      INFO(name << " " << to_string(method) << ": " << mx.message);
      if (method == DiscreteMethod::Rk4 && gains.condition == "lipschitz") {
        CHECK(mx.verdict == Verdict::Inconclusive);
        continue;
      }
      REQUIRE(mx.verdict == Verdict::Verified);
      double bound = std::numeric_limits<double>::infinity();
      for (std::size_t v = 0; v < sys.size(); ++v) {
        const Mat Acl = sys[v] - (gains.common_gain ? gains.G[0] : gains.G[v]) * model.C;
        const Eigen::VectorXcd ev = Eigen::EigenSolver<Mat>(Acl).eigenvalues();
        for (Eigen::Index k = 0; k < ev.size(); ++k) bound = std::min(bound, stability_boundary(ev(k), method));
      }
      CHECK(mx.max_sample_time <= bound);
      // And the certificate at a shorter period is verified with a ρ below 1.
      const SamplePeriodCertificate c = certify_sample_period(model, gains, 0.5 * mx.max_sample_time, st);
      CHECK(c.verdict == Verdict::Verified);
      CHECK(c.rho < 1.0);
    }
  }
}

TEST_CASE("sample period: a sampled simulation obeys the certificate", "[problem][discrete]") {
  // The FJRM twist design at T = 0.1 ms (Euler): ‖e_k‖_P stays below ρ^k‖e_0‖_P + Σρ^(k−1−j)‖d_j‖_P.
  const TSModel model = load_example("fjrm-twist");
  const GainsFile gains = load_example_gains("fjrm-twist");
  SimulationSettings s;
  s.t_end = 1.0;
  s.sample_time = 1e-4;
  const SimulationResult r = simulate(model, gains, s);
  REQUIRE(r.finite);
  REQUIRE(r.t.size() == 10001);
  const SamplePeriodCertificate c = certify_sample_period(model, gains, s.sample_time);
  REQUIRE(c.verdict == Verdict::Verified);
  const DiscreteObserver obs(model, gains, s.sample_time, s.method);
  const DefectEnvelope e = check_defect_envelope(obs, gains.P, c.rho, r.x, r.xhat, r.u, r.y);
  CHECK(e.worst_ratio <= 1.0);
  CHECK(e.max_defect > 0.0);  // the plant moves between samples
  // The defect is the plant's motion the held map misses: O(T²) per step for Euler, so halving T
  // divides it by about 4 (between 3 and 5: the input's and the gain's terms differ in order).
  SimulationSettings s2 = s;
  s2.sample_time = 0.5e-4;
  const SimulationResult r2 = simulate(model, gains, s2);
  const DefectEnvelope e2 =
      check_defect_envelope(DiscreteObserver(model, gains, s2.sample_time, s2.method), gains.P,
                            certify_sample_period(model, gains, s2.sample_time).rho, r2.x, r2.xhat, r2.u, r2.y);
  CHECK(e.max_defect / e2.max_defect > 3.0);
  CHECK(e.max_defect / e2.max_defect < 5.0);
}

TEST_CASE("estimate replays simulate --sample-time bit for bit", "[unit][discrete]") {
  // The same discrete map on the same doubles: the log's u and y are the simulation's own.
  const TSModel model = load_example("two-rule");
  GainsFile gains = load_gains_file(std::string(TSOBS_SOURCE_DIR) + "/tests/badinput/two-rule.gains.json");
  gains.model_fingerprint = model_fingerprint(model);
  for (const DiscreteMethod method : {DiscreteMethod::Euler, DiscreteMethod::Rk4}) {
    SimulationSettings s;
    s.t_end = 2.0;
    s.sample_time = 0.01;
    s.method = method;
    const SimulationResult r = simulate(model, gains, s);
    REQUIRE(r.finite);
    SampleLog log;
    log.sample_time = s.sample_time;
    log.t = r.t;
    log.u = r.u;
    log.y = r.y;
    EstimateSettings es;
    es.method = method;
    es.xhat0 = r.xhat.front();
    const EstimateResult e = estimate(model, gains, log, es);
    REQUIRE(e.xhat.size() == r.xhat.size());
    for (std::size_t k = 0; k < e.xhat.size(); ++k) REQUIRE(e.xhat[k] == r.xhat[k]);
  }
}

TEST_CASE("log reader: columns, mapping, the period", "[unit][discrete]") {
  const TSModel model = load_example("two-rule");
  const std::string text = "t, torque ,y_y,x2,x1_hat\n0,1,0.5,7,0\n0.1,2,0.25,8,0\n0.2,3,0.125,9,0\n";
  LogReadSettings s;
  s.column_map = {{"u_u", "torque"}};
  const SampleLog log = parse_sample_log(text, "log.csv", model, s);
  CHECK(log.rows() == 3);
  CHECK_THAT(log.sample_time, WithinRel(0.1, 1e-15));
  CHECK(log.u[2](0) == 3.0);
  CHECK(log.y[1](0) == 0.25);
  REQUIRE(log.state_columns == std::vector<int>{1});
  CHECK(log.x[0](0) == 7.0);
  CHECK_THROWS_WITH(parse_sample_log(text, "log.csv", model), Contains("column 2 'torque': unknown column"));
  // A log written by the simulation round-trips: %.17g is read back exactly.
  CHECK(log_csv_row_suffix(Vec::Constant(1, 0.1), Vec::Constant(1, 1.0 / 3.0)) == ",0.10000000000000001,0.33333333333333331");
}
