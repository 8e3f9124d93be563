#pragma once
// The design conditions (docs/design.md §3) as one table shared by every module: synth builds
// their LMI blocks, verify rebuilds and proves them (each on its own: verify never includes
// synth), the gains file records them, the command line names them. A new condition is a row
// here, its blocks in synth/src/conditions.cpp, its blocks again in verify/src/certify.cpp.
//
//   nominal     He(P A_i − W_i C) + 2αP ≺ 0,  P ≻ 0
//   lipschitz   [He(P A_i − W_i C) + 2αP + I, P; P, −γI] ≺ 0,  γ = 1/β²   (paper Eq 34)
//   structured  [He(P A_i − W_i C) + 2αP + β²EᵀE, P H; HᵀP, −I] ≺ 0       (Δ = Hφ, ‖φ‖ ≤ β‖Ee‖)
//   dmvt        He(P J_v − W C) + 2αP ≺ 0 for every Jacobian vertex J_v, one common W

#include <span>
#include <string>

namespace tsobs {

enum class Condition { Nominal, Lipschitz, Structured, Dmvt };

/// What a verified LMI of the condition proves about the observer (docs/design.md §3).
enum class ObserverCoverage {
  MeasuredPremises,  ///< the observer, when the premises are measured (ẑ = z); else the local error dynamics only
  BetaBound,         ///< the observer, when the tolerable β* covers the β the domain requires (Eq 35)
  JacobianBox,       ///< the observer, while plant and estimate stay in the domain of the Jacobian box
};

struct ConditionInfo {
  Condition id;
  const char* name;          ///< as on the command line and in gains files
  const char* inequality;    ///< the rule block, in plain text
  bool has_beta;             ///< a mismatch bound β (given, or optimised by max-beta)
  bool common_gain;          ///< one gain for every block (dmvt) instead of one per rule
  bool on_jacobian_vertices; ///< blocks over the Jacobian vertices J_v instead of the rules' A_i
  bool needs_mismatch;       ///< needs the model's mismatch channel H, E
  /// An exact diagonal state scaling x = D x̃ maps a scaled design back to a design of this same
  /// condition (false for lipschitz: Eq 34's ‖Δ‖ ≤ β‖e‖ is a Euclidean norm of x itself).
  bool scaling_exact;
  ObserverCoverage coverage;
  const char* covers;        ///< what its guarantee covers, in one sentence
};

/// Every condition, in a fixed order (nominal, lipschitz, structured, dmvt).
std::span<const ConditionInfo> conditions();
const ConditionInfo& condition_info(Condition c);
const char* to_string(Condition c);
/// Throws std::invalid_argument("unknown condition 'x' (expected nominal, lipschitz, ...)").
Condition parse_condition(const std::string& name);
/// "nominal, lipschitz, structured or dmvt".
std::string condition_names();

}  // namespace tsobs
