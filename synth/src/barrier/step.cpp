#include "step.hpp"

#include <algorithm>
#include <cmath>

namespace tsobs::synth::barrier {
namespace {

// Damped Newton: for λ < 1/4 the full step is feasible and decreases f for a self-concordant
// barrier (Nesterov & Nemirovski); above it, Armijo backtracking. A property of the barrier, not
// a tuning value.
constexpr double kQuadraticRegion = 0.25;

/// tr(A Z) for symmetric A (full) and symmetric Z given by its lower triangle.
double trace_lower(const Mat& A, const Mat& Zlower) {
  const Eigen::Index n = A.rows();
  double d = 0.0, off = 0.0;
  for (Eigen::Index c = 0; c < n; ++c) {
    d += A(c, c) * Zlower(c, c);
    for (Eigen::Index r = c + 1; r < n; ++r) off += A(r, c) * Zlower(r, c);
  }
  return d + 2.0 * off;
}

}  // namespace

double residual_term(const Vec& r, const Vec& x) {
  return (r.cwiseAbs().array() * x.cwiseAbs().array().max(1.0)).maxCoeff();
}

void BlockOrder::sort(std::size_t blocks) {
  if (order.size() != blocks) {
    order.resize(blocks);
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
    last.assign(blocks, kInf);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return last[a] < last[b]; });
}

Barrier::Barrier(const IProblem& ip, const BarrierOptions& opt)
    : ip_(ip), opt_(opt), newton_(ip, opt_), pt_(ip), factors_(ip.blocks.size()) {
  dual_.X.resize(ip.blocks.size());
  dir_.dx = Vec::Zero(ip.nv);
  dir_.dX.resize(ip.blocks.size());
  dir_.dZ.resize(ip.blocks.size());
}

// ---- the primal method ----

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
  if (lambda2 < -opt_.newton_tolerance || !std::isfinite(lambda2)) {
    dir_.dx.setZero();
    return StepOutcome::Singular;
  }
  StepOutcome out = StepOutcome::Centered;
  if (lambda2 / 2.0 > opt_.newton_tolerance) out = line_search(t, lambda2, step);
  dir_.dx.setZero();
  return out;
}

bool Barrier::trial(double t, double s, double& df) {
  const Vec& x = pt_.x();
  df = 0.0;
  for (int j = 0; j < ip_.nv; ++j) {
    const double step = s * dir_.dx(j);
    df += t * ip_.c(j) * step;
    if (std::isfinite(ip_.lower(j))) {
      const double r = step / (x(j) - ip_.lower(j));
      if (!(r > -1.0)) return false;
      df -= std::log1p(r);
    }
    if (std::isfinite(ip_.upper(j))) {
      const double r = -step / (ip_.upper(j) - x(j));
      if (!(r > -1.0)) return false;
      df -= std::log1p(r);
    }
  }
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const BlockPoint& p = pt_.block(k);
    trial_llt_.compute(p.Z + s * dir_.dZ[k]);
    if (trial_llt_.info() != Eigen::Success) return false;
    const double ld = 2.0 * trial_llt_.matrixLLT().diagonal().array().log().sum();
    if (!std::isfinite(ld)) return false;
    df -= ld - p.logdet;
  }
  return std::isfinite(df);
}

