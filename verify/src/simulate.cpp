// Simulation of plant and observer together (docs/design.md §2, §6.4–5): adaptive Dormand–Prince
// 5(4), the relative error of Eq 37, decay rate, domain membership, CSV and gnuplot plots,
// Monte Carlo over initial errors. Depends on model/ only (never synth/).

#include "tsobs/verify/simulate.hpp"
#include "tsobs/verify/observer.hpp"
#include "sampled.hpp"
#include "tsobs/verify/log_csv.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/model/gains_file.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace tsobs::verify {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kEps = std::numeric_limits<double>::epsilon();
/// A state norm beyond this is a blow-up: no plant of interest lives at 1e12.
constexpr double kBlowUp = 1e12;

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Dormand–Prince 5(4)
// ---------------------------------------------------------------------------------------------
void OdeSettings::validate() const {
  if (!finite_positive(rel_tol)) throw std::invalid_argument("rel_tol must be finite and > 0, got " + fmt(rel_tol, 4));
  if (!(std::isfinite(abs_tol) && abs_tol >= 0.0))
    throw std::invalid_argument("abs_tol must be finite and >= 0, got " + fmt(abs_tol, 4));
  if (rel_tol < 10.0 * kEps && abs_tol == 0.0)
    throw std::invalid_argument("rel_tol must be >= 10 eps when abs_tol = 0, got " + fmt(rel_tol, 4));
  if (!finite_positive(max_step)) throw std::invalid_argument("max_step must be finite and > 0, got " + fmt(max_step, 4));
  if (!(std::isfinite(initial_step) && initial_step >= 0.0))
    throw std::invalid_argument("initial_step must be finite and >= 0, got " + fmt(initial_step, 4));
  if (max_steps <= 0) throw std::invalid_argument("max_steps must be positive, got " + std::to_string(max_steps));
}

namespace {

/// The integrator behind integrate_dopri45 and integrate_dopri45_piecewise. f gets the index of
/// the next sample not yet reached (the piece (sample_{k-1}, sample_k] the step lies in); with
/// `restart`, k1 is evaluated anew on the next piece after every landing on a sample instead of
/// being taken from the last stage (FSAL), so that f may jump at the samples.
OdeResult dopri45_core(const std::function<Vec(double, const Vec&, std::size_t)>& f, double t0, const Vec& y0,
                       const std::vector<double>& sample_times, const OdeSettings& settings,
                       const std::function<bool(double, const Vec&)>& stop, bool restart) {
  settings.validate();
  if (!f) throw std::invalid_argument("integrate_dopri45: f is empty");
  if (!std::isfinite(t0)) throw std::invalid_argument("integrate_dopri45: t0 must be finite");
  if (!y0.allFinite()) throw std::invalid_argument("integrate_dopri45: y0 has non-finite entries");
  for (std::size_t k = 0; k < sample_times.size(); ++k) {
    if (!std::isfinite(sample_times[k]) || sample_times[k] < t0 || (k > 0 && sample_times[k] < sample_times[k - 1]))
      throw std::invalid_argument("integrate_dopri45: sample_times must be finite, >= t0 and non-decreasing (entry " +
                                  std::to_string(k) + ")");
  }

  // Butcher tableau (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Table II.5.2). The 5th-order
  // weights equal the last row (FSAL: k7 of a step is k1 of the next); e = b − b̂ gives the error.
  constexpr double a21 = 1.0 / 5;
  constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
  constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
  constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
  constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                   a65 = -5103.0 / 18656;
  constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
  constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                   e6 = 22.0 / 525, e7 = -1.0 / 40;
  constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;

  OdeResult out;
  const Eigen::Index n = y0.size();
  const double rtol = settings.rel_tol, atol = settings.abs_tol;
  auto err_norm = [&](const Vec& y, const Vec& yn, const Vec& err) {
    double s = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double sc = atol + rtol * std::max(std::abs(y(i)), std::abs(yn(i)));
      const double q = err(i) / sc;
      s += q * q;
    }
    return n > 0 ? std::sqrt(s / static_cast<double>(n)) : 0.0;
  };

  double t = t0;
  Vec y = y0;
  std::size_t idx = 0;
  auto record_reached = [&]() {
    while (idx < sample_times.size() && sample_times[idx] <= t) {
      out.t.push_back(sample_times[idx]);
      out.y.push_back(y);
      ++idx;
    }
  };
  record_reached();
  Vec k1 = f(t, y, idx);
  if (k1.size() != n) throw std::invalid_argument("integrate_dopri45: f returns a vector of the wrong size");
  if (!k1.allFinite()) {
    out.finite = false;
    out.message = "f(t0, y0) is not finite";
    return out;
  }

