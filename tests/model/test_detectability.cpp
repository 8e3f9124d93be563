// Detectability analysis (docs/design.md §2): PBH per rule, common unobservable subspace, quotient
// model, dual certificate. Models are built by hand with planted structure, so every expected
// answer is known independently of the code under test.

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/fjrm.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

using namespace tsobs;
using Catch::Matchers::Contains;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kPi = 3.14159265358979323846;

double norm2(const Mat& M) {
  if (M.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Mat>(M).singularValues()(0);
}

double cond(const Mat& M) {
  const Vec s = Eigen::JacobiSVD<Mat>(M).singularValues();
  return s(0) / s(s.size() - 1);
}

Mat gaussian(std::mt19937& rng, int r, int c) {
  std::normal_distribution<double> g(0.0, 1.0);
  Mat M(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) M(i, j) = g(rng);
  return M;
}

Mat orthonormal(const Mat& M) {
  Eigen::HouseholderQR<Mat> qr(M);
  return qr.householderQ() * Mat::Identity(M.rows(), M.cols());
}

/// sin of the largest principal angle between span(X) and span(Y) (orthonormal, equal dims).
double subspace_distance(const Mat& X, const Mat& Y) {
  return norm2(Y - X * (X.transpose() * Y));
}

TSModel make_model(const std::vector<Mat>& A, const Mat& C) {
  TSModel m;
  m.name = "test";
  const int n = static_cast<int>(A[0].rows());
  for (int i = 0; i < n; ++i) m.states.push_back("x" + std::to_string(i + 1));
  m.inputs = {"u"};
  for (int i = 0; i < C.rows(); ++i) m.outputs.push_back("y" + std::to_string(i + 1));
  m.A = A;
  for (std::size_t i = 0; i < A.size(); ++i) m.B.push_back(Vec::Unit(n, i % n));
  m.C = C;
  return m;
}

/// Every value of `expected` has a partner in `found` within tol (greedy, multiset).
bool spectra_match(const Eigen::VectorXcd& found, const Eigen::VectorXcd& expected, double tol) {
  if (found.size() != expected.size()) return false;
  std::vector<bool> used(static_cast<std::size_t>(found.size()), false);
  for (Eigen::Index i = 0; i < expected.size(); ++i) {
    Eigen::Index best = -1;
    double d = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < found.size(); ++j)
      if (!used[static_cast<std::size_t>(j)] && std::abs(found(j) - expected(i)) < d) {
        d = std::abs(found(j) - expected(i));
        best = j;
      }
    if (best < 0 || d > tol) return false;
    used[static_cast<std::size_t>(best)] = true;
  }
  return true;
}

double min_eig(const Mat& S) {
  return Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (S + S.transpose())).eigenvalues()(0);
}

/// Independent re-check of InfeasibilityCertificate's conditions. Tolerance: the rounding of
/// the products, n·ε·‖A_i‖·‖Z_i‖, times the analysis' default factor 1e3, plus the accuracy
/// with which C V = 0 holds after a change of basis of condition κ (κ·ε·‖C‖·1e3).
void require_certificate(const std::vector<Mat>& A, const Mat& C, const InfeasibilityCertificate& cert,
                         double alpha, double kappa = 1.0) {
  const int n = static_cast<int>(C.cols());
  REQUIRE(cert.Z.size() == A.size());
  REQUIRE(cert.alpha == alpha);
  REQUIRE_FALSE(cert.reason.empty());
  Mat sum = Mat::Zero(n, n);
  double trace = 0.0, tol = 0.0;
  for (std::size_t i = 0; i < A.size(); ++i) {
    const Mat& Z = cert.Z[i];
    REQUIRE(Z.rows() == n);
    REQUIRE(Z.cols() == n);
    const double zn = norm2(Z);
    CHECK(norm2(Z - Z.transpose()) <= 10 * kEps * zn);
    CHECK(min_eig(Z) >= -1e3 * n * kEps * zn);
    CHECK(norm2(C * Z) <= 1e3 * kappa * n * kEps * (norm2(C) + 1.0) * zn);
    sum += A[i] * Z + Z * A[i].transpose() + 2.0 * alpha * Z;
    trace += Z.trace();
    tol += 1e3 * kappa * n * kEps * (2.0 * norm2(A[i]) + 2.0 * alpha) * zn;
  }
  CHECK(trace > 0.5);  // normalised to Σ tr Z_i = 1
  CHECK(min_eig(sum) >= -tol);
}

