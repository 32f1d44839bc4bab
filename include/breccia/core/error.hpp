#ifndef BRECCIA_CORE_ERROR_HPP
#define BRECCIA_CORE_ERROR_HPP

/// Errors breccia throws, and the checks that produce the messages for bad input.
/// Every message names the parameter, the value it was given and the range it must lie in.

#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace breccia {

/// Bad input: a parameter out of range, not finite, or inconsistent with others.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A run that went unstable (a non-finite value, an overlap larger than a radius). Carries the step and
/// the particle so that a caller can report or inspect them.
class InstabilityError : public std::runtime_error {
 public:
  InstabilityError(const std::string& message, std::uint64_t step, std::uint32_t particle_id)
      : std::runtime_error(message), step_(step), particle_id_(particle_id) {}
  [[nodiscard]] std::uint64_t step() const noexcept { return step_; }
  [[nodiscard]] std::uint32_t particle_id() const noexcept { return particle_id_; }

 private:
  std::uint64_t step_;
  std::uint32_t particle_id_;
};

namespace detail {

[[nodiscard]] inline std::string format_number(double value) {
  std::ostringstream out;
  out.precision(9);
  out << value;
  return out.str();
}

[[noreturn]] inline void fail_range(std::string_view name, double value, std::string_view range) {
  std::string message = "breccia: ";
  message += name;
  message += " = ";
  message += format_number(value);
  message += " is outside the allowed range ";
  message += range;
  throw InputError(message);
}

}  // namespace detail

/// Throws unless value is finite.
inline void require_finite(std::string_view name, double value) {
  if (!std::isfinite(value)) {
    detail::fail_range(name, value, "(finite numbers only)");
  }
}

/// Throws unless value is finite and > 0.
inline void require_positive(std::string_view name, double value) {
  if (!std::isfinite(value) || !(value > 0.0)) {
    detail::fail_range(name, value, "(0, inf)");
  }
}

/// Throws unless value is finite and >= 0.
inline void require_non_negative(std::string_view name, double value) {
  if (!std::isfinite(value) || !(value >= 0.0)) {
    detail::fail_range(name, value, "[0, inf)");
  }
}

/// Throws unless lo < value < hi (open) or the bounds the flags say.
inline void require_in_range(std::string_view name, double value, double lo, double hi, bool lo_closed,
                             bool hi_closed) {
  const bool above = lo_closed ? value >= lo : value > lo;
  const bool below = hi_closed ? value <= hi : value < hi;
  if (!std::isfinite(value) || !above || !below) {
    std::string range;
    range += lo_closed ? "[" : "(";
    range += detail::format_number(lo);
    range += ", ";
    range += detail::format_number(hi);
    range += hi_closed ? "]" : ")";
    detail::fail_range(name, value, range);
  }
}

}  // namespace breccia

#endif  // BRECCIA_CORE_ERROR_HPP
