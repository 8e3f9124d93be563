#pragma once
// Options shared by `design` and `export-sdpa`: the same flags build the same LMI problem.
#include "commands.hpp"

#include "tsobs/synth/conditions.hpp"

#include <optional>
#include <string>

namespace tsobs::cli {

struct DesignOptions {
  std::string model_path;
  std::string condition;
  std::string objective;  ///< empty: max-beta for lipschitz/structured without --beta, else feasible
  double alpha = 0.0;
  std::optional<double> beta;
  std::string bound_p = "1e4";
  std::string bound_w = "1e4";
  double epsilon = 1e-6;
  std::string normalisation = "p-ge-i";
  double alpha_max = 1e3;
  /// --sample-time / --method: the discrete observer (docs/design.md §12). For Euler with nominal
  /// or dmvt its vertex blocks are part of the design problem; otherwise the period is certified
  /// after the design only.
  std::optional<double> sample_time;
  std::string method = "euler";
  /// The discrete blocks are designed for (Euler, nominal or dmvt), not only certified afterwards.
  bool designs_for_sample_time() const;
};

void add_design_options(CLI::App& app, DesignOptions& o);

/// CLI11 validators with readable messages (CLI11 prefixes the flag: "--time-limit: expected the
/// time limit [s], a finite number > 0, got '-1'"). CLI::PositiveNumber and friends print their
/// range as 0 .. DBL_MAX written out in 309 digits.
/// A finite number v with v > lo (strict) or v >= lo, and v < hi when hi is given (strict).
CLI::Validator finite_number(const std::string& what, double lo, bool lo_strict,
                             std::optional<double> hi_strict = std::nullopt);
/// An integer >= lo (for counts and seeds).
CLI::Validator integer_at_least(const std::string& what, long long lo);
/// Settings from the flags; throws std::invalid_argument naming the flag.
synth::DesignSettings to_settings(const DesignOptions& o);

}  // namespace tsobs::cli
