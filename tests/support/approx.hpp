// Relative comparisons for doctest. doctest::Approx(x).epsilon(e) accepts |a - x| < e (1 + max(|a|, |x|)):
// absolute below magnitudes of one, so that a deflection of 1e-5 m "equals" anything within 1e-2 m of it.
// Relative(x).epsilon(e) accepts |a - x| < e max(|a|, |x|), whatever the magnitude.
#ifndef BRECCIA_TESTS_APPROX_HPP
#define BRECCIA_TESTS_APPROX_HPP

#include <doctest/doctest.h>

namespace breccia::testing {

[[nodiscard]] inline doctest::Approx Relative(double value) {
  return doctest::Approx(value).scale(0.0);
}

}  // namespace breccia::testing

#endif  // BRECCIA_TESTS_APPROX_HPP
