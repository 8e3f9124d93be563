// The max-alpha rows of the benchmark (alpha.hpp, docs/design.md §8).

#include "alpha.hpp"

#include "bench.hpp"
#include "families.hpp"
#include "measure.hpp"
#include "spawn.hpp"

#include "tsobs/model/format.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

#ifndef TSOBS_BENCH_RESULTS_DIR
#define TSOBS_BENCH_RESULTS_DIR "benchmarks/results"
#endif
#ifndef TSOBS_SOURCE_DIR
#define TSOBS_SOURCE_DIR "."
#endif

namespace tsobs::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A row counts when tsobs's certified interval is at most kCountWidth wide (bench.hpp); the
// references stop their bisections at the same relative width (AlphaOptions::rel_tol).
/// Target: max-alpha on the FJRM rows end to end at least this many times faster than the fastest
/// reference's bisection.
constexpr double kTargetSpeedup = 5.0;

struct AlphaOptions {
  bool quick = false;
  std::vector<std::string> premise_sets = {"z2", "paper16"};
  std::vector<std::string> sensors = {"encoder", "twist"};
  std::vector<std::string> conditions = {"nominal", "dmvt"};
  std::vector<int> rules = {16, 64, 256, 1024};
  bool fjrm = true;
  bool synthetic = true;
  std::vector<std::string> configs = {"barrier", "cli", "barrier-bisect"};
  std::vector<std::string> references = {"sdpa", "dsdp", "csdp"};
  std::string bracket = "doubling";
  double alpha_max = 1e3;
  double rel_tol = kCountWidth;
  int repeats = 3;
  int short_repeats = 11;
  double short_below_s = 1.0;
  double single_above_s = 120.0;
  /// Per run: one whole α search (tsobs) or one whole bisection (a reference), model to verified
  /// gains. 600 s keeps r = 1024 bounded on the shared machine (DSDP took 95 s per solve of the
  /// lipschitz problem there, ~20 steps would be half an hour).
  double time_limit_s = 600.0;
  /// CSDP forms the dense Schur matrix: 1.9 s per lipschitz solve at r = 64, 129 s at r = 256, so
  /// a 20-step bisection at 256 would take most of an hour; run it up to 64.
  int csdp_max_rules = 64;
  std::uint64_t seed = 1;
  double synthetic_bound_p = 1e4;
  double synthetic_bound_w = 10.0;
  std::string out_dir;
  std::string name = "max-alpha";
  std::string command_line;
};

struct AlphaRow {
  std::string family;     ///< fjrm-z2 | fjrm-paper16 | synthetic
  std::string sensors;    ///< encoder | twist (FJRM); "C (2 rows)" for the synthetic family
  std::string condition;  ///< nominal | dmvt
  int rules = 0;
  int premises = 0;
  double bound_p = 1e4, bound_w = 1e4;
  std::uint64_t seed = 0;
  std::string model_path;
  std::string session;
  double other_cores = -1.0;
  int vars = 0;
  std::vector<SolverRecord> solvers;
  std::vector<std::string> notes;
  std::string label() const {
    return family == "synthetic" ? "synthetic r=" + std::to_string(rules) + " " + condition
                                 : family + " " + sensors + " " + condition;
  }
  bool is_fjrm() const { return family != "synthetic"; }
};

std::string join(const std::vector<std::string>& v, const char* sep = ",") {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

/// Medians of the repeats; the representative run is the one with the median end-to-end time.
void summarise(SolverRecord& rec) {
  if (rec.runs.empty()) return;
  std::vector<std::size_t> order(rec.runs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto total = [&](std::size_t i) { return rec.runs[i].result.value("t_total", 0.0); };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return total(a) < total(b); });
  rec.rep = rec.runs[order[(order.size() - 1) / 2]].result;
  rec.med.clear();
  for (const char* key : {"t_model", "t_build", "t_export", "t_solve", "t_parse", "t_recover", "t_gains", "t_certify",
                          "t_write", "t_total"}) {
    std::vector<double> v;
    for (const auto& r : rec.runs)
      if (r.result.contains(key) && r.result[key].is_number()) v.push_back(r.result[key].get<double>());
    if (!v.empty()) rec.med[key] = median(v);
  }
  std::vector<double> cpu;
  rec.max_rss_mb = 0.0;
  rec.statuses_varied = false;
  for (const auto& r : rec.runs) {
    rec.max_rss_mb = std::max(rec.max_rss_mb, r.max_rss_mb);
    cpu.push_back(r.cpu_s);
    if (r.result.value("status", "") != rec.rep.value("status", "") ||
        jnum(r.result, "objective") != jnum(rec.rep, "objective"))
      rec.statuses_varied = true;
  }
  rec.cpu_s = median(cpu);
}

double total_time(const SolverRecord& s) {
  auto it = s.med.find("t_total");
  return it == s.med.end() ? kNaN : it->second;
}

const SolverRecord* find(const AlphaRow& row, const std::string& solver) {
  for (const auto& s : row.solvers)
    if (s.solver == solver && !s.skipped && !s.runs.empty()) return &s;
  return nullptr;
}

