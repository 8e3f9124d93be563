// Model files (docs/design.md §7): parsing with exhaustive, field-named validation, and the canonical
// form behind the model fingerprint.
#include "tsobs/model/model_file.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/sector_model.hpp"
#include "tsobs/model/trust_checks.hpp"

#include "json_fields.hpp"
#include "plant_file.hpp"
#include "json_text.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <vector>

namespace tsobs {

using nlohmann::json;

namespace {

using namespace fields;

json vec_to_json(const Vec& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i) + 0.0);  // + 0.0 maps −0 to +0
  return a;
}

// ---- UTF-8 and JSON text -------------------------------------------------------------------

/// Offset of the first byte that breaks UTF-8 (RFC 3629: no overlongs, no surrogates, <= U+10FFFF),
/// or npos.
std::size_t first_invalid_utf8(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned c = b[i];
    std::size_t len;
    unsigned lo = 0x80, hi = 0xBF;
    if (c < 0x80) { ++i; continue; }
    if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c >= 0xE0 && c <= 0xEF) { len = 3; if (c == 0xE0) lo = 0xA0; if (c == 0xED) hi = 0x9F; }
    else if (c >= 0xF0 && c <= 0xF4) { len = 4; if (c == 0xF0) lo = 0x90; if (c == 0xF4) hi = 0x8F; }
    else return i;
    if (i + len > n) return i;
    if (b[i + 1] < lo || b[i + 1] > hi) return i;
    for (std::size_t k = 2; k < len; ++k)
      if (b[i + k] < 0x80 || b[i + k] > 0xBF) return i;
    i += len;
  }
  return std::string::npos;
}

}  // namespace

// ---- fields both the general model and the plant file have ---------------------------------

Mat fields::read_output_matrix(const json& j, int n, std::vector<std::string>& outputs) {
  Mat C = matrix_from_json(require(j, "", "C"), "C", -1, n);
  if (C.rows() == 0) fail("C", "no rows (the observer needs at least one output)");
  if (j.contains("outputs")) {
    outputs = get_names(j["outputs"], "outputs", false, "outputs");
    if (static_cast<Eigen::Index>(outputs.size()) != C.rows())
      fail("outputs", std::to_string(outputs.size()) + " names, but C has " + std::to_string(C.rows()) + " rows");
  } else {
    for (Eigen::Index r = 0; r < C.rows(); ++r) outputs.push_back(std::string("y").append(std::to_string(r + 1)));
  }
  return C;
}

void fields::read_shared_fields(const json& j, TSModel& m) {
  const int n = m.n();
  const int nu = m.m();
  if (j.contains("input_range")) {
    const json& r = j["input_range"];
    if (nu == 0) fail("input_range", "the model has no inputs");
    Box b;
    b.lo = Vec::Zero(nu);
    b.hi = Vec::Zero(nu);
    if (r.is_array()) {  // one [min, max] for every input
      const auto [lo, hi] = get_interval(r, "input_range");
      b.lo.setConstant(lo);
      b.hi.setConstant(hi);
    } else {
      b = named_box(require_object(r, "input_range"), "input_range", m.inputs, "input", "");
    }
    m.input_range = b;
  }

  if (j.contains("mismatch")) {
    const json& mm = require_object(j["mismatch"], "mismatch");
    check_keys(mm, "mismatch", {"H", "E", "beta"});
    Mismatch x;
    x.H = matrix_from_json(require(mm, "mismatch", "H"), "mismatch.H", n, -1);
    if (x.H.cols() == 0) fail("mismatch.H", "no columns");
    x.E = matrix_from_json(require(mm, "mismatch", "E"), "mismatch.E", -1, n);
    if (x.E.rows() == 0) fail("mismatch.E", "no rows");
    if (mm.contains("beta")) {
      const double b = get_number(mm["beta"], "mismatch.beta");
      if (b < 0.0) fail("mismatch.beta", "must be >= 0, got " + fmt(b, kRoundTripDigits));
      m.beta_required_structured = b;
      m.beta_required_structured_from = Provenance::Given;
    }
    m.mismatch = x;
  }

  if (j.contains("jacobian_vertices")) {
    const json& jv = require_array(j["jacobian_vertices"], "jacobian_vertices");
    if (jv.empty()) fail("jacobian_vertices", "empty (omit the key when there are none)");
    for (std::size_t v = 0; v < jv.size(); ++v)
      m.jacobian_vertices.push_back(matrix_from_json(jv[v], at("jacobian_vertices", v), n, n));
    m.jacobian_vertices_from = Provenance::Given;
  }

  if (j.contains("beta_required")) {
    const double b = get_number(j["beta_required"], "beta_required");
    if (b < 0.0) fail("beta_required", "must be >= 0, got " + fmt(b, kRoundTripDigits));
    m.beta_required_upper = b;
    m.beta_required_upper_from = Provenance::Given;
  }
}

