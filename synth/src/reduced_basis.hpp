#pragma once
// Private to tsobs_synth: the bases of the projection lemma for a rule block whose gain term is
// −He(U W V) with U = [I_n; 0] and V = [C, 0] (reduced.hpp), shared by the reduced formulation
// (reduced.cpp) and the gain recovery (gain_recovery.cpp).

#include "tsobs/model/format.hpp"
#include "tsobs/synth/conditions.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace tsobs::synth::detail {

/// Throws std::invalid_argument naming why W cannot be eliminated (reduced.hpp).
inline void check_applicable(const DesignSettings& s) {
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

/// The SVD C = left·diag(sigma)·rangeᵀ split at the rank: `range` spans range(Cᵀ), `kernel` is
/// an orthonormal basis of ker C. Rank by the usual threshold max(p, n)·eps·σ_max.
struct CSplit {
  Mat range;   ///< n × rank
  Mat kernel;  ///< n × (n − rank)
  Vec sigma;   ///< the rank nonzero singular values
  Mat left;    ///< p × rank: the left singular vectors of sigma
};

inline CSplit split_c(const Mat& C) {
  const int n = static_cast<int>(C.cols());
  CSplit out;
  if (C.rows() == 0) {
    out.range = Mat::Zero(n, 0);
    out.kernel = Mat::Identity(n, n);
    out.sigma = Vec::Zero(0);
    out.left = Mat::Zero(0, 0);
    return out;
  }
  Eigen::JacobiSVD<Mat> svd(C, Eigen::ComputeFullV | Eigen::ComputeThinU);
  const Vec& s = svd.singularValues();
  const double tol = std::max(C.rows(), C.cols()) * std::numeric_limits<double>::epsilon() *
                     (s.size() ? s(0) : 0.0);
  int rank = 0;
  while (rank < s.size() && s(rank) > tol) ++rank;
  out.range = svd.matrixV().leftCols(rank);
  out.kernel = svd.matrixV().rightCols(n - rank);
  out.sigma = s.head(rank);
  out.left = svd.matrixU().leftCols(rank);
  return out;
}

/// blkdiag(top, I_{size − n}).
inline Mat blkdiag_identity(const Mat& top, int size) {
  const int n = static_cast<int>(top.rows());
  Mat N = Mat::Zero(size, top.cols() + (size - n));
  // Empty blocks are skipped: Eigen forms a block's address as data + offset, and data is null
  // for an empty matrix (clang's UBSan reports the offset).
  if (n > 0 && top.cols() > 0) N.topLeftCorner(n, top.cols()) = top;
  if (size > n) N.bottomRightCorner(size - n, size - n).setIdentity();
  return N;
}

}  // namespace tsobs::synth::detail
