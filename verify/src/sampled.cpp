// simulate --sample-time: continuous plant, discrete observer (docs/design.md §12); see sampled.hpp.
#include "sampled.hpp"
#include "tsobs/model/format.hpp"

#include <cmath>

namespace tsobs::verify::detail {

OdeResult integrate_sampled(const std::function<Vec(const Vec&, const Vec&)>& plant, const DiscreteObserver& observer,
                            const std::function<Vec(double)>& input, const Vec& z0, const std::vector<double>& samples,
                            const OdeSettings& os, const std::function<bool(double, const Vec&)>& stop,
                            const std::vector<Vec>& noise) {
  const Eigen::Index n = z0.size() / 2;
  const double T = observer.sample_time();
  const Mat& C = observer.observer().model().C;
  OdeResult out;
  if (samples.empty()) {
    out.completed = true;
    return out;
  }
  Vec x = z0.head(n), xhat = z0.tail(n);
  auto record = [&](double t) {
    Vec z(2 * n);
    z << x, xhat;
    out.t.push_back(t);
    out.y.push_back(z);
  };
  record(samples[0]);
  for (std::size_t k = 0; k + 1 < samples.size(); ++k) {
    const double t0 = samples[k], t1 = samples[k + 1];
    // The observer advances by whole periods only (the grid is k·T; a shorter last step is the
    // horizon's remainder, not a sample).
    if (t1 - t0 < T * (1.0 - 1e-9)) break;
    const Vec u = input(t0);
    Vec y = C * x;
    if (!noise.empty()) y += noise.at(k);
    const OdeResult seg = integrate_dopri45([&](double, const Vec& xs) { return plant(xs, u); }, t0, x, {t1}, os);
    out.steps += seg.steps;
    out.rejected_steps += seg.rejected_steps;
    if (!seg.completed || !seg.finite || seg.y.empty()) {
      out.finite = false;
      out.message = "plant integration stopped in [" + fmt(t0, 10) + ", " + fmt(t1, 10) + "]: " + seg.message;
      return out;
    }
    xhat = observer.step(xhat, u, y);
    x = seg.y.back();
    record(t1);
    if (stop && stop(t1, out.y.back())) {
      out.finite = false;
      out.message = "stopped at t = " + fmt(t1, 10) + " by the stop condition";
      return out;
    }
  }
  out.completed = true;
  out.message = "completed: " + std::to_string(out.t.size() - 1) + " sample periods of " + fmt(T, 6) + " s (" +
                observer.observer().model().name + ", " + to_string(observer.method()) + " observer), " +
                std::to_string(out.steps) + " plant steps, " + std::to_string(out.rejected_steps) + " rejected";
  return out;
}

}  // namespace tsobs::verify::detail
