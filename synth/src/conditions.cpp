// The four design conditions of docs/design.md §3 as LMI problems (conditions.hpp), and the recovery
// of a design from a solution.
//
// Layout of x: the entries P(a, b), a >= b, row by row; then W_i(a, j) for every gain, row by
// row; then the condition's scalar (t, γ, β² or α). Every inequality is posed as a block
// M_k(x) ⪯ −ε I (lmi.hpp):
//
//   rule blocks   nominal     He(P A_i − W_i C) + 2αP                       [− t I]
//                 lipschitz   [He(P A_i − W_i C) + 2αP + I, P; P, −γI]      [− t I]   (Eq 34)
//                 structured  [He(P A_i − W_i C) + 2αP + β²EᵀE, PH; HᵀP, −I] [− t I]
//                 dmvt        He(P J_v − W C) + 2αP                         [− t I]
//   bound blocks  "P >= I"        I − P            (normalisation; P ⪰ (1+ε) I with the margin)
//                 "P > 0"         −P               (with TraceEqualsN instead)
//                 "P <= kP I"     P − κ_P I
//                 "||W_i|| <= kW" −[κ_W I, W_i; W_iᵀ, κ_W I]
//
// The bounds share the margin ε (P ⪰ (1+ε)I, P ⪯ (κ_P − ε)I): a relative change of 1e-6 that
// keeps every block of the problem in the same form, which is what the backends and the SDPA
// export rely on. The margin variable t enters the rule blocks only: bounds stay hard.
//
// TraceEqualsN is done by elimination, P(n−1, n−1) = n − Σ_{a<n−1} P(a, a), not by two scalar
// blocks tr P <= n, tr P >= n: those have no interior, which a barrier method cannot start
// from and where the Cholesky-slack NLP loses its constraint qualification.

#include "tsobs/synth/conditions.hpp"
#include "tsobs/model/format.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace tsobs::synth {

const char* to_string(Objective o) {
  switch (o) {
    case Objective::Feasible: return "feasible";
    case Objective::MaxBeta: return "max-beta";
    case Objective::MaxAlpha: return "max-alpha";
  }
  return "unknown";
}

Objective parse_objective(const std::string& s) {
  for (Objective o : {Objective::Feasible, Objective::MaxBeta, Objective::MaxAlpha})
    if (s == to_string(o)) return o;
  throw std::invalid_argument("unknown objective '" + s + "' (expected feasible, max-beta or max-alpha)");
}