namespace {

// ---- the general T-S model -------------------------------------------------------------------

TSModel general_from_json(const json& j) {
  check_keys(j, "", {"name", "description", "states", "inputs", "outputs", "rules", "C", "premises", "domain",
                     "input_range", "mismatch", "jacobian_vertices", "beta_required"});
  TSModel m;
  m.name = j.contains("name") ? get_string(j["name"], "name") : "model";
  check_name(m.name, "name");
  if (j.contains("description")) get_string(j["description"], "description");
  m.states = get_names(require(j, "", "states"), "states", false, "states");
  m.inputs = get_names(require(j, "", "inputs"), "inputs", true, "inputs");
  const int n = m.n();
  const int nu = m.m();

  const json& rules = require_array(require(j, "", "rules"), "rules");
  if (rules.empty()) fail("rules", "empty rule list (a model needs at least one rule)");
  for (std::size_t i = 0; i < rules.size(); ++i) {
    const std::string f = at("rules", i);
    require_object(rules[i], f);
    check_keys(rules[i], f, {"A", "B"});
    m.A.push_back(matrix_from_json(require(rules[i], f, "A"), join(f, "A"), n, n));
    if (nu == 0 && !rules[i].contains("B"))
      m.B.push_back(Mat::Zero(n, 0));
    else
      m.B.push_back(matrix_from_json(require(rules[i], f, "B"), join(f, "B"), n, nu));
  }

  m.C = read_output_matrix(j, n, m.outputs);

  if (j.contains("premises")) {
    const json& ps = require_array(j["premises"], "premises");
    if (ps.size() > 30) fail("premises", std::to_string(ps.size()) + " premises (at most 30)");
    std::set<std::string> names;
    for (std::size_t k = 0; k < ps.size(); ++k) {
      const std::string f = at("premises", k);
      require_object(ps[k], f);
      check_keys(ps[k], f, {"name", "min", "max", "coeffs"});
      Premise pr;
      pr.name = get_string(require(ps[k], f, "name"), join(f, "name"));
      if (pr.name.empty()) fail(join(f, "name"), "empty name");
      check_name(pr.name, join(f, "name"));
      if (!names.insert(pr.name).second) fail(join(f, "name"), "duplicate premise name '" + pr.name + "'");
      pr.min = get_number(require(ps[k], f, "min"), join(f, "min"));
      pr.max = get_number(require(ps[k], f, "max"), join(f, "max"));
      if (!(pr.min < pr.max)) fail(f, "min (" + fmt(pr.min, kRoundTripDigits) + ") >= max (" + fmt(pr.max, kRoundTripDigits) + ")");
      check_width(pr.min, pr.max, f);
      const std::string fc = join(f, "coeffs");
      const json& c = require_object(require(ps[k], f, "coeffs"), fc);
      if (c.empty()) fail(fc, "empty: give the premise as {state: coefficient, ...}");
      pr.coeffs = Vec::Zero(n);
      for (auto it = c.begin(); it != c.end(); ++it) {
        const int s = index_of(m.states, it.key());
        if (s < 0) fail(join(fc, it.key()), "unknown state '" + it.key() + "' (states: " + list(m.states) + ")");
        pr.coeffs(s) = get_number(it.value(), join(fc, it.key()));
        if (pr.coeffs(s) != 0.0) pr.depends_on.push_back(s);
      }
      if (pr.depends_on.empty()) fail(fc, "every coefficient is zero (a constant premise)");
      m.premises.push_back(std::move(pr));
    }
    const std::size_t need = std::size_t{1} << ps.size();
    if (!ps.empty() && rules.size() != need)
      fail("premises", std::to_string(ps.size()) + " premise(s) need 2^" + std::to_string(ps.size()) + " = " +
                           std::to_string(need) + " rules (Table 2 order), but rules has " + std::to_string(rules.size()));
  }

  if (j.contains("domain")) {
    m.domain = named_box(require_object(j["domain"], "domain"), "domain", m.states, "state",
                         " (give every state a range)");
  }

  fields::read_shared_fields(j, m);

  // With linear premises (or a single rule) the model is its own plant: f = ts_rhs, so it can
  // be simulated. Several rules without premises can be designed, not simulated.
  if (m.rules() == 1 || !m.premises.empty()) m.plant = make_ts_plant(m);
  return m;
}

// ---- the built-in FJRM -----------------------------------------------------------------------

TSModel fjrm_from_json(const json& j) {
  check_keys(j, "", {"plant", "name", "description", "coordinates", "premise_set", "measured", "parameters", "domain",
                     "input_range"});
  FjrmOptions o;
  if (j.contains("description")) get_string(j["description"], "description");
  if (j.contains("coordinates")) {
    const std::string c = get_string(j["coordinates"], "coordinates");
    if (c == "full") o.coordinates = FjrmCoordinates::Full;
    else if (c == "twist") o.coordinates = FjrmCoordinates::Twist;
    else fail("coordinates", "unknown value '" + c + "' (expected full or twist)");
  }
  if (j.contains("premise_set")) {
    const std::string c = get_string(j["premise_set"], "premise_set");
    if (c == "paper16") o.premises = FjrmPremises::Paper16;
    else if (c == "z2") o.premises = FjrmPremises::Z2;
    else fail("premise_set", "unknown value '" + c + "' (expected paper16 or z2)");
  }
  if (j.contains("measured")) {
    o.measured = get_names(j["measured"], "measured", false, "measured states");
    const auto states = fjrm_state_names(o.coordinates);
    for (std::size_t r = 0; r < o.measured.size(); ++r)
      if (index_of(states, o.measured[r]) < 0)
        fail(at("measured", r), "unknown state '" + o.measured[r] + "' in " + to_string(o.coordinates) +
                                    " coordinates (states: " + list(states) + ")");
  }
  if (j.contains("parameters")) {
    const json& p = require_object(j["parameters"], "parameters");
    std::map<std::string, double*> slots = {
        {"Jm", &o.params.Jm}, {"Jg", &o.params.Jg}, {"Ja", &o.params.Ja}, {"k1", &o.params.k1},
        {"k2", &o.params.k2}, {"k3", &o.params.k3}, {"Ka", &o.params.Ka}, {"Dg", &o.params.Dg},
        {"Da", &o.params.Da}, {"Fv", &o.params.Fv}};
    std::vector<std::string> names;
    for (const auto& [k, _] : slots) names.push_back(k);
    check_keys(p, "parameters", names);
    for (auto it = p.begin(); it != p.end(); ++it) *slots[it.key()] = get_number(it.value(), join("parameters", it.key()));
  }
  if (j.contains("domain")) {
    // Overrides of Table 4, always in the full coordinates (the twist box follows from them).
    const json& d = require_object(j["domain"], "domain");
    const auto full = fjrm_state_names(FjrmCoordinates::Full);
    for (auto it = d.begin(); it != d.end(); ++it) {
      const int s = index_of(full, it.key());
      if (s < 0)
        fail(join("domain", it.key()), "unknown state '" + it.key() +
                                           "' (the fjrm domain is given in the full coordinates x1..x6)");
      const auto [lo, hi] = get_interval(it.value(), join("domain", it.key()));
      o.domain.lo(s) = lo;
      o.domain.hi(s) = hi;
    }
  }
  if (j.contains("input_range")) {
    const json& r = j["input_range"];
    std::pair<double, double> iv;
    if (r.is_object()) {
      check_keys(r, "input_range", {"u"});
      iv = get_interval(require(r, "input_range", "u"), "input_range.u");
    } else {
      iv = get_interval(r, "input_range");
    }
    o.u_min = iv.first;
    o.u_max = iv.second;
  }
  TSModel m;
  try {
    m = make_fjrm_model(o);
  } catch (const ModelFileError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw ModelFileError(e.what());
  }
  m.name = j.contains("name") ? get_string(j["name"], "name") : "fjrm";
  check_name(m.name, "name");
  return m;
}

}  // namespace