/// FJRM A(z) of docs/design.md §1 with Table 3 parameters, full coordinates.
Mat fjrm_A(double z) {
  const double Jm = 0.0059, Jg = 0.0201, Ja = 0.00687, Ka = 0.0202, Dg = 0.0624, Da = 0.00988,
               Fv = 0.000986;
  Mat A = Mat::Zero(6, 6);
  A(0, 3) = A(1, 4) = A(2, 5) = 1.0;
  A.row(3) << -z / Jm, z / Jm, 0, -(Dg + Fv) / Jm, Dg / Jm, 0;
  A.row(4) << z / Jg, -(z + Ka) / Jg, Ka / Jg, Dg / Jg, -(Dg + Da) / Jg, Da / Jg;
  A.row(5) << 0, Ka / Ja, -Ka / Ja, 0, Da / Ja, -Da / Ja;
  return A;
}

std::vector<Mat> fjrm_two_rules() {
  const double k1 = 0.0206, k2 = 0.02, k3 = 0.021;
  const double dmax = 2 * kPi;  // |d| <= 2π on Table 4's box
  return {fjrm_A(k1), fjrm_A(k1 + k2 * dmax + k3 * dmax * dmax)};
}

/// A random multi-rule model with a planted common unobservable subspace of dimension k:
/// in coordinates w = S⁻¹x, Ã_i = [R_i X_i; 0 Q_i], C̃ = [0 C_q], so span(e_1..e_k) is
/// invariant and unobservable; (Q_i, C_q) random, hence observable. S is a random change of
/// basis of moderate condition.
struct Planted {
  std::vector<Mat> A;
  Mat C;
  Mat V;                  ///< orthonormal basis of the planted subspace
  std::vector<Mat> R;     ///< the planted restricted dynamics
  double kappa = 1.0;     ///< κ(S)
};

Planted plant_subspace(std::mt19937& rng, int n, int k, int p, const std::vector<Mat>& R) {
  Planted out;
  out.R = R;
  const Mat S = gaussian(rng, n, n) + 3.0 * Mat::Identity(n, n);
  const Mat Si = S.inverse();
  out.kappa = cond(S);
  for (const Mat& Ri : R) {
    Mat At = gaussian(rng, n, n);
    At.topLeftCorner(k, k) = Ri;
    At.bottomLeftCorner(n - k, k).setZero();
    out.A.push_back(S * At * Si);
  }
  Mat Ct = Mat::Zero(p, n);
  Ct.rightCols(n - k) = gaussian(rng, p, n - k);
  out.C = Ct * Si;
  out.V = orthonormal(S.leftCols(k));
  return out;
}

Mat rotation_block(double sigma, double omega) {
  Mat R(2, 2);
  R << sigma, omega, -omega, sigma;
  return R;
}

}  // namespace

TEST_CASE("DetectabilitySettings: defaults valid, bad values rejected", "[unit][detectability][badinput]") {
  DetectabilitySettings s;
  REQUIRE_NOTHROW(s.validate());
  s.alpha = -1e-3;
  REQUIRE_THROWS_AS(s.validate(), std::invalid_argument);
  REQUIRE_THROWS_WITH(s.validate(), Contains("alpha"));
  s.alpha = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_AS(s.validate(), std::invalid_argument);
  s.alpha = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(s.validate(), std::invalid_argument);
  s = {};
  s.tolerance_factor = 0.0;
  REQUIRE_THROWS_WITH(s.validate(), Contains("tolerance_factor"));
  s.tolerance_factor = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_AS(s.validate(), std::invalid_argument);
}

