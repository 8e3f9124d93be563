// Interval arithmetic with outward rounding (interval.hpp, docs/design.md §11).
#include "tsobs/model/interval.hpp"
#include "tsobs/model/format.hpp"

#include <mpfi.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace tsobs {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double down(double v) { return std::nextafter(v, -kInf); }
double up(double v) { return std::nextafter(v, kInf); }

/// [lo, hi] with each end moved one ulp outwards: the enclosure of a correctly rounded result.
Interval widen(double lo, double hi) {
  if (std::isnan(lo) || std::isnan(hi)) return Interval::whole();
  return {down(lo), up(hi)};
}

/// Scratch MPFI values at 53 bits: the inputs convert exactly and the outputs' ends are doubles
/// already rounded outwards, so converting them back loses nothing.
struct Mpfi {
  mpfi_t a, r;
  mpfr_t t;
  Mpfi() {
    mpfi_init2(a, 53);
    mpfi_init2(r, 53);
    mpfr_init2(t, 53);
  }
  ~Mpfi() {
    mpfi_clear(a);
    mpfi_clear(r);
    mpfr_clear(t);
  }
  Mpfi(const Mpfi&) = delete;
  Mpfi& operator=(const Mpfi&) = delete;
};
Mpfi& scratch() {
  thread_local Mpfi m;
  return m;
}

using MpfiFn = int (*)(mpfi_ptr, mpfi_srcptr);
Interval via_mpfi(MpfiFn fn, const Interval& x) {
  if (!x.bounded()) return Interval::whole();
  Mpfi& m = scratch();
  mpfi_interv_d(m.a, x.lo, x.hi);
  fn(m.r, m.a);
  if (mpfi_nan_p(m.r)) return Interval::whole();
  mpfi_get_left(m.t, m.r);
  const double lo = mpfr_get_d(m.t, MPFR_RNDD);
  mpfi_get_right(m.t, m.r);
  const double hi = mpfr_get_d(m.t, MPFR_RNDU);
  if (std::isnan(lo) || std::isnan(hi)) return Interval::whole();
  return {lo, hi};
}

/// x^y for doubles, rounded in the direction `rnd` (MPFR, correctly rounded).
double pow_rounded(double x, double y, mpfr_rnd_t rnd) {
  Mpfi& m = scratch();
  mpfr_t b, e;
  mpfr_init2(b, 53);
  mpfr_init2(e, 53);
  mpfr_set_d(b, x, MPFR_RNDN);  // exact at 53 bits
  mpfr_set_d(e, y, MPFR_RNDN);
  mpfr_pow(m.t, b, e, rnd);
  mpfr_clear(b);
  mpfr_clear(e);
  return mpfr_get_d(m.t, rnd);
}

Interval point(double v) { return {v, v}; }

}  // namespace

Interval Interval::whole() { return {-kInf, kInf}; }
bool Interval::bounded() const { return std::isfinite(lo) && std::isfinite(hi) && lo <= hi; }
double Interval::mid() const {
  if (lo == hi) return lo;
  const double m = 0.5 * lo + 0.5 * hi;  // halves first: lo + hi may overflow
  return std::min(std::max(m, lo), hi);
}
double Interval::mag() const { return std::max(std::abs(lo), std::abs(hi)); }
double Interval::mig() const {
  if (lo <= 0.0 && hi >= 0.0) return 0.0;
  return std::min(std::abs(lo), std::abs(hi));
}
std::string Interval::str() const {
  return "[" + fmt(lo, kRoundTripDigits) + ", " + fmt(hi, kRoundTripDigits) + "]";
}

Interval hull(const Interval& a, const Interval& b) { return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)}; }

Interval operator+(const Interval& a, const Interval& b) {
  if (!a.bounded() || !b.bounded()) return Interval::whole();
  return widen(a.lo + b.lo, a.hi + b.hi);
}
Interval operator-(const Interval& a, const Interval& b) {
  if (!a.bounded() || !b.bounded()) return Interval::whole();
  return widen(a.lo - b.hi, a.hi - b.lo);
}
Interval operator-(const Interval& a) { return {-a.hi, -a.lo}; }  // exact

