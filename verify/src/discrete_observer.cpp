// The discrete observer (docs/design.md §12). The stage arithmetic is written out component by
// component in a fixed order: the generated C code (codegen/) repeats it operation by operation.
#include "tsobs/verify/discrete_observer.hpp"
#include "tsobs/model/format.hpp"

#include <cmath>
#include <stdexcept>

namespace tsobs::verify {

const char* to_string(DiscreteMethod m) { return m == DiscreteMethod::Euler ? "euler" : "rk4"; }

DiscreteMethod parse_discrete_method(const std::string& s, const std::string& field) {
  if (s == "euler") return DiscreteMethod::Euler;
  if (s == "rk4") return DiscreteMethod::Rk4;
  throw std::invalid_argument(field + ": expected euler or rk4, got '" + s + "'");
}

void validate_sample_time(double T, const std::string& field) {
  if (!(std::isfinite(T) && T > 0.0))
    throw std::invalid_argument(field + ": expected a finite sample time > 0 [s], got " + fmt(T, kRoundTripDigits));
}

DiscreteObserver::DiscreteObserver(const TSModel& model, const GainsFile& gains, double sample_time,
                                   DiscreteMethod method)
    : observer_(model, gains), T_(sample_time), method_(method) {
  validate_sample_time(sample_time);
}

Vec DiscreteObserver::step(const Vec& xhat, const Vec& u, const Vec& y) const {
  const Eigen::Index n = xhat.size();
  const Vec k1 = observer_.rhs(xhat, u, y);
  Vec next(n);
  if (method_ == DiscreteMethod::Euler) {
    for (Eigen::Index a = 0; a < n; ++a) next(a) = xhat(a) + T_ * k1(a);
    return next;
  }
  // Classical RK4 with u and y frozen at the start of the period.
  const double h2 = 0.5 * T_;
  const double h6 = T_ / 6.0;
  Vec stage(n);
  for (Eigen::Index a = 0; a < n; ++a) stage(a) = xhat(a) + h2 * k1(a);
  const Vec k2 = observer_.rhs(stage, u, y);
  for (Eigen::Index a = 0; a < n; ++a) stage(a) = xhat(a) + h2 * k2(a);
  const Vec k3 = observer_.rhs(stage, u, y);
  for (Eigen::Index a = 0; a < n; ++a) stage(a) = xhat(a) + T_ * k3(a);
  const Vec k4 = observer_.rhs(stage, u, y);
  for (Eigen::Index a = 0; a < n; ++a) next(a) = xhat(a) + h6 * (((k1(a) + 2.0 * k2(a)) + 2.0 * k3(a)) + k4(a));
  return next;
}

}  // namespace tsobs::verify
