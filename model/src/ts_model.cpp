// T-S model data, memberships (paper Eqs 17–27 with the corrected L2) and the plant of a model
// whose premises are linear in the state (docs/design.md §1, §2).
#include "tsobs/model/ts_model.hpp"
#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

namespace tsobs {

namespace {

std::string dims(const Mat& M) { return std::to_string(M.rows()) + "x" + std::to_string(M.cols()); }

void require_shape(const Mat& M, Eigen::Index rows, Eigen::Index cols, const std::string& field) {
  if (M.rows() != rows || M.cols() != cols)
    throw std::invalid_argument(field + ": is " + dims(M) + ", expected " + std::to_string(rows) + "x" +
                                std::to_string(cols));
  if (!M.allFinite()) throw std::invalid_argument(field + ": has non-finite entries");
}

void require_unique_names(const std::vector<std::string>& names, const std::string& field) {
  std::set<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw std::invalid_argument(field + "[" + std::to_string(i) + "]: empty name");
    if (!seen.insert(names[i]).second)
      throw std::invalid_argument(field + "[" + std::to_string(i) + "]: duplicate name '" + names[i] + "'");
  }
}

void require_box(const Box& b, Eigen::Index size, const std::string& field) {
  if (b.lo.size() != size || b.hi.size() != size)
    throw std::invalid_argument(field + ": has " + std::to_string(b.lo.size()) + "/" + std::to_string(b.hi.size()) +
                                " bounds, expected " + std::to_string(size));
  for (Eigen::Index j = 0; j < size; ++j) {
    if (!std::isfinite(b.lo(j)) || !std::isfinite(b.hi(j)))
      throw std::invalid_argument(field + "[" + std::to_string(j) + "]: non-finite bound");
    if (b.lo(j) > b.hi(j))
      throw std::invalid_argument(field + "[" + std::to_string(j) + "]: lower bound " + fmt(b.lo(j), kRoundTripDigits) +
                                  " > upper bound " + fmt(b.hi(j), kRoundTripDigits));
  }
}

/// True when v lies in the row space of C. The least-squares residual of a vector in the row
/// space is at rounding level (~n·ε·cond(C)·‖v‖); √ε separates that from a genuine distance,
/// which for the unit vectors and premise coefficients tested here is O(‖v‖).
bool in_row_space(const Mat& C, const Vec& v) {
  if (v.norm() == 0.0) return true;
  if (C.rows() == 0) return false;
  const Mat Ct = C.transpose();
  const Vec coef = Ct.completeOrthogonalDecomposition().solve(v);
  const double residual = (Ct * coef - v).norm();
  return residual <= std::sqrt(std::numeric_limits<double>::epsilon()) * v.norm();
}

/// Membership of premise j in its Big (L1) and Small (L2) sets at value q, clipped to [min, max]
/// so that h stays a convex combination outside the bounds. NaN propagates (callers detect it).
struct Grade {
  double big;
  double small;
  bool inside;  ///< q within [min, max] (the memberships are affine in q there)
};
Grade grade(const Premise& pr, double q) {
  const double width = pr.max - pr.min;
  double t = (q - pr.min) / width;
  bool inside = true;
  if (t < 0.0) {
    t = 0.0;
    inside = false;
  } else if (t > 1.0) {
    t = 1.0;
    inside = false;
  }
  // L1 = (Q − Min)/(Max − Min), L2 = (Max − Q)/(Max − Min) = 1 − L1 (corrected Eq 19).
  return {t, 1.0 - t, inside};
}

/// The plant of a T-S model whose premises are Q_j = coeffs_j·x (docs/design.md §2): f = ts_rhs.
class LinearPremiseTsPlant final : public Plant {
 public:
  explicit LinearPremiseTsPlant(TSModel model) : model_(std::move(model)) {}
  int states() const override { return model_.n(); }
  int inputs() const override { return model_.m(); }
  Vec f(const Vec& x, const Vec& u) const override { return model_.ts_rhs(x, u); }
  Vec premises(const Vec& x) const override { return model_.premise_values(x); }
  std::string description() const override {
    return model_.rules() == 1 ? "the linear model x' = Ax + Bu"
                               : "the T-S model itself, x' = sum_i h_i(z(x)) (A_i x + B_i u) (the model file has no "
                                 "other plant)";
  }
  // q_j = Σ_a coeffs_j(a)·x(a), summed as premise_values sums it; f is the T-S model itself.
  std::optional<PlantCSource> c_source(const CCode& code) const override {
    PlantCSource out;
    for (std::size_t j = 0; j < model_.premises.size(); ++j) {
      out.premises += "  {\n    " + code.real() + " s = " + code.literal(0.0) + ";\n";
      for (Eigen::Index a = 0; a < model_.n(); ++a)
        out.premises += "    s += " + code.literal(model_.premises[j].coeffs(a)) + " * x[" + std::to_string(a) + "];\n";
      out.premises += "    q[" + std::to_string(j) + "] = s;\n  }\n";
    }
    return out;
  }

