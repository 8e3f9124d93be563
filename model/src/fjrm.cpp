// Flexible-joint robot manipulator: plant, exact T-S model, mismatch bounds (docs/design.md §1–§3;
// Electronics 2022, 11, 1569, Eqs 1–27, Tables 2–4).
#include "tsobs/model/fjrm.hpp"
#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>

namespace tsobs {

namespace {

void check_param(double v, const char* name, bool strictly_positive) {
  const std::string f = std::string("parameters.") + name;
  if (!std::isfinite(v)) throw std::invalid_argument(f + ": must be finite, got " + fmt(v, kRoundTripDigits));
  if (strictly_positive && !(v > 0.0)) throw std::invalid_argument(f + ": an inertia must be > 0, got " + fmt(v, kRoundTripDigits));
  if (!strictly_positive && v < 0.0)
    throw std::invalid_argument(f + ": stiffness, damping and friction must be >= 0, got " + fmt(v, kRoundTripDigits));
}

/// Range of the deflection d = x1 − x2 over a full-coordinate box.
struct DeflectionRange {
  double lo, hi;
  double abs_max() const { return std::max(std::abs(lo), std::abs(hi)); }
  double abs_min() const { return (lo <= 0.0 && hi >= 0.0) ? 0.0 : std::min(std::abs(lo), std::abs(hi)); }
};

void validate_domain(const Box& b) {
  if (b.lo.size() != 6 || b.hi.size() != 6)
    throw std::invalid_argument("domain: has " + std::to_string(b.lo.size()) + "/" + std::to_string(b.hi.size()) +
                                " bounds, the FJRM has 6 states (the domain is given in the full coordinates)");
  for (int j = 0; j < 6; ++j) {
    const std::string f = "domain.x" + std::to_string(j + 1);
    if (!std::isfinite(b.lo(j)) || !std::isfinite(b.hi(j))) throw std::invalid_argument(f + ": non-finite bound");
    if (!(b.lo(j) < b.hi(j)))
      throw std::invalid_argument(f + ": min (" + fmt(b.lo(j), kRoundTripDigits) + ") >= max (" + fmt(b.hi(j), kRoundTripDigits) + ")");
  }
}

}  // namespace

void FjrmParams::validate() const {
  check_param(Jm, "Jm", true);
  check_param(Jg, "Jg", true);
  check_param(Ja, "Ja", true);
  check_param(k1, "k1", false);
  check_param(k2, "k2", false);
  check_param(k3, "k3", false);
  check_param(Ka, "Ka", false);
  check_param(Dg, "Dg", false);
  check_param(Da, "Da", false);
  check_param(Fv, "Fv", false);
}

Box fjrm_paper_domain() {
  const double pi = std::numbers::pi;
  Box b;
  b.lo = Vec::Zero(6);
  b.hi.resize(6);
  b.hi << 2 * pi, 2 * pi, pi / 2, 60.0, 60.0, 60.0;
  return b;
}

const char* to_string(FjrmCoordinates c) { return c == FjrmCoordinates::Full ? "full" : "twist"; }
const char* to_string(FjrmPremises p) { return p == FjrmPremises::Paper16 ? "paper16" : "z2"; }

std::vector<std::string> fjrm_state_names(FjrmCoordinates coords) {
  if (coords == FjrmCoordinates::Full) return {"x1", "x2", "x3", "x4", "x5", "x6"};
  return {"d12", "d23", "x4", "x5", "x6"};
}

Mat fjrm_twist_matrix() {
  Mat T = Mat::Zero(5, 6);
  T(0, 0) = 1.0;
  T(0, 1) = -1.0;
  T(1, 1) = 1.0;
  T(1, 2) = -1.0;
  T(2, 3) = 1.0;
  T(3, 4) = 1.0;
  T(4, 5) = 1.0;
  return T;
}

FjrmPlant::FjrmPlant(FjrmParams params, FjrmCoordinates coords, FjrmPremises premises)
    : params_(params), coords_(coords), premise_set_(premises) {
  params_.validate();
}

int FjrmPlant::states() const { return coords_ == FjrmCoordinates::Full ? 6 : 5; }

double FjrmPlant::z(double d) const { return params_.k1 + params_.k2 * std::abs(d) + params_.k3 * d * d; }

double FjrmPlant::joint_torque(double d) const {
  // Eq 2: τ_g = k1 d + sign(d) k2 d² + k3 d³ (sign(d)·d² = d·|d|).
  return params_.k1 * d + params_.k2 * d * std::abs(d) + params_.k3 * d * d * d;
}

double FjrmPlant::joint_slope(double d) const {
  return params_.k1 + 2.0 * params_.k2 * std::abs(d) + 3.0 * params_.k3 * d * d;
}

double FjrmPlant::deflection(const Vec& x) const {
  if (x.size() != states())
    throw std::invalid_argument("x: has " + std::to_string(x.size()) + " entries, the FJRM (" + to_string(coords_) +
                                ") has " + std::to_string(states()));
  return coords_ == FjrmCoordinates::Full ? x(0) - x(1) : x(0);
}

Vec FjrmPlant::f(const Vec& x, const Vec& u) const {
  const double d = deflection(x);
  if (u.size() != 1) throw std::invalid_argument("u: has " + std::to_string(u.size()) + " entries, the FJRM has 1 input");
  const FjrmParams& p = params_;
  const double tg = joint_torque(d);
  Vec dx(states());
  if (coords_ == FjrmCoordinates::Full) {
    // Eqs 9–14.
    const double w_m = x(3), w_g = x(4), w_a = x(5);
    const double tau_a = p.Ka * (x(1) - x(2));
    dx(0) = w_m;
    dx(1) = w_g;
    dx(2) = w_a;
    dx(3) = (u(0) - tg - p.Dg * (w_m - w_g) - p.Fv * w_m) / p.Jm;
    dx(4) = (tg + p.Dg * (w_m - w_g) - p.Da * (w_g - w_a) - tau_a) / p.Jg;
    dx(5) = (tau_a + p.Da * (w_g - w_a)) / p.Ja;
  } else {
    // q = (x1 − x2, x2 − x3, x4, x5, x6): the same equations in the twist angles.
    const double w_m = x(2), w_g = x(3), w_a = x(4);
    const double tau_a = p.Ka * x(1);
    dx(0) = w_m - w_g;
    dx(1) = w_g - w_a;
    dx(2) = (u(0) - tg - p.Dg * (w_m - w_g) - p.Fv * w_m) / p.Jm;
    dx(3) = (tg + p.Dg * (w_m - w_g) - p.Da * (w_g - w_a) - tau_a) / p.Jg;
    dx(4) = (tau_a + p.Da * (w_g - w_a)) / p.Ja;
  }
  return dx;
}

Mat FjrmPlant::A_of_z(double zv) const {
  const FjrmParams& p = params_;
  if (coords_ == FjrmCoordinates::Full) {
    Mat A = Mat::Zero(6, 6);
    A(0, 3) = 1.0;
    A(1, 4) = 1.0;
    A(2, 5) = 1.0;
    A.row(3) << -zv / p.Jm, zv / p.Jm, 0.0, -(p.Dg + p.Fv) / p.Jm, p.Dg / p.Jm, 0.0;
    A.row(4) << zv / p.Jg, -(zv + p.Ka) / p.Jg, p.Ka / p.Jg, p.Dg / p.Jg, -(p.Dg + p.Da) / p.Jg, p.Da / p.Jg;
    A.row(5) << 0.0, p.Ka / p.Ja, -p.Ka / p.Ja, 0.0, p.Da / p.Ja, -p.Da / p.Ja;
    return A;
  }
  Mat A = Mat::Zero(5, 5);
  A.row(0) << 0.0, 0.0, 1.0, -1.0, 0.0;
  A.row(1) << 0.0, 0.0, 0.0, 1.0, -1.0;
  A.row(2) << -zv / p.Jm, 0.0, -(p.Dg + p.Fv) / p.Jm, p.Dg / p.Jm, 0.0;
  A.row(3) << zv / p.Jg, -p.Ka / p.Jg, p.Dg / p.Jg, -(p.Dg + p.Da) / p.Jg, p.Da / p.Jg;
  A.row(4) << 0.0, p.Ka / p.Ja, 0.0, p.Da / p.Ja, -p.Da / p.Ja;
  return A;
}

Mat FjrmPlant::B() const {
  Mat b = Mat::Zero(states(), 1);
  b(coords_ == FjrmCoordinates::Full ? 3 : 2, 0) = 1.0 / params_.Jm;
  return b;
}

Mat FjrmPlant::jacobian(const Vec& x, const Vec& u) const {
  if (u.size() != 1) throw std::invalid_argument("u: has " + std::to_string(u.size()) + " entries, the FJRM has 1 input");
  // Only τ_g is nonlinear, and it enters rows 4 and 5 exactly where z enters A(z):
  // ∂f/∂x = A(τ_g'(d)).
  return A_of_z(joint_slope(deflection(x)));
}

Vec FjrmPlant::premises(const Vec& x) const {
  const double zv = z(deflection(x));
  if (premise_set_ == FjrmPremises::Z2) return Vec::Constant(1, zv);
  const FjrmParams& p = params_;
  Vec q(4);
  // Q1 = a41, Q2 = a42, Q3 = a51, Q4 = a52 of A(z) (full coordinates, docs/design.md §1).
  q << -zv / p.Jm, zv / p.Jm, zv / p.Jg, -(zv + p.Ka) / p.Jg;
  return q;
}

// The C twin of deflection(), z(), joint_torque(), premises() and f() above: the same
// expressions, parenthesised as C++ evaluates them, with the parameters as exact literals. A change
// there is a change here (the export-c test compares the two bit for bit).
std::optional<PlantCSource> FjrmPlant::c_source(const CCode& code) const {
  const FjrmParams& p = params_;
  auto L = [&](double v) { return code.literal(v); };
  const std::string R = "const " + code.real() + " ";
  const bool full = coords_ == FjrmCoordinates::Full;
  const std::string d = R + "d = " + (full ? "x[0] - x[1]" : "x[0]") + ";\n";
  PlantCSource out;
  out.premises = "  " + d + "  " + R + "zv = " + L(p.k1) + " + " + L(p.k2) + " * " + code.fn("fabs") + "(d) + " + L(p.k3) +
                 " * d * d;\n";
  if (premise_set_ == FjrmPremises::Z2) {
    out.premises += "  q[0] = zv;\n";
  } else {
    out.premises += "  q[0] = -zv / " + L(p.Jm) + ";\n  q[1] = zv / " + L(p.Jm) + ";\n  q[2] = zv / " + L(p.Jg) +
                    ";\n  q[3] = -(zv + " + L(p.Ka) + ") / " + L(p.Jg) + ";\n";
  }
  const int w = full ? 3 : 2;  // index of ω_m
  std::string f = "  " + d + "  " + R + "tg = " + L(p.k1) + " * d + " + L(p.k2) + " * d * " + code.fn("fabs") + "(d) + " +
                  L(p.k3) + " * d * d * d;\n";
  f += "  " + R + "w_m = x[" + std::to_string(w) + "], w_g = x[" + std::to_string(w + 1) + "], w_a = x[" +
       std::to_string(w + 2) + "];\n";
  f += "  " + R + "tau_a = " + L(p.Ka) + " * " + (full ? "(x[1] - x[2])" : "x[1]") + ";\n";
  if (full) {
    f += "  dx[0] = w_m;\n  dx[1] = w_g;\n  dx[2] = w_a;\n";
  } else {
    f += "  dx[0] = w_m - w_g;\n  dx[1] = w_g - w_a;\n";
  }
  f += "  dx[" + std::to_string(w) + "] = (u[0] - tg - " + L(p.Dg) + " * (w_m - w_g) - " + L(p.Fv) + " * w_m) / " + L(p.Jm) +
       ";\n";
  f += "  dx[" + std::to_string(w + 1) + "] = (tg + " + L(p.Dg) + " * (w_m - w_g) - " + L(p.Da) + " * (w_g - w_a) - tau_a) / " +
       L(p.Jg) + ";\n";
  f += "  dx[" + std::to_string(w + 2) + "] = (tau_a + " + L(p.Da) + " * (w_g - w_a)) / " + L(p.Ja) + ";\n";
  out.f = f;
  return out;
}

TSModel make_fjrm_model(const FjrmOptions& o) {
  o.params.validate();
  validate_domain(o.domain);
  if (!std::isfinite(o.u_min) || !std::isfinite(o.u_max))
    throw std::invalid_argument("input_range: non-finite bound");
  if (o.u_min > o.u_max)
    throw std::invalid_argument("input_range: u_min (" + fmt(o.u_min, kRoundTripDigits) + ") > u_max (" + fmt(o.u_max, kRoundTripDigits) + ")");

  auto plant = std::make_shared<FjrmPlant>(o.params, o.coordinates, o.premises);
  plant->set_options(o);
  const FjrmParams& p = o.params;
  const bool full = o.coordinates == FjrmCoordinates::Full;
  const int n = plant->states();

  TSModel m;
  m.name = "fjrm";
  m.states = fjrm_state_names(o.coordinates);
  m.inputs = {"u"};

  // Sensors by state name (Eq 15: y = x4).
  if (o.measured.empty()) throw std::invalid_argument("measured: no measured state (the observer needs an output)");
  std::set<std::string> seen;
  m.C = Mat::Zero(static_cast<Eigen::Index>(o.measured.size()), n);
  for (std::size_t r = 0; r < o.measured.size(); ++r) {
    const std::string& name = o.measured[r];
    const auto it = std::find(m.states.begin(), m.states.end(), name);
    if (it == m.states.end()) {
      std::string list;
      for (const auto& s : m.states) list += (list.empty() ? "" : ", ") + s;
      throw std::invalid_argument("measured[" + std::to_string(r) + "]: unknown state '" + name + "' in " +
                                  to_string(o.coordinates) + " coordinates (states: " + list + ")" +
                                  (full ? "" : "; absolute angles are not states of the twist model"));
    }
    if (!seen.insert(name).second)
      throw std::invalid_argument("measured[" + std::to_string(r) + "]: state '" + name + "' listed twice");
    m.C(static_cast<Eigen::Index>(r), it - m.states.begin()) = 1.0;
    m.outputs.push_back(name);
  }

  // Deflection range over the domain box and the resulting range of z(d) = k1 + k2|d| + k3 d²,
  // which is even and nondecreasing in |d| (k2, k3 >= 0).
  const Box& dom = o.domain;
  const DeflectionRange dr{dom.lo(0) - dom.hi(1), dom.hi(0) - dom.lo(1)};
  const double dmax = dr.abs_max();
  const double zmin = plant->z(dr.abs_min());
  const double zmax = plant->z(dmax);
  if (!(zmax > zmin))
    throw std::invalid_argument("domain: z(d) is constant over the deflection range [" + fmt(dr.lo, kRoundTripDigits) + ", " + fmt(dr.hi, kRoundTripDigits) +
                                "] (k2 = k3 = 0?): the joint is linear there, a one-rule model describes it");

  // A(z) = A_free + z·(deflection pattern): in row 4 (x4') the joint torque acts with −1/Jm on
  // d, in row 5 (x5') with +1/Jg. c4, c5 are the coefficients of d in those rows.
  const Mat A_free = plant->A_of_z(0.0);
  const int row4 = full ? 3 : 2;
  const int row5 = full ? 4 : 3;
  auto local_model = [&](double c4, double c5) {
    Mat A = A_free;
    A(row4, 0) += c4;
    A(row5, 0) += c5;
    if (full) {  // d = x1 − x2: the joint torque acts on x1 and x2 with opposite signs
      A(row4, 1) -= c4;
      A(row5, 1) -= c5;
    }
    return A;
  };
  const Mat Bm = plant->B();

  if (o.premises == FjrmPremises::Z2) {
    // One premise z with [z_min, z_max]: rule 1 (Small) = A(z_min), rule 2 (Big) = A(z_max).
    Premise pz;
    pz.name = "z";
    pz.min = zmin;
    pz.max = zmax;
    pz.depends_on = full ? std::vector<int>{0, 1} : std::vector<int>{0};
    m.premises = {pz};
    m.A = {plant->A_of_z(zmin), plant->A_of_z(zmax)};
    m.B = {Bm, Bm};
  } else {
    // Paper's premises Q1 = a41 = −z/Jm, Q2 = a42 = z/Jm, Q3 = a51 = z/Jg, Q4 = a52 = −(z+Ka)/Jg
    // (Eqs 17–27, Table 2), each with its Min/Max over the deflection range.
    const double qmin[4] = {-zmax / p.Jm, zmin / p.Jm, zmin / p.Jg, -(zmax + p.Ka) / p.Jg};
    const double qmax[4] = {-zmin / p.Jm, zmax / p.Jm, zmax / p.Jg, -(zmin + p.Ka) / p.Jg};
    const char* names[4] = {"Q1", "Q2", "Q3", "Q4"};
    for (int j = 0; j < 4; ++j) {
      Premise pr;
      pr.name = names[j];
      pr.min = qmin[j];
      pr.max = qmax[j];
      pr.depends_on = full ? std::vector<int>{0, 1} : std::vector<int>{0};
      m.premises.push_back(pr);
    }
    // Local model of rule i, with the vertex values v_j = Max_j (Big) or Min_j (Small). The
    // four premises are treated as independent, so a rule may combine vertices of different z
    // (e.g. rule 1: Q1 at z_max, Q2 at z_min). Writing a41 = v1, a42 = v2 literally would give
    // a local model whose joint torque depends on the absolute angles (a41 + a42 ≠ 0): 14 of the
    // 16 rules would then lose the common angle offset invariance A_i (1,1,1,0,0,0)ᵀ = 0 of the
    // physical plant (docs/design.md §2) and would not map to the twist coordinates. Instead each rule
    // takes the coefficient of d as the mean of what its two premises ask:
    //   row 4: c4 = (v1 − v2)/2,          (Q1 − Q2)/2        = −z/Jm   on the true A(z)
    //   row 5: c5 = (v3 − v4 − Ka/Jg)/2,  (Q3 − Q4 − Ka/Jg)/2 = z/Jg
    // The model stays exact: Σ_i h_i v_j,i = L1_j·Max_j + L2_j·Min_j = Q_j, and c4, c5 are affine
    // in the v's, so Σ_i h_i A_i = A(z) inside the bounds. For the two rules whose vertices agree
    // (rule 7: z_max, rule 10: z_min, 1-based) c4, c5 are the literal entries.
    const int P = 4;
    for (int i = 0; i < 16; ++i) {
      double v[4];
      for (int j = 0; j < P; ++j) v[j] = rule_bit(i, j, P) ? qmax[j] : qmin[j];
      const double c4 = 0.5 * (v[0] - v[1]);
      const double c5 = 0.5 * (v[2] - v[3] - p.Ka / p.Jg);
      m.A.push_back(local_model(c4, c5));
      m.B.push_back(Bm);
    }
  }

  // Design domain in the model's coordinates (the twist box follows from the full one).
  if (full) {
    m.domain = dom;
  } else {
    Box q;
    q.lo.resize(5);
    q.hi.resize(5);
    q.lo << dr.lo, dom.lo(1) - dom.hi(2), dom.lo(3), dom.lo(4), dom.lo(5);
    q.hi << dr.hi, dom.hi(1) - dom.lo(2), dom.hi(3), dom.hi(4), dom.hi(5);
    m.domain = q;
  }
  Box ur;
  ur.lo = Vec::Constant(1, o.u_min);
  ur.hi = Vec::Constant(1, o.u_max);
  m.input_range = ur;

  // Structured mismatch (docs/design.md §3). With B_i = B, Δ = (A(z) − A(ẑ)) x, and A(z) − A(ẑ) is
  // nonzero only in the d-coefficients of rows 4 and 5, so
  //   Δ = H (z(d) − z(d̂)) d,   H = (0,0,0,−1/Jm,1/Jg,0)ᵀ (twist: (0,0,−1/Jm,1/Jg,0)ᵀ),
  // i.e. φ = (z(d) − z(d̂))·d. (A premise clipped to its bounds gives Σh_i(ẑ)A_i = A(z') with z'
  // the projection of z(d̂) onto [z_min, z_max] ∋ z(d), which is no farther from z(d).)
  // For |d|, |d̂| <= dmax:
  //   |z(d) − z(d̂)| <= k2·||d| − |d̂|| + k3·|d + d̂|·|d − d̂| <= (k2 + 2k3·dmax)·|d − d̂|,
  // and d − d̂ = E e with E = (1,−1,0,0,0,0) (twist: (1,0,0,0,0)). Hence
  //   |φ| <= β_s |E e|,  β_s = (k2 + 2k3·dmax)·dmax,
  //   ‖Δ‖ = ‖H‖·|φ| <= ‖H‖·β_s·‖E‖·‖e‖      (|E e| <= ‖E‖‖e‖),
  // which is the closed-form certified upper bound of the β of Eq 35.
  Mismatch mm;
  mm.H = Mat::Zero(n, 1);
  mm.H(row4, 0) = -1.0 / p.Jm;
  mm.H(row5, 0) = 1.0 / p.Jg;
  mm.E = Mat::Zero(1, n);
  mm.E(0, 0) = 1.0;
  if (full) mm.E(0, 1) = -1.0;
  const double beta_s = (p.k2 + 2.0 * p.k3 * dmax) * dmax;
  m.beta_required_structured = beta_s;
  m.beta_required_upper = mm.H.norm() * beta_s * mm.E.norm();
  m.mismatch = mm;

  // DMVT (Zemouche et al. 2008): f(x) − f(x̂) = A(τ_g'(ξ)) e for some ξ between d and d̂ (the
  // same ξ serves rows 4 and 5, both driven by the one scalar τ_g). τ_g'(d) = k1 + 2k2|d| + 3k3d²
  // ∈ [k1, k1 + 2k2·dmax + 3k3·dmax²] on |d| <= dmax (k1 is the slope at d = 0; when the range
  // excludes 0 the true slopes fill a sub-interval: the box is larger than needed, still valid),
  // so the Jacobian box has 2 vertices.
  m.jacobian_vertices = {plant->A_of_z(p.k1), plant->A_of_z(p.k1 + 2.0 * p.k2 * dmax + 3.0 * p.k3 * dmax * dmax)};

  m.plant = plant;
  m.validate();
  return m;
}

}  // namespace tsobs
