// Diagonal state scaling of a T-S model (scaling.hpp): radix-2 balancing of the rule family,
// the exact transformation x = D x~ and the map of a design back to the original coordinates.
#include "tsobs/model/scaling.hpp"

#include "tsobs/model/condition.hpp"

#include "tsobs/model/model_file.hpp"  // model_fingerprint

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace tsobs {

namespace {

/// max|m| / min|m| over the nonzero entries of a family of matrices (1 when all are zero).
double spread(const std::vector<const Mat*>& ms) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const Mat* m : ms)
    for (Eigen::Index j = 0; j < m->cols(); ++j)
      for (Eigen::Index i = 0; i < m->rows(); ++i) {
        const double a = std::abs((*m)(i, j));
        if (a == 0.0) continue;
        lo = std::min(lo, a);
        hi = std::max(hi, a);
      }
  return hi > 0.0 ? hi / lo : 1.0;
}

/// D^-1 M D (rows divided by d_j, columns multiplied by d_k): exact for powers of two.
Mat similar(const Mat& M, const Vec& d) {
  Mat out = M;
  for (Eigen::Index j = 0; j < M.rows(); ++j)
    for (Eigen::Index k = 0; k < M.cols(); ++k) out(j, k) = M(j, k) / d(j) * d(k);
  return out;
}
Mat left_inv(const Mat& M, const Vec& d) {  // D^-1 M
  Mat out = M;
  for (Eigen::Index j = 0; j < M.rows(); ++j) out.row(j) /= d(j);
  return out;
}
Mat right(const Mat& M, const Vec& d) {  // M D
  Mat out = M;
  for (Eigen::Index k = 0; k < M.cols(); ++k) out.col(k) *= d(k);
  return out;
}
Mat left(const Mat& M, const Vec& d) {  // D M
  Mat out = M;
  for (Eigen::Index j = 0; j < M.rows(); ++j) out.row(j) *= d(j);
  return out;
}
Mat right_inv(const Mat& M, const Vec& d) {  // M D^-1
  Mat out = M;
  for (Eigen::Index k = 0; k < M.cols(); ++k) out.col(k) /= d(k);
  return out;
}

/// Throws unless `back` reproduces `orig` bit for bit: multiplications by powers of two are exact
/// unless a result overflows or falls into the subnormal range, and this catches both.
void require_round_trip(const Mat& orig, const Mat& back, const std::string& field) {
  if (orig.rows() != back.rows() || orig.cols() != back.cols() || !(orig.array() == back.array()).all())
    throw std::invalid_argument(field +
                                ": the state scaling is not exact for this entry (overflow or underflow into "
                                "the subnormal range); use a milder scaling or none");
}

/// The plant of the scaled model: f~(x~, u) = D^-1 f(D x~, u), J~ = D^-1 J D, premises at D x~.
class ScaledPlant final : public Plant {
 public:
  ScaledPlant(std::shared_ptr<const Plant> base, Vec d) : base_(std::move(base)), d_(std::move(d)) {}
  int states() const override { return base_->states(); }
  int inputs() const override { return base_->inputs(); }
  std::string description() const override { return base_->description() + ", in scaled coordinates"; }
  Vec f(const Vec& x, const Vec& u) const override { return base_->f(d_.cwiseProduct(x), u).cwiseQuotient(d_); }
  Mat jacobian(const Vec& x, const Vec& u) const override { return similar(base_->jacobian(d_.cwiseProduct(x), u), d_); }
  Vec premises(const Vec& x) const override { return base_->premises(d_.cwiseProduct(x)); }

 private:
  std::shared_ptr<const Plant> base_;
  Vec d_;
};

}  // namespace

void ScalingSettings::validate() const {
  if (max_sweeps < 1) throw std::invalid_argument("max_sweeps must be >= 1, got " + std::to_string(max_sweeps));
  if (max_exponent < 1 || max_exponent > 500)
    throw std::invalid_argument("max_exponent must be in [1, 500], got " + std::to_string(max_exponent));
}

Vec StateScaling::d() const {
  Vec v(static_cast<Eigen::Index>(exponents.size()));
  for (std::size_t k = 0; k < exponents.size(); ++k) v(static_cast<Eigen::Index>(k)) = std::ldexp(1.0, exponents[k]);
  return v;
}

bool StateScaling::identity() const {
  return std::all_of(exponents.begin(), exponents.end(), [](int e) { return e == 0; });
}

std::string StateScaling::describe(const std::vector<std::string>& names) const {
  std::ostringstream s;
  bool any = false;
  for (std::size_t k = 0; k < exponents.size(); ++k) {
    if (exponents[k] == 0) continue;
    const std::string name = k < names.size() ? names[k] : "x" + std::to_string(k + 1);
    s << (any ? ", " : "") << name << " = 2^" << exponents[k] << " " << name << "~";
    any = true;
  }
  return any ? s.str() : "identity (the model is balanced already)";
}

