// tsobs verify MODEL GAINS [--sample-time TS [--method euler|rk4]] [--json]: the solver-independent
// certificate of docs/design.md §6, and with --sample-time the sample-period certificate of the
// discrete observer (§12). Exit 0 verified (both, with --sample-time), 1 not verified, 2 bad input
// (another model's gains, corrupt file, ...).
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"
#include "sample_period_report.hpp"

#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/certify.hpp"

#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>

namespace tsobs::cli {
namespace {

struct VerifyOptions {
  std::string model_path, gains_path;
  bool json = false;
  int combinations = 200;
  std::uint64_t seed = 1;
  SampleTimeOptions sampling;
};

int run_verify(const VerifyOptions& o) {
  const TSModel model = load_model_file(o.model_path);
  const GainsFile g = load_gains_file(o.gains_path);
  verify::CertifySettings cs;
  cs.random_combinations = o.combinations;
  cs.seed = o.seed;
  cs.validate();
  const verify::Certificate c = verify::certify(model, g, cs);
  const bool proved = c.verdict == verify::Verdict::Verified && c.covers_observer;
  std::optional<SamplePeriodReport> sp;
  if (o.sampling.sample_time) sp = run_sample_period(model, g, *o.sampling.sample_time, method_of(o.sampling));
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
                        {"blocks", nlohmann::json::array()}};
    for (const auto& b : c.blocks)
      j["blocks"].push_back({{"name", b.name}, {"lambda_max", b.lambda_max}, {"proof_bound", b.proof_bound}, {"proved", b.proved}});
    if (sp) j.update(sample_period_json(*sp));
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "Verify " << o.gains_path << " against " << model.name << " (condition " << g.condition << ", "
              << c.blocks.size() << " blocks rebuilt from P and the recovered G_i)\n";
    int shown = 0;
    for (const auto& b : c.blocks) {
      if (shown++ >= 20) { std::cout << "  ...\n"; break; }
      std::cout << "  " << b.name << ": lambda_max " << fmt(b.lambda_max) << ", rounding bound " << fmt(b.proof_bound, 3)
                << (b.proved ? "  proved" : "  NOT proved") << "\n";
    }
    std::cout << "  max Re eig(A_i - G_i C) = " << fmt(c.max_real_eig_rules)
              << ", over random convex combinations = " << fmt(c.max_real_eig_combinations) << "\n";
    std::cout << "Verdict: " << verify::to_string(c.verdict) << " - " << c.message << "\n";
    std::cout << "Observer guarantee: " << (proved ? "PROVED" : "NOT proved") << " - " << c.guarantee << "\n";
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
                          "search the largest certified period");
  return [o] { return run_verify(*o); };
}

}  // namespace tsobs::cli