  // Analytic Jacobian of f = Σ_i h_i(Q(x)) (A_i x + B_i u), h_i = Π_j L(b_ij, Q_j):
  //   ∂f/∂x = Σ_i h_i A_i + Σ_j g_j coeffs_jᵀ,  g_j = Σ_i (A_i x + B_i u) ∂h_i/∂Q_j,
  //   ∂h_i/∂Q_j = ±(1/(max_j − min_j)) Π_{k≠j} L(b_ik, Q_k)  (+ for Big, − for Small).
  // A clipped premise (Q_j outside [min_j, max_j]) has ∂h/∂Q_j = 0. At Q_j = min_j or max_j
  // exactly f has a kink; there we return the one-sided derivative from inside the bounds.
  Mat jacobian(const Vec& x, const Vec& u) const override {
    const int n = model_.n();
    const int P = static_cast<int>(model_.premises.size());
    const int r = model_.rules();
    if (x.size() != n) throw std::invalid_argument("x: has " + std::to_string(x.size()) + " entries, expected " + std::to_string(n));
    if (u.size() != model_.m()) throw std::invalid_argument("u: has " + std::to_string(u.size()) + " entries, expected " + std::to_string(model_.m()));
    const Vec q = model_.premise_values(x);
    const Vec h = model_.memberships(q);
    Mat J = Mat::Zero(n, n);
    std::vector<Vec> terms(r);
    for (int i = 0; i < r; ++i) {
      J += h(i) * model_.A[i];
      terms[i] = model_.A[i] * x + model_.B[i] * u;
    }
    std::vector<Grade> g(P);
    for (int j = 0; j < P; ++j) g[j] = grade(model_.premises[j], q(j));
    for (int j = 0; j < P; ++j) {
      if (!g[j].inside) continue;
      const double inv_width = 1.0 / (model_.premises[j].max - model_.premises[j].min);
      Vec gj = Vec::Zero(n);
      for (int i = 0; i < r; ++i) {
        double dh = rule_bit(i, j, P) ? inv_width : -inv_width;
        for (int k = 0; k < P; ++k)
          if (k != j) dh *= rule_bit(i, k, P) ? g[k].big : g[k].small;
        if (dh != 0.0) gj += dh * terms[i];
      }
      J += gj * model_.premises[j].coeffs.transpose();
    }
    return J;
  }

 private:
  TSModel model_;  ///< copy without plant: premise values come from coeffs
};

}  // namespace

bool Box::contains(const Vec& x, double tol) const {
  if (x.size() != lo.size() || x.size() != hi.size()) return false;
  for (Eigen::Index j = 0; j < x.size(); ++j)
    if (!(x(j) >= lo(j) - tol && x(j) <= hi(j) + tol)) return false;  // NaN is outside
  return true;
}

bool TSModel::common_b() const {
  for (std::size_t i = 1; i < B.size(); ++i)
    if (B[i].rows() != B[0].rows() || B[i].cols() != B[0].cols() || B[i] != B[0]) return false;
  return true;
}

bool TSModel::premises_measured() const {
  if (rules() <= 1) return true;
  if (premises.empty()) return false;  // unknown premises: nothing proves ẑ = z
  for (const Premise& pr : premises) {
    if (pr.coeffs.size() == n()) {
      if (!in_row_space(C, pr.coeffs)) return false;
      continue;
    }
    // Plant premise: measured when every state it depends on is (conservative: a premise of
    // x1 − x2 with only x1 − x2 measured counts as unmeasured).
    if (pr.depends_on.empty()) return false;
    for (int s : pr.depends_on)
      if (!state_measured(s)) return false;
  }
  return true;
}

bool TSModel::state_measured(int s) const {
  if (s < 0 || s >= n()) return false;
  return in_row_space(C, Vec::Unit(n(), s));
}

