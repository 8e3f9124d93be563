// Gains file, schema version 1 (docs/gains-file.md; docs/design.md §7): JSON (de)serialisation with
// field-named errors, and the atomic write that never leaves a half-written or clobbered file.
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/format.hpp"

#include "tsobs/model/condition.hpp"

#include "tsobs/model/model_file.hpp"

#include "json_text.hpp"

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <fcntl.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

namespace tsobs {

using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& field, const std::string& what) {
  detail::fail_field<GainsFileError>(field, what);
}
double get_json_number(const json& j, const std::string& field) { return detail::get_json_number<GainsFileError>(j, field); }
double get_finite(const json& j, const std::string& field) { return detail::get_finite<GainsFileError>(j, field); }
std::string get_string(const json& j, const std::string& field) { return detail::get_string<GainsFileError>(j, field); }
using detail::is_fingerprint;

Mat get_matrix(const json& j, const std::string& field) {
  try {
    return matrix_from_json(j, field);
  } catch (const ModelFileError& e) {
    throw GainsFileError(e.what());
  }
}

/// The condition names of the shared table (condition.hpp).
std::vector<std::string> condition_name_list() {
  std::vector<std::string> v;
  for (const ConditionInfo& c : conditions()) v.push_back(c.name);
  return v;
}
const std::vector<std::string> kObjectives = {"feasible", "max-beta", "max-alpha"};
const std::vector<std::string> kVerdicts = {"verified", "infeasible", "inconclusive"};
const std::vector<std::string> kKeys = {
    "schema_version", "tool_version", "model_name", "model_fingerprint", "condition", "objective", "options",
    "P", "G", "common_gain", "alpha", "beta", "beta_required", "beta_required_lower", "margin", "verdict",
    "backend", "solve_time_s", "total_time_s", "iterations", "cond_P", "active_bounds"};

using detail::join_list;
using detail::one_of;

void check_nonneg_or_nan(double v, const std::string& field) {
  if (std::isnan(v)) return;
  if (!std::isfinite(v) || v < 0.0) fail(field, "must be NaN (unknown) or a finite number >= 0, got " + fmt(v, kRoundTripDigits));
}

/// Dimension-free consistency: P square, every G with P's row count and the same columns.
void self_check(const GainsFile& g) {
  if (g.G.empty()) fail("G", "no gain matrices");
  // validate() takes p from G[0]: a gain given as [[]] (one row, no entries) has none, and
  // validate would refuse p = 0 without naming the field.
  if (g.G[0].cols() == 0) fail("G[0]", "has no columns (a gain has one column per output)");
  if (g.P.rows() == 0) fail("P", "has no rows");
  const int rules = g.common_gain ? 1 : static_cast<int>(g.G.size());
  g.validate(static_cast<int>(g.P.rows()), static_cast<int>(g.G[0].cols()), rules);
}

/// While alive, the signals that end a process by default (Ctrl-C, kill, hangup, quit, file
/// size limit) are held back in this thread and delivered when it dies: a run interrupted while
/// the temporary file exists ends only after that file was renamed into place or removed, so it
/// never leaves a ".<name>.tmp-*" behind. The window is one write + fsync + rename.
class DeferTerminationSignals {
 public:
  DeferTerminationSignals() {
    sigset_t block;
    sigemptyset(&block);
    for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGXFSZ}) sigaddset(&block, sig);
    active_ = ::pthread_sigmask(SIG_BLOCK, &block, &saved_) == 0;
  }
  ~DeferTerminationSignals() {
    if (active_) ::pthread_sigmask(SIG_SETMASK, &saved_, nullptr);
  }
  DeferTerminationSignals(const DeferTerminationSignals&) = delete;
  DeferTerminationSignals& operator=(const DeferTerminationSignals&) = delete;

 private:
  sigset_t saved_{};
  bool active_ = false;
};

}  // namespace

