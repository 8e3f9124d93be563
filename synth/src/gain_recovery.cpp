// Gain recovery for the reduced formulation (reduced.hpp, docs/design.md §4): per rule, in closed
// form by the projection lemma's construction, at the smallest margin that verify's rounding-aware
// test can prove for the gain that margin needs.

#include "tsobs/synth/reduced.hpp"
#include "reduced_basis.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace tsobs::synth {
namespace {

using detail::blkdiag_identity;
using detail::CSplit;
using detail::split_c;

constexpr double kU = std::numeric_limits<double>::epsilon() / 2.0;  // unit roundoff

double lambda_max(const Mat& S) {
  if (S.rows() == 0) return -kInf;
  return Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (S + S.transpose()), Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
}

/// The rule block of conditions.hpp without its gain term: [He(P A) + 2αP + I, P; P, −γI]
/// (lipschitz), [He(P A) + 2αP + β²EᵀE, PH; HᵀP, −I] (structured), He(P A) + 2αP (nominal).
Mat rule_block(Condition cond, const Mat& P, const Mat& A, const TSModel& model, double scalar, double alpha) {
  const int n = static_cast<int>(P.rows());
  const int q = cond == Condition::Structured ? static_cast<int>(model.mismatch->H.cols()) : 0;
  const int size = cond == Condition::Lipschitz ? 2 * n : cond == Condition::Structured ? n + q : n;
  Mat Q = Mat::Zero(size, size);
  Q.topLeftCorner(n, n) = P * A + A.transpose() * P + 2.0 * alpha * P;
  if (cond == Condition::Lipschitz) {
    Q.topLeftCorner(n, n) += Mat::Identity(n, n);
    Q.block(n, 0, n, n) = P;
    Q.block(0, n, n, n) = P;
    Q.bottomRightCorner(n, n) = -scalar * Mat::Identity(n, n);
  } else if (cond == Condition::Structured) {
    const Mat& H = model.mismatch->H;
    const Mat& E = model.mismatch->E;
    Q.topLeftCorner(n, n) += scalar * E.transpose() * E;
    Q.block(0, n, n, q) = P * H;
    Q.block(n, 0, q, n) = H.transpose() * P;
    Q.bottomRightCorner(q, q) = -Mat::Identity(q, q);
  }
  return Q;
}

/// Q − He(U W V): the gain enters the leading n × n block as −(W C + Cᵀ Wᵀ).
Mat full_block(const Mat& Q, const Mat& W, const Mat& C) {
  const int n = static_cast<int>(C.cols());
  Mat M = Q;
  M.topLeftCorner(n, n) -= W * C + C.transpose() * W.transpose();
  return M;
}

/// verify's proof bound for a rule block (verify/src/certify.cpp), predicted to leading order.
/// verify rebuilds the block M from P̃ and the stored G (W = P̃G formed again) with an entrywise
/// bound R of its construction error (tracked.hpp: γ_k|X||Y| per product of inner size k,
/// u(|a| + |b|) per sum, carried through), and proves −M ≻ 0 by Rump's test, whose shift is
/// (s + 1)u·tr(−M)/(1 − …) + u·max diag + ‖R‖_F (s the block size). Here, with γ_k ≈ k·u:
///   sums                  4u·|Q|_abs (|Q|_abs: the terms of Q in absolute value) + 8u·|W||C|
///   products, (1,1) block 2[(n + 1)u·|P|(|A| + |G||C|) + (p + 1)u·|W||C|]  (He doubles them)
///   Rump's shift          (s + 1)u·tr|M|·1.01 + u·max_k |M_kk|
/// The second-order terms and the bound's own rounding are left to kRecoveryProofFactor's 2.
double predicted_proof_bound(const Mat& Qabs, const Mat& M, const Mat& P, const Mat& A, const Mat& W, const Mat& G,
                             const Mat& C) {
  const int n = static_cast<int>(P.rows());
  const int p = static_cast<int>(C.rows());
  const int s = static_cast<int>(M.rows());
  const Mat Pa = P.cwiseAbs();
  const Mat WC = W.cwiseAbs() * C.cwiseAbs();
  Mat R = 4.0 * kU * Qabs;
  R.topLeftCorner(n, n) += 8.0 * kU * WC + 2.0 * (n + 1) * kU * (Pa * (A.cwiseAbs() + G.cwiseAbs() * C.cwiseAbs())) +
                           2.0 * (p + 1) * kU * WC;
  double tr = 0.0, dmax = 0.0;
  for (int k = 0; k < s; ++k) {
    tr += std::abs(M(k, k));
    dmax = std::max(dmax, std::abs(M(k, k)));
  }
  return (s + 1) * kU * tr * 1.01 + kU * dmax + R.norm();
}

}  // namespace