  // Initial step (Hairer, Nørsett & Wanner, §II.4, "starting step size").
  double h = settings.initial_step;
  if (h == 0.0) {
    auto scaled = [&](const Vec& v) {
      double s = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) {
        const double q = v(i) / (atol + rtol * std::abs(y(i)));
        s += q * q;
      }
      return n > 0 ? std::sqrt(s / static_cast<double>(n)) : 0.0;
    };
    const double d0 = scaled(y), d1 = scaled(k1);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = std::min(h0, settings.max_step);
    const Vec f1 = f(t + h0, y + h0 * k1, idx);
    const double d2 = f1.allFinite() ? scaled(f1 - k1) / h0 : std::numeric_limits<double>::infinity();
    const double dm = std::max(d1, d2);
    const double h1 = dm <= 1e-15 ? std::max(1e-6, h0 * 1e-3) : std::pow(0.01 / dm, 0.2);
    h = std::min(100.0 * h0, h1);
    if (!(h > 0.0) || !std::isfinite(h)) h = 1e-6;
  }
  h = std::min(h, settings.max_step);

  bool last_rejected = false;
  while (idx < sample_times.size()) {
    if (out.steps + out.rejected_steps >= settings.max_steps) {
      out.message = "stopped at t = " + fmt(t, 10) + ": more than " + std::to_string(settings.max_steps) + " steps";
      return out;
    }
    const double target = sample_times[idx];
    double step = std::min(h, settings.max_step);
    bool land = false;
    if (t + step >= target) {
      step = target - t;
      land = true;
    } else if (t + 2.0 * step > target) {
      step = 0.5 * (target - t);  // two equal steps instead of one long and one sliver
    }
    if (step <= 16.0 * kEps * std::max(1.0, std::abs(t))) {
      out.finite = false;
      out.message = "stopped at t = " + fmt(t, 10) + ": step size underflow (h = " + fmt(step, 4) + ")";
      return out;
    }
    const Vec k2 = f(t + c2 * step, y + step * (a21 * k1), idx);
    const Vec k3 = f(t + c3 * step, y + step * (a31 * k1 + a32 * k2), idx);
    const Vec k4 = f(t + c4 * step, y + step * (a41 * k1 + a42 * k2 + a43 * k3), idx);
    const Vec k5 = f(t + c5 * step, y + step * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4), idx);
    const Vec k6 = f(t + step, y + step * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5), idx);
    const Vec yn = y + step * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    const double tn = land ? target : t + step;
    const Vec k7 = f(tn, yn, idx);
    const Vec errv = step * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
    double err = err_norm(y, yn, errv);
    if (!std::isfinite(err) || !yn.allFinite() || !k7.allFinite()) err = std::numeric_limits<double>::infinity();

    if (err <= 1.0) {
      ++out.steps;
      t = tn;
      y = yn;
      k1 = k7;
      // Standard controller with safety 0.9, growth in [0.2, 5], no growth right after a rejection.
      double fac = err == 0.0 ? 5.0 : std::min(5.0, std::max(0.2, 0.9 * std::pow(err, -0.2)));
      if (last_rejected) fac = std::min(fac, 1.0);
      const double proposed = step * fac;
      // A step shortened to land on a sample says nothing against the longer step proposed before.
      h = (step < h) ? std::max(h, proposed) : proposed;
      last_rejected = false;
      if (stop && stop(t, y)) {
        record_reached();
        out.finite = false;
        out.message = "stopped at t = " + fmt(t, 10) + " by the stop condition";
        return out;
      }
      record_reached();
      if (restart && land && idx < sample_times.size()) {
        k1 = f(t, y, idx);  // the next piece's f at its left end (f may jump at the sample)
        if (!k1.allFinite()) {
          out.finite = false;
          out.message = "f is not finite at t = " + fmt(t, 10);
          return out;
        }
      }
    } else {
      ++out.rejected_steps;
      h = step * (std::isfinite(err) ? std::max(0.2, 0.9 * std::pow(err, -0.2)) : 0.2);
      last_rejected = true;
    }
  }
  out.completed = true;
  out.message = "completed: " + std::to_string(out.steps) + " steps, " + std::to_string(out.rejected_steps) + " rejected";
  return out;
}

}  // namespace

OdeResult integrate_dopri45(const std::function<Vec(double, const Vec&)>& f, double t0, const Vec& y0,
                            const std::vector<double>& sample_times, const OdeSettings& settings,
                            const std::function<bool(double, const Vec&)>& stop) {
  if (!f) throw std::invalid_argument("integrate_dopri45: f is empty");
  return dopri45_core([&f](double t, const Vec& y, std::size_t) { return f(t, y); }, t0, y0, sample_times, settings,
                      stop, false);
}

OdeResult integrate_dopri45_piecewise(const std::function<Vec(double, const Vec&, std::size_t)>& f, double t0,
                                      const Vec& y0, const std::vector<double>& sample_times,
                                      const OdeSettings& settings, const std::function<bool(double, const Vec&)>& stop) {
  return dopri45_core(f, t0, y0, sample_times, settings, stop, true);
}