/// tsobs's certified interval on the row: the default backend's (`barrier`, the α search), else
/// the CLI's.
struct Interval {
  double lo = kNaN, hi = kNaN, width = kNaN;
  std::string from;
};
Interval tsobs_interval(const AlphaRow& row) {
  Interval iv;
  for (const char* s : {"barrier", "cli"}) {
    const SolverRecord* r = find(row, s);
    if (!r) continue;
    iv.lo = jnum(r->rep, "interval_lower");
    iv.hi = jnum(r->rep, "interval_upper");
    iv.width = jnum(r->rep, "interval_rel_width");
    iv.from = s;
    if (std::isfinite(iv.lo) && std::isfinite(iv.hi)) return iv;
  }
  return iv;
}

/// Signed distance of α from [lo, hi], relative to hi: 0 inside, < 0 below, > 0 above.
double distance(double alpha, const Interval& iv) { return interval_distance(alpha, iv.lo, iv.hi); }

bool counts(const AlphaRow& row) {
  const Interval iv = tsobs_interval(row);
  return std::isfinite(iv.width) && iv.width <= kCountWidth;
}

/// The fastest reference that ended with an α (a step decided feasible, so a design): "one that
/// stopped with no objective does not count as the fastest".
const SolverRecord* fastest_reference(const AlphaRow& row) {
  const SolverRecord* best = nullptr;
  for (const auto& s : row.solvers)
    if (s.reference && !s.skipped && !s.runs.empty() && std::isfinite(s.objective()) &&
        (!best || total_time(s) < total_time(*best)))
      best = &s;
  // References stopped by the same time limit tie: the one whose α is closer to tsobs's interval.
  const Interval iv = tsobs_interval(row);
  for (const auto& s : row.solvers)
    if (best && &s != best && s.reference && !s.skipped && !s.runs.empty() && std::isfinite(s.objective()) &&
        is_time_limit(s.status()) && is_time_limit(best->status()) &&
        std::abs(distance(s.objective(), iv)) < std::abs(distance(best->objective(), iv)))
      best = &s;
  return best;
}

void analyse(AlphaRow& row) {
  row.notes.clear();
  for (auto& rec : row.solvers) {
    summarise(rec);
    if (!rec.skipped && rec.rep.contains("vars") && rec.rep["vars"].is_number() && rec.rep.value("vars", 0) > 0)
      row.vars = std::max(row.vars, rec.rep.value("vars", 0));
    if (rec.statuses_varied) row.notes.push_back(rec.solver + ": the status or the alpha differed between repeats");
    const std::string st = rec.status();
    if (!rec.skipped && (st == "error" || st == "crashed" || st == "killed"))
      row.notes.push_back(rec.solver + ": " + rec.rep.value("message", ""));
    if (!rec.skipped && rec.rep.value("unclear_steps", 0) > 0)
      row.notes.push_back(rec.solver + ": " + rec.rep.value("message", ""));
    const double da = jnum(rec.rep, "design_alpha");
    if (!rec.skipped && rec.rep.contains("design_alpha") && da != rec.objective())
      row.notes.push_back(rec.solver + ": its feasible step at alpha = " + g(rec.objective(), 10) +
                          " wrote no x, so its design (the verdict column) is that of alpha = " +
                          (std::isfinite(da) ? g(da, 10) : std::string("none")));
    if (!rec.skipped && !rec.runs.empty() && rec.rep.value("verdict", "") != "verified")
      row.notes.push_back(rec.solver + ": its design is " + rec.rep.value("verdict", "?") + " (" +
                          rec.rep.value("cert_message", rec.rep.value("message", "")).substr(0, 300) + ")");
  }
  const Interval iv = tsobs_interval(row);
  if (!std::isfinite(iv.width)) row.notes.push_back("no certified interval from tsobs: the row does not count");
  else if (iv.width > kCountWidth)
    row.notes.push_back("tsobs's interval is " + sci(iv.width) + " wide (> 1e-5): the row does not count");
}

// ---------------------------------------------------------------------------------------------
// Rows on disk (--resume)

nlohmann::json row_to_json(const AlphaRow& row) {
  nlohmann::json j = {{"family", row.family},   {"sensors", row.sensors},   {"condition", row.condition},
                      {"rules", row.rules},     {"premises", row.premises}, {"bound_p", row.bound_p},
                      {"bound_w", row.bound_w}, {"seed", row.seed},         {"session", row.session},
                      {"other_cores", row.other_cores}};
  j["solvers"] = solvers_to_json(row.solvers);
  return j;
}

AlphaRow row_from_json(const nlohmann::json& j) {
  AlphaRow row;
  row.family = j.at("family").get<std::string>();
  row.sensors = j.at("sensors").get<std::string>();
  row.condition = j.at("condition").get<std::string>();
  row.rules = j.at("rules").get<int>();
  row.premises = j.at("premises").get<int>();
  row.bound_p = j.at("bound_p").get<double>();
  row.bound_w = j.at("bound_w").get<double>();
  row.seed = j.at("seed").get<std::uint64_t>();
  row.session = j.at("session").get<std::string>();
  row.other_cores = j.value("other_cores", -1.0);
  row.solvers = solvers_from_json(j.at("solvers"));
  return row;
}

void write_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  std::ofstream(tmp) << text;
  fs::rename(tmp, path);
}

// ---------------------------------------------------------------------------------------------
// Reports

std::string bracket_text(const nlohmann::json& r) {
  const double lo = jnum(r, "alpha_lo"), hi = jnum(r, "alpha_hi");
  if (!std::isfinite(lo) && !std::isfinite(hi)) return "";
  return "[" + (std::isfinite(lo) ? fmt(lo, 10) : std::string("none")) + ", " +
         (std::isfinite(hi) ? fmt(hi, 10) : std::string("none")) + "]";
}
double bracket_width(const nlohmann::json& r) {
  const double lo = jnum(r, "alpha_lo"), hi = jnum(r, "alpha_hi");
  return std::isfinite(lo) && std::isfinite(hi) ? (hi - lo) / hi : kNaN;
}

