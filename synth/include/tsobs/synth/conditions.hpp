#pragma once
// The four design conditions of docs/design.md §3, built as LMI problems (lmi.hpp), and the recovery
// of the gains G_i = P⁻¹ W_i from a solution. With He(X) = X + Xᵀ, W_i = P G_i, for every rule i:
//
//   nominal     He(P A_i − W_i C) + 2αP ≺ 0,  P ≻ 0
//   lipschitz   [He(P A_i − W_i C) + 2αP + I, P; P, −γI] ≺ 0,  γ = 1/β²   (paper Eq 34;
//               Rajamani 1998, Bergsten et al. 2002)
//   structured  [He(P A_i − W_i C) + 2αP + β²EᵀE, P H; HᵀP, −I] ≺ 0       (Δ = Hφ, ‖φ‖ <= β‖Ee‖)
//   dmvt        He(P J_v − W C) + 2αP ≺ 0 for every Jacobian vertex J_v, one common W
//               (Zemouche, Boutayeb & Bara 2008)
//
// Every problem carries an explicit margin ε, the normalisation P ⪰ I (or trace P = n), and by
// default the bounds P ⪯ κ_P I and ‖W_i‖ <= κ_W ([κ_W I, W_i; W_iᵀ, κ_W I] ⪰ 0).

#include "tsobs/model/condition.hpp"
#include "tsobs/model/ts_model.hpp"
#include "tsobs/synth/lmi.hpp"

#include <optional>
#include <string>
#include <vector>

