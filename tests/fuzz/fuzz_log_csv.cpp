// libFuzzer target: the log reader of the discrete observer (verify/src/log_csv.cpp, the format
// of log_csv.hpp) for a fixed model of examples/two-rule.json's shape (states x1, x2; input u;
// output y). Each input is parsed twice: with the period taken from the log, and with T = 0.01 s
// given, as `tsobs estimate` does with and without --sample-time.
// Contract: std::invalid_argument whose message starts with the source name, or a SampleLog whose
// sizes agree, whose values are finite, whose samples are spaced by its period within the
// tolerance, and which a rewrite at round-trip precision (%.17g, as simulate writes its CSV)
// reads back bit for bit. Anything else is a bug.
#include "tsobs/verify/log_csv.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace {

const char* const kSource = "fuzz.csv";

[[noreturn]] void bug(const std::string& what, const std::string& input) {
  std::fprintf(stderr, "fuzz_log_csv: %s\ninput (first 400 bytes): %s\n", what.c_str(), input.substr(0, 400).c_str());
  std::abort();
}

tsobs::TSModel make_model() {
  tsobs::TSModel m;
  m.name = "fuzz";
  m.states = {"x1", "x2"};
  m.inputs = {"u"};
  m.outputs = {"y"};
  m.A = {tsobs::Mat::Identity(2, 2)};
  m.B = {tsobs::Mat::Ones(2, 1)};
  m.C = tsobs::Mat(1, 2);
  m.C << 1.0, 0.0;
  return m;
}

bool same(const tsobs::verify::SampleLog& a, const tsobs::verify::SampleLog& b) {
  if (a.t != b.t || a.state_columns != b.state_columns || a.u.size() != b.u.size() || a.x.size() != b.x.size()) return false;
  for (std::size_t k = 0; k < a.u.size(); ++k)
    if (a.u[k] != b.u[k] || a.y[k] != b.y[k]) return false;
  for (std::size_t k = 0; k < a.x.size(); ++k)
    if (a.x[k] != b.x[k]) return false;
  return true;
}

std::string rewrite(const tsobs::verify::SampleLog& log, const tsobs::TSModel& m) {
  std::string s = "t";
  for (int c : log.state_columns) s += "," + m.states[static_cast<std::size_t>(c)];
  s += tsobs::verify::log_csv_header_suffix(m) + "\n";
  char buf[40];
  for (int k = 0; k < log.rows(); ++k) {
    std::snprintf(buf, sizeof buf, "%.17g", log.t[static_cast<std::size_t>(k)]);
    s += buf;
    for (Eigen::Index i = 0; i < log.x[static_cast<std::size_t>(k)].size(); ++i) {
      std::snprintf(buf, sizeof buf, ",%.17g", log.x[static_cast<std::size_t>(k)](i));
      s += buf;
    }
    s += tsobs::verify::log_csv_row_suffix(log.u[static_cast<std::size_t>(k)], log.y[static_cast<std::size_t>(k)]) + "\n";
  }
  return s;
}

void check(const std::string& text, const tsobs::TSModel& m, const tsobs::verify::LogReadSettings& s) {
  tsobs::verify::SampleLog log;
  try {
    log = tsobs::verify::parse_sample_log(text, kSource, m, s);
  } catch (const std::invalid_argument& e) {
    if (std::string(e.what()).rfind(kSource, 0) != 0) bug(std::string("message without the source: ") + e.what(), text);
    return;
  }
  const auto rows = static_cast<std::size_t>(log.rows());
  if (log.u.size() != rows || log.y.size() != rows || log.x.size() != rows) bug("row counts disagree", text);
  if (!(std::isfinite(log.sample_time) && log.sample_time > 0.0)) bug("the period is not finite and > 0", text);
  if (s.sample_time && log.sample_time != *s.sample_time) bug("the period is not the one given", text);
  for (std::size_t k = 0; k < rows; ++k) {
    if (log.u[k].size() != m.m() || log.y[k].size() != m.p() ||
        log.x[k].size() != static_cast<Eigen::Index>(log.state_columns.size()))
      bug("a row has the wrong number of values", text);
    if (!std::isfinite(log.t[k]) || !log.u[k].allFinite() || !log.y[k].allFinite() || !log.x[k].allFinite())
      bug("a value is not finite", text);
    // The reader's own spacing test, with slack for the rounding of t_0 + kT.
    const double dev = std::abs(log.t[k] - (log.t[0] + static_cast<double>(k) * log.sample_time));
    if (dev > 1.01 * s.time_tolerance * log.sample_time + 1e-12 * std::abs(log.t[k]))
      bug("sample " + std::to_string(k) + " deviates by " + std::to_string(dev) + " from the period", text);
  }
  tsobs::verify::LogReadSettings again = s;
  again.sample_time = log.sample_time;  // the mean spacing of the rewrite may differ in the last bit
  tsobs::verify::SampleLog back;
  try {
    back = tsobs::verify::parse_sample_log(rewrite(log, m), kSource, m, again);
  } catch (const std::invalid_argument& e) {
    bug(std::string("the rewritten log is refused: ") + e.what(), text);
  }
  if (!same(log, back)) bug("the rewritten log reads back differently", text);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const tsobs::TSModel model = make_model();
  const std::string text(reinterpret_cast<const char*>(data), size);
  check(text, model, {});
  tsobs::verify::LogReadSettings given;
  given.sample_time = 0.01;
  check(text, model, given);
  return 0;
}