void GainsFile::validate(int n, int p, int rules) const {
  if (n <= 0 || p <= 0 || rules <= 0)
    throw std::invalid_argument("GainsFile::validate: n, p, rules must be positive (got " + std::to_string(n) + ", " +
                                std::to_string(p) + ", " + std::to_string(rules) + ")");
  if (schema_version != kGainsSchemaVersion)
    fail("schema_version", std::to_string(schema_version) + ", expected " + std::to_string(kGainsSchemaVersion));
  if (!is_fingerprint(model_fingerprint))
    fail("model_fingerprint", "'" + model_fingerprint + "' is not of the form fnv1a64:<16 hex digits>");
  if (const std::vector<std::string> names = condition_name_list(); !one_of(condition, names))
    fail("condition", "'" + condition + "' (expected one of: " + join_list(names) + ")");
  if (!one_of(objective, kObjectives))
    fail("objective", "'" + objective + "' (expected one of: " + join_list(kObjectives) + ")");
  if (!one_of(verdict, kVerdicts)) fail("verdict", "'" + verdict + "' (expected one of: " + join_list(kVerdicts) + ")");
  if (!options.is_object()) fail("options", std::string("expected an object, got ") + options.type_name());

  if (P.rows() != n || P.cols() != n)
    fail("P", "is " + std::to_string(P.rows()) + "x" + std::to_string(P.cols()) + ", expected " + std::to_string(n) +
                  "x" + std::to_string(n));
  if (!P.allFinite()) fail("P", "has non-finite entries");
  // A producer that symmetrises P is exact; one that forms L Lᵀ leaves ~n·ε·‖P‖ of asymmetry.
  // 1e-12 relative covers that up to n ≈ 4500 and is far below any real asymmetry.
  const double scale = std::max(1.0, P.cwiseAbs().maxCoeff());
  const double asym = (P - P.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-12 * scale) fail("P", "not symmetric (max |P - Pᵀ| = " + fmt(asym, kRoundTripDigits) + ")");

  const std::size_t expected = common_gain ? 1 : static_cast<std::size_t>(rules);
  if (G.size() != expected)
    fail("G", std::to_string(G.size()) + " matrices, expected " + std::to_string(expected) +
                  (common_gain ? " (common_gain: one gain for all vertices)" : " (one per rule)"));
  for (std::size_t i = 0; i < G.size(); ++i) {
    const std::string f = "G[" + std::to_string(i) + "]";
    if (G[i].rows() != n || G[i].cols() != p)
      fail(f, "is " + std::to_string(G[i].rows()) + "x" + std::to_string(G[i].cols()) + ", expected " +
                  std::to_string(n) + "x" + std::to_string(p));
    if (!G[i].allFinite()) fail(f, "has non-finite entries");
  }
  if (!std::isfinite(alpha) || alpha < 0.0) fail("alpha", "must be finite and >= 0, got " + fmt(alpha, kRoundTripDigits));
  check_nonneg_or_nan(beta, "beta");
  check_nonneg_or_nan(beta_required, "beta_required");
  check_nonneg_or_nan(beta_required_lower, "beta_required_lower");
  if (!std::isnan(margin) && !std::isfinite(margin)) fail("margin", "must be NaN or finite, got " + fmt(margin, kRoundTripDigits));
  if (!std::isnan(cond_P) && !(std::isfinite(cond_P) && cond_P > 0.0))
    fail("cond_P", "must be NaN or a finite number > 0, got " + fmt(cond_P, kRoundTripDigits));
  if (!std::isfinite(solve_time_s) || solve_time_s < 0.0) fail("solve_time_s", "must be finite and >= 0, got " + fmt(solve_time_s, kRoundTripDigits));
  if (!std::isfinite(total_time_s) || total_time_s < 0.0) fail("total_time_s", "must be finite and >= 0, got " + fmt(total_time_s, kRoundTripDigits));
  if (iterations < 0) fail("iterations", "must be >= 0, got " + std::to_string(iterations));
}

json gains_to_json(const GainsFile& g) {
  json j;
  j["schema_version"] = g.schema_version;
  j["tool_version"] = g.tool_version;
  j["model_name"] = g.model_name;
  j["model_fingerprint"] = g.model_fingerprint;
  j["condition"] = g.condition;
  j["objective"] = g.objective;
  j["options"] = g.options;
  j["P"] = matrix_to_json(g.P);
  json G = json::array();
  for (const Mat& Gi : g.G) G.push_back(matrix_to_json(Gi));
  j["G"] = G;
  j["common_gain"] = g.common_gain;
  j["alpha"] = json_number(g.alpha);
  j["beta"] = json_number(g.beta);
  j["beta_required"] = json_number(g.beta_required);
  j["beta_required_lower"] = json_number(g.beta_required_lower);
  j["margin"] = json_number(g.margin);
  j["verdict"] = g.verdict;
  j["backend"] = g.backend;
  j["solve_time_s"] = json_number(g.solve_time_s);
  j["total_time_s"] = json_number(g.total_time_s);
  j["iterations"] = g.iterations;
  j["cond_P"] = json_number(g.cond_P);
  j["active_bounds"] = g.active_bounds;
  return j;
}

