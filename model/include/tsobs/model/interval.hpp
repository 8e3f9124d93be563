#pragma once
// Interval arithmetic with outward rounding (docs/design.md §11): the enclosures behind the
// certified premise ranges, the Jacobian box and the β bound of plant files.
//
// Every operation returns an interval that contains the exact result for every point of its
// arguments:
//  - + − × ÷ and sqrt are computed in round-to-nearest and widened by one ulp on each side
//    (IEEE 754 rounds them correctly, so the exact value lies within half an ulp);
//  - sin, cos, tan, exp, log, tanh and real powers come from MPFI (MPFR underneath: correctly
//    rounded in each direction at 53 bits, with the extrema of sin/cos and the poles of tan
//    inside the interval handled);
//  - sinc(u) = sin(u)/u (1 at 0) and its derivative have their own enclosures (interval.cpp).
// An operation outside its domain (log of a negative, a division by an interval containing 0,
// sqrt of a negative) returns the whole line: the caller sees an unbounded result and refuses
// it. Nothing here is NaN.

#include <string>

namespace tsobs {

struct Interval {
  double lo = 0.0;
  double hi = 0.0;

  Interval() = default;
  Interval(double v) : lo(v), hi(v) {}  // NOLINT: a point is an interval
  Interval(double l, double h) : lo(l), hi(h) {}

  static Interval whole();
  bool bounded() const;           ///< both ends finite
  bool contains(double v) const { return lo <= v && v <= hi; }
  double width() const { return hi - lo; }
  double mid() const;             ///< a point inside (for a bounded interval)
  double mag() const;             ///< max |v|
  double mig() const;             ///< min |v| (0 when 0 is inside)
  std::string str() const;
};

Interval hull(const Interval& a, const Interval& b);

Interval operator+(const Interval& a, const Interval& b);
Interval operator-(const Interval& a, const Interval& b);
Interval operator-(const Interval& a);
Interval operator*(const Interval& a, const Interval& b);
Interval operator/(const Interval& a, const Interval& b);

/// a^k for an integer k (even powers are >= 0, 0 inside a negative power: the whole line).
Interval pow(const Interval& a, int k);
/// a^y for a real exponent interval y; a must be >= 0 (a > 0 when y can be <= 0).
Interval pow(const Interval& a, const Interval& y);
Interval sqrt(const Interval& a);
Interval exp(const Interval& a);
Interval log(const Interval& a);
Interval sin(const Interval& a);
Interval cos(const Interval& a);
Interval tan(const Interval& a);
Interval tanh(const Interval& a);
Interval abs(const Interval& a);
/// The Clarke generalised derivative of |u|: [−1, 1] when 0 is inside, else ±1.
Interval sign(const Interval& a);
/// sin(u)/u, 1 at 0.
Interval sinc(const Interval& a);
/// d/du sinc(u) = (u cos u − sin u)/u², 0 at 0.
Interval dsinc(const Interval& a);

/// The point versions of the removable singularities (exact at 0, accurate near it).
double sinc(double u);
double dsinc(double u);
/// sign(u) with sign(0) = 0 (an element of the Clarke derivative of |u| at 0).
double sign(double u);

}  // namespace tsobs