StepOutcome Barrier::line_search(double t, double lambda2, double& step) {
  const std::size_t blocks = ip_.blocks.size();
  Vec& x = pt_.x();
  const double lambda = std::sqrt(lambda2);
  // Z(x + s·dx) = Z(x) + s·dZ, dZ = −Σ dx_j F_j.
  for (std::size_t k = 0; k < blocks; ++k) {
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
  for (int j = 0; j < ip_.nv; ++j) {
    if (dir_.dx(j) < 0.0 && std::isfinite(ip_.lower(j))) s_bound = std::min(s_bound, (x(j) - ip_.lower(j)) / -dir_.dx(j));
    if (dir_.dx(j) > 0.0 && std::isfinite(ip_.upper(j))) s_bound = std::min(s_bound, (ip_.upper(j) - x(j)) / dir_.dx(j));
  }
  double s = std::min({1.0, 0.99 * s_bound, max_primal_move()});
  const double slope = -lambda2;  // gᵀdx
  const bool armijo = lambda >= kQuadraticRegion;
  const double damped = 1.0 / (1.0 + lambda);  // always feasible and decreasing (Nesterov)
  double df = 0.0;
  for (;;) {
    if (trial(t, s, df) && (!armijo || df <= opt_.armijo * s * slope)) break;
    if (armijo && s > damped && s * opt_.backtrack < damped) {
      s = damped;  // do not backtrack past the step the theory guarantees
      if (trial(t, s, df) && df < 0.0) break;
    }
    s *= opt_.backtrack;
    if (s < opt_.min_step) return StepOutcome::Stalled;
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    for (int j = 0; j < ip_.nv; ++j) x(j) += s * dir_.dx(j);
    bool ok = true;
    for (std::size_t k = 0; k < blocks; ++k) ok = pt_.refresh_block(k) && ok;
    if (ok) {
      step = s;
      return StepOutcome::Stepped;
    }
    // Rounding between Z + s·dZ and Z(x + s·dx): retreat halfway and retry once.
    for (int j = 0; j < ip_.nv; ++j) x(j) -= 0.5 * s * dir_.dx(j);
    s *= 0.5;
    ok = true;
    for (std::size_t k = 0; k < blocks; ++k) ok = pt_.refresh_block(k) && ok;
    if (ok) {
      step = s;
      return StepOutcome::Stepped;
    }
    for (int j = 0; j < ip_.nv; ++j) x(j) -= s * dir_.dx(j);
    s *= 0.5;
  }
  for (std::size_t k = 0; k < blocks; ++k) pt_.refresh_block(k);
  return StepOutcome::Stalled;
}

// ---- the primal–dual method ----

void Barrier::set_dual(const std::vector<Mat>& X) {
  for (std::size_t k = 0; k < dual_.X.size(); ++k) dual_.X[k] = X[k];
  dual_.wl = Vec::Zero(ip_.nv);
  dual_.wu = Vec::Zero(ip_.nv);
}

void Barrier::init_dual(double mu0) {
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    BlockFactors& f = factors_[k];
    f.S.setIdentity(ip_.blocks[k].size, ip_.blocks[k].size);
    pt_.block(k).llt.solveInPlace(f.S);
    dual_.X[k] = mu0 * f.S;
  }
  const Vec& x = pt_.x();
  dual_.wl = Vec::Zero(ip_.nv);
  dual_.wu = Vec::Zero(ip_.nv);
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) dual_.wl(j) = mu0 / (x(j) - ip_.lower(j));
    if (std::isfinite(ip_.upper(j))) dual_.wu(j) = mu0 / (ip_.upper(j) - x(j));
  }
}

void Barrier::reuse_barrier_matrix(double mu0) {
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) prepare_factors(pt_.block(k), dual_.X[k], factors_[k], xllt_);
  p_ = g_;
  newton_.set_scale(mu0);
}

bool Barrier::pd_matrix() {
  assemble_pd_matrix();
  return factorize();
}

bool Barrier::pd_direction(double sigma_mu, const Direction* affine) {
  const Vec& x = pt_.x();
  Vec rhs = -ip_.c - sigma_mu * p_;
  if (affine) {
    for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
      const IBlock& b = ip_.blocks[k];
      BlockFactors& f = factors_[k];
      // dX_a dZ_a Z⁻¹, kept in C for the dX below (computed once per iteration).
      f.T.noalias() = affine->dX[k] * affine->dZ[k];
      f.C.noalias() = f.T * f.S;
      for (std::size_t a = 0; a < b.vars.size(); ++a) rhs(b.vars[a]) += trace_product(b.F[a], f.C);
    }
    for (int j = 0; j < ip_.nv; ++j) {
      if (std::isfinite(ip_.lower(j))) rhs(j) -= affine->dwl(j) * affine->dx(j) / (x(j) - ip_.lower(j));
      if (std::isfinite(ip_.upper(j))) rhs(j) -= affine->dwu(j) * affine->dx(j) / (ip_.upper(j) - x(j));
    }
  }
  dir_.dx = solve(rhs);
  if (newton_.scale() != 1.0) dir_.dx /= newton_.scale();  // reuse_barrier_matrix: the factor is of B/μ0
  rhs_ = std::move(rhs);
  if (!dir_.dx.allFinite()) return false;
  return direction_from_dx(sigma_mu, affine);
}

