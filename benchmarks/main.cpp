// tsobs_bench: solve time against rule count (docs/design.md §8).
//
//   tsobs_bench [--quick] [--max-rules R] [--repeats K] [--backends ipopt,barrier,...]
//               [--references sdpa,dsdp,csdp] [--out DIR] [--time-limit S] [--row-limit S] ...
//
// Size grid: the FJRM rows (r = 2 and 16, the plant the toolkit is for) and the synthetic family at
// r = 2, 4, …, max-rules, powers of two because r = 2^P for P independent premises; the slope is
// fitted over r ∈ [64, 4096], where fixed costs (process start, file parsing) no longer dominate.
// Every measurement runs in a fresh child process (measure.hpp, spawn.hpp); repeats are
// interleaved across solvers so that a change of machine load hits them alike.
//
// Not a test: it is not registered with ctest, and it reports the targets, it does not assert them.

#include "alpha.hpp"
#include "bench.hpp"
#include "families.hpp"
#include "measure.hpp"
#include "spawn.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#ifndef TSOBS_BENCH_RESULTS_DIR
#define TSOBS_BENCH_RESULTS_DIR "benchmarks/results"
#endif
#ifndef TSOBS_SOURCE_DIR
#define TSOBS_SOURCE_DIR "."
#endif

namespace tsobs::bench {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string fmt_s(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 10 ? "%.3g s" : "%.0f s", s);
  return buf;
}

/// Fills the medians and the representative run of a record from its runs.
void summarise(SolverRecord& rec) {
  if (rec.runs.empty()) return;
  std::vector<std::size_t> order(rec.runs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto total = [&](std::size_t i) { return rec.runs[i].result.value("t_total", 0.0); };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return total(a) < total(b); });
  rec.rep = rec.runs[order[(order.size() - 1) / 2]].result;
  rec.med.clear();
  for (const char* key : {"t_model", "t_detectability", "t_build", "t_export", "t_solve", "t_parse", "t_factor",
                          "t_recover", "t_gains", "t_certify", "t_write", "t_total", "t_beta", "t_robustness"}) {
    std::vector<double> v;
    for (const auto& r : rec.runs)
      if (r.result.contains(key) && r.result[key].is_number()) v.push_back(r.result[key].get<double>());
    if (!v.empty()) rec.med[key] = median(v);
  }
  std::vector<double> cpu;
  rec.max_rss_mb = 0.0;
  for (const auto& r : rec.runs) {
    rec.max_rss_mb = std::max(rec.max_rss_mb, r.max_rss_mb);
    cpu.push_back(r.cpu_s);
    if (r.result.value("status", "") != rec.rep.value("status", "")) rec.statuses_varied = true;
  }
  rec.cpu_s = median(cpu);
}

/// An objective in the units of the row's interval: beta = 1/sqrt(gamma) for max-beta (the
/// objective column is gamma), else the objective itself.
double in_interval_units(double objective, const std::string& units) {
  if (units == "beta") return objective > 0.0 ? 1.0 / std::sqrt(objective) : kNaN;
  return objective;
}

