// Compiling GiNaC expressions to a stack tape, evaluated at a point or over a box (expression.hpp,
// docs/design.md §11). GiNaC's own numeric evaluation (evalf) is orders of magnitude slower and
// knows no interval arithmetic; the tape is what the plant's f, the premises and the certified
// ranges run on.
#include "symbolic.hpp"

#include "tsobs/model/format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

namespace tsobs {

using GiNaC::ex;

namespace {

using Op = Tape::Op;
using Instr = Tape::Instr;

/// An enclosure of an exact GiNaC number: integers below 2^53 are exact doubles; anything else
/// (a rational such as 1/3) is to_double() widened by two ulps each way (CLN's conversion is
/// within one ulp).
Instr numeric_const(const GiNaC::numeric& q) {
  const double v = q.to_double();
  if (!std::isfinite(v)) throw std::invalid_argument("a constant of the expression overflows a double");
  if (q.is_integer() && std::abs(v) < 9007199254740992.0) return {Op::Const, 0, v, Interval(v)};
  const double inf = std::numeric_limits<double>::infinity();
  const double lo = std::nextafter(std::nextafter(v, -inf), -inf), hi = std::nextafter(std::nextafter(v, inf), inf);
  return {Op::Const, 0, v, Interval(lo, hi)};
}

/// A key of `e` that does not depend on GiNaC's term order. GiNaC orders the operands of sums
/// and products by hash values that include type addresses, which differ from run to run (ASLR):
/// compiled in GiNaC's order, the same file would sum its terms in another order in another
/// process, and the rules (hence the model fingerprint) would differ in the last bits.
std::string order_key(const ex& e, const SymbolSpace::Impl& sp) {
  std::ostringstream s;
  if (GiNaC::is_exactly_a<GiNaC::numeric>(e)) {
    // Not GiNaC's printer: CLN's number printing leaks a few bytes per call (LeakSanitizer in the
    // model-file fuzzer). The numbers here are small exact rationals, or else a double will do.
    const auto& q = GiNaC::ex_to<GiNaC::numeric>(e);
    const GiNaC::numeric lim(std::int64_t{1} << 40);
    if (q.is_rational() && GiNaC::abs(q.numer()) < lim && GiNaC::abs(q.denom()) < lim)
      s << "n" << q.numer().to_long() << "/" << q.denom().to_long();
    else
      s << "d" << std::hexfloat << q.to_double();
  } else if (GiNaC::is_a<GiNaC::symbol>(e)) {
    std::size_t i = 0;
    while (i < sp.variables.size() && !e.is_equal(sp.variables[i])) ++i;
    if (i < sp.variables.size()) {
      s << "v" << i;
    } else {
      i = 0;
      while (i < sp.parameters.size() && !e.is_equal(sp.parameters[i])) ++i;
      if (i < sp.parameters.size()) s << "p" << i;
      else s << "c" << GiNaC::ex_to<GiNaC::symbol>(e).get_name();
    }
  } else {
    std::vector<std::string> keys;
    for (std::size_t i = 0; i < e.nops(); ++i) keys.push_back(order_key(e.op(i), sp));
    if (GiNaC::is_exactly_a<GiNaC::add>(e) || GiNaC::is_exactly_a<GiNaC::mul>(e)) std::sort(keys.begin(), keys.end());
    s << (GiNaC::is_exactly_a<GiNaC::add>(e) ? "+" : GiNaC::is_exactly_a<GiNaC::mul>(e) ? "*" : GiNaC::is_exactly_a<GiNaC::power>(e) ? "^" : "f");
    if (GiNaC::is_a<GiNaC::function>(e)) s << GiNaC::ex_to<GiNaC::function>(e).get_name();
    s << "(";
    for (const auto& k : keys) s << k << ",";
    s << ")";
  }
  return s.str();
}

class Compiler {
 public:
  Compiler(const SymbolSpace::Impl& sp, const std::vector<double>& params) : sp_(sp), params_(params) {}

