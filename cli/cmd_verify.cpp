// tsobs verify MODEL GAINS [--json]: the solver-independent certificate of docs/design.md §6.
// Exit 0 verified, 1 not verified, 2 bad input (another model's gains, corrupt file, ...).
#include "commands.hpp"
#include "design_options.hpp"
#include "print.hpp"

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
  std::string against;
};

int run_verify(const VerifyOptions& o) {
  const TSModel model = load_model_file(o.model_path);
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
  }
  return c.verdict == verify::Verdict::Verified ? kExitOk : kExitNotVerified;
}

}  // namespace

Runner add_verify(CLI::App& app) {
  auto o = std::make_shared<VerifyOptions>();
  add_model_and_gains(app, o->model_path, o->gains_path);
  app.add_flag("--json", o->json, "Print one JSON object");
  app.add_option("--combinations", o->combinations, "Random convex combinations of the rules to check")
      ->check(integer_at_least("the number of combinations", 0));
  app.add_option("--seed", o->seed, "Seed of the random combinations")->check(integer_at_least("the seed", 0));
  app.add_option("--against", o->against,
                 "Re-prove the gains (designed for MODEL) on this other model file, e.g. the plant with changed "
                 "parameters; its fingerprint may differ")
      ->check(CLI::ExistingFile);
  return [o] { return run_verify(*o); };
}

}  // namespace tsobs::cli
