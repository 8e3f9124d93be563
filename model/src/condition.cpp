// The table of design conditions (condition.hpp).
#include "tsobs/model/condition.hpp"

#include <array>
#include <stdexcept>

namespace tsobs {
namespace {

constexpr std::array<ConditionInfo, 4> kConditions{{
    {Condition::Nominal, "nominal", "He(P A_i - W_i C) + 2 alpha P < 0",
     /*has_beta=*/false, /*common_gain=*/false, /*on_jacobian_vertices=*/false, /*needs_mismatch=*/false,
     /*scaling_exact=*/true, ObserverCoverage::MeasuredPremises,
     "the observer when the premises are measured; otherwise only the local error dynamics"},
    {Condition::Lipschitz, "lipschitz",
     "[He(P A_i - W_i C) + 2 alpha P + I, P; P, -gamma I] < 0, beta = gamma^(-1/2) (Eq 34)", true, false, false,
     false, false, ObserverCoverage::BetaBound,
     "the observer when the tolerable beta* covers the certified beta_required of the domain (Eq 35)"},
    {Condition::Structured, "structured", "[He(P A_i - W_i C) + 2 alpha P + beta^2 E'E, P H; H'P, -I] < 0", true,
     false, false, true, true, ObserverCoverage::BetaBound,
     "the observer when the tolerable beta* covers the certified bound of ||phi|| / ||E e|| on the domain"},
    {Condition::Dmvt, "dmvt", "He(P J_v - W C) + 2 alpha P < 0 over the Jacobian vertices (common gain)", false,
     true, true, false, true, ObserverCoverage::JacobianBox,
     "the observer while plant and estimate stay in the domain the Jacobian box was built on"},
}};

}  // namespace

std::span<const ConditionInfo> conditions() { return kConditions; }

const ConditionInfo& condition_info(Condition c) {
  for (const ConditionInfo& i : kConditions)
    if (i.id == c) return i;
  throw std::logic_error("condition_info: condition missing from the table");
}

const char* to_string(Condition c) { return condition_info(c).name; }

std::string condition_names() {
  std::string s;
  for (std::size_t k = 0; k < kConditions.size(); ++k)
    s += std::string(k == 0 ? "" : (k + 1 == kConditions.size() ? " or " : ", ")) + kConditions[k].name;
  return s;
}

Condition parse_condition(const std::string& name) {
  for (const ConditionInfo& i : kConditions)
    if (name == i.name) return i.id;
  throw std::invalid_argument("unknown condition '" + name + "' (expected " + condition_names() + ")");
}

}  // namespace tsobs
