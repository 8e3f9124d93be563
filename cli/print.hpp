#pragma once
// Text and JSON rendering shared by the subcommands.
#include "tsobs/model/detectability.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/ts_model.hpp"

#include <nlohmann/json.hpp>

#include <ostream>
#include <string>

namespace tsobs::cli {

/// The reports' numbers: tsobs::fmt with "n/a" for a value that does not apply (NaN).
inline std::string fmt(double v, int digits = 6) { return tsobs::fmt(v, digits, "n/a"); }
std::string rule_label(const TSModel& model, int rule);

void print_model(std::ostream& os, const TSModel& model);
void print_detectability(std::ostream& os, const TSModel& model, const DetectabilityReport& rep);
nlohmann::json analyze_json(const TSModel& model, const DetectabilityReport& rep);
/// The quotient as a general model file (rules and C; no premises, domain or plant).
nlohmann::json quotient_model_json(const TSModel& quotient);

}  // namespace tsobs::cli
