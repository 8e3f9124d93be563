// The barrier's steps (docs/design.md §4): the damped Newton step of the primal method with its
// line search, the primal–dual directions, the gap measures and certificate, the step lengths to
// the boundary and the update.

#include "workspace.hpp"

#include <algorithm>
#include <cmath>

namespace tsobs::synth::barrier {

double residual_term(const Vec& r, const Vec& x) {
  return (r.cwiseAbs().array() * x.cwiseAbs().array().max(1.0)).maxCoeff();
}

double Barrier::direction_residual_term() {
  const Vec e = matrix_scale_ * sys_.multiply(dir_.dx) - rhs_;
  return residual_term(e, x_);
}

StepOutcome Barrier::newton_step(double t, double& lambda2, double& step) {
  step = 0.0;
  derivatives(t);
  if (!factorize()) return StepOutcome::Singular;
  dir_.dx = -solve(g_);
  if (!dir_.dx.allFinite()) {
    dir_.dx.setZero();
    return StepOutcome::Singular;
  }
  lambda2 = -g_.dot(dir_.dx);
  // λ² = gᵀH⁻¹g >= 0; a clearly negative value means the solve lost all accuracy (H too
  // ill-conditioned), which must not pass for a centred point.
  if (lambda2 < -kNewtonTol || !std::isfinite(lambda2)) {
    dir_.dx.setZero();
    return StepOutcome::Singular;
  }
  StepOutcome out = StepOutcome::Centered;
  if (lambda2 / 2.0 > kNewtonTol) out = line_search(t, lambda2, all_vars_, all_blocks_, step);
  dir_.dx.setZero();
  return out;
}

double Barrier::complementarity() const {
  double g = 0.0;
  for (const BlockWork& w : work_) g += trace_lower(w.X, w.Z);
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) g += wl_(j) * (x_(j) - ip_.lower(j));
    if (std::isfinite(ip_.upper(j))) g += wu_(j) * (ip_.upper(j) - x_(j));
  }
  return g;
}

Vec Barrier::dual_residual() const {
  Vec r = ip_.c - wl_ + wu_;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    for (std::size_t a = 0; a < b.vars.size(); ++a) r(b.vars[a]) += trace_product(b.F[a], work_[k].X);
  }
  return r;
}

bool Barrier::pd_direction(double sigma_mu, const Direction* affine) {
  Vec rhs = -ip_.c - sigma_mu * p_;
  if (affine) {
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
      const IBlock& b = ip_.blocks[k];
      BlockWork& w = work_[k];
      // dX_a dZ_a Z⁻¹, kept in C for the dX below (computed once per iteration).
      w.T.noalias() = affine->dX[k] * affine->dZ[k];
      w.C.noalias() = w.T * w.S;
      for (std::size_t a = 0; a < b.vars.size(); ++a) rhs(b.vars[a]) += trace_product(b.F[a], w.C);
    }
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) rhs(j) -= affine->dwl(j) * affine->dx(j) / (x_(j) - ip_.lower(j));
      if (std::isfinite(ip_.upper(j))) rhs(j) -= affine->dwu(j) * affine->dx(j) / (ip_.upper(j) - x_(j));
    }
  }
  dir_.dx = solve(rhs);
  if (matrix_scale_ != 1.0) dir_.dx /= matrix_scale_;  // reuse_barrier_matrix: the factor is of B/μ0
  rhs_ = std::move(rhs);
  if (!dir_.dx.allFinite()) return false;
  return direction_from_dx(sigma_mu, affine);
}

