// The ONE problem set, run against every backend (as OSQP runs its tests with GENERATE over backends).
// Each problem has a known answer: an exact optimum, a bound from a certificate, or an
// independent proof of (in)feasibility computed here without any solver. Backends are
// compared on invariants (objective, margin, eigenvalue signs), never on iterates.
//
// Run one backend with a section filter, e.g.  test_synth "[problem]" -c "backend ipopt".
//
// Also here: the SDPA export and the reference solvers (SDPA, CSDP, DSDP), whose presence is
// required — a missing solver fails these tests, it does not skip them.

#include "tsobs/synth/backend.hpp"
#include "tsobs/synth/conditions.hpp"
#include "tsobs/synth/design.hpp"
#include "reference_solvers.hpp"
#include "tsobs/synth/sdpa.hpp"

#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <unistd.h>

using namespace tsobs;
using namespace tsobs::synth;
using Catch::Matchers::Contains;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

// The default solver tolerance is 1e-8; objectives are compared to 1e-6 relative (absolute
// near 0): a backend's error measure is scaled (Ipopt's by its multipliers, a barrier's by
// its duality gap), and two decades absorb that scaling. The reference comparison of
// docs/design.md §8 is 1e-5.
constexpr double kObjTol = 1e-6;

double lambda_max(const Mat& M) {
  Eigen::SelfAdjointEigenSolver<Mat> es(M, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

Mat he(const Mat& X) { return X + X.transpose(); }

TSModel make_model(const std::string& name, const std::vector<Mat>& A, const Mat& C) {
  TSModel m;
  m.name = name;
  const int n = static_cast<int>(A.front().rows());
  for (int i = 0; i < n; ++i) m.states.push_back("x" + std::to_string(i + 1));
  for (int j = 0; j < C.rows(); ++j) m.outputs.push_back("y" + std::to_string(j + 1));
  m.inputs = {"u"};
  m.A = A;
  m.B.assign(A.size(), Mat::Zero(n, 1));
  m.C = C;
  return m;
}

Mat mat2(double a, double b, double c, double d) { return (Mat(2, 2) << a, b, c, d).finished(); }

bool success(SolveStatus s) { return s == SolveStatus::Optimal || s == SolveStatus::Feasible; }

// The 2-rule observer of problem 2: with P = 2I, G1 = (2, −1), G2 = (2, −3),
// He(P(A_i − G_i C)) = 2·diag(−4, −2) and 2·diag(−4, −1).
TSModel observer_model() {
  return make_model("observer2", {mat2(0, 1, -2, -1), mat2(0, 1, -4, -0.5)}, (Mat(1, 2) << 1, 0).finished());
}

// Largest spectral radius of e^{A2 τ2} e^{A1 τ1} over a grid of dwell times: > 1 proves that
// some switching signal destabilises the pair, hence that no common quadratic Lyapunov
// function exists.
double worst_switching_radius(const Mat& A1, const Mat& A2) {
  double worst = 0.0;
  for (int i = 1; i <= 60; ++i)
    for (int j = 1; j <= 60; ++j) {
      const Mat M = Mat((A2 * (0.05 * j)).exp()) * Mat((A1 * (0.05 * i)).exp());
      worst = std::max(worst, M.eigenvalues().cwiseAbs().maxCoeff());
    }
  return worst;
}

std::string temp_path(const std::string& stem) {
  return (std::filesystem::temp_directory_path() /
          ("tsobs-test-" + stem + "-" + std::to_string(::getpid()) + ".dat-s"))
      .string();
}

}  // namespace

// ---------------------------------------------------------------------------------------
// (1) Common Lyapunov matrix: C = 0, so the nominal condition is He(P A_i) ≺ 0.

TEST_CASE("problem 1a: stable pair with a known common P", "[problem]") {
  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    // He(A1) = −2I, He(A2) = [−4 1; 1 −4]: P = I is common. With P ⪯ κ_P I the scaled
    // P = (κ_P − ε) I gives t = −2(κ_P − ε) + ε, so t* <= that.
    const TSModel m = make_model("lyap", {mat2(-1, 3, -3, -1), mat2(-2, 0, 1, -2)}, Mat::Zero(1, 2));
    DesignSettings s;
    s.bound_p = 10.0;
    const DesignRun run = solve_design(m, s, backend);
    INFO(run.result.message);
    REQUIRE(success(run.result.status));
    REQUIRE(run.has_design);
    const double eps = s.epsilon;
    CHECK(run.objective <= -2 * (10.0 - eps) + eps + kObjTol * 20);
    CHECK(run.design.margin > 0.0);
    for (const Mat& A : m.A) CHECK(lambda_max(he(run.design.P * A)) < 0.0);  // independent check
  }
}

