#pragma once
// The input u(t) of a simulation (docs/design.md §6.4): the paper's sin(πt), one expression of t
// per input (`simulate --input`, parsed by the plant files' expression parser, docs/design.md
// §11), or a CSV profile (`simulate --input-csv`, the log format of log_csv.hpp) held or
// interpolated between its rows, and the Gaussian measurement noise of `simulate --noise`.

#include "tsobs/model/ts_model.hpp"
#include "tsobs/verify/log_csv.hpp"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace tsobs::verify {

struct InputSignal {
  /// u(t), one value per model input. Empty: the default sin(πt) on every input.
  std::function<Vec(double)> u;
  /// Times in (0, t_end) where u may jump or kink (a CSV profile's rows): the continuous
  /// simulation ends its integration steps there and restarts, so that the integrator never
  /// steps across them.
  std::vector<double> breakpoints;
  /// u is constant between consecutive breakpoints (zero-order hold): the continuous simulation
  /// evaluates it once per interval, at its midpoint, so that a row time rounded off by an ulp
  /// never shifts the held value to the neighbouring interval.
  bool held = false;
  /// What it is, for reports ("u = sin(pi t)", "u = 0.5*sin(2*t)", "u_u from log.csv, ...").
  std::string description;
};

/// sin(πt) on every input.
InputSignal default_input(const TSModel& model);

/// One expression of t per input: either every spec is EXPR, in the model's input order, or every
/// spec is NAME=EXPR, each input once. An expression uses t, numbers, pi and the functions of the
/// plant-file grammar (expression.hpp). Throws std::invalid_argument starting with `flag` and
/// naming the input (and, for a syntax error or an unknown name, the position in its expression).
InputSignal input_from_expressions(const TSModel& model, const std::vector<std::string>& specs,
                                   const std::string& flag = "--input");

enum class Interpolation { ZeroOrderHold, Linear };
const char* to_string(Interpolation i);
/// "zoh" | "linear"; throws std::invalid_argument naming `flag` otherwise.
Interpolation parse_interpolation(const std::string& name, const std::string& flag);

/// A CSV profile (columns t and u_<input>; the y_, state, _hat and e_ columns of a simulation CSV
/// are allowed and ignored, rows need not be evenly spaced): u between rows k and k+1 is u_k
/// (zero-order hold: u_k holds on [t_k, t_{k+1}), with a tolerance of 1e-6 of the mean spacing
/// on t_k, so that a row time printed with 10 digits still starts its own interval) or the
/// straight line between u_k and u_{k+1} (linear). The rows must cover [0, t_end]: t_0 <= 0 and
/// t_last >= t_end. Throws std::invalid_argument starting with `flag` and the file.
InputSignal input_from_log(const TSModel& model, const SampleLog& log, Interpolation interpolation, double t_end,
                           const std::string& flag = "--input-csv");
/// Reads the file (log_csv.hpp, LogReadSettings::inputs_only) and calls input_from_log.
InputSignal input_from_csv(const TSModel& model, const std::string& path, Interpolation interpolation, double t_end,
                           const std::string& flag = "--input-csv");

/// `count` vectors of independent Gaussian noise, v_k(i) ~ N(0, sigma(i)²), from std::mt19937_64
/// seeded with `seed` and the Box–Muller transform (not std::normal_distribution, whose output
/// differs between standard libraries): the same seed gives the same numbers everywhere. Two
/// uniforms per pair of values, drawn output by output, sample by sample. sigma(i) = 0 gives
/// exact zeros. Throws std::invalid_argument for a negative or non-finite sigma.
std::vector<Vec> gaussian_noise(const Vec& sigma, std::size_t count, std::uint64_t seed);

}  // namespace tsobs::verify
