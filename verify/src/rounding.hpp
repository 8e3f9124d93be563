#pragma once
// The rounding-aware arithmetic of verify's proofs (docs/design.md §6.1), shared by the continuous
// certificate (certify.cpp) and the sample-period certificate (sample_period.cpp): matrices carried
// with an entrywise bound of their distance to the exact real matrix, and the proof that such a
// matrix is negative definite (Rump's Cholesky test, prove_positive_definite in certify.hpp).
// Private to verify/.

#include "tsobs/verify/certify.hpp"

#include <limits>
#include <string>

namespace tsobs::verify::detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// Unit roundoff u = 2^-53 of round-to-nearest double arithmetic (Higham's u, Rump's eps).
inline constexpr double kU = std::numeric_limits<double>::epsilon() / 2.0;
/// Smallest positive subnormal: the absolute error of a product in the underflow range is <= η/2.
inline constexpr double kEta = std::numeric_limits<double>::denorm_min();
/// The bounds below are themselves evaluated in floating point (nonnegative sums and products,
/// at most a few thousand operations, relative error < 1e-12); enlarging them by 1e-6 relative
/// covers that, so each computed bound is a true upper bound.
inline constexpr double kBoundSafety = 1.0 + 1e-6;

/// γ_k = k u / (1 − k u) (Higham 2002, Lemma 3.1).
double gamma_k(int k);

/// A computed matrix together with an entrywise bound of its distance to the exact one.
struct Tracked {
  Mat v;  ///< computed value
  Mat r;  ///< |exact − v| <= r entrywise
};

/// A matrix that is exactly what the theorem talks about (model data, stored gains, P̃).
Tracked exact(const Mat& m);
Tracked transpose(const Tracked& x);
/// Z = fl(X Y) by explicit dot products (any summation order is covered by the bound).
/// exact XY − fl(X̂Ŷ) = (X̂Ŷ − fl(X̂Ŷ)) + dX Ŷ + X̂ dY + dX dY, and
/// |X̂Ŷ − fl(X̂Ŷ)| <= γ_k |X̂||Ŷ| + k η (Higham 2002, Eq. 3.13, plus the underflow term).
Tracked mul(const Tracked& x, const Tracked& y);
/// Z = fl(X + sign·Y): |fl(a + b) − (a + b)| <= u |a + b| <= u (|a| + |b|) (additions are exact
/// in the underflow range, so no η term).
Tracked add(const Tracked& x, const Tracked& y, double sign = 1.0);

/// A scalar known up to an error: exact s ∈ [value − err, value + err].
struct Scalar {
  double value;
  double err;
};
/// Z = fl(ŝ X̂): exact sX − fl(ŝX̂) = (ŝX̂ − fl(ŝX̂)) + ŝ dX + ds X̂ + ds dX.
Tracked scale(const Scalar& s, const Tracked& x);
/// [a, b; c, d].
Tracked block2x2(const Tracked& a, const Tracked& b, const Tracked& c, const Tracked& d);
/// fl((X + Xᵀ)/2): exactly symmetric (fl(a + b) is commutative), and equal to the exact X when
/// the exact X is symmetric (as AᵀPA is, though its computed value need not be).
Tracked symmetric_part(const Tracked& x);

/// Rump's shift for S (the c of prove_positive_definite), without running the Cholesky test.
double rump_shift(const Mat& S, double extra);

/// Proves the exact matrix behind `m` negative definite: λ_max of the computed block, and
/// prove_positive_definite(−m.v, ‖m.r‖_F) (‖exact − computed‖₂ <= ‖R‖_F). The proof bound is the
/// shift used (or that would have been used, when the test fails); a non-finite block has
/// λ_max = NaN and an infinite bound.
BlockCheck check_negative_definite(const std::string& name, const Tracked& m);

}  // namespace tsobs::verify::detail
