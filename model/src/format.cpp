// The number formatter (format.hpp).
#include "tsobs/model/format.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

namespace tsobs {

std::string fmt(double v, int digits, const char* nan_text) {
  if (std::isnan(v)) return nan_text;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string fmt_fixed(double v, int decimals) {
  if (std::isnan(v)) return "nan";
  char buf[512];  // "%.1f" of 1e308 has 310 characters
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string fmt_clean(double v, int digits, double zero) { return std::abs(v) <= zero ? "0" : fmt(v, digits); }

std::string fmt_complex(std::complex<double> z, int digits, double zero) {
  const bool real = std::abs(z.real()) > zero, imag = std::abs(z.imag()) > zero;
  if (!imag) return fmt_clean(z.real(), digits, zero);
  const std::string im = fmt(std::abs(z.imag()), digits) + "i";
  if (!real) return (z.imag() < 0.0 ? "-" : "") + im;
  return fmt(z.real(), digits) + (z.imag() < 0.0 ? " - " : " + ") + im;
}

std::string fmt_sci(double v, int decimals) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", decimals, v);
  return buf;
}

nlohmann::json json_number(double v) { return std::isfinite(v) ? nlohmann::json(v + 0.0) : nlohmann::json(nullptr); }

}  // namespace tsobs
