#pragma once
// C99 source that a plant writes for generated observers (tsobs export-c, docs/design.md §12).
// A plant that can run on a controller implements Plant::c_source (ts_model.hpp): its premise
// values and, for observers that copy the plant (dmvt), its f(x, u), as C statements that repeat
// the C++ arithmetic operation by operation (same order, same literals), so that the generated
// observer and tsobs agree to the bit in double precision.

#include <optional>
#include <string>

namespace tsobs {

/// How generated code writes its numbers and calls <math.h>.
struct CCode {
  bool single = false;  ///< float instead of double
  /// "double" | "float".
  std::string real() const { return single ? "float" : "double"; }
  /// A literal that reads back as the double v exactly ("%.17g", with a decimal point or an
  /// exponent), or as the float nearest to v (that float's "%.9g" with the f suffix). Throws
  /// std::invalid_argument for a non-finite v.
  std::string literal(double v) const;
  /// A <math.h> function of the code's type: fn("fabs") is "fabs" or "fabsf".
  std::string fn(const std::string& name) const { return single ? name + "f" : name; }
};

/// The statements of a plant's C functions. Conventions: the state is `const REAL *x`, the
/// input `const REAL *u`; `premises` writes `q[0]` … `q[P-1]` (TSModel::premises order), `f`
/// writes `dx[0]` … `dx[n-1]`. Only <math.h>; locals are declared where they are used (C99).
struct PlantCSource {
  std::string premises;
  /// nullopt: f is the T-S model itself, Σ h_i(z(x)) (A_i x + B_i u), which the generator writes
  /// from the rules (TSModel::ts_rhs, same loops).
  std::optional<std::string> f;
};

}  // namespace tsobs