namespace {

bool has_beta(Condition c) { return condition_info(c).has_beta; }

double lambda_max(const Mat& M) {
  if (M.rows() == 0) return -kInf;
  Eigen::SelfAdjointEigenSolver<Mat> es(M, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return kInf;
  return es.eigenvalues().maxCoeff();
}

// Symmetric unit matrix of the variable P(a, b): e_a e_bᵀ + e_b e_aᵀ (a != b) or e_a e_aᵀ.
Mat sym_unit(int n, int a, int b) {
  Mat E = Mat::Zero(n, n);
  E(a, b) = 1.0;
  E(b, a) = 1.0;
  return E;
}

// Accumulates a block as one dense symmetric coefficient matrix per variable (and per bilinear
// pair), then keeps the nonzero lower-triangle entries. Dense accumulation keeps the algebra
// readable; blocks are at most a few dozen rows.
class BlockBuilder {
 public:
  explicit BlockBuilder(int size) : size_(size) {}
  Mat& linear(int var) { return get(lin_, var); }  // var = -1: the constant F_0
  Mat& bilinear(int a, int b) { return get(bil_, std::make_pair(a, b)); }
  Block finish(std::string name) const {
    Block blk;
    blk.name = std::move(name);
    blk.size = size_;
    for (const auto& [var, M] : lin_)
      for (int c = 0; c < size_; ++c)
        for (int r = c; r < size_; ++r)
          if (M(r, c) != 0.0) blk.coefs.push_back(Coef{var, r, c, M(r, c)});
    for (const auto& [ab, M] : bil_)
      for (int c = 0; c < size_; ++c)
        for (int r = c; r < size_; ++r)
          if (M(r, c) != 0.0) blk.bilinear.push_back(BilinearCoef{ab.first, ab.second, r, c, M(r, c)});
    return blk;
  }

 private:
  template <class Map, class Key>
  Mat& get(Map& m, const Key& k) {
    auto it = m.find(k);
    if (it == m.end()) it = m.emplace(k, Mat::Zero(size_, size_)).first;
    return it->second;
  }
  int size_;
  std::map<int, Mat> lin_;
  std::map<std::pair<int, int>, Mat> bil_;
};

// Adds K·P(a, b) to a block (or K·α·P(a, b) when alpha_var >= 0), resolving the eliminated
// entry of TraceEqualsN: P(n−1, n−1) = n − Σ_{d<n−1} P(d, d).
void add_P(BlockBuilder& bb, const Formulation& f, int a, int b, const Mat& K, int alpha_var) {
  const int idx = f.P_index[a][b];
  if (idx >= 0) {
    if (alpha_var < 0) bb.linear(idx) += K;
    else bb.bilinear(alpha_var, idx) += K;
    return;
  }
  const int n = f.n;
  if (alpha_var < 0) bb.linear(-1) += static_cast<double>(n) * K;
  else bb.linear(alpha_var) += static_cast<double>(n) * K;
  for (int d = 0; d < n - 1; ++d) {
    if (alpha_var < 0) bb.linear(f.P_index[d][d]) -= K;
    else bb.bilinear(alpha_var, f.P_index[d][d]) -= K;
  }
}

void check_matrix(const Mat& M, int rows, int cols, const std::string& field) {
  if (M.rows() != rows || M.cols() != cols)
    throw std::invalid_argument(field + " is " + std::to_string(M.rows()) + "x" + std::to_string(M.cols()) +
                                ", expected " + std::to_string(rows) + "x" + std::to_string(cols));
  if (!M.allFinite()) throw std::invalid_argument(field + " has non-finite entries");
}

}  // namespace

void DesignSettings::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument(m); };
  if (!std::isfinite(alpha) || alpha < 0.0) fail("alpha must be a finite number >= 0, got " + fmt(alpha, kRoundTripDigits));
  if (!std::isfinite(epsilon) || epsilon <= 0.0)
    fail("epsilon must be a finite number > 0 (the explicit margin of every block), got " + fmt(epsilon, kRoundTripDigits));
  if (!std::isfinite(alpha_max) || alpha_max <= 0.0)
    fail("alpha_max must be a finite number > 0, got " + fmt(alpha_max, kRoundTripDigits));
  if (bound_p) {
    if (!std::isfinite(*bound_p)) fail("bound_p must be finite (or none), got " + fmt(*bound_p, kRoundTripDigits));
    // With the shared margin the box is (1+ε) I ⪯ P ⪯ (κ_P − ε) I: it needs κ_P > 1 + 2ε.
    if (*bound_p <= 1.0 + 2.0 * epsilon)
      fail("bound_p must exceed 1 + 2*epsilon (P >= I is the normalisation), got " + fmt(*bound_p, kRoundTripDigits));
  }
  if (bound_w && (!std::isfinite(*bound_w) || *bound_w <= 0.0))
    fail("bound_w must be a finite number > 0 (or none), got " + fmt(*bound_w, kRoundTripDigits));
  if (beta) {
    if (!has_beta(condition))
      fail(std::string("beta: condition ") + to_string(condition) + " has no mismatch bound β");
    if (!std::isfinite(*beta) || *beta < 0.0) fail("beta must be a finite number >= 0, got " + fmt(*beta, kRoundTripDigits));
    if (condition == Condition::Lipschitz && *beta == 0.0 && objective != Objective::MaxBeta)
      fail("beta must be > 0 for lipschitz (γ = 1/β² enters the LMI)");
  }
  if (!std::isfinite(sample_time) || sample_time < 0.0)
    fail("sample_time must be a finite number >= 0 (0: no discrete blocks), got " + fmt(sample_time, kRoundTripDigits));
  if (sample_time > 0.0 && has_beta(condition))
    fail(std::string("sample_time: the discrete design blocks exist for nominal and dmvt only, not ") + to_string(condition) +
         " (its mismatch needs an S-procedure multiplier that would multiply P)");
  if (sample_time > 0.0 && reduced)
    fail("sample_time: the reduced formulation eliminates W from the continuous blocks only; use the full one");
  if (objective == Objective::MaxBeta && !has_beta(condition))
    fail(std::string("objective max-beta needs condition lipschitz or structured; ") + to_string(condition) +
         " has no β (use feasible or max-alpha)");
  if (objective != Objective::MaxBeta && has_beta(condition) && !beta)
    fail(std::string("beta is required for condition ") + to_string(condition) + " with objective " +
         to_string(objective) + " (or use objective max-beta)");
}

