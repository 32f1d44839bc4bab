#ifndef BRECCIA_EXAMPLES_CLI_HPP
#define BRECCIA_EXAMPLES_CLI_HPP

// Command-line numbers for the example programs: a bad value is named with its text and the allowed range;
// an unknown option or key is answered with the nearest valid one.

#include <breccia/core/error.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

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

/// Edit distance between two words, letter case ignored: insertions, deletions, substitutions and
/// swaps of two neighbouring letters each count one (the optimal string alignment distance).
[[nodiscard]] inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::size_t> d((n + 1) * (m + 1));
  const auto at = [&](std::size_t i, std::size_t j) -> std::size_t& { return d[i * (m + 1) + j]; };
  for (std::size_t i = 0; i <= n; ++i) {
    at(i, 0) = i;
  }
  for (std::size_t j = 0; j <= m; ++j) {
    at(0, j) = j;
  }
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = lower(a[i - 1]) == lower(b[j - 1]) ? 0 : 1;
      at(i, j) = std::min({at(i - 1, j) + 1, at(i, j - 1) + 1, at(i - 1, j - 1) + cost});
      if (i > 1 && j > 1 && lower(a[i - 1]) == lower(b[j - 2]) && lower(a[i - 2]) == lower(b[j - 1])) {
        at(i, j) = std::min(at(i, j), at(i - 2, j - 2) + 1);
      }
    }
  }
  return at(n, m);
}

/// The candidate nearest to word, if it is near enough to be a likely slip (at most two edits, or a
/// third of the longer word's letters); otherwise empty. Ties go to the first candidate.
[[nodiscard]] inline std::string nearest(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  const std::size_t allowed = std::max<std::size_t>(2, std::max(word.size(), best.size()) / 3);
  return best_distance <= allowed && best_distance < std::max(word.size(), best.size()) ? best : std::string();
}

/// ", did you mean 'x'?" or "" when no candidate is near.
[[nodiscard]] inline std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates) {
  const std::string n = nearest(word, candidates);
  return n.empty() ? std::string() : "; did you mean '" + n + "'?";
}

/// The InputError for an unknown command-line option, with the nearest of the program's options.
[[noreturn]] inline void unknown_option(const std::string& program, const std::string& option,
                                        const std::vector<std::string>& options) {
  throw InputError(program + ": unknown option '" + option + "'" + did_you_mean(option, options) + " (see --help)");
}

}  // namespace breccia::examples

#endif  // BRECCIA_EXAMPLES_CLI_HPP