GainsFile gains_from_json(const json& j) {
  if (!j.is_object()) fail("", std::string("expected a JSON object, got ") + j.type_name());
  const int version = detail::check_schema_version<GainsFileError>(j, kGainsSchemaVersion, "gains file", TSOBS_VERSION);
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!one_of(it.key(), kKeys)) fail(it.key(), "unknown key for gains schema version 1 (expected one of: " + join_list(kKeys) + ")");
  auto require = [&](const char* key) -> const json& {
    const auto it = j.find(key);
    if (it == j.end()) fail(key, "missing");
    return *it;
  };

  GainsFile g;
  g.schema_version = version;
  g.model_fingerprint = get_string(require("model_fingerprint"), "model_fingerprint");
  g.condition = get_string(require("condition"), "condition");
  g.objective = get_string(require("objective"), "objective");
  g.P = get_matrix(require("P"), "P");
  const json& G = require("G");
  if (!G.is_array()) fail("G", std::string("expected an array of matrices, got ") + G.type_name());
  for (std::size_t i = 0; i < G.size(); ++i) g.G.push_back(get_matrix(G[i], "G[" + std::to_string(i) + "]"));
  g.alpha = get_finite(require("alpha"), "alpha");
  if (j.contains("common_gain")) {
    if (!j["common_gain"].is_boolean()) fail("common_gain", "expected true or false, got " + detail::describe_json(j["common_gain"]));
    g.common_gain = j["common_gain"].get<bool>();
  }
  if (j.contains("tool_version")) g.tool_version = get_string(j["tool_version"], "tool_version");
  if (j.contains("model_name")) g.model_name = get_string(j["model_name"], "model_name");
  if (j.contains("options")) {
    // Checked before the copy: copying a deeply nested value recurses once per level.
    const json& o = j["options"];
    if (!o.is_object()) fail("options", std::string("expected an object, got ") + o.type_name());
    if (detail::json_container_depth(o) + 1 > detail::kMaxJsonDepth)
      fail("options", "nested deeper than " + std::to_string(detail::kMaxJsonDepth) + " levels");
    g.options = o;
  }
  if (j.contains("beta")) g.beta = get_json_number(j["beta"], "beta");
  if (j.contains("beta_required")) g.beta_required = get_json_number(j["beta_required"], "beta_required");
  if (j.contains("beta_required_lower")) g.beta_required_lower = get_json_number(j["beta_required_lower"], "beta_required_lower");
  if (j.contains("margin")) g.margin = get_json_number(j["margin"], "margin");
  if (j.contains("verdict")) g.verdict = get_string(j["verdict"], "verdict");
  if (j.contains("backend")) g.backend = get_string(j["backend"], "backend");
  if (j.contains("solve_time_s")) g.solve_time_s = get_finite(j["solve_time_s"], "solve_time_s");
  if (j.contains("total_time_s")) g.total_time_s = get_finite(j["total_time_s"], "total_time_s");
  if (j.contains("iterations")) {
    const json& it = j["iterations"];
    if (!it.is_number_integer()) fail("iterations", "expected an integer, got " + detail::describe_json(it));
    // get<int>() would silently wrap a value beyond int (4294967297 -> 1).
    if (it.is_number_unsigned() ? it.get<unsigned long long>() > static_cast<unsigned long long>(INT_MAX)
                                : (it.get<long long>() < INT_MIN || it.get<long long>() > INT_MAX))
      fail("iterations", "out of range, got " + it.dump());
    g.iterations = it.get<int>();
  }
  if (j.contains("cond_P")) g.cond_P = get_json_number(j["cond_P"], "cond_P");
  if (j.contains("active_bounds")) {
    const json& a = j["active_bounds"];
    if (!a.is_array()) fail("active_bounds", std::string("expected an array of strings, got ") + a.type_name());
    for (std::size_t i = 0; i < a.size(); ++i)
      g.active_bounds.push_back(get_string(a[i], "active_bounds[" + std::to_string(i) + "]"));
  }
  self_check(g);
  return g;
}

GainsFile load_gains_file(const std::string& path) {
  const json j = detail::parse_file_json<GainsFileError>(detail::read_text_file<GainsFileError>(path, "gains file"),
                                                          path, " (truncated or corrupt?)");
  try {
    return gains_from_json(j);
  } catch (const GainsFileError& e) {
    throw GainsFileError(std::string(e.what()) + " (in " + path + ")");
  }
}

