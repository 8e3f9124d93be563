#pragma once
// Private to tsobs_verify: floating-point matrix arithmetic that carries an a-priori entrywise
// bound of its distance to the exact result (standard model of floating-point arithmetic, Higham
// 2002 §2.2 and §3.5), for the proofs of certify.cpp, the dual certificates of
// lmi_certificate.cpp and the sample-period certificate of sample_period.cpp (docs/design.md
// §6.1, §12.3); and the proof that such a matrix is negative definite (Rump's test, rump.cpp).

#include "tsobs/verify/certify.hpp"  // BlockCheck, prove_positive_definite

#include <Eigen/Dense>

#include <limits>
#include <string>

namespace tsobs::verify::detail {

using Mat = Eigen::MatrixXd;

/// Unit roundoff u = 2^-53 of round-to-nearest double arithmetic (Higham's u, Rump's eps).
constexpr double kU = std::numeric_limits<double>::epsilon() / 2.0;
/// Smallest positive subnormal: the absolute error of a product in the underflow range is <= η/2.
constexpr double kEta = std::numeric_limits<double>::denorm_min();
/// The bounds below are themselves evaluated in floating point (nonnegative sums and products,
/// at most a few thousand operations, relative error < 1e-12); enlarging them by 1e-6 relative
/// covers that, so each computed bound is a true upper bound.
constexpr double kBoundSafety = 1.0 + 1e-6;

/// γ_k = k u / (1 − k u) (Higham 2002, Lemma 3.1).
inline double gamma_k(int k) {
  const double ku = static_cast<double>(k) * kU;
  return ku / (1.0 - ku);
}

/// A computed matrix together with an entrywise bound of its distance to the exact one.
struct Tracked {
  Mat v;  ///< computed value
  Mat r;  ///< |exact − v| <= r entrywise
};

inline Tracked exact(const Mat& m) { return {m, Mat::Zero(m.rows(), m.cols())}; }

inline Tracked transpose(const Tracked& x) { return {x.v.transpose(), x.r.transpose()}; }

/// Z = fl(X Y) by explicit dot products (any summation order is covered by the bound).
/// exact XY − fl(X̂Ŷ) = (X̂Ŷ − fl(X̂Ŷ)) + dX Ŷ + X̂ dY + dX dY, and
/// |X̂Ŷ − fl(X̂Ŷ)| <= γ_k |X̂||Ŷ| + k η (Higham 2002, Eq. 3.13, plus the underflow term).
inline Tracked mul(const Tracked& x, const Tracked& y) {
  const Eigen::Index rows = x.v.rows(), cols = y.v.cols(), k = x.v.cols();
  Mat z(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) {
      double s = 0.0;
      for (Eigen::Index l = 0; l < k; ++l) s += x.v(i, l) * y.v(l, j);
      z(i, j) = s;
    }
  const Mat ax = x.v.cwiseAbs(), ay = y.v.cwiseAbs();
  Mat r = gamma_k(static_cast<int>(k)) * (ax * ay) + x.r * ay + ax * y.r + x.r * y.r;
  r.array() += static_cast<double>(k) * kEta;
  return {z, r};
}

/// Z = fl(X + sign·Y): |fl(a + b) − (a + b)| <= u |a + b| <= u (|a| + |b|) (additions are exact
/// in the underflow range, so no η term).
inline Tracked add(const Tracked& x, const Tracked& y, double sign = 1.0) {
  Mat z = x.v + sign * y.v;
  Mat r = kU * (x.v.cwiseAbs() + y.v.cwiseAbs()) + x.r + y.r;
  return {z, r};
}

/// A scalar known up to an error: exact s ∈ [value − err, value + err].
struct Scalar {
  double value;
  double err;
};

/// Z = fl(ŝ X̂): exact sX − fl(ŝX̂) = (ŝX̂ − fl(ŝX̂)) + ŝ dX + ds X̂ + ds dX.
inline Tracked scale(const Scalar& s, const Tracked& x) {
  Mat z = s.value * x.v;
  const Mat ax = x.v.cwiseAbs();
  Mat r = kU * std::abs(s.value) * ax + std::abs(s.value) * x.r + s.err * (ax + x.r);
  r.array() += kEta;
  return {z, r};
}

inline Tracked block2x2(const Tracked& a, const Tracked& b, const Tracked& c, const Tracked& d) {
  const Eigen::Index n1 = a.v.rows(), n2 = d.v.rows();
  Tracked m{Mat(n1 + n2, n1 + n2), Mat(n1 + n2, n1 + n2)};
  m.v << a.v, b.v, c.v, d.v;
  m.r << a.r, b.r, c.r, d.r;
  return m;
}

/// fl((X + Xᵀ)/2): exactly symmetric (fl(a + b) is commutative), and equal to the exact X when
/// the exact X is symmetric (as AᵀPA is, though its computed value need not be).
inline Tracked symmetric_part(const Tracked& x) { return scale({0.5, 0.0}, add(x, transpose(x))); }

/// Rump's shift for S (the c of prove_positive_definite), without running the Cholesky test.
double rump_shift(const Mat& S, double extra);

/// Proves the exact matrix behind `m` negative definite: λ_max of the computed block, and
/// prove_positive_definite(−m.v, ‖m.r‖_F) (‖exact − computed‖₂ <= ‖R‖_F). The proof bound is the
/// shift used (or that would have been used, when the test fails); a non-finite block has
/// λ_max = NaN and an infinite bound.
BlockCheck check_negative_definite(const std::string& name, const Tracked& m);

}  // namespace tsobs::verify::detail
