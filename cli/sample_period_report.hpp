#pragma once
// The options and the report of the discrete observer's sample period (docs/design.md §12),
// shared by verify, design, simulate, estimate and export-c.
#include "commands.hpp"

#include "tsobs/verify/sample_period.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace tsobs::cli {

struct SampleTimeOptions {
  std::optional<double> sample_time;  ///< --sample-time TS [s]
  std::string method = "euler";       ///< --method euler | rk4
};
enum class SampleTimeFlag {
  Optional,     ///< --sample-time switches the discrete observer on; --method needs it
  Required,     ///< export-c
  Independent,  ///< estimate: the log gives the period when --sample-time does not
};
/// Registers --sample-time (with `help`) and --method.
void add_sample_time_options(CLI::App& app, SampleTimeOptions& o, const std::string& help,
                             SampleTimeFlag kind = SampleTimeFlag::Optional);
/// --method as the library's enum; throws std::invalid_argument naming the flag.
verify::DiscreteMethod method_of(const SampleTimeOptions& o);

/// The certificate at T and the largest certified period, as run by `verify --sample-time`.
struct SamplePeriodReport {
  verify::SamplePeriodCertificate at;
  verify::MaxSampleTime max;
  double time_s = 0.0;  ///< both computations
};
/// other_model: `verify --against` (SamplePeriodSettings::other_model).
SamplePeriodReport run_sample_period(const TSModel& model, const GainsFile& gains, double sample_time,
                                     verify::DiscreteMethod method, bool other_model = false);

void print_sample_period(std::ostream& os, const SamplePeriodReport& r);
/// {"sample_time_verdict", "max_sample_time", "sample_period": {...}} to merge into a report.
nlohmann::json sample_period_json(const SamplePeriodReport& r);

/// A sampled run (simulate --sample-time, or estimate on a log with every state) against the
/// certificate at its period: the defect d_k of the plant's motion, the ball it implies, and
/// whether ‖e_k‖_P stayed below the certified bound (x empty: the certificate only). Prints
/// (text) and fills `j` (JSON).
void report_sampled_run(std::ostream& os, nlohmann::json& j, const TSModel& model, const GainsFile& gains,
                        const verify::DiscreteObserver& observer, const std::vector<Vec>& x, const std::vector<Vec>& xhat,
                        const std::vector<Vec>& u, const std::vector<Vec>& y);

}  // namespace tsobs::cli