TEST_CASE("problem 1b: classical switched pair without a common P", "[problem]") {
  // Liberzon (2003), §2.1: each A_i is stable (eigenvalues −0.1 ± i√2) but switching between
  // them can destabilise, so no P ≻ 0 makes both He(P A_i) ≺ 0: t* > 0 in any normalisation.
  const Mat A1 = mat2(-0.1, -1, 2, -0.1), A2 = mat2(-0.1, -2, 1, -0.1);
  REQUIRE(A1.eigenvalues().real().maxCoeff() < 0.0);
  REQUIRE(A2.eigenvalues().real().maxCoeff() < 0.0);
  REQUIRE(worst_switching_radius(A1, A2) > 1.0);  // the independent proof
  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    const TSModel m = make_model("switched", {A1, A2}, Mat::Zero(1, 2));
    DesignSettings s;
    s.bound_p = 100.0;
    const DesignRun run = solve_design(m, s, backend);
    INFO(run.result.message);
    // The feasibility problem (minimise t) is feasible and bounded: an optimum t* > 0 or, for a
    // backend that refuses it, Infeasible. Never a design with a positive margin.
    if (run.result.status == SolveStatus::Infeasible) SUCCEED("reported infeasible");
    else {
      REQUIRE(run.result.status == SolveStatus::Optimal);
      CHECK(run.objective > 1e-3);
      CHECK(run.design.margin < 0.0);
    }
  }
}

// ---------------------------------------------------------------------------------------
// (2) A 2-rule observer with a known feasible solution.

TEST_CASE("problem 2: 2-rule observer with a known solution", "[problem]") {
  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    const TSModel m = observer_model();
    // The known P = 2I, W_i = 2 G_i has t = max_i λ_max(He(P A_i − W_i C)) + ε = −2 + ε.
    const Mat P = 2 * Mat::Identity(2, 2);
    const std::vector<Mat> G = {(Mat(2, 1) << 2, -1).finished(), (Mat(2, 1) << 2, -3).finished()};
    double t_known = -kInf;
    for (int i = 0; i < 2; ++i) t_known = std::max(t_known, lambda_max(he(P * m.A[i] - P * G[i] * m.C)));
    REQUIRE_THAT(t_known, WithinAbs(-2.0, 1e-14));
    DesignSettings s;
    s.bound_p = 100.0;
    s.bound_w = 100.0;
    const DesignRun run = solve_design(m, s, backend);
    INFO(run.result.message);
    REQUIRE(success(run.result.status));
    REQUIRE(run.has_design);
    CHECK(run.objective <= t_known + s.epsilon + kObjTol);
    CHECK(run.design.margin >= s.epsilon - 1e-8);
    // The recovered gains, checked densely and independently of the solver's W.
    for (int i = 0; i < 2; ++i) {
      const Mat Acl = m.A[i] - run.design.G[i] * m.C;
      CHECK(lambda_max(he(run.design.P * Acl)) < 0.0);
      CHECK(Acl.eigenvalues().real().maxCoeff() < 0.0);
    }
  }
}

// ---------------------------------------------------------------------------------------
// (3) Certified infeasible: a common unobservable unstable mode.