  void emit(const ex& e, int depth) {
    // GiNaC's trees are as deep as the parser allows (64) plus what differentiation adds.
    if (depth > 512) throw std::invalid_argument("expression too deeply nested to evaluate");
    if (GiNaC::is_exactly_a<GiNaC::numeric>(e)) {
      const auto& q = GiNaC::ex_to<GiNaC::numeric>(e);
      if (!q.is_real()) throw std::invalid_argument("a constant of the expression is not real");
      push(numeric_const(q));
      return;
    }
    if (GiNaC::is_a<GiNaC::symbol>(e)) {
      symbol(e);
      return;
    }
    if (GiNaC::is_exactly_a<GiNaC::add>(e) || GiNaC::is_exactly_a<GiNaC::mul>(e)) {
      // Operands in an order of their own (order_key), the same in every run.
      std::vector<std::pair<std::string, ex>> ops;
      for (std::size_t i = 0; i < e.nops(); ++i) ops.push_back({order_key(e.op(i), sp_), e.op(i)});
      std::stable_sort(ops.begin(), ops.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      for (const auto& [k, op] : ops) emit(op, depth + 1);
      const int n = static_cast<int>(e.nops());
      code_.push_back({GiNaC::is_exactly_a<GiNaC::add>(e) ? Op::Add : Op::Mul, n, 0.0, {}});
      stack_ -= n - 1;
      return;
    }
    if (GiNaC::is_exactly_a<GiNaC::power>(e)) {
      emit(e.op(0), depth + 1);
      const ex k = e.op(1);
      if (GiNaC::is_exactly_a<GiNaC::numeric>(k)) {
        const auto& q = GiNaC::ex_to<GiNaC::numeric>(k);
        if (q.is_integer() && GiNaC::abs(q) <= 1 << 20) {
          code_.push_back({Op::PowInt, static_cast<int>(q.to_long()), 0.0, {}});
          return;
        }
        if (q == GiNaC::numeric(1, 2)) {
          code_.push_back({Op::Sqrt, 0, 0.0, {}});
          return;
        }
      }
      emit(k, depth + 1);
      code_.push_back({Op::Pow, 0, 0.0, {}});
      --stack_;
      return;
    }
    if (GiNaC::is_a<GiNaC::function>(e)) {
      emit(e.op(0), depth + 1);
      code_.push_back({function_op(e), 0, 0.0, {}});
      return;
    }
    throw std::invalid_argument("cannot evaluate '" + printed(e) + "' (a second derivative of sinc, or an unsupported form)");
  }

  Tape::Instr& last() { return code_.back(); }
  std::vector<Instr> code_;
  int stack_ = 0, max_stack_ = 0;

 private:
  static std::string printed(const ex& e) {
    std::ostringstream s;
    s << e;
    return s.str();
  }
  void push(const Instr& i) {
    code_.push_back(i);
    max_stack_ = std::max(max_stack_, ++stack_);
  }
  void symbol(const ex& e) {
    for (std::size_t i = 0; i < sp_.variables.size(); ++i)
      if (e.is_equal(sp_.variables[i])) {
        push({Op::Var, static_cast<int>(i), 0.0, {}});
        return;
      }
    for (std::size_t i = 0; i < sp_.parameters.size(); ++i)
      if (e.is_equal(sp_.parameters[i])) {
        const double v = params_[i];
        push({Op::Const, 0, v, Interval(v)});
        return;
      }
    if (e.is_equal(sp_.pi)) {
      // π between the double below it and the next one up.
      const double lo = 3.141592653589793, hi = std::nextafter(lo, 4.0);
      push({Op::Const, 0, lo, Interval(lo, hi)});
      return;
    }
    const auto it = sp_.literal_values.find(e);
    if (it == sp_.literal_values.end()) throw std::invalid_argument("unknown symbol '" + printed(e) + "'");
    push({Op::Const, 0, it->second, Interval(it->second)});
  }
  static Op function_op(const ex& e) {
    if (GiNaC::is_the_function<GiNaC::sin_SERIAL>(e)) return Op::Sin;
    if (GiNaC::is_the_function<GiNaC::cos_SERIAL>(e)) return Op::Cos;
    if (GiNaC::is_the_function<GiNaC::tan_SERIAL>(e)) return Op::Tan;
    if (GiNaC::is_the_function<GiNaC::exp_SERIAL>(e)) return Op::Exp;
    if (GiNaC::is_the_function<GiNaC::log_SERIAL>(e)) return Op::Log;
    if (GiNaC::is_the_function<GiNaC::tanh_SERIAL>(e)) return Op::Tanh;
    if (GiNaC::is_the_function<ts_abs_SERIAL>(e)) return Op::Abs;
    if (GiNaC::is_the_function<ts_sign_SERIAL>(e)) return Op::Sign;
    if (GiNaC::is_the_function<ts_sinc_SERIAL>(e)) return Op::Sinc;
    if (GiNaC::is_the_function<ts_dsinc_SERIAL>(e)) return Op::Dsinc;
    throw std::invalid_argument("cannot evaluate the function in '" + printed(e) + "'");
  }
  const SymbolSpace::Impl& sp_;
  const std::vector<double>& params_;
};

double pow_real(double a, double y) { return std::pow(a, y); }

// Point and interval versions of the unary operations, selected by overloading.
double apply(Op op, double a) {
  switch (op) {
    case Op::Sqrt: return std::sqrt(a);
    case Op::Exp: return std::exp(a);
    case Op::Log: return std::log(a);
    case Op::Sin: return std::sin(a);
    case Op::Cos: return std::cos(a);
    case Op::Tan: return std::tan(a);
    case Op::Tanh: return std::tanh(a);
    case Op::Abs: return std::abs(a);
    case Op::Sign: return sign(a);
    case Op::Sinc: return sinc(a);
    case Op::Dsinc: return dsinc(a);
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}
Interval apply(Op op, const Interval& a) {
  switch (op) {
    case Op::Sqrt: return sqrt(a);
    case Op::Exp: return exp(a);
    case Op::Log: return log(a);
    case Op::Sin: return sin(a);
    case Op::Cos: return cos(a);
    case Op::Tan: return tan(a);
    case Op::Tanh: return tanh(a);
    case Op::Abs: return abs(a);
    case Op::Sign: return sign(a);
    case Op::Sinc: return sinc(a);
    case Op::Dsinc: return dsinc(a);
    default: return Interval::whole();
  }
}
double power_int(double a, int k) { return std::pow(a, k); }
Interval power_int(const Interval& a, int k) { return pow(a, k); }
double power(double a, double y) { return pow_real(a, y); }
Interval power(const Interval& a, const Interval& y) { return pow(a, y); }
double constant(const Instr& i, double) { return i.point; }
Interval constant(const Instr& i, const Interval&) { return i.range; }

}  // namespace

template <class T>
T Tape::run(const T* vars) const {
  T small[32];
  std::vector<T> big;
  T* st = small;
  if (max_stack_ > 32) {
    big.resize(static_cast<std::size_t>(max_stack_));
    st = big.data();
  }
  int top = 0;
  for (const Instr& i : code_) {
    switch (i.op) {
      case Op::Const: st[top++] = constant(i, T{}); break;
      case Op::Var: st[top++] = vars[i.arg]; break;
      case Op::Add: {
        T s = st[top - i.arg];
        for (int k = top - i.arg + 1; k < top; ++k) s = s + st[k];
        top -= i.arg;
        st[top++] = s;
        break;
      }
      case Op::Mul: {
        T s = st[top - i.arg];
        for (int k = top - i.arg + 1; k < top; ++k) s = s * st[k];
        top -= i.arg;
        st[top++] = s;
        break;
      }
      case Op::PowInt: st[top - 1] = power_int(st[top - 1], i.arg); break;
      case Op::Pow: {
        const T y = st[--top];
        st[top - 1] = power(st[top - 1], y);
        break;
      }
      default: st[top - 1] = apply(i.op, st[top - 1]); break;
    }
  }
  return st[0];
}

// The C twin of run<double>: the stack slots become locals, each assigned once, so every
// intermediate is rounded to the type as the tape rounds it, and sums and products keep its left
// to right order (C's + and * associate to the left). The library calls are the ones std:: makes
// for a double (glibc's), with two exceptions a C compiler would otherwise introduce: it rewrites
// pow(a, 2.0) with a constant exponent as a·a, which differs from glibc's pow in the last bit for
// about one argument in a thousand, so the operands of pow pass through volatile locals (read at
// run time, never folded); and sin and cos of one argument may become sincos, which gives glibc's
// sin and cos bits.
std::string Tape::c_statements(const CCode& code, const std::vector<std::string>& vars, const std::string& out,
                               const std::string& prefix) const {
  const std::string R = code.real();
  auto L = [&](double v) { return code.literal(v); };
  std::vector<std::string> st;  // the C name of each stack slot
  std::string s;
  int next = 0;
  auto fresh = [&](const std::string& value) {
    const std::string name = prefix + std::to_string(next++);
    s += "    const " + R + " " + name + " = " + value + ";\n";
    return name;
  };
  auto fold = [&](int count, const char* op) {
    std::string e = st[st.size() - static_cast<std::size_t>(count)];
    for (std::size_t k = st.size() - static_cast<std::size_t>(count) + 1; k < st.size(); ++k) e += std::string(" ") + op + " " + st[k];
    st.resize(st.size() - static_cast<std::size_t>(count));
    st.push_back(fresh(e));
  };
  auto power = [&](const std::string& base, const std::string& exponent) {
    const std::string b = prefix + std::to_string(next++) + "b", k = prefix + std::to_string(next++) + "k";
    s += "    volatile " + R + " " + b + " = " + base + ", " + k + " = " + exponent + ";\n";
    return fresh(code.fn("pow") + "(" + b + ", " + k + ")");
  };
  for (const Instr& i : code_) {
    switch (i.op) {
      case Op::Const: st.push_back(L(i.point)); break;
      case Op::Var:
        if (i.arg < 0 || static_cast<std::size_t>(i.arg) >= vars.size())
          throw std::invalid_argument("Tape::c_statements: variable " + std::to_string(i.arg) + " has no C expression");
        st.push_back(vars[static_cast<std::size_t>(i.arg)]);
        break;
      case Op::Add: fold(i.arg, "+"); break;
      case Op::Mul: fold(i.arg, "*"); break;
      case Op::PowInt: st.back() = power(st.back(), L(static_cast<double>(i.arg))); break;
      case Op::Pow: {
        const std::string y = st.back();
        st.pop_back();
        st.back() = power(st.back(), y);
        break;
      }
      default: {
        const std::string a = st.back();
        const std::string one = L(1.0), zero = L(0.0);  // sinc(0) = 1, as interval.cpp's sinc
        auto f = [&](const char* name) { return code.fn(name) + "(" + a + ")"; };
        std::string e;
        switch (i.op) {
          case Op::Sqrt: e = f("sqrt"); break;
          case Op::Exp: e = f("exp"); break;
          case Op::Log: e = f("log"); break;
          case Op::Sin: e = f("sin"); break;
          case Op::Cos: e = f("cos"); break;
          case Op::Tan: e = f("tan"); break;
          case Op::Tanh: e = f("tanh"); break;
          case Op::Abs: e = f("fabs"); break;
          case Op::Sinc: e = "(" + a + " == " + zero + " ? " + one + " : " + f("sin") + " / " + a + ")"; break;
          // sign and dsinc occur only in derivatives, which no generated observer evaluates.
          default: throw std::logic_error("Tape::c_statements: an operation of derivatives only");
        }
        st.back() = fresh(e);
        break;
      }
    }
  }
  if (st.size() != 1) throw std::logic_error("Tape::c_statements: the tape leaves " + std::to_string(st.size()) + " values");
  s += "    " + out + " = " + st.back() + ";\n";
  return s;
}

double Tape::eval(const double* vars) const { return run(vars); }
Interval Tape::eval(const Interval* vars) const { return run(vars); }

Tape compile(const Expression& e, const SymbolSpace& space, const std::vector<double>& parameter_values) {
  const SymbolSpace::Impl& sp = *space.impl();
  if (parameter_values.size() != sp.parameters.size())
    throw std::invalid_argument("compile: " + std::to_string(parameter_values.size()) + " parameter values for " +
                                std::to_string(sp.parameters.size()) + " parameters");
  for (std::size_t i = 0; i < parameter_values.size(); ++i)
    if (!std::isfinite(parameter_values[i]))
      throw std::invalid_argument("parameters." + sp.parameter_names[i] + ": must be finite");
  Compiler c(sp, parameter_values);
  c.emit(e.impl()->e, 0);
  Tape t;
  t.code_ = std::move(c.code_);
  t.max_stack_ = std::max(1, c.max_stack_);
  t.variables_ = e.variables();
  return t;
}

}  // namespace tsobs
