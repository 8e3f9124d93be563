#pragma once
// The discrete observer (docs/design.md §12): the continuous observer of observer.hpp advanced
// over one sample period T with u and y held at the values measured at the start of the period
// (zero-order hold),
//   euler   x̂_{k+1} = x̂_k + T·F(x̂_k, u_k, y_k)
//   rk4     classical Runge–Kutta on x̂' = F(x̂, u_k, y_k) over [kT, (k+1)T].
// One definition for `tsobs estimate`, `simulate --sample-time`, the sample-period certificate
// (sample_period.hpp) and the generated C code (codegen/), which repeats these operations in the
// same order.

#include "tsobs/verify/observer.hpp"

#include <string>

namespace tsobs::verify {

enum class DiscreteMethod { Euler, Rk4 };
/// "euler" | "rk4".
const char* to_string(DiscreteMethod m);
/// Throws std::invalid_argument "<field>: expected euler or rk4, got 'x'".
DiscreteMethod parse_discrete_method(const std::string& s, const std::string& field = "method");
/// Throws std::invalid_argument "<field>: expected a finite sample time > 0 [s], got ..." unless
/// T is finite and > 0.
void validate_sample_time(double T, const std::string& field = "sample_time");

class DiscreteObserver {
 public:
  /// Throws std::invalid_argument naming the field (see Observer, validate_sample_time).
  DiscreteObserver(const TSModel& model, const GainsFile& gains, double sample_time, DiscreteMethod method);

  /// x̂_{k+1} from x̂_k, with u_k and y_k held over the period.
  Vec step(const Vec& xhat, const Vec& u, const Vec& y) const;

  double sample_time() const { return T_; }
  DiscreteMethod method() const { return method_; }
  const Observer& observer() const { return observer_; }

 private:
  Observer observer_;
  double T_;
  DiscreteMethod method_;
};

}  // namespace tsobs::verify