std::string status_cell(const SolverRecord& s) {
  if (s.skipped) return "skipped";
  std::string st = s.status();
  const std::string opt = jstr(s.rep, "optimality");  // tsobs: the interval's word, when it differs
  if (!opt.empty() && opt != st) st += " (" + opt + ")";
  return st;
}

std::string steps_cell(const SolverRecord& s) {
  if (s.skipped || s.runs.empty()) return "";
  const int n = s.rep.value("solves", -1);
  if (n < 0) return "";
  if (s.rep.contains("bracket_steps"))
    return std::to_string(n) + " (" + std::to_string(s.rep.value("bracket_steps", 0)) + " + " +
           std::to_string(n - s.rep.value("bracket_steps", 0)) + ")";
  return std::to_string(n);
}

void write_csv(const AlphaOptions& opt, const std::vector<AlphaRow>& rows) {
  std::ostringstream os;
  os << "family,sensors,condition,rules,vars,bound_p,bound_w,solver,kind,status,raw_status,verdict,solves,"
        "bracket_steps,unclear_steps,iterations,alpha,alpha_lo,alpha_hi,bracket_rel_width,interval_lower,"
        "interval_upper,interval_rel_width,distance_from_tsobs_interval,row_counts,speedup_vs_barrier,"
        "t_total,t_model,t_build,t_export,t_solve,t_parse,t_recover,t_gains,t_certify,t_write,peak_rss_mb,cpu_s,"
        "repeats,other_cores,session\n";
  for (const auto& row : rows) {
    const Interval iv = tsobs_interval(row);
    const SolverRecord* bar = find(row, "barrier");
    for (const auto& s : row.solvers) {
      auto m = [&](const char* k) { auto it = s.med.find(k); return it == s.med.end() ? kNaN : it->second; };
      const nlohmann::json& r = s.rep;
      os << row.family << "," << row.sensors << "," << row.condition << "," << row.rules << "," << row.vars << ","
         << fmt(row.bound_p, 6) << "," << fmt(row.bound_w, 6) << "," << s.solver << ","
         << (s.reference ? "reference" : "tsobs") << "," << csv_field(s.skipped ? "skipped" : s.status()) << ","
         << csv_field(s.skipped ? s.skip_reason : jstr(r, "raw_status")) << "," << csv_field(jstr(r, "verdict")) << ","
         << (r.contains("solves") ? std::to_string(r.value("solves", 0)) : "") << ","
         << (r.contains("bracket_steps") ? std::to_string(r.value("bracket_steps", 0)) : "") << ","
         << (r.contains("unclear_steps") ? std::to_string(r.value("unclear_steps", 0)) : "") << ","
         << (r.contains("iterations") && r["iterations"].is_number() ? std::to_string(r.value("iterations", 0)) : "")
         << "," << g(s.objective(), 17) << "," << g(jnum(r, "alpha_lo"), 17) << "," << g(jnum(r, "alpha_hi"), 17)
         << "," << g(bracket_width(r), 4) << "," << g(jnum(r, "interval_lower"), 17) << ","
         << g(jnum(r, "interval_upper"), 17) << "," << g(jnum(r, "interval_rel_width"), 4) << ","
         << g(distance(s.objective(), iv), 4) << "," << (counts(row) ? "yes" : "no") << ","
         << (bar && !s.skipped ? g(m("t_total") / total_time(*bar), 4) : "") << "," << g(m("t_total"), 6) << ","
         << g(m("t_model"), 6) << "," << g(m("t_build"), 6) << "," << g(m("t_export"), 6) << ","
         << g(m("t_solve"), 6) << "," << g(m("t_parse"), 6) << "," << g(m("t_recover"), 6) << ","
         << g(m("t_gains"), 6) << "," << g(m("t_certify"), 6) << "," << g(m("t_write"), 6) << ","
         << g(s.max_rss_mb, 5) << "," << g(s.cpu_s, 5) << "," << s.runs.size() << "," << g(row.other_cores, 3) << ","
         << csv_field(row.session) << "\n";
    }
  }
  write_atomic((fs::path(opt.out_dir) / (opt.name + ".csv")).string(), os.str());
}

/// Every step of every bisection (the representative run) and every probe of tsobs's search.
void write_steps_csv(const AlphaOptions& opt, const std::vector<AlphaRow>& rows) {
  std::ostringstream os;
  os << "row,solver,step,alpha,status,t,decision,clear,iterations,t_build,t_export,t_solve,t_parse,raw_status\n";
  for (const auto& row : rows)
    for (const auto& s : row.solvers) {
      if (s.skipped || !s.rep.contains("steps")) continue;
      for (const auto& st : s.rep["steps"])
        os << csv_field(row.label()) << "," << s.solver << "," << st.value("step", 0) << ","
           << g(jnum(st, "alpha"), 17) << "," << jstr(st, "status") << "," << g(jnum(st, "t"), 10) << ","
           << jstr(st, "decision") << "," << (st.value("clear", false) ? "yes" : "no") << ","
           << st.value("iterations", -1) << "," << g(jnum(st, "t_build"), 4) << "," << g(jnum(st, "t_export"), 4)
           << "," << g(jnum(st, "t_solve"), 4) << "," << g(jnum(st, "t_parse"), 4) << ","
           << csv_field(jstr(st, "raw_status")) << "\n";
    }
  write_atomic((fs::path(opt.out_dir) / (opt.name + "-steps.csv")).string(), os.str());
}

