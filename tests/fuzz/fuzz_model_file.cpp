// libFuzzer target: the model-file reader, tsobs::parse_model (model/src/model_file.cpp).
// Contract under test (model_file.hpp): any byte string either loads as a model that passes
// TSModel::validate(), or throws ModelFileError whose message names the source. Anything else
// (another exception type, a crash, a sanitizer report, a leak, a hang) is a bug.
// Accepted models are also exercised the way the tools use them: fingerprint (twice: it must be
// deterministic), memberships at the domain centre (a convex combination that reproduces the
// premise values), ts_rhs and the plant.
#include "tsobs/model/model_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

namespace {

[[noreturn]] void bug(const std::string& what, const std::string& input) {
  std::fprintf(stderr, "fuzz_model_file: %s\ninput (first 400 bytes): %s\n", what.c_str(), input.substr(0, 400).c_str());
  std::abort();
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void exercise(const tsobs::TSModel& m, const std::string& text) {
  m.validate();  // the reader promises a valid model
  const std::string fp = tsobs::model_fingerprint(m);
  if (fp != tsobs::model_fingerprint(m)) bug("fingerprint not deterministic", text);
  if (fp != tsobs::model_fingerprint(tsobs::parse_model(text, "fuzz.json"))) bug("fingerprint differs between loads", text);

  // A point inside the model: the domain centre (halves first: lo + hi may overflow), else 0.
  tsobs::Vec x = tsobs::Vec::Zero(m.n());
  if (m.domain) x = 0.5 * m.domain->lo + 0.5 * m.domain->hi;
  const bool has_memberships = m.rules() == 1 || !m.premises.empty();
  if (has_memberships) {
    const tsobs::Vec h = m.memberships(m.premise_values(x));
    if (h.size() != m.rules()) bug("memberships: wrong size", text);
    // h_i = Π_j L(b_ij, Q_j) with L1 + L2 = 1: each product and the sum round once per factor
    // and term, so |Σh − 1| <= (P + rules)·ε up to a factor 4 of slack.
    const double tol = 4.0 * (static_cast<double>(m.premises.size()) + m.rules()) * std::numeric_limits<double>::epsilon();
    for (Eigen::Index i = 0; i < h.size(); ++i)
      if (!(h(i) >= 0.0 && h(i) <= 1.0)) bug("membership " + std::to_string(i) + " = " + num(h(i)) + " outside [0, 1]", text);
    if (!(std::abs(h.sum() - 1.0) <= tol)) bug("memberships sum to " + num(h.sum()) + ", not 1", text);
    // The T-S identity behind the memberships (docs/design.md §1): L1·Max + L2·Min = Q for Q in
    // [Min, Max], so Σ_i h_i·(Max if rule i is Big in premise j, else Min) = clamp(Q_j).
    if (!m.premises.empty()) {
      const tsobs::Vec q = m.premise_values(x);
      const int P = static_cast<int>(m.premises.size());
      for (int j = 0; j < P; ++j) {
        const tsobs::Premise& pr = m.premises[j];
        double recon = 0.0;
        for (int i = 0; i < m.rules(); ++i) recon += h(i) * (tsobs::rule_bit(i, j, P) ? pr.max : pr.min);
        const double expect = std::min(std::max(q(j), pr.min), pr.max);
        const double scale = std::max(std::abs(pr.min), std::abs(pr.max));
        if (!(std::abs(recon - expect) <= 2.0 * tol * scale))
          bug("premise " + std::to_string(j) + ": memberships reproduce Q = " + num(recon) + ", not " + num(expect), text);
      }
    }
    (void)m.ts_rhs(x, tsobs::Vec::Zero(m.m()));
  }
  if (m.plant) {
    (void)m.plant->f(x, tsobs::Vec::Zero(m.m()));
    (void)m.plant->jacobian(x, tsobs::Vec::Zero(m.m()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tsobs::TSModel m;
  try {
    m = tsobs::parse_model(text, "fuzz.json");
  } catch (const tsobs::ModelFileError& e) {
    if (std::string(e.what()).find("fuzz.json") == std::string::npos) bug(std::string("message does not name the file: ") + e.what(), text);
    return 0;
  }
  // Any exception from here on escapes: libFuzzer reports an uncaught exception as a crash.
  exercise(m, text);
  return 0;
}
