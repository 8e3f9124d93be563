#pragma once
// Flexible-joint robot manipulator (docs/design.md §1; Electronics 2022, 11, 1569, Eqs 1–14, Table 3).
//
// State x = (θm, θg, θa, ωm, ωg, ωa), input u = τ_input, deflection d = x1 − x2.
//   τ_g = k1 d + sign(d) k2 d² + k3 d³ = z(d) d,   z(d) = k1 + k2|d| + k3 d².
// The T-S model is exact: x' = A(z) x + B u. Where the paper is inconsistent (Eq 36, Eq 16 row 5,
// the garbled L2) we follow Eqs 6–14 and Table 3.

#include "tsobs/model/ts_model.hpp"

#include <string>
#include <vector>

namespace tsobs {

/// Table 3 of the paper, stiffness read as N·m/rad.
struct FjrmParams {
  double Jm = 0.0059;    ///< motor inertia [kg m²]
  double Jg = 0.0201;    ///< gear inertia [kg m²]
  double Ja = 0.00687;   ///< arm inertia [kg m²]
  double k1 = 0.0206;    ///< linear joint stiffness [N m/rad]
  double k2 = 0.02;      ///< quadratic joint stiffness [N m/rad²]
  double k3 = 0.021;     ///< cubic joint stiffness [N m/rad³]
  double Ka = 0.0202;    ///< arm stiffness [N m/rad]
  double Dg = 0.0624;    ///< gear damping [N m s/rad]
  double Da = 0.00988;   ///< arm damping [N m s/rad]
  double Fv = 0.000986;  ///< viscous motor friction [N m s/rad]
  /// Throws std::invalid_argument naming the parameter (non-finite, inertia <= 0, stiffness < 0).
  void validate() const;
};

/// Table 4: x1, x2 ∈ [0, 2π], x3 ∈ [0, π/2], x4, x5, x6 ∈ [0, 60].
Box fjrm_paper_domain();

/// Coordinates of the FJRM model: the full six states, or the twist (observable quotient)
/// model q = (x1 − x2, x2 − x3, x4, x5, x6) of docs/design.md §2.
enum class FjrmCoordinates { Full, Twist };

/// Premise sets: the paper's four entries Q1..Q4 (16 rules) or the single scalar z (2 rules).
enum class FjrmPremises { Paper16, Z2 };

struct FjrmOptions {
  FjrmParams params;
  FjrmCoordinates coordinates = FjrmCoordinates::Full;
  FjrmPremises premises = FjrmPremises::Paper16;
  std::vector<std::string> measured = {"x4"};  ///< sensors by state name (Eq 15: y = x4)
  /// Domain in the full coordinates (Table 4 by default); the twist domain follows from it.
  Box domain = fjrm_paper_domain();
  /// Input range (u = sin πt: [-1, 1]).
  double u_min = -1.0, u_max = 1.0;
};

class FjrmPlant final : public Plant {
 public:
  FjrmPlant(FjrmParams params, FjrmCoordinates coords, FjrmPremises premises);
  int states() const override;
  int inputs() const override { return 1; }
  Vec f(const Vec& x, const Vec& u) const override;
  Mat jacobian(const Vec& x, const Vec& u) const override;
  Vec premises(const Vec& x) const override;
  /// premises() and f() in C, the same expressions in the same order (docs/design.md §12).
  std::optional<PlantCSource> c_source(const CCode& code) const override;
  std::string description() const override {
    return coords_ == FjrmCoordinates::Full ? "the FJRM's nonlinear dynamics (docs/design.md §1)"
                                            : "the FJRM's nonlinear dynamics in twist coordinates (docs/design.md §1)";
  }

  /// z(d) = k1 + k2|d| + k3 d².
  double z(double d) const;
  /// τ_g(d) = z(d) d.
  double joint_torque(double d) const;
  /// τ_g'(d) = k1 + 2 k2 |d| + 3 k3 d².
  double joint_slope(double d) const;
  /// Deflection d = x1 − x2 (full) or q1 (twist).
  double deflection(const Vec& x) const;
  /// A(z) of docs/design.md §1 in the plant's coordinates.
  Mat A_of_z(double z) const;
  Mat B() const;
  const FjrmParams& params() const { return params_; }
  FjrmCoordinates coordinates() const { return coords_; }
  FjrmPremises premise_set() const { return premise_set_; }
  /// The options make_fjrm_model built the model from (rebuilding with a changed parameter is
  /// the robustness check of docs/design.md §11).
  const FjrmOptions& options() const { return options_; }
  void set_options(const FjrmOptions& o) { options_ = o; }

 private:
  FjrmOptions options_;
  FjrmParams params_;
  FjrmCoordinates coords_;
  FjrmPremises premise_set_;
};

/// State names: x1..x6 (full) or d12, d23, x4, x5, x6 (twist).
std::vector<std::string> fjrm_state_names(FjrmCoordinates coords);

/// The twist map T (5 × 6): q = T x = (x1 − x2, x2 − x3, x4, x5, x6). ker T = span(1,1,1,0,0,0),
/// the common angle offset of docs/design.md §2; T A_i = A_q,i T for every rule.
Mat fjrm_twist_matrix();

/// "full"/"twist" and "paper16"/"z2" (the model-file spellings).
const char* to_string(FjrmCoordinates c);
const char* to_string(FjrmPremises p);

/// The exact T-S model of the FJRM: rules in Table 2's order, premises with bounds over the
/// domain's deflection range, C from the measured states, H/E mismatch, DMVT Jacobian vertices,
/// the closed-form certified β bound. Throws std::invalid_argument naming the field.
TSModel make_fjrm_model(const FjrmOptions& options);

}  // namespace tsobs
