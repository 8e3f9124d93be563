// The α search's warm starts (synth/max_alpha.hpp, AlphaSearchSettings::warm_weight): a probe
// started from the nearest earlier probe's point must classify α as a probe from the default
// start does, so the two searches bracket the same α*; the weight is validated.

#include "tsobs/model/model_file.hpp"
#include "tsobs/synth/design.hpp"
#include "tsobs/synth/max_alpha.hpp"
#include "tsobs/verify/certify.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>

using namespace tsobs;

namespace {

TSModel example(const std::string& name) {
  return load_model_file(std::string(TSOBS_SOURCE_DIR) + "/examples/" + name + ".json");
}

}  // namespace

TEST_CASE("alpha search: warm-started probes bracket the same decay rate as cold ones", "[problem][max-alpha]") {
  for (const auto& [name, cond] : {std::pair<const char*, synth::Condition>{"fjrm-z2", synth::Condition::Nominal},
                                   {"fjrm-z2", synth::Condition::Dmvt},
                                   {"vanderpol", synth::Condition::Nominal},
                                   {"two-rule", synth::Condition::Lipschitz}}) {
    const TSModel m = example(name);
    synth::DesignSettings s;
    s.condition = cond;
    s.objective = synth::Objective::MaxAlpha;
    if (cond == synth::Condition::Lipschitz) s.beta = 0.01;
    synth::AlphaSearchSettings cold;
    cold.warm_weight = 1.0;
    synth::AlphaSearchSettings warm;  // the default
    REQUIRE(warm.warm_weight < 1.0);
    const synth::AlphaSearch a = synth::search_max_alpha(m, s, "barrier", {}, cold);
    const synth::AlphaSearch b = synth::search_max_alpha(m, s, "barrier", {}, warm);
    INFO(name << " " << to_string(cond) << ": cold " << a.message << "; warm " << b.message);
    REQUIRE(a.design.has_design);
    REQUIRE(b.design.has_design);
    REQUIRE(std::isfinite(a.alpha_hi));
    REQUIRE(std::isfinite(b.alpha_hi));
    // Each search's feasible end lies below the other's refuted end: the brackets overlap.
    // (No tolerance: a feasible probe has a point with margin ε at its α, a refuted one a dual
    // point with t* − gap > ε; both hold exactly for the same α* unless a solver claim is wrong.)
    CHECK(a.alpha_lo < b.alpha_hi);
    CHECK(b.alpha_lo < a.alpha_hi);
    // Both closed to the search's tolerance.
    CHECK(b.alpha_hi - b.alpha_lo <= warm.rel_tol * b.alpha_lo);
    // The warm search's design verifies on its own.
    const GainsFile g = synth::to_gains_file(m, s, b.design);
    CHECK(verify::certify(m, g).verdict == verify::Verdict::Verified);
  }
}

TEST_CASE("alpha search: warm_weight outside 0 < w <= 1 is refused", "[unit][max-alpha]") {
  synth::AlphaSearchSettings s;
  CHECK_NOTHROW(s.validate());
  for (double w : {0.0, -0.5, 1.5, std::nan("")}) {
    s.warm_weight = w;
    CHECK_THROWS_AS(s.validate(), std::invalid_argument);
  }
  s.warm_weight = 1.0;
  CHECK_NOTHROW(s.validate());
}
