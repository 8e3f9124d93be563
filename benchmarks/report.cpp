// Writers of the benchmark's results (bench.hpp): CSV, gnuplot PNGs, README.md, profile.md.

#include "bench.hpp"
#include "families.hpp"

#include "tsobs/model/format.hpp"

#include <sys/resource.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace tsobs::bench {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string run_command(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}


double med(const SolverRecord& s, const char* key) {
  auto it = s.med.find(key);
  return it == s.med.end() ? kNaN : it->second;
}

/// Least-squares slope of log t against log r, with the number of points used and the
/// iteration counts and fitted values at both ends.
struct Fit {
  double slope = kNaN;
  int points = 0;
  int r_lo = 0, r_hi = 0;
  double it_lo = kNaN, it_hi = kNaN;
  double v_lo = kNaN, v_hi = kNaN;
};
/// The quantity fitted against r: a median time (key), that time per iteration (runs that report
/// an iteration count only: it separates the cost of one Newton step from the growth of the
/// iteration count), or the peak memory above the row's baseline.
enum class FitOf { Time, TimePerIteration, Memory };
/// The range of r of the slope target (docs/design.md §8): the fit uses the synthetic rows in it.
constexpr int kFitLo = 64, kFitHi = 4096;
Fit fit_slope(const std::vector<Row>& rows, const std::string& solver, const char* key, FitOf of = FitOf::Time) {
  std::vector<double> x, y;
  Fit f;
  for (const Row& row : rows) {
    if (row.family != "synthetic" || row.rules < kFitLo || row.rules > kFitHi) continue;
    for (const SolverRecord& s : row.solvers) {
      if (s.solver != solver || s.skipped || !s.optimal()) continue;
      const double iterations = jnum(s.rep, "iterations");
      double t = of == FitOf::Memory ? s.max_rss_mb - row.baseline_rss_mb : med(s, key);
      if (of == FitOf::TimePerIteration) t /= iterations;
      if (!(t > 0) || !std::isfinite(t)) continue;
      x.push_back(std::log(row.rules));
      y.push_back(std::log(t));
      if (f.points == 0) {
        f.r_lo = row.rules;
        f.it_lo = iterations;
        f.v_lo = t;
      }
      f.r_hi = row.rules;
      f.it_hi = iterations;
      f.v_hi = t;
      ++f.points;
    }
  }
  if (f.points < 2) return f;
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) mx += x[i], my += y[i];
  mx /= x.size();
  my /= y.size();
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  f.slope = sxy / sxx;
  return f;
}

std::vector<std::string> solver_order(const Options& opt) {
  std::vector<std::string> v = opt.backends;
  v.insert(v.end(), opt.references.begin(), opt.references.end());
  return v;
}

const SolverRecord* find(const Row& row, const std::string& solver) {
  for (const auto& s : row.solvers)
    if (s.solver == solver) return &s;
  return nullptr;
}

/// The fastest (end to end) solver on a row that was run and satisfies `pick`, or null.
template <class Pick>
const SolverRecord* fastest(const Row& row, Pick pick) {
  const SolverRecord* best = nullptr;
  for (const auto& s : row.solvers)
    if (!s.skipped && pick(s) && (!best || med(s, "t_total") < med(*best, "t_total"))) best = &s;
  return best;
}

/// The fastest reference on a row (end to end) under the row's counting rule (main.cpp compare):
/// any that stopped with an objective when the row counts by tsobs's certified interval, else the
/// fastest that reported optimal; null when there is none.
const SolverRecord* fastest_reference(const Row& row) {
  if (row.counts_by_interval())
    return fastest(row, [](const SolverRecord& s) { return s.reference && s.counts; });
  return fastest(row, [](const SolverRecord& s) { return s.reference && s.optimal(); });
}

/// A distance from the interval: "inside", a signed number, or empty (no interval).
std::string distance_cell(double d) { return d == 0.0 ? std::string("inside") : sci(d); }

/// The reference's status with its distance from the row's interval, for the targets' sentences.
std::string reference_cell(const Row& row, const SolverRecord& r) {
  std::string out = r.status();
  if (row.counts_by_interval() && std::isfinite(r.interval_distance))
    out += ", " + (r.interval_distance == 0.0 ? std::string("inside the interval")
                                              : sci(r.interval_distance) + " from the interval");
  return out;
}

