// tsobs export-c MODEL GAINS --output-dir DIR --sample-time TS [--name NAME] [--method euler|rk4]
// [--float]: the discrete observer as plain C99 (codegen/c_observer.hpp, docs/design.md §12). Only a
// gains file that verify proves for this model is exported (exit 2 otherwise); the header states
// the certificates. Both files are written atomically, or neither. Exit 0 when the sample period is
// certified too, 1 when the code is written but the period is not certified.
#include "commands.hpp"
#include "print.hpp"
#include "sample_period_report.hpp"

#include "tsobs/codegen/c_observer.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>

#include <fcntl.h>
#include <unistd.h>

namespace tsobs::cli {
namespace {

struct ExportCOptions {
  std::string model_path, gains_path, output_dir, name;
  SampleTimeOptions sampling;
  bool single = false;
};

void check_output_dir(const std::string& dir, const std::string& name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (dir.empty()) throw std::invalid_argument("--output-dir: empty path");
  if (!fs::exists(dir, ec)) throw std::invalid_argument("--output-dir: '" + dir + "' does not exist");
  if (!fs::is_directory(dir, ec)) throw std::invalid_argument("--output-dir: '" + dir + "' is not a directory");
  // Writable as this process sees it: create and remove a probe file (access() says yes to root
  // on directories where creating a file still fails, such as /proc).
  const std::string probe = (fs::path(dir) / (".tsobs-probe-" + std::to_string(::getpid()))).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0)
    throw std::invalid_argument("--output-dir: '" + dir + "' is not writable (" + std::strerror(errno) + ")");
  ::close(fd);
  ::unlink(probe.c_str());
  for (const char* ext : {".h", ".c"}) {
    const fs::path f = fs::path(dir) / (name + ext);
    if (fs::is_directory(f, ec))
      throw std::invalid_argument("--output-dir: '" + f.string() + "' is a directory, expected a file name");
  }
}

int run_export_c(const ExportCOptions& o) {
  const TSModel model = load_model_file(o.model_path);
  const GainsFile g = load_gains_file(o.gains_path);
  codegen::CObserverSettings cs;
  cs.name = o.name.empty() ? codegen::c_identifier_from(model.name) : o.name;
  cs.sample_time = *o.sampling.sample_time;
  cs.method = method_of(o.sampling);
  cs.single = o.single;
  cs.validate();
  check_output_dir(o.output_dir, cs.name);

  codegen::CObserverProof proof;
  proof.continuous = verify::certify(model, g);  // throws for another model's gains file
  if (proof.continuous.verdict != verify::Verdict::Verified)
    throw std::invalid_argument("GAINS: the design is not verified (" + proof.continuous.message +
                                "): export-c writes verified designs only");
  const SamplePeriodReport sp = run_sample_period(model, g, cs.sample_time, cs.method);
  proof.sample_period = sp.at;
  proof.max_sample_time = sp.max;
  const codegen::CObserver code = codegen::generate_c_observer(model, g, proof, cs);

  const std::string base = (std::filesystem::path(o.output_dir) / cs.name).string();
  write_text_files_atomic({{base + ".h", code.header}, {base + ".c", code.source}});
  std::cout << "Wrote " << base << ".h and " << base << ".c: " << model.name << ", condition " << g.condition << ", "
            << verify::to_string(cs.method) << " at T = " << fmt(cs.sample_time) << " s, " << (cs.single ? "float" : "double")
            << "\n";
  print_sample_period(std::cout, sp);
  if (sp.at.verdict != verify::Verdict::Verified)
    std::cout << "WARNING: the sample period is NOT certified: the generated observer may not converge at T = "
              << fmt(cs.sample_time) << " s (the header says so too)\n";
  return sp.at.verdict == verify::Verdict::Verified ? kExitOk : kExitNotVerified;
}

}  // namespace

Runner add_export_c(CLI::App& app) {
  auto o = std::make_shared<ExportCOptions>();
  add_model_and_gains(app, o->model_path, o->gains_path);
  app.add_option("--output-dir", o->output_dir, "Directory for NAME.h and NAME.c (must exist and be writable)")->required();
  app.add_option("--name", o->name, "Prefix of the generated code, a C identifier (default: the model's name made one)");
  add_sample_time_options(app, o->sampling, "Sample period of the observer [s]", SampleTimeFlag::Required);
  app.add_flag("--float", o->single, "Generate float arithmetic instead of double");
  return [o] { return run_export_c(*o); };
}

}  // namespace tsobs::cli
