// tsobs analyze MODEL [--json]: the T-S model, premise bounds, per-rule eigenvalues, the
// detectability report in the state names and the observable quotient when one is needed.
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/certify.hpp"

#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>
#include <optional>

namespace tsobs::cli {
namespace {

struct AnalyzeOptions {
  std::string model_path;
  bool json = false;
  double alpha = 0.0;
  std::string write_quotient;
};

int run_analyze(const AnalyzeOptions& o) {
  const TSModel model = load_model_file(o.model_path);
  DetectabilitySettings ds;
  ds.alpha = o.alpha;
  ds.validate();
  const DetectabilityReport rep = analyze_detectability(model, ds);

  if (!o.write_quotient.empty()) {
    check_output_path(o.write_quotient, "--write-quotient");
    if (rep.common_unobservable_basis.cols() == 0)
      throw std::invalid_argument("--write-quotient: the model has no common unobservable subspace, "
                                  "so there is no quotient to write");
    write_text_file_atomic(o.write_quotient,
                           quotient_model_json(quotient_model(model, rep)).dump(2) + "\n");
  }

  // A certificate proposed by the analysis counts only after the independent re-check of
  // verify/ (docs/design.md §6.3); then no common-P observer exists for this sensor set and alpha.
  // The exit code stays 0: the analysis ran (design and verify carry the verdict in theirs).
  std::optional<verify::CertificateCheck> chk;
  if (rep.certificate) chk = verify::check_infeasibility_certificate(model.A, model.C, *rep.certificate);
  const char* verdict = chk && chk->valid ? "infeasible" : (rep.detectable ? "detectable" : "undecided");
  if (o.json) {
    nlohmann::json j = analyze_json(model, rep);
    j["verdict"] = verdict;
    if (chk)
      j["certificate_check"] = {{"valid", chk->valid}, {"min_eig_Z", chk->min_eig_Z}, {"max_CZ", chk->max_CZ},
                                {"min_eig_sum", chk->min_eig_sum}, {"tolerance", chk->tolerance},
                                {"message", chk->message}};
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  print_model(std::cout, model);
  print_detectability(std::cout, model, rep);
  if (chk && chk->valid)
    std::cout << "Verdict: INFEASIBLE - no observer with a common Lyapunov matrix exists for this sensor set "
              << "(alpha = " << fmt(rep.alpha) << "); certificate re-checked: " << chk->message << "\n";
  else if (chk)
    std::cout << "Verdict: undecided - the proposed certificate did not re-check (" << chk->message
              << "); `tsobs design` decides\n";
  if (!o.write_quotient.empty()) std::cout << "Quotient model written to " << o.write_quotient << "\n";
  return kExitOk;
}

}  // namespace

Runner add_analyze(CLI::App& app) {
  auto o = std::make_shared<AnalyzeOptions>();
  app.add_option("MODEL", o->model_path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
  app.add_flag("--json", o->json, "Print one JSON object instead of the text report");
  app.add_option("--alpha", o->alpha, "Decay rate: modes with Re(lambda) >= -alpha must be observable")
      ->check(finite_number("the decay rate alpha", 0.0, false));
  app.add_option("--write-quotient", o->write_quotient,
                 "Write the observable quotient model (general T-S model file) to this path");
  return [o] { return run_analyze(*o); };
}

}  // namespace tsobs::cli