Mat projection_gain(const Mat& Q, const Mat& C, double mu) {
  const int n = static_cast<int>(C.cols());
  const int p = static_cast<int>(C.rows());
  const int size = static_cast<int>(Q.rows());
  if (Q.cols() != size || size < n)
    throw std::invalid_argument("projection_gain: Q is " + std::to_string(Q.rows()) + "x" + std::to_string(Q.cols()) +
                                ", expected square of size >= " + std::to_string(n) + " (the columns of C)");
  if (!Q.allFinite() || !C.allFinite()) throw std::invalid_argument("projection_gain: Q or C has non-finite entries");
  if (!std::isfinite(mu) || !(mu > 0.0))
    throw std::invalid_argument("projection_gain: mu must be finite and > 0, got " + fmt(mu));
  const CSplit cs = split_c(C);
  const int rank = static_cast<int>(cs.sigma.size());
  const int nb = size - n;  // the block's rows beyond the state (lipschitz's P, structured's H)
  const Mat Qs = 0.5 * (Q + Q.transpose());
  const Mat N = blkdiag_identity(cs.kernel, size);  // ker V, V = [C, 0]: coordinates (t, b)
  const double m_red = -lambda_max(N.transpose() * Qs * N);
  if (!(mu < m_red))
    throw std::invalid_argument("projection_gain: mu = " + fmt(mu) + " is not below the reduced block's margin " +
                                fmt(m_red) + ", so no gain gives it");
  if (rank == 0) return Mat::Zero(n, p);  // no output: the block is the reduced one
  // The block in the orthonormal basis [N_C, I_b, R] (R = range(Cᵀ), the r coordinates):
  //   [Qtt, Qtb, Qtr − X; Qbt, Qbb, Qbr; ·, ·, Qrr − He(Y)]
  // with the gain's components K = W·left·diag(σ) (n × rank, W C = K Rᵀ), X = N_Cᵀ K, Y = Rᵀ K.
  const Mat Q11 = Qs.topLeftCorner(n, n);
  const Mat Qtr = cs.kernel.transpose() * Q11 * cs.range;
  const Mat Qrr = cs.range.transpose() * Q11 * cs.range;
  Mat X = Qtr;
  Mat S = Mat::Zero(rank, rank);
  if (nb > 0) {
    const Mat Qtb = cs.kernel.transpose() * Qs.topRightCorner(n, nb);
    const Mat Qbr = Qs.bottomLeftCorner(nb, n) * cs.range;
    // Lb = −Qbb − μI ≻ 0 (a principal part of −(reduced block) − μI ≻ 0). Column operation
    // r ← r + b·Lb⁻¹Qbr removes the b–r coupling; X = Qtr + Qtb·Lb⁻¹Qbr then removes the t–r one,
    // leaving blkdiag(reduced block + μI, Qrr − He(Y) + μI + S) with S = Qbrᵀ Lb⁻¹ Qbr: a
    // congruence of block + μI, so the block is ⪯ −μI iff the second part is ≺ 0. X and S stay
    // bounded as μ approaches the reduced margin: its margin is reached with a finite gain.
    Eigen::LLT<Mat> Lb(-Qs.bottomRightCorner(nb, nb) - mu * Mat::Identity(nb, nb));
    if (Lb.info() != Eigen::Success)
      throw std::invalid_argument("projection_gain: mu = " + fmt(mu) + " is not below the margin of the block's "
                                  "gain-free part");
    const Mat LbQbr = Lb.solve(Qbr);
    X += Qtb * LbQbr;
    S = Qbr.transpose() * LbQbr;
  }
  // Qrr − He(Y) = −S − 2μI: the second part is −μI ≺ 0, so the block is ⪯ −μI (strictly).
  const Mat Yh = 0.5 * (Qrr + S) + mu * Mat::Identity(rank, rank);
  const Mat Y = 0.5 * (Yh + Yh.transpose());  // exactly symmetric (a new matrix: no aliasing)
  const Mat K = cs.kernel * X + cs.range * Y;
  return K * cs.sigma.cwiseInverse().asDiagonal() * cs.left.transpose();
}

std::vector<Mat> GainRecovery::gains() const {
  std::vector<Mat> out;
  for (const RuleGain& g : rules) out.push_back(g.W);
  return out;
}

