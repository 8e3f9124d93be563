#pragma once
// Private to tsobs_model: the plant-file form of a model file (plant_file.cpp).
#include "tsobs/model/ts_model.hpp"

#include <nlohmann/json.hpp>

namespace tsobs {

/// A model from a plant file's JSON object (the form with "A" and no "rules"). Throws
/// ModelFileError or std::invalid_argument whose message starts with the field.
TSModel plant_file_from_json(const nlohmann::json& j);

}  // namespace tsobs
