// The barrier's iterate (docs/design.md §4): the point with its factorised blocks, the dual
// iterate, and the storage exchange of search directions.

#include "workspace.hpp"

#include <cmath>

namespace tsobs::synth::barrier {

bool Barrier::set_point(const Vec& x) {
  x_ = x;
  for (int j = 0; j < ip_.nv; ++j)
    if (!(x(j) > ip_.lower(j) && x(j) < ip_.upper(j))) return false;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k)
    if (!refresh_block(k)) return false;
  return true;
}

double Barrier::value(double t) const {
  double f = t * ip_.c.dot(x_);
  for (const BlockWork& w : work_) f -= w.logdet;
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) f -= std::log(x_(j) - ip_.lower(j));
    if (std::isfinite(ip_.upper(j))) f -= std::log(ip_.upper(j) - x_(j));
  }
  return f;
}

bool Barrier::feasible_without_s(double s) {
  for (BlockWork& w : work_) {
    w.T = w.Z;
    const double delta = 1e-9 * std::max(1.0, w.T.diagonal().cwiseAbs().maxCoeff());
    w.T.diagonal().array() -= 2.0 * s + delta;
    trial_llt_.compute(w.T);
    if (trial_llt_.info() != Eigen::Success) return false;
  }
  return true;
}

void Barrier::set_dual(const std::vector<Mat>& X) {
  for (std::size_t k = 0; k < work_.size(); ++k) work_[k].X = X[k];
  wl_ = Vec::Zero(ip_.nv);
  wu_ = Vec::Zero(ip_.nv);
}

void Barrier::init_dual(double mu0) {
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k) {
    BlockWork& w = work_[k];
    w.S.setIdentity(ip_.blocks[k].size, ip_.blocks[k].size);
    w.llt.solveInPlace(w.S);
    w.X = mu0 * w.S;
  }
  wl_ = Vec::Zero(ip_.nv);
  wu_ = Vec::Zero(ip_.nv);
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) wl_(j) = mu0 / (x_(j) - ip_.lower(j));
    if (std::isfinite(ip_.upper(j))) wu_(j) = mu0 / (ip_.upper(j) - x_(j));
  }
}

void Barrier::save_pd_state(PdState& st) const {
  st.x = x_;
  st.wl = wl_;
  st.wu = wu_;
  st.X.resize(work_.size());
  for (std::size_t k = 0; k < work_.size(); ++k) st.X[k] = work_[k].X;
}

void Barrier::pd_restore(const PdState& st) {
  x_ = st.x;
  for (std::size_t k = 0; k < work_.size(); ++k) {
    work_[k].X = st.X[k];
    refresh_block(k);
  }
  wl_ = st.wl;
  wu_ = st.wu;
}

void Barrier::centrality(double mu, double& lo, double& hi, int& worst) const {
  lo = kInf;
  hi = 0.0;
  worst = -1;
  for (std::size_t k = 0; k < work_.size(); ++k) {
    const BlockWork& w = work_[k];
    const Mat L = w.llt.matrixL();
    const Mat M = L.transpose() * w.X * L;
    Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
    const double l = es.eigenvalues().minCoeff() / mu;
    if (l < lo) {
      lo = l;
      worst = static_cast<int>(k);
    }
    hi = std::max(hi, es.eigenvalues().maxCoeff() / mu);
  }
}

void Barrier::exchange_direction(Direction& d) {
  d.dX.resize(dir_.dX.size());
  d.dZ.resize(dir_.dZ.size());
  dir_.swap(d);
}

bool Barrier::refresh_block(std::size_t k) {
  const IBlock& b = ip_.blocks[k];
  BlockWork& w = work_[k];
  w.Z = b.Z0;
  for (std::size_t a = 0; a < b.vars.size(); ++a) {
    const double xv = x_(b.vars[a]);
    for (const Entry& e : b.F[a]) w.Z(e.row, e.col) -= xv * e.value;
  }
  w.llt.compute(w.Z);
  if (w.llt.info() != Eigen::Success) return false;
  w.logdet = 2.0 * w.llt.matrixLLT().diagonal().array().log().sum();
  return std::isfinite(w.logdet);
}

void Barrier::bound_terms(int j, double& g, double& h) const {
  if (std::isfinite(ip_.lower(j))) {
    const double d = 1.0 / (x_(j) - ip_.lower(j));
    g -= d;
    h += d * d;
  }
  if (std::isfinite(ip_.upper(j))) {
    const double d = 1.0 / (ip_.upper(j) - x_(j));
    g += d;
    h += d * d;
  }
}

}  // namespace tsobs::synth::barrier
