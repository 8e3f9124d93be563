#pragma once
// Private to tsobs_model: the GiNaC side of expression.hpp (symbols, the removable-singularity
// and |u| primitives with their derivatives).
#include "tsobs/model/expression.hpp"

#include <ginac/ginac.h>

#include <map>
#include <string>
#include <vector>

namespace tsobs {

// |u| with d|u| = sign(u) du; GiNaC's own abs differentiates to u/|u|, undefined at 0.
DECLARE_FUNCTION_1P(ts_abs)
// sign(u), the derivative of |u| (its derivative is taken as 0: never needed, it is a.e. 0).
DECLARE_FUNCTION_1P(ts_sign)
// sinc(u) = sin(u)/u, 1 at 0; d sinc = dsinc(u) du.
DECLARE_FUNCTION_1P(ts_sinc)
// dsinc(u) = (u cos u − sin u)/u², 0 at 0. No derivative: only first derivatives are taken.
DECLARE_FUNCTION_1P(ts_dsinc)

struct SymbolSpace::Impl {
  std::vector<std::string> variable_names, parameter_names;
  std::vector<GiNaC::realsymbol> variables, parameters;
  GiNaC::realsymbol pi{"pi"};
  /// Literal constants, one symbol per double value (so that equal literals are equal symbols):
  /// keeping them symbolic means GiNaC never does arithmetic on big numbers (no input can make
  /// it compute 9^(9^9) exactly).
  std::map<double, GiNaC::realsymbol> literals;
  std::map<GiNaC::ex, double, GiNaC::ex_is_less> literal_values;

  GiNaC::ex literal(double v);
};

struct Expression::Impl {
  GiNaC::ex e;
  std::shared_ptr<SymbolSpace::Impl> space;
};

}  // namespace tsobs
