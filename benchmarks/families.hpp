#pragma once
// The benchmark's problem families (docs/design.md §8), written as model files so that every
// measured run starts from "model in" (a file) and ends with "verified gains out".
//
//   fjrm-z2        FJRM, exact 2-rule model (premise z), encoder + velocity y = (x1, x4)
//   fjrm-paper16   FJRM, the paper's 16 rules (Table 2), same sensors
//   synthetic      n = 6, m = 1, p_out = 2, P independent premises z_j ∈ [−1, 1], r = 2^P rules:
//                    A_i = A0 + (δ/P) Σ_j s_ij ΔA_j,  s_ij = +1 (Big) / −1 (Small) per Table 2's
//                    bit order, δ = 0.5, ‖ΔA_j‖₂ = 1, A0 = −I + skew + small nilpotent part
//                    (Hurwitz, max Re eig(A0) < −0.5 checked).
//                  The 1/P scaling keeps every vertex within ‖A_i − A0‖₂ <= δ for all r, so the
//                  lipschitz max-beta optimum is bounded and of the same order for every r; the
//                  ΔA_j are drawn from per-premise streams, so row P+1 extends row P (nested).
//
// Random numbers: std::mt19937_64 (its output sequence is fixed by the standard) with our own
// Box–Muller, because std::normal_distribution differs between standard libraries.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace tsobs::bench {

/// Model-file JSON of the FJRM with y = (x1, x4); premise_set "z2" or "paper16".
nlohmann::json fjrm_model_json(const std::string& premise_set);

/// Model-file JSON of the FJRM twist model q = (x1 − x2, x2 − x3, x4, x5, x6) with the paper's
/// sensor y = x4 (as examples/fjrm-twist.json: the observable quotient, docs/design.md §2);
/// premise_set "z2" or "paper16". Used by the max-alpha rows (alpha.hpp).
nlohmann::json fjrm_twist_model_json(const std::string& premise_set);

/// Model-file JSON (general T-S form) of the synthetic family with `premises` premises
/// (2^premises rules), seeded. Throws std::invalid_argument for premises outside [1, 20].
nlohmann::json synthetic_model_json(int premises, std::uint64_t seed);

/// One paragraph describing the families, for the results README.
std::string family_description();

}  // namespace tsobs::bench