// ---------------------------------------------------------------------------------------------
// Settings and helpers
// ---------------------------------------------------------------------------------------------
void SimulationSettings::validate(int n) const {
  if (!finite_positive(t_end)) throw std::invalid_argument("t_end must be finite and > 0, got " + fmt(t_end, 4));
  if (!finite_positive(rel_tol)) throw std::invalid_argument("rel_tol must be finite and > 0, got " + fmt(rel_tol, 4));
  if (!(std::isfinite(abs_tol) && abs_tol >= 0.0))
    throw std::invalid_argument("abs_tol must be finite and >= 0, got " + fmt(abs_tol, 4));
  if (!finite_positive(output_dt) || output_dt > t_end)
    throw std::invalid_argument("output_dt must be finite, > 0 and <= t_end, got " + fmt(output_dt, 4));
  if (t_end / output_dt > 1e8)
    throw std::invalid_argument("output_dt: " + fmt(t_end / output_dt, 4) + " samples, more than 1e8");
  if (!finite_positive(max_step)) throw std::invalid_argument("max_step must be finite and > 0, got " + fmt(max_step, 4));
  if (x0.size() != 0 && x0.size() != n)
    throw std::invalid_argument("x0 has " + std::to_string(x0.size()) + " entries, the model has " + std::to_string(n) +
                                " states");
  if (!x0.allFinite()) throw std::invalid_argument("x0 has non-finite entries");
  if (error0.size() != 0 && error0.size() != n)
    throw std::invalid_argument("error0 has " + std::to_string(error0.size()) + " entries, the model has " +
                                std::to_string(n) + " states");
  if (!error0.allFinite()) throw std::invalid_argument("error0 has non-finite entries");
  if (sample_time != 0.0) {
    validate_sample_time(sample_time);
    if (sample_time > t_end || t_end / sample_time > 1e8)
      throw std::invalid_argument("sample_time: must be <= t_end with at most 1e8 periods, got " + fmt(sample_time, 4));
  }
  for (Eigen::Index i = 0; i < noise_sigma.size(); ++i)
    if (!(std::isfinite(noise_sigma(i)) && noise_sigma(i) >= 0.0))
      throw std::invalid_argument("noise: standard deviation " + std::to_string(i + 1) + " must be finite and >= 0, got " +
                                  fmt(noise_sigma(i), 4));
  if (!(std::isfinite(noise_dt) && noise_dt >= 0.0))
    throw std::invalid_argument("noise_dt: must be finite and >= 0 (0: the output sampling), got " + fmt(noise_dt, 4));
  if (noise_dt > 0.0) {
    if (sample_time > 0.0)
      throw std::invalid_argument("noise_dt: the discrete observer reads y once per sample period, and the noise is "
                                  "drawn once per sample; noise_dt applies to the continuous observer only");
    if (noise_dt > t_end || t_end / noise_dt > 1e8)
      throw std::invalid_argument("noise_dt: must be <= t_end with at most 1e8 intervals, got " + fmt(noise_dt, 4));
  }
}

Vec relative_error_eq37(const std::vector<Vec>& x, const std::vector<Vec>& xhat) {
  if (x.size() != xhat.size()) throw std::invalid_argument("relative_error_eq37: x and xhat have different lengths");
  if (x.empty()) return Vec();
  const Eigen::Index n = x[0].size();
  Vec num = Vec::Zero(n), den = Vec::Zero(n);
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (x[k].size() != n || xhat[k].size() != n)
      throw std::invalid_argument("relative_error_eq37: sample " + std::to_string(k) + " has the wrong size");
    num += (x[k] - xhat[k]).cwiseAbs2();
    den += x[k].cwiseAbs2();
  }
  Vec out(n);
  for (Eigen::Index i = 0; i < n; ++i) out(i) = den(i) > 0.0 ? std::sqrt(num(i) / den(i)) : kNaN;
  return out;
}

namespace {

struct Dynamics {
  std::function<Vec(const Vec&, const Vec&)> plant;  // x' = f(x, u)
};

bool linear_premises(const TSModel& m) {
  if (m.premises.empty()) return m.rules() == 1;
  for (const Premise& p : m.premises)
    if (p.coeffs.size() != m.n()) return false;
  return true;
}

double cond_of(const Mat& P) {
  if (P.rows() == 0 || !P.allFinite()) return kNaN;
  const Vec ev = Eigen::SelfAdjointEigenSolver<Mat>(0.5 * (P + P.transpose()), Eigen::EigenvaluesOnly).eigenvalues();
  return ev(0) > 0.0 ? ev(ev.size() - 1) / ev(0) : kNaN;
}

}  // namespace