namespace {

/// Writes `text` to a fresh temporary file beside `path` (same directory, so that rename() is
/// atomic), fsyncs and closes it, and returns its name. On failure nothing is left behind and a
/// std::runtime_error names `path`. The caller holds the termination signals.
std::string write_temp_beside(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const std::string base = target.filename().string();
  if (base.empty() || base == "." || base == "..") throw std::runtime_error(path + ": not a file name");
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  auto sys_error = [&](const std::string& what) {
    return std::runtime_error(path + ": " + what + " (" + std::strerror(errno) + "); the existing file, if any, is untouched");
  };
  // A directory can never be replaced by rename(): refuse before writing anything (the temp
  // file would otherwise go to the directory's parent, e.g. "/" for "/tmp").
  struct stat target_st{};
  if (::stat(path.c_str(), &target_st) == 0 && S_ISDIR(target_st.st_mode))
    throw std::runtime_error(path + ": is a directory, not a file name; nothing written");

  // O_EXCL with a random name: never reuses someone else's file; mode 0666 lets the umask apply.
  std::random_device rd;
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 64 && fd < 0; ++attempt) {
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, ".tmp-%08x%08x", rd(), rd());
    tmp = (dir / ("." + base + suffix)).string();
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) throw sys_error("cannot create a temporary file in " + dir.string());
  }
  if (fd < 0) throw sys_error("cannot create a temporary file in " + dir.string());

  auto abandon = [&](const std::string& what) {
    const int saved = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    errno = saved;
    return sys_error(what);
  };

  // An existing file keeps its permissions.
  struct stat st{};
  if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode)) {
    if (::fchmod(fd, st.st_mode & 07777) != 0) throw abandon("cannot set the permissions of " + tmp);
  }
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw abandon("cannot write " + tmp);
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) throw abandon("cannot fsync " + tmp);
  const int fd_closed = fd;
  fd = -1;
  if (::close(fd_closed) != 0) throw abandon("cannot close " + tmp);
  return tmp;
}

/// Makes the renames into `path`'s directory durable. Best effort: the files are in place
/// whatever happens here.
void sync_directory_of(const std::string& path) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir = target.parent_path().empty() ? std::filesystem::path(".") : target.parent_path();
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace

void write_text_file_atomic(const std::string& path, const std::string& text) {
  const DeferTerminationSignals defer;  // from here until the temp file is renamed or removed
  const std::string tmp = write_temp_beside(path, text);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename " + tmp + " to the target (" + why +
                             "); the existing file, if any, is untouched");
  }
  sync_directory_of(path);
}

void write_text_files_atomic(const std::vector<std::pair<std::string, std::string>>& files) {
  const DeferTerminationSignals defer;  // from the first temp file until every one is renamed or removed
  std::vector<std::string> temps, backups;
  auto remove_all = [](const std::vector<std::string>& names) {
    for (const auto& f : names)
      if (!f.empty()) ::unlink(f.c_str());
  };
  try {
    for (const auto& [path, text] : files) temps.push_back(write_temp_beside(path, text));
  } catch (...) {
    remove_all(temps);
    throw;
  }
  // An existing target keeps a hard link under a temporary name until every rename succeeded,
  // so that a failed rename can put the earlier targets back.
  std::random_device rd;
  for (const auto& [path, text] : files) {
    std::string backup;
    struct stat st{};
    if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode)) {
      char suffix[32];
      std::snprintf(suffix, sizeof suffix, ".bak-%08x%08x", rd(), rd());
      const std::filesystem::path target(path);
      backup = (target.parent_path() / ("." + target.filename().string() + suffix)).string();
      if (::link(path.c_str(), backup.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        remove_all(temps);
        remove_all(backups);
        throw std::runtime_error(path + ": cannot keep the existing file while the others are written (" + why +
                                 "); nothing written");
      }
    }
    backups.push_back(backup);
  }
  for (std::size_t k = 0; k < files.size(); ++k) {
    if (::rename(temps[k].c_str(), files[k].first.c_str()) == 0) {
      temps[k].clear();
      continue;
    }
    const std::string why = std::strerror(errno);
    for (std::size_t j = 0; j < k; ++j) {  // undo the targets already replaced
      if (!backups[j].empty()) {
        if (::rename(backups[j].c_str(), files[j].first.c_str()) == 0) backups[j].clear();
      } else {
        ::unlink(files[j].first.c_str());
      }
    }
    remove_all(temps);
    remove_all(backups);
    throw std::runtime_error(files[k].first + ": cannot rename " + temps[k] + " to the target (" + why +
                             "); none of the files was replaced");
  }
  remove_all(backups);
  for (const auto& f : files) sync_directory_of(f.first);
}

void write_gains_file_atomic(const std::string& path, const GainsFile& g) {
  try {
    self_check(g);  // a file that could not be read back is never written
  } catch (const GainsFileError& e) {
    throw std::runtime_error(path + ": not written: " + e.what());
  }
  std::string text;
  try {
    text = gains_to_json(g).dump(2) + "\n";
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": not written: cannot serialise the gains (" + e.what() + ")");
  }
  write_text_file_atomic(path, text);
}

}  // namespace tsobs
