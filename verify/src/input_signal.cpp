// Simulation inputs and measurement noise (input_signal.hpp, docs/design.md §6.4).
#include "tsobs/verify/input_signal.hpp"

#include "tsobs/model/expression.hpp"
#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <stdexcept>

namespace tsobs::verify {

InputSignal default_input(const TSModel& model) {
  const int m = model.m();
  InputSignal s;
  s.u = [m](double t) { return Vec::Constant(m, std::sin(std::numbers::pi * t)); };  // the paper's test input
  s.description = m == 0 ? std::string("no input")
                         : (m == 1 ? model.inputs[0] : std::string("every input")) + " = sin(pi t) (the default)";
  return s;
}

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

std::string list_names(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t k = 0; k < names.size(); ++k) s += (k ? ", " : "") + names[k];
  return s;
}

}  // namespace

InputSignal input_from_expressions(const TSModel& model, const std::vector<std::string>& specs, const std::string& flag) {
  const int m = model.m();
  if (m == 0) throw std::invalid_argument(flag + ": the model has no inputs");
  if (specs.empty()) throw std::invalid_argument(flag + ": expected one expression of t per input");
  std::size_t named = 0;
  for (const std::string& s : specs) named += s.find('=') != std::string::npos;
  if (named != 0 && named != specs.size())
    throw std::invalid_argument(flag + ": give every input as NAME=EXPR or none (expressions in the order " +
                                list_names(model.inputs) + "), not both");
  // The expression of each input, in the model's order.
  std::vector<std::string> text(static_cast<std::size_t>(m));
  if (named == 0) {
    if (static_cast<int>(specs.size()) != m)
      throw std::invalid_argument(flag + ": expected " + std::to_string(m) + " expression(s) of t, one per input (" +
                                  list_names(model.inputs) + "), got " + std::to_string(specs.size()));
    text = specs;
  } else {
    std::vector<bool> given(static_cast<std::size_t>(m), false);
    for (const std::string& s : specs) {
      const auto eq = s.find('=');
      const std::string name = trim(s.substr(0, eq));
      const auto it = std::find(model.inputs.begin(), model.inputs.end(), name);
      if (it == model.inputs.end())
        throw std::invalid_argument(flag + " " + s + ": unknown input '" + name + "' (the model's inputs: " +
                                    list_names(model.inputs) + ")");
      const auto i = static_cast<std::size_t>(it - model.inputs.begin());
      if (given[i]) throw std::invalid_argument(flag + ": input '" + name + "' given twice");
      given[i] = true;
      text[i] = s.substr(eq + 1);
    }
    for (int i = 0; i < m; ++i)
      if (!given[static_cast<std::size_t>(i)])
        throw std::invalid_argument(flag + ": no expression for input '" + model.inputs[static_cast<std::size_t>(i)] +
                                    "' (with NAME=EXPR every input needs one: " + list_names(model.inputs) + ")");
  }
  const SymbolSpace space({"t"}, {});
  auto tapes = std::make_shared<std::vector<Tape>>();
  InputSignal out;
  for (int i = 0; i < m; ++i) {
    const std::string& name = model.inputs[static_cast<std::size_t>(i)];
    const std::string& e = text[static_cast<std::size_t>(i)];
    try {
      tapes->push_back(compile(parse_expression(e, space), space, {}));
    } catch (const ExpressionError& err) {
      throw std::invalid_argument(flag + " " + name + " = '" + e + "': " + err.what() +
                                  " (an expression of t: numbers, pi, + - * / ^ and sin cos tan exp log sqrt abs tanh)");
    } catch (const std::invalid_argument& err) {
      throw std::invalid_argument(flag + " " + name + " = '" + e + "': " + err.what());
    }
    out.description += (i ? ", " : "") + name + " = " + trim(e);
  }
  out.u = [tapes](double t) {
    Vec u(static_cast<Eigen::Index>(tapes->size()));
    for (std::size_t i = 0; i < tapes->size(); ++i) u(static_cast<Eigen::Index>(i)) = (*tapes)[i].eval(&t);
    return u;
  };
  return out;
}

const char* to_string(Interpolation i) { return i == Interpolation::ZeroOrderHold ? "zoh" : "linear"; }

Interpolation parse_interpolation(const std::string& name, const std::string& flag) {
  if (name == "zoh") return Interpolation::ZeroOrderHold;
  if (name == "linear") return Interpolation::Linear;
  throw std::invalid_argument(flag + ": expected zoh (zero-order hold) or linear, got '" + name + "'");
}

