#pragma once
// The Takagi–Sugeno model: immutable data (docs/design.md §1, §2, §9).
//
//   x' = Σ_i h_i(z) (A_i x + B_i u),   y = C x,   z = premise values.
//
// A TSModel carries its rules, the output matrix, the premise variables with their bounds
// (which define the memberships h_i, Eqs 17–27 of the paper, with the corrected L2), the
// design domain, and optionally a nonlinear plant (for simulation, the β bound and the DMVT
// Jacobian vertices). Nothing in it caches solver state.

#include "tsobs/model/c_code.hpp"
#include "tsobs/model/eigen_abi.hpp"

#include <Eigen/Dense>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tsobs {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

/// A box of states: lo(j) <= x(j) <= hi(j).
struct Box {
  Vec lo;
  Vec hi;
  bool contains(const Vec& x, double tol = 0.0) const;
};

/// A premise variable with the bounds that make its Big/Small memberships.
/// Big:   L1 = (Q - min)/(max - min)  (weights the Max vertex)
/// Small: L2 = (max - Q)/(max - min)  (weights the Min vertex), L1 + L2 = 1.
struct Premise {
  std::string name;
  double min = 0.0;
  double max = 0.0;
  /// Premise as a linear function of the state, Q = coeffs·x, when it is one (general model
  /// files); empty for plant premises computed by the Plant (the FJRM's Q_j depend on |d|).
  Vec coeffs;
  /// Indices of the states the premise depends on (to decide whether it is measured).
  std::vector<int> depends_on;
  /// The premise as an expression of the states, when the model was built from a plant file
  /// (sector_model.hpp); empty otherwise.
  std::string expression;
};

struct SectorForm;  // sector_model.hpp

/// Where a number of the model comes from. Computed: by tsobs, in closed form or by a certified
/// enclosure (a proof). Given: typed into the model file; tsobs checks it against what it can
/// witness (docs/design.md §11) and a guarantee built on it names it as an assumption.
enum class Provenance { Computed, Given };

/// Structured mismatch Δ = H φ with ‖φ‖ <= β‖E e‖ (docs/design.md §3, `structured`).
struct Mismatch {
  Mat H;  ///< n × q
  Mat E;  ///< s × n
};

/// The nonlinear plant behind a T-S model: used by simulation, by the β bound and by DMVT.
class Plant {
 public:
  virtual ~Plant() = default;
  virtual int states() const = 0;
  virtual int inputs() const = 0;
  /// x' = f(x, u).
  virtual Vec f(const Vec& x, const Vec& u) const = 0;
  /// ∂f/∂x at (x, u).
  virtual Mat jacobian(const Vec& x, const Vec& u) const = 0;
  /// Values of the T-S model's premise variables at x (same order as TSModel::premises).
  virtual Vec premises(const Vec& x) const = 0;
  /// premises() and f() as C99 statements for generated observers (tsobs export-c,
  /// docs/design.md §12), repeating their arithmetic operation by operation. nullopt (the
  /// default): the plant cannot be written as C, and export-c refuses it.
  virtual std::optional<PlantCSource> c_source(const CCode& code) const {
    (void)code;
    return std::nullopt;
  }
  /// What f is, for reports ("the plant file's own x' = A(x)x + B(x)u", ...).
  virtual std::string description() const { return "the model's nonlinear plant x' = f(x, u)"; }
};

struct TSModel {
  std::string name;
  std::vector<std::string> states;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;

  std::vector<Mat> A;  ///< per rule, n × n
  std::vector<Mat> B;  ///< per rule, n × m
  Mat C;               ///< p × n

  /// Premise variables. When non-empty there are 2^premises.size() rules, and rule i has
  /// the binary pattern (b_1 … b_P) = i (0-based), b_j = 1 for Big, premise 1 the most
  /// significant bit (the paper's Table 2 order). Empty for a model given as local models only.
  std::vector<Premise> premises;

  /// Design domain of the states (docs/design.md §1, Table 4). Empty optional: no domain given.
  std::optional<Box> domain;
  /// Range of the input(s) over the domain, when known.
  std::optional<Box> input_range;

  /// Δ = H φ, ‖φ‖ <= β_req‖E e‖, for the `structured` condition.
  std::optional<Mismatch> mismatch;
  /// Vertices of the element-wise Jacobian box of f over the domain, for `dmvt`.
  std::vector<Mat> jacobian_vertices;
  /// Certified upper bound of the β of Eq 35 when the model (plant) provides one in closed form.
  std::optional<double> beta_required_upper;
  /// Bound β_s of the structured mismatch, ‖φ‖ <= β_s‖E e‖ (Δ = Hφ), in φ's units: the β the
  /// `structured` condition must tolerate. Not the same number as beta_required_upper, which
  /// bounds ‖Δ‖/‖e‖ (for the FJRM beta_required_upper = ‖H‖·β_s·‖E‖).
  std::optional<double> beta_required_structured;

  /// Provenance of beta_required_upper, beta_required_structured and jacobian_vertices.
  Provenance beta_required_upper_from = Provenance::Computed;
  Provenance beta_required_structured_from = Provenance::Computed;
  Provenance jacobian_vertices_from = Provenance::Computed;

  /// The nonlinear plant, when there is one (null for a bare T-S model).
  std::shared_ptr<const Plant> plant;
  /// The sector form, when the model was built from a plant file (sector_model.hpp).
  std::shared_ptr<const SectorForm> sector;

  int n() const { return static_cast<int>(states.size()); }
  int m() const { return static_cast<int>(inputs.size()); }
  int p() const { return static_cast<int>(C.rows()); }
  int rules() const { return static_cast<int>(A.size()); }
  /// True when every rule has the same B (then the input term cancels in Δ, docs/design.md §2).
  bool common_b() const;
  /// True when every premise depends on measured states only (then ẑ = z and `nominal`
  /// proves the observer). A model with one rule has no premise and counts as measured.
  bool premises_measured() const;
  /// True when state s lies in the row space of C (it is measured, possibly through a
  /// combination of the outputs).
  bool state_measured(int s) const;

  /// Premise values at x: from the plant when there is one, else coeffs·x.
  /// Throws std::logic_error when the model has no way to compute them.
  Vec premise_values(const Vec& x) const;
  /// Memberships h_i (size rules()) for given premise values; values outside [min, max] are
  /// clipped to the bounds so that h stays a convex combination (reported by callers).
  Vec memberships(const Vec& premise_values) const;
  /// Σ_i h_i(z(x)) (A_i x + B_i u).
  Vec ts_rhs(const Vec& x, const Vec& u) const;

  /// Throws std::invalid_argument naming the field when dimensions or values are inconsistent.
  void validate() const;
};

/// Rule i's Big/Small pattern: bit j (premise j, 0-based) = 1 for Big. Premise 0 is the most
/// significant bit (Table 2: rule 1 all Small, rule 16 all Big).
bool rule_bit(int rule, int premise, int premise_count);

/// A T-S model whose premises are linear in the state (coeffs), seen as a plant: f = ts_rhs.
std::shared_ptr<const Plant> make_ts_plant(const TSModel& model);

}  // namespace tsobs
