// Logged data for the discrete observer (docs/design.md §12); the format is in log_csv.hpp.
#include "tsobs/verify/log_csv.hpp"
#include "tsobs/model/format.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace tsobs::verify {

std::string log_input_column(const std::string& input) { return "u_" + input; }
std::string log_output_column(const std::string& output) { return "y_" + output; }

std::vector<std::string> output_names(const TSModel& model) {
  if (static_cast<int>(model.outputs.size()) == model.p()) return model.outputs;
  std::vector<std::string> out;
  for (int j = 0; j < model.p(); ++j) out.push_back("y" + std::to_string(j + 1));
  return out;
}

std::string log_csv_header_suffix(const TSModel& model) {
  std::string s;
  for (const auto& in : model.inputs) s += "," + log_input_column(in);
  for (const auto& out : output_names(model)) s += "," + log_output_column(out);
  return s;
}

std::string log_csv_row_suffix(const Vec& u, const Vec& y) {
  std::string s;
  char buf[40];
  for (const Vec* v : {&u, &y})
    for (Eigen::Index i = 0; i < v->size(); ++i) {
      std::snprintf(buf, sizeof buf, ",%.17g", (*v)(i));
      s += buf;
    }
  return s;
}

void LogReadSettings::validate() const {
  if (sample_time && !(std::isfinite(*sample_time) && *sample_time > 0.0))
    throw std::invalid_argument("sample_time: expected a finite sample time > 0 [s], got " + fmt(*sample_time, kRoundTripDigits));
  if (!(std::isfinite(time_tolerance) && time_tolerance > 0.0 && time_tolerance < 0.5))
    throw std::invalid_argument("time_tolerance: expected a fraction of the period in (0, 0.5), got " + fmt(time_tolerance, 4));
}

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

/// What a log column holds.
enum class Kind { Time, Input, Output, State, Ignored };
struct Column {
  Kind kind;
  int index = 0;  ///< input, output or state index
};

/// A printable, bounded rendering of a field for messages.
std::string shown(const std::string& s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  return "'" + out + (s.size() > 40 ? "...'" : "'");
}

}  // namespace

