// The plant-file form of a model file (docs/design.md §7, §11): a plant in quasi-LPV form,
// x' = A(x)x + B(x)u, y = Cx, with the entries of A and B as expressions, turned into its exact
// T-S model by the sector construction (sector_model.hpp).
#include "plant_file.hpp"

#include "json_fields.hpp"

#include "tsobs/model/sector_model.hpp"

namespace tsobs {

using nlohmann::json;
using namespace fields;

namespace {

/// An entry of A or B: a string is an expression, a number a constant (its shortest round-trip
/// text, which the expression parser reads back to the same double).
std::string entry_text(const json& v, const std::string& field) {
  if (v.is_string()) return v.get<std::string>();
  return fmt(get_number(v, field), kRoundTripDigits);
}

std::vector<std::vector<std::string>> expression_matrix(const json& j, const std::string& field, int rows, int cols) {
  if (!j.is_array()) fail(field, std::string("expected an array of rows, got ") + j.type_name());
  if (!j.empty() && !j[0].is_array())
    fail(field, "expected an array of rows (e.g. [[\"0\", \"1\"], [\"-sin(x1)\", 0]]); a matrix is never given flat");
  if (static_cast<int>(j.size()) != rows)
    fail(field, "has " + std::to_string(j.size()) + " rows, expected " + std::to_string(rows) + " (one per state)");
  std::vector<std::vector<std::string>> out(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    const json& row = j[static_cast<std::size_t>(r)];
    if (!row.is_array()) fail(at(field, static_cast<std::size_t>(r)), std::string("expected a row, got ") + row.type_name());
    if (static_cast<int>(row.size()) != cols)
      fail(field, "row " + std::to_string(r) + " has " + std::to_string(row.size()) + " entries, expected " + std::to_string(cols));
    for (int c = 0; c < cols; ++c)
      out[static_cast<std::size_t>(r)].push_back(
          entry_text(row[static_cast<std::size_t>(c)], field + "[" + std::to_string(r) + "][" + std::to_string(c) + "]"));
  }
  return out;
}

}  // namespace

TSModel plant_file_from_json(const json& j) {
  check_keys(j, "", {"name", "description", "states", "inputs", "outputs", "parameters", "premises", "A", "B", "C",
                     "domain", "input_range", "mismatch", "jacobian_vertices", "beta_required", "max_premises"});
  QuasiLpvPlant p;
  const std::string name = j.contains("name") ? get_string(j["name"], "name") : "plant";
  check_name(name, "name");
  if (j.contains("description")) get_string(j["description"], "description");
  p.states = get_names(require(j, "", "states"), "states", false, "states");
  p.inputs = j.contains("inputs") ? get_names(j["inputs"], "inputs", true, "inputs") : std::vector<std::string>{};
  const int n = static_cast<int>(p.states.size());
  const int m = static_cast<int>(p.inputs.size());

  if (j.contains("parameters")) {
    const json& ps = require_object(j["parameters"], "parameters");
    for (auto it = ps.begin(); it != ps.end(); ++it) {
      check_name(it.key(), join("parameters", it.key()));
      p.parameter_names.push_back(it.key());
      p.parameter_values.push_back(get_number(it.value(), join("parameters", it.key())));
    }
  }
  if (j.contains("premises")) {
    const json& ps = require_array(j["premises"], "premises");
    if (ps.empty()) fail("premises", "empty (omit the key for the automatic choice: one premise per distinct entry)");
    for (std::size_t k = 0; k < ps.size(); ++k) {
      const std::string f = at("premises", k);
      require_object(ps[k], f);
      check_keys(ps[k], f, {"name", "expression"});
      const std::string pn = get_string(require(ps[k], f, "name"), join(f, "name"));
      check_name(pn, join(f, "name"));
      p.premises.push_back({pn, get_string(require(ps[k], f, "expression"), join(f, "expression"))});
    }
  }
  p.A = expression_matrix(require(j, "", "A"), "A", n, n);
  if (j.contains("B"))
    p.B = expression_matrix(j["B"], "B", n, m);
  else if (m == 0)
    p.B.assign(static_cast<std::size_t>(n), {});
  else
    fail("B", "missing (the plant has " + std::to_string(m) + " input(s))");
  p.C = read_output_matrix(j, n, p.outputs);
  if (!j.contains("domain"))
    fail("domain", "missing: the sector construction bounds every premise over the domain box (give every state a range)");
  p.domain = named_box(require_object(j["domain"], "domain"), "domain", p.states, "state", " (give every state a range)");

  // input_range, mismatch, jacobian_vertices, beta_required: read as for the general model.
  TSModel shared;
  shared.states = p.states;
  shared.inputs = p.inputs;
  read_shared_fields(j, shared);
  p.input_range = shared.input_range;

  SectorSettings s;
  if (j.contains("max_premises")) {
    const double v = get_number(j["max_premises"], "max_premises");
    if (!(v >= 0.0 && v <= 20.0 && v == std::floor(v))) fail("max_premises", "expected an integer in [0, 20], got " + fmt(v));
    s.max_premises = static_cast<int>(v);
  }
  TSModel model = make_sector_model(p, s);  // std::invalid_argument naming the entry
  model.name = name;
  model.mismatch = shared.mismatch;
  model.beta_required_structured = shared.beta_required_structured;
  model.beta_required_structured_from = shared.beta_required_structured_from;
  model.beta_required_upper = shared.beta_required_upper;
  model.beta_required_upper_from = shared.beta_required_upper_from;
  if (!shared.jacobian_vertices.empty()) {  // the user's vertices replace the certified ones
    model.jacobian_vertices = shared.jacobian_vertices;
    model.jacobian_vertices_from = Provenance::Given;
  }
  return model;
}

}  // namespace tsobs
