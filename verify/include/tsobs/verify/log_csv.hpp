#pragma once
// Logged data for the discrete observer (docs/design.md §12): a CSV with a header row, a column
// `t` [s], and for each input NAME and output NAME of the model a column `u_NAME` / `y_NAME` (the
// prefixes keep them apart from state names). One row per sample, spaced by the sample period;
// u and y are the values measured at the start of the period. Optional columns: a state NAME (the
// true state, to compare with), and `NAME_hat` / `e_NAME` (a simulation's own estimate and error,
// ignored), so that every `tsobs simulate --csv` file is a log. Any other column is refused.

#include "tsobs/model/ts_model.hpp"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace tsobs::verify {

/// "u_" + input, "y_" + output.
std::string log_input_column(const std::string& input);
std::string log_output_column(const std::string& output);
/// The model's output names (C's rows y1 … yp when the model has none).
std::vector<std::string> output_names(const TSModel& model);

/// ",u_<input>…,y_<output>…": the log columns appended to a simulation CSV.
std::string log_csv_header_suffix(const TSModel& model);
/// ",u…,y…" at round-trip precision (%.17g): a replay sees the very doubles that were logged.
std::string log_csv_row_suffix(const Vec& u, const Vec& y);

struct LogReadSettings {
  /// The sample period the rows must be spaced by; nullopt: the log's mean spacing.
  std::optional<double> sample_time;
  /// Expected column → column of the file that holds it (`--map u_u=torque`).
  std::map<std::string, std::string> column_map;
  /// Largest deviation |t_k − (t_0 + kT)| accepted, as a fraction of T. A missing sample is a
  /// deviation of T; 1e-3 leaves room for timestamps printed with 10 significant digits (the
  /// simulation CSV's) over 1e6 periods.
  double time_tolerance = 1e-3;
  /// An input profile rather than a log (`simulate --input-csv`): only t and the u_<input>
  /// columns are required (y_<output> columns are allowed and ignored), and the rows need not be
  /// evenly spaced, but t must increase strictly; sample_time is then the mean spacing (0 for one
  /// row) and time_tolerance is unused.
  bool inputs_only = false;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct SampleLog {
  std::string source;                ///< file name, for messages
  double sample_time = 0.0;          ///< T the rows are spaced by
  std::vector<double> t;
  std::vector<Vec> u, y;             ///< per row, in the model's input / output order
  std::vector<int> state_columns;    ///< model state indices that the log has as columns
  std::vector<Vec> x;                ///< per row, the values of those states (same order)
  int rows() const { return static_cast<int>(t.size()); }
};

/// Parses a log for `model`. Every error is a std::invalid_argument that starts with `source`
/// and names the row (1-based data row, with its line) and the column: a missing or unknown or
/// duplicated column, a field that is not a finite number, a row with the wrong field count,
/// uneven or missing samples, too few rows.
SampleLog parse_sample_log(const std::string& text, const std::string& source, const TSModel& model,
                           const LogReadSettings& settings = {});
/// Reads the file and parses it (an unreadable file is bad input too).
SampleLog read_sample_log(const std::string& path, const TSModel& model, const LogReadSettings& settings = {});

}  // namespace tsobs::verify
