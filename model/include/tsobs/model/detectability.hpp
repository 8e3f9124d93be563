#pragma once
// Detectability of a T-S model (docs/design.md §2): PBH per rule, the common unobservable subspace
// of all rules, the rules restricted to it, the observable quotient model, and a candidate
// dual certificate (Z_i) proving that no common-P observer exists.
//
// Numerics: ranks come from SVDs with the tolerance
//   tol = max(rows, cols) · ε_mach · σ_max · tolerance_factor,
// never from the rank of the observability matrix.

#include "tsobs/model/ts_model.hpp"

#include <complex>
#include <optional>
#include <string>
#include <vector>

namespace tsobs {

struct DetectabilitySettings {
  /// Modes with Re λ >= -alpha must be observable (α = decay rate asked of the observer).
  double alpha = 0.0;
  /// Multiplies the SVD rank tolerance max(m, n)·ε·σ_max. 1e3 absorbs the rounding of
  /// eigenvector computations on matrices with entries spanning a few decades.
  double tolerance_factor = 1e3;
  void validate() const;
};

/// One unobservable mode of one rule (PBH: rank [A − λI; C] < n).
struct UnobservableMode {
  int rule = 0;                    ///< 0-based
  std::complex<double> eigenvalue;
  Eigen::VectorXcd eigenvector;    ///< A v = λ v, C v = 0 (normalised)
  bool undetectable = false;       ///< Re λ >= -alpha
};

/// A dual certificate of infeasibility of He(P A_i − W_i C) + 2αP ≺ 0, P ≻ 0 (docs/design.md §2, §6.3):
/// Z_i ⪰ 0, C Z_i = 0, Σ_i (A_i Z_i + Z_i A_iᵀ + 2α Z_i) ⪰ 0, Σ_i tr Z_i > 0.
/// (Then Σ_i tr((He(P A_i − W_i C) + 2αP) Z_i) = tr(P Σ_i(...)) >= 0, a contradiction.)
/// The same certificate refutes `lipschitz` and `structured` (their (1,1) blocks add a PSD term)
/// and, with the Jacobian vertices as the A_i, `dmvt`.
struct InfeasibilityCertificate {
  std::vector<Mat> Z;    ///< one per rule (or per Jacobian vertex)
  double alpha = 0.0;
  std::string reason;    ///< e.g. "x1 + x2 + x3: common offset, eigenvalue 0, unobservable from x4"
};

struct DetectabilityReport {
  double alpha = 0.0;                   ///< the decay rate α the analysis was made for
  /// True when (i) every rule (A_i, C) is α-detectable by PBH and (ii) on the common
  /// unobservable subspace V neither any restricted R_i = Vᵀ A_i V nor their average has an
  /// eigenvalue with Re λ >= −α. Necessary for a common-P design (false ⇒ none exists, and a
  /// certificate is attached when one passes its re-check); not sufficient: the LMI decides.
  bool detectable = true;
  /// The rank tolerance actually used: the largest absolute tolerance of all the SVD rank
  /// decisions (PBH, ker C, the subspace iteration); eigenvalues within it of −α count as failing.
  double tolerance = 0.0;
  std::vector<UnobservableMode> modes;  ///< per-rule unobservable modes (PBH)
  Mat common_unobservable_basis;        ///< n × k orthonormal basis of V (k = 0 when none)
  /// Eigenvalues of each A_i restricted to V (k of them per rule).
  std::vector<Eigen::VectorXcd> restricted_eigenvalues;
  /// Eigenvalues of the average restricted rule (1/r)Σ_i Vᵀ A_i V (k of them; empty when k = 0).
  /// One with Re >= −α means no common P exists even if every rule is detectable.
  Eigen::VectorXcd mean_restricted_eigenvalues;
  /// max_i ‖A_i‖₂, the scale of the rank tolerances of the subspace iteration.
  double data_scale = 0.0;
  /// Human-readable description of V's basis in the state names ("x1 + x2 + x3 move together").
  std::vector<std::string> basis_descriptions;
  /// T (n−k × n) with ker T = V, and T⁺; quotient A_q,i = T A_i T⁺, B_q,i = T B_i, C_q = C T⁺.
  Mat quotient_T;
  Mat quotient_T_pinv;
  /// A candidate certificate when no common-P design exists (see InfeasibilityCertificate).
  std::optional<InfeasibilityCertificate> certificate;
  /// Why no certificate is attached although detectable is false (empty otherwise).
  std::string certificate_note;
};

/// Full analysis of the rules (A_i, C). Uses the model's state and output names in descriptions.
DetectabilityReport analyze_detectability(const TSModel& model,
                                          const DetectabilitySettings& settings = {});

/// Same analysis for an arbitrary set of system matrices sharing C (e.g. DMVT Jacobian vertices).
DetectabilityReport analyze_detectability(const std::vector<Mat>& A, const Mat& C,
                                          const std::vector<std::string>& state_names,
                                          const std::vector<std::string>& output_names,
                                          const DetectabilitySettings& settings = {});

/// The full human-readable account of what is unobservable, one line per finding, in the
/// model's state and output names (rules numbered from 1, as in the paper's Table 2), e.g.
/// "x1 + x2 + x3: common offset, eigenvalue 0 in all 16 rules, unobservable from x4".
/// Per-rule modes outside V get their own lines. Only the model's names are used, so a report
/// made from other matrices of the model (e.g. its Jacobian vertices) can be described too.
/// Throws std::invalid_argument when the report's dimensions do not match the model's names.
std::string describe_unobservable(const DetectabilityReport& report, const TSModel& model);

/// The observable quotient model (exact because A_i V ⊆ V). Premises, domain and plant are
/// dropped unless the caller maps them; state names are "q1".."q(n-k)".
TSModel quotient_model(const TSModel& model, const DetectabilityReport& report);

}  // namespace tsobs
