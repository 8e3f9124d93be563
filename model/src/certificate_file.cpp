// Dual certificate files (certificate_file.hpp).

#include "tsobs/model/certificate_file.hpp"

#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/gains_file.hpp"  // write_text_file_atomic
#include "tsobs/model/model_file.hpp"  // matrix_from_json, matrix_to_json

#include "json_text.hpp"

#include <cmath>

namespace tsobs {

using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& field, const std::string& what) {
  detail::fail_field<CertificateFileError>(field, what);
}

const std::vector<std::string> kKeys = {
    "kind",   "schema_version", "tool_version", "model_name",  "model_fingerprint", "condition",       "purpose",
    "objective", "alpha",       "beta",         "epsilon",     "normalisation",     "bound_p",         "bound_w",
    "Z",      "Z_normalisation", "Z_bound_p",   "Z_bound_w"};

Mat get_matrix(const json& j, const std::string& field) {
  try {
    return matrix_from_json(j, field);
  } catch (const ModelFileError& e) {
    throw CertificateFileError(e.what());
  }
}

std::vector<Mat> get_matrices(const json& j, const std::string& field) {
  if (!j.is_array()) fail(field, std::string("expected an array of matrices, got ") + j.type_name());
  std::vector<Mat> out;
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(get_matrix(j[i], field + "[" + std::to_string(i) + "]"));
  return out;
}

std::optional<double> positive_or_none(const json& j, const std::string& field) {
  if (j.is_null()) return std::nullopt;
  const double v = detail::get_finite<CertificateFileError>(j, field);
  if (!(v > 0.0)) fail(field, "must be a number > 0 or null (no bound), got " + fmt(v, kRoundTripDigits));
  return v;
}

void check_symmetric(const Mat& M, int size, const std::string& field) {
  if (M.rows() != size || M.cols() != size)
    fail(field, "is " + std::to_string(M.rows()) + "x" + std::to_string(M.cols()) + ", expected " +
                    std::to_string(size) + "x" + std::to_string(size));
  if (!M.allFinite()) fail(field, "has non-finite entries");
  if (M != M.transpose()) fail(field, "is not exactly symmetric");
}

}  // namespace

void LmiCertificate::validate(int n, int p, int blocks, int block_size) const {
  if (schema_version != kCertificateSchemaVersion)
    fail("schema_version", std::to_string(schema_version) + ", expected " + std::to_string(kCertificateSchemaVersion));
  if (!detail::is_fingerprint(model_fingerprint))
    fail("model_fingerprint", "'" + model_fingerprint + "' is not of the form fnv1a64:<16 hex digits>");
  try {
    (void)parse_condition(condition);
  } catch (const std::invalid_argument& e) {
    fail("condition", e.what());
  }
  if (purpose != "infeasibility" && purpose != "objective_bound")
    fail("purpose", "'" + purpose + "' (expected infeasibility or objective_bound)");
  if (!std::isfinite(alpha) || alpha < 0.0) fail("alpha", "must be finite and >= 0, got " + fmt(alpha, kRoundTripDigits));
  if (beta && (!std::isfinite(*beta) || *beta < 0.0))
    fail("beta", "must be finite and >= 0 (or null: free), got " + fmt(*beta, kRoundTripDigits));
  if (!std::isfinite(epsilon) || epsilon < 0.0) fail("epsilon", "must be finite and >= 0, got " + fmt(epsilon, kRoundTripDigits));
  if (static_cast<int>(Z.size()) != blocks)
    fail("Z", "has " + std::to_string(Z.size()) + " matrices, the condition has " + std::to_string(blocks) + " blocks");
  for (std::size_t i = 0; i < Z.size(); ++i) check_symmetric(Z[i], block_size, "Z[" + std::to_string(i) + "]");
  if (Z_normalisation.size() > 0) check_symmetric(Z_normalisation, n, "Z_normalisation");
  if (Z_bound_p.size() > 0) {
    if (!bound_p) fail("Z_bound_p", "given, but the certificate has no bound_p");
    check_symmetric(Z_bound_p, n, "Z_bound_p");
  }
  if (!Z_bound_w.empty()) {
    if (!bound_w) fail("Z_bound_w", "given, but the certificate has no bound_w");
    const ConditionInfo& info = condition_info(parse_condition(condition));
    const int gains = info.common_gain ? 1 : blocks;
    if (static_cast<int>(Z_bound_w.size()) != gains)
      fail("Z_bound_w", "has " + std::to_string(Z_bound_w.size()) + " matrices, expected " + std::to_string(gains));
    for (std::size_t i = 0; i < Z_bound_w.size(); ++i)
      check_symmetric(Z_bound_w[i], n + p, "Z_bound_w[" + std::to_string(i) + "]");
  }
}