void write_csv(const Options& opt, const std::vector<Row>& rows) {
  std::ofstream os(opt.out_dir + "/results.csv");
  os << "family,rules,premises,vars,blocks,solver,kind,status,raw_status,verdict,iterations,objective,rel_sdpa,rel_dsdp,"
        "rel_csdp,counts,refs_agree,t_total_s,t_solve_s,t_model_s,t_build_s,t_export_s,t_recover_s,t_gains_s,"
        "t_certify_s,t_write_s,t_factor_s,t_parse_s,t_beta_s,t_robustness_s,peak_rss_mb,baseline_rss_mb,cpu_s,repeats,"
        "skip_reason,count_rule,interval_rel_width,distance_from_interval\n";
  os.precision(10);
  for (const Row& row : rows)
    for (const SolverRecord& s : row.solvers) {
      auto rel = [&](const char* r) {
        auto it = s.rel_to_ref.find(r);
        return it == s.rel_to_ref.end() ? std::string() : sci(it->second);
      };
      auto t = [&](const char* k) { return g(med(s, k), 6); };
      os << row.family << "," << row.rules << "," << row.premises << "," << row.vars << "," << row.blocks << ","
         << s.solver << "," << (s.reference ? "reference" : "tsobs") << "," << csv_field(s.status()) << ","
         << csv_field(jstr(s.rep, "raw_status")) << "," << csv_field(jstr(s.rep, "verdict")) << ","
         << g(jnum(s.rep, "iterations"), 8) << "," << g(s.objective(), 12) << "," << rel("sdpa") << ","
         << rel("dsdp") << "," << rel("csdp") << "," << (s.skipped ? "" : s.counts ? "yes" : "no") << ","
         << (row.refs_agree ? "yes" : "no") << "," << t("t_total") << "," << t("t_solve") << "," << t("t_model") << ","
         << t("t_build") << "," << t("t_export") << "," << t("t_recover") << "," << t("t_gains") << ","
         << t("t_certify") << "," << t("t_write") << "," << t("t_factor") << "," << t("t_parse") << ","
         << t("t_beta") << "," << t("t_robustness") << ","
         << (s.skipped ? "" : g(s.max_rss_mb, 5)) << "," << g(row.baseline_rss_mb, 5) << ","
         << (s.skipped ? "" : g(s.cpu_s, 5)) << "," << s.runs.size() << "," << csv_field(s.skip_reason) << ","
         << s.count_rule << "," << (s.skipped ? "" : sci(jnum(s.rep, "interval_rel_width"))) << ","
         << (s.skipped ? "" : sci(s.interval_distance)) << "\n";
    }
}

/// gnuplot data per solver and one script for both PNGs; returns a note when gnuplot failed.
std::string write_plots(const Options& opt, const std::vector<Row>& rows) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(opt.out_dir) / "plot";
  fs::create_directories(dir);
  std::vector<std::string> with_data;
  std::set<std::string> with_opt, with_other;  // solvers with a non-empty <solver>.dat / *-not-optimal.dat
  for (const auto& solver : solver_order(opt)) {
    // Two files: optimal runs (the curve and the slope) and runs that finished without claiming
    // optimality but with an objective (DSDP's "not optimal" is mostly its 1e-6 infeasibility test).
    std::ofstream os(dir / (solver + ".dat"));
    std::ofstream other(dir / (solver + "-not-optimal.dat"));
    os << "# synthetic family, optimal runs: rules  end_to_end_s  solve_s\n";
    other << "# synthetic family, finished with an objective but not optimal: rules  end_to_end_s  solve_s\n";
    int n = 0;
    for (const Row& row : rows) {
      if (row.family != "synthetic") continue;
      const SolverRecord* s = find(row, solver);
      if (!s || s->skipped) continue;
      const std::string st = s->status();
      const bool finished = std::isfinite(s->objective()) && st != "time_limit" && st != "killed" && st != "error" &&
                            st != "crashed";
      if (!s->optimal() && !finished) continue;
      (s->optimal() ? os : other) << row.rules << " " << g(med(*s, "t_total"), 6) << " " << g(med(*s, "t_solve"), 6) << "\n";
      (s->optimal() ? with_opt : with_other).insert(solver);
      ++n;
    }
    if (n > 0) with_data.push_back(solver);
  }
  if (with_data.empty()) return "no synthetic row has an optimal run yet: no plot";
  std::ofstream gp(dir / "plot.gp");
  gp << "# gnuplot script written by tsobs_bench: gnuplot plot.gp (in this directory)\n"
        "set terminal pngcairo size 960,640 font ',11'\n"
        "set termoption noenhanced\nset logscale xy\nset grid\nset key left top\nset format x '%g'\n"
        "set xlabel 'rules r'\n";
  for (int k = 0; k < 2; ++k) {
    const char* png = k == 0 ? "../time_vs_rules.png" : "../solve_vs_rules.png";
    const char* what = k == 0 ? "end to end (model in -> verified gains out)" : "solve only";
    gp << "set output '" << png << "'\nset ylabel 'time [s], " << what << "'\n"
       << "set title 'lipschitz max-beta, synthetic family n = 6, p_out = 2, median of " << opt.repeats
       << (opt.short_repeats > opt.repeats ? "-" + std::to_string(opt.short_repeats) : std::string())
       << " runs; filled = optimal, open = not optimal'\nplot ";
    for (std::size_t i = 0; i < with_data.size(); ++i) {
      const std::string col = std::to_string(k == 0 ? 2 : 3), lc = " lc " + std::to_string(i + 1);
      const bool opt_pts = with_opt.count(with_data[i]) > 0;
      if (opt_pts)
        gp << (i ? ", " : "") << "'" << with_data[i] << ".dat' using 1:" << col << " with linespoints lw 2 pt 7" << lc
           << " title '" << with_data[i] << "'";
      if (with_other.count(with_data[i]))
        gp << (i || opt_pts ? ", " : "") << "'" << with_data[i] << "-not-optimal.dat' using 1:" << col
           << " with points pt 6 ps 1.5" << lc << (opt_pts ? " notitle" : " title '" + with_data[i] + " (not optimal)'");
    }
    gp << "\n";
  }
  gp.close();
  const std::string cmd = "cd '" + dir.string() + "' && gnuplot plot.gp > gnuplot.log 2>&1";
  if (std::system(cmd.c_str()) != 0) return "gnuplot failed: see " + (dir / "gnuplot.log").string();
  return "";
}

