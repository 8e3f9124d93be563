#pragma once
// Data of a benchmark run shared by the driver (main.cpp) and the writers (report.cpp).

#include "spawn.hpp"

#include <nlohmann/json.hpp>

#include <limits>
#include <map>
#include <string>
#include <vector>

namespace tsobs::bench {

/// Objectives agree when |a − b| / max(|a|, |b|) <= this (docs/design.md §8: "agree to 1e-5").
inline constexpr double kAgreeTol = 1e-5;
/// A row counts by tsobs's certified interval when it is at most this wide, relative to its upper
/// end (pipeline::Settings::optimal_width, the width of "optimal"; docs/design.md §8).
inline constexpr double kCountWidth = 1e-5;

struct Options {
  bool quick = false;
  int max_rules = 4096;
  int min_rules = 2;
  int repeats = 3;
  std::vector<std::string> backends = {"ipopt", "nlopt", "barrier"};
  std::vector<std::string> references = {"sdpa", "dsdp", "csdp"};
  std::string out_dir;
  double time_limit_s = 300.0;  ///< per solve (backend or reference solver)
  double row_limit_s = 300.0;   ///< stop growing r when the continuing solvers took longer on a row
  double single_above_s = 120.0;  ///< a run whose first repeat took longer is not repeated
  /// A run whose first repeat took less than short_below_s is repeated short_repeats times: at
  /// 20 ms one disturbed repeat in three moved the FJRM paper16 median by half (measured: the
  /// barrier's three runs took 0.0195, 0.0293 and 0.0391 s), and eleven cost well under a second.
  int short_repeats = 11;
  double short_below_s = 1.0;
  /// "median of 3 repeats (11 for runs under 1 s)" for the reports.
  std::string repeats_text() const;
  int ipopt_max_rules = 256;
  int nlopt_max_rules = 16;
  int csdp_max_rules = 256;
  std::uint64_t seed = 1;
  double synthetic_bound_p = 1e4;
  /// ‖W_i‖ <= 10 for the synthetic rows: with the synth default 1e4 the max-beta optimum sits on
  /// that bound with gains four decades above P, and SDPA and CSDP disagree by 1e-4 (measured at
  /// r = 4..16), so no row would count; 10 is a realistic gain budget for O(1) dynamics.
  double synthetic_bound_w = 10.0;
  bool fjrm = true;
  bool synthetic = true;
  /// --free-gains: the synthetic rows as the family "synthetic-free", ‖W_i‖ unbounded (bound_w
  /// none) and P ⪯ synthetic_bound_p I: the problem on which the full and the reduced formulation
  /// are the same (docs/design.md §4), measured as barrier and barrier-reduced.
  bool free_gains = false;
  /// --rules: only these synthetic rule counts (empty: every power of two in [min, max]).
  std::vector<int> rules_only;
  std::string command_line;
};

/// One solver on one row: the repeats and their medians.
struct SolverRecord {
  std::string solver;
  bool reference = false;
  bool skipped = false;
  std::string skip_reason;
  std::vector<ChildOutcome> runs;
  nlohmann::json rep;                 ///< the run with the (lower) median end-to-end time
  std::map<std::string, double> med;  ///< median of every t_* field over the repeats
  double max_rss_mb = 0.0;            ///< max over repeats
  double cpu_s = 0.0;                 ///< median
  bool statuses_varied = false;
  std::string status() const;         ///< rep["status"] (or "skipped")
  bool optimal() const;               ///< Optimal (tsobs: "optimal"; reference: "optimal")
  double objective() const;           ///< rep["objective"] or NaN
  std::map<std::string, double> rel_to_ref;  ///< relative difference to each optimal reference
  bool counts = false;
  /// Why it counts or not (main.cpp compare): "interval" (the row's certified interval decides),
  /// "reference" (the older rule: a reference reports optimal and the objectives agree).
  std::string count_rule;
  /// Signed distance of the objective from the row's certified interval, in the interval's units,
  /// relative to its upper end: 0 inside, < 0 below, > 0 above; NaN without an interval.
  double interval_distance = std::numeric_limits<double>::quiet_NaN();
};

/// The helpers every driver and writer shares (records.cpp).
/// A comma-separated list, empty items dropped.
std::vector<std::string> split_list(const std::string& s);
/// A CSV field: line breaks made spaces, quoted (RFC 4180) when it holds a comma or a quote.
std::string csv_field(std::string s);
/// j[key] as a number (NaN when absent or not a number) / as a string (empty when not one).
double jnum(const nlohmann::json& j, const char* key);
std::string jstr(const nlohmann::json& j, const char* key);
/// Signed distance of v from [lo, hi], relative to |hi|: 0 inside, < 0 below, > 0 above; NaN
/// when a number is missing (or hi = 0).
double interval_distance(double v, double lo, double hi);
/// Report cells, empty where a value is missing (NaN or infinite): g, `digits` significant
/// digits; secs, a time in seconds; sci, one digit in scientific notation.
std::string g(double v, int digits = 4);
std::string secs(double v);
std::string sci(double v);
/// A child's status when the run was stopped by its time limit.
bool is_time_limit(const std::string& status);
/// The solvers of a row on disk (--resume): name, kind, skip, and every repeat's child outcome.
nlohmann::json solvers_to_json(const std::vector<SolverRecord>& solvers);
std::vector<SolverRecord> solvers_from_json(const nlohmann::json& j);

struct Row {
  std::string family;  ///< fjrm-z2 | fjrm-paper16 | synthetic | synthetic-free (--free-gains)
  int rules = 0;
  int premises = 0;
  std::string model_path;
  int vars = 0;
  int blocks = 0;
  std::uint64_t seed = 0;         ///< synthetic family seed (0 for the FJRM rows)
  std::string session;            ///< session_label of the run that measured the row
  double bound_p = 1e4;           ///< P <= bound_p I (<= 0: none)
  double bound_w = 1e4;           ///< ||W_i|| <= bound_w (<= 0: none)
  double baseline_rss_mb = 0.0;  ///< peak RSS of a child that only loads the model
  double pass_time_s = 0.0;      ///< wall time of the row's measurements / --repeats (the extra
                                 ///< passes of --short-repeats add only runs under --short-below)
  /// CPU used by other processes while the row was measured, in cores: the machine's busy time
  /// (/proc/stat, with the hypervisor's steal) less the benchmark's own and its children's, over
  /// the row's wall time (< 0: not measured, rows of older runs).
  double other_cores = -1.0;
  std::vector<SolverRecord> solvers;
  bool refs_agree = true;
  bool has_reference_optimum = false;
  /// The row's certified interval (main.cpp compare): the narrowest of its verified tsobs runs, in
  /// its units ("beta" for max-beta: the objective column is gamma = 1/beta²); NaN: none.
  double interval_lower = std::numeric_limits<double>::quiet_NaN();
  double interval_upper = std::numeric_limits<double>::quiet_NaN();
  double interval_width = std::numeric_limits<double>::quiet_NaN();
  std::string interval_units, interval_from;
  /// The interval is at most kCountWidth wide: the row counts by it, and a reference's time counts
  /// whatever status it stopped with, provided it stopped with an objective.
  bool counts_by_interval() const { return interval_width <= kCountWidth; }
  std::vector<std::string> notes;
  std::string label() const;
  /// The synthetic models (synthetic or synthetic-free: the same model files, other bounds).
  bool synthetic() const { return family.rfind("synthetic", 0) == 0; }  ///< "synthetic r=64" / "fjrm-paper16"
};

struct Machine {
  int nproc = 0;
  std::string cpu;
  double mem_gb = 0.0;
  std::string date;
  std::string load_start, load_end;
  std::string kernel;
  std::string commit;
};

Machine read_machine(const std::string& source_dir);
/// CPU seconds the whole machine has been busy (/proc/stat, all cores, steal included: time the
/// hypervisor gave to other guests is as unavailable to the runs as another process's; NaN when
/// unreadable),
/// and the CPU seconds of this process and its waited-for children.
double machine_busy_s();
double own_cpu_s();
/// The session label a run stamps on the rows it measures (Row::session): date, load and commit.
std::string session_label(const Machine& m);

double rel_diff(double a, double b);
double median(std::vector<double> v);

/// Writes results.csv, the gnuplot data/script and PNGs, README.md and profile.md under
/// opt.out_dir (rewritten after every row, so that a stopped run keeps what it measured).
void write_reports(const Options& opt, const Machine& machine, const std::vector<Row>& rows,
                   const std::vector<std::string>& run_notes, double elapsed_s, bool final_write);

}  // namespace tsobs::bench