namespace tsobs::synth {

/// The conditions and their table live in model/ (condition.hpp), shared with verify.
using Condition = tsobs::Condition;
using tsobs::condition_info;
using tsobs::parse_condition;
using tsobs::to_string;
enum class Objective {
  Feasible,  ///< maximise the margin t (blocks ⪯ t I … minimise t), α and β fixed
  MaxBeta,   ///< lipschitz: minimise γ; structured: maximise β² (α fixed)
  MaxAlpha,  ///< maximise α (bilinear α·P), β fixed where the condition has one
};
enum class Normalisation { PGreaterEqualI, TraceEqualsN };

const char* to_string(Objective o);
/// Throws std::invalid_argument("unknown objective 'x' (expected feasible, max-beta or max-alpha)").
Objective parse_objective(const std::string& s);

struct DesignSettings {
  Condition condition = Condition::Nominal;
  Objective objective = Objective::Feasible;
  /// Decay rate α >= 0 (adds 2αP to the (1,1) block). Ignored (optimised) for MaxAlpha.
  double alpha = 0.0;
  /// β >= 0 for lipschitz/structured when the objective does not optimise it. Required then.
  std::optional<double> beta;
  /// P ⪯ κ_P I; nullopt = no bound. Default keeps cond(P) <= 1e4 with P ⪰ I.
  std::optional<double> bound_p = 1e4;
  /// ‖W_i‖₂ <= κ_W; nullopt = no bound. Keeps the gains finite where the optimum is only
  /// approached as they blow up (docs/design.md §3).
  std::optional<double> bound_w = 1e4;
  /// Upper bound on α for MaxAlpha (keeps the NLP bounded when the gains are unbounded).
  double alpha_max = 1e3;
  /// Explicit margin: blocks ⪯ −ε I. 1e-6 is far above the rounding bound of 6–12 dimensional
  /// blocks (~1e-13·‖M‖) and below anything a design cares about.
  double epsilon = 1e-6;
  Normalisation normalisation = Normalisation::PGreaterEqualI;
  /// Use the reduced (W eliminated) formulation where it applies (docs/design.md §4).
  bool reduced = false;
  /// Sample period T [s] of an Euler discrete observer to design for (docs/design.md §12); 0:
  /// none. > 0 adds per rule (vertex) −[[(1 − 2αT)P, (P + T(PA_i − W_iC))ᵀ], [P + T(PA_i − W_iC), P]]
  /// ⪯ −εI, the Schur form of M_iᵀPM_i ⪯ (1 − 2αT)P with M_i = I + T(A_i − G_iC): affine in P, W_i
  /// (bilinear α·P for max-alpha, like the continuous blocks). nominal and dmvt only; not reduced.
  double sample_time = 0.0;
  /// Throws std::invalid_argument naming the option (negative α/β, NaN, β missing, ...).
  void validate() const;
};

/// Where each unknown of the condition lives in the LMI problem's x.
struct Formulation {
  Problem problem;
  Condition condition = Condition::Nominal;
  Objective objective = Objective::Feasible;
  int n = 0;
  int p = 0;
  std::vector<std::vector<int>> P_index;  ///< n × n: variable index of P(a, b) (symmetric)
  std::vector<std::vector<std::vector<int>>> W_index;  ///< per gain: n × p variable indices
  int gamma_var = -1;  ///< lipschitz γ (variable in MaxBeta)
  int beta2_var = -1;  ///< structured β² (variable in MaxBeta)
  int t_var = -1;      ///< margin variable (Feasible)
  int alpha_var = -1;  ///< α (MaxAlpha)
  /// Names of the blocks that are bounds (to report which are active).
  std::vector<int> bound_blocks;
  /// The Euler discrete observer's blocks (DesignSettings::sample_time; empty without): α enters
  /// them as 2αT·P in the (1,1) block, where the rule blocks have 2αP.
  std::vector<int> discrete_blocks;
  double sample_time = 0.0;
  /// Fixed values used when not variables.
  double alpha_fixed = 0.0;
  double gamma_fixed = 0.0;
  double beta2_fixed = 0.0;
  /// The A matrices the rule blocks were built from (A_i or the Jacobian vertices J_v).
  std::vector<Mat> system_matrices;
  bool common_gain = false;
  /// Under Normalisation::TraceEqualsN the last diagonal entry of P is eliminated,
  /// P(n−1, n−1) = n − Σ_{a<n−1} P(a, a), and its P_index entry is −1. Use P_value() to read P.
  Mat P_value(const Vec& x) const;
  /// W_i (n × p) read off x; i indexes W_index (one entry when common_gain).
  Mat W_value(const Vec& x, int i) const;
};

/// A starting point for the backends: P = s·I inside [I, κ_P I], W = 0, γ large enough that the
/// lipschitz (2,2) block dominates, β² = 0, α = 0, t = 1 + the largest λ_max of the rule blocks
/// (so every block starts strictly inside its margin where the bounds allow).
Vec default_start(const Formulation& f, const DesignSettings& settings);

/// Builds the LMI problem of a condition for a model. Throws std::invalid_argument when the model
/// lacks the data the condition needs (structured without mismatch H/E, dmvt without Jacobian
/// vertices) or the settings make no sense.
Formulation build_formulation(const TSModel& model, const DesignSettings& settings);

/// The design read off a solution x.
struct RecoveredDesign {
  Mat P;
  std::vector<Mat> W;
  std::vector<Mat> G;  ///< G_i = P⁻¹ W_i, by a Cholesky solve
  double cond_P = 0.0;
  double alpha = 0.0;
  double beta = std::numeric_limits<double>::quiet_NaN();   ///< tolerable β* (NaN if none)
  double gamma = std::numeric_limits<double>::quiet_NaN();  ///< lipschitz γ
  double margin = 0.0;  ///< −max_k λ_max over the condition's rule blocks (without bounds)
  /// Bound blocks at their limit: λ_max(M_k) + ε >= −1e-6·max(1, κ) with κ the bound's size
  /// (max |entry| of the block's constant term). Why 1e-6: two decades above the default solver
  /// tolerance (1e-8) scaled by the bound, so a bound the solver pushed against is reported,
  /// and far below any slack a design deliberately keeps.
  std::vector<std::string> active_bounds;
};
RecoveredDesign recover_design(const Formulation& f, const Vec& x);

}  // namespace tsobs::synth
