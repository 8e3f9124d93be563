// The design pipeline (docs/design.md §9): each outcome from a model whose answer is known — the
// paper's set-up (a re-checked detectability certificate, no solve), the encoder set-up (verified,
// with the β the domain requires), a run stopped by its iteration limit (never a design, even
// where its point verifies) — and bad settings refused before any work.

#include "tsobs/model/model_file.hpp"
#include "tsobs/model/parameters.hpp"
#include "tsobs/pipeline/design_pipeline.hpp"
#include "tsobs/pipeline/robustness.hpp"
#include "tsobs/verify/lmi_certificate.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>

using namespace tsobs;
using Catch::Matchers::Contains;

namespace {

TSModel example(const std::string& name) {
  return load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/" + name + ".json");
}

pipeline::Settings lipschitz_max_beta() {
  pipeline::Settings s;
  s.design.condition = Condition::Lipschitz;
  s.design.objective = synth::Objective::MaxBeta;
  // A short β search: its lower estimate is not what these tests check.
  s.beta.max_evaluations = 200;
  return s;
}

}  // namespace

TEST_CASE("pipeline: default settings are valid, bad ones are refused before any work", "[unit][pipeline]") {
  CHECK_NOTHROW(pipeline::Settings{}.validate());
  pipeline::Settings s;
  s.backend = "no-such-backend";
  CHECK_THROWS_AS(s.validate(), std::invalid_argument);
  s = {};
  s.solver.time_limit_s = std::nan("");
  CHECK_THROWS_AS(s.validate(), std::invalid_argument);
  s = {};
  s.design.epsilon = -1.0;
  CHECK_THROWS_AS(s.validate(), std::invalid_argument);
  // A condition without the data it needs: structured on a model without a mismatch channel.
  s = {};
  s.design.condition = Condition::Structured;
  s.design.objective = synth::Objective::MaxBeta;
  CHECK_THROWS_AS(pipeline::run_design(example("two-rule"), s), std::invalid_argument);
}

TEST_CASE("pipeline: auto is the barrier for every objective", "[unit][pipeline]") {
  synth::DesignSettings d;
  CHECK(pipeline::resolve_backend("auto", d) == "barrier");
  d.objective = synth::Objective::MaxAlpha;
  CHECK(pipeline::resolve_backend("auto", d) == "barrier");
  CHECK(pipeline::resolve_backend("nlopt", d) == "nlopt");
}

TEST_CASE("pipeline: max-alpha brackets the exact supremum with a certified interval", "[unit][pipeline]") {
  // tests/hard/edge-alpha.json: x1 is unobservable with eigenvalue −0.7, so α* = 0.7 exactly
  // (with or without bounds: P = diag(1, p2) with p2 large reaches any α < 0.7).
  const TSModel model = load_model_file(std::string(TSOBS_SOURCE_DIR) + "/tests/hard/edge-alpha.json");
  for (const bool lifted : {false, true}) {
    pipeline::Settings s;
    s.design.condition = Condition::Nominal;
    s.design.objective = synth::Objective::MaxAlpha;
    if (lifted) s.design.bound_p = s.design.bound_w = std::nullopt;
    const pipeline::Result r = pipeline::run_design(model, s);
    INFO("bounds lifted: " << lifted << "; " << r.message);
    REQUIRE(r.verified());
    REQUIRE(r.interval);
    CHECK(r.interval->units == "alpha");
    CHECK(r.interval->lower == r.gains->alpha);
    // Certified on both sides: the verified design below, a re-checked refutation above.
    CHECK(r.interval->lower < 0.7);
    CHECK(r.interval->upper >= 0.7);
    CHECK(r.interval->relative_width <= s.optimal_width);
    // Lifted bounds: the refutation is proved for designs within a common K only (every design
    // would need the unbounded directions' coefficients exactly 0), and says so.
    CHECK(r.interval->bounded_subset == lifted);
    CHECK(r.optimality == (lifted ? "optimal within bounds" : "optimal"));
    REQUIRE(r.alpha_search);
    CHECK(r.alpha_search->probes.size() >= 2);
  }
}