TEST_CASE("analyze_detectability: inconsistent input names the field", "[unit][detectability][badinput]") {
  const std::vector<std::string> names = {"x1", "x2"};
  const Mat C = Mat::Identity(1, 2);
  REQUIRE_THROWS_WITH(analyze_detectability(std::vector<Mat>{}, C, names, {"y"}), Contains("A"));
  REQUIRE_THROWS_WITH(analyze_detectability({Mat::Zero(3, 3)}, C, names, {"y"}), Contains("A[0]"));
  REQUIRE_THROWS_WITH(analyze_detectability({Mat::Zero(2, 2)}, Mat::Zero(1, 3), names, {"y"}),
                      Contains("C has 3 columns"));
  REQUIRE_THROWS_WITH(analyze_detectability({Mat::Zero(2, 2)}, C, names, {}), Contains("output_names"));
  Mat bad = Mat::Zero(2, 2);
  bad(1, 0) = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_WITH(analyze_detectability({Mat::Zero(2, 2), bad}, C, names, {"y"}), Contains("A[1]"));
  DetectabilitySettings s;
  s.alpha = -1.0;
  REQUIRE_THROWS_WITH(analyze_detectability({Mat::Zero(2, 2)}, C, names, {"y"}, s), Contains("alpha"));
}

TEST_CASE("planted unstable common unobservable subspace is found", "[unit][detectability]") {
  std::mt19937 rng(20240611);
  const int n = 6, k = 2, p = 2;
  std::uniform_real_distribution<double> sig(0.1, 1.0), om(0.5, 2.0);
  std::vector<Mat> R;
  for (int i = 0; i < 4; ++i) R.push_back(rotation_block(sig(rng), om(rng)));
  const Planted pl = plant_subspace(rng, n, k, p, R);
  const TSModel model = make_model(pl.A, pl.C);

  const DetectabilityReport rep = analyze_detectability(model);
  double scale = 0.0;
  for (const Mat& Ai : pl.A) scale = std::max(scale, norm2(Ai));
  // The subspace comes from SVDs of data with rounding n·ε·‖A‖, seen through the change of
  // basis S: its error is O(n·ε·κ(S)). 100 covers the modest gaps of random data (measured:
  // 1.2e-15 against this 1.5e-12).
  const double tol = 100 * n * kEps * pl.kappa;
  INFO("kappa(S) = " << pl.kappa << ", scale = " << scale);

  REQUIRE(rep.common_unobservable_basis.rows() == n);
  REQUIRE(rep.common_unobservable_basis.cols() == k);
  const Mat& V = rep.common_unobservable_basis;
  CHECK(norm2(V.transpose() * V - Mat::Identity(k, k)) <= 10 * kEps);
  CHECK(subspace_distance(V, pl.V) <= tol);

  REQUIRE(rep.restricted_eigenvalues.size() == 4);
  for (int i = 0; i < 4; ++i) {
    const Eigen::VectorXcd expected = Eigen::EigenSolver<Mat>(R[i]).eigenvalues();
    CHECK(spectra_match(rep.restricted_eigenvalues[i], expected, tol * scale));
  }
  REQUIRE(rep.basis_descriptions.size() == k);

  // PBH: each rule has exactly its planted pair σ ± iω, undetectable, eigenvectors in V.
  REQUIRE(rep.modes.size() == 8);
  for (const UnobservableMode& m : rep.modes) {
    CHECK(m.undetectable);
    const Eigen::VectorXcd expected = Eigen::EigenSolver<Mat>(R[static_cast<std::size_t>(m.rule)]).eigenvalues();
    CHECK(std::min(std::abs(m.eigenvalue - expected(0)), std::abs(m.eigenvalue - expected(1))) <=
          tol * scale);
    const Eigen::VectorXcd v = m.eigenvector;
    CHECK(std::abs(v.norm() - 1.0) <= 10 * kEps);
    const Mat& Ai = pl.A[static_cast<std::size_t>(m.rule)];
    CHECK((Ai.cast<std::complex<double>>() * v - m.eigenvalue * v).norm() <= tol * scale);
    CHECK((pl.C.cast<std::complex<double>>() * v).norm() <= tol * scale);
  }

  CHECK_FALSE(rep.detectable);
  REQUIRE(rep.certificate.has_value());
  require_certificate(pl.A, pl.C, *rep.certificate, 0.0, pl.kappa);
}

