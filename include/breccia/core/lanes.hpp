#ifndef BRECCIA_CORE_LANES_HPP
#define BRECCIA_CORE_LANES_HPP

/// Lane-generic arithmetic: a kernel written once for a number type T runs on one double (T = double)
/// or on several at once (T = DoubleLanes, a SIMD register of doubles, one item per lane). Each lane
/// performs the same IEEE operations in the same order as the scalar kernel, so a lane's result is the
/// scalar result to the last bit.
///
/// DoubleLanes is std::experimental::native_simd<double> (the Parallelism TS 2, shipped with GCC's
/// libstdc++ since GCC 11): two lanes with SSE2, four with AVX2, eight with AVX-512, as the compiler's
/// target allows. Without libstdc++'s header (libc++'s lacks the math functions), or with
/// BRECCIA_NO_SIMD defined, it is one double, and the batched kernels take one item at a time.

#include <algorithm>
#include <cmath>
#include <cstddef>

#if !defined(BRECCIA_NO_SIMD) && defined(__GLIBCXX__) && __has_include(<experimental/simd>)
#include <experimental/simd>
#define BRECCIA_HAS_SIMD 1
#else
#define BRECCIA_HAS_SIMD 0
#endif

namespace breccia::lanes {

#if BRECCIA_HAS_SIMD
namespace stdx = std::experimental;
using DoubleLanes = stdx::native_simd<double>;
inline constexpr std::size_t width = DoubleLanes::size();
#else
using DoubleLanes = double;
inline constexpr std::size_t width = 1;
#endif

// One double.
[[nodiscard]] inline double sqrt(double v) noexcept { return std::sqrt(v); }
[[nodiscard]] inline double abs(double v) noexcept { return std::abs(v); }
[[nodiscard]] inline double max(double a, double b) noexcept { return std::max(a, b); }
[[nodiscard]] inline double select(bool take_a, double a, double b) noexcept { return take_a ? a : b; }
[[nodiscard]] inline bool any(bool m) noexcept { return m; }
[[nodiscard]] inline bool lane(bool m, std::size_t) noexcept { return m; }
[[nodiscard]] inline double lane(double v, std::size_t) noexcept { return v; }

#if BRECCIA_HAS_SIMD
template <class Abi>
[[nodiscard]] inline stdx::simd<double, Abi> sqrt(const stdx::simd<double, Abi>& v) noexcept {
  return stdx::sqrt(v);
}
template <class Abi>
[[nodiscard]] inline stdx::simd<double, Abi> abs(const stdx::simd<double, Abi>& v) noexcept {
  return stdx::abs(v);
}
/// max(a, b) lane by lane as std::max takes it: b where a < b, else a.
template <class Abi>
[[nodiscard]] inline stdx::simd<double, Abi> max(const stdx::simd<double, Abi>& a,
                                                 const stdx::simd<double, Abi>& b) noexcept {
  stdx::simd<double, Abi> r = a;
  stdx::where(a < b, r) = b;
  return r;
}
template <class Abi>
[[nodiscard]] inline stdx::simd<double, Abi> select(const stdx::simd_mask<double, Abi>& take_a,
                                                    const stdx::simd<double, Abi>& a,
                                                    const stdx::simd<double, Abi>& b) noexcept {
  stdx::simd<double, Abi> r = b;
  stdx::where(take_a, r) = a;
  return r;
}
template <class Abi>
[[nodiscard]] inline bool any(const stdx::simd_mask<double, Abi>& m) noexcept {
  return stdx::any_of(m);
}
template <class Abi>
[[nodiscard]] inline bool lane(const stdx::simd_mask<double, Abi>& m, std::size_t k) noexcept {
  return m[k];
}
template <class Abi>
[[nodiscard]] inline double lane(const stdx::simd<double, Abi>& v, std::size_t k) noexcept {
  return v[k];
}
#endif

/// Three components of type T.
template <class T>
struct Vec {
  T x, y, z;
};
template <class T>
[[nodiscard]] inline Vec<T> operator+(const Vec<T>& a, const Vec<T>& b) noexcept {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
[[nodiscard]] inline Vec<T> operator-(const Vec<T>& a, const Vec<T>& b) noexcept {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T>
[[nodiscard]] inline Vec<T> operator-(const Vec<T>& a) noexcept {
  return {-a.x, -a.y, -a.z};
}
template <class T>
[[nodiscard]] inline Vec<T> operator*(const Vec<T>& a, const T& s) noexcept {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
[[nodiscard]] inline T dot(const Vec<T>& a, const Vec<T>& b) noexcept {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
[[nodiscard]] inline Vec<T> cross(const Vec<T>& a, const Vec<T>& b) noexcept {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

}  // namespace breccia::lanes

#endif  // BRECCIA_CORE_LANES_HPP