bool Barrier::direction_from_dx(double sigma_mu, const Direction* affine) {
  const Vec& x = pt_.x();
  bool finite = true;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockFactors& f = factors_[k];
    const Mat& X = dual_.X[k];
    Mat& dZ = dir_.dZ[k];
    Mat& dX = dir_.dX[k];
    dZ.setZero(b.size, b.size);
    for (std::size_t a = 0; a < b.vars.size(); ++a) {
      const double d = dir_.dx(b.vars[a]);
      if (d == 0.0) continue;
      for (const Entry& e : b.F[a]) {
        dZ(e.row, e.col) -= d * e.value;
        if (e.row != e.col) dZ(e.col, e.row) -= d * e.value;
      }
    }
    if (f.gram) {
      // X dZ Z⁻¹ = R (L⁻¹ dZ R)ᵀ L⁻¹, from the factors B was formed with: B dx = rhs is then
      // the dual feasibility Σ tr(F dX) = −r up to rounding relative to those factors (with
      // X·dZ·Z⁻¹ formed as products the two disagreed by the u/μ of gram_kernel).
      f.T.noalias() = dZ * f.R;
      f.C2.noalias() = f.Li * f.T;
      f.T.noalias() = f.R * f.C2.transpose();
      dX.noalias() = f.T * f.Li;
    } else {
      f.T.noalias() = X * dZ;
      dX.noalias() = f.T * f.S;
    }
    if (affine) dX += f.C;
    f.T = 0.5 * (dX + dX.transpose());  // sym(·) into T: dX must not alias its transpose
    dX = sigma_mu * f.S - X - f.T;
    finite = finite && dX.allFinite();
  }
  const Vec& wl = dual_.wl;
  const Vec& wu = dual_.wu;
  dir_.dwl = Vec::Zero(ip_.nv);
  dir_.dwu = Vec::Zero(ip_.nv);
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) {
      const double z = x(j) - ip_.lower(j);
      const double dz = dir_.dx(j);
      dir_.dwl(j) = sigma_mu / z - wl(j) - wl(j) * dz / z - (affine ? affine->dwl(j) * affine->dx(j) / z : 0.0);
    }
    if (std::isfinite(ip_.upper(j))) {
      const double z = ip_.upper(j) - x(j);
      const double dz = -dir_.dx(j);
      dir_.dwu(j) = sigma_mu / z - wu(j) - wu(j) * dz / z - (affine ? -affine->dwu(j) * affine->dx(j) / z : 0.0);
    }
  }
  return finite && dir_.dwl.allFinite() && dir_.dwu.allFinite();
}

double Barrier::direction_residual_term() {
  const Vec e = newton_.scale() * newton_.multiply(dir_.dx) - rhs_;
  return residual_term(e, pt_.x());
}

void Barrier::exchange_direction(Direction& d) {
  d.dX.resize(dir_.dX.size());
  d.dZ.resize(dir_.dZ.size());
  dir_.swap(d);
}