/// Reference agreement, the row's certified interval and which solvers count (docs/design.md §8).
/// A row counts by tsobs's certified interval when it is at most kCountWidth wide (relative): a
/// tsobs run counts when its own interval is that narrow, and a reference's time counts whatever
/// status it stopped with, provided it stopped with an objective (one with none is not a time a
/// user could have used); its distance from the interval is reported beside it. Where no tsobs run
/// has such an interval (ipopt and nlopt give no dual point), the older rule: a row counts only
/// where at least one reference reports optimal, the solver matches it to kAgreeTol and the
/// references that report optimal agree.
void compare(Row& row) {
  std::vector<const SolverRecord*> refs;
  for (const auto& s : row.solvers)
    if (s.reference && !s.skipped && s.optimal() && std::isfinite(s.objective())) refs.push_back(&s);
  row.has_reference_optimum = !refs.empty();
  row.refs_agree = true;
  for (std::size_t a = 0; a < refs.size(); ++a)
    for (std::size_t b = a + 1; b < refs.size(); ++b) {
      const double d = rel_diff(refs[a]->objective(), refs[b]->objective());
      if (!(d <= kAgreeTol)) {
        row.refs_agree = false;
        char buf[256];
        std::snprintf(buf, sizeof buf, "references disagree: %s %.10g vs %s %.10g (relative difference %.2e > %.0e)",
                      refs[a]->solver.c_str(), refs[a]->objective(), refs[b]->solver.c_str(), refs[b]->objective(), d,
                      kAgreeTol);
        row.notes.push_back(buf);
      }
    }
  // The row's interval: the narrowest certified interval of a verified tsobs run.
  row.interval_lower = row.interval_upper = row.interval_width = kNaN;
  row.interval_units.clear();
  row.interval_from.clear();
  for (const auto& s : row.solvers) {
    if (s.reference || s.skipped || jstr(s.rep, "verdict") != "verified") continue;
    const double lo = jnum(s.rep, "interval_lower"), hi = jnum(s.rep, "interval_upper");
    const double w = jnum(s.rep, "interval_rel_width");
    if (!std::isfinite(lo) || !std::isfinite(hi) || !std::isfinite(w)) continue;
    if (!(w < row.interval_width) && std::isfinite(row.interval_width)) continue;
    row.interval_lower = lo;
    row.interval_upper = hi;
    row.interval_width = w;
    row.interval_units = jstr(s.rep, "interval_units");
    row.interval_from = s.solver;
  }
  for (auto& s : row.solvers) {
    s.rel_to_ref.clear();
    s.counts = false;
    s.count_rule.clear();
    s.interval_distance = kNaN;
    if (s.skipped) continue;
    s.interval_distance = interval_distance(in_interval_units(s.objective(), row.interval_units), row.interval_lower,
                                            row.interval_upper);
    bool matched = false;
    for (const SolverRecord* r : refs) {
      if (r == &s) continue;
      const double d = rel_diff(s.objective(), r->objective());
      s.rel_to_ref[r->solver] = d;
      if (d <= kAgreeTol) matched = true;
    }
    const double own_width = jnum(s.rep, "interval_rel_width");
    if (!s.reference && std::isfinite(own_width)) {
      s.count_rule = "interval";
      s.counts = jstr(s.rep, "verdict") == "verified" && own_width <= kCountWidth;
    } else if (s.reference && row.counts_by_interval()) {
      s.count_rule = "interval";
      s.counts = std::isfinite(s.objective());
    } else {
      s.count_rule = "reference";
      if (s.reference) s.counts = s.optimal() && row.refs_agree && (refs.size() == 1 || matched);
      else s.counts = row.has_reference_optimum && row.refs_agree && matched;
    }
    // Finished without claiming optimality, but with an objective: say how far it is.
    if (s.reference && !s.optimal() && std::isfinite(s.objective()) && !refs.empty()) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s finished with status %s at objective %.10g (relative difference %.2e to %s)",
                    s.solver.c_str(), s.status().c_str(), s.objective(), rel_diff(s.objective(), refs[0]->objective()),
                    refs[0]->solver.c_str());
      row.notes.push_back(buf);
    }
  }
  if (row.counts_by_interval()) {
    char buf[240];
    std::snprintf(buf, sizeof buf, "counts by the certified interval of %s: %s in [%.10g, %.10g], relative width %.2e",
                  row.interval_from.c_str(), row.interval_units.c_str(), row.interval_lower, row.interval_upper,
                  row.interval_width);
    row.notes.push_back(buf);
  } else if (!row.has_reference_optimum) {
    row.notes.push_back(std::isfinite(row.interval_width)
                            ? "no reference reported optimal and tsobs's certified interval is wider than 1e-5: the row "
                              "does not count"
                            : "no reference reported optimal and no certified interval: the row does not count");
  }
}