TEST_CASE("problem 3: unobservable unstable mode is certified infeasible", "[problem]") {
  // A_i e1 = λ_i e1 with λ = (1, 0.5) and C e1 = 0. Certificate: Z_i = e1 e1ᵀ ⪰ 0, C Z_i = 0,
  // Σ_i (A_i Z_i + Z_i A_iᵀ) = 2(λ1 + λ2) e1 e1ᵀ ⪰ 0. Sharper, for the margin problem:
  // e1ᵀ(He(P A_1 − W_1 C) − tI)e1 = 2λ1 P11 − t <= −ε with P11 >= 1 + ε, so t* >= 2 + 3ε.
  const TSModel m = make_model("unobservable", {mat2(1, 2, 0, -1), mat2(0.5, -1, 0, -3)}, (Mat(1, 2) << 0, 1).finished());
  const Mat Z = (Mat(2, 2) << 1, 0, 0, 0).finished();
  REQUIRE((m.C * Z).isZero(0.0));
  Mat S = Mat::Zero(2, 2);
  for (const Mat& A : m.A) S += A * Z + Z * A.transpose();
  Eigen::SelfAdjointEigenSolver<Mat> es(S);
  REQUIRE(es.eigenvalues().minCoeff() >= 0.0);
  REQUIRE(S.trace() > 0.0);

  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    DesignSettings s;
    s.bound_p = 100.0;
    s.bound_w = 100.0;
    const DesignRun run = solve_design(m, s, backend);
    INFO(run.result.message);
    if (run.result.status != SolveStatus::Infeasible) {
      REQUIRE(run.result.status == SolveStatus::Optimal);
      CHECK(run.objective >= 2 + 3 * s.epsilon - kObjTol);
      CHECK(run.design.margin < 0.0);
    }
    // max-alpha has no feasible point at all: no backend may claim one.
    s.objective = Objective::MaxAlpha;
    SolverSettings solver;
    solver.max_iterations = 500;
    solver.time_limit_s = 60;
    const DesignRun ma = solve_design(m, s, backend, solver);
    INFO(ma.result.message);
    CHECK_FALSE(success(ma.result.status));
    if (ma.has_design) CHECK(ma.design.margin < s.epsilon);
  }
}

// ---------------------------------------------------------------------------------------
// (4) Degenerate: n = 1, one rule, C = 0.