StateScaling balance_states(const TSModel& model, const ScalingSettings& settings) {
  settings.validate();
  model.validate();
  const int n = model.n();
  // The family whose entries the LMI blocks multiply by P: the rules and the Jacobian vertices.
  Mat M = Mat::Zero(n, n);
  std::vector<const Mat*> fam;
  for (const Mat& A : model.A) {
    M += A.cwiseAbs();
    fam.push_back(&A);
  }
  for (const Mat& J : model.jacobian_vertices) {
    M += J.cwiseAbs();
    fam.push_back(&J);
  }
  StateScaling s;
  s.exponents.assign(static_cast<std::size_t>(n), 0);
  s.spread_before = spread(fam);
  // Parlett & Reinsch (1969) / LAPACK xGEBAL, 1-norm, radix 2: for state k with off-diagonal
  // column sum c and row sum r of D^-1 M D, pick f = 2^p with c f² ≈ r, and apply it when it
  // reduces c + r by at least 5 %. Radix 2 keeps every scaled entry exact.
  constexpr double kRadix = 2.0, kSqr = 4.0;
  bool done = false;
  while (!done && s.sweeps < settings.max_sweeps) {
    done = true;
    ++s.sweeps;
    for (int k = 0; k < n; ++k) {
      double c = 0.0, r = 0.0;
      for (int j = 0; j < n; ++j) {
        if (j == k) continue;
        c += M(j, k);
        r += M(k, j);
      }
      if (c == 0.0 || r == 0.0) continue;  // a decoupled state: nothing to balance
      double g = r / kRadix, f = 1.0;
      const double total = c + r;
      int p = 0;
      while (c < g && s.exponents[k] + p < settings.max_exponent) {
        f *= kRadix;
        c *= kSqr;
        ++p;
      }
      g = r * kRadix;
      while (c >= g && s.exponents[k] + p > -settings.max_exponent) {
        f /= kRadix;
        c /= kSqr;
        --p;
      }
      if (p != 0 && (c + r) / f < 0.95 * total) {
        done = false;
        s.exponents[k] += p;
        M.col(k) *= f;
        M.row(k) /= f;
      }
    }
  }
  // A common factor of D changes no A~_i: centre the exponents on their median so that C~ and
  // the domain keep their size as far as possible (and equal exponents become the identity).
  std::vector<int> sorted = s.exponents;
  std::sort(sorted.begin(), sorted.end());
  const int median = sorted.empty() ? 0 : sorted[sorted.size() / 2];
  for (int& e : s.exponents) e -= median;
  if (std::all_of(s.exponents.begin(), s.exponents.end(), [&](int e) { return e == s.exponents.front(); }))
    std::fill(s.exponents.begin(), s.exponents.end(), 0);
  const Vec d = s.d();
  std::vector<Mat> scaled;
  for (const Mat* m : fam) scaled.push_back(similar(*m, d));
  std::vector<const Mat*> sp;
  for (const Mat& m : scaled) sp.push_back(&m);
  s.spread_after = spread(sp);
  return s;
}

std::string scaling_refusal(const std::string& condition, const StateScaling& scaling) {
  Condition c;
  try {
    c = parse_condition(condition);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("condition: ") + e.what());
  }
  if (scaling.identity() || condition_info(c).scaling_exact) return "";
  return "the lipschitz condition (Eq 34) bounds ||Delta|| <= beta ||e|| in the Euclidean norm of the original "
         "coordinates, which x = D x~ does not preserve: the scaled block maps back to [He(P(A - GC)) + 2 alpha P + "
         "D^-2, P; P, -gamma D^-2], not to the condition verify proves, and a scaled beta~ is worth only "
         "beta~/cond(D) (here cond(D) = 2^" +
         std::to_string(*std::max_element(scaling.exponents.begin(), scaling.exponents.end()) -
                        *std::min_element(scaling.exponents.begin(), scaling.exponents.end())) +
         ") in the original norm. Scaling is exact for nominal, dmvt and structured (H~ = D^-1 H, E~ = E D, same "
         "beta); for lipschitz use --scale-states none";
}

