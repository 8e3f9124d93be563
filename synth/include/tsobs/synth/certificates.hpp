#pragma once
// A run's dual point as a dual certificate candidate (docs/design.md §6.3): the barrier's
// multipliers of the rule blocks and of the design set's bounds, mapped onto the condition's
// blocks (tsobs/model/certificate_file.hpp). synth only proposes: verify re-checks every claim
// from the model and the certificate alone.

#include "tsobs/model/certificate_file.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/synth/design.hpp"

#include <optional>
#include <string>

namespace tsobs::synth {

/// What the certificate is for.
enum class CertificatePurpose {
  /// No design: the system of the run's condition (α, β as set; β free for max-beta) has no
  /// solution with margin > 0. From phase 1's dual (Infeasible) or phase 2's of the margin
  /// objective (t* >= 0).
  Infeasibility,
  /// A bound on the optimum of the run's objective (γ, β² or the margin t): phase 2's dual.
  ObjectiveBound,
};

/// The candidate from run.result.dual, or nullopt when the run has none (no dual point, a
/// bilinear max-alpha problem, a reduced run whose elimination dropped a rule block). A reduced
/// run's rule multipliers are mapped to the full blocks, Z = N_V Z_r N_Vᵀ (docs/design.md §4
/// "The dual side"). For Infeasibility with a free γ
/// (lipschitz max-beta) the multipliers of γ's block −γI are set to zero (exactly): the claim
/// must hold for every γ >= 0, and phase 1's dual has them at rounding level anyway.
std::optional<LmiCertificate> dual_certificate(const TSModel& model, const DesignSettings& settings,
                                               const DesignRun& run, CertificatePurpose purpose);

}  // namespace tsobs::synth