TEST_CASE("problem 4: n = 1, one rule, C = 0", "[problem]") {
  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    DesignSettings s;  // default bounds: κ_P = 1e4
    const double eps = s.epsilon, kp = *s.bound_p;
    SECTION("A = -1: feasible, t* = -2(kP - eps) + eps at P = kP - eps") {
      const TSModel m = make_model("scalar-", {Mat::Constant(1, 1, -1.0)}, Mat::Zero(1, 1));
      const DesignRun run = solve_design(m, s, backend);
      INFO(run.result.message);
      REQUIRE(run.result.status == SolveStatus::Optimal);
      CHECK_THAT(run.objective, WithinRel(-2 * (kp - eps) + eps, kObjTol));
      CHECK(run.design.margin > 0.0);
      CHECK(run.design.active_bounds == std::vector<std::string>{"P <= kP I"});
    }
    SECTION("A = +1: infeasible, t* = 2(1 + eps) + eps at P = 1 + eps") {
      const TSModel m = make_model("scalar+", {Mat::Constant(1, 1, 1.0)}, Mat::Zero(1, 1));
      const DesignRun run = solve_design(m, s, backend);
      INFO(run.result.message);
      if (run.result.status != SolveStatus::Infeasible) {
        REQUIRE(run.result.status == SolveStatus::Optimal);
        CHECK_THAT(run.objective, WithinAbs(2 + 3 * eps, kObjTol));
        CHECK(run.design.margin < 0.0);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// (5) Unbounded objective: nominal margin without bounds on an observable pair.

TEST_CASE("problem 5: unbounded margin without bounds is never an optimum", "[problem]") {
  // With only P ⪰ I, scaling (P, W) by s > 1 scales the blocks: t → −∞. The honest answers
  // are Unbounded, or a limit (iterations, time) or numerical trouble; never Optimal/Feasible
  // with a huge "optimum".
  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    DesignSettings s;
    s.bound_p.reset();
    s.bound_w.reset();
    SolverSettings solver;
    solver.time_limit_s = 120;
    const DesignRun run = solve_design(observer_model(), s, backend, solver);
    INFO(run.result.message << " objective " << run.objective);
    CHECK_FALSE(success(run.result.status));
    CHECK(run.result.status != SolveStatus::Infeasible);
    CHECK(run.result.status != SolveStatus::NotRun);
  }
}

// ---------------------------------------------------------------------------------------
// (6) lipschitz max-beta against SDPA and CSDP on the exported file.

TEST_CASE("problem 6: lipschitz max-beta agrees with SDPA and CSDP", "[problem][reference]") {
  // 4 states, 1 output, 3 rules around a stable A0 (seeded): a well-posed problem whose
  // optimum the reference solvers reach (bounds 100: the default 1e4 makes the problem so
  // ill-conditioned that SDPA, CSDP and DSDP disagree beyond 1e-5 among themselves).
  std::mt19937 g(7);
  std::normal_distribution<double> N(0.0, 1.0);
  Mat A0(4, 4);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) A0(i, j) = N(g);
  A0 -= (A0.eigenvalues().real().maxCoeff() + 0.5) * Mat::Identity(4, 4);
  std::vector<Mat> A;
  for (int k = 0; k < 3; ++k) {
    Mat Ak = A0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) Ak(i, j) += 0.3 * N(g);
    A.push_back(Ak);
  }
  Mat C(1, 4);
  for (int j = 0; j < 4; ++j) C(0, j) = N(g);
  const TSModel m = make_model("random4", A, C);
  DesignSettings s;
  s.condition = Condition::Lipschitz;
  s.objective = Objective::MaxBeta;
  s.bound_p = 100.0;
  s.bound_w = 100.0;

  const Formulation f = build_formulation(m, s);
  const std::string path = temp_path("problem6");
  export_sdpa(f.problem, path);
  std::map<std::string, ReferenceResult> ref;
  int optimal = 0;
  for (const std::string solver : {"sdpa", "csdp"}) {
    ref[solver] = run_reference_solver(solver, path, 120);
    INFO(solver << ": " << ref[solver].status << " " << ref[solver].message << "\n" << ref[solver].output_tail);
    CHECK(ref[solver].status == "optimal");
    if (ref[solver].status == "optimal") ++optimal;
  }
  std::remove(path.c_str());
  REQUIRE(optimal > 0);  // nothing to compare with otherwise

  const std::string backend = GENERATE(from_range(backend_names()));
  DYNAMIC_SECTION("backend " << backend) {
    const DesignRun run = solve_design(m, s, backend);
    INFO(run.result.message);
    REQUIRE(run.result.status == SolveStatus::Optimal);
    for (const auto& [solver, r] : ref) {
      if (r.status != "optimal") continue;
      INFO(solver << " objective " << r.objective << ", " << backend << " " << run.objective);
      // 1e-5: the agreement with the references. nlopt's formulation (λ_max constraints,
      // nonsmooth where the top eigenvalue is repeated) stops about 1e-5 above the optimum
      // (measured 1.05e-5 here; docs/design.md §4 measured MMA/CCSAQ 0.5 % above): it is held to the
      // backends' mutual agreement of 1e-4 instead, and the shortfall is reported in the notes.
      const double rel = backend == "nlopt" ? 1e-4 : 1e-5;
      CHECK_THAT(run.objective, WithinRel(r.objective, rel));
    }
  }
}

// ---------------------------------------------------------------------------------------
// SDPA export and the reference solvers themselves.