SimulationResult simulate(const TSModel& model, const GainsFile& gains, const SimulationSettings& s) {
  model.validate();
  const int n = model.n(), m = model.m(), p = model.p();
  s.validate(n);
  gains.validate(n, model.p(), model.rules());

  Dynamics dyn;
  std::string plant;
  if (model.plant) {
    auto pl = model.plant;
    if (pl->states() != n || pl->inputs() != m)
      throw std::invalid_argument("model.plant: has " + std::to_string(pl->states()) + " states and " +
                                  std::to_string(pl->inputs()) + " inputs, the model has " + std::to_string(n) +
                                  " and " + std::to_string(m));
    dyn.plant = [pl](const Vec& x, const Vec& u) { return pl->f(x, u); };
    plant = pl->description();
  } else if (linear_premises(model)) {
    const TSModel* mp = &model;
    if (model.rules() == 1) {
      dyn.plant = [mp](const Vec& x, const Vec& u) -> Vec { return mp->A[0] * x + mp->B[0] * u; };
      plant = "the linear model x' = Ax + Bu";
    } else {
      dyn.plant = [mp](const Vec& x, const Vec& u) { return mp->ts_rhs(x, u); };
      plant = "the T-S model itself, x' = sum_i h_i(z(x)) (A_i x + B_i u) (the model file has no plant)";
    }
  } else {
    throw std::invalid_argument("model: '" + model.name +
                                "' has no plant and premises that are not linear in the state; nothing to simulate");
  }
  const Observer observer(model, gains);  // observer.hpp: Eq 30, measured premises, dmvt

  const InputSignal in = s.input.u ? s.input : default_input(model);
  const std::function<Vec(double)>& input = in.u;
  if (input(0.0).size() != m)
    throw std::invalid_argument("input: returns " + std::to_string(input(0.0).size()) + " values, the model has " +
                                std::to_string(m) + " inputs");

  const Vec x0 = s.x0.size() == n ? s.x0 : Vec::Zero(n);
  const Vec e0 = s.error0.size() == n ? s.error0 : Vec::Constant(n, 0.1);
  Vec y0(2 * n);
  y0 << x0, x0 - e0;  // x̂(0) = x(0) − e(0)

  std::vector<double> samples;
  const bool sampled = s.sample_time > 0.0;
  const double dt = sampled ? s.sample_time : s.output_dt;
  const long K = static_cast<long>(std::floor(s.t_end / dt * (1.0 + 1e-12)));
  for (long k = 0; k <= K; ++k) samples.push_back(std::min(static_cast<double>(k) * dt, s.t_end));
  if (samples.back() < s.t_end * (1.0 - 1e-12)) samples.push_back(s.t_end);

  // The input must be finite where the run uses it (an expression such as log(t - 1) is not).
  for (double t : samples) {
    const Vec u = input(t);
    for (int i = 0; i < m; ++i)
      if (!std::isfinite(u(i)))
        throw std::invalid_argument("input " + model.inputs[static_cast<std::size_t>(i)] + ": not finite at t = " +
                                    fmt(t, 10) + " s (" + in.description + ")");
  }

  // Measurement noise: one draw per noise interval (continuous) or per sample (discrete).
  const bool noisy = s.has_noise();
  if (noisy && s.noise_sigma.size() != p) {
    std::string names;
    for (const std::string& o : output_names(model)) names += (names.empty() ? "" : ", ") + o;
    throw std::invalid_argument("noise: expected " + std::to_string(p) + " standard deviation(s), one per output (" + names +
                                "), got " + std::to_string(s.noise_sigma.size()));
  }
  const double noise_dt = s.noise_dt > 0.0 ? s.noise_dt : s.output_dt;
  std::vector<Vec> noise;  // noise[j]: the draw of interval j (continuous) or of sample j (discrete)
  if (noisy) {
    const std::size_t J = sampled ? samples.size()
                                  : static_cast<std::size_t>(std::floor(s.t_end / noise_dt * (1.0 + 1e-12))) + 1;
    noise = gaussian_noise(s.noise_sigma, J, s.noise_seed);
  }

  auto stop = [n](double, const Vec& z) {
    return !z.allFinite() || z.head(n).norm() > kBlowUp || z.tail(n).norm() > kBlowUp;
  };
  OdeSettings os;
  os.rel_tol = s.rel_tol;
  os.abs_tol = s.abs_tol;
  os.max_step = s.max_step;

  // Which integration grid point is an output sample, and the noise interval that starts at each.
  std::vector<double> grid;
  std::vector<char> is_output;
  std::vector<std::size_t> noise_at;  // per grid point: the noise interval of the piece starting there
  const bool piecewise = !sampled && (noisy || !in.breakpoints.empty());
  OdeResult ode;
  if (sampled) {
    ode = detail::integrate_sampled(dyn.plant, DiscreteObserver(model, gains, s.sample_time, s.method), input, y0,
                                    samples, os, stop, noise);
    grid = samples;
    is_output.assign(samples.size(), 1);
    noise_at.resize(samples.size());
    for (std::size_t k = 0; k < samples.size(); ++k) noise_at[k] = k;
  } else if (!piecewise) {
    auto rhs = [&](double t, const Vec& z) -> Vec {
      const Vec x = z.head(n), xh = z.tail(n);
      const Vec u = input(t);
      Vec d(2 * n);
      d << dyn.plant(x, u), observer.rhs(xh, u, model.C * x);
      return d;
    };
    ode = integrate_dopri45(rhs, 0.0, y0, samples, os, stop);
    grid = samples;
    is_output.assign(samples.size(), 1);
    noise_at.assign(samples.size(), 0);
  } else {
    // The output samples, the noise jumps j·noise_dt and the input's breakpoints, merged; points
    // closer than 1e-9 of the finest spacing are one point (an output sample's time wins).
    struct Point {
      double t;
      int kind;  // 0 output sample, 1 noise jump, 2 input breakpoint
      std::size_t j;
    };
    std::vector<Point> pts;
    for (double t : samples) pts.push_back({t, 0, 0});
    if (noisy)
      for (std::size_t j = 1; j < noise.size(); ++j) {
        const double t = static_cast<double>(j) * noise_dt;
        if (t < s.t_end) pts.push_back({t, 1, j});
      }
    for (double t : in.breakpoints)
      if (t > 0.0 && t < s.t_end) pts.push_back({t, 2, 0});
    std::stable_sort(pts.begin(), pts.end(), [](const Point& a, const Point& b) {
      return a.t < b.t || (a.t == b.t && a.kind < b.kind);
    });
    double finest = std::min(s.output_dt, noisy ? noise_dt : s.output_dt);
    for (std::size_t k = 1; k < in.breakpoints.size(); ++k)
      finest = std::min(finest, in.breakpoints[k] - in.breakpoints[k - 1]);
    const double tol = 1e-9 * finest;
    std::size_t current = 0;
    for (const Point& q : pts) {
      if (q.kind == 1) current = std::max(current, q.j);
      if (!grid.empty() && q.t - grid.back() <= tol) {
        if (q.kind == 0 && !is_output.back()) {
          grid.back() = q.t;
          is_output.back() = 1;
        }
        noise_at.back() = current;
        continue;
      }
      grid.push_back(q.t);
      is_output.push_back(q.kind == 0);
      noise_at.push_back(current);
    }
    auto rhs = [&](double t, const Vec& z, std::size_t piece) -> Vec {
      const std::size_t left = piece == 0 ? 0 : piece - 1;  // the grid point the piece starts at
      const Vec x = z.head(n), xh = z.tail(n);
      // A held input is constant on the piece: evaluated at its midpoint, away from the jumps.
      const Vec u = in.held && piece > 0 && piece < grid.size() ? input(0.5 * (grid[left] + grid[piece])) : input(t);
      Vec y = model.C * x;
      if (noisy) y += noise[noise_at[left]];
      Vec d(2 * n);
      d << dyn.plant(x, u), observer.rhs(xh, u, y);
      return d;
    };
    ode = integrate_dopri45_piecewise(rhs, 0.0, y0, grid, os, stop);
  }

  SimulationResult r;
  r.plant = plant;
  r.steps = ode.steps;
  r.rejected_steps = ode.rejected_steps;
  r.finite = ode.finite && ode.completed;
  for (std::size_t k = 0; k < ode.y.size(); ++k) {
    if (!is_output[k]) continue;
    r.t.push_back(ode.t[k]);
    r.x.push_back(ode.y[k].head(n));
    r.xhat.push_back(ode.y[k].tail(n));
    r.u.push_back(input(ode.t[k]));
    Vec y = model.C * r.x.back();
    if (noisy) y += noise[noise_at[k]];
    r.y.push_back(y);
  }
  r.certified_alpha = gains.alpha;
  r.cond_P = cond_of(gains.P);
  if (r.t.empty()) {
    r.message = "no samples: " + ode.message;
    r.finite = false;
    return r;
  }

  // Eq 37, final and RMS errors.
  r.relative_error = relative_error_eq37(r.x, r.xhat);
  r.final_error = (r.x.back() - r.xhat.back()).cwiseAbs();
  Vec sq = Vec::Zero(n);
  double scale = e0.norm();
  std::vector<double> enorm(r.t.size());
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    const Vec e = r.x[k] - r.xhat[k];
    sq += e.cwiseAbs2();
    enorm[k] = e.norm();
    scale = std::max(scale, r.x[k].norm());
  }
  r.rms_error = (sq / static_cast<double>(r.t.size())).cwiseSqrt();

  // Empirical decay rate: least-squares slope of log‖e‖ from t = 0 until ‖e‖ first reaches the
  // noise floor (later samples are integration noise around the floor, not error dynamics). With
  // measurement noise the floor is also 3× the RMS of ‖e‖ over the last quarter of the samples:
  // where the error has settled to the level the noise keeps it at.
  r.decay_fit_floor = std::max(1e3 * kEps * scale, 10.0 * (s.abs_tol + s.rel_tol * scale));
  if (noisy) {
    const std::size_t from = r.t.size() - std::max<std::size_t>(1, r.t.size() / 4);
    double ss = 0.0;
    for (std::size_t k = from; k < r.t.size(); ++k) ss += enorm[k] * enorm[k];
    r.decay_fit_floor = std::max(r.decay_fit_floor, 3.0 * std::sqrt(ss / static_cast<double>(r.t.size() - from)));
  }
  double st = 0, sl = 0, stt = 0, stl = 0;
  int cnt = 0;
  for (std::size_t k = 0; k < r.t.size() && enorm[k] > r.decay_fit_floor; ++k) {
    const double tk = r.t[k], lk = std::log(enorm[k]);
    st += tk;
    sl += lk;
    stt += tk * tk;
    stl += tk * lk;
    if (cnt == 0) r.decay_fit_t0 = tk;
    r.decay_fit_t1 = tk;
    ++cnt;
  }
  if (cnt >= 3) {
    const double denom = cnt * stt - st * st;
    r.empirical_decay_rate = denom > 0.0 ? -(cnt * stl - st * sl) / denom : kNaN;
  } else {
    r.empirical_decay_rate = kNaN;
  }

  // Domain membership of the plant and of the estimate.
  if (model.domain) {
    int in_x = 0, in_xh = 0;
    for (std::size_t k = 0; k < r.t.size(); ++k) {
      const bool ix = model.domain->contains(r.x[k]);
      const bool ixh = model.domain->contains(r.xhat[k]);
      in_x += ix;
      in_xh += ixh;
      if (!ix && r.first_exit_time < 0.0) r.first_exit_time = r.t[k];
      if (!ixh && r.estimate_first_exit_time < 0.0) r.estimate_first_exit_time = r.t[k];
    }
    r.time_in_domain = static_cast<double>(in_x) / static_cast<double>(r.t.size());
    r.estimate_time_in_domain = static_cast<double>(in_xh) / static_cast<double>(r.t.size());
  } else {
    r.time_in_domain = kNaN;
    r.estimate_time_in_domain = kNaN;
  }

  // The noise over the horizon, and the ball the certificate implies for it (simulate.hpp).
  if (noisy) {
    std::size_t used = 0;  // draws the run used: up to the last sample's
    for (std::size_t k = 0; k < noise_at.size(); ++k) used = std::max(used, noise_at[k] + 1);
    used = std::min(used, noise.size());
    Vec sum = Vec::Zero(p), sum2 = Vec::Zero(p);
    for (std::size_t j = 0; j < used; ++j) {
      r.noise_max = std::max(r.noise_max, noise[j].norm());
      sum += noise[j];
      sum2 += noise[j].cwiseAbs2();
    }
    const double N = static_cast<double>(used);
    r.noise_std = Vec::Zero(p);
    if (used > 1)
      for (int i = 0; i < p; ++i)
        r.noise_std(i) = std::sqrt(std::max(0.0, (sum2(i) - sum(i) * sum(i) / N) / (N - 1.0)));
    if (sampled) {
      r.noise_bound_note = "the discrete observer: the noise enters the defect d_k of the sample-period report";
    } else if (!(gains.alpha > 0.0)) {
      r.noise_bound_note = "alpha = 0: the certificate proves no decay, so no ball for the noisy error";
    } else if (observer.premises_from_output()) {
      r.noise_bound_note =
          "the premises are taken from the measured output, which the noise perturbs: the certificate does not bound "
          "the noisy error";
    } else {
      const Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (gains.P + gains.P.transpose()));
      const double lmin = es.eigenvalues()(0);
      if (!(lmin > 0.0)) {
        r.noise_bound_note = "P is not positive definite";
      } else {
        const Mat Ph = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
        double g = 0.0;
        const int gains_count = observer.form() == ObserverForm::CommonGainNonlinear ? 1 : model.rules();
        for (int i = 0; i < gains_count; ++i) {
          const Eigen::JacobiSVD<Mat> svd(Ph * observer.gain(i));
          g = std::max(g, svd.singularValues().size() ? svd.singularValues()(0) : 0.0);
        }
        const double ball_P = g * r.noise_max / gains.alpha;
        r.noise_ball = ball_P / std::sqrt(lmin);
        const Mat Ps = 0.5 * (gains.P + gains.P.transpose());
        auto pnorm = [&](const Vec& v) { return std::sqrt(std::max(0.0, v.dot(Ps * v))); };
        const double w0 = pnorm(r.x.front() - r.xhat.front());
        // From the second sample: at t = 0 the bound is ‖e(0)‖_P itself (a ratio of 1 by definition).
        r.noise_envelope_ratio = r.t.size() > 1 ? 0.0 : kNaN;
        for (std::size_t k = 1; k < r.t.size(); ++k) {
          const double decay = std::exp(-gains.alpha * r.t[k]);
          const double bound = decay * w0 + (1.0 - decay) * ball_P;
          const double wk = pnorm(r.x[k] - r.xhat[k]);
          if (bound > 0.0) r.noise_envelope_ratio = std::max(r.noise_envelope_ratio, wk / bound);
          else if (wk > 0.0) r.noise_envelope_ratio = std::numeric_limits<double>::infinity();
        }
      }
    }
  }

  std::ostringstream msg;
  if (r.finite)
    msg << "simulated " << fmt(s.t_end, 4) << " s (" << ode.message << ")";
  else
    msg << "simulation did not complete: " << ode.message << " (|x| or |x^| > 1e12 or non-finite)";
  msg << "; |e(0)| = " << fmt(enorm.front(), 4) << ", |e(t_end)| = " << fmt(enorm.back(), 4)
      << "; empirical decay rate " << fmt(r.empirical_decay_rate, 4, "n/a") << " /s (fit on t in [" << fmt(r.decay_fit_t0, 4)
      << ", " << fmt(r.decay_fit_t1, 4) << "], |e| > " << fmt(r.decay_fit_floor, 4) << "), certified alpha "
      << fmt(r.certified_alpha, 4);
  if (model.domain) {
    msg << "; plant inside the domain for " << fmt_fixed(100.0 * r.time_in_domain, 1) << " % of the samples";
    if (r.first_exit_time >= 0.0) msg << ", first left it at t = " << fmt(r.first_exit_time, 4);
    msg << "; estimate inside for " << fmt_fixed(100.0 * r.estimate_time_in_domain, 1) << " %";
    if (r.estimate_first_exit_time >= 0.0) msg << ", first left it at t = " << fmt(r.estimate_first_exit_time, 4);
  }
  r.message = msg.str();
  return r;
}