Interval operator*(const Interval& a, const Interval& b) {
  if (!a.bounded() || !b.bounded()) return Interval::whole();
  // An exact zero times anything finite is an exact zero: no widening (constants 0 are common).
  if ((a.lo == 0.0 && a.hi == 0.0) || (b.lo == 0.0 && b.hi == 0.0)) return point(0.0);
  const double p[4] = {a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi};
  return widen(*std::min_element(p, p + 4), *std::max_element(p, p + 4));
}

Interval operator/(const Interval& a, const Interval& b) {
  if (!a.bounded() || !b.bounded() || b.contains(0.0)) return Interval::whole();
  if (a.lo == 0.0 && a.hi == 0.0) return point(0.0);
  const double q[4] = {a.lo / b.lo, a.lo / b.hi, a.hi / b.lo, a.hi / b.hi};
  return widen(*std::min_element(q, q + 4), *std::max_element(q, q + 4));
}

Interval pow(const Interval& a, int k) {
  if (!a.bounded()) return Interval::whole();
  if (k == 0) return point(1.0);
  if (k == 1) return a;
  if (k < 0) return point(1.0) / pow(a, -k);
  const double y = static_cast<double>(k);
  if (k % 2 == 1)  // odd: increasing
    return {pow_rounded(a.lo, y, MPFR_RNDD), pow_rounded(a.hi, y, MPFR_RNDU)};
  // even: a function of |a|, increasing in it
  const double m = a.mig(), M = a.mag();
  return {m == 0.0 ? 0.0 : pow_rounded(m, y, MPFR_RNDD), pow_rounded(M, y, MPFR_RNDU)};
}

Interval pow(const Interval& a, const Interval& y) {
  if (!a.bounded() || !y.bounded() || a.lo < 0.0) return Interval::whole();
  if (y.lo == y.hi && y.lo == std::round(y.lo) && std::abs(y.lo) <= 1024.0) return pow(a, static_cast<int>(y.lo));
  if (a.lo == 0.0 && !(y.lo > 0.0)) return Interval::whole();  // 0^y with y <= 0
  // x^y is monotone in x for fixed y and in y for fixed x (x > 0): the extremes over the box
  // are at its corners.
  double lo = kInf, hi = -kInf;
  for (double x : {a.lo, a.hi})
    for (double e : {y.lo, y.hi}) {
      lo = std::min(lo, x == 0.0 ? 0.0 : pow_rounded(x, e, MPFR_RNDD));
      hi = std::max(hi, x == 0.0 ? 0.0 : pow_rounded(x, e, MPFR_RNDU));
    }
  if (std::isnan(lo) || std::isnan(hi)) return Interval::whole();
  return {lo, hi};
}

Interval sqrt(const Interval& a) {
  if (!a.bounded() || a.lo < 0.0) return Interval::whole();
  return {std::max(0.0, down(std::sqrt(a.lo))), up(std::sqrt(a.hi))};
}
Interval exp(const Interval& a) { return via_mpfi(mpfi_exp, a); }
Interval log(const Interval& a) {
  if (!a.bounded() || !(a.lo > 0.0)) return Interval::whole();
  return via_mpfi(mpfi_log, a);
}
Interval sin(const Interval& a) { return via_mpfi(mpfi_sin, a); }
Interval cos(const Interval& a) { return via_mpfi(mpfi_cos, a); }
Interval tan(const Interval& a) { return via_mpfi(mpfi_tan, a); }
Interval tanh(const Interval& a) { return via_mpfi(mpfi_tanh, a); }

Interval abs(const Interval& a) {
  if (!a.bounded()) return Interval::whole();
  return {a.mig(), a.mag()};
}