namespace {

// minimise x  s.t.  [−x 1; 1 −x] ⪯ 0, optionally x <= 2: optimum 1 (at x = 1).
// With c = −1 and the bound x <= 2: optimum −2.
Problem tiny_problem(double c, bool upper_bound) {
  Problem p;
  p.add_var("x", -kInf, upper_bound ? 2.0 : kInf);
  p.c = Vec::Constant(1, c);
  Block b;
  b.name = "tiny";
  b.size = 2;
  b.coefs = {{0, 0, 0, -1.0}, {-1, 1, 0, 1.0}, {0, 1, 1, -1.0}};
  p.blocks = {b};
  return p;
}

// Reads F_0 … F_m of a .dat-s file back as dense matrices per block (diagonal blocks as
// diagonal matrices).
struct SdpaData {
  int m = 0;
  std::vector<int> sizes;
  Vec c;
  std::vector<std::vector<Mat>> F;  // F[mat][block]
};
SdpaData read_sdpa(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // comment
  SdpaData d;
  int nb = 0;
  in >> d.m >> nb;
  d.sizes.resize(nb);
  for (int& s : d.sizes) in >> s;
  d.c.resize(d.m);
  for (int j = 0; j < d.m; ++j) in >> d.c(j);
  d.F.assign(d.m + 1, std::vector<Mat>(nb));
  for (int mat = 0; mat <= d.m; ++mat)
    for (int b = 0; b < nb; ++b) d.F[mat][b] = Mat::Zero(std::abs(d.sizes[b]), std::abs(d.sizes[b]));
  int mat, blk, i, j;
  double v;
  while (in >> mat >> blk >> i >> j >> v) {
    d.F[mat][blk - 1](i - 1, j - 1) = v;
    d.F[mat][blk - 1](j - 1, i - 1) = v;
  }
  return d;
}

}  // namespace

TEST_CASE("SDPA export: Σ F_j x_j − F_0 = −M_k(x) − εI for every block", "[unit][sdpa]") {
  const TSModel m = observer_model();
  DesignSettings s;
  s.condition = Condition::Lipschitz;
  s.objective = Objective::MaxBeta;
  const Formulation f = build_formulation(m, s);
  const SdpaData d = read_sdpa(sdpa_text(f.problem));
  REQUIRE(d.m == f.problem.num_vars());
  CHECK((d.c - f.problem.c).isZero(0.0));  // printed with 17 digits: exact
  // Blocks, then one diagonal block with the finite variable bounds (γ >= 0 here).
  REQUIRE(d.sizes.size() == f.problem.blocks.size() + 1);
  CHECK(d.sizes.back() == -1);
  std::mt19937 g(3);
  std::uniform_real_distribution<double> U(-1, 1);
  Vec x(d.m);
  for (int j = 0; j < d.m; ++j) x(j) = U(g);
  for (std::size_t k = 0; k < f.problem.blocks.size(); ++k) {
    const int sz = f.problem.blocks[k].size;
    Mat X = -d.F[0][k];
    for (int j = 0; j < d.m; ++j) X += x(j) * d.F[j + 1][k];
    const Mat expected = -f.problem.blocks[k].evaluate(x) - f.problem.epsilon * Mat::Identity(sz, sz);
    CHECK((X - expected).cwiseAbs().maxCoeff() <= 1e-13);
  }
  // γ >= 0 as x_γ − 0 >= 0.
  CHECK(d.F[f.gamma_var + 1].back()(0, 0) == 1.0);
  CHECK(d.F[0].back()(0, 0) == 0.0);
}