// ---------------------------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------------------------
void write_csv(const std::string& path, const TSModel& model, const SimulationResult& r) {
  const int n = model.n();
  if (r.x.size() != r.t.size() || r.xhat.size() != r.t.size())
    throw std::invalid_argument("write_csv: result has inconsistent sample counts");
  std::string text = "t";
  for (const auto& s : model.states) text += "," + s;
  for (const auto& s : model.states) text += "," + s + "_hat";
  for (const auto& s : model.states) text += ",e_" + s;
  // The log columns of `tsobs estimate` (log_csv.hpp), at round-trip precision so that a replay
  // sees the doubles the simulated observer saw.
  const bool log_columns = r.u.size() == r.t.size() && r.y.size() == r.t.size();
  if (log_columns) text += log_csv_header_suffix(model);
  text += "\n";
  char buf[64];
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    if (r.x[k].size() != n || r.xhat[k].size() != n)
      throw std::invalid_argument("write_csv: sample " + std::to_string(k) + " does not have " + std::to_string(n) +
                                  " states");
    std::snprintf(buf, sizeof buf, "%.10g", r.t[k]);
    text += buf;
    for (int i = 0; i < n; ++i) {
      std::snprintf(buf, sizeof buf, ",%.10g", r.x[k](i));
      text += buf;
    }
    for (int i = 0; i < n; ++i) {
      std::snprintf(buf, sizeof buf, ",%.10g", r.xhat[k](i));
      text += buf;
    }
    for (int i = 0; i < n; ++i) {
      std::snprintf(buf, sizeof buf, ",%.10g", r.x[k](i) - r.xhat[k](i));
      text += buf;
    }
    if (log_columns) text += log_csv_row_suffix(r.u[k], r.y[k]);
    text += "\n";
  }
  write_text_file_atomic(path, text);
}

