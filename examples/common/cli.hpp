#ifndef BRECCIA_EXAMPLES_CLI_HPP
#define BRECCIA_EXAMPLES_CLI_HPP

// Command-line numbers for the example programs: a bad value is named with its text and the allowed range.

#include <breccia/core/error.hpp>

#include <cmath>
#include <cstdlib>
#include <string>

namespace breccia::examples {

/// The number in `text`, which must lie in [lo, hi] (or (lo, hi] when lo_open); otherwise an InputError
/// "<program>: <option> = '<text>' is outside the allowed range [lo, hi]".
[[nodiscard]] inline double parse_number(const std::string& program, const std::string& option, const std::string& text,
                                         double lo, double hi, bool lo_open = false) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(value) || (lo_open ? value <= lo : value < lo) || value > hi) {
    throw InputError(program + ": " + option + " = '" + text + "' is outside the allowed range " + (lo_open ? "(" : "[") +
                     breccia::detail::format_number(lo) + ", " + breccia::detail::format_number(hi) + "]");
  }
  return value;
}

}  // namespace breccia::examples

#endif  // BRECCIA_EXAMPLES_CLI_HPP
