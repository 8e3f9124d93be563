#pragma once
// The one number formatter of tsobs' messages and reports.

#include <nlohmann/json_fwd.hpp>

#include <complex>
#include <string>

namespace tsobs {

/// Significant digits that make a double round-trip exactly ("%.17g").
inline constexpr int kRoundTripDigits = 17;

/// `v` with `digits` significant digits (printf's "%.*g": 1e+06, 0.001, 12.5); NaN as
/// `nan_text`, infinities as "inf" / "-inf".
std::string fmt(double v, int digits = 6, const char* nan_text = "nan");
/// `v` with `decimals` digits after the point (printf's "%.*f": 37.5, 100.0).
std::string fmt_fixed(double v, int decimals);
/// fmt(v, digits), but "0" when |v| <= zero (rounding noise shown as the zero it stands for).
std::string fmt_clean(double v, int digits, double zero);
/// "re + im i" ("-1.25 - 0.66i", "2i", "-3"), each part through fmt_clean(·, digits, zero).
std::string fmt_complex(std::complex<double> z, int digits = 4, double zero = 0.0);

/// "%.*e" (1.5e-06): the benchmark tables' relative differences.
std::string fmt_sci(double v, int decimals);

/// A JSON number, or null for NaN and ±inf (JSON has neither); −0 is written as 0.
nlohmann::json json_number(double v);

}  // namespace tsobs