Mat Formulation::P_value(const Vec& x) const {
  Mat P = Mat::Zero(n, n);
  double trace_rest = 0.0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b <= a; ++b) {
      const int idx = P_index[a][b];
      if (idx < 0) continue;
      P(a, b) = P(b, a) = x(idx);
      if (a == b) trace_rest += x(idx);
    }
  if (n > 0 && P_index[n - 1][n - 1] < 0) P(n - 1, n - 1) = static_cast<double>(n) - trace_rest;
  return P;
}

Mat Formulation::W_value(const Vec& x, int i) const {
  if (i < 0 || i >= static_cast<int>(W_index.size()))
    throw std::invalid_argument("W_value: gain index " + std::to_string(i) + " outside [0, " +
                                std::to_string(W_index.size()) + ")");
  Mat W(n, p);
  for (int a = 0; a < n; ++a)
    for (int j = 0; j < p; ++j) W(a, j) = x(W_index[i][a][j]);
  return W;
}

Formulation build_formulation(const TSModel& model, const DesignSettings& settings) {
  settings.validate();
  const int n = model.n();
  if (n <= 0) throw std::invalid_argument("model.states: the model has no states");
  const int p = static_cast<int>(model.C.rows());
  check_matrix(model.C, p, n, "model.C");

  Formulation f;
  f.condition = settings.condition;
  f.objective = settings.objective;
  f.n = n;
  f.p = p;
  const ConditionInfo& info = condition_info(settings.condition);
  f.common_gain = info.common_gain;

  if (info.on_jacobian_vertices) {
    if (model.jacobian_vertices.empty())
      throw std::invalid_argument("condition dmvt needs model.jacobian_vertices (none given)");
    for (std::size_t v = 0; v < model.jacobian_vertices.size(); ++v)
      check_matrix(model.jacobian_vertices[v], n, n, "model.jacobian_vertices[" + std::to_string(v) + "]");
    f.system_matrices = model.jacobian_vertices;
  } else {
    if (model.A.empty()) throw std::invalid_argument("model.A: the model has no rules");
    for (std::size_t i = 0; i < model.A.size(); ++i)
      check_matrix(model.A[i], n, n, "model.A[" + std::to_string(i) + "]");
    f.system_matrices = model.A;
  }
  int q = 0;
  Mat EtE;
  if (settings.condition == Condition::Structured) {
    if (!model.mismatch)
      throw std::invalid_argument("condition structured needs model.mismatch (H, E of Δ = Hφ, ‖φ‖ <= β‖Ee‖)");
    q = static_cast<int>(model.mismatch->H.cols());
    if (q == 0) throw std::invalid_argument("model.mismatch.H has no columns");
    check_matrix(model.mismatch->H, n, q, "model.mismatch.H");
    check_matrix(model.mismatch->E, static_cast<int>(model.mismatch->E.rows()), n, "model.mismatch.E");
    EtE = model.mismatch->E.transpose() * model.mismatch->E;
  }

  Problem& pb = f.problem;
  pb.epsilon = settings.epsilon;
  const bool trace = settings.normalisation == Normalisation::TraceEqualsN;

  // Variables: P, W, then the scalar.
  f.P_index.assign(n, std::vector<int>(n, -1));
  for (int a = 0; a < n; ++a)
    for (int b = 0; b <= a; ++b) {
      if (trace && a == n - 1 && b == n - 1) continue;  // eliminated
      const int idx = pb.add_var("P(" + std::to_string(a + 1) + "," + std::to_string(b + 1) + ")");
      f.P_index[a][b] = f.P_index[b][a] = idx;
    }
  const int rules = static_cast<int>(f.system_matrices.size());
  const int gains = f.common_gain ? 1 : rules;
  f.W_index.assign(gains, std::vector<std::vector<int>>(n, std::vector<int>(p, -1)));
  for (int g = 0; g < gains; ++g)
    for (int a = 0; a < n; ++a)
      for (int j = 0; j < p; ++j)
        f.W_index[g][a][j] = pb.add_var("W" + (f.common_gain ? std::string() : std::to_string(g + 1)) + "(" +
                                        std::to_string(a + 1) + "," + std::to_string(j + 1) + ")");

  f.alpha_fixed = settings.objective == Objective::MaxAlpha ? 0.0 : settings.alpha;
  if (settings.condition == Condition::Lipschitz && settings.objective != Objective::MaxBeta)
    f.gamma_fixed = 1.0 / (*settings.beta * *settings.beta);
  if (settings.condition == Condition::Structured && settings.objective != Objective::MaxBeta)
    f.beta2_fixed = *settings.beta * *settings.beta;

  switch (settings.objective) {
    case Objective::Feasible: f.t_var = pb.add_var("t"); break;
    case Objective::MaxBeta:
      if (settings.condition == Condition::Lipschitz) f.gamma_var = pb.add_var("gamma", 0.0, kInf);
      else f.beta2_var = pb.add_var("beta2", 0.0, kInf);
      break;
    case Objective::MaxAlpha: f.alpha_var = pb.add_var("alpha", 0.0, settings.alpha_max); break;
  }
  pb.c = Vec::Zero(pb.num_vars());
  if (f.t_var >= 0) pb.c(f.t_var) = 1.0;          // minimise t
  if (f.gamma_var >= 0) pb.c(f.gamma_var) = 1.0;  // minimise γ = 1/β²
  if (f.beta2_var >= 0) pb.c(f.beta2_var) = -1.0; // maximise β²
  if (f.alpha_var >= 0) pb.c(f.alpha_var) = -1.0; // maximise α

  // Rule blocks.
  const int size = settings.condition == Condition::Lipschitz    ? 2 * n
                   : settings.condition == Condition::Structured ? n + q
                                                                 : n;
  const Mat& C = model.C;
  for (int i = 0; i < rules; ++i) {
    const Mat& A = f.system_matrices[i];
    const int g = f.common_gain ? 0 : i;
    BlockBuilder bb(size);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b <= a; ++b) {
        const Mat E = sym_unit(n, a, b);
        Mat K = Mat::Zero(size, size);
        // He(P A): P(a, b) contributes E A + Aᵀ E; the fixed decay rate adds 2α E.
        K.topLeftCorner(n, n) = E * A + A.transpose() * E + 2.0 * f.alpha_fixed * E;
        if (settings.condition == Condition::Lipschitz) {
          K.block(n, 0, n, n) = E;  // the P of [·, P; P, −γI]
          K.block(0, n, n, n) = E;
        } else if (settings.condition == Condition::Structured) {
          const Mat& H = model.mismatch->H;
          K.block(n, 0, q, n) = H.transpose() * E;  // HᵀP
          K.block(0, n, n, q) = E * H;              // PH
        }
        add_P(bb, f, a, b, K, -1);
        if (f.alpha_var >= 0) {  // α · 2P, bilinear (max-alpha)
          Mat Ka = Mat::Zero(size, size);
          Ka.topLeftCorner(n, n) = 2.0 * E;
          add_P(bb, f, a, b, Ka, f.alpha_var);
        }
      }
    for (int a = 0; a < n; ++a)
      for (int j = 0; j < p; ++j) {
        // −He(W C): W(a, j) contributes −(e_a C_j + C_jᵀ e_aᵀ), C_j = row j of C.
        Mat K = Mat::Zero(n, n);
        K.row(a) -= C.row(j);
        K.col(a) -= C.row(j).transpose();
        bb.linear(f.W_index[g][a][j]).topLeftCorner(n, n) += K;
      }
    if (settings.condition == Condition::Lipschitz) {
      bb.linear(-1).topLeftCorner(n, n) += Mat::Identity(n, n);
      if (f.gamma_var >= 0) bb.linear(f.gamma_var).bottomRightCorner(n, n) -= Mat::Identity(n, n);
      else bb.linear(-1).bottomRightCorner(n, n) -= f.gamma_fixed * Mat::Identity(n, n);
    } else if (settings.condition == Condition::Structured) {
      if (f.beta2_var >= 0) bb.linear(f.beta2_var).topLeftCorner(n, n) += EtE;
      else bb.linear(-1).topLeftCorner(n, n) += f.beta2_fixed * EtE;
      bb.linear(-1).bottomRightCorner(q, q) -= Mat::Identity(q, q);
    }
    if (f.t_var >= 0) bb.linear(f.t_var) -= Mat::Identity(size, size);
    const std::string name = (info.on_jacobian_vertices ? "vertex " : "rule ") + std::to_string(i + 1);
    pb.blocks.push_back(bb.finish(name));
  }

  // The Euler discrete observer's vertex blocks (DesignSettings::sample_time, docs/design.md §12):
  // −[[(1 − 2αT)P, (P M_i)ᵀ], [P M_i, P]] with P M_i = P + T(P A_i − W_i C).
  if (settings.sample_time > 0.0) {
    const double T = settings.sample_time;
    f.sample_time = T;
    for (int i = 0; i < rules; ++i) {
      const Mat& A = f.system_matrices[i];
      const int g = f.common_gain ? 0 : i;
      BlockBuilder bb(2 * n);
      for (int a = 0; a < n; ++a)
        for (int b = 0; b <= a; ++b) {
          const Mat E = sym_unit(n, a, b);
          const Mat PM = E + T * E * A;  // the coefficient of P(a, b) in P M_i
          Mat K = Mat::Zero(2 * n, 2 * n);
          K.topLeftCorner(n, n) = -(1.0 - 2.0 * f.alpha_fixed * T) * E;
          K.block(n, 0, n, n) = -PM;
          K.block(0, n, n, n) = -PM.transpose();
          K.bottomRightCorner(n, n) = -E;
          add_P(bb, f, a, b, K, -1);
          if (f.alpha_var >= 0) {  // +2αT·P in the (1,1) block, bilinear (max-alpha)
            Mat Ka = Mat::Zero(2 * n, 2 * n);
            Ka.topLeftCorner(n, n) = 2.0 * T * E;
            add_P(bb, f, a, b, Ka, f.alpha_var);
          }
        }
      for (int a = 0; a < n; ++a)
        for (int j = 0; j < p; ++j) {
          // −T W C in P M_i: W(a, j) contributes −T e_a C_j to the (2,1) block (negated here).
          Mat& K = bb.linear(f.W_index[g][a][j]);
          K.block(n, 0, n, n).row(a) += T * C.row(j);
          K.block(0, n, n, n).col(a) += T * C.row(j).transpose();
        }
      if (f.t_var >= 0) bb.linear(f.t_var) -= Mat::Identity(2 * n, 2 * n);
      f.discrete_blocks.push_back(static_cast<int>(pb.blocks.size()));
      pb.blocks.push_back(bb.finish(std::string("discrete ") + (info.on_jacobian_vertices ? "vertex " : "rule ") +
                                    std::to_string(i + 1)));
    }
  }

  // Normalisation and bounds.
  auto add_P_bound = [&](const std::string& name, double sign, double constant) {
    BlockBuilder bb(n);
    bb.linear(-1) += constant * Mat::Identity(n, n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b <= a; ++b) add_P(bb, f, a, b, sign * sym_unit(n, a, b), -1);
    f.bound_blocks.push_back(static_cast<int>(pb.blocks.size()));
    pb.blocks.push_back(bb.finish(name));
  };
  if (trace) add_P_bound("P > 0", -1.0, 0.0);
  else add_P_bound("P >= I", -1.0, 1.0);
  if (settings.bound_p) add_P_bound("P <= kP I", 1.0, -*settings.bound_p);
  if (settings.bound_w && p > 0) {
    for (int g = 0; g < gains; ++g) {
      BlockBuilder bb(n + p);
      bb.linear(-1) -= *settings.bound_w * Mat::Identity(n + p, n + p);
      for (int a = 0; a < n; ++a)
        for (int j = 0; j < p; ++j) {
          Mat& K = bb.linear(f.W_index[g][a][j]);
          K(n + j, a) -= 1.0;
          K(a, n + j) -= 1.0;
        }
      f.bound_blocks.push_back(static_cast<int>(pb.blocks.size()));
      pb.blocks.push_back(bb.finish(f.common_gain ? "||W|| <= kW" : "||W_" + std::to_string(g + 1) + "|| <= kW"));
    }
  }
  pb.validate();
  return f;
}

