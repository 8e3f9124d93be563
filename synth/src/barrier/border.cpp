#include "border.hpp"

#include <new>

namespace tsobs::synth::barrier {

std::vector<int> dense_border(const std::vector<std::vector<int>>& lower, int n, double density, int max_size) {
  std::vector<int> degree(n, 0);
  for (int j = 0; j < n; ++j)
    for (int i : lower[j]) {
      ++degree[j];
      if (i != j) ++degree[i];
    }
  std::vector<int> border;
  for (int j = 0; j < n; ++j)
    if (degree[j] >= density * n) border.push_back(j);
  if (static_cast<int>(border.size()) > max_size || 4 * static_cast<int>(border.size()) > n) return {};
  return border;
}

DenseBorder::DenseBorder(cholmod_common& cm, int ns, int nb) : cm_(cm), ns_(ns), nb_(nb) {
  // Zeroed once: factorize writes the same (pattern) entries every time.
  Bd_ = cholmod_zeros(ns_, nb_, CHOLMOD_REAL, &cm_);
  if (Bd_ == nullptr) throw std::bad_alloc();
}

DenseBorder::~DenseBorder() {
  for (cholmod_dense** d : {&Bd_, &Yd_, &Ybw_, &Ebw_}) cholmod_free_dense(d, &cm_);
}

bool DenseBorder::factorize(const cholmod_sparse& A, cholmod_factor* L) {
  const int* Ap = static_cast<const int*>(A.p);
  const int* Ai = static_cast<const int*>(A.i);
  const double* Ax = static_cast<const double*>(A.x);
  double* bd = static_cast<double*>(Bd_->x);  // zero outside the pattern (constructor)
  Mat S = Mat::Zero(nb_, nb_);
  for (int j = 0; j < nb_; ++j)
    for (int p = Ap[ns_ + j]; p < Ap[ns_ + j + 1]; ++p) {
      const int i = Ai[p];
      if (i < ns_)
        bd[static_cast<std::size_t>(j) * ns_ + i] = Ax[p];
      else
        S(i - ns_, j) = S(j, i - ns_) = Ax[p];  // upper triangle: i − ns <= j
    }
  if (!cholmod_solve2(CHOLMOD_A, L, Bd_, nullptr, &Yd_, nullptr, &Ybw_, &Ebw_, &cm_) || Yd_ == nullptr) return false;
  const Eigen::Map<const Mat> B(bd, ns_, nb_);
  const Eigen::Map<const Mat> Y(static_cast<const double*>(Yd_->x), ns_, nb_);
  S.noalias() -= B.transpose() * Y;
  ldlt_.compute(S);  // reads the lower triangle
  if (ldlt_.info() != Eigen::Success) return false;
  for (int j = 0; j < nb_; ++j)
    if (ldlt_.vectorD()(j) == 0.0) return false;  // a zero pivot, as CHOLMOD reports it
  return true;
}

bool DenseBorder::solve(cholmod_factor* L, cholmod_dense* b_dense, cholmod_dense** X, cholmod_dense** Y_work,
                        cholmod_dense** E_work, double* x) {
  const double* b = static_cast<const double*>(b_dense->x);
  cholmod_dense bs = *b_dense;  // b_s: the leading ns entries of b
  bs.nrow = bs.nzmax = bs.d = static_cast<std::size_t>(ns_);
  if (!cholmod_solve2(CHOLMOD_A, L, &bs, nullptr, X, nullptr, Y_work, E_work, &cm_) || *X == nullptr) return false;
  Eigen::Map<Vec> u(static_cast<double*>((*X)->x), ns_);
  const Eigen::Map<const Mat> B(static_cast<const double*>(Bd_->x), ns_, nb_);
  const Eigen::Map<const Mat> Y(static_cast<const double*>(Yd_->x), ns_, nb_);
  Vec rb = Eigen::Map<const Vec>(b + ns_, nb_);
  rb.noalias() -= B.transpose() * u;
  const Vec xb = ldlt_.solve(rb);
  u.noalias() -= Y * xb;
  for (int k = 0; k < ns_; ++k) x[k] = u(k);
  for (int k = 0; k < nb_; ++k) x[ns_ + k] = xb(k);
  return true;
}

}  // namespace tsobs::synth::barrier
