// The sector-nonlinearity construction of a plant file's T-S model (sector_model.hpp,
// docs/design.md §11).
#include "tsobs/model/sector_model.hpp"
#include "tsobs/model/format.hpp"

#include "symbolic.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace tsobs {

using GiNaC::ex;

void SectorSettings::validate() const {
  if (max_premises < 0 || max_premises > 20)
    throw std::invalid_argument("max_premises: must be in [0, 20], got " + std::to_string(max_premises));
  if (max_jacobian_entries < 0 || max_jacobian_entries > 16)
    throw std::invalid_argument("max_jacobian_entries: must be in [0, 16], got " + std::to_string(max_jacobian_entries));
  range.validate();
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string entry_name(const char* m, std::size_t r, std::size_t c) {
  return std::string(m) + "[" + std::to_string(r) + "][" + std::to_string(c) + "]";
}

// ---- Certified upper bound of the β of Eq 35 ------------------------------------------------
// The rules are A_i = A(v_i) with A(z) = A0 + Σ_j z_j A^(j) affine in z, so Σ_i h_i A_i = A(clip z)
// and, since z_j(x) lies in [min_j, max_j] on the domain,
//   Δ = Σ_j (z_j(x) − clip ẑ_j) (A^(j) x + B^(j) u),   |z_j − clip ẑ_j| <= |z_j(x) − z_j(x̂)|
// (clipping onto an interval that contains z_j moves ẑ_j towards it). The box is convex, so the
// mean value theorem (Clarke's, for |·|) gives |z_j(x) − z_j(x̂)| <= G_j ‖e‖ with G_j the
// certified sup of ‖∇z_j‖₂ over the domain. With |A^(j) x + B^(j) u| <= |A^(j)| x̄ + |B^(j)| ū
// entrywise (x̄, ū the largest magnitudes on the domain and the input range):
//   ‖Δ‖ <= ‖ Σ_j G_j (|A^(j)| x̄ + |B^(j)| ū) ‖₂ · ‖e‖.
// Every term is nonnegative: rounding is covered by a relative 4(n + P)·ε on the result (one
// rounding per operation, each at most ε relative).
double sector_beta_bound(const SectorForm& sf, const Box& domain, const std::optional<Box>& input_range) {
  const auto n = domain.lo.size();
  const Vec xbar = domain.lo.cwiseAbs().cwiseMax(domain.hi.cwiseAbs());
  Vec w = Vec::Zero(n);
  for (std::size_t j = 0; j < sf.A_dir.size(); ++j) {
    Vec t = sf.A_dir[j].cwiseAbs() * xbar;
    if (sf.B_dir[j].size() > 0 && sf.B_dir[j].cwiseAbs().maxCoeff() > 0.0) {
      if (!input_range) return kInf;
      t += sf.B_dir[j].cwiseAbs() * input_range->lo.cwiseAbs().cwiseMax(input_range->hi.cwiseAbs());
    }
    if (t.maxCoeff() == 0.0) continue;
    if (!std::isfinite(sf.premise_lipschitz[j])) return kInf;
    w += sf.premise_lipschitz[j] * t;
  }
  const double eps = std::numeric_limits<double>::epsilon();
  return w.norm() * (1.0 + 4.0 * (static_cast<double>(n) + static_cast<double>(sf.A_dir.size())) * eps);
}

/// x = A(x)x + B(x)u as written, compiled: f, its Jacobian and the premises.
class SectorPlant final : public Plant {
 public:
  SectorPlant(int n, int m, int vars, std::vector<Tape> f, std::vector<Tape> jac, std::vector<Tape> premises)
      : n_(n), m_(m), vars_(vars), f_(std::move(f)), jac_(std::move(jac)), prem_(std::move(premises)) {}
  int states() const override { return n_; }
  int inputs() const override { return m_; }
  std::string description() const override { return "the plant file's own x' = A(x)x + B(x)u"; }
  Vec f(const Vec& x, const Vec& u) const override {
    const std::vector<double> v = vars(x, u);
    Vec dx(n_);
    for (int k = 0; k < n_; ++k) dx(k) = f_[static_cast<std::size_t>(k)].eval(v.data());
    return dx;
  }
  Mat jacobian(const Vec& x, const Vec& u) const override {
    const std::vector<double> v = vars(x, u);
    Mat J(n_, n_);
    for (int k = 0; k < n_; ++k)
      for (int l = 0; l < n_; ++l) J(k, l) = jac_[static_cast<std::size_t>(k * n_ + l)].eval(v.data());
    return J;
  }
  Vec premises(const Vec& x) const override {
    const std::vector<double> v = vars(x, Vec::Zero(m_));
    Vec q(static_cast<Eigen::Index>(prem_.size()));
    for (std::size_t j = 0; j < prem_.size(); ++j) q(static_cast<Eigen::Index>(j)) = prem_[j].eval(v.data());
    return q;
  }
  /// The premise and f tapes as C (Tape::c_statements), each in a block of its own; the
  /// variables as premises() and f() fill them (premises: u = 0, any further variable 0).
  std::optional<PlantCSource> c_source(const CCode& code) const override {
    std::vector<std::string> xu(static_cast<std::size_t>(vars_), code.literal(0.0));
    for (int k = 0; k < n_; ++k) xu[static_cast<std::size_t>(k)] = "x[" + std::to_string(k) + "]";
    std::vector<std::string> x_only = xu;
    for (int k = 0; k < m_; ++k) xu[static_cast<std::size_t>(n_ + k)] = "u[" + std::to_string(k) + "]";
    PlantCSource out;
    for (std::size_t j = 0; j < prem_.size(); ++j)
      out.premises += "  {\n" + prem_[j].c_statements(code, x_only, "q[" + std::to_string(j) + "]") + "  }\n";
    std::string f;
    for (int k = 0; k < n_; ++k)
      f += "  {\n" + f_[static_cast<std::size_t>(k)].c_statements(code, xu, "dx[" + std::to_string(k) + "]") + "  }\n";
    out.f = f;
    return out;
  }

 private:
  std::vector<double> vars(const Vec& x, const Vec& u) const {
    if (x.size() != n_) throw std::invalid_argument("x: has " + std::to_string(x.size()) + " entries, expected " + std::to_string(n_));
    if (u.size() != m_) throw std::invalid_argument("u: has " + std::to_string(u.size()) + " entries, expected " + std::to_string(m_));
    std::vector<double> v(static_cast<std::size_t>(vars_), 0.0);
    for (int k = 0; k < n_; ++k) v[static_cast<std::size_t>(k)] = x(k);
    for (int k = 0; k < m_; ++k) v[static_cast<std::size_t>(n_ + k)] = u(k);
    return v;
  }
  int n_, m_, vars_;
  std::vector<Tape> f_, jac_, prem_;
};

/// Upper bound on the number of terms expand() can produce (capped), so that no input makes it
/// run away: (a + b)^64 · (c + d)^64 · … is refused before it is expanded.
double expanded_terms(const ex& e) {
  const double cap = 1e9;
  if (GiNaC::is_exactly_a<GiNaC::add>(e)) {
    double s = 0.0;
    for (std::size_t i = 0; i < e.nops(); ++i) s = std::min(cap, s + expanded_terms(e.op(i)));
    return s;
  }
  if (GiNaC::is_exactly_a<GiNaC::mul>(e)) {
    double p = 1.0;
    for (std::size_t i = 0; i < e.nops(); ++i) p = std::min(cap, p * expanded_terms(e.op(i)));
    return p;
  }
  if (GiNaC::is_exactly_a<GiNaC::power>(e) && GiNaC::is_exactly_a<GiNaC::numeric>(e.op(1))) {
    const auto& k = GiNaC::ex_to<GiNaC::numeric>(e.op(1));
    if (k.is_pos_integer()) return std::min(cap, std::pow(expanded_terms(e.op(0)), k.to_double()));
  }
  return 1.0;
}

/// An entry as c0 + Σ_j c_j z_j with constant c's.
struct Affine {
  ex c0;
  std::vector<ex> c;  ///< one per premise
};

class Builder {
 public:
  struct Entry {
    int which;  ///< 0: A, 1: B
    std::size_t r, c;
    ex e;
    std::string field, text;
    int premise = -1;  ///< plain construction: the premise this entry is
  };


  Builder(const QuasiLpvPlant& p, const SectorSettings& s) : p_(p), s_(s) {
    n_ = static_cast<int>(p.states.size());
    m_ = static_cast<int>(p.inputs.size());
    declared_ = !p.premises.empty();
    std::vector<std::string> vars = p.states;
    vars.insert(vars.end(), p.inputs.begin(), p.inputs.end());
    for (const auto& [name, _] : p.premises) vars.push_back(name);
    try {
      space_ = std::make_unique<SymbolSpace>(vars, p.parameter_names);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("states: ") + e.what());
    }
    for (const auto& sym : space_->impl()->variables) syms_.push_back(sym);
  }

  TSModel build() {
    const auto t0 = Clock::now();
    check_shapes();
    parse_premises();
    parse_entries();
    if (!declared_) choose_premises();
    bound_premises();
    TSModel m = rules();
    attach_plant(m);
    report_.total_time_s = since(t0);
    sector_->report = report_;
    m.sector = sector_;
    return m;
  }

 private:
  [[noreturn]] static void fail(const std::string& field, const std::string& what) {
    throw std::invalid_argument(field + ": " + what);
  }
  bool uses(const ex& e, int first, int count) const {
    for (int i = first; i < first + count; ++i)
      if (e.has(syms_[static_cast<std::size_t>(i)])) return true;
    return false;
  }
  bool uses_states(const ex& e) const { return uses(e, 0, n_); }
  bool uses_inputs(const ex& e) const { return uses(e, n_, m_); }
  bool uses_premises(const ex& e) const { return uses(e, n_ + m_, static_cast<int>(p_.premises.size())); }
  std::vector<int> states_of(const ex& e) const {
    std::vector<int> out;
    for (int i = 0; i < n_; ++i)
      if (e.has(syms_[static_cast<std::size_t>(i)])) out.push_back(i);
    return out;
  }
  Tape tape(const ex& e, const std::string& field) const {
    try {
      return compile(Expression(std::make_shared<const Expression::Impl>(Expression::Impl{e, space_->impl()})), *space_,
                     p_.parameter_values);
    } catch (const std::invalid_argument& err) {
      fail(field, err.what());
    }
  }
  /// The value of a constant expression (parameters substituted), finite.
  double value(const ex& e, const std::string& field) const {
    const Tape t = tape(e, field);
    const std::vector<double> zeros(static_cast<std::size_t>(num_vars()), 0.0);
    const double v = t.eval(zeros.data());
    if (!std::isfinite(v)) fail(field, "the constant evaluates to " + fmt(v) + " (parameters substituted)");
    return v;
  }
  int num_vars() const { return n_ + m_ + static_cast<int>(p_.premises.size()); }
  std::vector<Interval> domain_box(bool with_inputs) const {
    std::vector<Interval> b(static_cast<std::size_t>(num_vars()), Interval(0.0));
    for (int k = 0; k < n_; ++k) b[static_cast<std::size_t>(k)] = Interval(p_.domain.lo(k), p_.domain.hi(k));
    if (with_inputs && p_.input_range)
      for (int k = 0; k < m_; ++k) b[static_cast<std::size_t>(n_ + k)] = Interval(p_.input_range->lo(k), p_.input_range->hi(k));
    return b;
  }

  void check_shapes() const {
    if (p_.A.size() != static_cast<std::size_t>(n_)) fail("A", "has " + std::to_string(p_.A.size()) + " rows, expected " + std::to_string(n_));
    for (std::size_t r = 0; r < p_.A.size(); ++r)
      if (p_.A[r].size() != static_cast<std::size_t>(n_))
        fail("A", "row " + std::to_string(r) + " has " + std::to_string(p_.A[r].size()) + " entries, expected " + std::to_string(n_));
    if (p_.B.size() != static_cast<std::size_t>(n_)) fail("B", "has " + std::to_string(p_.B.size()) + " rows, expected " + std::to_string(n_));
    for (std::size_t r = 0; r < p_.B.size(); ++r)
      if (p_.B[r].size() != static_cast<std::size_t>(m_))
        fail("B", "row " + std::to_string(r) + " has " + std::to_string(p_.B[r].size()) + " entries, expected " + std::to_string(m_));
    if (p_.parameter_values.size() != p_.parameter_names.size()) fail("parameters", "names and values differ in number");
    if (p_.domain.lo.size() != n_ || p_.domain.hi.size() != n_) fail("domain", "needs a range for every state");
  }

  void parse_premises() {
    for (std::size_t j = 0; j < p_.premises.size(); ++j) {
      const std::string field = "premises." + p_.premises[j].first;
      ex e;
      try {
        e = parse_expression(p_.premises[j].second, *space_).impl()->e;
      } catch (const ExpressionError& err) {
        fail(field, err.what());
      }
      if (uses_premises(e)) fail(field, "a premise may not use another premise");
      if (uses_inputs(e)) fail(field, "a premise may depend on the states only, not on the inputs");
      if (!uses_states(e)) fail(field, "constant (it uses no state): not a premise");
      premise_ex_.push_back(e);
      premise_text_.push_back(p_.premises[j].second);
      premise_name_.push_back(p_.premises[j].first);
      premise_field_.push_back(field);
    }
  }

  void parse_entries() {
    for (int which = 0; which < 2; ++which) {
      const auto& M = which == 0 ? p_.A : p_.B;
      const char* mname = which == 0 ? "A" : "B";
      for (std::size_t r = 0; r < M.size(); ++r)
        for (std::size_t c = 0; c < M[r].size(); ++c) {
          const std::string field = entry_name(mname, r, c);
          ex e;
          try {
            e = parse_expression(M[r][c], *space_).impl()->e;
          } catch (const ExpressionError& err) {
            fail(field, err.what());
          }
          if (uses_inputs(e)) fail(field, std::string(mname) + "(x) may depend on the states only, not on the inputs");
          if (declared_ && uses_states(e))
            fail(field, "with premises declared, an entry is written in the premises and parameters only (it uses the states directly)");
          entries_.push_back({which, r, c, e, field, M[r][c]});
        }
    }
  }

  /// Plain construction: each distinct non-constant entry is one premise (in row order, A then B).
  void choose_premises() {
    for (Entry& en : entries_) {
      if (!uses_states(en.e)) continue;
      std::size_t j = 0;
      while (j < premise_ex_.size() && !premise_ex_[j].is_equal(en.e)) ++j;
      if (j == premise_ex_.size()) {
        premise_ex_.push_back(en.e);
        premise_text_.push_back(en.text);
        premise_name_.push_back("z" + std::to_string(j + 1));
        premise_field_.push_back(en.field);
      }
      en.premise = static_cast<int>(j);
    }
  }

  void bound_premises() {
    const int P = static_cast<int>(premise_ex_.size());
    if (P > s_.max_premises) {
      std::string names;
      for (int j = 0; j < P; ++j) names += (j ? "; " : "") + premise_field_[static_cast<std::size_t>(j)] + " = " + premise_text_[static_cast<std::size_t>(j)];
      fail(declared_ ? "premises" : "A", std::to_string(P) + " premises (" + names + ") would need 2^" + std::to_string(P) +
                                             " rules; at most " + std::to_string(s_.max_premises) +
                                             " premises (max_premises). Declare fewer premises and write the entries in them");
    }
    const auto t0 = Clock::now();
    const std::vector<Interval> box = domain_box(false);
    sector_ = std::make_shared<SectorForm>();
    for (int j = 0; j < P; ++j) {
      const auto ju = static_cast<std::size_t>(j);
      const std::string& field = premise_field_[ju];
      const Tape t = tape(premise_ex_[ju], field);
      const RangeResult rr = certified_range(t, box, s_.range);
      if (!rr.certified.bounded())
        fail(field, "'" + premise_text_[ju] + "' is not bounded on the domain (its interval enclosure is " + rr.certified.str() +
                        "): a division by an expression that vanishes in the domain, a log or sqrt of a value <= 0, or a "
                        "pole of tan; a removable singularity must be written sin(u)/u or sinc(u)");
      SectorReport::PremiseRange pr;
      pr.name = premise_name_[ju];
      pr.expression = premise_text_[ju];
      pr.certified = rr.certified;
      pr.sampled_lo = rr.sampled_lo;
      pr.sampled_hi = rr.sampled_hi;
      pr.depends_on = states_of(premise_ex_[ju]);
      pr.boxes = rr.boxes;
      pr.converged = rr.converged;
      pr.lipschitz = lipschitz(premise_ex_[ju], pr.depends_on, box);
      report_.premises.push_back(pr);
      premise_tapes_.push_back(t);
    }
    report_.range_time_s = since(t0);
  }

  /// Certified sup ‖∇z‖₂ over the box: each partial derivative's certified range, the largest
  /// magnitudes combined with upward rounding (+inf when one is unbounded or cannot be formed).
  double lipschitz(const ex& z, const std::vector<int>& deps, const std::vector<Interval>& box) const {
    double s = 0.0;
    for (int l : deps) {
      Tape d;
      try {
        d = compile(Expression(std::make_shared<const Expression::Impl>(
                        Expression::Impl{z.diff(GiNaC::ex_to<GiNaC::symbol>(syms_[static_cast<std::size_t>(l)])), space_->impl()})),
                    *space_, p_.parameter_values);
      } catch (const std::invalid_argument&) {
        return kInf;
      }
      const RangeResult rr = certified_range(d, box, s_.range);
      if (!rr.certified.bounded()) return kInf;
      const double g = rr.certified.mag();
      s = std::nextafter(s + std::nextafter(g * g, kInf), kInf);
    }
    return std::nextafter(std::sqrt(s), kInf);
  }

  /// Entry as c0 + Σ c_j z_j.
  Affine affine(const Entry& en) const {
    const std::size_t P = premise_ex_.size();
    Affine a{en.e, std::vector<ex>(P, ex(0))};
    if (!declared_) {
      if (en.premise >= 0) {
        a.c0 = 0;
        a.c[static_cast<std::size_t>(en.premise)] = 1;
      }
      return a;
    }
    ex rest = en.e;
    for (std::size_t j = 0; j < P; ++j) {
      const ex& q = syms_[static_cast<std::size_t>(n_ + m_) + j];
      a.c[j] = en.e.diff(GiNaC::ex_to<GiNaC::symbol>(q));
      if (uses_premises(a.c[j]))
        fail(en.field, "not affine in the premises (the coefficient of " + premise_name_[j] + " depends on the premises)");
      rest = rest - a.c[j] * q;
    }
    if (uses_premises(rest)) {
      if (expanded_terms(rest) > 1e4) fail(en.field, "too large to show that it is affine in the premises");
      rest = rest.expand();
    }
    if (uses_premises(rest)) fail(en.field, "not affine in the premises");
    a.c0 = rest;
    return a;
  }

  TSModel rules() {
    const int P = static_cast<int>(premise_ex_.size());
    SectorForm& sf = *sector_;
    sf.A0 = Mat::Zero(n_, n_);
    sf.B0 = Mat::Zero(n_, m_);
    sf.A_dir.assign(static_cast<std::size_t>(P), Mat::Zero(n_, n_));
    sf.B_dir.assign(static_cast<std::size_t>(P), Mat::Zero(n_, m_));
    for (const Entry& en : entries_) {
      const Affine a = affine(en);
      Mat& M0 = en.which == 0 ? sf.A0 : sf.B0;
      const auto r = static_cast<Eigen::Index>(en.r), c = static_cast<Eigen::Index>(en.c);
      M0(r, c) = value(a.c0, en.field);
      for (int j = 0; j < P; ++j) {
        const ex& cj = a.c[static_cast<std::size_t>(j)];
        if (cj.is_zero()) continue;
        (en.which == 0 ? sf.A_dir : sf.B_dir)[static_cast<std::size_t>(j)](r, c) = value(cj, en.field);
      }
    }
    for (const auto& pr : report_.premises) sf.premise_lipschitz.push_back(pr.lipschitz);
    sf.beta_upper = sector_beta_bound(sf, p_.domain, p_.input_range);

    TSModel m;
    m.states = p_.states;
    m.inputs = p_.inputs;
    m.outputs = p_.outputs;
    m.C = p_.C;
    m.domain = p_.domain;
    m.input_range = p_.input_range;
    for (int j = 0; j < P; ++j) {
      const auto& pr = report_.premises[static_cast<std::size_t>(j)];
      Premise q;
      q.name = pr.name;
      q.min = pr.certified.lo;
      q.max = pr.certified.hi;
      q.depends_on = pr.depends_on;
      q.expression = pr.expression;
      if (!(q.min < q.max))
        fail(premise_field_[static_cast<std::size_t>(j)], "'" + pr.expression + "' is constant on the domain (" + fmt(q.min) +
                                                              "): write it as that constant");
      m.premises.push_back(q);
    }
    // Rule i (Table 2 order): premise j at its Max when Big, its Min when Small.
    const int r = 1 << P;
    for (int i = 0; i < r; ++i) {
      Mat A = sf.A0, B = sf.B0;
      for (int j = 0; j < P; ++j) {
        const double v = rule_bit(i, j, P) ? m.premises[static_cast<std::size_t>(j)].max : m.premises[static_cast<std::size_t>(j)].min;
        A += v * sf.A_dir[static_cast<std::size_t>(j)];
        B += v * sf.B_dir[static_cast<std::size_t>(j)];
      }
      m.A.push_back(A);
      m.B.push_back(B);
    }
    return m;
  }

  /// f = A(x)x + B(x)u in the states (declared premises substituted), its Jacobian, the premise
  /// tapes, and the certified Jacobian box with its vertices.
  void attach_plant(TSModel& m) {
    GiNaC::exmap subst;
    for (std::size_t j = 0; j < p_.premises.size(); ++j) subst[syms_[static_cast<std::size_t>(n_ + m_) + j]] = premise_ex_[j];
    std::vector<ex> f(static_cast<std::size_t>(n_), ex(0));
    for (const Entry& en : entries_) {
      const ex e = subst.empty() ? en.e : en.e.subs(subst);
      const ex& var = syms_[en.which == 0 ? en.c : static_cast<std::size_t>(n_) + en.c];
      f[en.r] += e * var;
    }
    std::vector<Tape> ft, jt;
    std::vector<ex> jac;
    for (int k = 0; k < n_; ++k) {
      ft.push_back(tape(f[static_cast<std::size_t>(k)], "A"));
      for (int l = 0; l < n_; ++l) {
        jac.push_back(f[static_cast<std::size_t>(k)].diff(GiNaC::ex_to<GiNaC::symbol>(syms_[static_cast<std::size_t>(l)])));
        try {
          jt.push_back(compile(Expression(std::make_shared<const Expression::Impl>(Expression::Impl{jac.back(), space_->impl()})),
                               *space_, p_.parameter_values));
        } catch (const std::invalid_argument& e) {
          fail("A", std::string("the Jacobian cannot be evaluated: ") + e.what());
        }
      }
    }
    jacobian_box(m, jt);
    m.plant = std::make_shared<SectorPlant>(n_, m_, num_vars(), std::move(ft), std::move(jt), premise_tapes_);
    nlohmann::json c;
    c["parameters"] = nlohmann::json::object();
    for (std::size_t i = 0; i < p_.parameter_names.size(); ++i) c["parameters"][p_.parameter_names[i]] = p_.parameter_values[i] + 0.0;
    c["premises"] = p_.premises;
    c["A"] = p_.A;
    c["B"] = p_.B;
    c["max_premises"] = s_.max_premises;
    sector_->canonical = c.dump();
    sector_->source = p_;
    sector_->settings = s_;
  }

  void jacobian_box(TSModel& m, const std::vector<Tape>& jt) {
    const std::vector<Interval> box = domain_box(true);
    Mat J0 = Mat::Zero(n_, n_);
    std::vector<std::pair<int, Interval>> varying;
    std::string note;
    for (int k = 0; k < n_ && note.empty(); ++k)
      for (int l = 0; l < n_ && note.empty(); ++l) {
        const Tape& t = jt[static_cast<std::size_t>(k * n_ + l)];
        const std::string at = "(" + std::to_string(k + 1) + "," + std::to_string(l + 1) + ")";
        bool needs_u = false;
        for (int v : t.variables()) needs_u = needs_u || (v >= n_ && v < n_ + m_);
        if (needs_u && !p_.input_range) {
          note = "the Jacobian entry " + at + " depends on the input, and the file gives no input_range";
          break;
        }
        if (t.is_constant()) {
          const std::vector<double> zeros(static_cast<std::size_t>(num_vars()), 0.0);
          J0(k, l) = t.eval(zeros.data());
          continue;
        }
        const RangeResult rr = certified_range(t, box, s_.range);
        if (!rr.certified.bounded()) {
          note = "the Jacobian entry " + at + " is not bounded on the domain (enclosure " + rr.certified.str() + ")";
          break;
        }
        if (rr.certified.lo == rr.certified.hi) {
          J0(k, l) = rr.certified.lo;
        } else {
          varying.push_back({k * n_ + l, rr.certified});
          report_.jacobian_entries.push_back({at, rr.certified});
          if (static_cast<int>(varying.size()) > s_.max_jacobian_entries) {  // no need to bound the rest
            note = "more than " + std::to_string(s_.max_jacobian_entries) + " Jacobian entries vary on the domain: over 2^" +
                   std::to_string(s_.max_jacobian_entries) + " vertices (max_jacobian_entries)";
            break;
          }
        }
      }
    if (!note.empty()) {
      report_.jacobian_note = note;
      return;
    }
    const int q = static_cast<int>(varying.size());
    for (int v = 0; v < (1 << q); ++v) {
      Mat J = J0;
      for (int e = 0; e < q; ++e) {
        const auto& [idx, range] = varying[static_cast<std::size_t>(e)];
        J(idx / n_, idx % n_) = ((v >> (q - 1 - e)) & 1) ? range.hi : range.lo;
      }
      m.jacobian_vertices.push_back(J);
    }
  }

  const QuasiLpvPlant& p_;
  const SectorSettings& s_;
  int n_ = 0, m_ = 0;
  bool declared_ = false;
  std::unique_ptr<SymbolSpace> space_;
  std::vector<ex> syms_;
  std::vector<Entry> entries_;
  std::vector<ex> premise_ex_;
  std::vector<std::string> premise_text_, premise_name_, premise_field_;
  std::vector<Tape> premise_tapes_;
  std::shared_ptr<SectorForm> sector_;
  SectorReport report_;
};

}  // namespace

TSModel make_sector_model(const QuasiLpvPlant& plant, const SectorSettings& settings) {
  settings.validate();
  return Builder(plant, settings).build();
}

}  // namespace tsobs
