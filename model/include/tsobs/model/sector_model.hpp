#pragma once
// The exact T-S model of a plant in quasi-LPV form by the sector-nonlinearity construction
// (Tanaka & Wang 2001, ch. 2; docs/design.md §11):
//
//   x' = A(x) x + B(x) u,   y = C x,   x in the domain box.
//
// Each premise z_j(x) gets a certified range [min_j, max_j] over the domain (interval arithmetic
// with outward rounding and subdivision, range_bound.hpp); every entry of A and B is affine in
// the premises, A(x) = A0 + Σ_j z_j(x) A^(j) (and B likewise), so with the memberships of
// ts_model.hpp the 2^p rules A_i = A0 + Σ_j v_ij A^(j) (v_ij = max_j for Big, min_j for Small,
// Table 2 order) give Σ_i h_i(z(x)) A_i = A(x) exactly on the domain.
//
// The premises are either chosen automatically — each distinct non-constant entry of A(x) and
// B(x) is one premise, the plain construction — or declared in the plant file (named
// expressions of the states, the entries then written in them, which is how the built-in FJRM's
// paper16 model is written as a plant file, docs/design.md §11).
//
// From the same expressions: the plant f = A(x)x + B(x)u and its Jacobian (symbolic derivatives)
// for simulation and dmvt, the element-wise Jacobian box over the domain (certified) and its
// vertices, and the premises' certified Lipschitz constants for the β bound (synth/beta_bound).

#include "tsobs/model/range_bound.hpp"
#include "tsobs/model/ts_model.hpp"

#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace tsobs {

/// A plant file's content, before the construction. Expression texts are as written; a number
/// of the file is its shortest round-trip text.
struct QuasiLpvPlant {
  std::vector<std::string> states, inputs, outputs;
  std::vector<std::string> parameter_names;
  std::vector<double> parameter_values;
  /// Declared premises (name, expression of the states); empty: each distinct non-constant
  /// entry of A and B is a premise.
  std::vector<std::pair<std::string, std::string>> premises;
  std::vector<std::vector<std::string>> A;  ///< n × n
  std::vector<std::vector<std::string>> B;  ///< n × m
  Mat C;                                     ///< p × n
  Box domain;
  std::optional<Box> input_range;
};

struct SectorSettings {
  /// At most this many premises (2^p rules): more is refused, naming the premises. 12 (4096
  /// rules) keeps the designs of docs/design.md §8's sizes.
  int max_premises = 12;
  /// At most this many non-constant Jacobian entries (2^q dmvt vertices); above it the model
  /// has no Jacobian vertices and dmvt is refused with the reason.
  int max_jacobian_entries = 10;
  /// The certified ranges' search (range_bound.hpp).
  RangeSettings range;
  void validate() const;
};

/// What the construction found, for the reports (`tsobs analyze`).
struct SectorReport {
  struct PremiseRange {
    std::string name, expression;
    Interval certified;
    double sampled_lo = 0.0, sampled_hi = 0.0;
    std::vector<int> depends_on;
    double lipschitz = 0.0;  ///< certified sup ‖∇z_j‖₂ over the domain (+inf: unbounded)
    int boxes = 0;
    bool converged = false;
  };
  std::vector<PremiseRange> premises;
  /// Non-constant Jacobian entries with their certified ranges ("(2,1)" 1-based).
  std::vector<std::pair<std::string, Interval>> jacobian_entries;
  std::string jacobian_note;  ///< why there are no vertices, when there are none
  double range_time_s = 0.0;  ///< time of the certified premise ranges
  double total_time_s = 0.0;  ///< the whole construction
};

/// The sector form behind a T-S model built from a plant file: A(z) = A0 + Σ_j z_j A_dir[j],
/// B(z) = B0 + Σ_j z_j B_dir[j], affine in the premise values z (synth's β bound uses it).
struct SectorForm {
  Mat A0, B0;
  std::vector<Mat> A_dir, B_dir;
  /// Certified sup over the domain of ‖∇z_j(x)‖₂ (+inf when not bounded).
  std::vector<double> premise_lipschitz;
  /// Certified upper bound of the β of Eq 35 on the domain (+inf when a G_j is unbounded):
  /// ‖ Σ_j G_j (|A^(j)| x̄ + |B^(j)| ū) ‖₂, derived in sector_model.cpp.
  double beta_upper = std::numeric_limits<double>::infinity();
  SectorReport report;
  /// The plant file's content it was built from (a perturbed copy rebuilds the model, the
  /// robustness check of docs/design.md §11) and its canonical text (the fingerprint's).
  QuasiLpvPlant source;
  SectorSettings settings;
  std::string canonical;
};

/// The T-S model (rules, premises with expressions, C, domain, input range, plant, Jacobian
/// vertices when bounded). Throws std::invalid_argument whose message starts with the field
/// ("A[1][0]: ..."): bad expressions, an entry unbounded on the domain, too many premises.
TSModel make_sector_model(const QuasiLpvPlant& plant, const SectorSettings& settings = {});


}  // namespace tsobs
