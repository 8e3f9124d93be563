// Expressions of plant files: the parser and the GiNaC side (expression.hpp, docs/design.md §11).
//
// The parser is tsobs's own (recursive descent, ~150 lines) and builds GiNaC expressions.
// GiNaC's parser reports every syntax error at "line 0, column 0", reads I, Pi, Euler and Catalan
// as constants, and evaluates numbers eagerly and exactly (9^9^9 would not finish); here each
// error has its position, only the listed names exist, and literals stay symbols (symbolic.hpp).
#include "symbolic.hpp"

#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

namespace tsobs {

using GiNaC::ex;

// ---- the GiNaC primitives ----------------------------------------------------------------------

namespace {

ex ts_abs_eval(const ex& x) {
  if (GiNaC::is_exactly_a<GiNaC::numeric>(x)) return GiNaC::abs(x);
  return ts_abs(x).hold();
}
ex ts_abs_deriv(const ex& x, unsigned) { return ts_sign(x); }
void ts_abs_print(const ex& x, const GiNaC::print_context& c) {
  c.s << "abs(";
  x.print(c);
  c.s << ")";
}
ex ts_sign_deriv(const ex&, unsigned) { return 0; }
void ts_sign_print(const ex& x, const GiNaC::print_context& c) {
  c.s << "sign(";
  x.print(c);
  c.s << ")";
}
ex ts_sinc_deriv(const ex& x, unsigned) { return ts_dsinc(x); }
void ts_sinc_print(const ex& x, const GiNaC::print_context& c) {
  c.s << "sinc(";
  x.print(c);
  c.s << ")";
}
void ts_dsinc_print(const ex& x, const GiNaC::print_context& c) {
  c.s << "dsinc(";
  x.print(c);
  c.s << ")";
}

}  // namespace

REGISTER_FUNCTION(ts_abs, eval_func(ts_abs_eval).derivative_func(ts_abs_deriv).print_func<GiNaC::print_context>(ts_abs_print))
REGISTER_FUNCTION(ts_sign, derivative_func(ts_sign_deriv).print_func<GiNaC::print_context>(ts_sign_print))
REGISTER_FUNCTION(ts_sinc, derivative_func(ts_sinc_deriv).print_func<GiNaC::print_context>(ts_sinc_print))
REGISTER_FUNCTION(ts_dsinc, print_func<GiNaC::print_context>(ts_dsinc_print))

// ---- symbols -----------------------------------------------------------------------------------

namespace {

const std::vector<std::string>& function_names() {
  static const std::vector<std::string> names = {"sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "sinc"};
  return names;
}

bool is_identifier(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

bool non_finite_word(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s == "nan" || s == "inf" || s == "infinity";
}

}  // namespace

ex SymbolSpace::Impl::literal(double v) {
  auto it = literals.find(v);
  if (it == literals.end()) {
    GiNaC::realsymbol s(fmt(v, kRoundTripDigits));
    it = literals.emplace(v, s).first;
    literal_values.emplace(s, v);
  }
  return it->second;
}

SymbolSpace::SymbolSpace(std::vector<std::string> variables, std::vector<std::string> parameters)
    : impl_(std::make_shared<Impl>()) {
  std::set<std::string> seen;
  auto check = [&](const std::string& name, const char* kind) {
    if (!is_identifier(name))
      throw std::invalid_argument(std::string(kind) + " '" + name +
                                  "' is not a name expressions can use (letters, digits and _, not starting with a digit)");
    if (name == "pi" || std::find(function_names().begin(), function_names().end(), name) != function_names().end() ||
        non_finite_word(name))
      throw std::invalid_argument(std::string(kind) + " '" + name + "' is reserved (a function or constant of expressions)");
    if (!seen.insert(name).second) throw std::invalid_argument(std::string(kind) + " '" + name + "' is defined twice");
  };
  for (const auto& v : variables) check(v, "variable");
  for (const auto& p : parameters) check(p, "parameter");
  impl_->variable_names = std::move(variables);
  impl_->parameter_names = std::move(parameters);
  for (const auto& v : impl_->variable_names) impl_->variables.emplace_back(v);
  for (const auto& p : impl_->parameter_names) impl_->parameters.emplace_back(p);
}

const std::vector<std::string>& SymbolSpace::variables() const { return impl_->variable_names; }
const std::vector<std::string>& SymbolSpace::parameters() const { return impl_->parameter_names; }

// ---- the parser --------------------------------------------------------------------------------

namespace {

constexpr std::size_t kMaxLength = 4000;
constexpr int kMaxDepth = 64;
constexpr int kMaxExactExponent = 64;

std::string list(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "none" : s;
}

bool is_numeric(const ex& e) { return GiNaC::is_exactly_a<GiNaC::numeric>(e); }

/// sin(a)·v^k with k < 0 and a/v constant → sinc(a)·(a/v)·v^(k+1); tan(a) likewise via
/// sinc(a)/cos(a). Applied bottom-up to every product.
ex rewrite_removable(const ex& e, const SymbolSpace::Impl& sp) {
  auto constant = [&](const ex& x) {
    for (const auto& v : sp.variables)
      if (x.has(v)) return false;
    return true;
  };
  if (GiNaC::is_exactly_a<GiNaC::numeric>(e) || GiNaC::is_a<GiNaC::symbol>(e)) return e;
  struct Map : GiNaC::map_function {
    const SymbolSpace::Impl& sp;
    explicit Map(const SymbolSpace::Impl& s) : sp(s) {}
    ex operator()(const ex& c) override { return rewrite_removable(c, sp); }
  } map(sp);
  ex mapped = e.map(map);
  if (!GiNaC::is_exactly_a<GiNaC::mul>(mapped)) return mapped;
  std::vector<ex> f;
  for (std::size_t i = 0; i < mapped.nops(); ++i) f.push_back(mapped.op(i));
  bool changed = false;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const bool is_sin = GiNaC::is_the_function<GiNaC::sin_SERIAL>(f[i]);
    const bool is_tan = GiNaC::is_the_function<GiNaC::tan_SERIAL>(f[i]);
    if (!is_sin && !is_tan) continue;
    const ex a = f[i].op(0);
    for (std::size_t k = 0; k < f.size(); ++k) {
      ex base = f[k], expo = 1;
      if (GiNaC::is_exactly_a<GiNaC::power>(f[k])) {
        base = f[k].op(0);
        expo = f[k].op(1);
      }
      if (k == i || !is_numeric(expo) || !GiNaC::ex_to<GiNaC::numeric>(expo).is_integer() ||
          !GiNaC::ex_to<GiNaC::numeric>(expo).is_negative())
        continue;
      const ex ratio = a / base;
      if (!constant(ratio) || constant(base)) continue;
      f[i] = is_sin ? ts_sinc(a) * ratio : ts_sinc(a) * ratio / GiNaC::cos(a);
      f[k] = GiNaC::pow(base, expo + 1);
      changed = true;
      break;
    }
  }
  if (!changed) return mapped;
  ex out = 1;
  for (const ex& x : f) out *= x;
  return out;
}

class Parser {
 public:
  Parser(const std::string& text, SymbolSpace::Impl& sp) : s_(text), sp_(sp) {}

  ex parse() {
    if (s_.size() > kMaxLength)
      throw ExpressionError("expression too long (" + std::to_string(s_.size()) + " characters, at most " +
                                std::to_string(kMaxLength) + ")",
                            kMaxLength);
    skip();
    if (pos_ == s_.size()) throw ExpressionError("empty expression", 0);
    ex e = expr(0);
    skip();
    if (pos_ != s_.size()) fail(std::string("unexpected '") + s_[pos_] + "' (expected an operator or the end)");
    return e;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw ExpressionError(what, pos_); }
  [[noreturn]] void fail_at(const std::string& what, std::size_t p) const { throw ExpressionError(what, p); }

  void skip() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  bool accept(char c) {
    skip();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  void enter(int depth) const {
    if (depth > kMaxDepth) fail("nested deeper than " + std::to_string(kMaxDepth) + " levels");
  }

  /// GiNaC arithmetic that can fail on constants (a pole: log(0), 0^-1) reports the position.
  template <class F>
  ex guarded(F&& f, std::size_t at) const {
    try {
      return f();
    } catch (const std::exception& e) {
      fail_at(std::string("undefined constant expression (") + e.what() + ")", at);
    }
  }

  ex expr(int depth) {
    enter(depth);
    ex e = term(depth + 1);
    for (;;) {
      skip();
      const std::size_t at = pos_;
      if (accept('+')) {
        const ex r = term(depth + 1);
        e = guarded([&] { return e + r; }, at);
      } else if (accept('-')) {
        const ex r = term(depth + 1);
        e = guarded([&] { return e - r; }, at);
      } else {
        return e;
      }
    }
  }

  ex term(int depth) {
    enter(depth);
    ex e = unary(depth + 1);
    for (;;) {
      skip();
      const std::size_t at = pos_;
      if (accept('*')) {
        const ex r = unary(depth + 1);
        e = guarded([&] { return e * r; }, at);
      } else if (accept('/')) {
        skip();
        const std::size_t den_at = pos_;
        const ex r = unary(depth + 1);
        if (is_numeric(r) && GiNaC::ex_to<GiNaC::numeric>(r).is_zero()) fail_at("division by zero", den_at);
        if (sp_.literal_values.count(r) && sp_.literal_values.at(r) == 0.0) fail_at("division by zero", den_at);
        e = guarded([&] { return e / r; }, at);
      } else {
        return e;
      }
    }
  }

  ex unary(int depth) {
    enter(depth);
    skip();
    if (accept('-')) {
      const ex r = unary(depth + 1);
      return -r;
    }
    if (accept('+')) return unary(depth + 1);
    return power(depth + 1);
  }

  ex power(int depth) {
    enter(depth);
    ex base = primary(depth + 1);
    skip();
    const std::size_t at = pos_;
    if (!accept('^')) return base;
    skip();
    const std::size_t exp_at = pos_;
    ex expo = unary(depth + 1);
    for (const auto& v : sp_.variables)
      if (expo.has(v)) fail_at("the exponent must be a constant (it may use parameters, not states or inputs)", exp_at);
    if (is_numeric(base) && is_numeric(expo)) {
      // Both exact numbers: fold them, exactly only while small (numbers never grow big here).
      const auto& b = GiNaC::ex_to<GiNaC::numeric>(base);
      const auto& k = GiNaC::ex_to<GiNaC::numeric>(expo);
      if (b.is_zero() && !k.is_positive()) fail_at("0 raised to a power <= 0", at);
      if (k.is_integer() && GiNaC::abs(k) <= kMaxExactExponent && b.is_integer() && GiNaC::abs(b) <= kMaxExactExponent)
        return GiNaC::pow(base, expo);
      const double v = std::pow(b.to_double(), k.to_double());
      if (!std::isfinite(v)) fail_at("constant overflows a double (or is undefined)", at);
      return sp_.literal(v);
    }
    return guarded([&] { return GiNaC::pow(base, expo); }, at);
  }

  ex number() {
    const std::size_t start = pos_;
    while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
    bool integer = true;
    if (pos_ < s_.size() && s_[pos_] == '.') {
      integer = false;
      ++pos_;
      while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
    }
    if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      std::size_t p = pos_ + 1;
      if (p < s_.size() && (s_[p] == '+' || s_[p] == '-')) ++p;
      if (p < s_.size() && std::isdigit(static_cast<unsigned char>(s_[p]))) {
        integer = false;
        pos_ = p;
        while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
      }
    }
    const std::string lit = s_.substr(start, pos_ - start);
    if (lit == ".") fail_at("a number needs digits", start);
    const double v = std::strtod(lit.c_str(), nullptr);
    if (!std::isfinite(v)) fail_at("constant " + lit + " overflows a double", start);
    (void)integer;
    // Small integers (exponents, 0, 1, 2) stay exact GiNaC numbers: x^2/x simplifies to x.
    if (v == std::round(v) && v <= kMaxExactExponent) return GiNaC::numeric(static_cast<long>(v));
    return sp_.literal(v);
  }

  ex primary(int depth) {
    enter(depth);
    skip();
    if (pos_ >= s_.size()) fail("unexpected end of the expression (expected a number, a name or '(')");
    const char c = s_[pos_];
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') return number();
    if (c == '(') {
      ++pos_;
      ex e = expr(depth + 1);
      if (!accept(')')) fail("expected ')'");
      return e;
    }
    if (!(std::isalpha(static_cast<unsigned char>(c)) || c == '_'))
      fail(std::string("unexpected '") + c + "' (expected a number, a name or '(')");
    const std::size_t start = pos_;
    while (pos_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_')) ++pos_;
    const std::string name = s_.substr(start, pos_ - start);
    skip();
    const bool call = pos_ < s_.size() && s_[pos_] == '(';
    const auto& fn = function_names();
    if (call) {
      if (std::find(fn.begin(), fn.end(), name) == fn.end())
        fail_at("unknown function '" + name + "' (functions: " + list(fn) + ")", start);
      ++pos_;
      const ex a = expr(depth + 1);
      if (!accept(')')) fail("expected ')' closing " + name + "(");
      return guarded([&]() -> ex {
        if (name == "sin") return GiNaC::sin(a);
        if (name == "cos") return GiNaC::cos(a);
        if (name == "tan") return GiNaC::tan(a);
        if (name == "exp") return GiNaC::exp(a);
        if (name == "log") return GiNaC::log(a);
        if (name == "sqrt") return GiNaC::sqrt(a);
        if (name == "abs") return ts_abs(a);
        if (name == "tanh") return GiNaC::tanh(a);
        return ts_sinc(a);
      }, start);
    }
    if (std::find(fn.begin(), fn.end(), name) != fn.end()) fail_at("'" + name + "' is a function: write " + name + "(...)", start);
    for (std::size_t i = 0; i < sp_.variable_names.size(); ++i)
      if (sp_.variable_names[i] == name) return sp_.variables[i];
    for (std::size_t i = 0; i < sp_.parameter_names.size(); ++i)
      if (sp_.parameter_names[i] == name) return sp_.parameters[i];
    if (name == "pi") return sp_.pi;
    if (non_finite_word(name)) fail_at("non-finite constant '" + name + "' is not allowed (every number must be finite)", start);
    fail_at("unknown name '" + name + "' (variables: " + list(sp_.variable_names) + "; parameters: " +
                list(sp_.parameter_names) + ")",
            start);
  }

  const std::string& s_;
  SymbolSpace::Impl& sp_;
  std::size_t pos_ = 0;
};

}  // namespace

Expression parse_expression(const std::string& text, const SymbolSpace& space) {
  Parser p(text, *space.impl());
  const ex e = p.parse();
  ex r;
  try {
    r = rewrite_removable(e, *space.impl());
  } catch (const std::exception& err) {
    throw ExpressionError(std::string("undefined expression (") + err.what() + ")", 0);
  }
  return Expression(std::make_shared<const Expression::Impl>(Expression::Impl{r, space.impl()}));
}

// ---- Expression --------------------------------------------------------------------------------

Expression::Expression() : impl_(std::make_shared<const Impl>(Impl{ex(0), nullptr})) {}

Expression Expression::constant(const SymbolSpace& space, double v) {
  if (!std::isfinite(v)) throw std::invalid_argument("constant: must be finite");
  ex e = v == 0.0 ? ex(0) : (v == std::round(v) && std::abs(v) <= kMaxExactExponent ? ex(GiNaC::numeric(static_cast<long>(v)))
                                                                                    : space.impl()->literal(v));
  return Expression(std::make_shared<const Impl>(Impl{e, space.impl()}));
}

std::vector<int> Expression::variables() const {
  std::vector<int> out;
  if (!impl_->space) return out;
  for (std::size_t i = 0; i < impl_->space->variables.size(); ++i)
    if (impl_->e.has(impl_->space->variables[i])) out.push_back(static_cast<int>(i));
  return out;
}

Expression Expression::diff(int var) const {
  if (!impl_->space) return Expression();
  if (var < 0 || var >= static_cast<int>(impl_->space->variables.size()))
    throw std::invalid_argument("diff: variable index " + std::to_string(var) + " out of range");
  return Expression(std::make_shared<const Impl>(Impl{impl_->e.diff(impl_->space->variables[static_cast<std::size_t>(var)]),
                                                      impl_->space}));
}

bool Expression::equals(const Expression& other) const { return impl_->e.is_equal(other.impl_->e); }

std::string Expression::str() const {
  std::ostringstream s;
  s << impl_->e;
  return s.str();
}

}  // namespace tsobs