TEST_CASE("pipeline: no infeasible verdict below a decay rate that verifies, at any tolerance", "[unit][pipeline]") {
  // At a loose tolerance the barrier's dual point can be far from dual feasible: verify then
  // proves infeasibility only for a common K far below the run's bounds (measured: vanderpol at
  // 0.9·α*, tolerance 1e-2, K ≈ 109 against 1e4). That excludes designs in a smaller set, not
  // the run's problem, so it must not become the verdict.
  for (const auto& [name, cond] : {std::pair<const char*, Condition>{"vanderpol", Condition::Nominal},
                                   {"pendulum", Condition::Nominal}, {"fjrm-z2", Condition::Dmvt}}) {
    const TSModel model = example(name);
    pipeline::Settings s;
    s.design.condition = cond;
    s.design.objective = synth::Objective::MaxAlpha;
    const pipeline::Result best = pipeline::run_design(model, s);
    REQUIRE(best.verified());
    const double alpha_star = best.gains->alpha;  // verified: every smaller α has a design
    s.design.objective = synth::Objective::Feasible;
    for (double f : {0.9, 0.99, 0.999})
      for (double tol : {1e-2, 1e-3, 1e-4}) {
        s.design.alpha = f * alpha_star;
        s.solver.tolerance = tol;
        const pipeline::Result r = pipeline::run_design(model, s);
        INFO(name << " alpha " << s.design.alpha << " tolerance " << tol << ": " << r.message);
        CHECK(r.verdict != verify::Verdict::Infeasible);
        if (r.infeasibility && r.infeasibility->proved) CHECK_FALSE(r.infeasibility->covers_own_set);
      }
  }
}

TEST_CASE("pipeline: an infeasible condition is decided by a re-checked dual certificate", "[unit][pipeline]") {
  // The FJRM's structured condition needs ‖P H‖ small while P >= I and H carries 1/Jm: phase 1
  // ends with s* > 0; its dual, re-checked by verify, refutes every design within the bounds.
  pipeline::Settings s = lipschitz_max_beta();
  s.design.condition = Condition::Structured;
  s.compute_beta_required = false;
  const pipeline::Result r = pipeline::run_design(example("fjrm-encoder"), s);
  INFO(r.message);
  CHECK(r.verdict == verify::Verdict::Infeasible);
  REQUIRE(r.infeasibility);
  CHECK(r.infeasibility->proved);
  CHECK(r.infeasibility->margin_lower > 0.0);
  REQUIRE(r.dual_certificate);
  CHECK(r.dual_certificate->purpose == "infeasibility");
  // The certificate alone, re-checked again, says the same.
  CHECK(verify::prove_infeasible(example("fjrm-encoder"), *r.dual_certificate).proved);
  CHECK_FALSE(r.observer_proved);
}

TEST_CASE("pipeline: a verified max-beta optimum comes with its certified interval", "[unit][pipeline]") {
  pipeline::Settings s = lipschitz_max_beta();
  s.compute_beta_required = false;
  const pipeline::Result r = pipeline::run_design(example("fjrm-encoder"), s);
  REQUIRE(r.verified());
  REQUIRE(r.interval);
  CHECK(r.interval->units == "beta");
  CHECK(r.interval->lower == r.gains->beta);
  CHECK(r.interval->upper >= r.interval->lower);
  CHECK(r.interval->relative_width <= s.optimal_width);
  CHECK(r.optimality == "optimal");
  // A run stopped short by its iteration limit is never called optimal.
  s.solver.max_iterations = 12;
  const pipeline::Result stopped = pipeline::run_design(example("fjrm-encoder"), s);
  CHECK(stopped.optimality != "optimal");
}

