// Helpers shared by the benchmark's drivers (main.cpp, alpha.cpp) and writers (report.cpp).
#include "bench.hpp"

#include "tsobs/model/format.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

namespace tsobs::bench {

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::string csv_field(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  if (s.find_first_of(",\"") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

double jnum(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::numeric_limits<double>::quiet_NaN();
}

std::string jstr(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

double interval_distance(double v, double lo, double hi) {
  if (!std::isfinite(v) || !std::isfinite(lo) || !std::isfinite(hi) || hi == 0.0)
    return std::numeric_limits<double>::quiet_NaN();
  if (v < lo) return (v - lo) / std::abs(hi);
  if (v > hi) return (v - hi) / std::abs(hi);
  return 0.0;
}

std::string g(double v, int digits) { return std::isfinite(v) ? fmt(v, digits) : ""; }
std::string secs(double v) {
  if (!std::isfinite(v)) return "";
  return v < 0.01 ? fmt(v, 2) : v < 100 ? fmt(v, 3) : fmt_fixed(v, 0);
}
std::string sci(double v) { return std::isfinite(v) ? fmt_sci(v, 1) : ""; }

bool is_time_limit(const std::string& status) { return status == "time_limit" || status == "killed"; }

nlohmann::json solvers_to_json(const std::vector<SolverRecord>& solvers) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& s : solvers) {
    nlohmann::json js = {{"solver", s.solver}, {"reference", s.reference}, {"skipped", s.skipped},
                         {"skip_reason", s.skip_reason}, {"runs", nlohmann::json::array()}};
    for (const auto& r : s.runs)
      js["runs"].push_back({{"result", r.result}, {"max_rss_mb", r.max_rss_mb}, {"cpu_s", r.cpu_s}, {"wall_s", r.wall_s}});
    out.push_back(std::move(js));
  }
  return out;
}

std::vector<SolverRecord> solvers_from_json(const nlohmann::json& j) {
  std::vector<SolverRecord> out;
  for (const auto& js : j) {
    SolverRecord s;
    s.solver = js.at("solver").get<std::string>();
    s.reference = js.at("reference").get<bool>();
    s.skipped = js.at("skipped").get<bool>();
    s.skip_reason = js.at("skip_reason").get<std::string>();
    for (const auto& jr : js.at("runs")) {
      ChildOutcome o;
      o.result = jr.at("result");
      o.max_rss_mb = jr.at("max_rss_mb").get<double>();
      o.cpu_s = jr.at("cpu_s").get<double>();
      o.wall_s = jr.at("wall_s").get<double>();
      s.runs.push_back(std::move(o));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace tsobs::bench