// ---- public API -------------------------------------------------------------------------------

json matrix_to_json(const Mat& M) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < M.cols(); ++c) row.push_back(M(r, c) + 0.0);  // −0 → +0
    rows.push_back(std::move(row));
  }
  return rows;
}

Mat matrix_from_json(const json& j, const std::string& field, int rows, int cols) {
  if (!j.is_array()) fail(field, std::string("expected an array of rows, got ") + j.type_name());
  if (!j.empty() && !j[0].is_array())
    fail(field, "expected an array of rows (e.g. [[1, 0]]); a matrix is never given flat, even with one row");
  if (rows >= 0 && static_cast<int>(j.size()) != rows)
    fail(field, "has " + std::to_string(j.size()) + " rows, expected " + std::to_string(rows));
  const int R = static_cast<int>(j.size());
  int C = cols;
  if (C < 0) {
    if (R == 0) fail(field, "empty matrix");
    C = static_cast<int>(j[0].size());
  }
  Mat M(R, C);
  for (int r = 0; r < R; ++r) {
    const std::string fr = at(field, r);
    if (!j[r].is_array()) fail(fr, std::string("expected a row (array of numbers), got ") + j[r].type_name());
    if (static_cast<int>(j[r].size()) != C)
      fail(field, "row " + std::to_string(r) + " has " + std::to_string(j[r].size()) + " entries, expected " +
                      std::to_string(C));
    for (int c = 0; c < C; ++c) M(r, c) = get_number(j[r][c], at(fr, c));
  }
  return M;
}