json certificate_to_json(const LmiCertificate& c) {
  json j;
  j["kind"] = kCertificateKind;
  j["schema_version"] = c.schema_version;
  j["tool_version"] = c.tool_version;
  j["model_name"] = c.model_name;
  j["model_fingerprint"] = c.model_fingerprint;
  j["condition"] = c.condition;
  j["purpose"] = c.purpose;
  j["objective"] = c.objective;
  j["alpha"] = c.alpha + 0.0;
  j["beta"] = c.beta ? json(*c.beta + 0.0) : json(nullptr);
  j["epsilon"] = c.epsilon;
  j["normalisation"] = c.trace_normalisation ? "trace" : "P>=I";
  j["bound_p"] = c.bound_p ? json(*c.bound_p) : json(nullptr);
  j["bound_w"] = c.bound_w ? json(*c.bound_w) : json(nullptr);
  json Z = json::array();
  for (const Mat& M : c.Z) Z.push_back(matrix_to_json(M));
  j["Z"] = Z;
  if (c.Z_normalisation.size() > 0) j["Z_normalisation"] = matrix_to_json(c.Z_normalisation);
  if (c.Z_bound_p.size() > 0) j["Z_bound_p"] = matrix_to_json(c.Z_bound_p);
  if (!c.Z_bound_w.empty()) {
    json W = json::array();
    for (const Mat& M : c.Z_bound_w) W.push_back(matrix_to_json(M));
    j["Z_bound_w"] = W;
  }
  return j;
}

bool is_certificate_json(const json& j) {
  return j.is_object() && j.contains("kind") && j["kind"].is_string() && j["kind"].get<std::string>() == kCertificateKind;
}

LmiCertificate certificate_from_json(const json& j) {
  if (!j.is_object()) fail("", std::string("expected a JSON object, got ") + j.type_name());
  if (!is_certificate_json(j)) fail("kind", std::string("missing or not '") + kCertificateKind + "'");
  LmiCertificate c;
  c.schema_version = detail::check_schema_version<CertificateFileError>(j, kCertificateSchemaVersion,
                                                                        "dual certificate", TSOBS_VERSION);
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!detail::one_of(it.key(), kKeys))
      fail(it.key(), "unknown key for certificate schema version 1 (expected one of: " + detail::join_list(kKeys) + ")");
  auto require = [&](const char* key) -> const json& {
    const auto it = j.find(key);
    if (it == j.end()) fail(key, "missing");
    return *it;
  };
  auto str = [&](const char* key) { return detail::get_string<CertificateFileError>(require(key), key); };
  c.model_fingerprint = str("model_fingerprint");
  c.condition = str("condition");
  c.purpose = str("purpose");
  c.objective = str("objective");
  if (j.contains("tool_version")) c.tool_version = str("tool_version");
  if (j.contains("model_name")) c.model_name = str("model_name");
  c.alpha = detail::get_finite<CertificateFileError>(require("alpha"), "alpha");
  const json& beta = require("beta");
  if (!beta.is_null()) c.beta = detail::get_finite<CertificateFileError>(beta, "beta");
  c.epsilon = detail::get_finite<CertificateFileError>(require("epsilon"), "epsilon");
  const std::string norm = str("normalisation");
  if (norm != "P>=I" && norm != "trace") fail("normalisation", "'" + norm + "' (expected P>=I or trace)");
  c.trace_normalisation = norm == "trace";
  c.bound_p = positive_or_none(require("bound_p"), "bound_p");
  c.bound_w = positive_or_none(require("bound_w"), "bound_w");
  c.Z = get_matrices(require("Z"), "Z");
  if (j.contains("Z_normalisation")) c.Z_normalisation = get_matrix(j["Z_normalisation"], "Z_normalisation");
  if (j.contains("Z_bound_p")) c.Z_bound_p = get_matrix(j["Z_bound_p"], "Z_bound_p");
  if (j.contains("Z_bound_w")) c.Z_bound_w = get_matrices(j["Z_bound_w"], "Z_bound_w");
  return c;
}

LmiCertificate load_certificate_file(const std::string& path) {
  const json j = detail::parse_file_json<CertificateFileError>(
      detail::read_text_file<CertificateFileError>(path, "certificate file"), path, " (truncated or corrupt?)");
  try {
    return certificate_from_json(j);
  } catch (const CertificateFileError& e) {
    throw CertificateFileError(std::string(e.what()) + " (in " + path + ")");
  }
}

bool is_certificate_file(const std::string& path) {
  try {
    return is_certificate_json(detail::parse_file_json<CertificateFileError>(
        detail::read_text_file<CertificateFileError>(path, "certificate file"), path));
  } catch (const std::exception&) {
    return false;
  }
}

void write_certificate_file_atomic(const std::string& path, const LmiCertificate& c) {
  write_text_file_atomic(path, certificate_to_json(c).dump(1) + "\n");
}

}  // namespace tsobs
