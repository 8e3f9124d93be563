// C99 literals of generated observers (c_code.hpp).
#include "tsobs/model/c_code.hpp"
#include "tsobs/model/format.hpp"

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tsobs {

std::string CCode::literal(double v) const {
  if (!std::isfinite(v)) throw std::invalid_argument("C literal: " + fmt(v) + " is not a finite number");
  if (single && std::abs(v) > FLT_MAX)
    throw std::invalid_argument("--float: " + fmt(v, kRoundTripDigits) + " is beyond the range of float");
  char buf[48];
  // float: round to float once, then print the float's 9 round-trip digits (printing the double
  // with 9 digits and letting the compiler round that decimal would round twice).
  if (single) std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(static_cast<float>(v)));
  else std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // a floating constant, never an int
  if (single) s += "f";
  return v < 0.0 || std::signbit(v) ? "(" + s + ")" : s;
}

}  // namespace tsobs