Vec TSModel::premise_values(const Vec& x) const {
  if (x.size() != n())
    throw std::invalid_argument("x: has " + std::to_string(x.size()) + " entries, the model has " + std::to_string(n()) + " states");
  if (plant) return plant->premises(x);
  if (premises.empty()) {
    if (rules() <= 1) return Vec(0);
    throw std::logic_error("model '" + name + "' has " + std::to_string(rules()) +
                           " rules but no premise variables: memberships cannot be computed");
  }
  Vec q(premises.size());
  for (std::size_t j = 0; j < premises.size(); ++j) {
    if (premises[j].coeffs.size() != n())
      throw std::logic_error("premises[" + std::to_string(j) + "] ('" + premises[j].name +
                             "'): not linear in the state and the model has no plant to compute it");
    // Summed left to right (not Eigen's dot, whose order depends on the vector width): the C
    // code of a generated observer (export-c) repeats these operations bit for bit.
    double s = 0.0;
    for (Eigen::Index a = 0; a < n(); ++a) s += premises[j].coeffs(a) * x(a);
    q(j) = s;
  }
  return q;
}

Vec TSModel::memberships(const Vec& values) const {
  const int P = static_cast<int>(premises.size());
  if (P == 0) {
    if (rules() <= 1) return Vec::Ones(rules());
    throw std::logic_error("model '" + name + "' has " + std::to_string(rules()) +
                           " rules but no premise variables: memberships cannot be computed");
  }
  if (values.size() != P)
    throw std::invalid_argument("premise values: " + std::to_string(values.size()) + " given, the model has " +
                                std::to_string(P) + " premises");
  if (rules() != (1 << P))
    throw std::logic_error("model '" + name + "': " + std::to_string(P) + " premises need " +
                           std::to_string(1 << P) + " rules, it has " + std::to_string(rules()));
  // h_i = Π_j L(b_ij, Q_j) (Eqs 17–27), built premise by premise: appending premise j as the
  // next less significant bit maps index k to 2k + b_j, so premise 0 ends up most significant.
  Vec h = Vec::Ones(1);
  for (int j = 0; j < P; ++j) {
    const Grade g = grade(premises[j], values(j));
    Vec next(2 * h.size());
    for (Eigen::Index k = 0; k < h.size(); ++k) {
      next(2 * k) = h(k) * g.small;
      next(2 * k + 1) = h(k) * g.big;
    }
    h = std::move(next);
  }
  return h;
}

Vec TSModel::ts_rhs(const Vec& x, const Vec& u) const {
  if (u.size() != m())
    throw std::invalid_argument("u: has " + std::to_string(u.size()) + " entries, the model has " + std::to_string(m()) + " inputs");
  const Vec h = memberships(premise_values(x));
  Vec dx = Vec::Zero(n());
  // Explicit sums in a fixed order, as the generated C code of a dmvt observer repeats them.
  for (int i = 0; i < rules(); ++i) {
    if (h(i) == 0.0) continue;
    for (Eigen::Index a = 0; a < n(); ++a) {
      double v = 0.0;
      for (Eigen::Index l = 0; l < n(); ++l) v += A[i](a, l) * x(l);
      for (Eigen::Index l = 0; l < m(); ++l) v += B[i](a, l) * u(l);
      dx(a) += h(i) * v;
    }
  }
  return dx;
}