/// Medians, notes, reference comparison of a measured (or reloaded) row; records in `dropped` the
/// solvers that hit their time limit on the synthetic axis (they are not run at larger r).
void finalize_row(Row& row, std::map<std::string, std::string>& dropped) {
  row.notes.clear();
  for (auto& rec : row.solvers) {
    summarise(rec);
    // The row's size is the full problem's (barrier-reduced reports the reduced one it solved).
    if (!rec.skipped && rec.rep.contains("vars") && rec.solver != "barrier-reduced") {
      row.vars = rec.rep.value("vars", 0);
      row.blocks = rec.rep.value("blocks", 0);
    }
    if (rec.statuses_varied) row.notes.push_back(rec.solver + ": the status differed between repeats");
    if (!rec.skipped && (rec.status() == "error" || rec.status() == "crashed" || rec.status() == "killed"))
      row.notes.push_back(rec.solver + ": " + rec.rep.value("message", ""));
    if (row.synthetic() && !rec.skipped && is_time_limit(rec.status()) && !dropped.count(rec.solver))
      dropped[rec.solver] = "time limit reached at r = " + std::to_string(row.rules);
  }
  compare(row);
}

nlohmann::json row_to_json(const Row& row) {
  nlohmann::json j = {{"family", row.family},   {"rules", row.rules},     {"premises", row.premises},
                      {"bound_p", row.bound_p}, {"bound_w", row.bound_w}, {"seed", row.seed},
                      {"baseline_rss_mb", row.baseline_rss_mb}, {"pass_time_s", row.pass_time_s},
                      {"session", row.session}, {"other_cores", row.other_cores}};
  j["solvers"] = solvers_to_json(row.solvers);
  return j;
}

Row row_from_json(const nlohmann::json& j) {
  Row row;
  row.family = j.at("family").get<std::string>();
  row.rules = j.at("rules").get<int>();
  row.premises = j.at("premises").get<int>();
  row.bound_p = j.at("bound_p").get<double>();
  row.bound_w = j.at("bound_w").get<double>();
  row.seed = j.at("seed").get<std::uint64_t>();
  row.baseline_rss_mb = j.at("baseline_rss_mb").get<double>();
  row.pass_time_s = j.at("pass_time_s").get<double>();
  row.session = j.at("session").get<std::string>();
  row.other_cores = j.value("other_cores", -1.0);  // absent in rows of older runs
  row.solvers = solvers_from_json(j.at("solvers"));
  return row;
}

void write_rows_json(const std::string& path, const std::vector<Row>& rows) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : rows) j.push_back(row_to_json(r));
  const std::string tmp = path + ".tmp";
  std::ofstream(tmp) << j.dump(1) << "\n";
  std::filesystem::rename(tmp, path);
}

struct RowPlan {
  std::string family;
  int premises = 0;  // synthetic
};

}  // namespace