TEST_CASE("pipeline: the paper's sensor is decided by the detectability certificate, without a solve",
          "[unit][pipeline]") {
  const pipeline::Result r = pipeline::run_design(example("fjrm-paper"), lipschitz_max_beta());
  CHECK(r.outcome == pipeline::Outcome::NotDetectable);
  CHECK(r.verdict == verify::Verdict::Infeasible);
  REQUIRE(r.detectability_check);
  CHECK(r.detectability_check->valid);
  CHECK(r.run.result.status == synth::SolveStatus::NotRun);
  CHECK_FALSE(r.gains);
  CHECK_FALSE(r.observer_proved);
}

TEST_CASE("pipeline: the encoder set-up is verified, with beta_required and the verdict in the gains file",
          "[unit][pipeline]") {
  const TSModel model = example("fjrm-encoder");
  const pipeline::Result r = pipeline::run_design(model, lipschitz_max_beta());
  CHECK(r.outcome == pipeline::Outcome::Decided);
  CHECK(r.finished);
  CHECK(r.backend == "barrier");
  REQUIRE(r.verified());
  REQUIRE(r.gains);
  CHECK(r.gains->verdict == "verified");
  // The β search ran: a certified upper bound at least its attained lower estimate.
  REQUIRE(r.beta_bound);
  CHECK(std::isfinite(r.beta_required));
  CHECK(r.beta_required >= r.beta_required_lower);
  CHECK(r.gains->beta_required == r.beta_required);
  // β* is four decades short of the domain's β: the LMI is verified, the observer is not proved.
  CHECK(r.gains->beta < r.beta_required);
  CHECK_FALSE(r.observer_proved);
  // The gains file as the pipeline returns it is what verify proves again from the file alone.
  const verify::Certificate again = verify::certify(model, *r.gains);
  CHECK(again.verdict == verify::Verdict::Verified);
}

TEST_CASE("pipeline: the beta search ends where it decides the guarantee, with the verdict of the full search",
          "[unit][pipeline]") {
  const TSModel model = example("fjrm-encoder");
  pipeline::Settings s = lipschitz_max_beta();
  s.beta = synth::BetaBoundSettings{};  // the default budget: 20000 evaluations
  const pipeline::Result quick = pipeline::run_design(model, s);
  s.full_beta_search = true;
  const pipeline::Result full = pipeline::run_design(model, s);
  REQUIRE(quick.beta_bound);
  REQUIRE(full.beta_bound);
  // β* ≈ 0.106 against a domain that needs ≈ 445: the scouting round's estimate decides.
  CHECK_THAT(quick.beta_bound->ended_early, Contains("exceeds beta*"));
  CHECK(full.beta_bound->ended_early.empty());
  CHECK(quick.beta_bound->evaluations < full.beta_bound->evaluations);
  CHECK(quick.beta_required_lower <= full.beta_required_lower);
  CHECK(quick.beta_required_lower > quick.gains->beta);
  // Everything the verdict rests on is the same.
  CHECK(quick.beta_required == full.beta_required);
  CHECK(quick.verdict == full.verdict);
  CHECK(quick.observer_proved == full.observer_proved);
  CHECK(quick.gains->beta == full.gains->beta);
  // Reproducible: the search waits for β*, so thread timing cannot change where it ends.
  s.full_beta_search = false;
  const pipeline::Result again = pipeline::run_design(model, s);
  CHECK(again.beta_required_lower == quick.beta_required_lower);
  CHECK(again.beta_bound->evaluations == quick.beta_bound->evaluations);
}