std::string status_cell(const SolverRecord& s) {
  std::string st = s.status();
  if (s.statuses_varied) st += " (varied)";
  return st;
}

/// Whether this run measured every row that `pick` selects (not rows reused by --resume).
template <class Pick>
bool measured_by_this_run(const std::vector<Row>& rows, const Machine& m, Pick pick) {
  const std::string label = session_label(m);
  return std::all_of(rows.begin(), rows.end(), [&](const Row& row) { return !pick(row) || row.session == label; });
}

void write_profile(const Options& opt, const Machine& m, const std::vector<Row>& rows) {
  auto wanted = [](const Row& row) {
    return (row.family == "synthetic" && (row.rules == 16 || row.rules == 1024)) || row.family == "fjrm-paper16";
  };
  // When the rows come from an earlier session (--resume), name that session, not this run's date.
  std::string when;
  if (measured_by_this_run(rows, m, wanted))
    when = m.date + ", " + m.cpu + ", " + std::to_string(m.nproc) + " cores" +
           (m.load_start.empty() ? "" : ", load " + m.load_start);
  else {
    std::set<std::string> sessions;
    for (const Row& row : rows)
      if (wanted(row)) sessions.insert(row.session);
    when = "rows measured ";
    bool first = true;
    for (const std::string& sl : sessions) {
      when += (first ? "" : "; ") + sl;
      first = false;
    }
    when += " (--resume), " + m.cpu + ", " + std::to_string(m.nproc) + " cores";
  }
  std::ofstream os(opt.out_dir + "/profile.md");
  os << "# Where the time goes\n\n"
     << "Stage timings, " << opt.repeats_text() << ", measured inside the child process of each run (" << when
     << "). Stages: **model** = load and validate the model file; **detect** = the detectability analysis "
        "that the design pipeline runs before any solve (tsobs backends only); **build** = formulation assembly "
        "(build_formulation; DesignRun::build_time_s); **export** = write the .dat-s (references only); "
        "**solve** = DesignRun::solve_time_s for the tsobs backends, the whole solver process for the references "
        "(start-up, file read, solve, solution write); **parse** = run_reference_solver reading the solver's output "
        "back (references only); **factor** = time in the Newton/Schur factorisation where the "
        "solver's output shows it (DSDP's `Factor Newton Eq.` profile line; SDPA's `Cholesky bMat` falls outside the "
        "output tail that run_reference_solver keeps, CSDP prints no profile, and the tsobs backends do not expose it); **recover** = G_i = P^-1 W_i and the margins (recover_design); "
        "**gains** = to_gains_file; **certify** = verify::certify (rounding-aware Cholesky of every block, "
        "eigenvalues of the rules and of 200 random convex combinations); **write** = atomic gains-file write "
        "(verified designs only).\n\n";
  bool any = false;
  for (const Row& row : rows) {
    if (!wanted(row)) continue;
    any = true;
    os << "## " << row.label() << " (" << row.vars << " variables, " << row.blocks << " blocks)\n\n"
       << "| solver | status | model | detect | build | export | solve | (factor) | parse | recover | gains | certify | "
          "write | total | solve share |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const SolverRecord& s : row.solvers) {
      if (s.skipped) {
        os << "| " << s.solver << " | skipped: " << s.skip_reason << " |||||||||||||\n";
        continue;
      }
      const double total = med(s, "t_total");
      os << "| " << s.solver << " | " << status_cell(s);
      for (const char* k : {"t_model", "t_detectability", "t_build", "t_export", "t_solve", "t_factor", "t_parse",
                            "t_recover", "t_gains", "t_certify", "t_write", "t_total"})
        os << " | " << secs(med(s, k));
      os << " | " << (total > 0 ? g(100.0 * med(s, "t_solve") / total, 3) + " %" : "") << " |\n";
    }
    os << "\nTimes in seconds.\n\n";
  }
  if (!any) os << "No row of the profile (synthetic r = 16 and 1024, FJRM paper16) was run.\n";
}

