#pragma once
// The physical parameters of a model and the model rebuilt with one of them changed
// (docs/design.md §11, the robustness check): a plant file's `parameters`, the FJRM's Table 3.
// A general T-S model file has none (its matrices are the data).

#include "tsobs/model/ts_model.hpp"

#include <string>
#include <utility>
#include <vector>

namespace tsobs {

/// (name, value) of every physical parameter, in the file's order (the FJRM's: Table 3's).
std::vector<std::pair<std::string, double>> model_parameters(const TSModel& model);

/// The model rebuilt from its source with parameter `name` = value: the same domain, sensors and
/// construction, and the same numbers the file gives (mismatch, beta_required, ...). Throws
/// std::invalid_argument when the parameter is unknown or the rebuilt model is invalid (an
/// inertia <= 0, an entry unbounded on the domain).
TSModel with_parameter(const TSModel& model, const std::string& name, double value);

}  // namespace tsobs
