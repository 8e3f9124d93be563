#pragma once
// Expressions of a plant file (docs/design.md §11): parsed by tsobs's own recursive-descent
// parser into GiNaC expressions, which do the algebra (canonical form, differentiation), then
// compiled to a tape that evaluates at a point (double) or over a box (Interval).
//
// Grammar (whitespace between tokens is ignored):
//   expr    := term (('+' | '-') term)*
//   term    := unary (('*' | '/') unary)*
//   unary   := ('+' | '-') unary | power
//   power   := primary ('^' unary)?           right-associative; the exponent must be constant
//   primary := number | name | function '(' expr ')' | '(' expr ')'
//   function: sin cos tan exp log sqrt abs tanh sinc      constant: pi
// A name is a variable (a state or an input) or a parameter. A number denotes the double
// nearest to it, like a JSON number. sin(u)/u (and sin(c·u)/u, tan(u)/u) is rewritten as the
// removable-singularity primitive sinc, so it evaluates to its limit at u = 0 and has a finite
// enclosure there.
// Limits that keep any input cheap (the model-file fuzzer reaches this parser): 4000 characters,
// nesting 64 deep; integer exponents up to 64 are kept exact, larger constants are doubles.

#include "tsobs/model/c_code.hpp"
#include "tsobs/model/interval.hpp"

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs {

/// A syntax or meaning error at a 0-based character position of the expression text.
class ExpressionError : public std::invalid_argument {
 public:
  ExpressionError(const std::string& what, std::size_t position)
      : std::invalid_argument(what + " (at position " + std::to_string(position) + ")"), position_(position) {}
  std::size_t position() const { return position_; }

 private:
  std::size_t position_;
};

/// The names an expression may use: variables (indices 0..) and parameters. One GiNaC symbol per
/// name, shared by every expression parsed in the space, so that equal entries compare equal.
class SymbolSpace {
 public:
  /// Throws std::invalid_argument for a name that is not an identifier
  /// ([A-Za-z_][A-Za-z0-9_]*), a function name or pi, or a name used twice.
  SymbolSpace(std::vector<std::string> variables, std::vector<std::string> parameters);
  const std::vector<std::string>& variables() const;
  const std::vector<std::string>& parameters() const;

  struct Impl;
  const std::shared_ptr<Impl>& impl() const { return impl_; }

 private:
  std::shared_ptr<Impl> impl_;
};

/// A parsed expression (immutable).
class Expression {
 public:
  Expression();  ///< the constant 0
  /// The constant v (finite).
  static Expression constant(const SymbolSpace& space, double v);

  /// Indices of the variables it depends on (symbolically), ascending.
  std::vector<int> variables() const;
  bool is_constant() const { return variables().empty(); }
  /// ∂/∂(variable var): GiNaC's derivative, with d|u| = sign(u) du (the Clarke derivative at 0).
  Expression diff(int var) const;
  /// Structural equality of GiNaC's canonical forms (a sufficient test of equality).
  bool equals(const Expression& other) const;
  /// GiNaC's printed form (term order is GiNaC's, not the source's).
  std::string str() const;

  struct Impl;
  explicit Expression(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  const std::shared_ptr<const Impl>& impl() const { return impl_; }

 private:
  std::shared_ptr<const Impl> impl_;
};

/// Parses `text`. Throws ExpressionError (position) for bad syntax, an unknown name, a constant
/// that overflows or is NaN/inf, a division by a constant zero, a non-constant exponent, too long
/// or too deep an expression.
Expression parse_expression(const std::string& text, const SymbolSpace& space);

/// An expression compiled for evaluation, with the parameters' values substituted.
class Tape {
 public:
  /// vars: one value per variable of the space (the tape reads only those it uses).
  double eval(const double* vars) const;
  Interval eval(const Interval* vars) const;
  const std::vector<int>& variables() const { return variables_; }
  bool is_constant() const { return variables_.empty(); }
  /// The tape as C99 statements for generated observers (tsobs export-c, docs/design.md §12.7):
  /// one local `PREFIXk` per instruction, in the tape's order, ending with `out = …;`. In double
  /// precision, compiled without contraction, they give the bits of eval(vars). vars: the C
  /// expression of each variable of the space (at least as many as the tape reads).
  std::string c_statements(const CCode& code, const std::vector<std::string>& vars, const std::string& out,
                           const std::string& prefix = "t") const;

  enum class Op : unsigned char { Const, Var, Add, Mul, PowInt, Pow, Sqrt, Exp, Log, Sin, Cos, Tan, Tanh, Abs, Sign, Sinc, Dsinc };
  struct Instr {
    Op op;
    int arg;         ///< Var: variable index; Add/Mul: operand count; PowInt: exponent
    double point;    ///< Const: the value at a point (nearest double)
    Interval range;  ///< Const: an enclosure of the exact value
  };

 private:
  friend Tape compile(const Expression&, const SymbolSpace&, const std::vector<double>&);
  template <class T>
  T run(const T* vars) const;
  std::vector<Instr> code_;
  std::vector<int> variables_;
  int max_stack_ = 0;
};

/// Compiles `e` with the parameters' values (same order as space.parameters(), finite). Throws
/// std::invalid_argument when a constant overflows a double or a derivative cannot be evaluated.
Tape compile(const Expression& e, const SymbolSpace& space, const std::vector<double>& parameter_values);

}  // namespace tsobs