void TSModel::validate() const {
  const Eigen::Index nn = n();
  if (states.empty()) throw std::invalid_argument("states: the model has no states");
  require_unique_names(states, "states");
  require_unique_names(inputs, "inputs");
  require_unique_names(outputs, "outputs");
  if (A.empty()) throw std::invalid_argument("A: the model has no rules");
  if (B.size() != A.size())
    throw std::invalid_argument("B: " + std::to_string(B.size()) + " matrices for " + std::to_string(A.size()) + " rules");
  for (std::size_t i = 0; i < A.size(); ++i) {
    require_shape(A[i], nn, nn, "A[" + std::to_string(i) + "]");
    require_shape(B[i], nn, m(), "B[" + std::to_string(i) + "]");
  }
  if (C.rows() == 0) throw std::invalid_argument("C: no outputs (0 rows)");
  require_shape(C, C.rows(), nn, "C");
  if (!outputs.empty() && static_cast<Eigen::Index>(outputs.size()) != C.rows())
    throw std::invalid_argument("outputs: " + std::to_string(outputs.size()) + " names, C has " +
                                std::to_string(C.rows()) + " rows");

  if (!premises.empty()) {
    const std::size_t P = premises.size();
    if (P > 30) throw std::invalid_argument("premises: " + std::to_string(P) + " premises (at most 30)");
    if (A.size() != (std::size_t{1} << P))
      throw std::invalid_argument("premises: " + std::to_string(P) + " premises need 2^" + std::to_string(P) + " = " +
                                  std::to_string(std::size_t{1} << P) + " rules (Table 2 order), the model has " +
                                  std::to_string(A.size()));
    std::set<std::string> names;
    for (std::size_t j = 0; j < P; ++j) {
      const Premise& pr = premises[j];
      const std::string f = "premises[" + std::to_string(j) + "]";
      if (pr.name.empty()) throw std::invalid_argument(f + ".name: empty");
      if (!names.insert(pr.name).second) throw std::invalid_argument(f + ".name: duplicate premise '" + pr.name + "'");
      if (!std::isfinite(pr.min) || !std::isfinite(pr.max))
        throw std::invalid_argument(f + ": non-finite bound");
      if (!(pr.min < pr.max))
        throw std::invalid_argument(f + ": min (" + fmt(pr.min, kRoundTripDigits) + ") >= max (" + fmt(pr.max, kRoundTripDigits) + ")");
      if (pr.coeffs.size() != 0) {
        if (pr.coeffs.size() != nn)
          throw std::invalid_argument(f + ".coeffs: " + std::to_string(pr.coeffs.size()) + " entries, expected " + std::to_string(nn));
        if (!pr.coeffs.allFinite()) throw std::invalid_argument(f + ".coeffs: non-finite entries");
      }
      for (int s : pr.depends_on)
        if (s < 0 || s >= nn) throw std::invalid_argument(f + ".depends_on: state index " + std::to_string(s) + " out of range");
    }
  }
  if (domain) require_box(*domain, nn, "domain");
  if (input_range) require_box(*input_range, m(), "input_range");
  if (mismatch) {
    if (mismatch->H.cols() == 0) throw std::invalid_argument("mismatch.H: no columns");
    if (mismatch->E.rows() == 0) throw std::invalid_argument("mismatch.E: no rows");
    require_shape(mismatch->H, nn, mismatch->H.cols(), "mismatch.H");
    require_shape(mismatch->E, mismatch->E.rows(), nn, "mismatch.E");
  }
  for (std::size_t v = 0; v < jacobian_vertices.size(); ++v)
    require_shape(jacobian_vertices[v], nn, nn, "jacobian_vertices[" + std::to_string(v) + "]");
  if (beta_required_upper && !(std::isfinite(*beta_required_upper) && *beta_required_upper >= 0.0))
    throw std::invalid_argument("beta_required_upper: must be finite and >= 0, got " + fmt(*beta_required_upper, kRoundTripDigits));
  if (beta_required_structured && !(std::isfinite(*beta_required_structured) && *beta_required_structured >= 0.0))
    throw std::invalid_argument("beta_required_structured: must be finite and >= 0, got " + fmt(*beta_required_structured, kRoundTripDigits));
  if (plant) {
    if (plant->states() != nn)
      throw std::invalid_argument("plant: has " + std::to_string(plant->states()) + " states, the model " + std::to_string(nn));
    if (plant->inputs() != m())
      throw std::invalid_argument("plant: has " + std::to_string(plant->inputs()) + " inputs, the model " + std::to_string(m()));
  }
}

bool rule_bit(int rule, int premise, int premise_count) {
  if (premise_count < 0 || premise_count > 30)
    throw std::invalid_argument("premise_count: " + std::to_string(premise_count) + " outside [0, 30]");
  if (premise < 0 || premise >= premise_count)
    throw std::invalid_argument("premise: " + std::to_string(premise) + " outside [0, " + std::to_string(premise_count) + ")");
  if (rule < 0 || rule >= (1 << premise_count))
    throw std::invalid_argument("rule: " + std::to_string(rule) + " outside [0, " + std::to_string(1 << premise_count) + ")");
  return ((rule >> (premise_count - 1 - premise)) & 1) != 0;
}

std::shared_ptr<const Plant> make_ts_plant(const TSModel& model) {
  TSModel copy = model;
  copy.plant = nullptr;
  copy.validate();
  if (copy.premises.empty() && copy.rules() > 1)
    throw std::invalid_argument("premises: model '" + copy.name + "' has " + std::to_string(copy.rules()) +
                                " rules but no premises; it has no plant");
  for (std::size_t j = 0; j < copy.premises.size(); ++j)
    if (copy.premises[j].coeffs.size() != copy.n())
      throw std::invalid_argument("premises[" + std::to_string(j) + "].coeffs: the premise is not linear in the state");
  return std::make_shared<LinearPremiseTsPlant>(std::move(copy));
}

}  // namespace tsobs
