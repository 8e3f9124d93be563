#include "design_options.hpp"

#include "tsobs/model/format.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tsobs::cli {
namespace {

/// The whole of `s` as a finite number, or nothing (empty, trailing characters, NaN, inf, out of
/// range).
std::optional<double> finite_value(const std::string& s) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used != s.size() || s.empty() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<double> parse_bound(const std::string& s, const char* flag) {
  if (s == "none") return std::nullopt;
  const std::optional<double> v = finite_value(s);
  if (!v || *v <= 0.0)
    throw std::invalid_argument(std::string(flag) + ": expected a positive number or 'none', got '" + s + "'");
  return v;
}

}  // namespace

CLI::Validator finite_number(const std::string& what, double lo, bool lo_strict, std::optional<double> hi_strict) {
  std::string range = std::string(lo_strict ? "> " : ">= ") + tsobs::fmt(lo);
  if (hi_strict) range = "in " + std::string(lo_strict ? "(" : "[") + tsobs::fmt(lo) + ", " + tsobs::fmt(*hi_strict) + ")";
  const std::string expect = "expected " + what + ", a finite number " + range;
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        const std::optional<double> v = finite_value(s);
        const bool ok = v && (lo_strict ? *v > lo : *v >= lo) && (!hi_strict || *v < *hi_strict);
        return ok ? std::string() : expect + ", got '" + s + "'";
      },
      "NUMBER " + range, "finite_number");
}

CLI::Validator integer_at_least(const std::string& what, long long lo) {
  const std::string expect = "expected " + what + ", an integer >= " + std::to_string(lo);
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        std::size_t used = 0;
        long long v = 0;
        try {
          v = std::stoll(s, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        return used == s.size() && !s.empty() && v >= lo ? std::string() : expect + ", got '" + s + "'";
      },
      "INT >= " + std::to_string(lo), "integer_at_least");
}

void add_design_options(CLI::App& app, DesignOptions& o) {
  app.add_option("MODEL", o.model_path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
  app.add_option("--condition,-c", o.condition, "nominal | lipschitz | structured | dmvt")->required();
  app.add_option("--objective,-o", o.objective,
                 "feasible | max-beta | max-alpha (default: max-beta for lipschitz/structured without "
                 "--beta, else feasible)");
  app.add_option("--alpha", o.alpha, "Decay rate alpha >= 0 (ignored by max-alpha, which optimises it)")
      ->check(finite_number("the decay rate alpha", 0.0, false));
  app.add_option("--beta", o.beta, "Mismatch bound beta >= 0 (lipschitz/structured, when not optimised)")
      ->check(finite_number("the mismatch bound beta", 0.0, false));
  app.add_option("--bound-p", o.bound_p, "P <= K*I (K > 0) or 'none'");
  app.add_option("--bound-w", o.bound_w, "||W_i|| <= K (K > 0) or 'none'");
  app.add_option("--epsilon", o.epsilon, "Explicit margin: blocks <= -epsilon*I")
      ->check(finite_number("the margin epsilon", 0.0, true));
  app.add_option("--normalisation", o.normalisation, "p-ge-i (P >= I) | trace (trace P = n)");
  app.add_option("--alpha-max", o.alpha_max, "Upper bound of alpha for max-alpha")
      ->check(finite_number("the upper bound of alpha", 0.0, true));
  CLI::Option* ts = app.add_option("--sample-time", o.sample_time,
                                   "Sample period [s] of the discrete observer: Euler with nominal or dmvt adds its vertex "
                                   "blocks to the problem (designs for it); otherwise the period is certified after the "
                                   "design (docs/design.md §12)")
                        ->check(finite_number("the sample period in seconds", 0.0, true));
  app.add_option("--method", o.method, "Discretisation of the observer over one period with u, y held: euler | rk4")
      ->needs(ts);
}

bool DesignOptions::designs_for_sample_time() const {
  return sample_time && method == "euler" && (condition == "nominal" || condition == "dmvt");
}

synth::DesignSettings to_settings(const DesignOptions& o) {
  synth::DesignSettings s;
  s.condition = synth::parse_condition(o.condition);
  const bool has_beta_cond =
      s.condition == synth::Condition::Lipschitz || s.condition == synth::Condition::Structured;
  if (o.objective.empty())
    s.objective = (has_beta_cond && !o.beta) ? synth::Objective::MaxBeta : synth::Objective::Feasible;
  else
    s.objective = synth::parse_objective(o.objective);
  if (!std::isfinite(o.alpha) || o.alpha < 0.0)
    throw std::invalid_argument("--alpha: expected a finite number >= 0, got " + std::to_string(o.alpha));
  s.alpha = o.alpha;
  if (o.beta && (!std::isfinite(*o.beta) || *o.beta < 0.0))
    throw std::invalid_argument("--beta: expected a finite number >= 0, got " + std::to_string(*o.beta));
  if (o.beta && !has_beta_cond)
    throw std::invalid_argument("--beta: the " + o.condition + " condition has no beta");
  if (o.beta && s.objective == synth::Objective::MaxBeta)
    throw std::invalid_argument("--beta: max-beta optimises beta; drop --beta or choose another --objective");
  s.beta = o.beta;
  s.bound_p = parse_bound(o.bound_p, "--bound-p");
  s.bound_w = parse_bound(o.bound_w, "--bound-w");
  if (!std::isfinite(o.epsilon) || o.epsilon <= 0.0)
    throw std::invalid_argument("--epsilon: expected a finite number > 0, got " + std::to_string(o.epsilon));
  s.epsilon = o.epsilon;
  if (o.normalisation == "p-ge-i")
    s.normalisation = synth::Normalisation::PGreaterEqualI;
  else if (o.normalisation == "trace")
    s.normalisation = synth::Normalisation::TraceEqualsN;
  else
    throw std::invalid_argument("--normalisation: expected p-ge-i or trace, got '" + o.normalisation + "'");
  if (!std::isfinite(o.alpha_max) || o.alpha_max <= 0.0)
    throw std::invalid_argument("--alpha-max: expected a finite number > 0");
  s.alpha_max = o.alpha_max;
  if (o.method != "euler" && o.method != "rk4")
    throw std::invalid_argument("--method: expected euler or rk4, got '" + o.method + "'");
  if (o.designs_for_sample_time()) s.sample_time = *o.sample_time;
  s.validate();
  return s;
}

}  // namespace tsobs::cli
