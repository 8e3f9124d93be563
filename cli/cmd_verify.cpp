// tsobs verify MODEL GAINS [--sample-time TS [--method euler|rk4]] [--json]: the solver-independent
// certificate of docs/design.md §6, and with --sample-time the sample-period certificate of the
// discrete observer (§12). Exit 0 verified (both, with --sample-time), 1 not verified, 2 bad input
// (another model's gains, corrupt file, ...).
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"
#include "sample_period_report.hpp"

#include "tsobs/model/certificate_file.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/certify.hpp"
#include "tsobs/verify/lmi_certificate.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <sstream>
#include <memory>

namespace tsobs::cli {
namespace {

struct VerifyOptions {
  std::string model_path, gains_path;
  bool json = false;
  int combinations = 200;
  std::uint64_t seed = 1;
  SampleTimeOptions sampling;
  std::string against;
};

/// `tsobs verify MODEL CERTIFICATE`: the dual certificate re-checked from the model and the file.
int run_verify_certificate(const VerifyOptions& o, const TSModel& model) {
  const LmiCertificate cert = load_certificate_file(o.gains_path);
  nlohmann::json j = {{"file", o.gains_path}, {"kind", "dual_certificate"}, {"purpose", cert.purpose},
                      {"condition", cert.condition}};
  std::ostringstream rep;
  rep << "Verify the dual certificate " << o.gains_path << " against " << model.name << " (condition "
      << cert.condition << ", " << cert.purpose << ", " << cert.Z.size() << " rule-block multipliers)\n";
  bool ok = false;
  if (cert.purpose == "infeasibility") {
    const verify::InfeasibilityProof p = verify::prove_infeasible(model, cert);
    ok = p.proved;
    rep << (p.proved ? "Verdict: infeasible - " : "Verdict: inconclusive - ") << p.message << "\n";
    if (p.proved && !p.covers_own_set)
      rep << "  only for that smaller set: the certificate's own design set (its bounds) is not covered\n";
    j["covers_certificate_bounds"] = p.covers_own_set;
    j["verdict"] = p.proved ? "infeasible" : "inconclusive";
    j["message"] = p.message;
    j["covers"] = p.covers;
    j["all_designs"] = p.all_designs;
    j["margin_lower"] = json_number(p.margin_lower);
    j["bound_k_max"] = json_number(p.bound_k_max);
  } else {
    const verify::ObjectiveBound b = verify::bound_objective(model, cert);
    ok = b.valid;
    rep << (b.valid ? "Bound: " : "No bound: ") << b.message << "\n";
    if (b.valid) {
      if (std::isfinite(b.beta_upper)) rep << "  beta* <= " << fmt(b.beta_upper, 10) << "\n";
      if (std::isfinite(b.margin_lower)) rep << "  every design's max lambda_max >= " << fmt(b.margin_lower, 10) << "\n";
      rep << "  on " << b.covers << "\n";
    }
    j["valid"] = b.valid;
    j["message"] = b.message;
    j["beta_upper"] = json_number(b.beta_upper);
    j["gamma_lower"] = json_number(b.gamma_lower);
    j["max_lambda_lower"] = json_number(b.margin_lower);
    j["covers"] = b.covers;
  }
  if (o.json) std::cout << j.dump(2) << "\n"; else std::cout << rep.str();
  return ok ? kExitOk : kExitNotVerified;
}

int run_verify(const VerifyOptions& o) {
  const TSModel model = load_model_file(o.model_path);
  if (is_certificate_file(o.gains_path)) return run_verify_certificate(o, model);
  const GainsFile g = load_gains_file(o.gains_path);
  verify::CertifySettings cs;
  cs.random_combinations = o.combinations;
  cs.seed = o.seed;
  cs.validate();
  // --against: the gains belong to MODEL (checked), and are re-proved on OTHER's rules.
  TSModel other;
  if (!o.against.empty()) {
    (void)verify::certify(model, g, cs);  // GainsFileError (exit 2) when the gains are not MODEL's
    other = load_model_file(o.against);
    cs.other_model = true;
  }
  const TSModel& target = o.against.empty() ? model : other;
  const verify::Certificate c = verify::certify(target, g, cs);
  const std::string other_fp = o.against.empty() ? "" : model_fingerprint(other);
  const bool proved = c.verdict == verify::Verdict::Verified && c.observer_proved();
  std::optional<SamplePeriodReport> sp;
  if (o.sampling.sample_time)
    sp = run_sample_period(target, g, *o.sampling.sample_time, method_of(o.sampling), !o.against.empty());
  if (o.json) {
    nlohmann::json j = {{"verdict", verify::to_string(c.verdict)},
                        {"message", c.message},
                        {"margin", c.margin},
                        {"proof_bound", c.proof_bound},
                        {"max_real_eig", c.max_real_eig_rules},
                        {"max_real_eig_combinations", c.max_real_eig_combinations},
                        {"condition", g.condition},
                        {"alpha", g.alpha},
                        {"beta", json_number(g.beta)},
                        {"beta_required", json_number(g.beta_required)},
                        {"observer_proved", proved},
                        {"guarantee", c.guarantee},
                        {"assumptions", c.assumptions},
                        {"against", o.against.empty() ? nlohmann::json(nullptr) : nlohmann::json(o.against)},
                        {"against_fingerprint", other_fp.empty() ? nlohmann::json(nullptr) : nlohmann::json(other_fp)},
                        {"fingerprint_differs", !other_fp.empty() && other_fp != g.model_fingerprint},
                        {"blocks", nlohmann::json::array()}};
    for (const auto& b : c.blocks)
      j["blocks"].push_back({{"name", b.name}, {"lambda_max", b.lambda_max}, {"proof_bound", b.proof_bound}, {"proved", b.proved}});
    if (sp) j.update(sample_period_json(*sp));
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "Verify " << o.gains_path << " against " << target.name << " (condition " << g.condition << ", "
              << c.blocks.size() << " blocks rebuilt from P and the recovered G_i)\n";
    if (!o.against.empty())
      std::cout << "  --against " << o.against << ": its fingerprint " << other_fp
                << (other_fp == g.model_fingerprint ? " is the gains file's" : " differs from the gains file's " + g.model_fingerprint)
                << " (designed for " << o.model_path << "); the same P and G_i are re-proved on its rules"
                << " with its own certified numbers\n";
    int shown = 0;
    for (const auto& b : c.blocks) {
      if (shown++ >= 20) { std::cout << "  ...\n"; break; }
      std::cout << "  " << b.name << ": lambda_max " << fmt(b.lambda_max) << ", rounding bound " << fmt(b.proof_bound, 3)
                << (b.proved ? "  proved" : "  NOT proved") << "\n";
    }
    std::cout << "  max Re eig(A_i - G_i C) = " << fmt(c.max_real_eig_rules)
              << ", over random convex combinations = " << fmt(c.max_real_eig_combinations) << "\n";
    std::cout << "Verdict: " << verify::to_string(c.verdict) << " - " << c.message << "\n";
    std::cout << "Observer guarantee: " << (c.verdict == verify::Verdict::Verified ? c.headline() : std::string("NOT proved"))
              << " - " << c.guarantee << "\n";
    if (sp) print_sample_period(std::cout, *sp);
  }
  const bool sampled_ok = !sp || sp->at.verdict == verify::Verdict::Verified;
  return c.verdict == verify::Verdict::Verified && sampled_ok ? kExitOk : kExitNotVerified;
}

}  // namespace

Runner add_verify(CLI::App& app) {
  auto o = std::make_shared<VerifyOptions>();
  add_model_and_gains(app, o->model_path, o->gains_path);
  app.add_flag("--json", o->json, "Print one JSON object");
  app.add_option("--combinations", o->combinations, "Random convex combinations of the rules to check")
      ->check(integer_at_least("the number of combinations", 0));
  app.add_option("--seed", o->seed, "Seed of the random combinations")->check(integer_at_least("the seed", 0));
  add_sample_time_options(app, o->sampling,
                          "Also certify the discrete observer at this sample period [s] (docs/design.md §12) and "
                          "search the largest certified period; with --against, on the other model");
  app.add_option("--against", o->against,
                 "Re-prove the gains (designed for MODEL) on this other model file, e.g. the plant with changed "
                 "parameters; its fingerprint may differ")
      ->check(CLI::ExistingFile);
  return [o] { return run_verify(*o); };
}

}  // namespace tsobs::cli