TEST_CASE("SDPA export refuses bilinear problems and writes atomically", "[unit][sdpa][badinput]") {
  DesignSettings s;
  s.objective = Objective::MaxAlpha;
  const Formulation f = build_formulation(observer_model(), s);
  CHECK_THROWS_WITH(sdpa_text(f.problem), Contains("max-alpha has a bilinear term; export with a fixed --alpha"));
  CHECK_THROWS_AS(sdpa_text(Problem{}), std::invalid_argument);

  const std::string path = temp_path("atomic");
  {
    std::ofstream(path) << "old content";
  }
  CHECK_THROWS(export_sdpa(f.problem, path));  // the bilinear problem: nothing written
  std::ifstream in(path);
  std::string old((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(old == "old content");
  const Problem p = tiny_problem(1.0, true);
  export_sdpa(p, path);
  std::ifstream in2(path);
  std::string text((std::istreambuf_iterator<char>(in2)), std::istreambuf_iterator<char>());
  CHECK(text == sdpa_text(p));
  std::remove(path.c_str());
}

TEST_CASE("SDPA export of a tiny problem, line by line", "[unit][sdpa]") {
  const std::string expected =
      "\"tiny\"\n"
      "1\n"
      "2\n"
      "2 -1\n"
      "-1\n"
      "0 1 1 2 1\n"
      "0 2 1 1 -2\n"
      "1 1 1 1 1\n"
      "1 1 2 2 1\n"
      "1 2 1 1 -1\n";
  CHECK(sdpa_text(tiny_problem(-1.0, true), "tiny") == expected);
}

TEST_CASE("reference solvers are installed and their sign conventions hold", "[reference]") {
  // Known optima: min x → 1, min −x with x <= 2 → −2. A missing binary fails here.
  const std::string p1 = temp_path("tiny1"), p2 = temp_path("tiny2");
  export_sdpa(tiny_problem(1.0, false), p1);
  export_sdpa(tiny_problem(-1.0, true), p2);
  for (const std::string solver : {"sdpa", "csdp", "dsdp"}) {
    const ReferenceResult r1 = run_reference_solver(solver, p1, 60);
    const ReferenceResult r2 = run_reference_solver(solver, p2, 60);
    INFO(solver << ": " << r1.message << " / " << r2.message << "\n" << r1.output_tail);
    CHECK(r1.solver == solver);
    CHECK(r1.status == "optimal");
    CHECK(r2.status == "optimal");
    // The solvers' gap tolerances are 1e-6 (SDPA as run here, DSDP's default); CSDP's 1e-8.
    CHECK_THAT(r1.objective, WithinAbs(1.0, 2e-6));
    CHECK_THAT(r2.objective, WithinAbs(-2.0, 4e-6));
    CHECK(r1.wall_time_s > 0.0);
    // Each solver prints its iteration count; an interior-point method needs at least one step
    // from its (infeasible or centred) start, and a 1-variable problem far fewer than 100.
    CHECK(r1.iterations >= 1);
    CHECK(r1.iterations < 100);
    if (r2.x.size() == 1) CHECK_THAT(r2.x(0), WithinAbs(2.0, 1e-5));
  }
  std::remove(p1.c_str());
  std::remove(p2.c_str());
}

TEST_CASE("reference solvers: infeasible and unbounded problems", "[reference]") {
  // Infeasible: x >= 1 and x <= −1. Unbounded: min x with x <= 0.
  Problem inf;
  inf.add_var("x");
  inf.c = Vec::Ones(1);
  Block b1, b2;
  b1.name = "x >= 1";
  b1.size = 1;
  b1.coefs = {{-1, 0, 0, 1.0}, {0, 0, 0, -1.0}};
  b2.name = "x <= -1";
  b2.size = 1;
  b2.coefs = {{-1, 0, 0, 1.0}, {0, 0, 0, 1.0}};
  inf.blocks = {b1, b2};
  Problem unb;
  unb.add_var("x");
  unb.c = Vec::Ones(1);
  Block b3;
  b3.name = "x <= 0";
  b3.size = 1;
  b3.coefs = {{0, 0, 0, 1.0}};
  unb.blocks = {b3};
  const std::string pi = temp_path("inf"), pu = temp_path("unb");
  export_sdpa(inf, pi);
  export_sdpa(unb, pu);
  for (const std::string solver : {"sdpa", "csdp"}) {
    const ReferenceResult ri = run_reference_solver(solver, pi, 60);
    const ReferenceResult ru = run_reference_solver(solver, pu, 60);
    INFO(solver << ": " << ri.message << " / " << ru.message);
    CHECK(ri.status == "infeasible");
    CHECK(ru.status == "unbounded");
  }
  // DSDP recognises the infeasible one; on this unbounded one it stops without a claim.
  const ReferenceResult di = run_reference_solver("dsdp", pi, 60);
  INFO(di.message);
  CHECK(di.status == "infeasible");
  CHECK(run_reference_solver("dsdp", pu, 60).status != "optimal");
  std::remove(pi.c_str());
  std::remove(pu.c_str());

  CHECK_THROWS_AS(run_reference_solver("mosek", pi, 1), std::invalid_argument);
  CHECK_THROWS_AS(run_reference_solver("sdpa", "/nonexistent/file.dat-s", 1), std::invalid_argument);
  CHECK_THROWS_AS(run_reference_solver("sdpa", pi, 0), std::invalid_argument);
}
