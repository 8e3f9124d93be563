// Re-checking dual certificates (lmi_certificate.hpp). Everything is rebuilt from the model data
// and the certificate's matrices, with an a-priori bound of every rounding error (tracked.hpp).

#include "tsobs/verify/lmi_certificate.hpp"

#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"  // model_fingerprint
#include "tsobs/verify/certify.hpp"     // prove_positive_definite

#include "tracked.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tsobs::verify {
namespace {

using namespace detail;
constexpr double kInf = std::numeric_limits<double>::infinity();

/// A few floating-point operations on numbers that are themselves bounds: relative error below
/// 8u each, so a bound enlarged (lowered) by 16u·|terms| stays a true upper (lower) bound.
constexpr double kSumSafety = 16.0 * kU;

/// Σ_k Z_kk and a bound of its error against the exact trace of the exact matrix.
Scalar trace_of(const Tracked& t) {
  double v = 0.0, e = 0.0, a = 0.0;
  for (Eigen::Index k = 0; k < t.v.rows(); ++k) {
    v += t.v(k, k);
    a += std::abs(t.v(k, k));
    e += t.r(k, k);
  }
  return {v, (e + gamma_k(static_cast<int>(t.v.rows())) * a) * kBoundSafety};
}

/// An upper bound of ‖exact‖_F.
double frobenius_upper(const Tracked& t) { return (t.v.norm() + t.r.norm()) * kBoundSafety; }

/// The smallest σ >= 0 (tried on a short ladder) with S_exact + σI ⪰ 0 proved, where S is known
/// as S.v with entrywise error S.r; +inf when none is found. σ = 0 only for S proved ≻ 0 or
/// S exactly zero.
double proved_shift(const Tracked& S) {
  if (S.v.isZero(0.0) && S.r.isZero(0.0)) return 0.0;
  const Eigen::Index n = S.v.rows();
  const double err = frobenius_upper(Tracked{Mat::Zero(n, n), S.r});
  const double lmin = Eigen::SelfAdjointEigenSolver<Mat>(S.v, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
  if (!std::isfinite(lmin)) return kInf;
  auto works = [&](double sigma) {
    Mat T = S.v;
    T.diagonal().array() += sigma;
    // fl(S_kk + σ) is within u·|S_kk + σ| of the exact sum: added to the distance bound.
    const double add_err = kU * (S.v.diagonal().cwiseAbs().array() + sigma).matrix().norm();
    return prove_positive_definite(T, (err + add_err) * kBoundSafety) >= 0.0;
  };
  if (lmin > 0.0 && works(0.0)) return 0.0;
  // Start above the computed deficit by the error bound and Rump's shift scale, then widen.
  const double scale = std::max(err, (n + 2) * kU * S.v.diagonal().cwiseAbs().sum()) + kEta;
  double sigma = std::max(0.0, -lmin) + 2.0 * scale;
  for (int attempt = 0; attempt < 40; ++attempt, sigma = sigma * 2.0 + scale)
    if (works(sigma)) return sigma;
  return kInf;
}

/// The negative part of S, proved: a matrix M with M ⪰ 0 and S_exact + M ⪰ 0 both proved, and an
/// upper bound of tr M (+inf when none is found; 0 for S proved ⪰ 0). For I ⪯ P ⪯ κ_P I,
///   ⟨P, S⟩ = ⟨P, S + M⟩ − ⟨P, M⟩ ≥ tr(S + M) − κ_P tr M = tr S − (κ_P − 1) tr M,
/// and the smallest tr M is the sum of S's negative eigenvalues' magnitudes (the exact minimum
/// of ⟨P, S⟩ on the set), where M = σI (proved_shift) pays n times the most negative one.
/// M = Q₋|Λ₋|Q₋ᵀ + τI from S.v's eigenvectors, τ on the ladder of proved_shift (it covers S's
/// error, the eigensolver's and the rounding of forming M; every claim is re-proved by Rump's
/// test, nothing is taken from the eigensolver on trust). Falls back to σI when that is smaller.
double proved_negative_part(const Tracked& S) {
  const Eigen::Index n = S.v.rows();
  const double shift = proved_shift(S);
  if (shift == 0.0) return 0.0;
  const double by_shift = std::isfinite(shift) ? static_cast<double>(n) * shift * (1.0 + kSumSafety) : kInf;
  Eigen::SelfAdjointEigenSolver<Mat> es(S.v);
  if (es.info() != Eigen::Success) return by_shift;
  const Mat& Q = es.eigenvectors();
  const Eigen::VectorXd neg = (-es.eigenvalues()).cwiseMax(0.0);
  const Mat N = Q * neg.asDiagonal() * Q.transpose();
  const double err = frobenius_upper(Tracked{Mat::Zero(n, n), S.r});
  const double scale = std::max(err, (n + 2) * kU * S.v.diagonal().cwiseAbs().sum()) + kEta;
  double tau = 2.0 * scale;
  for (int attempt = 0; attempt < 40; ++attempt, tau = tau * 2.0 + scale) {
    Mat M = 0.5 * (N + N.transpose());  // the stored M is exactly symmetric
    M.diagonal().array() += tau;
    double trM = 0.0, absM = 0.0;
    for (Eigen::Index k = 0; k < n; ++k) {
      trM += M(k, k);
      absM += std::abs(M(k, k));
    }
    const double tr_upper = (trM + gamma_k(static_cast<int>(n)) * absM) * kBoundSafety;
    if (!(tr_upper < by_shift)) break;  // no better than σI from here on
    if (!(prove_positive_definite(M) >= 0.0)) continue;
    // fl(S.v + M) is within u·|S.v + M| entrywise of the exact sum: added to S's error.
    const Mat T = S.v + M;
    const double add_err = kU * T.cwiseAbs().norm();
    if (prove_positive_definite(T, (err + add_err) * kBoundSafety) >= 0.0) return tr_upper;
  }
  return by_shift;
}

/// The pieces of the Lagrangian L = c0 + ⟨P, S⟩ + Σ_g ⟨W_g, R_g⟩ + g·θ of a certificate.
struct Adjoint {
  Tracked S;
  std::vector<Tracked> R;        ///< per gain
  std::vector<bool> R_exact_zero;  ///< every product of R_g has a zero factor, no Y12: R_g = 0 exactly
  Scalar c0{0.0, 0.0};
  Scalar g{0.0, 0.0};
  bool g_nonnegative = false;    ///< g >= 0 by structure (structured: tr(E Z11 Eᵀ), Z11 ⪰ 0)
  Scalar trace{0.0, 0.0};        ///< Σ tr Z_i over the rule blocks
};

Scalar add(Scalar a, Scalar b, double sign = 1.0) {
  const double v = a.value + sign * b.value;
  return {v, a.err + b.err + kU * (std::abs(a.value) + std::abs(b.value))};
}
Scalar times(double s, Scalar a) { return {s * a.value, std::abs(s) * a.err + kU * std::abs(s * a.value) + kEta}; }

/// Every product Z(a, l)·C(j, l) of Z Cᵀ has a zero factor: the exact product is zero.
bool product_exactly_zero(const Mat& Z11, const Mat& C) {
  for (Eigen::Index a = 0; a < Z11.rows(); ++a)
    for (Eigen::Index j = 0; j < C.rows(); ++j)
      for (Eigen::Index l = 0; l < Z11.cols(); ++l)
        if (Z11(a, l) != 0.0 && C(j, l) != 0.0) return false;
  return true;
}

/// The adjoint of the condition's blocks at the certificate's Z (and the bound multipliers when
/// `with_bounds`; the normalisation's multiplier always).
Adjoint adjoint(const TSModel& model, const LmiCertificate& c, const ConditionInfo& info, bool with_bounds) {
  const int n = model.n(), p = model.p();
  const std::vector<Mat>& sys = info.on_jacobian_vertices ? model.jacobian_vertices : model.A;
  const int gains = info.common_gain ? 1 : static_cast<int>(sys.size());
  Adjoint a;
  a.S = exact(Mat::Zero(n, n));
  a.R.assign(gains, exact(Mat::Zero(n, p)));
  a.R_exact_zero.assign(gains, true);
  const Tracked Ct = exact(model.C.transpose());
  const bool theta_free = info.has_beta && !c.beta;
  // γ = 1/β² and β², as in certify.cpp: one and two correctly rounded operations.
  const double beta = c.beta.value_or(0.0);
  const Scalar beta2{beta * beta, 2.0 * kU * beta * beta + kEta};
  const double gam = beta > 0.0 ? 1.0 / (beta * beta) : kInf;
  const Scalar gamma{gam, 3.0 * kU * gam + kEta};
  for (std::size_t i = 0; i < sys.size(); ++i) {
    const Mat& Z = c.Z[i];
    const int g = info.common_gain ? 0 : static_cast<int>(i);
    const Tracked Z11 = exact(Z.topLeftCorner(n, n));
    const Tracked A = exact(sys[i]);
    // ⟨P, A Z11 + Z11 Aᵀ + 2α Z11⟩ from He(P A) + 2αP.
    a.S = add(a.S, add(add(mul(A, Z11), mul(Z11, transpose(A))), scale({2.0 * c.alpha, 0.0}, Z11)));
    // −2⟨W, Z11 Cᵀ⟩ from −He(W C).
    a.R[g] = add(a.R[g], scale({-2.0, 0.0}, mul(Z11, Ct)));
    a.R_exact_zero[g] = a.R_exact_zero[g] && product_exactly_zero(Z11.v, model.C);
    a.trace = add(a.trace, trace_of(exact(Z)));
    const int m = static_cast<int>(Z.rows()) - n;
    if (m == 0) continue;
    const Tracked Z12 = exact(Z.topRightCorner(n, m));
    const Scalar trZ22 = trace_of(exact(Z.bottomRightCorner(m, m)));
    if (info.id == Condition::Lipschitz) {  // [· + I, P; P, −γI]
      a.S = add(a.S, add(Z12, transpose(Z12)));
      a.c0 = add(a.c0, trace_of(Z11));
      if (theta_free)
        a.g = add(a.g, trZ22, -1.0);
      else
        a.c0 = add(a.c0, Scalar{gamma.value * trZ22.value,
                                gamma.err * std::abs(trZ22.value) + gamma.value * trZ22.err +
                                    gamma.err * trZ22.err + kU * std::abs(gamma.value * trZ22.value)},
                   -1.0);
    } else if (info.id == Condition::Structured) {  // [· + β²EᵀE, P H; HᵀP, −I]
      const Tracked H = exact(model.mismatch->H), E = exact(model.mismatch->E);
      a.S = add(a.S, add(mul(H, transpose(Z12)), mul(Z12, transpose(H))));
      const Scalar tEZE = trace_of(mul(mul(E, Z11), transpose(E)));
      a.c0 = add(a.c0, trZ22, -1.0);
      if (theta_free) {
        a.g = add(a.g, tEZE);
        a.g_nonnegative = true;
      } else {
        a.c0 = add(a.c0, Scalar{beta2.value * tEZE.value, beta2.err * std::abs(tEZE.value) + beta2.value * tEZE.err +
                                                              beta2.err * tEZE.err +
                                                              kU * std::abs(beta2.value * tEZE.value)});
      }
    }
  }
  // The normalisation's multiplier (I − P ⪯ 0, or −P ⪯ 0 with tr P = n) is not used: set_terms
  // minimises ⟨P, S⟩ over the normalised set itself, which is never below what the multiplier
  // gives (⟨P, S⟩ >= ⟨P, S − Y⟩ + tr Y for P ⪰ I, Y ⪰ 0), and is much above it when S − Y has a
  // negative eigenvalue that Y covers.
  if (with_bounds && c.Z_bound_p.size() > 0) {  // P − κ_P I ⪯ 0: ⟨P, Y⟩ − κ_P tr Y
    const Tracked Y = exact(c.Z_bound_p);
    a.S = add(a.S, Y);
    a.c0 = add(a.c0, times(*c.bound_p, trace_of(Y)), -1.0);
  }
  if (with_bounds)
    for (std::size_t g = 0; g < c.Z_bound_w.size(); ++g) {  // −[κI, W; Wᵀ, κI] ⪯ 0: −2⟨W, Y12⟩ − κ(tr Y11 + tr Y22)
      const Mat& Y = c.Z_bound_w[g];
      const Tracked Y12 = exact(Y.topRightCorner(n, p));
      a.R[g] = add(a.R[g], scale({-2.0, 0.0}, Y12));
      a.R_exact_zero[g] = a.R_exact_zero[g] && Y12.v.isZero(0.0);
      a.c0 = add(a.c0, times(*c.bound_w, add(trace_of(exact(Y.topLeftCorner(n, n))),
                                             trace_of(exact(Y.bottomRightCorner(p, p))))),
                 -1.0);
    }
  return a;
}

/// The terms of ℓ that depend on the design set: ⟨P, S⟩ and ⟨W, R⟩, as a + K·b for the common
/// bound K (κ_P = κ_W = K), or evaluated at the certificate's κ's.
struct SetTerms {
  bool ok = true;
  std::string why;
  double sigma = 0.0;
  double p_const = 0.0;  ///< lower bound of ⟨P, S⟩ = p_const − (κ_P − 1)·p_slope (P ⪰ I) or p_const
  double p_slope = 0.0;
  double w_slope = 0.0;  ///< ⟨W, R⟩ >= −κ_W·w_slope
};

SetTerms set_terms(const Adjoint& a, const LmiCertificate& c, int n, int p) {
  SetTerms t;
  if (c.trace_normalisation) {
    // tr P = n, P ⪰ 0: ⟨P, S⟩ = ⟨P, S − νI⟩ + nν >= n(ν − σ) for S − νI + σI ⪰ 0.
    const double nu = Eigen::SelfAdjointEigenSolver<Mat>(a.S.v, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
    Tracked shifted = a.S;
    shifted.v.diagonal().array() -= nu;
    shifted.r.diagonal().array() += kU * (a.S.v.diagonal().cwiseAbs().array() + std::abs(nu));
    t.sigma = proved_shift(shifted);
    t.p_const = n * (nu - t.sigma);
    t.p_const -= kSumSafety * n * (std::abs(nu) + t.sigma);
  } else {
    // I ⪯ P ⪯ κ_P I: ⟨P, S⟩ = ⟨P, S + M⟩ − ⟨P, M⟩ >= (tr S + tr M) − κ_P tr M
    // (proved_negative_part).
    t.p_slope = proved_negative_part(a.S);
    t.sigma = t.p_slope / n;
    const Scalar trS = trace_of(a.S);
    t.p_const = trS.value - trS.err;
  }
  if (!std::isfinite(t.sigma)) {
    t.ok = false;
    t.why = "no correction makes the P-coefficient provably positive semidefinite";
  }
  const double rank = std::sqrt(static_cast<double>(std::min(n, p)));
  for (std::size_t g = 0; g < a.R.size(); ++g)
    if (!a.R_exact_zero[g]) t.w_slope += rank * frobenius_upper(a.R[g]);
  return t;
}

/// ℓ at bounds κ_P, κ_W (NaN: none): −inf when a needed bound is absent.
double ell_at(const Adjoint& a, const SetTerms& t, double kp, double kw) {
  double ell = a.c0.value - a.c0.err + t.p_const;
  double mag = std::abs(a.c0.value) + std::abs(t.p_const);
  if (t.p_slope > 0.0) {
    if (std::isnan(kp)) return -kInf;
    ell -= (kp - 1.0) * t.p_slope;
    mag += kp * t.p_slope;
  }
  if (t.w_slope > 0.0) {
    if (std::isnan(kw)) return -kInf;
    ell -= kw * t.w_slope;
    mag += kw * t.w_slope;
  }
  return ell - kSumSafety * mag;
}

const ConditionInfo& checked_info(const TSModel& model, const LmiCertificate& c) {
  model.validate();
  if (!c.model_fingerprint.empty() && c.model_fingerprint != model_fingerprint(model))
    throw CertificateFileError("model_fingerprint: the certificate was made for model " + c.model_fingerprint + " ('" +
                               c.model_name + "'), this model is " + model_fingerprint(model) + " ('" + model.name + "')");
  const ConditionInfo& info = condition_info(parse_condition(c.condition));
  if (info.on_jacobian_vertices && model.jacobian_vertices.empty())
    throw CertificateFileError(std::string("condition: ") + info.name + " needs the model's Jacobian vertices");
  if (info.needs_mismatch && !model.mismatch)
    throw CertificateFileError(std::string("condition: ") + info.name + " needs the model's mismatch H, E");
  if (info.id == Condition::Lipschitz && c.beta && !(*c.beta > 0.0))
    throw CertificateFileError("beta: lipschitz needs beta > 0 (gamma = 1/beta^2)");
  const int blocks = static_cast<int>(info.on_jacobian_vertices ? model.jacobian_vertices.size() : model.A.size());
  const int size = info.id == Condition::Lipschitz    ? 2 * model.n()
                   : info.id == Condition::Structured ? model.n() + static_cast<int>(model.mismatch->H.cols())
                                                      : model.n();
  c.validate(model.n(), model.p(), blocks, size);
  return info;
}

std::string set_words(const ConditionInfo& info, bool trace, double kp, double kw) {
  const std::string p = trace ? "every P >= 0 with tr P = n" : (info.has_beta ? "every P >= I" : "every P > 0 (scaled to P >= I)");
  std::string s = p;
  if (!std::isnan(kp)) s += (trace ? " and P <= " : ", P <= ") + fmt(kp, 6) + " I";
  s += " and every gain G_i";
  if (!std::isnan(kw)) s += " with ||W_i|| = ||P G_i|| <= " + fmt(kw, 6);
  return s;
}

}  // namespace

namespace {
/// The indices of Z's rows that are not exactly zero.
std::vector<Eigen::Index> nonzero_rows(const Mat& Z) {
  std::vector<Eigen::Index> keep;
  for (Eigen::Index k = 0; k < Z.rows(); ++k)
    if (!Z.row(k).isZero(0.0)) keep.push_back(k);
  return keep;
}
Mat principal(const Mat& Z, const std::vector<Eigen::Index>& keep) {
  Mat sub(keep.size(), keep.size());
  for (std::size_t a = 0; a < keep.size(); ++a)
    for (std::size_t b = 0; b < keep.size(); ++b) sub(a, b) = Z(keep[a], keep[b]);
  return sub;
}
}  // namespace

bool proved_psd(const Mat& Z) {
  const std::vector<Eigen::Index> keep = nonzero_rows(Z);
  return keep.empty() || prove_positive_definite(principal(Z, keep)) >= 0.0;
}

Mat provable_psd(const Mat& Z) {
  if (proved_psd(Z)) return Z;
  const std::vector<Eigen::Index> keep = nonzero_rows(Z);
  const Mat sub = principal(Z, keep);
  const double lmin = Eigen::SelfAdjointEigenSolver<Mat>(sub, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
  // Rump's shift is about (size + 2)·u·tr|Z|: start a little above what is missing.
  const double scale = (static_cast<double>(sub.rows()) + 2.0) * kU * sub.diagonal().cwiseAbs().sum() + kEta;
  double delta = std::max(0.0, -lmin) + 2.0 * scale;
  Mat out = Z;
  for (int attempt = 0; attempt < 60; ++attempt, delta *= 2.0) {
    out = Z;
    for (Eigen::Index k : keep) out(k, k) += delta;
    if (proved_psd(out)) return out;
  }
  return out;
}

LagrangianBound lagrangian_bound(const TSModel& model, const LmiCertificate& c) {
  const ConditionInfo& info = checked_info(model, c);
  LagrangianBound b;
  for (std::size_t i = 0; i < c.Z.size(); ++i)
    if (!proved_psd(c.Z[i])) {
      b.message = "Z[" + std::to_string(i) + "] is not proved positive semidefinite";
      return b;
    }
  for (const Mat* Y : {&c.Z_normalisation, &c.Z_bound_p})
    if (Y->size() > 0 && !proved_psd(*Y)) {
      b.message = "a bound multiplier is not proved positive semidefinite";
      return b;
    }
  for (const Mat& Y : c.Z_bound_w)
    if (!proved_psd(Y)) {
      b.message = "a gain-bound multiplier is not proved positive semidefinite";
      return b;
    }
  const Adjoint a = adjoint(model, c, info, true);
  const SetTerms t = set_terms(a, c, model.n(), model.p());
  b.sigma = t.sigma;
  b.residual_w = t.w_slope;
  b.trace_lo = a.trace.value - a.trace.err;
  b.trace_hi = a.trace.value + a.trace.err;
  b.g_lo = a.g_nonnegative ? std::max(0.0, a.g.value - a.g.err) : a.g.value - a.g.err;
  b.g_hi = a.g.value + a.g.err;
  if (!t.ok) {
    b.message = t.why;
    return b;
  }
  const double kp = c.bound_p.value_or(std::nan("")), kw = c.bound_w.value_or(std::nan(""));
  b.uses_bound_p = t.p_slope > 0.0 || c.Z_bound_p.size() > 0;
  b.uses_bound_w = t.w_slope > 0.0 || !c.Z_bound_w.empty();
  b.ell = ell_at(a, t, kp, kw);
  b.valid = true;  // ℓ = −inf is a valid (empty) bound: the design set lacks a bound it needs
  if (!(b.ell > -kInf)) {
    b.message = std::string("the bound needs ") + (t.p_slope > 0.0 && std::isnan(kp) ? "P <= K I" : "||W_i|| <= K") +
                ", which the certificate's design set does not have";
    return b;
  }
  b.message = "Lagrangian bound " + fmt(b.ell, 10) + " (P-coefficient deficit " + fmt(t.sigma, 3) + ", gain residual " +
              fmt(t.w_slope, 3) + ")";
  return b;
}

InfeasibilityProof prove_infeasible(const TSModel& model, const LmiCertificate& c) {
  const ConditionInfo& info = checked_info(model, c);
  InfeasibilityProof out;
  const LagrangianBound b = lagrangian_bound(model, c);
  if (!b.valid) {
    out.message = "not a certificate: " + b.message;
    return out;
  }
  // θ free: L >= ℓ + g θ for every θ >= 0 needs g >= 0.
  if (info.has_beta && !c.beta && !(b.g_lo >= 0.0)) {
    out.message = "not a certificate: the free scalar's coefficient may be negative (" + fmt(b.g_lo, 3) + ")";
    return out;
  }
  if (!(b.trace_lo > 0.0)) {
    out.message = "not a certificate: the rule-block multipliers are zero";
    return out;
  }
  auto margin = [&](double ell) { return ell >= 0.0 ? ell / b.trace_hi * (1.0 - 4.0 * kU) : ell / b.trace_lo * (1.0 + 4.0 * kU); };
  // 1. On the certificate's own design set (the run's bounds, their multipliers used).
  out.margin_lower = margin(b.ell);
  const bool own_proved = out.margin_lower > 0.0;
  out.excludes_margin_epsilon = out.margin_lower > -c.epsilon;
  out.bound_p = b.uses_bound_p ? c.bound_p.value_or(std::nan("")) : std::nan("");
  out.bound_w = b.uses_bound_w ? c.bound_w.value_or(std::nan("")) : std::nan("");
  // 2. The bound multipliers dropped: ℓ(K) = (A + p_slope) − K (p_slope + w_slope) for the common
  //    bound κ_P = κ_W = K, positive for every K < K_max (every K when both slopes vanish).
  const Adjoint a = adjoint(model, c, info, false);
  const SetTerms t = set_terms(a, c, model.n(), model.p());
  if (t.ok) {
    const double A = ell_at(a, SetTerms{true, "", t.sigma, t.p_const, 0.0, 0.0}, std::nan(""), std::nan(""));
    const double slope = (t.p_slope + t.w_slope) * (1.0 + kSumSafety);
    if (A > 0.0) out.bound_k_max = slope > 0.0 ? (A + t.p_slope) / slope * (1.0 - kSumSafety) : kInf;
    if (out.bound_k_max == kInf) {
      out.all_designs = true;
      out.margin_lower = std::max(out.margin_lower, margin(A));
      out.bound_p = out.bound_w = std::nan("");
    } else if (!(out.margin_lower > 0.0) && out.bound_k_max > 2.0) {
      // The run's bounds do not prove it (or there are none): a common K does, up to K_max;
      // stated at K = K_max / 2, where the margin bound is half its value at K = 0.
      const double k = 0.5 * out.bound_k_max;
      out.margin_lower = margin(ell_at(a, t, k, k));
      out.bound_p = out.bound_w = k;
    }
  }
  out.proved = out.margin_lower > 0.0;
  // On the own set: step 1 proved it (step 2's smaller K is used only when it did not), or no
  // bound is needed at all (a superset).
  out.covers_own_set = own_proved || (out.proved && out.all_designs);
  out.excludes_margin_epsilon = out.excludes_margin_epsilon || out.proved;
  out.covers = set_words(info, c.trace_normalisation, out.bound_p, out.bound_w);
  if (out.proved) {
    out.message = std::string("no design exists for ") + out.covers + ": every such design has a " +
                  (info.on_jacobian_vertices ? "vertex" : "rule") + " block with lambda_max >= " +
                  fmt(out.margin_lower, 3) + (out.all_designs ? "" : " (within those bounds)");
    if (!out.all_designs && std::isfinite(out.bound_k_max) && out.bound_k_max > 1.0)
      out.message += "; the same holds for P <= K I, ||W_i|| <= K up to K = " + fmt(out.bound_k_max, 3);
  } else {
    out.message = "the certificate's bound does not exclude every design (margin bound " + fmt(out.margin_lower, 3) + ")";
  }
  return out;
}

ObjectiveBound bound_objective(const TSModel& model, const LmiCertificate& c) {
  const ConditionInfo& info = checked_info(model, c);
  ObjectiveBound out;
  const LagrangianBound b = lagrangian_bound(model, c);
  if (!b.valid) {
    out.message = "no bound: " + b.message;
    return out;
  }
  out.covers = set_words(info, c.trace_normalisation, b.uses_bound_p ? c.bound_p.value_or(std::nan("")) : std::nan(""),
                         b.uses_bound_w ? c.bound_w.value_or(std::nan("")) : std::nan(""));
  const bool theta_free = info.has_beta && !c.beta;
  if (theta_free && info.id == Condition::Lipschitz) {
    // A design has ℓ + g γ <= 0 with g <= g_hi < 0: γ >= ℓ / |g| >= ℓ / |g_lo| when ℓ > 0.
    if (!(b.g_hi < 0.0) || !(b.ell > 0.0)) {
      out.message = "no bound: the certificate gives no positive lower bound of gamma";
      return out;
    }
    out.gamma_lower = b.ell / -b.g_lo * (1.0 - 4.0 * kU);
    out.beta_upper = 1.0 / std::sqrt(out.gamma_lower) * (1.0 + 4.0 * kU);
  } else if (theta_free && info.id == Condition::Structured) {
    // ℓ + g β² <= 0 with g >= g_lo > 0: β² <= −ℓ / g_lo.
    if (!(b.g_lo > 0.0)) {
      out.message = "no bound: the coefficient of beta^2 is not proved positive";
      return out;
    }
    const double b2 = -b.ell / b.g_lo * (1.0 + 4.0 * kU);
    if (b2 < 0.0) {
      out.message = "the bound says no design exists at any beta";
      out.beta_upper = 0.0;
      out.valid = true;
      return out;
    }
    out.beta_upper = std::sqrt(b2) * (1.0 + 4.0 * kU);
  } else {
    // The margin objective (t with blocks M_i − tI ⪯ 0): t Σ tr Z >= ℓ.
    if (!(b.trace_lo > 0.0)) {
      out.message = "no bound: the rule-block multipliers are zero";
      return out;
    }
    out.margin_lower = b.ell >= 0.0 ? b.ell / b.trace_hi * (1.0 - 4.0 * kU) : b.ell / b.trace_lo * (1.0 + 4.0 * kU);
  }
  out.valid = true;
  out.message = "certified from the dual point on " + out.covers;
  return out;
}

}  // namespace tsobs::verify