GainRecovery recover_reduced_gains(const TSModel& model, const DesignSettings& settings, const Mat& P,
                                   double gamma_or_beta2, double alpha, double min_margin) {
  settings.validate();
  detail::check_applicable(settings);
  const int n = model.n();
  if (model.C.cols() != n)
    throw std::invalid_argument("model.C has " + std::to_string(model.C.cols()) + " columns, the model has " +
                                std::to_string(n) + " states");
  if (P.rows() != n || P.cols() != n)
    throw std::invalid_argument("P is " + std::to_string(P.rows()) + "x" + std::to_string(P.cols()) +
                                ", expected " + std::to_string(n) + "x" + std::to_string(n));
  if (!P.allFinite()) throw std::invalid_argument("P has non-finite entries");
  if (!std::isfinite(gamma_or_beta2)) throw std::invalid_argument("gamma_or_beta2 is not finite");
  if (!std::isfinite(alpha) || alpha < 0.0) throw std::invalid_argument("alpha must be finite and >= 0");
  if (!std::isfinite(min_margin)) throw std::invalid_argument("min_margin is not finite");
  const Condition cond = settings.condition;
  if (cond == Condition::Structured && !model.mismatch)
    throw std::invalid_argument("condition structured needs model.mismatch (H, E)");
  const Mat Ps = 0.5 * (P + P.transpose());
  const double eps = std::max(settings.epsilon, min_margin);  // the least margin every block gets
  GainRecovery out;
  Eigen::LLT<Mat> Pllt(Ps);
  if (Pllt.info() != Eigen::Success) {
    out.why = "P is not positive definite";
    return out;
  }
  const CSplit cs = split_c(model.C);

  for (int i = 0; i < model.rules(); ++i) {
    const Mat& A = model.A[i];
    if (A.rows() != n || A.cols() != n)
      throw std::invalid_argument("model.A[" + std::to_string(i) + "] is not " + std::to_string(n) + "x" +
                                  std::to_string(n));
    const std::string rule = "rule " + std::to_string(i + 1);
    const Mat Q = rule_block(cond, Ps, A, model, gamma_or_beta2, alpha);
    // |Q|_abs: every term of Q in absolute value (the same sums of products on |P|, |A|, ...).
    TSModel abs_model;
    if (cond == Condition::Structured) {
      abs_model.mismatch = *model.mismatch;
      abs_model.mismatch->H = model.mismatch->H.cwiseAbs();
      abs_model.mismatch->E = model.mismatch->E.cwiseAbs();
    }
    const Mat Qabs = rule_block(cond, Ps.cwiseAbs(), A.cwiseAbs(), abs_model, std::abs(gamma_or_beta2), alpha).cwiseAbs();
    RuleGain g;
    const Mat Nv = blkdiag_identity(cs.kernel, static_cast<int>(Q.rows()));
    g.reduced_margin = -lambda_max(Nv.transpose() * Q * Nv);
    if (!(g.reduced_margin > eps)) {
      out.why = rule + ": the reduced block's margin " + fmt(g.reduced_margin, 3) + " is not above " +
                (eps > settings.epsilon ? "the margin asked for, " : "epsilon = ") + fmt(eps, 3) +
                ", so no gain gives the block that margin";
      out.rules.push_back(g);
      return out;
    }
    // The smallest μ >= ε with margin(μ) >= kRecoveryProofFactor·proof_bound(gain(μ)): the proof
    // bound grows with μ (the gain does), so μ_{j+1} = 1.05·(what the gain of μ_j needs) increases
    // monotonically to the smallest such μ, or past the reduced margin when there is none.
    double mu = eps;
    bool done = false;
    double need = eps;
    for (int it = 0; it < 200 && !done; ++it) {
      g.iterations = it + 1;
      if (!(mu < g.reduced_margin)) break;
      g.W = projection_gain(Q, model.C, mu);
      // The design verify sees: G = fl(P⁻¹W) as stored, and W = P̃G formed again from it (G's
      // rounding moves the block by up to ~n·u·|P||G||C|, which can exceed ε when G is large).
      const Mat G = Pllt.solve(g.W);
      const Mat M = full_block(Q, Ps * G, model.C);
      g.target = mu;
      g.margin = -lambda_max(M);
      g.proof_bound = predicted_proof_bound(Qabs, M, Ps, A, g.W, G, model.C);
      g.norm_W = g.W.size() ? Eigen::JacobiSVD<Mat>(g.W).singularValues()(0) : 0.0;
      g.norm_G = G.size() ? Eigen::JacobiSVD<Mat>(G).singularValues()(0) : 0.0;
      need = std::max(eps, kRecoveryProofFactor * g.proof_bound);
      if (g.margin >= need && g.W.allFinite()) {
        done = true;
        break;
      }
      mu = std::max(mu * (1.0 + 1e-3), 1.05 * need);
    }
    if (!done) {
      out.why = rule + ": the reduced block's margin " + fmt(g.reduced_margin, 3) +
                " cannot carry the margin its gain needs to be proved beyond rounding (at mu = " + fmt(g.target, 3) +
                ": ||W|| = " + fmt(g.norm_W, 3) + ", predicted proof bound " + fmt(g.proof_bound, 3) + ", needs " +
                fmt(need, 3) + ")";
      out.rules.push_back(g);
      return out;
    }
    out.max_norm_W = std::max(out.max_norm_W, g.norm_W);
    out.max_norm_G = std::max(out.max_norm_G, g.norm_G);
    out.min_margin_ratio = std::min(out.min_margin_ratio, g.margin / g.proof_bound);
    out.rules.push_back(std::move(g));
  }
  out.ok = true;
  return out;
}

}  // namespace tsobs::synth