TSModel model_from_json(const json& j, const std::string& source) {
  const std::string suffix = source == "<model>" ? "" : " (in " + source + ")";
  try {
    require_object(j, "");
    TSModel m;
    if (j.contains("plant")) {
      const std::string plant = get_string(j["plant"], "plant");
      if (plant != "fjrm") fail("plant", "unknown plant '" + plant + "' (expected fjrm)");
      m = fjrm_from_json(j);
    } else if (j.contains("A") && !j.contains("rules")) {
      m = plant_file_from_json(j);
    } else {
      m = general_from_json(j);
    }
    m.validate();  // the parser checks everything first; this is the model's own consistency
    check_given_numbers(m);  // witnesses against the numbers the file gives (trust_checks.hpp)
    return m;
  } catch (const ModelFileError& e) {
    throw ModelFileError(e.what() + suffix);
  } catch (const std::invalid_argument& e) {  // from the model's own checks (validate, make_ts_plant)
    throw ModelFileError(e.what() + suffix);
  }
}

TSModel parse_model(const std::string& text, const std::string& source) {
  const std::size_t bad = first_invalid_utf8(text);
  if (bad != std::string::npos) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%02X", static_cast<unsigned char>(text[bad]));
    throw ModelFileError(source + ": not UTF-8 text (invalid byte " + buf + " at offset " + std::to_string(bad) + ")");
  }
  return model_from_json(detail::parse_file_json<ModelFileError>(text, source), source);
}

TSModel load_model_file(const std::string& path) {
  return parse_model(detail::read_text_file<ModelFileError>(path, "model file"), path);
}

