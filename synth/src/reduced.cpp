// The reduced formulation (reduced.hpp, docs/design.md §4): W_i eliminated by the projection lemma,
// and the gains recovered rule by rule by Finsler's explicit choice W_i = (σ_i/2) Cᵀ.
//
// The reduced problem is derived from build_formulation's full problem (bound_w = none) by
// projecting each rule block's coefficient matrices, N_Vᵀ F_kj N_V: the projection is linear, so
// the reduced block is exactly N_Vᵀ M_k(x) N_V, and the W_i coefficients project to zero
// because V N_V = 0 (checked). Working on the built problem rather than re-deriving the blocks
// keeps one source of truth for the conditions (conditions.cpp) — including the margin ε, the
// fixed α, the normalisation and the margin variable t.

#include "tsobs/synth/reduced.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/synth/backend.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tsobs::synth {
namespace {

void check_applicable(const DesignSettings& s) {
  if (s.bound_w)
    throw std::invalid_argument("reduced formulation: bound_w is set (" + fmt(*s.bound_w) +
                                "); the gain bound ||W_i|| <= kW keeps W_i in the problem, so W cannot be "
                                "eliminated (use bound_w = none)");
  if (condition_info(s.condition).common_gain)
    throw std::invalid_argument(std::string("reduced formulation: condition ") + to_string(s.condition) +
                                " has one common gain for all its blocks; W cannot be eliminated rule by rule");
  if (s.objective == Objective::MaxAlpha)
    throw std::invalid_argument("reduced formulation: objective max-alpha has the bilinear term alpha*P; "
                                "eliminate W with a fixed alpha (objective feasible or max-beta)");
}

/// Right singular vectors of C: the first `rank` span range(Cᵀ), the rest ker C (orthonormal).
/// Rank by the usual threshold max(p, n)·eps·σ_max.
struct CSplit {
  Mat range;   ///< n × rank
  Mat kernel;  ///< n × (n − rank)
  Vec sigma;   ///< the rank nonzero singular values
};

CSplit split_c(const Mat& C) {
  const int n = static_cast<int>(C.cols());
  CSplit out;
  if (C.rows() == 0) {
    out.range = Mat::Zero(n, 0);
    out.kernel = Mat::Identity(n, n);
    out.sigma = Vec::Zero(0);
    return out;
  }
  Eigen::JacobiSVD<Mat> svd(C, Eigen::ComputeFullV);
  const Vec& s = svd.singularValues();
  const double tol = std::max(C.rows(), C.cols()) * std::numeric_limits<double>::epsilon() *
                     (s.size() ? s(0) : 0.0);
  int rank = 0;
  while (rank < s.size() && s(rank) > tol) ++rank;
  out.range = svd.matrixV().leftCols(rank);
  out.kernel = svd.matrixV().rightCols(n - rank);
  out.sigma = s.head(rank);
  return out;
}

/// blkdiag(top, I_{size − n}).
Mat blkdiag_identity(const Mat& top, int size) {
  const int n = static_cast<int>(top.rows());
  Mat N = Mat::Zero(size, top.cols() + (size - n));
  N.topLeftCorner(n, top.cols()) = top;
  N.bottomRightCorner(size - n, size - n).setIdentity();
  return N;
}

Mat dense_symmetric(const std::vector<Coef>& coefs, int var, int size) {
  Mat F = Mat::Zero(size, size);
  for (const Coef& c : coefs)
    if (c.var == var) {
      F(c.row, c.col) += c.value;
      if (c.row != c.col) F(c.col, c.row) += c.value;
    }
  return F;
}

/// min κ s.t. Q − He(W C) ⪯ −margin·I and [κI, W; Wᵀ, κI] ⪰ 0 over W (n × p) and κ, by the
/// barrier backend (see below for the start). Returns W when the solve ends at a point where the
/// block holds with margin ε (Optimal or Feasible), an empty matrix otherwise.
/// The solve asks the block for `margin` (>= eps); the returned W is checked against eps.
Mat min_norm_gain_at(const Mat& Q, const Mat& C, double eps, double margin, const Mat& W0) {
  const int size = static_cast<int>(Q.rows());
  const int n = static_cast<int>(C.cols());
  const int p = static_cast<int>(C.rows());
  Problem pb;
  pb.epsilon = margin;
  std::vector<int> w(n * p);
  for (int a = 0; a < n; ++a)
    for (int j = 0; j < p; ++j) w[a * p + j] = pb.add_var("W(" + std::to_string(a + 1) + "," + std::to_string(j + 1) + ")");
  const int kappa = pb.add_var("kappa", 0.0, kInf);
  pb.c = Vec::Zero(pb.num_vars());
  pb.c(kappa) = 1.0;
  Block rule;
  rule.name = "rule";
  rule.size = size;
  for (int c = 0; c < size; ++c)
    for (int r = c; r < size; ++r)
      if (Q(r, c) != 0.0) rule.coefs.push_back(Coef{-1, r, c, Q(r, c)});
  for (int a = 0; a < n; ++a)
    for (int j = 0; j < p; ++j) {
      // −He(E_aj C): −(e_a C_j + C_jᵀ e_aᵀ), C_j = row j of C.
      Mat K = Mat::Zero(n, n);
      K.row(a) -= C.row(j);
      K.col(a) -= C.row(j).transpose();
      for (int c = 0; c < n; ++c)
        for (int r = c; r < n; ++r)
          if (K(r, c) != 0.0) rule.coefs.push_back(Coef{w[a * p + j], r, c, K(r, c)});
    }
  Block norm;
  norm.name = "||W|| <= kappa";
  norm.size = n + p;
  for (int i = 0; i < n + p; ++i) norm.coefs.push_back(Coef{kappa, i, i, -1.0});
  for (int a = 0; a < n; ++a)
    for (int j = 0; j < p; ++j) norm.coefs.push_back(Coef{w[a * p + j], n + j, a, -1.0});
  pb.blocks = {rule, norm};
  // Started at W = 0 (the barrier's phase 1 finds a feasible point), and from the Finsler gain
  // only if that fails: from the Finsler gain (~1e9 on a structured problem) the solve is badly
  // scaled and stalled on 3 of 4 rules, returning gains near the Finsler ones; from 0 the same
  // rules reach κ = 380–540.
  SolverSettings s;
  s.time_limit_s = 60.0;
  auto usable = [&](const SolveResult& q) {
    return (q.status == SolveStatus::Optimal || q.status == SolveStatus::Feasible) && q.x.size() == pb.num_vars();
  };
  SolveResult r = make_backend("barrier")->solve(pb, s);
  if (r.status != SolveStatus::Optimal) {
    s.x0 = Vec::Zero(pb.num_vars());
    for (int a = 0; a < n; ++a)
      for (int j = 0; j < p; ++j) s.x0(w[a * p + j]) = W0(a, j);
    s.x0(kappa) = 2.0 * W0.norm() + 1.0;
    SolveResult from_finsler = make_backend("barrier")->solve(pb, s);
    // The smaller κ of the usable results.
    if (usable(from_finsler) && (!usable(r) || from_finsler.objective < r.objective)) r = std::move(from_finsler);
  }
  if (!usable(r)) return Mat();
  Mat W(n, p);
  for (int a = 0; a < n; ++a)
    for (int j = 0; j < p; ++j) W(a, j) = r.x(w[a * p + j]);
  Mat full = Q;
  full.topLeftCorner(n, n) -= W * C + C.transpose() * W.transpose();
  Eigen::LLT<Mat> check(-full - eps * Mat::Identity(size, size));
  return check.info() == Eigen::Success ? W : Mat();
}

/// min_norm_gain_at with margin 2ε first, then ε: the least-norm gain puts the block on the
/// margin it is asked for, and solve_design accepts a recovery only when its margin also clears
/// the rounding bound 100 (size + 2)·eps·‖M‖_F, which is ~ε at the FJRM gains (1.02e-6 against a
/// margin of exactly 1.002e-6 when asked for ε; with 2ε the FJRM reduced design verifies at
/// back-off 1e-4). Where 2ε is out of reach (structured, whose back-off relaxes only range(E)),
/// ε.
Mat min_norm_gain(const Mat& Q, const Mat& C, double eps, const Mat& W0) {
  Mat W = min_norm_gain_at(Q, C, eps, 2.0 * eps, W0);
  return W.size() != 0 ? W : min_norm_gain_at(Q, C, eps, eps, W0);
}

}  // namespace