TEST_CASE("planted stable common subspace: found, detectable, quotient exact", "[unit][detectability]") {
  std::mt19937 rng(77);
  const int n = 6, k = 2, p = 1;
  std::uniform_real_distribution<double> sig(-2.0, -1.0), om(0.5, 2.0);
  std::vector<Mat> R;
  for (int i = 0; i < 4; ++i) R.push_back(rotation_block(sig(rng), om(rng)));
  const Planted pl = plant_subspace(rng, n, k, p, R);
  const TSModel model = make_model(pl.A, pl.C);
  const double tol = 100 * n * kEps * pl.kappa;  // as in the unstable case above
  double scale = 0.0;
  for (const Mat& Ai : pl.A) scale = std::max(scale, norm2(Ai));

  const DetectabilityReport rep = analyze_detectability(model);
  REQUIRE(rep.common_unobservable_basis.cols() == k);
  CHECK(subspace_distance(rep.common_unobservable_basis, pl.V) <= tol);
  CHECK(rep.detectable);
  CHECK_FALSE(rep.certificate.has_value());
  REQUIRE(rep.modes.size() == 8);
  for (const UnobservableMode& m : rep.modes) CHECK_FALSE(m.undetectable);

  // The same model asked for a decay rate beyond the planted modes' is not detectable.
  DetectabilitySettings fast;
  fast.alpha = 2.5;
  const DetectabilityReport rep_fast = analyze_detectability(model, fast);
  CHECK_FALSE(rep_fast.detectable);
  REQUIRE(rep_fast.certificate.has_value());
  require_certificate(pl.A, pl.C, *rep_fast.certificate, 2.5, pl.kappa);

  // Quotient: T has orthonormal rows, ker T = V, and T A_i = A_q,i T exactly (A_i V ⊆ V).
  const Mat& T = rep.quotient_T;
  REQUIRE(T.rows() == n - k);
  REQUIRE(T.cols() == n);
  CHECK(norm2(T * T.transpose() - Mat::Identity(n - k, n - k)) <= 10 * kEps);
  CHECK(norm2(T * rep.common_unobservable_basis) <= 10 * kEps);
  CHECK(norm2(rep.quotient_T_pinv - T.transpose()) <= 10 * kEps);
  const TSModel q = quotient_model(model, rep);
  REQUIRE(q.n() == n - k);
  REQUIRE(q.rules() == 4);
  CHECK(q.states[0] == "q1");
  CHECK(q.outputs == model.outputs);
  for (int i = 0; i < 4; ++i) {
    CHECK(norm2(T * pl.A[i] - q.A[i] * T) <= tol * scale);
    CHECK(norm2(q.B[i] - T * model.B[i]) <= 10 * kEps);
  }
  CHECK(norm2(q.C * T - pl.C) <= tol * (norm2(pl.C) + 1.0));
  // What is left is observable.
  const DetectabilityReport rq = analyze_detectability(q);
  CHECK(rq.common_unobservable_basis.cols() == 0);
  CHECK(rq.modes.empty());
  CHECK(rq.detectable);
}

TEST_CASE("random observable model is not flagged", "[unit][detectability]") {
  std::mt19937 rng(5);
  std::vector<Mat> A;
  for (int i = 0; i < 4; ++i) A.push_back(gaussian(rng, 6, 6));
  const TSModel model = make_model(A, gaussian(rng, 1, 6));
  const DetectabilityReport rep = analyze_detectability(model);
  CHECK(rep.detectable);
  CHECK(rep.modes.empty());
  CHECK(rep.common_unobservable_basis.cols() == 0);
  CHECK(rep.basis_descriptions.empty());
  CHECK_FALSE(rep.certificate.has_value());
  CHECK(rep.tolerance > 0.0);
  CHECK(norm2(rep.quotient_T - Mat::Identity(6, 6)) == 0.0);
  CHECK_THAT(describe_unobservable(rep, model), Contains("observable from y1"));
}

