// Rump's Cholesky test (docs/design.md §6.1): the proof that a symmetric matrix, known up to a
// bounded error (tracked.hpp), is positive definite.
#include "tracked.hpp"
#include "tsobs/model/format.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tsobs::verify {

namespace detail {

// ---------------------------------------------------------------------------------------------
// Rump's test.
//
// Let S be symmetric n × n (floating-point entries), c >= 0, S̃ = fl(S − cI) (only the diagonal
// changes: s̃_ii = (s_ii − c)(1 + δ_i), |δ_i| <= u), and suppose the floating-point Cholesky of S̃
// runs to completion with positive pivots, giving a nonsingular upper triangular R̃. Then
//   (a) S̃ + ΔS = R̃ᵀR̃ ≻ 0 with |ΔS| <= γ_{n+1} |R̃ᵀ||R̃|  (Demmel 1989; Higham 2002, Thm 10.3).
//   (b) (|R̃ᵀ||R̃|)_ij <= ρ_i ρ_j with ρ_i = ‖R̃(:, i)‖ (Cauchy–Schwarz), and
//       ρ_i² = (R̃ᵀR̃)_ii = s̃_ii + ΔS_ii <= s̃_ii + γ_{n+1} ρ_i², so ρ_i² <= s̃_ii / (1 − γ_{n+1}).
//   (c) ‖ΔS‖₂ <= ‖ |ΔS| ‖₂ <= γ_{n+1} ‖ρρᵀ‖₂ = γ_{n+1} Σρ_i² <= γ_{n+1}/(1 − γ_{n+1}) · tr(S̃),
//       and tr(S̃) <= (1 + u) tr(S) because 0 < s̃_ii <= (s_ii − c)(1 + u) <= s_ii(1 + u).
//   (d) λ_min(S̃) > −‖ΔS‖₂ by (a); S = S̃ + cI − D with |D_ii| = |s̃_ii − (s_ii − c)| <= u·max_i s_ii,
//       hence λ_min(S) > c − γ_{n+1}/(1 − γ_{n+1})·(1 + u)·tr(S) − u·max_i s_ii.
// This is Rump's Theorem (BIT 2006): c >= γ_{n+1}/(1 − γ_{n+1})·tr(S) plus small terms proves S ≻ 0.
// Underflow breaks (a); Rump adds an absolute term of the form 4(n+1)(2(n+2) + max s_ii)·η,
// which we add as well (it is ~1e-320, irrelevant unless the data are tiny).
// If the exact matrix of interest is S_true with ‖S_true − S‖₂ <= extra, λ_min(S_true) >=
// λ_min(S) − extra, so the shift is enlarged by `extra`.
// The trace is summed in floating point: tr(S) <= fl(tr S)/(1 − γ_n) for a positive diagonal.
// ---------------------------------------------------------------------------------------------
double rump_shift(const Mat& S, double extra) {
  const int n = static_cast<int>(S.rows());
  double tr = 0.0, dmax = 0.0;
  for (int i = 0; i < n; ++i) {
    tr += S(i, i);
    dmax = std::max(dmax, S(i, i));
  }
  tr /= (1.0 - gamma_k(n));
  const double g = gamma_k(n + 1);
  const double c = g / (1.0 - g) * (1.0 + kU) * tr + kU * dmax +
                   4.0 * (n + 1) * (2.0 * (n + 2) + dmax) * kEta + extra;
  return c * kBoundSafety;
}

}  // namespace detail

namespace {

/// Floating-point Cholesky (right-looking, no pivoting). True when every pivot is positive
/// and finite, i.e. the factorisation ran to completion.
bool cholesky_completes(Mat S) {
  const Eigen::Index n = S.rows();
  for (Eigen::Index k = 0; k < n; ++k) {
    const double pivot = S(k, k);
    if (!(pivot > 0.0) || !std::isfinite(pivot)) return false;
    const double rkk = std::sqrt(pivot);
    for (Eigen::Index j = k + 1; j < n; ++j) S(k, j) /= rkk;
    for (Eigen::Index i = k + 1; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) S(i, j) -= S(k, i) * S(k, j);
  }
  return true;
}

}  // namespace

double prove_positive_definite(const Mat& S, double extra_error_bound) {
  if (S.rows() != S.cols() || S.rows() == 0)
    throw std::invalid_argument("prove_positive_definite: S must be square and non-empty, got " +
                                std::to_string(S.rows()) + "x" + std::to_string(S.cols()));
  if (!std::isfinite(extra_error_bound) || extra_error_bound < 0.0)
    throw std::invalid_argument("prove_positive_definite: extra_error_bound must be finite and >= 0, got " +
                                fmt(extra_error_bound, 3));
  if (!S.allFinite()) return -1.0;
  // Exact symmetry is required: the theorem is about a symmetric S (and Cholesky reads one triangle).
  if (S != S.transpose()) return -1.0;
  for (Eigen::Index i = 0; i < S.rows(); ++i)
    if (!(S(i, i) > 0.0)) return -1.0;  // a PD matrix has a positive diagonal
  const double c = detail::rump_shift(S, extra_error_bound);
  if (!std::isfinite(c)) return -1.0;
  Mat shifted = S;
  for (Eigen::Index i = 0; i < S.rows(); ++i) shifted(i, i) -= c;  // fl(S − cI)
  return cholesky_completes(shifted) ? c : -1.0;
}

namespace detail {

BlockCheck check_negative_definite(const std::string& name, const Tracked& m) {
  BlockCheck bc;
  bc.name = name;
  const Mat& M = m.v;
  if (!M.allFinite() || !m.r.allFinite()) {
    bc.lambda_max = std::numeric_limits<double>::quiet_NaN();
    bc.proof_bound = std::numeric_limits<double>::infinity();
    return bc;
  }
  bc.lambda_max = Eigen::SelfAdjointEigenSolver<Mat>(M, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
  const double construction = m.r.norm() * kBoundSafety;  // ‖E‖₂ <= ‖R‖_F
  const Mat negM = -M;
  const double c = prove_positive_definite(negM, construction);
  bc.proved = c >= 0.0;
  bool diag_positive = true;
  for (Eigen::Index k = 0; k < negM.rows(); ++k) diag_positive = diag_positive && negM(k, k) > 0.0;
  bc.proof_bound = bc.proved ? c : (diag_positive ? rump_shift(negM, construction) : construction);
  return bc;
}

}  // namespace detail

}  // namespace tsobs::verify
