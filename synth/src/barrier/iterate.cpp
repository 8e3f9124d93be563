#include "iterate.hpp"

#include <algorithm>
#include <cmath>

namespace tsobs::synth::barrier {

bool PrimalIterate::set(const Vec& x) {
  x_ = x;
  for (int j = 0; j < ip_.nv; ++j)
    if (!(x(j) > ip_.lower(j) && x(j) < ip_.upper(j))) return false;
  for (std::size_t k = 0; k < ip_.blocks.size(); ++k)
    if (!refresh_block(k)) return false;
  return true;
}

bool PrimalIterate::refresh_block(std::size_t k) {
  const IBlock& b = ip_.blocks[k];
  BlockPoint& p = blocks_[k];
  p.Z = b.Z0;
  for (std::size_t a = 0; a < b.vars.size(); ++a) {
    const double xv = x_(b.vars[a]);
    for (const Entry& e : b.F[a]) p.Z(e.row, e.col) -= xv * e.value;
  }
  p.llt.compute(p.Z);
  if (p.llt.info() != Eigen::Success) return false;
  p.logdet = 2.0 * p.llt.matrixLLT().diagonal().array().log().sum();
  return std::isfinite(p.logdet);
}

double PrimalIterate::value(double t) const {
  double f = t * ip_.c.dot(x_);
  for (const BlockPoint& p : blocks_) f -= p.logdet;
  for (int j = 0; j < ip_.nv; ++j) {
    if (std::isfinite(ip_.lower(j))) f -= std::log(x_(j) - ip_.lower(j));
    if (std::isfinite(ip_.upper(j))) f -= std::log(ip_.upper(j) - x_(j));
  }
  return f;
}

void PrimalIterate::bound_terms(int j, double& g, double& h) const {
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

bool PrimalIterate::feasible_without_s(double s) const {
  Mat T;
  Eigen::LLT<Mat> llt;
  for (const BlockPoint& p : blocks_) {
    T = p.Z;
    const double delta = 1e-9 * std::max(1.0, T.diagonal().cwiseAbs().maxCoeff());
    T.diagonal().array() -= 2.0 * s + delta;
    llt.compute(T);
    if (llt.info() != Eigen::Success) return false;
  }
  return true;
}

void prepare_factors(const BlockPoint& p, const Mat& X, BlockFactors& f, Eigen::LLT<Mat>& scratch) {
  const Eigen::Index n = p.Z.rows();
  f.Li.setIdentity(n, n);
  p.llt.matrixL().solveInPlace(f.Li);
  f.S.noalias() = f.Li.transpose() * f.Li;
  scratch.compute(X);
  f.gram = scratch.info() == Eigen::Success;
  if (f.gram) {
    f.R = scratch.matrixL();
    f.Rt = f.R.transpose();
  }
}

}  // namespace tsobs::synth::barrier