TEST_CASE("one rule with an unobservable mode is flagged by PBH", "[unit][detectability]") {
  std::mt19937 rng(11);
  const int n = 6;
  std::vector<Mat> A;
  for (int i = 0; i < 4; ++i) A.push_back(gaussian(rng, n, n));
  const Mat C = gaussian(rng, 2, n);
  // ker C has dimension 4; plant modes in it by a rank-k correction A + (V R − A V)(VᵀV)⁻¹Vᵀ.
  const Eigen::FullPivLU<Mat> lu(C);
  const Mat K = orthonormal(lu.kernel());
  auto plant = [&](const Mat& Ai, const Mat& Vp, const Mat& Rp) {
    return Mat(Ai + (Vp * Rp - Ai * Vp) * (Vp.transpose() * Vp).inverse() * Vp.transpose());
  };

  SECTION("real unstable mode") {
    const Vec v = K * gaussian(rng, 4, 1);
    A[2] = plant(A[2], v, Mat::Constant(1, 1, 0.5));
    const TSModel model = make_model(A, C);
    const DetectabilityReport rep = analyze_detectability(model);
    CHECK_FALSE(rep.detectable);
    CHECK(rep.common_unobservable_basis.cols() == 0);
    REQUIRE(rep.modes.size() == 1);
    const UnobservableMode& m = rep.modes[0];
    CHECK(m.rule == 2);
    CHECK(m.undetectable);
    CHECK(std::abs(m.eigenvalue - 0.5) <= 1e3 * n * kEps * norm2(A[2]));
    CHECK(std::abs(std::abs(m.eigenvector.dot(v.normalized().cast<std::complex<double>>())) - 1.0) <=
          1e3 * n * kEps * norm2(A[2]));
    REQUIRE(rep.certificate.has_value());
    require_certificate(A, C, *rep.certificate, 0.0);
    CHECK(rep.certificate->Z[0].norm() == 0.0);  // only the offending rule carries Z
    CHECK_THAT(describe_unobservable(rep, model), Contains("rule 3: eigenvalue 0.5"));
  }
  SECTION("complex unstable pair") {
    const Mat Vp = K * gaussian(rng, 4, 2);
    A[1] = plant(A[1], Vp, rotation_block(0.5, 2.0));
    const DetectabilityReport rep = analyze_detectability(make_model(A, C));
    CHECK_FALSE(rep.detectable);
    REQUIRE(rep.modes.size() == 2);
    for (const UnobservableMode& m : rep.modes) {
      CHECK(m.rule == 1);
      CHECK(m.undetectable);
      CHECK(std::abs(m.eigenvalue.real() - 0.5) <= 1e3 * n * kEps * norm2(A[1]));
      CHECK(std::abs(std::abs(m.eigenvalue.imag()) - 2.0) <= 1e3 * n * kEps * norm2(A[1]));
    }
    REQUIRE(rep.certificate.has_value());
    require_certificate(A, C, *rep.certificate, 0.0);
  }
  SECTION("stable mode: reported, detectable unless alpha asks for more") {
    const Vec v = K * gaussian(rng, 4, 1);
    A[0] = plant(A[0], v, Mat::Constant(1, 1, -2.0));
    const TSModel model = make_model(A, C);
    const DetectabilityReport rep = analyze_detectability(model);
    CHECK(rep.detectable);
    REQUIRE(rep.modes.size() == 1);
    CHECK_FALSE(rep.modes[0].undetectable);
    CHECK(std::abs(rep.modes[0].eigenvalue + 2.0) <= 1e3 * n * kEps * norm2(A[0]));
    CHECK_FALSE(rep.certificate.has_value());
    DetectabilitySettings s;
    s.alpha = 2.5;
    const DetectabilityReport rep_a = analyze_detectability(model, s);
    CHECK_FALSE(rep_a.detectable);
    REQUIRE(rep_a.modes.size() == 1);
    CHECK(rep_a.modes[0].undetectable);
    REQUIRE(rep_a.certificate.has_value());
    require_certificate(A, C, *rep_a.certificate, 2.5);
  }
  SECTION("defective unobservable eigenvalue (Jordan block of size 3)") {
    // The eigensolver returns 1 + O(ε^(1/3)) for a 3×3 Jordan block (three values ~4e-6 apart),
    // each with a PBH null vector, and the rule's unobservable subspace returns three more: all
    // one geometric mode, reported once, at the cluster mean (accurate to O(ε‖A‖)).
    const Mat Vp = K * gaussian(rng, 4, 3);
    Mat J = Mat::Identity(3, 3);
    J(0, 1) = J(1, 2) = 1.0;
    A[3] = plant(A[3], Vp, J);
    const DetectabilityReport rep = analyze_detectability(make_model(A, C));
    CHECK_FALSE(rep.detectable);
    REQUIRE(rep.modes.size() == 1);
    const UnobservableMode& m = rep.modes[0];
    CHECK(m.rule == 3);
    CHECK(m.undetectable);
    CHECK(std::abs(m.eigenvalue - 1.0) <= 1e3 * n * kEps * norm2(A[3]));
    REQUIRE(rep.certificate.has_value());
    require_certificate(A, C, *rep.certificate, 0.0);
  }
}

