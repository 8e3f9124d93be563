// Parameter robustness of a design by re-proof on rebuilt models (robustness.hpp).
#include "tsobs/pipeline/robustness.hpp"

#include "tsobs/model/format.hpp"
#include "tsobs/model/parameters.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace tsobs::pipeline {

void RobustnessSettings::validate() const {
  if (!(max_relative > 0.0 && max_relative <= 1.0))
    throw std::invalid_argument("robustness setting 'max_relative' must be in (0, 1], got " + fmt(max_relative));
  if (bisection_steps < 1 || bisection_steps > 40)
    throw std::invalid_argument("robustness setting 'bisection_steps' must be in [1, 40], got " + std::to_string(bisection_steps));
  if (!(time_limit_s > 0.0) || !std::isfinite(time_limit_s))
    throw std::invalid_argument("robustness setting 'time_limit_s' must be positive and finite, got " + fmt(time_limit_s));
}

Robustness parameter_robustness(const TSModel& model, const GainsFile& gains, const verify::CertifySettings& certify,
                                const RobustnessSettings& s) {
  s.validate();
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  Robustness out;
  verify::CertifySettings cs = certify;
  cs.other_model = true;
  cs.random_combinations = 0;  // information only, not part of the verdict
  {
    verify::CertifySettings own = certify;
    own.random_combinations = 0;
    out.observer = verify::certify(model, gains, own).covers_observer;
  }
  // Whether the design is proved with parameter `name` at `value`; `why` says why not.
  auto proved = [&](const std::string& name, double value, std::string& why) {
    ++out.proofs;
    try {
      const TSModel m = with_parameter(model, name, value);
      const verify::Certificate c = verify::certify(m, gains, cs);
      if (c.verdict != verify::Verdict::Verified) {
        why = "the LMI is not proved (" + std::string(verify::to_string(c.verdict)) + ")";
        return false;
      }
      if (out.observer && !c.covers_observer) {
        why = "the LMI holds but the observer guarantee does not (" + c.guarantee + ")";
        return false;
      }
      return true;
    } catch (const std::invalid_argument& e) {
      why = std::string("the model cannot be rebuilt (") + e.what() + ")";
      return false;
    }
  };
  for (const auto& [name, value] : model_parameters(model)) {
    ParameterMargin pm;
    pm.name = name;
    pm.value = value;
    for (int dir : {-1, +1}) {
      double lo = 0.0, hi = s.max_relative;
      std::string why;
      if (elapsed() > s.time_limit_s) {
        out.complete = false;
        (dir < 0 ? pm.down_reason : pm.up_reason) = "not searched (time limit)";
        continue;
      }
      if (value == 0.0) {  // a relative change of 0 is no change
        (dir < 0 ? pm.down_reason : pm.up_reason) = "the parameter is 0: no relative change";
        continue;
      }
      if (proved(name, value * (1.0 + dir * hi), why)) {
        (dir < 0 ? pm.down : pm.up) = hi;
        (dir < 0 ? pm.down_at_limit : pm.up_at_limit) = true;
        continue;
      }
      std::string first_fail = why;
      for (int k = 0; k < s.bisection_steps && elapsed() <= s.time_limit_s; ++k) {
        const double mid = 0.5 * (lo + hi);
        std::string w;
        if (proved(name, value * (1.0 + dir * mid), w)) {
          lo = mid;
        } else {
          hi = mid;
          first_fail = w;
        }
      }
      (dir < 0 ? pm.down : pm.up) = lo;
      (dir < 0 ? pm.down_reason : pm.up_reason) = "at " + fmt(100.0 * hi, 4) + " %: " + first_fail;
    }
    out.parameters.push_back(pm);
  }
  out.time_s = elapsed();
  return out;
}

}  // namespace tsobs::pipeline
