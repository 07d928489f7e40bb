// Number checks CLI11's own validators miss: "nan" and "inf" pass Range, and
// a partly numeric string ("2x") must not be read as 2.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <string>

namespace aslpd::cli {

namespace detail {
inline std::string check_number(const std::string& s, bool positive) {
  const std::string what = positive ? "a finite number > 0" : "a finite number";
  try {
    std::size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !std::isfinite(v) || (positive && !(v > 0.0))) {
      return "must be " + what + ", got '" + s + "'";
    }
  } catch (...) {
    return "must be " + what + ", got '" + s + "'";
  }
  return {};
}
}  // namespace detail

inline const CLI::Validator kFinitePositive(
    [](std::string& s) { return detail::check_number(s, true); }, "POSITIVE", "finite positive");
inline const CLI::Validator kFinite([](std::string& s) { return detail::check_number(s, false); },
                                    "FINITE", "finite");

}  // namespace aslpd::cli