TEST_CASE("per-rule detectable but the average restricted rule is unstable", "[unit][detectability]") {
  // R_1, R_2 each have the (defective) eigenvalue −1, their average [−1 5; 5 −1] has 4: on V the
  // error obeys e_V' = Σ h_i R_i e_V whatever the gains, and no common P exists.
  std::mt19937 rng(3);
  Mat R1(2, 2), R2(2, 2);
  R1 << -1, 10, 0, -1;
  R2 << -1, 0, 10, -1;
  const Planted pl = plant_subspace(rng, 5, 2, 2, {R1, R2});
  const DetectabilityReport rep = analyze_detectability(make_model(pl.A, pl.C));
  REQUIRE(rep.common_unobservable_basis.cols() == 2);
  for (const UnobservableMode& m : rep.modes) CHECK_FALSE(m.undetectable);
  CHECK_FALSE(rep.detectable);
  REQUIRE(rep.certificate.has_value());
  require_certificate(pl.A, pl.C, *rep.certificate, 0.0, pl.kappa);
  for (const Mat& Z : rep.certificate->Z) CHECK(Z.norm() > 0.0);  // common Z in every rule
  CHECK_THAT(describe_unobservable(rep, make_model(pl.A, pl.C)), Contains("average rule"));
}

TEST_CASE("FJRM with y = x4: common offset of the angles", "[unit][detectability][fjrm]") {
  const std::vector<Mat> A = fjrm_two_rules();
  TSModel model;
  model.name = "fjrm-2";
  model.states = {"x1", "x2", "x3", "x4", "x5", "x6"};
  model.inputs = {"u"};
  model.outputs = {"x4"};
  model.A = A;
  model.B = {Vec::Unit(6, 3) / 0.0059, Vec::Unit(6, 3) / 0.0059};
  model.C = Mat::Zero(1, 6);
  model.C(0, 3) = 1.0;

  const DetectabilityReport rep = analyze_detectability(model);
  REQUIRE(rep.common_unobservable_basis.cols() == 1);
  const Vec v = Vec::Constant(3, 1.0 / std::sqrt(3.0));
  Vec expected = Vec::Zero(6);
  expected.head(3) = v;
  double scale = std::max(norm2(A[0]), norm2(A[1]));
  const double tol = 1e3 * 12 * kEps * scale;  // rank tolerance over the gap (≈ 1 here)
  INFO("scale = " << scale << ", tolerance = " << rep.tolerance);
  CHECK((rep.common_unobservable_basis.col(0) - expected).norm() <= tol);  // sign fixed: +
  for (const auto& ev : rep.restricted_eigenvalues) {
    REQUIRE(ev.size() == 1);
    CHECK(std::abs(ev(0)) <= tol);
  }
  REQUIRE(rep.basis_descriptions.size() == 1);
  CHECK(rep.basis_descriptions[0] == "x1 + x2 + x3 move together (common offset)");
  const std::string text = describe_unobservable(rep, model);
  CHECK_THAT(text, Contains("x1 + x2 + x3: common offset, eigenvalue 0 in all 2 rules, unobservable from x4"));

  // PBH: exactly the eigenvalue 0 in each rule, and only it (the twist is observable from x4).
  REQUIRE(rep.modes.size() == 2);
  for (const UnobservableMode& m : rep.modes) {
    CHECK(m.undetectable);
    CHECK(std::abs(m.eigenvalue) <= tol);
    CHECK((m.eigenvector - expected.cast<std::complex<double>>()).norm() <= tol);
  }
  CHECK_FALSE(rep.detectable);
  REQUIRE(rep.certificate.has_value());
  require_certificate(A, model.C, *rep.certificate, 0.0);
  CHECK_THAT(rep.certificate->reason, Contains("x1 + x2 + x3"));

  // The quotient (twist) model is detectable from x4 alone.
  const TSModel q = quotient_model(model, rep);
  REQUIRE(q.n() == 5);
  const DetectabilityReport rq = analyze_detectability(q);
  CHECK(rq.detectable);
  CHECK(rq.modes.empty());
  CHECK(rq.common_unobservable_basis.cols() == 0);

  // A report of another model is refused.
  TSModel other = model;
  other.A[1](0, 0) = 1.0;
  CHECK_THROWS_AS(quotient_model(other, rep), std::invalid_argument);
}

