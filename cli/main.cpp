// tsobs: LMI-based observer synthesis for Takagi–Sugeno fuzzy models.
#include "commands.hpp"

#include "tsobs/synth/backend.hpp"
#include "tsobs/verify/simulate.hpp"

#include <filesystem>
#include <exception>
#include <unistd.h>
#include <iostream>
#include <map>
#include <new>
#include <stdexcept>

namespace tsobs::cli {
void check_output_path(const std::string& path, const char* flag) {
  namespace fs = std::filesystem;
  if (path.empty()) throw std::invalid_argument(std::string(flag) + ": empty path");
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw std::invalid_argument(std::string(flag) + ": '" + path + "' is a directory, expected a file name");
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) parent = ".";
  if (!fs::is_directory(parent, ec))
    throw std::invalid_argument(std::string(flag) + ": cannot write '" + path + "': directory '" + parent.string() +
                                "' does not exist");
  if (::access(parent.c_str(), W_OK) != 0)
    throw std::invalid_argument(std::string(flag) + ": cannot write '" + path + "': directory '" + parent.string() +
                                "' is not writable");
}

void check_plot_path(const std::string& path, const char* flag) {
  check_output_path(path, flag);
  tsobs::verify::plot_format(path, flag);
}

namespace {
/// CLI11's "Could not convert: --x0 = 1,a" as a message that says what was expected.
std::string conversion_message(const CLI::App& app, const std::string& what) {
  const std::string prefix = "Could not convert: ";
  const auto eq = what.find(" = ");
  if (what.rfind(prefix, 0) != 0 || eq == std::string::npos) return what;
  const std::string name = what.substr(prefix.size(), eq - prefix.size());
  const std::string value = what.substr(eq + 3);
  const CLI::Option* opt = nullptr;
  for (const CLI::App* sub : app.get_subcommands()) {
    opt = sub->get_option_no_throw(name);
    if (opt) break;
  }
  if (!opt) opt = app.get_option_no_throw(name);
  std::string type = opt ? opt->get_type_name() : std::string();
  type = type.substr(0, type.find(':'));
  const std::string kind = type == "FLOAT" ? "a number" : type == "INT" ? "an integer" : type == "UINT" ? "an integer >= 0" : "a value of type " + type;
  const bool many = opt && opt->get_expected_max() > 1;
  return name + ": expected " + (many ? "values, each " + kind + ", separated by spaces or commas (e.g. " + name + " 1 0 or " + name + " 1,0)" : kind) + ", got '" + value + "'";
}
}  // namespace

void add_model_and_gains(CLI::App& app, std::string& model_path, std::string& gains_path) {
  app.add_option("MODEL", model_path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
  app.add_option("GAINS", gains_path, "Gains file (JSON)")->required()->check(CLI::ExistingFile);
}
}  // namespace tsobs::cli

int main(int argc, char** argv) {
  using namespace tsobs::cli;
  CLI::App app{"tsobs " TSOBS_VERSION
               " - LMI-based observer synthesis for Takagi-Sugeno fuzzy models.\n"
               "Exit codes: 0 success/verified, 1 not verified, 2 bad input or usage, 3 internal error."};
  app.require_subcommand(1);
  app.option_defaults()->always_capture_default();  // --help shows every default
  app.set_version_flag("--version", std::string("tsobs ") + TSOBS_VERSION);
  std::map<CLI::App*, Runner> runners;
  auto reg = [&](const char* name, const char* help, Runner (*add)(CLI::App&)) {
    CLI::App* sub = app.add_subcommand(name, help);
    runners[sub] = add(*sub);
  };
  reg("analyze", "Print the T-S model, premise bounds and the detectability report", add_analyze);
  reg("design", "Solve a design condition and write a gains file", add_design);
  reg("verify", "Certify a gains file against a model (exit code = verdict), or re-check a dual certificate "
                "written by design --certificate (exit 0 when its claim is proved)", add_verify);
  reg("simulate", "Simulate plant and observer: CSV, plots, Monte Carlo", add_simulate);
  reg("estimate", "Run the discrete observer on logged data (CSV: t, u_NAME, y_NAME)", add_estimate);
  reg("export-c", "Write the discrete observer as C99 code (NAME.h, NAME.c)", add_export_c);
  reg("export-sdpa", "Write the LMI problem of a design in SDPA sparse format", add_export_sdpa);
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    for (auto& [sub, run] : runners) known = known || sub->get_name() == argv[1];
    if (!known) {
      std::cerr << "tsobs: error: unknown subcommand '" << argv[1]
                << "' (expected analyze, design, verify, simulate, estimate, export-c or export-sdpa; see tsobs --help)\n";
      return kExitBadInput;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ConversionError& e) {
    std::cerr << conversion_message(app, e.what()) << "\nRun with --help for more information.\n";
    return kExitBadInput;
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message
    return kExitBadInput;
  }
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const std::invalid_argument& e) {  // bad input: thrown as invalid_argument, naming its field
      std::cerr << "tsobs " << sub->get_name() << ": error: " << e.what() << "\n";
      return kExitBadInput;
    } catch (const tsobs::synth::BackendUnavailable& e) {  // an installation problem, named as such
      std::cerr << "tsobs " << sub->get_name() << ": error: " << e.what() << "\n";
      return kExitInternal;
    } catch (const std::bad_alloc&) {
      std::cerr << "tsobs " << sub->get_name() << ": internal error: out of memory\n";
      return kExitInternal;
    } catch (const std::exception& e) {
      std::cerr << "tsobs " << sub->get_name() << ": internal error (not a problem of the input): " << e.what()
                << "\n";
      return kExitInternal;
    } catch (...) {
      std::cerr << "tsobs " << sub->get_name() << ": internal error: an unknown exception\n";
      return kExitInternal;
    }
  }
  return kExitBadInput;
}