namespace {

/// The terminals this gnuplot has (the first word of each line of `set terminal`).
const std::string& gnuplot_terminals() {
  static const std::string all = [] {
    FILE* p = popen("gnuplot -e \"set terminal\" 2>&1 </dev/null", "r");
    if (!p) return std::string();
    std::string all;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) all += buf;
    pclose(p);
    std::istringstream is(all);
    std::string line, words = " ";
    while (std::getline(is, line)) {
      std::istringstream ls(line);
      std::string word;
      ls >> word;
      words += word + " ";
    }
    return words;
  }();
  return all;
}

bool has_terminal(const std::string& name) { return gnuplot_terminals().find(" " + name + " ") != std::string::npos; }

/// The terminal for a format: pngcairo (antialiased, UTF-8) or the libgd png; pdfcairo; svg.
/// Empty when this gnuplot has none.
std::string terminal_for(PlotFormat f) {
  switch (f) {
    case PlotFormat::Png: return has_terminal("pngcairo") ? "pngcairo" : has_terminal("png") ? "png" : "";
    case PlotFormat::Pdf: return has_terminal("pdfcairo") ? "pdfcairo" : "";
    case PlotFormat::Svg: return has_terminal("svg") ? "svg" : "";
  }
  return "";
}

/// gnuplot single-quoted string: a quote is doubled.
std::string gp_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else if (c == '\n' || c == '\r') out += ' ';
    else out += c;
  }
  return out + "'";
}