TSModel scale_model(const TSModel& model, const StateScaling& scaling) {
  model.validate();
  if (static_cast<int>(scaling.exponents.size()) != model.n())
    throw std::invalid_argument("scaling: has " + std::to_string(scaling.exponents.size()) +
                                " exponents, the model has " + std::to_string(model.n()) + " states");
  const Vec d = scaling.d();
  TSModel s = model;
  s.name = model.name + " (scaled)";
  for (std::size_t i = 0; i < model.A.size(); ++i) {
    s.A[i] = similar(model.A[i], d);
    require_round_trip(model.A[i], left(right_inv(s.A[i], d), d), "rules[" + std::to_string(i) + "].A");
  }
  for (std::size_t i = 0; i < model.B.size(); ++i) {
    s.B[i] = left_inv(model.B[i], d);
    require_round_trip(model.B[i], left(s.B[i], d), "rules[" + std::to_string(i) + "].B");
  }
  s.C = right(model.C, d);
  require_round_trip(model.C, right_inv(s.C, d), "C");
  for (std::size_t v = 0; v < model.jacobian_vertices.size(); ++v) {
    s.jacobian_vertices[v] = similar(model.jacobian_vertices[v], d);
    require_round_trip(model.jacobian_vertices[v], left(right_inv(s.jacobian_vertices[v], d), d),
                       "jacobian_vertices[" + std::to_string(v) + "]");
  }
  if (model.mismatch) {
    s.mismatch->H = left_inv(model.mismatch->H, d);
    s.mismatch->E = right(model.mismatch->E, d);
    require_round_trip(model.mismatch->H, left(s.mismatch->H, d), "mismatch.H");
    require_round_trip(model.mismatch->E, right_inv(s.mismatch->E, d), "mismatch.E");
  }
  for (std::size_t j = 0; j < model.premises.size(); ++j) {
    const Vec& c = model.premises[j].coeffs;
    if (c.size() == 0) continue;
    s.premises[j].coeffs = c.cwiseProduct(d);  // Q = cᵀ D x~
    require_round_trip(c, s.premises[j].coeffs.cwiseQuotient(d), "premises[" + std::to_string(j) + "].coeffs");
  }
  if (model.domain) {
    s.domain->lo = model.domain->lo.cwiseQuotient(d);  // D > 0 keeps lo <= hi
    s.domain->hi = model.domain->hi.cwiseQuotient(d);
    require_round_trip(model.domain->lo, s.domain->lo.cwiseProduct(d), "domain");
    require_round_trip(model.domain->hi, s.domain->hi.cwiseProduct(d), "domain");
  }
  s.beta_required_upper.reset();
  if (model.plant) s.plant = std::make_shared<ScaledPlant>(model.plant, d);
  s.validate();
  return s;
}

Mat unscale_lyapunov(const Mat& P_scaled, const StateScaling& scaling) {
  const Vec d = scaling.d();
  if (P_scaled.rows() != d.size() || P_scaled.cols() != d.size())
    throw std::invalid_argument("P: is " + std::to_string(P_scaled.rows()) + "x" + std::to_string(P_scaled.cols()) +
                                ", the scaling has " + std::to_string(d.size()) + " states");
  return left_inv(right_inv(P_scaled, d), d);
}

Mat unscale_gain(const Mat& G_scaled, const StateScaling& scaling) {
  const Vec d = scaling.d();
  if (G_scaled.rows() != d.size())
    throw std::invalid_argument("G: has " + std::to_string(G_scaled.rows()) + " rows, the scaling has " +
                                std::to_string(d.size()) + " states");
  return left(G_scaled, d);
}

GainsFile unscale_gains(const GainsFile& scaled, const TSModel& original, const StateScaling& scaling) {
  if (static_cast<int>(scaling.exponents.size()) != original.n())
    throw std::invalid_argument("scaling: has " + std::to_string(scaling.exponents.size()) +
                                " exponents, the model has " + std::to_string(original.n()) + " states");
  GainsFile g = scaled;
  g.model_name = original.name;
  g.model_fingerprint = model_fingerprint(original);
  g.P = unscale_lyapunov(scaled.P, scaling);
  for (Mat& G : g.G) G = unscale_gain(G, scaling);
  const Mat Ps = 0.5 * (g.P + g.P.transpose());
  const Vec ev = Eigen::SelfAdjointEigenSolver<Mat>(Ps, Eigen::EigenvaluesOnly).eigenvalues();
  g.cond_P = ev.size() && ev(0) > 0.0 ? ev(ev.size() - 1) / ev(0) : std::numeric_limits<double>::quiet_NaN();
  for (std::string& b : g.active_bounds) b += " (scaled coordinates)";
  g.options["state_scaling"] = {
      {"exponents", scaling.exponents},
      {"meaning", "x = D x~, D = diag(2^exponents); P = D^-1 P~ D^-1, G_i = D G~_i; the bounds P <= bound_p I and "
                  "||W_i|| <= bound_w held in the scaled coordinates"}};
  g.verdict = "inconclusive";
  g.margin = std::numeric_limits<double>::quiet_NaN();
  return g;
}

}  // namespace tsobs
