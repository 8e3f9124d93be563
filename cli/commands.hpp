#pragma once
// The tsobs program: thin subcommands (parse, call the libraries, print). Exit codes:
//   0 success (design/verify: verdict "verified"), 1 ran but not verified / not converged,
//   2 bad input or usage (message on stderr, naming the field or flag),
//   3 internal error: the run failed for a reason that is not its input (a library failure such
//     as CHOLMOD running out of memory, an output write that failed after the path was checked,
//     an unexpected exception); the message says "internal error".
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace tsobs::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitNotVerified = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitInternal = 3;

/// Rejects an output path that cannot be written (a directory, a missing or read-only parent
/// directory) before any work is done; nothing is created. Throws std::invalid_argument naming `flag`.
void check_output_path(const std::string& path, const char* flag);
/// check_output_path for a plot, and its extension: .png, .pdf or .svg (the format gnuplot writes,
/// verify::plot_format); anything else is refused before any work is done.
void check_plot_path(const std::string& path, const char* flag);

/// The positional MODEL and GAINS arguments of the commands that read a design (verify, simulate,
/// estimate, export-c).
void add_model_and_gains(CLI::App& app, std::string& model_path, std::string& gains_path);

/// Each subcommand registers its options on `app` and returns the function that runs it.
using Runner = std::function<int()>;
Runner add_analyze(CLI::App& app);
Runner add_design(CLI::App& app);
Runner add_export_sdpa(CLI::App& app);
Runner add_verify(CLI::App& app);
Runner add_simulate(CLI::App& app);
Runner add_estimate(CLI::App& app);
Runner add_export_c(CLI::App& app);

}  // namespace tsobs::cli