Interval sign(const Interval& a) {
  if (!a.bounded()) return {-1.0, 1.0};
  if (a.lo > 0.0) return point(1.0);
  if (a.hi < 0.0) return point(-1.0);
  return {-1.0, 1.0};
}

// sinc is even, at most 1, at least −0.21723362821… (its minimum, at the root 4.4934… of
// tan u = u), and decreasing in |u| on [0, π] (its derivative (u cos u − sin u)/u² < 0 there:
// tan u > u on (0, π/2), cos u <= 0 on [π/2, π]). So on |u| in [m, M]:
//   M <= π:  [sinc(M), sinc(m)], each end enclosed by sin([v, v])/[v, v];
//   M > π:   the hull of that on [m, min(M, π)] and of sin(Y)/Y on Y = [max(m, π), M] (0 ∉ Y),
// intersected with [−0.2173, 1].
Interval sinc(const Interval& a) {
  if (!a.bounded()) return {-0.2173, 1.0};
  const double m = a.mig(), M = a.mag();
  const double pi_lo = 3.141592653589793;  // the double below π
  auto at = [](double v) { return v == 0.0 ? point(1.0) : sin(point(v)) / point(v); };
  Interval r;
  const double top = std::min(M, pi_lo);
  if (m <= top) r = {at(top).lo, at(m).hi};
  if (M > pi_lo) {
    const Interval Y{std::max(m, pi_lo), M};
    const Interval tail = sin(Y) / Y;
    r = m <= top ? hull(r, tail) : tail;
  }
  return {std::max(r.lo, -0.2173), std::min(r.hi, 1.0)};
}

// dsinc(u) = Σ_{k>=1} (−1)^k 2k u^{2k−1}/(2k+1)! = −u/3 + u³/30 − u⁵/840 + …: on |u| <= 1 the
// series alternates with decreasing terms, so dsinc(u) = g(u) + R, g(u) = −u/3 + u³/30,
// |R| <= |u|⁵/840; g is decreasing there (g' = −1/3 + u²/10 < 0). Away from 0 the quotient
// (u cos u − sin u)/u² is enclosed directly. An interval across ±1 is split there.
Interval dsinc(const Interval& a) {
  if (!a.bounded()) return Interval::whole();
  auto direct = [](const Interval& x) { return (x * cos(x) - sin(x)) / pow(x, 2); };
  auto g = [](double u) { return point(-u) / point(3.0) + pow(point(u), 3) / point(30.0); };
  auto near0 = [&](const Interval& x) {  // x within [−1, 1]
    const double M = x.mag();
    const Interval rem = pow(point(M), 5) / point(840.0);
    const Interval glo = g(x.hi), ghi = g(x.lo);
    return Interval{glo.lo, ghi.hi} + Interval{-rem.hi, rem.hi};
  };
  Interval r;
  bool any = false;
  auto add = [&](const Interval& part) {
    r = any ? hull(r, part) : part;
    any = true;
  };
  if (a.lo < -1.0) add(direct({a.lo, std::min(a.hi, -1.0)}));
  if (a.hi >= -1.0 && a.lo <= 1.0) add(near0({std::max(a.lo, -1.0), std::min(a.hi, 1.0)}));
  if (a.hi > 1.0) add(direct({std::max(a.lo, 1.0), a.hi}));
  return r;
}

double sinc(double u) { return u == 0.0 ? 1.0 : std::sin(u) / u; }

double dsinc(double u) {
  // Below |u| = 1e-2 the quotient loses ~|log10 u²| digits to cancellation; the series to u⁷
  // has a remainder below u⁹/3991680 < 3e-25 there.
  if (std::abs(u) < 1e-2) {
    const double u2 = u * u;
    return u * (-1.0 / 3.0 + u2 * (1.0 / 30.0 + u2 * (-1.0 / 840.0 + u2 / 45360.0)));
  }
  return (u * std::cos(u) - std::sin(u)) / (u * u);
}

double sign(double u) { return u > 0.0 ? 1.0 : (u < 0.0 ? -1.0 : 0.0); }

}  // namespace tsobs