TEST_CASE("pipeline: the robustness margins do not depend on the thread count", "[unit][pipeline][robustness]") {
  // The FJRM (rebuilt in C++) and a plant file (rebuilt through GiNaC, one rebuild at a time).
  for (const char* name : {"fjrm-encoder", "vanderpol"}) {
    const TSModel model = example(name);
    pipeline::Settings s;
    s.design.condition = Condition::Nominal;
    s.compute_beta_required = false;
    const pipeline::Result r = pipeline::run_design(model, s);
    REQUIRE(r.verified());
    pipeline::RobustnessSettings one, two;
    one.threads = 1;
    two.threads = 2;
    const pipeline::Robustness a = pipeline::parameter_robustness(model, *r.gains, s.certify, one);
    const pipeline::Robustness b = pipeline::parameter_robustness(model, *r.gains, s.certify, two);
    INFO(name);
    REQUIRE_FALSE(a.parameters.empty());
    CHECK(a.complete);
    CHECK(b.complete);
    CHECK(a.proofs == b.proofs);
    REQUIRE(a.parameters.size() == b.parameters.size());
    for (std::size_t i = 0; i < a.parameters.size(); ++i) {
      const pipeline::ParameterMargin &p = a.parameters[i], &q = b.parameters[i];
      INFO(p.name);
      CHECK(p.name == q.name);
      CHECK(p.down == q.down);
      CHECK(p.up == q.up);
      CHECK(p.down_reason == q.down_reason);
      CHECK(p.up_reason == q.up_reason);
      // The ends a plain bisection of [0, max_relative] finds (the search's grid is that one's),
      // computed here with with_parameter and a full certify of each point.
      verify::CertifySettings other;
      other.other_model = true;
      auto proved_at = [&](double rel) {
        try {
          return verify::certify(with_parameter(model, p.name, p.value * (1.0 + rel)), *r.gains, other).verdict ==
                 verify::Verdict::Verified;
        } catch (const std::invalid_argument&) {  // the model cannot be rebuilt there (an inertia of 0)
          return false;
        }
      };
      for (const int dir : {-1, +1}) {
        double lo = 0.0, hi = one.max_relative;
        if (proved_at(dir * hi)) {
          lo = hi;
        } else {
          for (int k = 0; k < one.bisection_steps; ++k) {
            const double mid = 0.5 * (lo + hi);
            (proved_at(dir * mid) ? lo : hi) = mid;
          }
        }
        CHECK((dir < 0 ? p.down : p.up) == lo);
      }
    }
  }
}

TEST_CASE("pipeline: a run stopped by its iteration limit is not a design, even where its point verifies",
          "[unit][pipeline]") {
  pipeline::Settings s = lipschitz_max_beta();
  s.compute_beta_required = false;
  s.solver.max_iterations = 5;  // far short of the ~20 the FJRM needs
  const pipeline::Result r = pipeline::run_design(example("fjrm-encoder"), s);
  CHECK(r.run.result.status == synth::SolveStatus::IterationLimit);
  CHECK_FALSE(r.finished);
  CHECK(r.outcome == pipeline::Outcome::Stopped);
  CHECK(r.verdict == verify::Verdict::Inconclusive);
  CHECK_THAT(r.message, Contains("stopped"));
  REQUIRE(r.gains);
  CHECK(r.gains->verdict == "inconclusive");
  // Without the search, only the model's own closed-form bound is recorded.
  CHECK_FALSE(r.beta_bound);
}

TEST_CASE("pipeline: certify_run decides a point made elsewhere", "[unit][pipeline]") {
  const TSModel model = example("two-rule");
  synth::DesignSettings d;
  const synth::DesignRun run = synth::solve_design(model, d, "barrier");
  REQUIRE(run.has_design);
  const pipeline::Certified c = pipeline::certify_run(model, d, run);
  CHECK(c.certificate.verdict == verify::Verdict::Verified);
  CHECK(c.gains.verdict == "verified");
  // A tampered point: the gains reversed and scaled by 1e6. −He(P G C) then becomes a huge
  // +He(P G C) term, indefinite or (for P G ∝ Cᵀ) positive semidefinite with C's direction
  // positive: the block cannot stay negative definite whatever the design was.
  synth::DesignRun bad = run;
  for (Mat& G : bad.design.G) G *= -1e6;
  const pipeline::Certified cb = pipeline::certify_run(model, d, bad);
  CHECK(cb.certificate.verdict != verify::Verdict::Verified);
  CHECK(cb.gains.verdict == verify::to_string(cb.certificate.verdict));
}