void Barrier::max_steps(double& ap, double& ad, double cap) {
  const Vec& x = pt_.x();
  ap = cap;
  ad = cap;
  // The bounds first: they are cheap, and every cap they lower saves block tests.
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) {
      if (dir_.dx(j) < 0.0) ap = std::min(ap, (x(j) - ip_.lower(j)) / -dir_.dx(j));
      if (dir_.dwl(j) < 0.0) ad = std::min(ad, dual_.wl(j) / -dir_.dwl(j));
    }
    if (std::isfinite(ip_.upper(j))) {
      if (dir_.dx(j) > 0.0) ap = std::min(ap, (ip_.upper(j) - x(j)) / dir_.dx(j));
      if (dir_.dwu(j) < 0.0) ad = std::min(ad, dual_.wu(j) / -dir_.dwu(j));
    }
  }
  // Blocks in the order of the steps they limited in the previous call, smallest first: the
  // blocks that limit a step tend to limit the next one, and once ap (ad) is down to their
  // value the others pass with one Cholesky test (each eigenvalue problem costs several
  // Choleskys of the block); the steps are the same minimum over the blocks.
  primal_order_.sort(ip_.blocks.size());
  for (int k : primal_order_.order) {
    const BlockPoint& p = pt_.block(k);
    Mat& T = factors_[k].T;
    T = p.Z + ap * dir_.dZ[k];  // lower triangles are what LLT reads
    trial_llt_.compute(T);
    primal_order_.last[k] = kInf;
    if (trial_llt_.info() != Eigen::Success) {
      primal_order_.last[k] = max_step(p.llt, dir_.dZ[k]);
      ap = std::min(ap, primal_order_.last[k]);
    }
  }
  dual_order_.sort(ip_.blocks.size());
  for (int k : dual_order_.order) {
    if (!(ad > 0.0)) break;
    const Mat& X = dual_.X[k];
    Mat& T = factors_[k].T;
    T = X + ad * dir_.dX[k];
    trial_llt_.compute(T);
    dual_order_.last[k] = kInf;
    if (trial_llt_.info() != Eigen::Success) {
      xllt_.compute(X);
      dual_order_.last[k] = xllt_.info() != Eigen::Success ? 0.0 : max_step(xllt_, dir_.dX[k]);
      ad = std::min(ad, dual_order_.last[k]);
    }
  }
}

double Barrier::max_step(const Eigen::LLT<Mat>& llt, const Mat& D) {
  const Mat LiD = llt.matrixL().solve(D);
  const Mat LiDt = LiD.transpose();
  const Mat M = llt.matrixL().solve(LiDt);
  Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues().minCoeff();
  return lmin < 0.0 ? -1.0 / lmin : kInf;
}

double Barrier::complementarity_after(double ap, double ad) const {
  const Vec& x = pt_.x();
  double g = 0.0;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const Mat& X = dual_.X[k];
    const Mat& Z = pt_.block(k).Z;
    // tr((X + ad dX)(Z + ap dZ)) expanded, without forming either sum.
    g += trace_lower(X, Z) + ad * trace_lower(dir_.dX[k], Z) + ap * (X.cwiseProduct(dir_.dZ[k])).sum() +
         ap * ad * (dir_.dX[k].cwiseProduct(dir_.dZ[k])).sum();
  }
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) g += (dual_.wl(j) + ad * dir_.dwl(j)) * (x(j) - ip_.lower(j) + ap * dir_.dx(j));
    if (std::isfinite(ip_.upper(j))) g += (dual_.wu(j) + ad * dir_.dwu(j)) * (ip_.upper(j) - x(j) - ap * dir_.dx(j));
  }
  return g;
}

double Barrier::max_primal_move() const {
  const Vec& x = pt_.x();
  double xmax = 0.0, dmax = 0.0;
  for (int j = 0; j < ip_.nv; ++j) {
    xmax = std::max(xmax, std::abs(x(j)));
    dmax = std::max(dmax, std::abs(dir_.dx(j)));
  }
  return dmax > 0.0 ? opt_.max_move * (1.0 + xmax) / dmax : kInf;
}

bool Barrier::pd_update(double ap, double ad) {
  Vec& x = pt_.x();
  const Vec x0 = x;
  for (int attempt = 0; attempt < 20; ++attempt) {
    x = x0 + ap * dir_.dx;
    bool ok = true;
    for (int j = 0; j < ip_.nv && ok; ++j) ok = x(j) > ip_.lower(j) && x(j) < ip_.upper(j);
    for (std::size_t k = 0; k < ip_.blocks.size() && ok; ++k) ok = pt_.refresh_block(k);
    if (ok) break;
    if (attempt == 19) {
      x = x0;
      for (std::size_t k = 0; k < ip_.blocks.size(); ++k) pt_.refresh_block(k);
      return false;
    }
    ap *= 0.5;
  }
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    Mat& X = dual_.X[k];
    Mat& T = factors_[k].T;
    X += ad * dir_.dX[k];
    T = 0.5 * (X + X.transpose());  // (no aliasing of X with its transpose)
    X = T;
  }
  dual_.wl += ad * dir_.dwl;
  dual_.wu += ad * dir_.dwu;
  return true;
}