void write_md(const AlphaOptions& opt, const Machine& m, const std::vector<AlphaRow>& rows,
              const std::vector<std::string>& run_notes, double elapsed_s) {
  std::ostringstream os;
  os << "# tsobs_bench max-alpha rows\n\n"
     << "Generated by `tsobs_bench max-alpha` (benchmarks/alpha.cpp, docs/design.md §8). Command: `"
     << opt.command_line << "`.\n\n";
  os << "## Machine\n\n"
     << "- CPU: " << m.cpu << ", " << m.nproc << " logical cores (nproc); memory " << fmt(m.mem_gb, 3) << " GB\n"
     << "- Kernel: " << m.kernel << "\n- Date: " << m.date << "\n- Source commit: " << m.commit << "\n"
     << "- Load average (1, 5, 15 min) at start: " << m.load_start << ", at end: " << m.load_end << "\n";
  double most = 0.0, sum = 0.0;
  int n = 0;
  std::string most_row;
  for (const auto& r : rows)
    if (r.other_cores >= 0.0) {
      sum += r.other_cores;
      ++n;
      if (r.other_cores > most) {
        most = r.other_cores;
        most_row = r.label();
      }
    }
  if (n > 0)
    os << "- CPU used by other processes while the rows were measured (/proc/stat busy and steal time less this "
          "benchmark's own): mean "
       << g(sum / n, 2) << " cores, most " << g(most, 2) << (most_row.empty() ? "" : " (" + most_row + ")")
       << (sum / n > 0.2 ? " — **a loaded, shared machine: the times are noisier than on an idle one**" : "") << "\n";
  os << "- Elapsed: " << secs(elapsed_s) << " s (this session)\n";
  std::map<std::string, std::vector<std::string>> sessions;
  for (const auto& r : rows) sessions[r.session].push_back(r.label());
  // The rows' own sessions (a --resume run rewrites the reports from rows measured earlier: the
  // date, load and commit above are then this session's, not theirs).
  os << "- Rows were measured in " << sessions.size() << " session(s):\n";
  for (const auto& [k, v] : sessions) os << "  - " << k << ": " << join(v, ", ") << "\n";
  os << "\n## Problem and method\n\n"
     << "Every row maximises the decay rate alpha (`--objective max-alpha`, alpha <= alpha_max = "
     << fmt(opt.alpha_max, 6)
     << ") of the condition named in the row, epsilon = 1e-6, P >= I. Bounds: FJRM rows P <= 1e4 I, ||W_i|| <= 1e4 "
        "(the synth defaults, as `tsobs design` uses them); synthetic rows P <= "
     << fmt(opt.synthetic_bound_p, 6) << " I, ||W_i|| <= " << fmt(opt.synthetic_bound_w, 6)
     << " (the lipschitz grid's). FJRM sensors: encoder y = (x1, x4) in full coordinates, twist y = x4 in the twist "
        "coordinates (examples/fjrm-twist.json). "
     << family_description() << "\n\n"
     << "**tsobs** (`barrier`, the default backend): a fresh child process runs the design pipeline, model in -> "
        "verified gains out: load the model, the alpha search (safeguarded Newton on the margin v(alpha), "
        "docs/design.md §3), the gains file and verify; the certified interval [lower, upper] is the verified design's "
        "alpha and the alpha whose dual certificate verify re-checked (the search stops at 1e-6 relative, ten times "
        "finer than the counting width). `cli` is `tsobs design --objective max-alpha` as a process with its defaults. "
        "`barrier-bisect` is tsobs's barrier on the references' bisection below (information: what the search's "
        "Newton steps save over bisection with the same solver).\n\n"
     << "**References** (SDPA, DSDP, CSDP, single-threaded, Debian builds): bisection on alpha over the exported "
        "fixed-alpha problem — the margin problem min t s.t. M_i(alpha) - tI <= -eps I with the bounds hard, what "
        "`tsobs export-sdpa --objective feasible --alpha A` writes and what each probe of tsobs's search solves. ";
  if (opt.bracket == "fixed")
    os << "Bracket: [0, alpha_max], neither end probed. ";
  else
    os << "Bracket by doubling, which needs nothing from tsobs: alpha = 1 (per second, the models' time unit), then "
          "doubled while feasible (up to alpha_max) or halved while not, until one feasible and one infeasible alpha "
          "are known. ";
  os << "Then midpoints until (alpha_hi - alpha_lo) <= " << sci(opt.rel_tol)
     << " alpha_hi, the width at which a tsobs row counts. **Decision rule** at each step: alpha is feasible when the "
        "solver ended optimal or not_optimal (stopped short of its accuracy) with a point whose margin variable "
        "t = c'x is <= 0 (its rule blocks then hold with margin eps, up to the solver's primal accuracy); otherwise "
        "infeasible — clearly when it reports optimal with t > 0, unclearly (counted in the column `unclear`, listed "
        "in the notes and in " << opt.name << "-steps.csv) when it stopped short with t > 0 or gave no point. The "
        "reference's alpha is its final alpha_lo, the largest alpha decided feasible; its design there is recovered "
        "from its x, made a gains file and certified by verify like every other row (the verdict column). **Time** "
        "= everything in its child process: the model file, every step's build of the fixed-alpha problem + .dat-s "
        "write (`export`, in the child's process: no tsobs process start-up per step) + solver process (`solver`: "
        "start-up, file read, solve, solution write) + output parse, and the final recovery and verify. The sums of "
        "`export` and `solver` over the steps are shown beside it; the end to end includes both. The references' "
        "upper end alpha_hi is their own (not certified).\n\n"
     << "Each measurement is a fresh child process (tsobs_bench --child); " << opt.repeats << " repeats ("
     << opt.short_repeats << " when the first took under " << g(opt.short_below_s, 3)
     << " s, 1 when over " << g(opt.single_above_s, 3) << " s or at the time limit), interleaved across solvers; the "
     << "median end to end is reported. Per-run limit " << g(opt.time_limit_s, 4)
     << " s (a whole alpha search or a whole bisection).\n\n"
     << "**Counting rule.** A row counts when tsobs's certified interval has relative width (upper - lower)/upper <= "
        "1e-5. The reference's time is its time to stop, whatever status and accuracy it reached; its alpha's "
        "distance from tsobs's interval is reported beside it (relative to the upper end; 0 inside, < 0 below). The "
        "speed-up is against the fastest reference that ended with an alpha (a reference that stopped with no "
        "feasible step does not count as the fastest).\n\n";

  os << "## Target (measured, not asserted)\n\n"
     << "max-alpha on the FJRM rows end to end at least " << g(kTargetSpeedup, 2)
     << "x faster than the fastest reference's bisection, same alpha to 1e-5.\n\n"
     << "| row | tsobs (barrier) | interval width | counts | fastest reference | its time | its alpha's distance | "
        "speed-up | met |\n|---|---|---|---|---|---|---|---|---|\n";
  int met = 0, fjrm_rows = 0;
  for (const auto& row : rows) {
    const SolverRecord* bar = find(row, "barrier");
    const SolverRecord* ref = fastest_reference(row);
    const Interval iv = tsobs_interval(row);
    const double sp = bar && ref ? total_time(*ref) / total_time(*bar) : kNaN;
    const double d = ref ? distance(ref->objective(), iv) : kNaN;
    const bool ok = counts(row) && std::isfinite(sp) && sp >= kTargetSpeedup;
    if (row.is_fjrm()) {
      ++fjrm_rows;
      met += ok ? 1 : 0;
    }
    // A reference stopped by the time limit did not finish: its time, and so the speed-up, is a
    // lower bound.
    const bool limited = ref && is_time_limit(ref->status());
    os << "| " << row.label() << " | " << (bar ? secs(total_time(*bar)) + " s" : "") << " | " << sci(iv.width)
       << " | " << (counts(row) ? "yes" : "**no**") << " | " << (ref ? ref->solver : "none")
       << (limited ? " (stopped by the time limit)" : "") << " | "
       << (ref ? (limited ? ">= " : "") + secs(total_time(*ref)) + " s" : "") << " | " << sci(d) << " | "
       << (std::isfinite(sp) ? (limited ? ">= " : "") + g(sp, 3) + "x" : "")
       << " | " << (row.is_fjrm() ? (ok ? "yes" : "**no**") : "(not a target row)") << " |\n";
  }
  os << "\nFJRM rows meeting the target: " << met << " of " << fjrm_rows << ".\n\n";

  os << "## Results\n\nTimes in seconds (median), RSS in MB. `steps` = solves of the margin problem (for a bisection: "
        "bracket + bisection steps). `alpha` = the alpha of the design (tsobs: the verified end of the search; a "
        "reference: its final alpha_lo). `bracket` = the solver's final [feasible, infeasible] alphas; `width` its "
        "relative width. `distance` = the alpha's distance from tsobs's certified interval. `x barrier` = the "
        "solver's end to end over the barrier's.\n\n"
     << "| row | vars | solver | status | verdict | steps | unclear | end to end | solver | export | alpha | bracket | "
        "width | distance | x barrier | peak RSS |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& row : rows) {
    const Interval iv = tsobs_interval(row);
    const SolverRecord* bar = find(row, "barrier");
    for (const auto& s : row.solvers) {
      auto md = [&](const char* k) { auto it = s.med.find(k); return it == s.med.end() ? kNaN : it->second; };
      if (s.skipped) {
        os << "| " << row.label() << " | " << row.vars << " | " << s.solver << " | skipped: " << s.skip_reason
           << " | | | | | | | | | | | | |\n";
        continue;
      }
      const nlohmann::json& r = s.rep;
      const bool bis = r.contains("bracket_steps");
      os << "| " << row.label() << " | " << row.vars << " | " << s.solver << " | " << status_cell(s) << " | "
         << jstr(r, "verdict") << " | " << steps_cell(s) << " | "
         << (r.contains("unclear_steps") ? std::to_string(r.value("unclear_steps", 0)) : "") << " | "
         << secs(md("t_total")) << " | " << secs(md("t_solve")) << " | "
         << (bis && s.reference ? secs(md("t_build") + md("t_export")) : "") << " | " << g(s.objective(), 10) << " | "
         << (s.solver == "barrier" || s.solver == "cli"
                 ? "[" + g(jnum(r, "interval_lower"), 10) + ", " + g(jnum(r, "interval_upper"), 10) + "]"
                 : bracket_text(r))
         << " | " << sci(s.solver == "barrier" || s.solver == "cli" ? jnum(r, "interval_rel_width") : bracket_width(r))
         << " | " << sci(distance(s.objective(), iv)) << " | "
         << (bar ? g(md("t_total") / total_time(*bar), 3) : "") << " | " << g(s.max_rss_mb, 4) << " |\n";
    }
  }
  os << "\nFor `barrier` and `cli` the bracket column is the certified interval [lower, upper] (verify proved both "
        "ends); for the bisections it is the solver's own final bracket. The `solver` column is, for tsobs, the alpha "
        "search (all its solves), for a reference the sum of its solver processes over the steps. Every step (alpha, "
        "status, t, decision, time) is in "
     << opt.name << "-steps.csv.\n\n";
  if (fs::exists(fs::path(opt.out_dir) / "max-alpha-notes.md"))
    os << "What the numbers say (the target, the causes, what was not run): max-alpha-notes.md, written by hand.\n\n";
  os << "## Notes (generated)\n\n";
  bool any = false;
  for (const auto& n2 : run_notes) {
    os << "- " << n2 << "\n";
    any = true;
  }
  for (const auto& row : rows)
    for (const auto& n2 : row.notes) {
      os << "- " << row.label() << ": " << n2 << "\n";
      any = true;
    }
  if (!any) os << "- none\n";
  write_atomic((fs::path(opt.out_dir) / (opt.name + ".md")).string(), os.str());
}