void write_readme(const Options& opt, const Machine& m, const std::vector<Row>& rows,
                  const std::vector<std::string>& run_notes, double elapsed_s, bool final_write,
                  const std::string& plot_note) {
  std::ofstream os(opt.out_dir + "/README.md");
  os << "# tsobs_bench results" << (opt.quick ? " (quick run)" : "") << "\n\n";
  if (!final_write) os << "**Run in progress** (rewritten after every row).\n\n";
  os << "Generated by `tsobs_bench` (benchmarks/, docs/design.md §8). Command: `" << opt.command_line << "`.\n\n"
     << "## Machine\n\n"
     << "- CPU: " << m.cpu << ", " << m.nproc << " logical cores (nproc)\n"
     << "- Memory: " << g(m.mem_gb, 3) << " GB\n- Kernel: " << m.kernel << "\n- Date: " << m.date
     << "\n- Source commit: " << m.commit << "\n- Load average (1, 5, 15 min) at start: " << m.load_start
     << (m.load_end.empty() ? "" : ", at end: " + m.load_end) << "\n";
  // CPU/wall of the single-threaded runs shows how much of a core they got.
  std::vector<double> ratio;
  for (const Row& row : rows)
    for (const SolverRecord& s : row.solvers)
      for (const auto& r : s.runs) {
        const double t = jnum(r.result, "t_total");
        if (t > 0.5) ratio.push_back(r.cpu_s / t);
      }
  double load1 = std::atof(m.load_start.c_str());
  const double rmed = ratio.empty() ? kNaN : median(ratio);
  // Other processes' CPU during the measurements (Row::other_cores), weighted by each row's time:
  // the load average at the start also counts jobs that ended just before the run.
  double other_sum = 0.0, other_wall = 0.0, other_max = 0.0;
  std::string other_max_row;
  for (const Row& row : rows) {
    if (row.other_cores < 0.0) continue;
    other_sum += row.other_cores * row.pass_time_s;
    other_wall += row.pass_time_s;
    if (row.pass_time_s >= 1.0 && row.other_cores > other_max) {  // /proc/stat counts in 10 ms ticks
      other_max = row.other_cores;
      other_max_row = row.label();
    }
  }
  const bool measured = other_wall > 0.0;
  const double other_mean = measured ? other_sum / other_wall : kNaN;
  if (measured)
    os << "- CPU used by other processes during the measurements (/proc/stat busy and steal time less this "
          "benchmark's own): mean "
       << g(other_mean, 2) << " cores" << (other_max_row.empty() ? "" : ", most " + g(other_max, 2) + " (" + other_max_row + ")")
       << "\n";
  const bool loaded = measured ? other_mean > 0.2 : load1 > 0.5 * m.nproc;
  if (loaded || (std::isfinite(rmed) && rmed < 0.8))
    os << "- **Loaded machine**: other jobs were running ("
       << (measured ? "mean " + g(other_mean, 2) + " cores of other processes" : "load " + m.load_start) << " on "
       << m.nproc << " cores); the median CPU/wall ratio of the runs longer than 0.5 s was " << g(rmed, 2)
       << ", so wall times may be inflated against an idle machine (by roughly 1/ratio when the ratio is below 1, "
          "and by contention for memory and caches when it is not). Compare solvers within the run, not against "
          "numbers from other machines.\n";
  else if (std::isfinite(rmed))
    os << "- Median CPU/wall ratio of the runs longer than 0.5 s: " << g(rmed, 2) << "\n";
  os << "- Elapsed: " << g(elapsed_s, 4) << " s (this session)\n";
  std::map<std::string, std::vector<std::string>> sessions;
  for (const Row& row : rows) sessions[row.session].push_back(row.label());
  // Also when every row was reused from one earlier session: the date, load and commit above are
  // this run's, not those of the measurements.
  if (!measured_by_this_run(rows, m, [](const Row&) { return true; })) {
    os << "- Rows were measured in " << sessions.size() << " session(s) (--resume), same machine:\n";
    for (const auto& [when, which] : sessions) {
      os << "  - " << when << ": ";
      for (std::size_t i = 0; i < which.size(); ++i) os << (i ? ", " : "") << which[i];
      os << "\n";
    }
  }
  os << "\n";

  auto bound = [](double b) { return b > 0 ? g(b, 3) : std::string("none"); };
  os << "## Problem and method\n\n" << family_description() << "\n\n"
     << "Every row solves the lipschitz condition with objective max-beta (minimise gamma = 1/beta*^2), epsilon = 1e-6, "
        "P >= I. Bounds: FJRM rows P <= 1e4 I and ||W_i|| <= 1e4 (the synth defaults); synthetic rows P <= "
     << bound(opt.synthetic_bound_p) << " I and ||W_i|| <= " << bound(opt.synthetic_bound_w)
     << ". Why a gain bound at all: for lipschitz max-beta the gains can always be traded for gamma, so without one "
        "the optimum is an infimum approached as W_i grows without bound (projection lemma: at the infimum the "
        "W-eliminated block is singular, so no finite W_i attains it); measured with no bounds, the barrier stops "
        "at 'feasible' far above the infimum and SDPA, DSDP and CSDP end 'not optimal'. Why 10 and not 1e4 on the "
        "synthetic rows: with 1e4 the optimum sits on the gain bound four decades above P and SDPA and CSDP "
        "disagree by about 1e-4 (measured at r = 4..16), so no row would count.\n\n"
     << "Every measurement is a fresh child process doing the whole path **model in -> verified gains out**: load the "
        "model file, build the formulation, solve, recover G_i = P^-1 W_i, make the gains file, certify it with "
        "verify/ and write it when verified. For the reference solvers (SDPA, DSDP, CSDP, run by "
        "`run_reference_solver` single-threaded) the solve is: export the same problem as .dat-s, run the solver "
        "process, read its x; the design is then recovered and certified from that x like any backend's. "
        "**End to end** is that whole path; **solve** is the backend's solve (for references: the solver process, "
        "including its start-up and file read; reading its output back is in the end to end only). Peak RSS is wait4's ru_maxrss of the child (for references: the "
        "larger of the child and the solver process); a child that only loads the model peaks at the baseline "
        "column of results.csv. Each cell is the " << opt.repeats_text() << "; a run that hit its time "
        "limit is not repeated, nor one whose first repeat took longer than " << g(opt.single_above_s, 3) << " s. Per-solve time limit: " << opt.time_limit_s << " s. A row **counts** by tsobs's "
        "certified interval (docs/design.md §6.6: the verified design's beta and the dual bound that verify "
        "re-checked) when it is at most " << sci(kCountWidth) << " wide relative to its upper end: a tsobs run counts "
        "when its own interval is that narrow and its design verified, and a reference's time to stop counts whatever "
        "status it reported, provided it stopped with an objective, with that objective's distance from the interval "
        "beside it (a reference less accurate than tsobs still did the work a user would have waited for). Where no "
        "tsobs run has such an interval (ipopt and nlopt give no dual point) the older rule applies: at least one "
        "reference reports optimal, the solver's objective agrees with one to "
        << sci(kAgreeTol) << " relative (|a-b|/max(|a|,|b|)), and all references that report optimal agree with "
        "each other to the same tolerance. The column rule says which rule each run was counted by.\n\n";

  // Targets.
  os << "## Targets (measured, not asserted)\n\n";
  {
    const Row* fj = nullptr;
    const Row* r1024 = nullptr;
    for (const Row& row : rows) {
      if (row.family == "fjrm-paper16") fj = &row;
      if (row.family == "synthetic" && row.rules == 1024) r1024 = &row;
    }
    // `tsobs design --backend auto` (the default) takes the barrier for affine objectives such as
    // this max-beta (cli/cmd_design.cpp), so target 1 is measured on the barrier; ipopt is shown
    // alongside because it is the backend the NLP framing of docs/design.md §4 starts from.
    os << "1. FJRM paper16 encoder, lipschitz max-beta, default backend (`--backend auto` = barrier for this affine "
          "problem) end to end >= 5x faster than the fastest reference: ";
    const SolverRecord* de = fj ? find(*fj, "barrier") : nullptr;
    const SolverRecord* fr = fj ? fastest_reference(*fj) : nullptr;
    if (!fj) os << "not run.\n";
    else if (!de || de->skipped) os << "barrier not run on this row.\n";
    else if (!fr) os << "no reference to compare with (counting rule above).\n";
    else {
      const double ratio = med(*fr, "t_total") / med(*de, "t_total");
      os << "barrier " << secs(med(*de, "t_total")) << " s (" << status_cell(*de) << (de->counts ? ", counts" : ", does not count")
         << "), fastest reference " << fr->solver << " " << secs(med(*fr, "t_total")) << " s (" << reference_cell(*fj, *fr)
         << "): speed-up " << g(ratio, 3)
         << "x -> **" << (ratio >= 5 && de->counts ? "met" : "not met") << "**.";
      const SolverRecord* ip = find(*fj, "ipopt");
      if (ip && !ip->skipped)
        os << " (ipopt on the same row: " << secs(med(*ip, "t_total")) << " s, " << g(med(*fr, "t_total") / med(*ip, "t_total"), 3)
           << "x" << (ip->counts ? "" : ", does not count") << ".)";
      os << "\n";
    }
    // What a user waits for: `tsobs design` with its defaults as a process (the β search beside the
    // solve, the robustness report) against the reference's own solver process (start-up, file
    // read, solve), which has neither.
    os << "1b. FJRM paper16, `tsobs design` with its defaults as a process (column cli) >= 3x faster than the fastest "
          "reference's solver process: ";
    const SolverRecord* cl = fj ? find(*fj, "cli") : nullptr;
    if (!fj) os << "not run.\n";
    else if (!cl || cl->skipped) os << "cli not run on this row.\n";
    else if (!fr) os << "no reference to compare with (counting rule above).\n";
    else {
      const double ratio = med(*fr, "t_solve") / med(*cl, "t_total");
      os << "cli " << secs(med(*cl, "t_total")) << " s (of which the beta search, beside the solve, "
         << secs(med(*cl, "t_beta")) << " s and the robustness report " << secs(med(*cl, "t_robustness"))
         << " s), " << fr->solver << "'s process " << secs(med(*fr, "t_solve")) << " s: " << g(ratio, 3) << "x -> **"
         << (ratio >= 3 && cl->counts ? "met" : "not met") << "**.\n";
    }
    os << "2. r = 1024: fastest tsobs backend >= 5x faster than the fastest reference (end to end): ";
    if (!r1024) os << "r = 1024 not run.\n";
    else {
      const SolverRecord* best = fastest(*r1024, [](const SolverRecord& s) { return !s.reference && s.counts; });
      const SolverRecord* fr2 = fastest_reference(*r1024);
      if (!fr2) {
        os << (r1024->counts_by_interval() ? "no reference stopped with an objective, so the row has nothing to compare with"
                                          : "no reference reported optimal and tsobs's certified interval is wider than "
                                            "the counting width, so the row cannot count (rule above)")
           << " and the target is not met.";
        // What the run did measure, for information: the fastest reference that finished with an
        // objective, against the fastest tsobs backend that reported optimal.
        const SolverRecord* any_ref =
            fastest(*r1024, [](const SolverRecord& s) { return s.reference && std::isfinite(s.objective()); });
        const SolverRecord* any_best = fastest(
            *r1024, [](const SolverRecord& s) { return !s.reference && s.optimal() && std::isfinite(s.objective()); });
        if (any_ref && any_best)
          os << " For information only: the fastest reference to finish, " << any_ref->solver << " (status "
             << any_ref->status() << ", raw " << jstr(any_ref->rep, "raw_status") << "), took " << secs(med(*any_ref, "t_total"))
             << " s end to end with an objective within " << g(rel_diff(any_ref->objective(), any_best->objective()), 2)
             << " relative of " << any_best->solver << "'s, which took " << secs(med(*any_best, "t_total")) << " s: "
             << g(med(*any_ref, "t_total") / med(*any_best, "t_total"), 3) << "x.";
        os << "\n";
      }
      else if (!best) os << "no tsobs backend matched the references (row does not count).\n";
      else {
        const double ratio = med(*fr2, "t_total") / med(*best, "t_total");
        os << best->solver << " " << secs(med(*best, "t_total")) << " s, fastest reference " << fr2->solver << " "
           << secs(med(*fr2, "t_total")) << " s (" << reference_cell(*r1024, *fr2) << "): speed-up " << g(ratio, 3) << "x -> **" << (ratio >= 5 ? "met" : "not met")
           << "**. Solve only: " << secs(med(*best, "t_solve")) << " s vs " << secs(med(*fr2, "t_solve")) << " s ("
           << g(med(*fr2, "t_solve") / med(*best, "t_solve"), 3) << "x).\n";
      }
    }
    os << "3. Slope of log t against log r over r in [" << kFitLo << ", " << kFitHi
       << "] <= 1.1 (met only by a fit over that whole range), and memory linear in r, read as the same "
          "bound on the slope of the peak RSS above the row's baseline (for a reference the peak is mostly its solver "
          "process's own, which does not load the model, and the baseline is still the tsobs child's; least squares, "
          "optimal runs of the synthetic family; the per-iteration and iteration columns split the solve into the cost of one iteration and the "
          "iteration count, for the solvers that report it):\n\n| solver | points | r range | slope, end to end | "
          "slope, solve only | slope, solve per iteration | iterations | slope, peak RSS above baseline | "
          "peak RSS above baseline | target |\n|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& solver : solver_order(opt)) {
      const Fit fe = fit_slope(rows, solver, "t_total");
      const Fit fs = fit_slope(rows, solver, "t_solve");
      const Fit fi = fit_slope(rows, solver, "t_solve", FitOf::TimePerIteration);
      const Fit fm = fit_slope(rows, solver, nullptr, FitOf::Memory);
      const std::string mem_range = fm.points >= 2 ? g(fm.v_lo, 3) + " -> " + g(fm.v_hi, 3) + " MB" : std::string();
      std::string verdict;
      // A slope over part of the range (a solver not run, or not optimal, at its ends) does not
      // meet a target stated for all of it: ipopt's 1.1 over r = 64…256 says nothing of 4096.
      const bool whole_range = fe.r_lo == kFitLo && fe.r_hi == kFitHi;
      const bool within = fe.slope <= 1.1 && (fm.points < 2 || fm.slope <= 1.1);
      if (fe.points < 2) verdict = "n/a (fewer than 2 points)";
      else if (within && !whole_range)
        verdict = "n/a (slope <= 1.1 over r = " + std::to_string(fe.r_lo) + "-" + std::to_string(fe.r_hi) + " only)";
      else if (within)
        verdict = fm.points < 2 ? "time met, memory n/a" : "met";
      else if (fe.slope > 1.1 && fm.points >= 2 && fm.slope > 1.1) verdict = "not met (time and memory)";
      else verdict = fe.slope > 1.1 ? "not met (time)" : "not met (memory)";
      os << "| " << solver << " | " << fe.points << " | "
         << (fe.points ? std::to_string(fe.r_lo) + "-" + std::to_string(fe.r_hi) : "") << " | " << g(fe.slope, 3) << " | "
         << g(fs.slope, 3) << " | " << (fi.points >= 2 ? g(fi.slope, 3) : std::string()) << " | "
         << (fi.points >= 2 ? g(fi.it_lo, 4) + " -> " + g(fi.it_hi, 4) : std::string()) << " | "
         << (fm.points >= 2 ? g(fm.slope, 3) : std::string()) << " | " << mem_range << " | " << verdict << " |\n";
    }
    os << "\n";
    // Every row (issue: rule-count scaling): the fastest tsobs run that counts against the fastest
    // reference under the row's counting rule, FJRM rows included.
    os << "4. Every row from r = 16 to r = 4096 that counts, FJRM rows included: the fastest tsobs backend that "
          "counts >= 5x faster than the fastest reference (end to end; counting rule above):\n\n"
          "| row | tsobs | end to end | rule | interval width | fastest reference | end to end | its status | "
          "distance from interval | speed-up | target |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    int met = 0, missed = 0;
    for (const Row& row : rows) {
      if (row.synthetic() && (row.rules < 16 || row.rules > 4096)) continue;
      const SolverRecord* best = fastest(row, [](const SolverRecord& x) { return !x.reference && x.counts; });
      const SolverRecord* ref = fastest_reference(row);
      std::string verdict = "row does not count";
      double ratio = kNaN;
      if (best && ref) {
        ratio = med(*ref, "t_total") / med(*best, "t_total");
        verdict = ratio >= 5.0 ? "met" : "**not met**";
        (ratio >= 5.0 ? met : missed) += 1;
      } else if (best) {
        verdict = "no reference";
      }
      os << "| " << row.label() << " | " << (best ? best->solver : "none") << " | "
         << (best ? secs(med(*best, "t_total")) : "") << " | " << (best ? best->count_rule : "") << " | "
         << sci(row.interval_width) << " | " << (ref ? ref->solver : "none") << " | "
         << (ref ? secs(med(*ref, "t_total")) : "") << " | " << (ref ? status_cell(*ref) : "") << " | "
         << (ref ? distance_cell(ref->interval_distance) : "") << " | " << (std::isfinite(ratio) ? g(ratio, 3) + "x" : "")
         << " | " << verdict << " |\n";
    }
    os << "\n" << met << " row(s) met, " << missed << " not met.\n\n";
  }

  os << "## Results\n\n![end to end](time_vs_rules.png)\n\n![solve only](solve_vs_rules.png)\n\n";
  if (!plot_note.empty()) os << "(" << plot_note << ")\n\n";
  os << "Times in seconds (median), RSS in MB. rel. diff = relative objective difference to each other reference that "
        "reported optimal; from interval = the objective's signed distance from the row's certified interval, in beta = "
        "1/sqrt(gamma), relative to the interval's upper end (0: inside). Objective = gamma = 1/beta*^2 (minimised).\n\n"
     << "| row | vars | solver | status | verdict | iters | end to end | solve | objective | rel. diff | "
        "from interval | peak RSS | counts |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::map<std::string, std::vector<std::string>> skipped;  // solver: reason -> rows
  for (const Row& row : rows) {
    for (const SolverRecord& s : row.solvers) {
      if (s.skipped) {
        skipped[s.solver + ": " + s.skip_reason].push_back(row.label());
        continue;
      }
      std::string rel;
      for (const auto& [r, d] : s.rel_to_ref) rel += (rel.empty() ? "" : ", ") + r + " " + sci(d);
      os << "| " << row.label() << " | " << row.vars << " | " << s.solver << " | " << status_cell(s) << " | "
         << jstr(s.rep, "verdict") << " | " << g(jnum(s.rep, "iterations"), 6) << " | " << secs(med(s, "t_total")) << " | "
         << secs(med(s, "t_solve")) << " | " << g(s.objective(), 10) << " | " << rel << " | "
         << distance_cell(s.interval_distance) << " | " << g(s.max_rss_mb, 4) << " | "
         << (s.counts ? "yes" : "**no**") << (s.count_rule.empty() ? "" : " (" + s.count_rule + ")") << " |\n";
    }
  }
  os << "\n";
  if (!skipped.empty()) {
    os << "### Not run\n\n";
    for (const auto& [why, where] : skipped) {
      os << "- " << why << ": ";
      for (std::size_t i = 0; i < where.size(); ++i) os << (i ? ", " : "") << where[i];
      os << "\n";
    }
    os << "\n";
  }
  bool any_note = !run_notes.empty();
  for (const Row& row : rows) any_note = any_note || !row.notes.empty();
  if (any_note) {
    os << "### Notes\n\n";
    for (const auto& n : run_notes) os << "- " << n << "\n";
    for (const Row& row : rows)
      for (const auto& n : row.notes) os << "- " << row.label() << ": " << n << "\n";
    os << "\n";
  }
  os << "Stage profile: [profile.md](profile.md). Raw numbers: [results.csv](results.csv).\n";
}

}  // namespace