TEST_CASE("FJRM with y = (x1, x4) is detectable", "[unit][detectability][fjrm]") {
  const std::vector<Mat> A = fjrm_two_rules();
  Mat C = Mat::Zero(2, 6);
  C(0, 0) = 1.0;
  C(1, 3) = 1.0;
  const DetectabilityReport rep =
      analyze_detectability(A, C, {"x1", "x2", "x3", "x4", "x5", "x6"}, {"x1", "x4"});
  CHECK(rep.detectable);
  CHECK(rep.modes.empty());
  CHECK(rep.common_unobservable_basis.cols() == 0);
  CHECK_FALSE(rep.certificate.has_value());
}

TEST_CASE("descriptions of a multi-dimensional subspace read in the state names", "[unit][detectability]") {
  // V = span{e1 + e2, e3}: A(e1 + e2) = 0, A e3 = -e3, C(e1 + e2) = C e3 = 0; x1 - x2, x4, x5 are
  // observable. The SVD returns an arbitrary orthonormal basis of V: the descriptions must
  // come out as the two simple combinations anyway.
  const int n = 5;
  Mat A = Mat::Zero(n, n);
  A(0, 0) = -1.0;  // (x1 - x2)' = -(x1 - x2) seen through y1
  A(0, 1) = 1.0;
  A(2, 2) = -1.0;
  A(3, 4) = 1.0;   // x4' = x5, x5' = -x4 - x5, seen through y2
  A(4, 3) = -1.0;
  A(4, 4) = -1.0;
  Mat A2 = A;
  A2(4, 4) = -2.0;
  Mat C = Mat::Zero(2, n);
  C(0, 0) = 1.0;
  C(0, 1) = -1.0;
  C(1, 3) = 1.0;
  Vec u = Vec::Zero(n);
  u(0) = u(1) = 1.0;
  REQUIRE((A * u).isZero(0.0));
  REQUIRE((C * u).isZero(0.0));
  const std::vector<std::string> names = {"x1", "x2", "x3", "x4", "x5"};
  const DetectabilityReport rep = analyze_detectability({A, A2}, C, names, {"y1", "y2"});
  REQUIRE(rep.common_unobservable_basis.cols() == 2);
  REQUIRE(rep.basis_descriptions.size() == 2);
  CHECK(rep.basis_descriptions[0] == "x1 + x2 move together (common offset)");
  CHECK(rep.basis_descriptions[1] == "x3 alone");
  CHECK_FALSE(rep.detectable);  // the eigenvalue 0 of x1 + x2
  for (const auto& ev : rep.restricted_eigenvalues) {
    REQUIRE(ev.size() == 2);
    const Eigen::VectorXcd expected = (Eigen::VectorXcd(2) << 0.0, -1.0).finished();
    CHECK(spectra_match(ev, expected, 1e3 * 10 * kEps * 3.0));
  }
}

