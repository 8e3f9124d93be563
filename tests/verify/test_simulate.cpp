// Simulation (docs/design.md §6.4–6.5): the Dormand–Prince integrator against closed-form solutions,
// the observer's error dynamics against the matrix exponential, Eq 37, the decay-rate fit,
// domain exit, blow-up detection, CSV/PNG output and Monte Carlo.

#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/simulate.hpp"
#include "linear_models.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

using namespace tsobs;
using namespace tsobs::verify;
using namespace tsobs::test;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

// kA, kB, kC, kG: the reference plant of linear_models.hpp (A − GC: eigenvalues −1, −5).

std::filesystem::path output_dir() {
  if (const char* d = std::getenv("TSOBS_TEST_OUTPUT")) {
    std::filesystem::create_directories(d);
    return d;
  }
  const auto p = std::filesystem::temp_directory_path() / ("tsobs-test-verify-" + std::to_string(::getpid()));
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace

TEST_CASE("dopri45: x' = -x to the tolerance", "[unit][ode]") {
  std::vector<double> ts;
  for (int k = 0; k <= 10; ++k) ts.push_back(0.5 * k);
  auto f = [](double, const Vec& y) -> Vec { return -y; };
  double previous_error = 0.0;
  for (double tol : {1e-6, 1e-10}) {
    OdeSettings s;
    s.rel_tol = tol;
    s.abs_tol = tol * 1e-2;
    s.max_step = 1.0;
    const OdeResult r = integrate_dopri45(f, 0.0, Vec::Ones(1), ts, s);
    INFO(r.message);
    REQUIRE(r.completed);
    REQUIRE(r.t == ts);  // steps land exactly on the sample times
    double err = 0.0;
    for (std::size_t k = 0; k < ts.size(); ++k) err = std::max(err, std::abs(r.y[k](0) - std::exp(-ts[k])));
    // x' = -x contracts, so the global error stays of the order of the local tolerance.
    CHECK(err <= 10.0 * tol);
    if (previous_error > 0.0) CHECK(err < previous_error);  // tighter tolerance, smaller error
    previous_error = err;
  }
}

TEST_CASE("dopri45: harmonic oscillator over ten periods", "[unit][ode]") {
  const double w = 2.0 * std::numbers::pi;
  auto f = [w](double, const Vec& y) -> Vec {
    Vec d(2);
    d << y(1), -w * w * y(0);
    return d;
  };
  std::vector<double> ts;
  for (int k = 0; k <= 200; ++k) ts.push_back(0.05 * k);
  OdeSettings s;
  s.rel_tol = 1e-10;
  s.abs_tol = 1e-12;
  const OdeResult r = integrate_dopri45(f, 0.0, (Vec(2) << 1.0, 0.0).finished(), ts, s);
  REQUIRE(r.completed);
  double err = 0.0;
  for (std::size_t k = 0; k < ts.size(); ++k) err = std::max(err, std::abs(r.y[k](0) - std::cos(w * ts[k])));
  INFO("max error " << err << ", " << r.steps << " steps");
  // Not contractive: local errors (<= tol each) add up over the steps, phase error grows linearly.
  CHECK(err <= r.steps * 1e-10);
  CHECK(err <= 1e-8);  // measured 6.7e-10 with 2121 steps
  CHECK(r.rejected_steps >= 0);
}

TEST_CASE("dopri45: bad input and stop condition", "[unit][ode][badinput]") {
  auto f = [](double, const Vec& y) -> Vec { return y; };
  OdeSettings s;
  REQUIRE_THROWS_AS(integrate_dopri45(f, 0.0, Vec::Ones(1), {1.0, 0.5}, s), std::invalid_argument);
  REQUIRE_THROWS_AS(integrate_dopri45(f, 0.0, Vec::Ones(1), {-1.0}, s), std::invalid_argument);
  s.rel_tol = -1;
  REQUIRE_THROWS_WITH(integrate_dopri45(f, 0.0, Vec::Ones(1), {1.0}, s), Contains("rel_tol"));
  s = OdeSettings{};
  // y = e^t passes 1e3 at t = ln 1e3 ≈ 6.9.
  const OdeResult r = integrate_dopri45(f, 0.0, Vec::Ones(1), {1.0, 20.0}, s,
                                        [](double, const Vec& y) { return y.norm() > 1e3; });
  CHECK_FALSE(r.finite);
  CHECK_FALSE(r.completed);
  CHECK(r.t.size() == 1);
}

TEST_CASE("simulate: linear observer error decays at the rate of A - GC", "[unit][simulate]") {
  const TSModel m = linear_model(kA, kB, kC);
  const Mat Acl = kA - kG * kC;
  Eigen::EigenSolver<Mat> es(Acl);
  const Vec re = es.eigenvalues().real();
  REQUIRE_THAT(re.maxCoeff(), WithinAbs(-1.0, 1e-12));
  REQUIRE_THAT(re.minCoeff(), WithinAbs(-5.0, 1e-12));

  SimulationSettings s;
  s.t_end = 15.0;
  s.rel_tol = 1e-11;
  s.abs_tol = 1e-13;
  s.error0 = (Vec(2) << 0.3, -0.2).finished();
  const SimulationResult r = simulate(m, nominal_gains(m, {kG}), s);
  INFO(r.message);
  REQUIRE(r.finite);
  REQUIRE(r.t.size() == 1501);
  CHECK(r.t.back() == 15.0);
  // e' = (A − GC) e exactly (same B, linear plant): compare with the matrix exponential at t = 5.
  const std::size_t k5 = 500;
  REQUIRE_THAT(r.t[k5], WithinAbs(5.0, 1e-12));
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::VectorXcd lam = es.eigenvalues();
  const Eigen::VectorXcd e5 = V * (lam * 5.0).array().exp().matrix().asDiagonal() * V.inverse() *
                              s.error0.cast<std::complex<double>>();
  const Vec e_sim = r.x[k5] - r.xhat[k5];
  // The error is a difference of two integrated states of size ~0.1: the tolerance is
  // rel_tol·|x| per unit time, times the horizon, with a factor 10 of slack.
  CHECK((e_sim - e5.real()).norm() <= 10.0 * 5.0 * (s.abs_tol + s.rel_tol * 1.0));
  // Empirical rate: the slowest mode, −max Re eig = 1. The fast mode e^{−5t} biases the
  // least-squares slope over the first second only: within 3 %.
  CHECK_THAT(r.empirical_decay_rate, WithinRel(1.0, 0.03));
  CHECK(r.decay_fit_t1 > 10.0);  // the fit used most of the horizon
  CHECK(r.decay_fit_floor > 0.0);
  CHECK(std::isnan(r.time_in_domain));  // the model has no domain
  CHECK(r.first_exit_time == -1.0);
  CHECK(r.final_error.maxCoeff() < 1e-6);
  CHECK(r.rms_error(0) > r.final_error(0));
}

TEST_CASE("simulate: default initial error is 0.1 per state and x^(0) = x(0) - e(0)", "[unit][simulate]") {
  const TSModel m = linear_model(kA, kB, kC);
  SimulationSettings s;
  s.t_end = 1.0;
  s.x0 = (Vec(2) << 1.0, 2.0).finished();
  const SimulationResult r = simulate(m, nominal_gains(m, {kG}), s);
  REQUIRE(r.finite);
  CHECK(r.x[0] == s.x0);
  // x − (x − 0.1) is 0.1 up to one rounding of x − 0.1 (|x| <= 2: 2 ulps of 2).
  CHECK((r.x[0] - r.xhat[0] - Vec::Constant(2, 0.1)).cwiseAbs().maxCoeff() <= 4.0 * std::numeric_limits<double>::epsilon());
}

TEST_CASE("Eq 37 relative error on known signals", "[unit][simulate]") {
  std::vector<Vec> x, xh;
  for (int k = 0; k < 100; ++k) {
    const double t = 0.1 * k;
    x.push_back((Vec(3) << std::sin(t), std::cos(t), 0.0).finished());
    xh.push_back((Vec(3) << 0.9 * std::sin(t), 1.5 * std::cos(t), 1.0).finished());
  }
  const Vec rel = relative_error_eq37(x, xh);
  CHECK_THAT(rel(0), WithinRel(0.1, 1e-12));
  CHECK_THAT(rel(1), WithinRel(0.5, 1e-12));
  CHECK(std::isnan(rel(2)));  // ‖x_3‖ = 0: undefined, not infinite
  REQUIRE_THROWS_AS(relative_error_eq37(x, std::vector<Vec>(3, Vec::Zero(3))), std::invalid_argument);
}

TEST_CASE("simulate: domain exit is reported", "[unit][simulate]") {
  // x' = -x + u, u = 1 from rest: x = 1 − e^{−t} leaves x <= 0.5 at t = ln 2.
  TSModel m = linear_model(M(1, 1, {-1}), M(1, 1, {1}), M(1, 1, {1}));
  Box d;
  d.lo = Vec::Constant(1, -1.0);
  d.hi = Vec::Constant(1, 0.5);
  m.domain = d;
  SimulationSettings s;
  s.t_end = 2.0;
  s.input.u = [](double) { return Vec::Ones(1); };
  const SimulationResult r = simulate(m, nominal_gains(m, {M(1, 1, {1})}), s);
  INFO(r.message);
  REQUIRE(r.finite);
  CHECK(r.first_exit_time >= std::log(2.0));
  CHECK(r.first_exit_time <= std::log(2.0) + s.output_dt + 1e-12);
  // Samples 0 … 69 (t <= 0.69) are inside: 70 of 201.
  CHECK_THAT(r.time_in_domain, WithinAbs(70.0 / 201.0, 1e-12));
  CHECK_THAT(r.message, Contains("first left it"));
}

TEST_CASE("simulate: blow-up stops the run", "[unit][simulate]") {
  const TSModel m = linear_model(M(1, 1, {5}), M(1, 1, {0}), M(1, 1, {1}));
  SimulationSettings s;
  s.t_end = 10.0;
  s.x0 = Vec::Ones(1);
  const SimulationResult r = simulate(m, nominal_gains(m, {M(1, 1, {0})}), s);
  CHECK_FALSE(r.finite);
  REQUIRE_FALSE(r.t.empty());
  // e^{5t} passes 1e12 at t = ln(1e12)/5 ≈ 5.53.
  CHECK(r.t.back() < 5.6);
  CHECK(r.t.back() > 5.4);
  CHECK_THAT(r.message, Contains("did not complete"));
}

TEST_CASE("simulate: bad input", "[unit][simulate][badinput]") {
  const TSModel m = linear_model(kA, kB, kC);
  const GainsFile g = nominal_gains(m, {kG});
  SimulationSettings s;
  s.error0 = Vec::Ones(3);
  REQUIRE_THROWS_WITH(simulate(m, g, s), Contains("error0"));
  s = SimulationSettings{};
  s.t_end = -1;
  REQUIRE_THROWS_WITH(simulate(m, g, s), Contains("t_end"));
  s = SimulationSettings{};
  s.input.u = [](double) { return Vec::Ones(2); };
  REQUIRE_THROWS_WITH(simulate(m, g, s), Contains("input"));
  REQUIRE_NOTHROW(SimulationSettings{}.validate(2));
  // Two rules, premises not linear in the state (no coeffs) and no plant: nothing to simulate.
  TSModel m2 = m;
  m2.A = {kA, kA};
  m2.B = {kB, kB};
  Premise p;
  p.name = "q";
  p.min = 0;
  p.max = 1;
  p.depends_on = {0};
  m2.premises = {p};
  REQUIRE_THROWS_AS(simulate(m2, nominal_gains(m2, {kG, kG}), SimulationSettings{}), std::invalid_argument);
}

TEST_CASE("simulate: fuzzy observer on a 2-rule model with a linear premise", "[unit][simulate]") {
  // Premise z = x1 on [-1, 1]; rules A1, A2 with the same gain; h is clipped outside [-1, 1].
  TSModel m;
  m.name = "two-rule";
  m.states = {"x1", "x2"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  m.A = {M(2, 2, {0, 1, -1, -1}), M(2, 2, {0, 1, -2, -0.5})};
  m.B = {kB, kB};
  m.C = kC;
  Premise z;
  z.name = "z";
  z.min = -1;
  z.max = 1;
  z.coeffs = Vec::Unit(2, 0);
  z.depends_on = {0};
  m.premises = {z};
  m.validate();
  const Mat G = M(2, 1, {2, -1});
  SimulationSettings s;
  s.t_end = 10.0;
  const SimulationResult r = simulate(m, nominal_gains(m, {G, G}), s);
  INFO(r.message);
  REQUIRE(r.finite);
  // The premise is measured, so e' = Σ h_i(z)(A_i − G C) e with He(A_i − GC) ⪯ −I (P = I):
  // ‖e‖ decays at least like e^{−t/2}.
  const double e0 = (r.x[0] - r.xhat[0]).norm();
  for (std::size_t k = 0; k < r.t.size(); k += 50)
    CHECK((r.x[k] - r.xhat[k]).norm() <= e0 * std::exp(-0.5 * r.t[k]) * (1 + 1e-6) + 1e-9);
  CHECK(r.empirical_decay_rate >= 0.5);
}

TEST_CASE("simulate: FJRM from rest leaves the paper's domain", "[unit][simulate][fjrm]") {
  FjrmOptions o;
  o.premises = FjrmPremises::Z2;
  const TSModel m = make_fjrm_model(o);
  GainsFile g = nominal_gains(m, std::vector<Mat>(2, Mat::Zero(6, 1)));
  Mat G = Mat::Zero(6, 1);
  G(3, 0) = 20.0;
  g.G = {G, G};
  SimulationSettings s;
  s.t_end = 5.0;
  const SimulationResult r = simulate(m, g, s);
  INFO(r.message);
  REQUIRE(r.finite);
  // u = sin(πt) from rest drives the rates negative at once (docs/design.md §1): the exit is reported.
  CHECK(r.first_exit_time >= 0.0);
  CHECK(r.first_exit_time < 1.0);
  CHECK(r.time_in_domain < 1.0);
  CHECK(r.relative_error.size() == 6);

  SECTION("dmvt form: x^' = f(x^, u) + G (y - y^)") {
    GainsFile gd = g;
    gd.condition = "dmvt";
    gd.common_gain = true;
    gd.G = {G};
    const SimulationResult rd = simulate(m, gd, s);
    REQUIRE(rd.finite);
    // Same plant trajectory, different observer.
    CHECK((rd.x.back() - r.x.back()).norm() <= 1e-6 * (1.0 + r.x.back().norm()));
  }
}

TEST_CASE("write_csv and plot_simulation", "[unit][simulate][output]") {
  const TSModel m = linear_model(kA, kB, kC);
  SimulationSettings s;
  s.t_end = 8.0;
  s.error0 = (Vec(2) << 0.5, -0.5).finished();
  const SimulationResult r = simulate(m, nominal_gains(m, {kG}, Mat(), 0.8), s);
  const auto dir = output_dir();
  const auto csv = dir / "linear.csv";
  const auto png = dir / "linear.png";
  write_csv(csv.string(), m, r);
  std::ifstream f(csv);
  std::string header;
  std::getline(f, header);
  // The log columns u_NAME, y_NAME last: every simulation CSV is a log `estimate` replays.
  CHECK(header == "t,x1,x2,x1_hat,x2_hat,e_x1,e_x2,u_u1,y_y1");
  std::size_t lines = 1;
  for (std::string line; std::getline(f, line);) ++lines;
  CHECK(lines == r.t.size() + 1);

  plot_simulation(png.string(), m, r);
  std::ifstream p(png, std::ios::binary);
  char sig[8] = {};
  p.read(sig, 8);
  CHECK(std::string(sig + 1, 3) == "PNG");
  CHECK(std::filesystem::file_size(png) > 10000);
  // No temporary files left next to the plot.
  int others = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) ++others;
  CHECK(others == 0);

  // The format is the extension: PDF (pdfcairo) and SVG; anything else is refused, nothing written.
  plot_simulation((dir / "linear.PDF").string(), m, r);
  {
    std::ifstream q(dir / "linear.PDF", std::ios::binary);
    char head[5] = {};
    q.read(head, 4);
    CHECK(std::string(head) == "%PDF");
  }
  plot_simulation((dir / "linear.svg").string(), m, r);
  {
    std::ifstream q(dir / "linear.svg");
    std::stringstream ss;
    ss << q.rdbuf();
    CHECK(ss.str().find("<svg") != std::string::npos);
  }
  CHECK(plot_format("a/b.Png", "--plot") == PlotFormat::Png);
  REQUIRE_THROWS_WITH(plot_simulation((dir / "linear.jpg").string(), m, r),
                      Contains("unknown extension '.jpg'") && Contains(".png, .pdf or .svg"));
  REQUIRE_THROWS_WITH(plot_format("plot", "--plot"), Contains("--plot: 'plot': no extension"));
  CHECK_FALSE(std::filesystem::exists(dir / "linear.jpg"));

  // The FJRM run, for the paper's Figs 5–9 layout (6 states, exit marker).
  FjrmOptions o;
  o.premises = FjrmPremises::Z2;
  const TSModel fm = make_fjrm_model(o);
  Mat G = Mat::Zero(6, 1);
  G(3, 0) = 20.0;
  GainsFile fg = nominal_gains(fm, {G, G});
  SimulationSettings fs;
  fs.t_end = 10.0;
  const SimulationResult fr = simulate(fm, fg, fs);
  plot_simulation((dir / "fjrm.png").string(), fm, fr);
  CHECK(std::filesystem::file_size(dir / "fjrm.png") > 10000);
  if (!std::getenv("TSOBS_TEST_OUTPUT")) std::filesystem::remove_all(dir);
}

TEST_CASE("monte_carlo: stable observer converges, unstable does not, seeded", "[unit][simulate][montecarlo]") {
  const TSModel m = linear_model(kA, kB, kC);
  SimulationSettings s;
  s.t_end = 10.0;
  s.output_dt = 0.05;
  const MonteCarloResult mc = monte_carlo(m, nominal_gains(m, {kG}), s, 12, 1.0, 7);
  CHECK(mc.runs == 12);
  CHECK(mc.converged == 12);  // ‖e(10)‖ ≈ e^{−10}·‖e(0)‖·κ(V) ≪ 1e-2·‖e(0)‖
  CHECK(mc.share_converged == 1.0);
  CHECK(mc.worst_final_error < 1e-3);
  const MonteCarloResult again = monte_carlo(m, nominal_gains(m, {kG}), s, 12, 1.0, 7);
  CHECK(again.worst_final_error == mc.worst_final_error);  // reproducible

  // G = (−10, 0): A − GC = [10 1; −2 −3] has trace 7 > 0, unstable.
  const MonteCarloResult bad = monte_carlo(m, nominal_gains(m, {M(2, 1, {-10, 0})}), s, 5, 1.0, 7);
  CHECK(bad.converged == 0);
  CHECK(bad.worst_final_error > 1.0);
  REQUIRE_THROWS_AS(monte_carlo(m, nominal_gains(m, {kG}), s, 0, 1.0, 7), std::invalid_argument);
  REQUIRE_THROWS_AS(monte_carlo(m, nominal_gains(m, {kG}), s, 3, -1.0, 7), std::invalid_argument);
}
