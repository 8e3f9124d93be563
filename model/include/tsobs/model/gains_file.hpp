#pragma once
// Gains file (JSON, versioned schema, docs/design.md §7). What an embedded observer loads and what
// `tsobs verify` certifies. Schema (version 1) documented in docs/gains-file.md.

#include "tsobs/model/ts_model.hpp"

#include <nlohmann/json.hpp>

#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace tsobs {

inline constexpr int kGainsSchemaVersion = 1;

class GainsFileError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct GainsFile {
  int schema_version = kGainsSchemaVersion;
  std::string tool_version;
  std::string model_name;
  std::string model_fingerprint;
  std::string condition;          ///< nominal | lipschitz | structured | dmvt
  std::string objective;          ///< feasible | max-beta | max-alpha
  nlohmann::json options = nlohmann::json::object();  ///< bounds, epsilon, backend options
  Mat P;
  std::vector<Mat> G;             ///< per rule (or one entry when common_gain)
  bool common_gain = false;       ///< dmvt: one gain for all vertices
  double alpha = 0.0;             ///< decay rate the LMIs were built with
  /// Tolerable mismatch β* (lipschitz: 1/√γ; structured: β); NaN when the condition has none.
  double beta = std::numeric_limits<double>::quiet_NaN();
  /// Certified upper bound of the required β of Eq 35; NaN when unknown / not applicable.
  double beta_required = std::numeric_limits<double>::quiet_NaN();
  /// Lower estimate of the required β (global search); NaN when not computed.
  double beta_required_lower = std::numeric_limits<double>::quiet_NaN();
  double margin = std::numeric_limits<double>::quiet_NaN();  ///< worst -λ_max over the blocks
  std::string verdict = "inconclusive";                      ///< verified | infeasible | inconclusive
  std::string backend;
  double solve_time_s = 0.0;
  double total_time_s = 0.0;
  int iterations = 0;
  double cond_P = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> active_bounds;

  /// Throws GainsFileError naming the field (dimensions, finiteness, symmetry of P).
  void validate(int n, int p, int rules) const;
};

nlohmann::json gains_to_json(const GainsFile& g);
/// Throws GainsFileError naming the field; refuses schema versions newer than kGainsSchemaVersion.
GainsFile gains_from_json(const nlohmann::json& j);
GainsFile load_gains_file(const std::string& path);
/// Atomic write: temp file in the same directory, fsync, rename. Throws std::runtime_error on
/// failure and leaves any existing file untouched.
void write_gains_file_atomic(const std::string& path, const GainsFile& g);
/// Atomic write of any text file (same guarantees).
void write_text_file_atomic(const std::string& path, const std::string& text);
/// Several files (path, text), all or none: every temporary file is written and synced first,
/// then they are renamed in order; if a rename fails, the targets already replaced get their
/// previous content back (or are removed when they did not exist) and std::runtime_error is thrown.
void write_text_files_atomic(const std::vector<std::pair<std::string, std::string>>& files);

}  // namespace tsobs
