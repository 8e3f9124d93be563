#pragma once
// Model files (JSON, docs/design.md §7). Two forms:
//
//  1. A general T-S model:
//     { "name": "example", "states": ["x1","x2"], "inputs": ["u"], "outputs": ["y"],
//       "rules": [ {"A": [[...],[...]], "B": [[...],[...]]}, ... ],
//       "C": [[1, 0]],
//       // optional:
//       "description": "...",
//       "premises": [ {"name": "z1", "min": -1, "max": 1, "coeffs": {"x1": 1.0}} ],
//       "domain": {"x1": [-1, 1], "x2": [-2, 2]},          // every state
//       "input_range": [-1, 1] or {"u": [-1, 1]},
//       "mismatch": {"H": [[...]], "E": [[...]], "beta": 0.1},  // beta -> beta_required_structured
//       "jacobian_vertices": [ [[...]], ... ],
//       "beta_required": 0.5 }                               // -> beta_required_upper
//     "inputs" is required ([] for none); "outputs" is optional (default y1..yp) and must match
//     C's rows. With premises, the rule count must be 2^premises (Table 2 order) and the model
//     gets a plant (f = ts_rhs) so it can be simulated; several rules without premises load
//     (they can be designed, not simulated).
//
//  2. A built-in plant:
//     { "plant": "fjrm", "name": "...", "coordinates": "full"|"twist",
//       "premise_set": "paper16"|"z2", "measured": ["x4"],
//       "parameters": {"Jm": 0.0059, ...}, "domain": {"x1": [0, 6.283], ...},
//       "input_range": [-1, 1] }
//     Every key optional except "plant". The domain overrides Table 4 per state and is always
//     given in the full coordinates x1..x6 (the twist box follows from it).
//
// Validation on load names the field: wrong dimensions, ragged rows, NaN/Inf (also as strings),
// empty rule list, inconsistent n across rules, unknown state names or keys, duplicate keys or
// names, min >= max, rule count != 2^premises, not JSON (with nlohmann's position), not UTF-8.
// Every error is a ModelFileError (a std::invalid_argument) whose what() starts with the field
// path, e.g. "rules[1].A: row 0 has 3 entries, expected 2 (in model.json)"; errors about the
// file as a whole (unreadable, not JSON, not UTF-8) start with the file name instead.

#include "tsobs/model/ts_model.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

namespace tsobs {

class ModelFileError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Parses and validates a model from JSON text. `source` names the file in messages.
TSModel parse_model(const std::string& text, const std::string& source = "<model>");
/// Reads a model file; throws ModelFileError (unreadable file, bad JSON, bad content).
TSModel load_model_file(const std::string& path);
/// The model from an already-parsed JSON object.
TSModel model_from_json(const nlohmann::json& j, const std::string& source = "<model>");

/// Canonical JSON of the model's data (names, A_i, B_i, C, premises, domain, mismatch) with
/// numbers at full precision: the input of the fingerprint.
nlohmann::json canonical_model_json(const TSModel& model);
/// 64-bit FNV-1a of the canonical JSON, as "fnv1a64:<16 hex digits>". Identifies the model a
/// gains file was designed for (not a cryptographic hash).
std::string model_fingerprint(const TSModel& model);

/// Matrix <-> JSON array of rows. from_json throws ModelFileError naming `field`.
nlohmann::json matrix_to_json(const Mat& M);
Mat matrix_from_json(const nlohmann::json& j, const std::string& field, int rows = -1, int cols = -1);

}  // namespace tsobs