json canonical_model_json(const TSModel& m) {
  // Everything that defines the design problem, and nothing cosmetic: the model's name and
  // description are left out (renaming a model does not invalidate its gains). nlohmann::json
  // objects are key-sorted and doubles are printed shortest-round-trip, so the dump is
  // deterministic and loses no precision.
  json c;
  c["format"] = "tsobs-canonical-model-1";
  c["states"] = m.states;
  c["inputs"] = m.inputs;
  c["outputs"] = m.outputs;
  json rules = json::array();
  for (int i = 0; i < m.rules(); ++i)
    rules.push_back({{"A", matrix_to_json(m.A[i])}, {"B", matrix_to_json(m.B[i])}});
  c["rules"] = rules;
  c["C"] = matrix_to_json(m.C);
  json ps = json::array();
  for (const Premise& p : m.premises) {
    json jp;
    jp["name"] = p.name;
    jp["min"] = p.min + 0.0;
    jp["max"] = p.max + 0.0;
    jp["coeffs"] = p.coeffs.size() ? vec_to_json(p.coeffs) : json(nullptr);
    jp["depends_on"] = p.depends_on;
    ps.push_back(jp);
  }
  c["premises"] = ps;
  auto box = [](const std::optional<Box>& b) {
    return b ? json{{"lo", vec_to_json(b->lo)}, {"hi", vec_to_json(b->hi)}} : json(nullptr);
  };
  c["domain"] = box(m.domain);
  c["input_range"] = box(m.input_range);
  c["mismatch"] = m.mismatch ? json{{"H", matrix_to_json(m.mismatch->H)}, {"E", matrix_to_json(m.mismatch->E)}}
                             : json(nullptr);
  json jv = json::array();
  for (const Mat& J : m.jacobian_vertices) jv.push_back(matrix_to_json(J));
  c["jacobian_vertices"] = jv;
  c["beta_required_upper"] = m.beta_required_upper ? json(*m.beta_required_upper + 0.0) : json(nullptr);
  c["beta_required_structured"] = m.beta_required_structured ? json(*m.beta_required_structured + 0.0) : json(nullptr);
  // A built-in plant's nonlinearity is not in the matrices: name it with its parameters. The
  // plant of a model with linear premises is f = ts_rhs, fixed by the data above.
  json plant = nullptr;
  if (const auto* f = dynamic_cast<const FjrmPlant*>(m.plant.get())) {
    const FjrmParams& p = f->params();
    plant = {{"type", "fjrm"},
             {"coordinates", to_string(f->coordinates())},
             {"premise_set", to_string(f->premise_set())},
             {"parameters",
              {{"Jm", p.Jm}, {"Jg", p.Jg}, {"Ja", p.Ja}, {"k1", p.k1}, {"k2", p.k2}, {"k3", p.k3},
               {"Ka", p.Ka}, {"Dg", p.Dg}, {"Da", p.Da}, {"Fv", p.Fv}}}};
  }
  // A plant file's nonlinearity is in its expressions: their texts, the parameters and the
  // declared premises (sector_model.cpp).
  if (m.sector) {
    plant = {{"type", "plant_file"}, {"content", json::parse(m.sector->canonical)}};
    // What tsobs computed from those expressions (the rules, the certified premise ranges and
    // Jacobian box) is left out: it follows from the content, and its last bits may differ from
    // run to run (GiNaC orders terms by hashes of type addresses, and the enclosures follow the
    // evaluation order), which would make the same file two models. The numbers the file gives
    // stay in.
    c["rules"] = nullptr;
    c["premises"] = nullptr;
    if (m.jacobian_vertices_from == Provenance::Computed) c["jacobian_vertices"] = nullptr;
  }
  c["plant"] = plant;
  return c;
}

std::string model_fingerprint(const TSModel& model) {
  const std::string text = canonical_model_json(model).dump();
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64 offset basis
  for (unsigned char ch : text) {
    h ^= ch;
    h *= 0x100000001b3ULL;  // FNV-1a 64 prime
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace tsobs