Formulation build_reduced_formulation(const TSModel& model, const DesignSettings& settings) {
  settings.validate();
  check_applicable(settings);
  const Formulation full = build_formulation(model, settings);
  const Problem& fp = full.problem;
  const int N = fp.num_vars();

  std::vector<char> is_w(N, 0);
  for (const auto& gain : full.W_index)
    for (const auto& row : gain)
      for (int idx : row)
        if (idx >= 0) is_w[idx] = 1;

  Formulation red = full;
  red.problem = Problem{};
  Problem& rp = red.problem;
  rp.epsilon = fp.epsilon;
  std::vector<int> map(N, -1);
  for (int j = 0; j < N; ++j)
    if (!is_w[j]) map[j] = rp.add_var(fp.vars[j].name, fp.vars[j].lower, fp.vars[j].upper);
  rp.c = Vec::Zero(rp.num_vars());
  for (int j = 0; j < N; ++j)
    if (map[j] >= 0) rp.c(map[j]) = fp.c(j);

  const CSplit cs = split_c(model.C);
  red.bound_blocks.clear();
  for (std::size_t k = 0; k < fp.blocks.size(); ++k) {
    const Block& b = fp.blocks[k];
    const bool bound = std::find(full.bound_blocks.begin(), full.bound_blocks.end(), static_cast<int>(k)) !=
                       full.bound_blocks.end();
    if (bound) {
      Block nb = b;
      for (Coef& c : nb.coefs) {
        if (c.var >= 0 && is_w[c.var])
          throw std::logic_error("reduced formulation: bound block '" + b.name + "' has a gain variable");
        if (c.var >= 0) c.var = map[c.var];
      }
      red.bound_blocks.push_back(static_cast<int>(rp.blocks.size()));
      rp.blocks.push_back(std::move(nb));
      continue;
    }
    // A rule block: M = Q(P, γ|β², t) − He(U W V), projected onto ker V = range N_V.
    const Mat NV = blkdiag_identity(cs.kernel, b.size);
    if (NV.cols() == 0) continue;  // C of full rank and no (2,2) block: W alone satisfies it
    std::vector<int> vars;
    for (const Coef& c : b.coefs) vars.push_back(c.var);
    std::sort(vars.begin(), vars.end());
    vars.erase(std::unique(vars.begin(), vars.end()), vars.end());
    Block nb;
    nb.name = b.name + " (reduced)";
    nb.size = static_cast<int>(NV.cols());
    for (int var : vars) {
      const Mat F = dense_symmetric(b.coefs, var, b.size);
      const Mat Fp = NV.transpose() * F * NV;
      const double scale = std::max(1.0, F.cwiseAbs().maxCoeff());
      // Rounding of the projection: a few eps per product term.
      const double tol = 16.0 * b.size * std::numeric_limits<double>::epsilon() * scale;
      if (var >= 0 && is_w[var]) {
        if (Fp.cwiseAbs().maxCoeff() > 1e3 * tol)
          throw std::logic_error("reduced formulation: gain coefficient of '" + b.name +
                                 "' does not vanish on ker V (the block is not Q − He(U W V), V = [C, 0])");
        continue;
      }
      for (int c = 0; c < nb.size; ++c)
        for (int r = c; r < nb.size; ++r)
          if (std::abs(Fp(r, c)) > tol) nb.coefs.push_back(Coef{var < 0 ? -1 : map[var], r, c, Fp(r, c)});
    }
    rp.blocks.push_back(std::move(nb));
  }

  for (auto& row : red.P_index)
    for (int& idx : row)
      if (idx >= 0) idx = map[idx];
  auto remap = [&](int v) { return v >= 0 ? map[v] : -1; };
  red.gamma_var = remap(full.gamma_var);
  red.beta2_var = remap(full.beta2_var);
  red.t_var = remap(full.t_var);
  red.alpha_var = remap(full.alpha_var);
  red.W_index.clear();
  rp.validate();
  return red;
}