SampleLog parse_sample_log(const std::string& text, const std::string& source, const TSModel& model,
                           const LogReadSettings& settings) {
  settings.validate();
  const std::string src = source + ": ";
  std::vector<std::string> lines;
  {
    std::istringstream is(text);
    std::string line;
    while (std::getline(is, line)) lines.push_back(line);
  }
  while (!lines.empty() && trim(lines.back()).empty()) lines.pop_back();
  if (lines.empty())
    throw std::invalid_argument(src + (settings.inputs_only ? "empty file: expected a header row (t, u_...) and rows"
                                                            : "empty file: expected a header row (t, u_..., y_...) and samples"));

  // --- the expected columns, and --map
  std::map<std::string, Column> expected;
  expected["t"] = {Kind::Time, 0};
  for (int i = 0; i < model.m(); ++i) expected[log_input_column(model.inputs[i])] = {Kind::Input, i};
  const std::vector<std::string> outs = output_names(model);
  std::map<std::string, Column> optional;
  for (int j = 0; j < model.p(); ++j)
    (settings.inputs_only ? optional : expected)[log_output_column(outs[j])] = {settings.inputs_only ? Kind::Ignored : Kind::Output, j};
  for (int s = 0; s < model.n(); ++s) {
    optional[model.states[s]] = {Kind::State, s};
    optional[model.states[s] + "_hat"] = {Kind::Ignored, s};
    optional["e_" + model.states[s]] = {Kind::Ignored, s};
  }
  std::map<std::string, std::string> renamed;  // file column -> expected name
  for (const auto& [want, have] : settings.column_map) {
    if (!expected.count(want) && !(optional.count(want) && optional[want].kind == Kind::State))
      throw std::invalid_argument("--map " + want + "=" + have + ": '" + want +
                                  "' is not a column of this model's log (t, u_<input>, y_<output> or a state name)");
    if (!renamed.emplace(have, want).second)
      throw std::invalid_argument("--map " + want + "=" + have + ": column '" + have + "' is mapped twice");
  }

  // --- header
  const std::vector<std::string> header = split(lines[0]);
  std::vector<Column> columns;
  std::map<std::string, int> seen;  // expected name -> column (1-based)
  for (std::size_t c = 0; c < header.size(); ++c) {
    const std::string col = "header, column " + std::to_string(c + 1) + " " + shown(header[c]);
    if (header[c].empty()) throw std::invalid_argument(src + col + ": empty column name");
    const auto rn = renamed.find(header[c]);
    const std::string name = rn != renamed.end() ? rn->second : header[c];
    Column kind;
    if (expected.count(name)) kind = expected[name];
    else if (optional.count(name)) kind = optional[name];
    else {
      std::string list = "t";
      for (const auto& [k, v] : expected)
        if (k != "t") list += ", " + k;
      throw std::invalid_argument(src + col + ": unknown column (expected " + list +
                                  (settings.inputs_only ? ", optionally the y_ columns, the states and their _hat / e_ columns)"
                                                        : ", optionally the states and their _hat / e_ columns; --map renames a column)"));
    }
    if (!seen.emplace(name, static_cast<int>(c + 1)).second)
      throw std::invalid_argument(src + col + ": column '" + name + "' given twice (also column " +
                                  std::to_string(seen[name]) + ")");
    columns.push_back(kind);
  }
  for (const auto& [have, want] : renamed)
    if (!seen.count(want) || header[static_cast<std::size_t>(seen[want] - 1)] != have)
      throw std::invalid_argument("--map " + want + "=" + have + ": " + source + " has no column '" + have + "'");
  for (const auto& [name, kind] : expected)
    if (!seen.count(name))
      throw std::invalid_argument(src + "header: missing column '" + name + "'" +
                                  (kind.kind == Kind::Input    ? " (input " + model.inputs[kind.index] + ")"
                                   : kind.kind == Kind::Output ? " (output " + outs[kind.index] + ")"
                                                               : std::string(" (the sample time [s])")));

  SampleLog log;
  log.source = source;
  for (std::size_t c = 0; c < columns.size(); ++c)
    if (columns[c].kind == Kind::State) log.state_columns.push_back(columns[c].index);
  std::sort(log.state_columns.begin(), log.state_columns.end());
  std::vector<int> state_slot(static_cast<std::size_t>(model.n()), -1);
  for (std::size_t k = 0; k < log.state_columns.size(); ++k) state_slot[static_cast<std::size_t>(log.state_columns[k])] = static_cast<int>(k);

  // --- rows
  for (std::size_t l = 1; l < lines.size(); ++l) {
    const std::string where = "row " + std::to_string(l) + " (line " + std::to_string(l + 1) + ")";
    if (trim(lines[l]).empty()) throw std::invalid_argument(src + where + ": empty row");
    const std::vector<std::string> f = split(lines[l]);
    if (f.size() != header.size())
      throw std::invalid_argument(src + where + ": " + std::to_string(f.size()) + " fields, the header has " +
                                  std::to_string(header.size()));
    double t = 0.0;
    Vec u(model.m()), y(model.p()), x(static_cast<Eigen::Index>(log.state_columns.size()));
    for (std::size_t c = 0; c < f.size(); ++c) {
      if (columns[c].kind == Kind::Ignored) continue;
      const std::string& s = f[c];
      const char* b = s.data() + (s.size() > 1 && s[0] == '+' ? 1 : 0);
      double v = 0.0;
      const auto res = std::from_chars(b, s.data() + s.size(), v);
      const std::string at = where + ", column " + std::to_string(c + 1) + " '" + header[c] + "'";
      if (s.empty()) throw std::invalid_argument(src + at + ": empty field, expected a number");
      if (res.ec == std::errc::result_out_of_range) throw std::invalid_argument(src + at + ": " + shown(s) + " is out of range");
      if (res.ec != std::errc() || res.ptr != s.data() + s.size())
        throw std::invalid_argument(src + at + ": " + shown(s) + " is not a number");
      if (!std::isfinite(v)) throw std::invalid_argument(src + at + ": " + shown(s) + " is not a finite number");
      switch (columns[c].kind) {
        case Kind::Time: t = v; break;
        case Kind::Input: u(columns[c].index) = v; break;
        case Kind::Output: y(columns[c].index) = v; break;
        case Kind::State: x(state_slot[static_cast<std::size_t>(columns[c].index)]) = v; break;
        case Kind::Ignored: break;
      }
    }
    log.t.push_back(t);
    log.u.push_back(u);
    log.y.push_back(y);
    log.x.push_back(x);
  }
  const std::size_t N = log.t.size();
  if (N == 0) throw std::invalid_argument(src + "no samples: the file has a header row only");

  if (settings.inputs_only) {  // an input profile: strictly increasing times, any spacing
    for (std::size_t k = 1; k < N; ++k)
      if (!(log.t[k] > log.t[k - 1]))
        throw std::invalid_argument(src + "row " + std::to_string(k + 1) + " (line " + std::to_string(k + 2) +
                                    "), column 't': t = " + fmt(log.t[k], 10) + " does not increase (previous row " +
                                    fmt(log.t[k - 1], 10) + ")");
    log.sample_time = N > 1 ? (log.t.back() - log.t.front()) / static_cast<double>(N - 1) : 0.0;
    return log;
  }

  // --- the sample period, and evenly spaced rows
  if (settings.sample_time) {
    log.sample_time = *settings.sample_time;
  } else {
    if (N < 2)
      throw std::invalid_argument(src + "one sample only: the sample period cannot be read off the log (give --sample-time)");
    log.sample_time = (log.t.back() - log.t.front()) / static_cast<double>(N - 1);
    if (!(log.sample_time > 0.0))
      throw std::invalid_argument(src + "column 't': the times do not increase (first " + fmt(log.t.front(), 10) +
                                  ", last " + fmt(log.t.back(), 10) + ")");
  }
  const double T = log.sample_time;
  for (std::size_t k = 1; k < N; ++k) {
    const double expect = log.t.front() + static_cast<double>(k) * T;
    const double dev = (log.t[k] - expect) / T;
    if (std::abs(dev) <= settings.time_tolerance) continue;
    const std::string where = src + "row " + std::to_string(k + 1) + " (line " + std::to_string(k + 2) + "), column 't'";
    const double gap = (log.t[k] - log.t[k - 1]) / T;
    if (!(gap > 0.0))
      throw std::invalid_argument(where + ": t = " + fmt(log.t[k], 10) + " does not increase (previous row " +
                                  fmt(log.t[k - 1], 10) + ")");
    if (gap > 1.5)
      throw std::invalid_argument(where + ": t = " + fmt(log.t[k], 10) + " follows " + fmt(log.t[k - 1], 10) + " by " +
                                  fmt(gap, 4) + " sample periods of " + fmt(T, 6) + " s: missing samples");
    throw std::invalid_argument(where + ": t = " + fmt(log.t[k], 10) + ", expected " + fmt(expect, 10) + " (row " +
                                std::to_string(k + 1) + " of a log sampled every " + fmt(T, 6) + " s): uneven samples, " +
                                fmt(std::abs(dev), 3) + " of a period off (tolerance " + fmt(settings.time_tolerance, 3) + ")");
  }
  return log;
}

SampleLog read_sample_log(const std::string& path, const TSModel& model, const LogReadSettings& settings) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::invalid_argument(path + ": cannot read the log file");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_sample_log(ss.str(), path, model, settings);
}

}  // namespace tsobs::verify
