#pragma once
// Private to tsobs_model: reading the fields of a model file (general, built-in and plant files)
// with messages that name the field ("rules[1].A: row 0 has 3 entries, expected 2").
#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"

#include "json_text.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace tsobs::fields {

using nlohmann::json;

[[noreturn]] inline void fail(const std::string& field, const std::string& what) {
  detail::fail_field<ModelFileError>(field, what);
}

inline std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
inline std::string at(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

inline std::string list(const std::vector<std::string>& names) { return detail::join_list(names); }

/// Rejects any key of `obj` not in `allowed`.
inline void check_keys(const json& obj, const std::string& path, const std::vector<std::string>& allowed) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end())
      fail(join(path, it.key()), "unknown key (expected one of: " + list(allowed) + ")");
  }
}

inline const json& require(const json& obj, const std::string& path, const std::string& key) {
  const auto it = obj.find(key);
  if (it == obj.end()) fail(join(path, key), "missing");
  return *it;
}

inline const json& require_object(const json& j, const std::string& field) {
  if (!j.is_object()) fail(field, std::string("expected a JSON object, got ") + j.type_name());
  return j;
}

inline const json& require_array(const json& j, const std::string& field) {
  if (!j.is_array()) fail(field, std::string("expected an array, got ") + j.type_name());
  return j;
}

/// A finite number. JSON has no NaN/Inf; a file that spells them as strings is told so.
inline double get_number(const json& j, const std::string& field) {
  if (j.is_number()) {
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(field, "number out of range (" + j.dump() + " overflows a double)");
    return v;
  }
  if (j.is_string()) {
    std::string s = j.get<std::string>();
    std::string t;
    for (char c : s)
      if (c != ' ' && c != '+' && c != '-') t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (t == "nan" || t == "inf" || t == "infinity")
      fail(field, "non-finite value \"" + s + "\" is not allowed (every number must be finite)");
    fail(field, "expected a number, got the string \"" + s + "\"");
  }
  fail(field, std::string("expected a number, got ") + j.type_name());
}

inline std::string get_string(const json& j, const std::string& field) {
  if (!j.is_string()) fail(field, std::string("expected a string, got ") + j.type_name());
  return j.get<std::string>();
}

/// Names are printed in reports, plots and CSV headers: no control characters.
inline void check_name(const std::string& s, const std::string& field) {
  if (detail::has_control_character(s))
    fail(field, "name '" + s + "' contains a control character (names are printed in reports and CSV headers)");
}

inline std::vector<std::string> get_names(const json& j, const std::string& field, bool allow_empty, const char* what) {
  require_array(j, field);
  if (j.empty() && !allow_empty) fail(field, std::string("no ") + what + " given");
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < j.size(); ++i) {
    std::string s = get_string(j[i], at(field, i));
    if (s.empty()) fail(at(field, i), "empty name");
    check_name(s, at(field, i));
    if (!seen.insert(s).second) fail(at(field, i), "duplicate name '" + s + "'");
    out.push_back(std::move(s));
  }
  return out;
}

inline int index_of(const std::vector<std::string>& names, const std::string& s) {
  const auto it = std::find(names.begin(), names.end(), s);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

/// max − min must be finite: memberships divide by it (Big = (Q − min)/(max − min)), and the
/// β search and the Jacobian box sample the domain by lo + t·(hi − lo). With finite bounds whose
/// difference overflows (−1e308, 1e308) every membership came out 0 or NaN instead of summing to 1.
inline void check_width(double lo, double hi, const std::string& field) {
  if (!std::isfinite(hi - lo))
    fail(field, "range [" + fmt(lo, kRoundTripDigits) + ", " + fmt(hi, kRoundTripDigits) + "] too wide: max - min overflows a double");
}

/// [lo, hi] with lo < hi.
inline std::pair<double, double> get_interval(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 2) fail(field, "expected [min, max]");
  const double lo = get_number(j[0], at(field, 0));
  const double hi = get_number(j[1], at(field, 1));
  if (!(lo < hi)) fail(field, "min (" + fmt(lo, kRoundTripDigits) + ") >= max (" + fmt(hi, kRoundTripDigits) + ")");
  check_width(lo, hi, field);
  return {lo, hi};
}

/// A box keyed by name ({"x1": [lo, hi], ...}): every name of `names` exactly once, no other key.
/// `kind` ("state", "input") names the keys in messages, `missing_hint` follows a missing one.
inline Box named_box(const json& obj, const std::string& field, const std::vector<std::string>& names, const char* kind,
              const char* missing_hint) {
  const int count = static_cast<int>(names.size());
  Box b;
  b.lo = Vec::Zero(count);
  b.hi = Vec::Zero(count);
  std::vector<bool> given(count, false);
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    const int s = index_of(names, it.key());
    if (s < 0)
      fail(join(field, it.key()), "unknown " + std::string(kind) + " '" + it.key() + "' (" + kind + "s: " + list(names) + ")");
    const auto [lo, hi] = get_interval(it.value(), join(field, it.key()));
    b.lo(s) = lo;
    b.hi(s) = hi;
    given[s] = true;
  }
  for (int s = 0; s < count; ++s)
    if (!given[s]) fail(field, "missing " + std::string(kind) + " '" + names[s] + "'" + missing_hint);
  return b;
}

/// C (p × n numbers, at least one row) and the output names (`outputs`, one per row of C, or
/// y1 … yp). Defined in model_file.cpp.
Mat read_output_matrix(const json& j, int n, std::vector<std::string>& outputs);

/// The optional fields every model file form with its own matrices shares (the general model and
/// the plant file): input_range, mismatch (H, E, beta), jacobian_vertices, beta_required. The
/// numbers are the user's: their provenance is Given (ts_model.hpp). Defined in model_file.cpp.
void read_shared_fields(const json& j, TSModel& m);

}  // namespace tsobs::fields