InputSignal input_from_log(const TSModel& model, const SampleLog& log, Interpolation interpolation, double t_end,
                           const std::string& flag) {
  const std::string src = flag + " " + log.source + ": ";
  if (model.m() == 0) throw std::invalid_argument(flag + ": the model has no inputs");
  if (!(std::isfinite(t_end) && t_end > 0.0)) throw std::invalid_argument(flag + ": the horizon must be finite and > 0");
  const std::size_t N = log.t.size();
  if (N == 0) throw std::invalid_argument(src + "no rows");
  if (log.u.size() != N) throw std::invalid_argument(src + "the input columns and the times have different lengths");
  for (const Vec& u : log.u)
    if (u.size() != model.m()) throw std::invalid_argument(src + "a row does not have one value per input");
  if (log.t.front() > 0.0)
    throw std::invalid_argument(src + "column 't' starts at " + fmt(log.t.front(), 10) +
                                " s; the simulation starts at t = 0 (the rows must cover [0, t_end])");
  if (log.t.back() < t_end)
    throw std::invalid_argument(src + "column 't' ends at " + fmt(log.t.back(), 10) + " s, before the horizon t_end = " +
                                fmt(t_end, 10) + " s (shorten --t-end or extend the profile)");
  auto t = std::make_shared<std::vector<double>>(log.t);
  auto u = std::make_shared<std::vector<Vec>>(log.u);
  InputSignal out;
  for (double tk : log.t)
    if (tk > 0.0 && tk < t_end) out.breakpoints.push_back(tk);
  const double mean = N > 1 ? (log.t.back() - log.t.front()) / static_cast<double>(N - 1) : 1.0;
  if (interpolation == Interpolation::ZeroOrderHold) {
    out.held = true;
    const double tol = 1e-6 * mean;
    out.u = [t, u, tol](double s) -> Vec {
      // The last row with t_k <= s (+ tol): it holds until the next row.
      const auto it = std::upper_bound(t->begin(), t->end(), s + tol);
      const std::size_t k = it == t->begin() ? 0 : static_cast<std::size_t>(it - t->begin()) - 1;
      return (*u)[k];
    };
  } else {
    out.u = [t, u](double s) -> Vec {
      const auto it = std::upper_bound(t->begin(), t->end(), s);
      if (it == t->begin()) return u->front();
      if (it == t->end()) return u->back();
      const std::size_t k = static_cast<std::size_t>(it - t->begin()) - 1;
      const double w = (s - (*t)[k]) / ((*t)[k + 1] - (*t)[k]);
      return (1.0 - w) * (*u)[k] + w * (*u)[k + 1];
    };
  }
  std::string cols;
  for (std::size_t i = 0; i < model.inputs.size(); ++i) cols += (i ? ", " : "") + log_input_column(model.inputs[i]);
  out.description = cols + " from " + log.source + " (" +
                    (interpolation == Interpolation::ZeroOrderHold ? "zero-order hold" : "linear interpolation") +
                    " between its " + std::to_string(N) + " rows, t in [" + fmt(log.t.front(), 6) + ", " +
                    fmt(log.t.back(), 6) + "] s)";
  return out;
}

InputSignal input_from_csv(const TSModel& model, const std::string& path, Interpolation interpolation, double t_end,
                           const std::string& flag) {
  LogReadSettings ls;
  ls.inputs_only = true;
  SampleLog log;
  try {
    log = read_sample_log(path, model, ls);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(flag + " " + e.what());
  }
  return input_from_log(model, log, interpolation, t_end, flag);
}

std::vector<Vec> gaussian_noise(const Vec& sigma, std::size_t count, std::uint64_t seed) {
  for (Eigen::Index i = 0; i < sigma.size(); ++i)
    if (!(std::isfinite(sigma(i)) && sigma(i) >= 0.0))
      throw std::invalid_argument("noise: sigma " + std::to_string(i + 1) + " must be finite and >= 0, got " +
                                  fmt(sigma(i), 6));
  std::mt19937_64 rng(seed);
  constexpr double k53 = 1.0 / 9007199254740992.0;  // 2^-53
  double spare = 0.0;
  bool have_spare = false;
  auto normal = [&]() {
    if (have_spare) {
      have_spare = false;
      return spare;
    }
    const double u1 = static_cast<double>((rng() >> 11) + 1) * k53;  // (0, 1]: log(u1) is finite
    const double u2 = static_cast<double>(rng() >> 11) * k53;        // [0, 1)
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare = r * std::sin(2.0 * std::numbers::pi * u2);
    have_spare = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  };
  std::vector<Vec> out(count, Vec::Zero(sigma.size()));
  for (std::size_t k = 0; k < count; ++k)
    for (Eigen::Index i = 0; i < sigma.size(); ++i) {
      const double z = normal();
      out[k](i) = sigma(i) == 0.0 ? 0.0 : sigma(i) * z;
    }
  return out;
}

}  // namespace tsobs::verify