struct TempFile {
  std::string path;
  explicit TempFile(std::string pattern) {
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    const int fd = mkstemp(buf.data());
    if (fd < 0) throw std::runtime_error("cannot create a temporary file " + pattern);
    close(fd);
    path = buf.data();
  }
  ~TempFile() {
    if (!path.empty()) std::remove(path.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
};

}  // namespace

PlotFormat plot_format(const std::string& path, const std::string& field) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".png") return PlotFormat::Png;
  if (ext == ".pdf") return PlotFormat::Pdf;
  if (ext == ".svg") return PlotFormat::Svg;
  throw std::invalid_argument(field + ": '" + path + "': " +
                              (ext.empty() ? std::string("no extension") : "unknown extension '" + ext + "'") +
                              " (expected .png, .pdf or .svg: the plot's format is its extension)");
}

void plot_simulation(const std::string& path, const TSModel& model, const SimulationResult& r) {
  const int n = model.n();
  const PlotFormat format = plot_format(path, "plot");
  if (r.t.empty()) throw std::invalid_argument("plot: the result has no samples");
  if (r.x.size() != r.t.size() || r.xhat.size() != r.t.size())
    throw std::invalid_argument("plot: result has inconsistent sample counts");
  const std::string term = terminal_for(format);
  if (term.empty())
    throw std::runtime_error(std::string("plot: gnuplot not found or it has no ") +
                             (format == PlotFormat::Png ? "png" : format == PlotFormat::Pdf ? "pdfcairo" : "svg") +
                             " terminal");

  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  TempFile data((fs::temp_directory_path() / "tsobs-plot-XXXXXX").string());
  TempFile img((dir / (target.filename().string() + ".tmp-XXXXXX")).string());
  TempFile err((fs::temp_directory_path() / "tsobs-gnuplot-XXXXXX").string());

  // Data: t, x(1..n), x̂(1..n), e(1..n), ‖e‖, envelope.
  const double e0 = (r.x.front() - r.xhat.front()).norm();
  const bool envelope = r.certified_alpha > 0.0 && std::isfinite(r.cond_P);
  const double ball = std::isfinite(r.noise_ball) ? r.noise_ball : 0.0;
  {
    std::ofstream f(data.path);
    char buf[64];
    for (std::size_t k = 0; k < r.t.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%.10g", r.t[k]);
      f << buf;
      for (int i = 0; i < n; ++i) f << ' ' << fmt(r.x[k](i), 10);
      for (int i = 0; i < n; ++i) f << ' ' << fmt(r.xhat[k](i), 10);
      for (int i = 0; i < n; ++i) f << ' ' << fmt(r.x[k](i) - r.xhat[k](i), 10);
      f << ' ' << fmt((r.x[k] - r.xhat[k]).norm(), 10);
      // ‖e(t)‖ <= √cond(P)·‖e(0)‖·e^{−αt} when V = eᵀPe decays at rate 2α; with measurement
      // noise plus (1 − e^{−αt}) times the noise ball (simulate.hpp).
      const double decay = std::exp(-r.certified_alpha * r.t[k]);
      f << ' ' << fmt(envelope ? std::sqrt(r.cond_P) * e0 * decay + (1.0 - decay) * ball : kNaN, 10);
      f << '\n';
    }
    if (!f) throw std::runtime_error("plot: cannot write the data file " + data.path);
  }

  const int rows = n + 1;
  const int width = 1400, row_px = 230;
  const double h = 1.0 / rows;
  std::ostringstream gp;
  // The same layout in every format: pixels for PNG and SVG, inches at 100 px per inch for PDF.
  if (format == PlotFormat::Pdf)
    gp << "set terminal pdfcairo size " << fmt(width / 100.0, 6) << "in," << fmt(row_px * rows / 100.0, 6)
       << "in font 'Sans,9'\n";
  else
    gp << "set terminal " << term << " size " << width << "," << row_px * rows
       << (term == "png" ? "" : " font 'Sans,9'") << "\n";
  gp << "set termoption noenhanced\n";
  gp << "set output " << gp_quote(img.path) << "\n";
  gp << "set datafile missing 'nan'\n";
  // Keys outside the graphs: they never hide a curve, whatever the signal does.
  gp << "set grid\nset key outside right top box\nset xlabel 't [s]'\n";
  gp << "set multiplot\n";
  if (r.first_exit_time >= 0.0)
    gp << "set arrow 1 from " << fmt(r.first_exit_time, 10) << ", graph 0 to " << fmt(r.first_exit_time, 10)
       << ", graph 1 nohead dt 3 lc rgb 'gray40'\n";
  if (r.estimate_first_exit_time >= 0.0)
    gp << "set arrow 2 from " << fmt(r.estimate_first_exit_time, 10) << ", graph 0 to "
       << fmt(r.estimate_first_exit_time, 10) << ", graph 1 nohead dt 2 lc rgb '#ff7f0e'\n";
  std::string exits;
  if (r.first_exit_time >= 0.0) exits += "gray dots: the plant leaves the domain";
  if (r.estimate_first_exit_time >= 0.0) exits += std::string(exits.empty() ? "" : "; ") + "orange dashes: the estimate leaves it";
  const std::string d = gp_quote(data.path);
  for (int i = 0; i < n; ++i) {
    const std::string name = model.states[static_cast<std::size_t>(i)];
    const double y = 1.0 - (i + 1) * h;
    gp << "set origin 0," << y << "\nset size 0.5," << h << "\n";
    gp << "set title " << gp_quote(name + ": true vs estimate" + (exits.empty() ? "" : " (" + exits + ")")) << "\n";
    gp << "plot " << d << " using 1:" << 2 + i << " with lines lw 2 lc rgb '#1f77b4' title " << gp_quote(name) << ", "
       << d << " using 1:" << 2 + n + i << " with lines lw 1.5 dt 2 lc rgb '#d62728' title " << gp_quote(name + " estimate")
       << "\n";
    gp << "set origin 0.5," << y << "\nset size 0.5," << h << "\n";
    gp << "set title " << gp_quote("error e = " + name + " - " + name + " estimate") << "\n";
    gp << "plot " << d << " using 1:" << 2 + 2 * n + i << " with lines lw 1.5 lc rgb '#2ca02c' title "
       << gp_quote("e(" + name + ")") << "\n";
  }
  gp << "set origin 0,0\nset size 1," << h << "\n";
  // Full width for the norm panel: its key goes below the graph instead of beside it.
  gp << "set key below horizontal box\nset bmargin 5\nset logscale y\nset format y '%.0e'\n";
  gp << "set title " << gp_quote("norm of the estimation error (log scale)") << "\n";
  gp << "plot " << d << " using 1:(($" << 2 + 3 * n << ")>0 ? $" << 2 + 3 * n
     << " : NaN) with lines lw 2 lc rgb 'black' title '||e(t)||'";
  if (envelope)
    gp << ", " << d << " using 1:" << 3 + 3 * n << " with lines lw 1.5 dt 3 lc rgb '#9467bd' title "
       << gp_quote("certified envelope sqrt(cond P) ||e(0)|| exp(-alpha t)" +
                   (ball > 0.0 ? " + (1 - exp(-alpha t)) R_noise" : std::string()) +
                   ", alpha = " + fmt(r.certified_alpha, 4) + ", cond P = " + fmt(r.cond_P, 3) +
                   (ball > 0.0 ? ", R_noise = " + fmt(ball, 3) : std::string()));
  gp << "\nunset multiplot\nset output\n";

  const std::string cmd = "gnuplot 2>" + err.path;
  FILE* p = popen(cmd.c_str(), "w");
  if (!p) throw std::runtime_error("plot: cannot start gnuplot");
  const std::string script = gp.str();
  std::fwrite(script.data(), 1, script.size(), p);
  const int status = pclose(p);
  std::string errtext;
  {
    std::ifstream ef(err.path);
    std::ostringstream es;
    es << ef.rdbuf();
    errtext = es.str();
  }
  std::error_code ec;
  if (status != 0 || !fs::exists(img.path, ec) || fs::file_size(img.path, ec) == 0)
    throw std::runtime_error("plot: gnuplot failed (status " + std::to_string(status) + "): " + errtext);
  // mkstemp creates 0600; a plot is an ordinary output file (rw-r--r--, as fopen with umask 022).
  fs::permissions(img.path, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read,
                  ec);
  fs::rename(img.path, target, ec);
  if (ec) throw std::runtime_error("plot: cannot rename " + img.path + " to " + path + ": " + ec.message());
  img.path.clear();  // renamed: nothing to remove
}