void write_all(const AlphaOptions& opt, const Machine& m, const std::vector<AlphaRow>& rows,
               const std::vector<std::string>& run_notes, double elapsed_s) {
  write_csv(opt, rows);
  write_steps_csv(opt, rows);
  write_md(opt, m, rows, run_notes, elapsed_s);
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : rows) j.push_back(row_to_json(r));
  write_atomic((fs::path(opt.out_dir) / (opt.name + "-rows.json")).string(), j.dump(1) + "\n");
}

std::string fmt_s(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 10 ? "%.3g s" : "%.0f s", s);
  return buf;
}

}  // namespace

int alpha_main(int argc, char** argv) {
  AlphaOptions opt;
  std::string premise_sets = join(opt.premise_sets), sensors = join(opt.sensors), conditions = join(opt.conditions);
  std::string rules = "16,64,256,1024", configs = join(opt.configs), references = join(opt.references);
  CLI::App app{"tsobs_bench max-alpha: max-alpha rows, tsobs's alpha search against SDPA/CSDP/DSDP bisection "
               "(docs/design.md §8)"};
  app.add_flag("--quick", opt.quick,
               "Under a few minutes: FJRM paper16 encoder (nominal, dmvt) and synthetic r = 16, 1 repeat, 120 s limit");
  app.add_option("--premise-sets", premise_sets, "FJRM premise sets: z2,paper16");
  app.add_option("--sensors", sensors, "FJRM sensors: encoder (y = (x1, x4)), twist (twist coordinates, y = x4)");
  app.add_option("--conditions", conditions, "FJRM conditions: nominal,dmvt (the synthetic rows are nominal)");
  auto* ru = app.add_option("--rules", rules, "Synthetic rule counts (powers of two in [2, 4096])");
  bool no_fjrm = false, no_synth = false, resume = false;
  app.add_flag("--no-fjrm", no_fjrm, "Skip the FJRM rows");
  app.add_flag("--no-synthetic", no_synth, "Skip the synthetic rows");
  auto* co = app.add_option("--configs", configs,
                            "tsobs configurations: barrier (the pipeline's alpha search, the default backend), cli "
                            "(tsobs design as a process), barrier-bisect (the barrier on the references' bisection), "
                            "barrier-1t, ipopt (the bilinear problem directly)");
  app.add_option("--references", references, "Reference solvers: sdpa,dsdp,csdp (empty: none)");
  app.add_option("--bracket", opt.bracket, "Bisection bracket: doubling (from alpha = 1) | fixed ([0, alpha_max])")
      ->check(CLI::IsMember({"doubling", "fixed"}));
  app.add_option("--alpha-max", opt.alpha_max, "Upper bound of alpha (tsobs and the fixed bracket)")
      ->check(CLI::PositiveNumber);
  app.add_option("--alpha-tol", opt.rel_tol, "Relative width at which the bisections stop")->check(CLI::Range(1e-12, 0.5));
  auto* rp = app.add_option("--repeats", opt.repeats, "Repeats per measurement (median reported)")->check(CLI::PositiveNumber);
  auto* sr = app.add_option("--short-repeats", opt.short_repeats, "Repeats of a run under --short-below")
                 ->check(CLI::PositiveNumber);
  app.add_option("--short-below", opt.short_below_s, "End-to-end time below which a run is short [s]")
      ->check(CLI::PositiveNumber);
  app.add_option("--single-above", opt.single_above_s, "Do not repeat a run whose first repeat took longer [s]")
      ->check(CLI::PositiveNumber);
  auto* tl = app.add_option("--time-limit", opt.time_limit_s, "Per-run limit: a whole alpha search or bisection [s]")
                 ->check(CLI::PositiveNumber);
  app.add_option("--csdp-max-rules", opt.csdp_max_rules, "Run CSDP only up to this r (dense Schur matrix)");
  app.add_option("--seed", opt.seed, "Seed of the synthetic family");
  app.add_option("--synthetic-bound-w", opt.synthetic_bound_w, "||W_i|| <= K on the synthetic rows (<= 0: none)");
  app.add_option("--synthetic-bound-p", opt.synthetic_bound_p, "P <= K I on the synthetic rows (<= 0: none)");
  auto* od = app.add_option("--out", opt.out_dir, "Output directory (default benchmarks/results, quick: results/quick)");
  app.add_option("--name", opt.name, "Base name of the output files (default max-alpha)");
  app.add_flag("--resume", resume, "Reuse the rows of OUT/NAME-rows.json measured with the same problem; measure the rest");
  CLI11_PARSE(app, argc, argv);
  (void)co;

  for (int i = 0; i < argc; ++i) opt.command_line += (i ? " " : "tsobs_bench ") + std::string(argv[i]);
  opt.premise_sets = split_list(premise_sets);
  opt.sensors = split_list(sensors);
  opt.conditions = split_list(conditions);
  opt.configs = split_list(configs);
  opt.references = split_list(references);
  opt.fjrm = !no_fjrm;
  opt.synthetic = !no_synth;
  for (const auto& p : opt.premise_sets)
    if (p != "z2" && p != "paper16") {
      std::cerr << "--premise-sets: unknown premise set '" << p << "' (expected z2, paper16)\n";
      return 2;
    }
  for (const auto& p : opt.sensors)
    if (p != "encoder" && p != "twist") {
      std::cerr << "--sensors: unknown sensor set '" << p << "' (expected encoder, twist)\n";
      return 2;
    }
  for (const auto& p : opt.conditions)
    if (p != "nominal" && p != "dmvt") {
      std::cerr << "--conditions: unknown condition '" << p << "' (expected nominal, dmvt)\n";
      return 2;
    }
  for (const auto& c : opt.configs)
    if (c != "barrier" && c != "cli" && c != "barrier-bisect" && c != "barrier-1t" && c != "ipopt") {
      std::cerr << "--configs: unknown configuration '" << c << "' (expected barrier, cli, barrier-bisect, barrier-1t, ipopt)\n";
      return 2;
    }
  for (const auto& r : opt.references)
    if (!is_reference(r)) {
      std::cerr << "--references: unknown reference solver '" << r << "' (expected sdpa, dsdp, csdp)\n";
      return 2;
    }
  if (opt.quick) {
    if (ru->count() == 0) rules = "16";
    if (rp->count() == 0) opt.repeats = 1;
    if (sr->count() == 0) opt.short_repeats = 1;
    if (tl->count() == 0) opt.time_limit_s = 120.0;
    opt.premise_sets = {"paper16"};
    opt.sensors = {"encoder"};
    if (od->count() == 0) opt.out_dir = std::string(TSOBS_BENCH_RESULTS_DIR) + "/quick";
  }
  opt.rules.clear();
  for (const auto& r : split_list(rules)) {
    char* end = nullptr;
    const long v = std::strtol(r.c_str(), &end, 10);
    if (end == r.c_str() || *end != '\0' || v < 2 || v > 4096 || (v & (v - 1)) != 0) {
      std::cerr << "--rules: expected powers of two in [2, 4096], got '" << r << "'\n";
      return 2;
    }
    opt.rules.push_back(static_cast<int>(v));
  }
  if (opt.out_dir.empty()) opt.out_dir = TSOBS_BENCH_RESULTS_DIR;
  fs::create_directories(opt.out_dir);
  std::string tmpl = (fs::temp_directory_path() / "tsobs-bench-alpha-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::cerr << "cannot create a work directory\n";
    return 1;
  }
  const fs::path work = tmpl;
  fs::create_directories(work / "models");

  // The plan.
  std::vector<AlphaRow> plan;
  if (opt.fjrm)
    for (const auto& ps : opt.premise_sets)
      for (const auto& se : opt.sensors)
        for (const auto& c : opt.conditions) {
          AlphaRow r;
          r.family = "fjrm-" + ps;
          r.sensors = se;
          r.condition = c;
          r.premises = ps == "z2" ? 1 : 4;
          r.rules = 1 << r.premises;
          plan.push_back(r);
        }
  if (opt.synthetic)
    for (int rr : opt.rules) {
      AlphaRow r;
      r.family = "synthetic";
      r.sensors = "C (2 rows)";
      r.condition = "nominal";
      r.rules = rr;
      r.premises = 0;
      while ((1 << r.premises) < rr) ++r.premises;
      r.bound_p = opt.synthetic_bound_p;
      r.bound_w = opt.synthetic_bound_w;
      r.seed = opt.seed;
      plan.push_back(r);
    }

  Machine machine = read_machine(TSOBS_SOURCE_DIR);
  const std::string session = session_label(machine);
  const auto t_start = Clock::now();
  std::vector<std::string> run_notes;
  std::vector<AlphaRow> previous;
  const std::string rows_json = (fs::path(opt.out_dir) / (opt.name + "-rows.json")).string();
  if (resume && fs::exists(rows_json)) {
    std::ifstream in(rows_json);
    for (const auto& j : nlohmann::json::parse(in)) previous.push_back(row_from_json(j));
    std::cerr << "tsobs_bench max-alpha: --resume: " << previous.size() << " row(s) in " << rows_json << "\n";
  }
  std::vector<std::string> all = opt.configs;
  all.insert(all.end(), opt.references.begin(), opt.references.end());
  std::cerr << "tsobs_bench max-alpha: " << plan.size() << " rows, solvers " << join(all, " ") << ", bracket "
            << opt.bracket << ", per-run limit " << opt.time_limit_s << " s; results in " << opt.out_dir << "/"
            << opt.name << ".md\n";

  std::map<std::string, std::string> dropped;  // solver -> why it is not run on larger synthetic rows
  std::vector<AlphaRow> rows;
  for (std::size_t ri = 0; ri < plan.size(); ++ri) {
    AlphaRow row = plan[ri];
    row.session = session;
    const AlphaRow* old = nullptr;
    for (const auto& p : previous)
      if (p.family == row.family && p.sensors == row.sensors && p.condition == row.condition && p.rules == row.rules &&
          p.bound_p == row.bound_p && p.bound_w == row.bound_w && p.seed == row.seed)
        old = &p;
    if (old) {
      row = *old;
      analyse(row);
      rows.push_back(row);
      std::cerr << "row " << ri + 1 << "/" << plan.size() << " reused: " << row.label() << "\n";
      continue;
    }
    const nlohmann::json mj = row.family == "synthetic" ? synthetic_model_json(row.premises, opt.seed)
                              : row.sensors == "twist"  ? fjrm_twist_model_json(row.family.substr(5))
                                                        : fjrm_model_json(row.family.substr(5));
    row.model_path = (work / "models" / (row.label() + ".json")).string();
    for (char& ch : row.model_path)
      if (ch == ' ' || ch == '=') ch = '-';
    std::ofstream(row.model_path) << mj.dump() << "\n";
    for (const auto& s : all) {
      SolverRecord rec;
      rec.solver = s;
      rec.reference = is_reference(s);
      if (s == "csdp" && row.rules > opt.csdp_max_rules) {
        rec.skipped = true;
        rec.skip_reason = "r > --csdp-max-rules " + std::to_string(opt.csdp_max_rules) + " (dense Schur matrix)";
      } else if (row.family == "synthetic" && dropped.count(s)) {
        rec.skipped = true;
        rec.skip_reason = dropped[s];
      }
      row.solvers.push_back(rec);
    }
    auto make_task = [&](const std::string& solver) {
      ChildTask t;
      t.model_path = row.model_path;
      t.solver = solver;
      t.time_limit_s = opt.time_limit_s;
      t.workdir = work.string();
      t.result_path = (work / "result.json").string();
      t.bound_p = row.bound_p;
      t.bound_w = row.bound_w;
      t.condition = row.condition;
      t.objective = "max-alpha";
      t.alpha_max = opt.alpha_max;
      t.alpha_rel_tol = opt.rel_tol;
      t.alpha_bracket = opt.bracket;
      return t;
    };
    const auto t_row = Clock::now();
    const double busy0 = machine_busy_s(), own0 = own_cpu_s();
    const int passes = std::max(opt.repeats, opt.short_repeats);
    for (int k = 0; k < passes; ++k)
      for (auto& rec : row.solvers) {
        if (rec.skipped) continue;
        if (!rec.runs.empty()) {
          const double first = rec.runs.front().result.value("t_total", 0.0);
          if (k >= opt.repeats && !(first < opt.short_below_s)) continue;
          if (is_time_limit(rec.runs.back().result.value("status", "")) || first > opt.single_above_s) continue;
        }
        ChildOutcome o = run_in_child(make_task(rec.solver), opt.time_limit_s * 1.5 + 120.0);
        std::cerr << "  [" << ri + 1 << "/" << plan.size() << " " << row.label() << "] " << rec.solver << " #" << k + 1
                  << ": " << o.result.value("status", "?") << ", " << fmt_s(o.result.value("t_total", 0.0));
        if (o.result.contains("solves")) std::cerr << ", " << o.result.value("solves", 0) << " solves";
        if (o.result.contains("objective") && o.result["objective"].is_number())
          std::cerr << ", alpha " << fmt(o.result["objective"].get<double>(), 10);
        std::cerr << " (elapsed " << fmt_s(since(t_start)) << ")\n";
        rec.runs.push_back(std::move(o));
      }
    const double wall = since(t_row);
    const double other = (machine_busy_s() - busy0) - (own_cpu_s() - own0);
    if (std::isfinite(other) && wall > 0.0) row.other_cores = std::max(0.0, other / wall);
    analyse(row);
    for (auto& rec : row.solvers)
      if (row.family == "synthetic" && !rec.skipped && !rec.runs.empty() && is_time_limit(rec.status()) &&
          !dropped.count(rec.solver))
        dropped[rec.solver] = "time limit reached at r = " + std::to_string(row.rules);
    rows.push_back(row);
    std::cerr << "row " << ri + 1 << "/" << plan.size() << " done: " << row.label() << "; elapsed "
              << fmt_s(since(t_start)) << "\n";
    for (const auto& n : row.notes) std::cerr << "    note: " << n << "\n";
    write_all(opt, machine, rows, run_notes, since(t_start));
  }
  machine.load_end = read_machine(TSOBS_SOURCE_DIR).load_start;
  write_all(opt, machine, rows, run_notes, since(t_start));
  std::error_code ec;
  fs::remove_all(work, ec);
  std::cerr << "tsobs_bench max-alpha: done in " << fmt_s(since(t_start)) << "; see " << opt.out_dir << "/" << opt.name
            << ".md\n";
  return 0;
}

}  // namespace tsobs::bench