std::string SolverRecord::status() const {
  if (skipped) return "skipped";
  return rep.contains("status") && rep["status"].is_string() ? rep["status"].get<std::string>() : "?";
}
bool SolverRecord::optimal() const { return !skipped && status() == "optimal"; }
double SolverRecord::objective() const { return jnum(rep, "objective"); }

std::string Row::label() const {
  return synthetic() ? family + " r=" + std::to_string(rules) : family;
}

double machine_busy_s() {
  std::istringstream is(read_all("/proc/stat"));
  std::string cpu;
  is >> cpu;
  if (cpu != "cpu") return kNaN;
  // user nice system idle iowait irq softirq steal: busy = all but idle and iowait (steal: the
  // hypervisor ran other guests; as unavailable to the runs as another process's time).
  double f[8] = {0};
  for (double& v : f)
    if (!(is >> v)) return kNaN;
  const double tick = static_cast<double>(sysconf(_SC_CLK_TCK));
  return (f[0] + f[1] + f[2] + f[5] + f[6] + f[7]) / tick;
}

double own_cpu_s() {
  double t = 0.0;
  for (int who : {RUSAGE_SELF, RUSAGE_CHILDREN}) {
    rusage ru{};
    if (getrusage(who, &ru) != 0) return kNaN;
    t += ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  }
  return t;
}