// ---- gap measures ----

double Barrier::complementarity() const {
  const Vec& x = pt_.x();
  double g = 0.0;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) g += trace_lower(dual_.X[k], pt_.block(k).Z);
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) g += dual_.wl(j) * (x(j) - ip_.lower(j));
    if (std::isfinite(ip_.upper(j))) g += dual_.wu(j) * (ip_.upper(j) - x(j));
  }
  return g;
}

Vec Barrier::dual_residual() const {
  Vec r = ip_.c - dual_.wl + dual_.wu;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const IBlock& b = ip_.blocks[k];
    for (std::size_t a = 0; a < b.vars.size(); ++a) r(b.vars[a]) += trace_product(b.F[a], dual_.X[k]);
  }
  return r;
}

PdMeasures Barrier::pd_measures() const {
  PdMeasures m;
  m.complementarity = complementarity();
  const Vec r = dual_residual();
  m.dual_residual = r.lpNorm<Eigen::Infinity>();
  m.residual_term = residual_term(r, pt_.x());
  return m;
}

bool Barrier::correct_dual() {
  const Vec r = dual_residual();
  newton_.assemble_dual_metric(dual_);
  if (!factorize()) return false;
  const Vec y = solve(-r);
  if (!y.allFinite()) return false;
  const Vec wl0 = dual_.wl;
  const Vec wu0 = dual_.wu;
  bool inside = true;
  for (std::size_t k = 0; k < ip_.blocks.size() && inside; ++k) {
    const IBlock& b = ip_.blocks[k];
    BlockFactors& f = factors_[k];
    Mat& X = dual_.X[k];
    Mat D = Mat::Zero(b.size, b.size);
    for (std::size_t a = 0; a < b.vars.size(); ++a)
      for (const Entry& e : b.F[a]) {
        D(e.row, e.col) += y(b.vars[a]) * e.value;
        if (e.row != e.col) D(e.col, e.row) += y(b.vars[a]) * e.value;
      }
    f.T.noalias() = D * X;
    f.C2.noalias() = X * f.T;  // X D X into scratch: X must not alias its own product
    X += f.C2;
    f.T = 0.5 * (X + X.transpose());
    X = f.T;
    xllt_.compute(X);
    inside = xllt_.info() == Eigen::Success;
  }
  for (int j = 0; j < ip_.nv && inside; ++j) {
    dual_.wl(j) -= y(j) * wl0(j) * wl0(j);  // lower bound: F = −1, Δw = −y w²
    dual_.wu(j) += y(j) * wu0(j) * wu0(j);  // upper bound: F = +1, Δw = +y w²
    inside = !(wl0(j) > 0.0) || dual_.wl(j) > 0.0;
    inside = inside && (!(wu0(j) > 0.0) || dual_.wu(j) > 0.0);
  }
  return inside;
}

double Barrier::certified_gap() {
  const DualIterate start = dual_;
  double cert = kInf;
  if (correct_dual()) cert = complementarity() + residual_term(dual_residual(), pt_.x());
  dual_ = start;
  return cert;
}

bool Barrier::corrected_dual(DualIterate& out) {
  const DualIterate start = dual_;
  const bool inside = correct_dual();
  out = dual_;
  dual_ = start;
  return inside;
}

void Barrier::centrality(double mu, double& lo, double& hi, int& worst) const {
  lo = kInf;
  hi = 0.0;
  worst = -1;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    const Mat L = pt_.block(k).llt.matrixL();
    const Mat M = L.transpose() * dual_.X[k] * L;
    Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
    const double l = es.eigenvalues().minCoeff() / mu;
    if (l < lo) {
      lo = l;
      worst = static_cast<int>(k);
    }
    hi = std::max(hi, es.eigenvalues().maxCoeff() / mu);
  }
}

void Barrier::save(SavedIterate& st) const {
  st.x = pt_.x();
  st.dual = dual_;
}

void Barrier::restore(const SavedIterate& st) {
  pt_.x() = st.x;
  dual_ = st.dual;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) pt_.refresh_block(k);
}

}  // namespace tsobs::synth::barrier