Vec default_start(const Formulation& f, const DesignSettings& settings) {
  const Problem& pb = f.problem;
  Vec x = Vec::Zero(pb.num_vars());
  // P = s I strictly inside [I, κ_P I]: s = 2, or the middle of a narrower box.
  double s = 2.0;
  if (settings.normalisation == Normalisation::TraceEqualsN) s = 1.0;
  else if (settings.bound_p && *settings.bound_p < 3.0) s = 0.5 * (1.0 + *settings.bound_p);
  for (int a = 0; a < f.n; ++a)
    if (f.P_index[a][a] >= 0) x(f.P_index[a][a]) = s;
  // γ = 10 s²: the P²/γ of the lipschitz Schur complement starts at 0.1 I.
  if (f.gamma_var >= 0) x(f.gamma_var) = 10.0 * s * s;
  if (f.t_var >= 0) {
    double worst = -kInf;
    for (int k = 0; k < static_cast<int>(pb.blocks.size()); ++k)
      if (std::find(f.bound_blocks.begin(), f.bound_blocks.end(), k) == f.bound_blocks.end())
        worst = std::max(worst, lambda_max(pb.blocks[k].evaluate(x)));  // t = 0 here
    x(f.t_var) = worst + 1.0;
  }
  return x;
}

RecoveredDesign recover_design(const Formulation& f, const Vec& x) {
  const Problem& pb = f.problem;
  if (x.size() != pb.num_vars())
    throw std::invalid_argument("recover_design: x has " + std::to_string(x.size()) + " entries, the problem has " +
                                std::to_string(pb.num_vars()) + " variables");
  if (!x.allFinite()) throw std::invalid_argument("recover_design: x has non-finite entries");
  RecoveredDesign d;
  d.P = f.P_value(x);
  Eigen::SelfAdjointEigenSolver<Mat> es(d.P, Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues().minCoeff(), lmax = es.eigenvalues().maxCoeff();
  d.cond_P = lmin > 0.0 ? lmax / lmin : kInf;
  Eigen::LLT<Mat> llt(d.P);
  const bool pd = llt.info() == Eigen::Success && lmin > 0.0;
  for (std::size_t g = 0; g < f.W_index.size(); ++g) {
    d.W.push_back(f.W_value(x, static_cast<int>(g)));
    // An indefinite P is no design at all; the gains are still reported (through LU) so that
    // the caller can see what the solver returned, and the margin says it is invalid.
    d.G.push_back(pd ? Mat(llt.solve(d.W.back())) : Mat(d.P.fullPivLu().solve(d.W.back())));
  }
  d.alpha = f.alpha_var >= 0 ? x(f.alpha_var) : f.alpha_fixed;
  if (f.condition == Condition::Lipschitz) {
    d.gamma = f.gamma_var >= 0 ? x(f.gamma_var) : f.gamma_fixed;
    d.beta = d.gamma > 0.0 ? 1.0 / std::sqrt(d.gamma) : kInf;
  } else if (f.condition == Condition::Structured) {
    d.beta = std::sqrt(std::max(0.0, f.beta2_var >= 0 ? x(f.beta2_var) : f.beta2_fixed));
  }
  // Margin of the condition itself: the rule blocks without the margin variable t.
  Vec xe = x;
  if (f.t_var >= 0) xe(f.t_var) = 0.0;
  double worst = -kInf;
  for (int k = 0; k < static_cast<int>(pb.blocks.size()); ++k) {
    const bool bound = std::find(f.bound_blocks.begin(), f.bound_blocks.end(), k) != f.bound_blocks.end();
    const Block& blk = pb.blocks[k];
    const double lm = lambda_max(blk.evaluate(bound ? x : xe));
    if (!bound) {
      worst = std::max(worst, lm);
      continue;
    }
    double kappa = 0.0;  // the bound's size: largest constant entry (1 for P >= I, κ_P, κ_W)
    for (const Coef& c : blk.coefs)
      if (c.var < 0) kappa = std::max(kappa, std::abs(c.value));
    if (lm + pb.epsilon >= -1e-6 * std::max(1.0, kappa)) d.active_bounds.push_back(blk.name);
  }
  d.margin = -worst;
  return d;
}

}  // namespace tsobs::synth