bool Barrier::direction_from_dx(double sigma_mu, const Direction* affine) {
  bool finite = true;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockWork& w = work_[k];
    dir_.dZ[k].setZero(b.size, b.size);
    for (std::size_t a = 0; a < b.vars.size(); ++a) {
      const double d = dir_.dx(b.vars[a]);
      if (d == 0.0) continue;
      for (const Entry& e : b.F[a]) {
        dir_.dZ[k](e.row, e.col) -= d * e.value;
        if (e.row != e.col) dir_.dZ[k](e.col, e.row) -= d * e.value;
      }
    }
    if (w.gram) {
      // X dZ Z⁻¹ = R (L⁻¹ dZ R)ᵀ L⁻¹, from the factors B was formed with: B dx = rhs is then
      // the dual feasibility Σ tr(F dX) = −r up to rounding relative to those factors (with
      // X·dZ·Z⁻¹ formed as products the two disagreed by the u/μ of gram_kernel).
      w.T.noalias() = dir_.dZ[k] * w.R;
      w.C2.noalias() = w.Li * w.T;
      w.T.noalias() = w.R * w.C2.transpose();
      dir_.dX[k].noalias() = w.T * w.Li;
    } else {
      w.T.noalias() = w.X * dir_.dZ[k];
      dir_.dX[k].noalias() = w.T * w.S;
    }
    if (affine) dir_.dX[k] += w.C;
    w.T = 0.5 * (dir_.dX[k] + dir_.dX[k].transpose());  // sym(·) into T: dX must not alias its transpose
    dir_.dX[k] = sigma_mu * w.S - w.X - w.T;
    finite = finite && dir_.dX[k].allFinite();
  }
  dir_.dwl = Vec::Zero(ip_.nv);
  dir_.dwu = Vec::Zero(ip_.nv);
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) {
      const double z = x_(j) - ip_.lower(j);
      const double dz = dir_.dx(j);
      dir_.dwl(j) = sigma_mu / z - wl_(j) - wl_(j) * dz / z - (affine ? affine->dwl(j) * affine->dx(j) / z : 0.0);
    }
    if (std::isfinite(ip_.upper(j))) {
      const double z = ip_.upper(j) - x_(j);
      const double dz = -dir_.dx(j);
      dir_.dwu(j) = sigma_mu / z - wu_(j) - wu_(j) * dz / z - (affine ? -affine->dwu(j) * affine->dx(j) / z : 0.0);
    }
  }
  return finite && dir_.dwl.allFinite() && dir_.dwu.allFinite();
}

double Barrier::certified_gap() {
  const Vec r = dual_residual();
  double* vals = sys_.values();
  std::fill(vals, vals + sys_.nnz(), 0.0);
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockWork& w = work_[k];
    const int v = static_cast<int>(b.vars.size());
    pd_kernel(k, v, w.X, w.X);
    std::size_t idx = 0;
    for (int a = 0; a < v; ++a)
      for (int q = 0; q <= a; ++q) vals[w.hpos[idx++]] += h_(a, q);
  }
  for (int j = 0; j < ip_.nv; ++j) vals[diag_pos_[j]] += wl_(j) * wl_(j) + wu_(j) * wu_(j);
  if (!factorize()) return kInf;
  const Vec y = solve(-r);
  if (!y.allFinite()) return kInf;
  const std::vector<Mat> X0 = [&] {
    std::vector<Mat> v;
    for (const BlockWork& w : work_) v.push_back(w.X);
    return v;
  }();
  const Vec wl0 = wl_, wu0 = wu_;
  bool inside = true;
  for (std::size_t k = 0; k < ip_.blocks.size() && inside; ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockWork& w = work_[k];
    Mat D = Mat::Zero(b.size, b.size);
    for (std::size_t a = 0; a < b.vars.size(); ++a)
      for (const Entry& e : b.F[a]) {
        D(e.row, e.col) += y(b.vars[a]) * e.value;
        if (e.row != e.col) D(e.col, e.row) += y(b.vars[a]) * e.value;
      }
    w.T.noalias() = D * w.X;
    w.C2.noalias() = w.X * w.T;  // X D X into scratch: X must not alias its own product
    w.X += w.C2;
    w.T = 0.5 * (w.X + w.X.transpose());
    w.X = w.T;
    xllt_.compute(w.X);
    inside = xllt_.info() == Eigen::Success;
  }
  for (int j = 0; j < ip_.nv && inside; ++j) {
    wl_(j) -= y(j) * wl0(j) * wl0(j);  // lower bound: F = −1, Δw = −y w²
    wu_(j) += y(j) * wu0(j) * wu0(j);  // upper bound: F = +1, Δw = +y w²
    inside = !(wl0(j) > 0.0) || wl_(j) > 0.0;
    inside = inside && (!(wu0(j) > 0.0) || wu_(j) > 0.0);
  }
  double cert = kInf;
  if (inside) {
    const Vec r2 = dual_residual();
    cert = complementarity() + residual_term(r2, x_);
  }
  for (std::size_t k = 0; k < work_.size(); ++k) work_[k].X = X0[k];
  wl_ = wl0;
  wu_ = wu0;
  return cert;
}