// ---------------------------------------------------------------------------------------------
// Monte Carlo (docs/design.md §6.5)
// ---------------------------------------------------------------------------------------------
MonteCarloResult monte_carlo(const TSModel& model, const GainsFile& gains, const SimulationSettings& s, int runs,
                             double error_scale, std::uint64_t seed, double converge_ratio) {
  if (runs <= 0) throw std::invalid_argument("runs must be positive, got " + std::to_string(runs));
  if (!finite_positive(error_scale))
    throw std::invalid_argument("error_scale must be finite and > 0, got " + fmt(error_scale, 4));
  if (!(converge_ratio > 0.0 && converge_ratio < 1.0))
    throw std::invalid_argument("converge_ratio must be in (0, 1), got " + fmt(converge_ratio, 4));
  const int n = model.n();
  MonteCarloResult out;
  out.converge_ratio = converge_ratio;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-error_scale, error_scale);
  for (int k = 0; k < runs; ++k) {
    SimulationSettings sk = s;
    sk.error0 = Vec(n);
    for (int i = 0; i < n; ++i) sk.error0(i) = uni(rng);
    if (s.has_noise()) sk.noise_seed = rng();  // each run its own noise
    const SimulationResult r = simulate(model, gains, sk);
    ++out.runs;
    const double ef = r.finite && !r.t.empty() ? (r.x.back() - r.xhat.back()).norm()
                                                : std::numeric_limits<double>::infinity();
    if (!r.finite) ++out.blown_up;
    // With noise e settles in a ball, not at 0: the ball the certificate gives counts as converged.
    const double ball = std::isfinite(r.noise_ball) ? r.noise_ball : 0.0;
    if (ef <= converge_ratio * sk.error0.norm() + ball) ++out.converged;
    out.worst_final_error = std::max(out.worst_final_error, ef);
  }
  out.share_converged = static_cast<double>(out.converged) / static_cast<double>(out.runs);
  return out;
}

}  // namespace tsobs::verify
