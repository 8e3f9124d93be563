#pragma once
// Solver-independent certification (docs/design.md §6). Takes a model and a gains file only: it
// rebuilds every block of the recorded condition from the model and the recovered G_i (never
// the solver's W_i), and proves negativity with a rounding-aware Cholesky test (Rump 2006).
// This file must never include anything from synth/.

#include "tsobs/model/detectability.hpp"
#include "tsobs/model/gains_file.hpp"
#include "tsobs/model/ts_model.hpp"

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace tsobs::verify {

enum class Verdict { Verified, Infeasible, Inconclusive };
const char* to_string(Verdict v);

struct CertifySettings {
  /// Random convex combinations of the rules checked for max Re eig(Σ h_i (A_i − G_i C)).
  int random_combinations = 200;
  std::uint64_t seed = 1;
  /// A margin must exceed this many times the proof bound to count as "beyond rounding".
  double margin_factor = 10.0;
  /// The model is not the one the gains were designed for (`tsobs verify --against`, the
  /// robustness check): its fingerprint may differ, and the gains file's β_req record — the
  /// other model's — is not used; only the model's own certified bounds are.
  bool other_model = false;
  /// When the design is not verified, look for a certificate of infeasibility (the detectability
  /// obstruction). A caller that only asks "proved or not" (the robustness search) sets this
  /// false: the verdict is then "inconclusive" where it could have been "infeasible".
  bool seek_infeasibility = true;
  /// Only the verdict and the guarantee are asked (the robustness search, hundreds of re-proofs):
  /// the block checks stop at the first block that fails (the verdict is then not "verified",
  /// whatever the rest), and the eigenvalues of the error dynamics, information only, are not
  /// computed (NaN). The verdict is the same as without it; `blocks` and `margin` may then cover
  /// only the blocks checked.
  bool verdict_only = false;
  void validate() const;
};

struct BlockCheck {
  std::string name;        ///< "rule 3", "vertex 2", "P > 0"
  double lambda_max = 0.0; ///< largest eigenvalue of the rebuilt block (should be < 0)
  double proof_bound = 0.0;///< rounding bound: construction error + Rump's Cholesky shift
  bool proved = false;     ///< Cholesky of −M − c I succeeded with c >= proof_bound
};

/// What certify() found. The blocks are rebuilt from P̃ = (P + Pᵀ)/2 and the stored G_i (W_i =
/// P̃G_i formed by the verifier); proof_bound of a block = ‖construction error‖ bound + Rump shift.
struct Certificate {
  Verdict verdict = Verdict::Inconclusive;
  std::string message = "certify() was not called.";
  double margin = 0.0;          ///< min over blocks of −λ_max
  double proof_bound = 0.0;     ///< max over blocks of the proof bound
  std::vector<BlockCheck> blocks;
  double max_real_eig_rules = 0.0;        ///< max_i max Re eig(A_i − G_i C)
  double max_real_eig_combinations = 0.0; ///< over random convex combinations
  /// Whether the proof covers the observer on the domain (not only the LMI): false for
  /// `nominal` with unmeasured premises, or β* < β_req; `guarantee` says why.
  bool covers_observer = false;
  std::string guarantee;
  /// The required β the guarantee compared β* with (lipschitz, structured): tsobs's certified
  /// bound, or the model file's given one when only that one is covered (then listed in
  /// `assumptions`); NaN when none is known or the condition has no β.
  double beta_required = std::numeric_limits<double>::quiet_NaN();
  /// Numbers of the model the proof of the observer rests on that tsobs could neither prove nor
  /// contradict (Provenance::Given in ts_model.hpp: a beta_required, mismatch.beta or
  /// jacobian_vertices typed into the model file). With covers_observer and a non-empty list the
  /// observer is "proved, assuming ..." — never plainly proved (observer_proved()).
  std::vector<std::string> assumptions;
  /// covers_observer without assumptions: the only state reported as "PROVED".
  bool observer_proved() const { return covers_observer && assumptions.empty(); }
  /// "PROVED", "proved, assuming <a>; <b>" or "NOT proved": the guarantee's headline.
  std::string headline() const;
};

/// Certifies a gains file against a model. Throws GainsFileError when the gains file does not
/// belong to the model (fingerprint, dimensions) — a bad input, not a verdict.
Certificate certify(const TSModel& model, const GainsFile& gains, const CertifySettings& settings = {});

/// Re-checks a dual certificate of infeasibility (Z_i ⪰ 0, C Z_i = 0, Σ_i (A_i Z_i + Z_i A_iᵀ +
/// 2αZ_i) ⪰ 0, Σ tr Z_i > 0) with tolerances derived from machine epsilon and the data's norms:
/// τ = 64·n·u·Σ_i (2‖A_i‖_F + 2α + ‖C‖_F)‖Z_i‖_F for |C Z_i| and the sum's eigenvalue, and
/// 64·n·u·‖Z_i‖_F for Z_i's eigenvalues (u = 2⁻⁵³). Malformed certificates give valid = false.
struct CertificateCheck {
  bool valid = false;
  std::string message;
  double min_eig_Z = 0.0;
  double max_CZ = 0.0;
  double min_eig_sum = 0.0;
  double tolerance = 0.0;
};
CertificateCheck check_infeasibility_certificate(const std::vector<Mat>& A, const Mat& C,
                                                 const InfeasibilityCertificate& cert);

/// Rump-style proof that a symmetric matrix S is positive definite: floating-point Cholesky of
/// S − c I with c = γ_{n+1}/(1 − γ_{n+1})·(1 + u)·tr(S) + u·max s_ii + underflow term
/// + extra_error_bound (Rump, BIT 46 (2006) 433–452; derivation in certify.cpp), u = 2⁻⁵³.
/// A success proves that every symmetric S' with ‖S' − S‖₂ <= extra_error_bound is positive
/// definite. Returns the shift c used (>= 0), or −1 when the test fails (also for a non-finite,
/// not exactly symmetric, or non-positive-diagonal S). Throws std::invalid_argument for a
/// non-square S or a negative / non-finite extra_error_bound.
double prove_positive_definite(const Mat& S, double extra_error_bound = 0.0);

}  // namespace tsobs::verify