std::string Options::repeats_text() const {
  std::string t = "median of " + std::to_string(repeats) + " repeat(s)";
  if (short_repeats > repeats)
    t += " (" + std::to_string(short_repeats) + " for a run whose first repeat took under " + g(short_below_s, 3) + " s)";
  return t;
}

std::string session_label(const Machine& m) {
  return m.date + " (load " + m.load_start + ", commit " + m.commit + ")";
}

double rel_diff(double a, double b) {
  if (!std::isfinite(a) || !std::isfinite(b)) return kNaN;
  const double s = std::max(std::abs(a), std::abs(b));
  return s == 0.0 ? 0.0 : std::abs(a - b) / s;
}

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Machine read_machine(const std::string& source_dir) {
  Machine m;
  m.nproc = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  {
    std::istringstream is(read_all("/proc/cpuinfo"));
    std::string line;
    while (std::getline(is, line))
      if (line.rfind("model name", 0) == 0) {
        m.cpu = line.substr(line.find(':') + 2);
        break;
      }
    if (m.cpu.empty()) m.cpu = "unknown CPU";
  }
  {
    std::istringstream is(read_all("/proc/meminfo"));
    std::string key;
    double kb = 0;
    while (is >> key >> kb) {
      if (key == "MemTotal:") {
        m.mem_gb = kb / 1024.0 / 1024.0;
        break;
      }
      is.ignore(1 << 20, '\n');
    }
  }
  {
    std::istringstream is(read_all("/proc/loadavg"));
    std::string a, b, c;
    is >> a >> b >> c;
    m.load_start = a + ", " + b + ", " + c;
  }
  char buf[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  m.date = buf;
  struct utsname u {};
  if (uname(&u) == 0) m.kernel = std::string(u.sysname) + " " + u.release + " " + u.machine;
  m.commit = run_command("git -C '" + source_dir + "' rev-parse --short HEAD 2>/dev/null");
  if (m.commit.empty()) m.commit = "unknown";
  else if (!run_command("git --no-optional-locks -C '" + source_dir + "' diff --stat HEAD 2>/dev/null").empty())
    m.commit += " (with uncommitted changes in the working tree)";
  return m;
}

void write_reports(const Options& opt, const Machine& machine, const std::vector<Row>& rows,
                   const std::vector<std::string>& run_notes, double elapsed_s, bool final_write) {
  write_csv(opt, rows);
  const std::string plot_note = write_plots(opt, rows);
  write_readme(opt, machine, rows, run_notes, elapsed_s, final_write, plot_note);
  write_profile(opt, machine, rows);
}

}  // namespace tsobs::bench