void Barrier::max_steps(double& ap, double& ad, double cap) {
  ap = cap;
  ad = cap;
  // The bounds first: they are cheap, and every cap they lower saves block tests.
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) {
      if (dir_.dx(j) < 0.0) ap = std::min(ap, (x_(j) - ip_.lower(j)) / -dir_.dx(j));
      if (dir_.dwl(j) < 0.0) ad = std::min(ad, wl_(j) / -dir_.dwl(j));
    }
    if (std::isfinite(ip_.upper(j))) {
      if (dir_.dx(j) > 0.0) ap = std::min(ap, (ip_.upper(j) - x_(j)) / dir_.dx(j));
      if (dir_.dwu(j) < 0.0) ad = std::min(ad, wu_(j) / -dir_.dwu(j));
    }
  }
  // Blocks in the order of the steps they limited in the previous call, smallest first: the
  // blocks that limit a step tend to limit the next one, and once ap (ad) is down to their
  // value the others pass with one Cholesky test. On the FJRM row this cut the eigenvalue
  // problems per solve from 457 to 163 (each costs several Choleskys of the block) and the
  // solve time by 7 %; the steps are the same minimum over the blocks.
  order_by_last_step(primal_order_, primal_last_);
  for (int k : primal_order_) {
    BlockWork& w = work_[k];
    w.T = w.Z + ap * dir_.dZ[k];  // lower triangles are what LLT reads
    trial_llt_.compute(w.T);
    primal_last_[k] = kInf;
    if (trial_llt_.info() != Eigen::Success) {
      primal_last_[k] = max_step(w.llt, dir_.dZ[k]);
      ap = std::min(ap, primal_last_[k]);
    }
  }
  order_by_last_step(dual_order_, dual_last_);
  for (int k : dual_order_) {
    if (!(ad > 0.0)) break;
    BlockWork& w = work_[k];
    w.T = w.X + ad * dir_.dX[k];
    trial_llt_.compute(w.T);
    dual_last_[k] = kInf;
    if (trial_llt_.info() != Eigen::Success) {
      xllt_.compute(w.X);
      dual_last_[k] = xllt_.info() != Eigen::Success ? 0.0 : max_step(xllt_, dir_.dX[k]);
      ad = std::min(ad, dual_last_[k]);
    }
  }
}

double Barrier::complementarity_after(double ap, double ad) const {
  double g = 0.0;
  for (std::size_t k = 0; k < work_.size(); ++k) {
    const BlockWork& w = work_[k];
    // tr((X + ad dX)(Z + ap dZ)) expanded, without forming either sum.
    g += trace_lower(w.X, w.Z) + ad * trace_lower(dir_.dX[k], w.Z) + ap * (w.X.cwiseProduct(dir_.dZ[k])).sum() +
         ap * ad * (dir_.dX[k].cwiseProduct(dir_.dZ[k])).sum();
  }
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) g += (wl_(j) + ad * dir_.dwl(j)) * (x_(j) - ip_.lower(j) + ap * dir_.dx(j));
    if (std::isfinite(ip_.upper(j))) g += (wu_(j) + ad * dir_.dwu(j)) * (ip_.upper(j) - x_(j) - ap * dir_.dx(j));
  }
  return g;
}

bool Barrier::pd_update(double ap, double ad) {
  const Vec x0 = x_;
  for (int attempt = 0; attempt < 20; ++attempt) {
    x_ = x0 + ap * dir_.dx;
    bool ok = true;
    for (int j = 0; j < ip_.nv && ok; ++j) ok = x_(j) > ip_.lower(j) && x_(j) < ip_.upper(j);
    for (std::size_t k = 0; k < ip_.blocks.size() && ok; ++k) ok = refresh_block(k);
    if (ok) break;
    if (attempt == 19) {
      x_ = x0;
      for (std::size_t k = 0; k < ip_.blocks.size(); ++k) refresh_block(k);
      return false;
    }
    ap *= 0.5;
  }
  for (std::size_t k = 0; k < work_.size(); ++k) {
    BlockWork& w = work_[k];
    w.X += ad * dir_.dX[k];
    w.T = 0.5 * (w.X + w.X.transpose());  // (no aliasing of X with its transpose)
    w.X = w.T;
  }
  wl_ += ad * dir_.dwl;
  wu_ += ad * dir_.dwu;
  return true;
}

double Barrier::max_move(const std::vector<int>& vars) const {
  double xmax = 0.0, dmax = 0.0;
  for (int j : vars) {
    xmax = std::max(xmax, std::abs(x_(j)));
    dmax = std::max(dmax, std::abs(dir_.dx(j)));
  }
  return dmax > 0.0 ? kMaxMove * (1.0 + xmax) / dmax : kInf;
}