int bench_main(int argc, char** argv) {
  Options opt;
  std::string backends = "ipopt,nlopt,barrier,barrier-1t,cli", references = "sdpa,dsdp,csdp";
  CLI::App app{"tsobs_bench: solve time against rule count (docs/design.md §8)"};
  app.add_flag("--quick", opt.quick, "Under a minute: FJRM rows and synthetic r <= 64, 1 repeat, short limits");
  auto* mr = app.add_option("--max-rules", opt.max_rules, "Largest synthetic rule count (power of two, <= 16384)");
  app.add_option("--min-rules", opt.min_rules, "Smallest synthetic rule count (power of two; default 2)");
  auto* rp = app.add_option("--repeats", opt.repeats, "Repeats per measurement (median reported)")->check(CLI::PositiveNumber);
  app.add_option("--backends", backends,
                 "tsobs configurations: ipopt, nlopt, barrier (every core), barrier-1t (one thread), "
                 "barrier-reduced (the barrier on the W-eliminated problem; needs --free-gains), cli (the tsobs "
                 "program as a process with its defaults, the beta search included)");
  app.add_option("--references", references, "Reference solvers: sdpa,dsdp,csdp (empty: none)");
  app.add_option("--out", opt.out_dir, "Output directory (default benchmarks/results, quick: benchmarks/results/quick)");
  auto* tl = app.add_option("--time-limit", opt.time_limit_s, "Per-solve wall-clock limit [s]")->check(CLI::PositiveNumber);
  app.add_option("--row-limit", opt.row_limit_s,
                 "Stop growing r when the solvers still running took longer than this on the last row [s]")
      ->check(CLI::PositiveNumber);
  app.add_option("--single-above", opt.single_above_s, "Do not repeat a run whose first repeat took longer [s]")
      ->check(CLI::PositiveNumber);
  auto* sr = app.add_option("--short-repeats", opt.short_repeats,
                            "Repeats of a run whose first repeat took less than --short-below (median reported)")
                 ->check(CLI::PositiveNumber);
  app.add_option("--short-below", opt.short_below_s, "End-to-end time below which a run counts as short [s]")
      ->check(CLI::PositiveNumber);
  auto* il = app.add_option("--ipopt-max-rules", opt.ipopt_max_rules, "Run ipopt only up to this r (MUMPS runs out of memory at 1024, docs/design.md §4)");
  auto* nl = app.add_option("--nlopt-max-rules", opt.nlopt_max_rules, "Run nlopt only up to this r");
  app.add_option("--csdp-max-rules", opt.csdp_max_rules, "Run CSDP only up to this r (dense Schur complement)");
  app.add_option("--seed", opt.seed, "Seed of the synthetic family");
  app.add_option("--synthetic-bound-w", opt.synthetic_bound_w, "Gain bound ||W_i|| <= K of the synthetic rows (<= 0: none)");
  auto* bp = app.add_option("--synthetic-bound-p", opt.synthetic_bound_p,
                            "P <= K I of the synthetic rows (<= 0: none; default 1e4, 100 with --free-gains)");
  app.add_flag("--free-gains", opt.free_gains,
               "Synthetic rows without the gain bound (family synthetic-free: bound_w none, P <= --synthetic-bound-p I), "
               "where the full and the reduced formulation are the same problem");
  std::string rules_list;
  app.add_option("--rules", rules_list, "Only these synthetic rule counts, e.g. 16,64,256,1024");
  bool no_fjrm = false, no_synth = false;
  app.add_flag("--no-fjrm", no_fjrm, "Skip the FJRM rows");
  app.add_flag("--no-synthetic", no_synth, "Skip the synthetic rows");
  bool resume = false;
  app.add_flag("--resume", resume,
               "Reuse the rows in OUT/rows.json measured with the same family, r, bounds and seed; measure the rest");
  std::string write_models;
  app.add_option("--write-models", write_models, "Only write the rows' model files into this directory and exit");
  CLI11_PARSE(app, argc, argv);
  // Without the gain bound the optimum pushes cond(P) to the P bound: at 1e4 (and 1e3) every
  // reference ends "not optimal" on the full problem and the barrier stalls on the reduced one
  // (measured at r = 16); at 100 SDPA and barrier-reduced are optimal and agree to 6e-9.
  if (opt.free_gains && bp->count() == 0) opt.synthetic_bound_p = 100.0;
  opt.fjrm = !no_fjrm;
  opt.synthetic = !no_synth;
  opt.backends = split_list(backends);
  opt.references = split_list(references);
  for (const auto& b : opt.backends)
    if (b != "ipopt" && b != "nlopt" && b != "barrier" && b != "barrier-1t" && b != "barrier-reduced" && b != "cli") {
      std::cerr << "--backends: unknown backend '" << b
                << "' (expected ipopt, nlopt, barrier, barrier-1t, barrier-reduced, cli)\n";
      return 2;
    }
  for (const auto& r : split_list(rules_list)) {
    char* end = nullptr;
    const long v = std::strtol(r.c_str(), &end, 10);
    if (end == r.c_str() || *end != '\0' || v < 2 || v > 16384 || (v & (v - 1)) != 0) {
      std::cerr << "--rules: expected powers of two in [2, 16384], got '" << r << "'\n";
      return 2;
    }
    opt.rules_only.push_back(static_cast<int>(v));
  }
  for (const auto& r : opt.references)
    if (!is_reference(r)) {
      std::cerr << "--references: unknown reference solver '" << r << "' (expected sdpa, dsdp, csdp)\n";
      return 2;
    }
  if (opt.max_rules < 2 || opt.max_rules > 16384 || (opt.max_rules & (opt.max_rules - 1)) != 0) {
    std::cerr << "--max-rules: expected a power of two in [2, 16384], got " << opt.max_rules << "\n";
    return 2;
  }
  if (opt.min_rules < 2 || opt.min_rules > opt.max_rules || (opt.min_rules & (opt.min_rules - 1)) != 0) {
    std::cerr << "--min-rules: expected a power of two in [2, --max-rules], got " << opt.min_rules << "\n";
    return 2;
  }
  if (opt.quick) {
    // Quick: the shape of the curve in under a minute. ipopt and nlopt need tens of seconds on
    // the FJRM's 16 rules (ill-conditioned: P >= I and a gain bound active), so they get small r
    // and a short limit; the FJRM rows themselves stay (they are the plant).
    if (mr->count() == 0) opt.max_rules = 64;
    opt.max_rules = std::min(opt.max_rules, 64);
    if (rp->count() == 0) opt.repeats = 1;
    if (sr->count() == 0) opt.short_repeats = 1;
    if (tl->count() == 0) opt.time_limit_s = 10.0;
    if (il->count() == 0) opt.ipopt_max_rules = 8;
    if (nl->count() == 0) opt.nlopt_max_rules = 4;
  }
  if (opt.out_dir.empty()) opt.out_dir = std::string(TSOBS_BENCH_RESULTS_DIR) + (opt.quick ? "/quick" : "");
  for (int i = 0; i < argc; ++i) opt.command_line += (i ? " " : "") + std::string(i ? argv[i] : "tsobs_bench");

  namespace fs = std::filesystem;
  fs::create_directories(opt.out_dir);
  std::string tmpl = (fs::temp_directory_path() / "tsobs-bench-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::cerr << "cannot create a work directory\n";
    return 1;
  }
  const fs::path work = tmpl;
  fs::create_directories(work / "models");

  Machine machine = read_machine(TSOBS_SOURCE_DIR);
  const auto t_start = Clock::now();
  std::vector<std::string> run_notes;

  std::vector<RowPlan> plan;
  if (opt.fjrm) {
    plan.push_back({"fjrm-z2", 1});
    plan.push_back({"fjrm-paper16", 4});
  }
  if (opt.synthetic)
    for (int p = 1; (1 << p) <= opt.max_rules; ++p)
      if ((1 << p) >= opt.min_rules &&
          (opt.rules_only.empty() ||
           std::find(opt.rules_only.begin(), opt.rules_only.end(), 1 << p) != opt.rules_only.end()))
        plan.push_back({opt.free_gains ? "synthetic-free" : "synthetic", p});

  if (!write_models.empty()) {
    fs::create_directories(write_models);
    for (const RowPlan& pr : plan) {
      const bool syn = pr.family.rfind("synthetic", 0) == 0;
      const nlohmann::json mj = syn ? synthetic_model_json(pr.premises, opt.seed)
                                    : fjrm_model_json(pr.family == "fjrm-z2" ? "z2" : "paper16");
      const fs::path path = fs::path(write_models) / (pr.family + "-r" + std::to_string(1 << pr.premises) + ".json");
      std::ofstream(path) << mj.dump() << "\n";
      std::cerr << "wrote " << path.string() << "\n";
    }
    fs::remove_all(work);
    return 0;
  }

  std::vector<Row> rows;
  std::map<std::string, std::string> dropped;  // solver -> why it is no longer run (synthetic axis)
  std::vector<Row> previous;
  const std::string rows_json = opt.out_dir + "/rows.json";
  if (resume && fs::exists(rows_json)) {
    std::ifstream in(rows_json);
    for (const auto& j : nlohmann::json::parse(in)) previous.push_back(row_from_json(j));
    std::cerr << "tsobs_bench: --resume: " << previous.size() << " row(s) in " << rows_json << "\n";
  }
  const std::string session = session_label(machine);
  const std::vector<std::string> all_solvers = [&] {
    std::vector<std::string> v = opt.backends;
    v.insert(v.end(), opt.references.begin(), opt.references.end());
    return v;
  }();

  std::cerr << "tsobs_bench: " << plan.size() << " rows, " << opt.repeats << " repeat(s), solvers";
  for (const auto& s : all_solvers) std::cerr << " " << s;
  std::cerr << "; per-solve limit " << opt.time_limit_s << " s; results in " << opt.out_dir << "\n";

  bool stopped = false;
  for (std::size_t ri = 0; ri < plan.size() && !stopped; ++ri) {
    const RowPlan& pr = plan[ri];
    Row row;
    row.family = pr.family;
    row.premises = pr.premises;
    row.rules = 1 << pr.premises;
    const bool synthetic = row.synthetic();
    row.bound_p = synthetic ? opt.synthetic_bound_p : 1e4;
    row.bound_w = pr.family == "synthetic-free" ? 0.0 : synthetic ? opt.synthetic_bound_w : 1e4;  // 0: none
    row.seed = synthetic ? opt.seed : 0;
    row.session = session;
    const Row* old_row = nullptr;
    for (const Row& p : previous)
      if (p.family == row.family && p.rules == row.rules && p.bound_p == row.bound_p && p.bound_w == row.bound_w &&
          p.seed == row.seed)
        old_row = &p;
    if (old_row) {
      row = *old_row;
      finalize_row(row, dropped);
      rows.push_back(std::move(row));
      std::cerr << "row " << ri + 1 << "/" << plan.size() << " reused from " << rows_json << ": " << rows.back().label()
                << " (measured " << rows.back().session << ")\n";
      continue;
    }
    const nlohmann::json mj = synthetic ? synthetic_model_json(pr.premises, opt.seed)
                                        : fjrm_model_json(pr.family == "fjrm-z2" ? "z2" : "paper16");
    row.model_path = (work / "models" / (pr.family + "-r" + std::to_string(row.rules) + ".json")).string();
    std::ofstream(row.model_path) << mj.dump() << "\n";

    auto make_task = [&](const Row& rw, const std::string& solver) {
      ChildTask t;
      t.model_path = rw.model_path;
      t.solver = solver;
      t.time_limit_s = opt.time_limit_s;
      t.workdir = work.string();
      t.result_path = (work / "result.json").string();
      t.bound_p = rw.bound_p;
      t.bound_w = rw.bound_w;
      return t;
    };
    // Model-only child: the baseline of the RSS column (process + libraries + the model).
    {
      const ChildTask t = make_task(row, "none");
      row.baseline_rss_mb = run_in_child(t, opt.time_limit_s + 60).max_rss_mb;
    }

    for (const auto& s : all_solvers) {
      SolverRecord rec;
      rec.solver = s;
      rec.reference = is_reference(s);
      if (s == "ipopt" && row.rules > opt.ipopt_max_rules) {
        rec.skipped = true;
        rec.skip_reason = "r > --ipopt-max-rules " + std::to_string(opt.ipopt_max_rules);
      } else if (s == "nlopt" && row.rules > opt.nlopt_max_rules) {
        rec.skipped = true;
        rec.skip_reason = "r > --nlopt-max-rules " + std::to_string(opt.nlopt_max_rules);
      } else if (s == "csdp" && row.rules > opt.csdp_max_rules) {
        rec.skipped = true;
        rec.skip_reason = "r > " + std::to_string(opt.csdp_max_rules) +
                          " (CSDP forms the dense Schur matrix, over two minutes at r = 256: docs/design.md §4)";
      } else if (synthetic && dropped.count(s)) {
        rec.skipped = true;
        rec.skip_reason = dropped[s];
      }
      row.solvers.push_back(rec);
    }

    const auto t_row = Clock::now();
    const double busy0 = machine_busy_s(), own0 = own_cpu_s();
    // The passes beyond --repeats run only the short runs (--short-repeats, --short-below), still
    // interleaved with each other, so that a disturbance hits the solvers of the row alike.
    const int passes = std::max(opt.repeats, opt.short_repeats);
    auto is_short = [&](const SolverRecord& rec) {
      return !rec.runs.empty() && rec.runs.front().result.value("t_total", opt.short_below_s) < opt.short_below_s;
    };
    for (int k = 0; k < passes; ++k) {
      for (auto& rec : row.solvers) {
        if (rec.skipped) continue;
        if (k >= opt.repeats && !is_short(rec)) continue;
        // A time limit is not worth repeating (the median would be the limit again), nor is a run
        // longer than --single-above (budget: the repeats are for the noise of short runs).
        if (!rec.runs.empty() && is_time_limit(rec.runs.back().result.value("status", ""))) continue;
        if (!rec.runs.empty() && rec.runs.front().result.value("t_total", 0.0) > opt.single_above_s) continue;
        const ChildTask t = make_task(row, rec.solver);
        ChildOutcome o = run_in_child(t, opt.time_limit_s * 1.5 + 120.0);
        const std::string st = o.result.value("status", "?");
        std::cerr << "  [" << ri + 1 << "/" << plan.size() << " " << row.label() << "] " << rec.solver << " #" << k + 1
                  << ": " << st << ", " << fmt_s(o.result.value("t_total", 0.0)) << " end to end";
        if (o.result.contains("objective") && o.result["objective"].is_number())
          std::cerr << ", objective " << o.result["objective"].get<double>();
        std::cerr << " (elapsed " << fmt_s(since(t_start)) << ")\n";
        rec.runs.push_back(std::move(o));
      }
    }
    const double wall = since(t_row);
    row.pass_time_s = wall / opt.repeats;
    const double other = (machine_busy_s() - busy0) - (own_cpu_s() - own0);
    if (std::isfinite(other) && wall > 0.0) row.other_cores = std::max(0.0, other / wall);
    finalize_row(row, dropped);
    rows.push_back(std::move(row));
    const Row& done = rows.back();
    std::cerr << "row " << ri + 1 << "/" << plan.size() << " done: " << done.label() << ", " << done.vars
              << " variables, one pass " << fmt_s(done.pass_time_s) << "; elapsed " << fmt_s(since(t_start)) << "\n";
    for (const auto& n : done.notes) std::cerr << "    note: " << n << "\n";
    // The next row's cost is predicted by the solvers that will run on it: CSDP past
    // --csdp-max-rules, ipopt past --ipopt-max-rules etc. are not run there, so they do not stop it.
    double next_pass = 0.0;
    for (const auto& rec : done.solvers) {
      if (rec.skipped || rec.runs.empty() || dropped.count(rec.solver)) continue;
      const int next_r = 2 * done.rules;
      if ((rec.solver == "ipopt" && next_r > opt.ipopt_max_rules) || (rec.solver == "nlopt" && next_r > opt.nlopt_max_rules) ||
          (rec.solver == "csdp" && next_r > opt.csdp_max_rules))
        continue;
      next_pass += rec.med.count("t_total") ? rec.med.at("t_total") : 0.0;
    }
    if (synthetic && next_pass > opt.row_limit_s && ri + 1 < plan.size()) {
      std::string why = "stopped after " + done.label() + ": one pass of the solvers that would run on the next row took " +
                        fmt_s(next_pass) + " > --row-limit " + fmt_s(opt.row_limit_s);
      run_notes.push_back(why);
      std::cerr << why << "\n";
      stopped = true;
    }
    write_rows_json(rows_json, rows);
    write_reports(opt, machine, rows, run_notes, since(t_start), false);
  }
  machine = [&] {
    Machine m = machine;
    m.load_end = read_machine(TSOBS_SOURCE_DIR).load_start;
    return m;
  }();
  write_reports(opt, machine, rows, run_notes, since(t_start), true);
  std::error_code ec;
  fs::remove_all(work, ec);
  std::cerr << "tsobs_bench: done in " << fmt_s(since(t_start)) << "; see " << opt.out_dir << "/README.md\n";
  return 0;
}

}  // namespace tsobs::bench

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--child") return tsobs::bench::child_main(argc, argv);
  try {
    // `tsobs_bench max-alpha ...`: the max-alpha rows (alpha.hpp), their own options and files.
    if (argc > 1 && std::string(argv[1]) == "max-alpha") return tsobs::bench::alpha_main(argc - 1, argv + 1);
    return tsobs::bench::bench_main(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "tsobs_bench: " << e.what() << "\n";
    return 1;
  }
}