std::vector<Mat> recover_reduced_gains(const TSModel& model, const DesignSettings& settings, const Mat& P,
                                       double gamma_or_beta2, double alpha) {
  settings.validate();
  check_applicable(settings);
  const int n = model.n();
  const int p = static_cast<int>(model.C.rows());
  if (model.C.cols() != n)
    throw std::invalid_argument("model.C has " + std::to_string(model.C.cols()) + " columns, the model has " +
                                std::to_string(n) + " states");
  if (P.rows() != n || P.cols() != n)
    throw std::invalid_argument("P is " + std::to_string(P.rows()) + "x" + std::to_string(P.cols()) +
                                ", expected " + std::to_string(n) + "x" + std::to_string(n));
  if (!P.allFinite()) throw std::invalid_argument("P has non-finite entries");
  if (!std::isfinite(gamma_or_beta2)) throw std::invalid_argument("gamma_or_beta2 is not finite");
  if (!std::isfinite(alpha) || alpha < 0.0) throw std::invalid_argument("alpha must be finite and >= 0");
  const Condition cond = settings.condition;
  if (cond == Condition::Structured && !model.mismatch)
    throw std::invalid_argument("condition structured needs model.mismatch (H, E)");
  const Mat Ps = 0.5 * (P + P.transpose());
  const int q = cond == Condition::Structured ? static_cast<int>(model.mismatch->H.cols()) : 0;
  const int size = cond == Condition::Lipschitz ? 2 * n : cond == Condition::Structured ? n + q : n;
  const double eps = settings.epsilon;

  const CSplit cs = split_c(model.C);
  const int rank = static_cast<int>(cs.sigma.size());
  const Mat NV = blkdiag_identity(cs.kernel, size);
  Mat R = Mat::Zero(size, rank);  // orthonormal basis of range(Vᵀ), V = [C, 0]
  R.topRows(n) = cs.range;
  Mat V = Mat::Zero(p, size);
  V.leftCols(n) = model.C;
  const Mat VtV = V.transpose() * V;

  std::vector<Mat> gains;
  for (int i = 0; i < model.rules(); ++i) {
    const Mat& A = model.A[i];
    if (A.rows() != n || A.cols() != n)
      throw std::invalid_argument("model.A[" + std::to_string(i) + "] is not " + std::to_string(n) + "x" +
                                  std::to_string(n));
    // Q_i: the rule block without its gain term (conditions.hpp), plus εI for the margin.
    Mat Q = Mat::Zero(size, size);
    Q.topLeftCorner(n, n) = Ps * A + A.transpose() * Ps + 2.0 * alpha * Ps;
    if (cond == Condition::Lipschitz) {
      Q.topLeftCorner(n, n) += Mat::Identity(n, n);
      Q.block(n, 0, n, n) = Ps;
      Q.block(0, n, n, n) = Ps;
      Q.bottomRightCorner(n, n) = -gamma_or_beta2 * Mat::Identity(n, n);
    } else if (cond == Condition::Structured) {
      const Mat& H = model.mismatch->H;
      const Mat& E = model.mismatch->E;
      Q.topLeftCorner(n, n) += gamma_or_beta2 * E.transpose() * E;
      Q.block(0, n, n, q) = Ps * H;
      Q.block(n, 0, q, n) = H.transpose() * Ps;
      Q.bottomRightCorner(q, q) = -Mat::Identity(q, q);
    }
    Q += eps * Mat::Identity(size, size);
    const std::string rule = "rule " + std::to_string(i + 1);

    // Finsler: Q − σ VᵀV ≺ 0 for some σ ⟺ Q11 = N_Vᵀ Q N_V ≺ 0. In the basis [N_V, R] the
    // block is [Q11, Q12; Q12ᵀ, Q22 − σΛ] with Λ = diag(s_r²) (s_r the singular values of C),
    // negative definite iff Q22 + Q12ᵀ(−Q11)⁻¹Q12 ≺ σΛ: σ > λ_max(Λ^-½ S Λ^-½).
    const Mat Q11 = NV.transpose() * Q * NV;
    Eigen::LLT<Mat> llt(-Q11);
    if (NV.cols() > 0 && llt.info() != Eigen::Success) {
      Eigen::SelfAdjointEigenSolver<Mat> es(Q11, Eigen::EigenvaluesOnly);
      throw std::invalid_argument(rule + ": P and gamma_or_beta2 violate the reduced block: lambda_max(N_V' Q N_V) = " +
                                  fmt(es.eigenvalues().maxCoeff() - eps) + " > -epsilon, so no gain exists");
    }
    double sigma = 0.0;
    if (rank > 0) {
      const Mat Q12 = NV.transpose() * Q * R;
      const Mat Q22 = R.transpose() * Q * R;
      const Mat S = NV.cols() > 0 ? Mat(Q22 + Q12.transpose() * llt.solve(Q12)) : Q22;
      const Vec inv_s = cs.sigma.cwiseInverse();
      const Mat Ss = inv_s.asDiagonal() * S * inv_s.asDiagonal();
      Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (Ss + Ss.transpose()), Eigen::EigenvaluesOnly);
      const double sigma_min = es.eigenvalues().maxCoeff();
      // σ = 0 (W_i = 0) when the block already holds; else a relative 1e-3 above σ_min so the
      // smallest eigenvalue of −(Q − σVᵀV) is a visible fraction above 0, not rounding.
      sigma = sigma_min < 0.0 ? 0.0 : sigma_min * (1.0 + 1e-3) + 1e-12;
    }
    bool ok = false;
    for (int attempt = 0; attempt < 60 && !ok; ++attempt) {
      Eigen::LLT<Mat> check(-(Q - sigma * VtV));
      ok = check.info() == Eigen::Success;
      if (!ok) sigma = std::max(2.0 * sigma, 1e-12);
    }
    const Mat finsler = 0.5 * sigma * model.C.transpose();
    // The Finsler direction W ∝ Cᵀ can need a far larger gain than the best W (2.6e9 against
    // ‖W‖ <= 1e3 on a structured problem), so the gain is then minimised over all W_i with the
    // block kept: min κ s.t. Q_i − He(W_i C) ⪯ −εI, ‖W_i‖ <= κ — a (np + 1)-variable problem
    // solved by the barrier backend (from W = 0; from the Finsler gain if that fails). Its result is kept only if
    // the full block holds; otherwise the Finsler gain (when it holds) is returned.
    const Mat best = min_norm_gain(Q - eps * Mat::Identity(size, size), model.C, eps, finsler);
    if (best.size() != 0) {
      gains.push_back(best);
      continue;
    }
    if (!ok)
      throw std::runtime_error(rule + ": no sigma up to " + fmt(sigma) +
                               " makes the full block negative definite (rounding at the reduced margin)");
    gains.push_back(finsler);
  }
  return gains;
}

}  // namespace tsobs::synth