double Barrier::max_step(const Eigen::LLT<Mat>& llt, const Mat& D) {
  const Mat LiD = llt.matrixL().solve(D);
  const Mat LiDt = LiD.transpose();
  const Mat M = llt.matrixL().solve(LiDt);
  Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues().minCoeff();
  return lmin < 0.0 ? -1.0 / lmin : kInf;
}

void Barrier::order_by_last_step(std::vector<int>& order, std::vector<double>& last) const {
  if (order.size() != ip_.blocks.size()) {
    order.resize(ip_.blocks.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
    last.assign(ip_.blocks.size(), kInf);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return last[a] < last[b]; });
}

bool Barrier::trial(double t, double s, const std::vector<int>& vars, const std::vector<int>& blocks, double& df) {
  df = 0.0;
  for (int j : vars) {
    const double step = s * dir_.dx(j);
    df += t * ip_.c(j) * step;
    if (std::isfinite(ip_.lower(j))) {
      const double r = step / (x_(j) - ip_.lower(j));
      if (!(r > -1.0)) return false;
      df -= std::log1p(r);
    }
    if (std::isfinite(ip_.upper(j))) {
      const double r = -step / (ip_.upper(j) - x_(j));
      if (!(r > -1.0)) return false;
      df -= std::log1p(r);
    }
  }
  for (int k : blocks) {
    BlockWork& w = work_[k];
    trial_llt_.compute(w.Z + s * dir_.dZ[k]);
    if (trial_llt_.info() != Eigen::Success) return false;
    const double ld = 2.0 * trial_llt_.matrixLLT().diagonal().array().log().sum();
    if (!std::isfinite(ld)) return false;
    df -= ld - w.logdet;
  }
  return std::isfinite(df);
}

StepOutcome Barrier::line_search(double t, double lambda2, const std::vector<int>& vars,
                                 const std::vector<int>& blocks, double& step) {
  const double lambda = std::sqrt(lambda2);
  // Z(x + s·dx) = Z(x) + s·dZ, dZ = −Σ dx_j F_j.
  for (int k : blocks) {
    const IBlock& b = ip_.blocks[k];
    Mat& dZ = dir_.dZ[k];
    dZ.setZero(b.size, b.size);
    for (std::size_t a = 0; a < b.vars.size(); ++a) {
      const double d = dir_.dx(b.vars[a]);
      if (d == 0.0) continue;
      for (const Entry& e : b.F[a]) dZ(e.row, e.col) -= d * e.value;
    }
  }
  double s_bound = kInf;  // largest step the finite bounds allow
  for (int j : vars) {
    if (dir_.dx(j) < 0.0 && std::isfinite(ip_.lower(j))) s_bound = std::min(s_bound, (x_(j) - ip_.lower(j)) / -dir_.dx(j));
    if (dir_.dx(j) > 0.0 && std::isfinite(ip_.upper(j))) s_bound = std::min(s_bound, (ip_.upper(j) - x_(j)) / dir_.dx(j));
  }
  double s = std::min({1.0, 0.99 * s_bound, max_move(vars)});
  const double slope = -lambda2;  // gᵀdx
  const bool armijo = lambda >= kQuadraticRegion;
  const double damped = 1.0 / (1.0 + lambda);  // always feasible and decreasing (Nesterov)
  double df = 0.0;
  for (;;) {
    if (trial(t, s, vars, blocks, df) && (!armijo || df <= kArmijo * s * slope)) break;
    if (armijo && s > damped && s * kBacktrack < damped) {
      s = damped;  // do not backtrack past the step the theory guarantees
      if (trial(t, s, vars, blocks, df) && df < 0.0) break;
    }
    s *= kBacktrack;
    if (s < kMinStep) return StepOutcome::Stalled;
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    for (int j : vars) x_(j) += s * dir_.dx(j);
    bool ok = true;
    for (int k : blocks) ok = refresh_block(k) && ok;
    if (ok) {
      step = s;
      return StepOutcome::Stepped;
    }
    // Rounding between Z + s·dZ and Z(x + s·dx): retreat halfway and retry once.
    for (int j : vars) x_(j) -= 0.5 * s * dir_.dx(j);
    s *= 0.5;
    ok = true;
    for (int k : blocks) ok = refresh_block(k) && ok;
    if (ok) {
      step = s;
      return StepOutcome::Stepped;
    }
    for (int j : vars) x_(j) -= s * dir_.dx(j);
    s *= 0.5;
  }
  for (int k : blocks) refresh_block(k);
  return StepOutcome::Stalled;
}

}  // namespace tsobs::synth::barrier
