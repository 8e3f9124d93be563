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

#include <algorithm>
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

OdeResult integrate_dopri45(const std::function<Vec(double, const Vec&)>& f, double t0, const Vec& y0,
                            const std::vector<double>& sample_times, const OdeSettings& settings,
                            const std::function<bool(double, const Vec&)>& stop) {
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
  Vec k1 = f(t, y);
  if (k1.size() != n) throw std::invalid_argument("integrate_dopri45: f returns a vector of the wrong size");
  std::size_t idx = 0;
  auto record_reached = [&]() {
    while (idx < sample_times.size() && sample_times[idx] <= t) {
      out.t.push_back(sample_times[idx]);
      out.y.push_back(y);
      ++idx;
    }
  };
  record_reached();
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
    const Vec f1 = f(t + h0, y + h0 * k1);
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
    const Vec k2 = f(t + c2 * step, y + step * (a21 * k1));
    const Vec k3 = f(t + c3 * step, y + step * (a31 * k1 + a32 * k2));
    const Vec k4 = f(t + c4 * step, y + step * (a41 * k1 + a42 * k2 + a43 * k3));
    const Vec k5 = f(t + c5 * step, y + step * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4));
    const Vec k6 = f(t + step, y + step * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5));
    const Vec yn = y + step * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    const double tn = land ? target : t + step;
    const Vec k7 = f(tn, yn);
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
  const int n = model.n(), m = model.m();
  s.validate(n);
  gains.validate(n, model.p(), model.rules());

  Dynamics dyn;
  if (model.plant) {
    auto pl = model.plant;
    if (pl->states() != n || pl->inputs() != m)
      throw std::invalid_argument("model.plant: has " + std::to_string(pl->states()) + " states and " +
                                  std::to_string(pl->inputs()) + " inputs, the model has " + std::to_string(n) +
                                  " and " + std::to_string(m));
    dyn.plant = [pl](const Vec& x, const Vec& u) { return pl->f(x, u); };
  } else if (linear_premises(model)) {
    const TSModel* mp = &model;
    if (model.rules() == 1)
      dyn.plant = [mp](const Vec& x, const Vec& u) -> Vec { return mp->A[0] * x + mp->B[0] * u; };
    else
      dyn.plant = [mp](const Vec& x, const Vec& u) { return mp->ts_rhs(x, u); };
  } else {
    throw std::invalid_argument("model: '" + model.name +
                                "' has no plant and premises that are not linear in the state; nothing to simulate");
  }
  const Observer observer(model, gains);  // observer.hpp: Eq 30, measured premises, dmvt

  std::function<Vec(double)> input = s.input;
  if (!input) input = [m](double t) { return Vec::Constant(m, std::sin(std::numbers::pi * t)); };  // paper: u = sin(πt)
  if (input(0.0).size() != m)
    throw std::invalid_argument("input: returns " + std::to_string(input(0.0).size()) + " values, the model has " +
                                std::to_string(m) + " inputs");

  const Vec x0 = s.x0.size() == n ? s.x0 : Vec::Zero(n);
  const Vec e0 = s.error0.size() == n ? s.error0 : Vec::Constant(n, 0.1);
  Vec y0(2 * n);
  y0 << x0, x0 - e0;  // x̂(0) = x(0) − e(0)

  auto rhs = [&](double t, const Vec& z) -> Vec {
    const Vec x = z.head(n), xh = z.tail(n);
    const Vec u = input(t);
    Vec d(2 * n);
    d << dyn.plant(x, u), observer.rhs(xh, u, model.C * x);
    return d;
  };
  auto stop = [n](double, const Vec& z) {
    return !z.allFinite() || z.head(n).norm() > kBlowUp || z.tail(n).norm() > kBlowUp;
  };

  std::vector<double> samples;
  const double dt = s.sample_time > 0.0 ? s.sample_time : s.output_dt;
  const long K = static_cast<long>(std::floor(s.t_end / dt * (1.0 + 1e-12)));
  for (long k = 0; k <= K; ++k) samples.push_back(std::min(static_cast<double>(k) * dt, s.t_end));
  if (samples.back() < s.t_end * (1.0 - 1e-12)) samples.push_back(s.t_end);

  OdeSettings os;
  os.rel_tol = s.rel_tol;
  os.abs_tol = s.abs_tol;
  os.max_step = s.max_step;
  const OdeResult ode =
      s.sample_time > 0.0
          ? detail::integrate_sampled(dyn.plant, DiscreteObserver(model, gains, s.sample_time, s.method), input, y0,
                                      samples, os, stop)
          : integrate_dopri45(rhs, 0.0, y0, samples, os, stop);

  SimulationResult r;
  r.steps = ode.steps;
  r.rejected_steps = ode.rejected_steps;
  r.finite = ode.finite && ode.completed;
  r.t = ode.t;
  for (std::size_t k = 0; k < ode.y.size(); ++k) {
    r.x.push_back(ode.y[k].head(n));
    r.xhat.push_back(ode.y[k].tail(n));
    r.u.push_back(input(r.t[k]));
    r.y.push_back(model.C * r.x.back());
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
  // noise floor (later samples are integration noise around the floor, not error dynamics).
  r.decay_fit_floor = std::max(1e3 * kEps * scale, 10.0 * (s.abs_tol + s.rel_tol * scale));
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
      in_x += ix;
      in_xh += model.domain->contains(r.xhat[k]);
      if (!ix && r.first_exit_time < 0.0) r.first_exit_time = r.t[k];
    }
    r.time_in_domain = static_cast<double>(in_x) / static_cast<double>(r.t.size());
    r.estimate_time_in_domain = static_cast<double>(in_xh) / static_cast<double>(r.t.size());
  } else {
    r.time_in_domain = kNaN;
    r.estimate_time_in_domain = kNaN;
  }

  std::ostringstream msg;
  if (r.finite)
    msg << "simulated " << fmt(s.t_end, 4) << " s (" << ode.message << ")";
  else
    msg << "simulation did not complete: " << ode.message << " (|x| or |x^| > 1e12 or non-finite)";
  msg << "; |e(0)| = " << fmt(enorm.front(), 4) << ", |e(t_end)| = " << fmt(enorm.back(), 4)
      << "; empirical decay rate " << fmt(r.empirical_decay_rate, 4) << " /s (fit on t in [" << fmt(r.decay_fit_t0, 4)
      << ", " << fmt(r.decay_fit_t1, 4) << "], |e| > " << fmt(r.decay_fit_floor, 4) << "), certified alpha "
      << fmt(r.certified_alpha, 4);
  if (model.domain) {
    msg << "; plant inside the domain for " << fmt_fixed(100.0 * r.time_in_domain, 1) << " % of the samples";
    if (r.first_exit_time >= 0.0) msg << ", first left it at t = " << fmt(r.first_exit_time, 4);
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

/// The best PNG terminal this gnuplot has: pngcairo (antialiased, UTF-8) or the libgd png.
std::string png_terminal() {
  static const std::string term = [] {
    FILE* p = popen("gnuplot -e \"set terminal\" 2>&1 </dev/null", "r");
    if (!p) return std::string();
    std::string all;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) all += buf;
    pclose(p);
    std::istringstream is(all);
    std::string line, found;
    while (std::getline(is, line)) {
      std::istringstream ls(line);
      std::string word;
      ls >> word;
      if (word == "pngcairo") return std::string("pngcairo");
      if (word == "png") found = "png";
    }
    return found;
  }();
  return term;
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

void plot_png(const std::string& path, const TSModel& model, const SimulationResult& r) {
  const int n = model.n();
  if (r.t.empty()) throw std::invalid_argument("plot_png: the result has no samples");
  if (r.x.size() != r.t.size() || r.xhat.size() != r.t.size())
    throw std::invalid_argument("plot_png: result has inconsistent sample counts");
  const std::string term = png_terminal();
  if (term.empty()) throw std::runtime_error("plot_png: gnuplot not found or it has no png terminal");

  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  TempFile data((fs::temp_directory_path() / "tsobs-plot-XXXXXX").string());
  TempFile img((dir / (target.filename().string() + ".tmp-XXXXXX")).string());
  TempFile err((fs::temp_directory_path() / "tsobs-gnuplot-XXXXXX").string());

  // Data: t, x(1..n), x̂(1..n), e(1..n), ‖e‖, envelope.
  const double e0 = (r.x.front() - r.xhat.front()).norm();
  const bool envelope = r.certified_alpha > 0.0 && std::isfinite(r.cond_P);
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
      // ‖e(t)‖ <= √cond(P)·‖e(0)‖·e^{−αt} when V = eᵀPe decays at rate 2α.
      f << ' ' << fmt(envelope ? std::sqrt(r.cond_P) * e0 * std::exp(-r.certified_alpha * r.t[k]) : kNaN, 10);
      f << '\n';
    }
    if (!f) throw std::runtime_error("plot_png: cannot write the data file " + data.path);
  }

  const int rows = n + 1;
  const int width = 1400, row_px = 230;
  const double h = 1.0 / rows;
  std::ostringstream gp;
  gp << "set terminal " << term << " size " << width << "," << row_px * rows << (term == "pngcairo" ? " font 'Sans,9'" : "")
     << "\n";
  gp << "set termoption noenhanced\n";
  gp << "set output " << gp_quote(img.path) << "\n";
  gp << "set datafile missing 'nan'\n";
  // Keys outside the graphs: they never hide a curve, whatever the signal does.
  gp << "set grid\nset key outside right top box\nset xlabel 't [s]'\n";
  gp << "set multiplot\n";
  if (r.first_exit_time >= 0.0)
    gp << "set arrow 1 from " << fmt(r.first_exit_time, 10) << ", graph 0 to " << fmt(r.first_exit_time, 10)
       << ", graph 1 nohead dt 3 lc rgb 'gray40'\n";
  const std::string d = gp_quote(data.path);
  for (int i = 0; i < n; ++i) {
    const std::string name = model.states[static_cast<std::size_t>(i)];
    const double y = 1.0 - (i + 1) * h;
    gp << "set origin 0," << y << "\nset size 0.5," << h << "\n";
    gp << "set title " << gp_quote(name + ": true vs estimate" +
                                   (r.first_exit_time >= 0.0 ? " (dotted line: plant leaves the domain)" : ""))
       << "\n";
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
       << gp_quote("certified envelope sqrt(cond P) ||e(0)|| exp(-alpha t), alpha = " + fmt(r.certified_alpha, 4) +
                   ", cond P = " + fmt(r.cond_P, 3));
  gp << "\nunset multiplot\nset output\n";

  const std::string cmd = "gnuplot 2>" + err.path;
  FILE* p = popen(cmd.c_str(), "w");
  if (!p) throw std::runtime_error("plot_png: cannot start gnuplot");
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
    throw std::runtime_error("plot_png: gnuplot failed (status " + std::to_string(status) + "): " + errtext);
  // mkstemp creates 0600; a plot is an ordinary output file (rw-r--r--, as fopen with umask 022).
  fs::permissions(img.path, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read,
                  ec);
  fs::rename(img.path, target, ec);
  if (ec) throw std::runtime_error("plot_png: cannot rename " + img.path + " to " + path + ": " + ec.message());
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
    const SimulationResult r = simulate(model, gains, sk);
    ++out.runs;
    const double ef = r.finite && !r.t.empty() ? (r.x.back() - r.xhat.back()).norm()
                                                : std::numeric_limits<double>::infinity();
    if (!r.finite) ++out.blown_up;
    if (ef <= converge_ratio * sk.error0.norm()) ++out.converged;
    out.worst_final_error = std::max(out.worst_final_error, ef);
  }
  out.share_converged = static_cast<double>(out.converged) / static_cast<double>(out.runs);
  return out;
}

}  // namespace tsobs::verify