TEST_CASE("make_fjrm_model (paper16, y = x4): common offset in all 16 rules", "[unit][detectability][fjrm]") {
  const TSModel model = make_fjrm_model(FjrmOptions{});
  REQUIRE(model.rules() == 16);
  const DetectabilityReport rep = analyze_detectability(model);
  REQUIRE(rep.common_unobservable_basis.cols() == 1);
  Vec expected = Vec::Zero(6);
  expected.head(3).setConstant(1.0 / std::sqrt(3.0));
  const double tol = 1e3 * 12 * kEps * rep.data_scale;  // rank tolerance over a gap of order 1
  CHECK((rep.common_unobservable_basis.col(0) - expected).norm() <= tol);
  // The other helper's twist map has the same kernel.
  CHECK(norm2(fjrm_twist_matrix() * rep.common_unobservable_basis) <= tol);
  REQUIRE(rep.restricted_eigenvalues.size() == 16);
  for (const auto& ev : rep.restricted_eigenvalues) CHECK(std::abs(ev(0)) <= tol);
  CHECK(rep.basis_descriptions.at(0) == "x1 + x2 + x3 move together (common offset)");
  CHECK_THAT(describe_unobservable(rep, model),
             Contains("x1 + x2 + x3: common offset, eigenvalue 0 in all 16 rules, unobservable from x4"));
  REQUIRE(rep.modes.size() == 16);  // the eigenvalue 0 of each rule, nothing else
  for (const UnobservableMode& m : rep.modes) {
    CHECK(m.undetectable);
    CHECK(std::abs(m.eigenvalue) <= tol);
  }
  CHECK_FALSE(rep.detectable);
  REQUIRE(rep.certificate.has_value());
  require_certificate(model.A, model.C, *rep.certificate, 0.0);

  // The DMVT Jacobian vertices share the defect; a report made from them is described with
  // the model's names.
  REQUIRE_FALSE(model.jacobian_vertices.empty());
  const DetectabilityReport rj =
      analyze_detectability(model.jacobian_vertices, model.C, model.states, model.outputs);
  CHECK_FALSE(rj.detectable);
  REQUIRE(rj.common_unobservable_basis.cols() == 1);
  REQUIRE(rj.certificate.has_value());
  require_certificate(model.jacobian_vertices, model.C, *rj.certificate, 0.0);
  CHECK_THAT(describe_unobservable(rj, model), Contains("x1 + x2 + x3: common offset"));

  // Quotient of the 16-rule model, and the twist model built by the plant, are detectable.
  const DetectabilityReport rq = analyze_detectability(quotient_model(model, rep));
  CHECK(rq.detectable);
  CHECK(rq.modes.empty());
  FjrmOptions twist;
  twist.coordinates = FjrmCoordinates::Twist;
  const DetectabilityReport rt = analyze_detectability(make_fjrm_model(twist));
  CHECK(rt.detectable);
  CHECK(rt.modes.empty());
  CHECK(rt.common_unobservable_basis.cols() == 0);
}

TEST_CASE("make_fjrm_model with an encoder on the motor angle is detectable", "[unit][detectability][fjrm]") {
  for (FjrmPremises pr : {FjrmPremises::Paper16, FjrmPremises::Z2}) {
    FjrmOptions o;
    o.premises = pr;
    o.measured = {"x1", "x4"};
    const DetectabilityReport rep = analyze_detectability(make_fjrm_model(o));
    CHECK(rep.detectable);
    CHECK(rep.modes.empty());
    CHECK(rep.common_unobservable_basis.cols() == 0);
    CHECK_FALSE(rep.certificate.has_value());
  }
}
