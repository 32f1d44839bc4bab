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
#include <type_traits>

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

// ---------------------------------------------------------------- wide lanes, chosen at run time
//
// A default x86-64 build targets SSE2: DoubleLanes holds two doubles. Many x86-64 processors (Intel since
// Skylake-SP, AMD since Zen 4) also have AVX-512, whose registers hold eight. Wide is an eight-double type
// written with GCC's vector extensions, which name no instruction set. A kernel instantiated on Wide
// inside a function marked BRECCIA_WIDE_TARGET is compiled for AVX-512F and runs on its registers, while
// the rest of the program stays plain x86-64; the caller calls that function only where wide_lanes()
// holds (the processor has AVX-512F, checked at run time).
// Each lane performs the scalar kernel's IEEE operations in the same order: add, subtract, multiply,
// divide and square root are correctly rounded at every width, and the target forbids fusing a multiply
// with an add (fp-contract=off; AVX-512F brings FMA instructions with it). So the Wide results are the
// scalar and two-lane results to the last bit, and the choice changes the speed, never a number.
// Every operation on Wide is always inlined: a Wide passed by value between functions of different
// targets would change the calling convention (GCC's -Wpsabi).
// GCC only (Clang has no optimize attribute for fp-contract), on x86-64, and only where the build's own
// target is narrower (with -march=native on an AVX-512 machine DoubleLanes is eight wide already).
#if BRECCIA_HAS_SIMD && defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(BRECCIA_NO_WIDE_LANES) && !defined(__AVX512F__)
#define BRECCIA_HAS_WIDE_LANES 1
#define BRECCIA_WIDE_TARGET [[gnu::target("avx512f"), gnu::optimize("fp-contract=off")]]
#else
#define BRECCIA_HAS_WIDE_LANES 0
#endif

/// Whether kernels may take the wide path: set by default; tests and benchmarks clear it to run the
/// narrow path on the same machine (not while another thread runs a kernel).
inline bool& wide_lanes_allowed() noexcept {
  static bool allowed = true;
  return allowed;
}
/// Sets wide_lanes_allowed() for its lifetime, then restores what it was.
class WideLanesSetting {
 public:
  explicit WideLanesSetting(bool allowed) noexcept : before_(wide_lanes_allowed()) { wide_lanes_allowed() = allowed; }
  ~WideLanesSetting() { wide_lanes_allowed() = before_; }
  WideLanesSetting(const WideLanesSetting&) = delete;
  WideLanesSetting& operator=(const WideLanesSetting&) = delete;

 private:
  bool before_;
};

#if BRECCIA_HAS_WIDE_LANES
namespace detail {
typedef double wide_double __attribute__((vector_size(64)));
typedef long long wide_mask __attribute__((vector_size(64)));
typedef double sse_double __attribute__((vector_size(16)));
}  // namespace detail

/// Eight booleans, as all-ones or all-zeros 64-bit lanes (what a vector comparison gives).
struct WideMask {
  detail::wide_mask m;
  WideMask() = default;
  [[gnu::always_inline]] explicit WideMask(bool b) : m(detail::wide_mask{} - static_cast<long long>(b)) {}
  [[gnu::always_inline]] explicit WideMask(const detail::wide_mask& bits) : m(bits) {}
  [[nodiscard, gnu::always_inline]] WideMask operator!() const { return WideMask(m == 0); }
};

/// Eight doubles.
struct Wide {
  [[nodiscard]] static constexpr std::size_t size() noexcept { return 8; }
  detail::wide_double v;
  Wide() = default;
  [[gnu::always_inline]] Wide(double s) : v(detail::wide_double{} + s) {}  // NOLINT: broadcast, as simd's
  [[gnu::always_inline]] explicit Wide(const detail::wide_double& values) : v(values) {}
};
[[nodiscard, gnu::always_inline]] inline Wide operator+(const Wide& a, const Wide& b) { return Wide(a.v + b.v); }
[[nodiscard, gnu::always_inline]] inline Wide operator-(const Wide& a, const Wide& b) { return Wide(a.v - b.v); }
[[nodiscard, gnu::always_inline]] inline Wide operator*(const Wide& a, const Wide& b) { return Wide(a.v * b.v); }
[[nodiscard, gnu::always_inline]] inline Wide operator/(const Wide& a, const Wide& b) { return Wide(a.v / b.v); }
[[nodiscard, gnu::always_inline]] inline Wide operator-(const Wide& a) { return Wide(-a.v); }
[[nodiscard, gnu::always_inline]] inline WideMask operator<(const Wide& a, const Wide& b) {
  return WideMask(a.v < b.v);
}
[[nodiscard, gnu::always_inline]] inline WideMask operator>(const Wide& a, const Wide& b) {
  return WideMask(a.v > b.v);
}
[[nodiscard, gnu::always_inline]] inline WideMask operator>=(const Wide& a, const Wide& b) {
  return WideMask(a.v >= b.v);
}
/// Correctly rounded, lane by lane, in two-lane pieces: SSE2's square root is the one builtin every
/// x86-64 target declares (the vector extensions have no square root). Compiled for AVX-512F they are
/// vsqrtpd on the lower halves of the wide registers.
[[nodiscard, gnu::always_inline]] inline Wide sqrt(const Wide& a) {
  Wide r;
  for (std::size_t k = 0; k < Wide::size(); k += 2) {
    const detail::sse_double half = __builtin_ia32_sqrtpd(detail::sse_double{a.v[k], a.v[k + 1]});
    r.v[k] = half[0];
    r.v[k + 1] = half[1];
  }
  return r;
}
/// |a|: the sign bit cleared, as std::abs does.
[[nodiscard, gnu::always_inline]] inline Wide abs(const Wide& a) {
  return Wide(reinterpret_cast<detail::wide_double>(reinterpret_cast<detail::wide_mask>(a.v) & 0x7fffffffffffffffLL));
}
[[nodiscard, gnu::always_inline]] inline Wide max(const Wide& a, const Wide& b) { return Wide(a.v < b.v ? b.v : a.v); }
[[nodiscard, gnu::always_inline]] inline Wide select(const WideMask& take_a, const Wide& a, const Wide& b) {
  return Wide(take_a.m ? a.v : b.v);
}
[[nodiscard, gnu::always_inline]] inline bool any(const WideMask& m) {
  long long bits = 0;
  for (std::size_t k = 0; k < Wide::size(); ++k) {
    bits |= m.m[k];
  }
  return bits != 0;
}
[[nodiscard, gnu::always_inline]] inline bool lane(const WideMask& m, std::size_t k) { return m.m[k] != 0; }
[[nodiscard, gnu::always_inline]] inline double lane(const Wide& v, std::size_t k) { return v.v[k]; }

/// The Wide whose lane k is get(k): the values stored in turn, then loaded as one register (measured
/// faster than inserting them into the register one by one, which GCC makes a chain of masked moves).
template <class Get>
[[nodiscard, gnu::always_inline]] inline Wide make_wide(Get&& get) {
  alignas(64) double values[Wide::size()];
  for (std::size_t k = 0; k < Wide::size(); ++k) {
    values[k] = get(k);
  }
  Wide w;
  __builtin_memcpy(&w.v, values, sizeof(values));
  return w;
}

/// Whether a kernel takes the Wide path here: the processor has AVX-512F (and the operating system saves
/// its registers; libgcc checks both) and wide_lanes_allowed() is set.
[[nodiscard]] inline bool wide_lanes() noexcept { return wide_lanes_allowed() && __builtin_cpu_supports("avx512f"); }
/// Items a batched kernel takes at once: eight, on one Wide or on DoubleLanes in turn.
inline constexpr std::size_t wide_width = Wide::size();
#else
[[nodiscard]] inline bool wide_lanes() noexcept { return false; }
inline constexpr std::size_t wide_width = width;
#endif

/// The T (double, DoubleLanes or Wide) whose lane k is get(k).
template <class T, class Get>
[[nodiscard, gnu::always_inline]] inline T make(Get&& get) {
  if constexpr (std::is_same_v<T, double>) {
    return get(std::size_t{0});
#if BRECCIA_HAS_WIDE_LANES
  } else if constexpr (std::is_same_v<T, Wide>) {
    return make_wide(get);
#endif
  } else {
    return T([&](auto k) { return get(static_cast<std::size_t>(k)); });  // simd's generator constructor
  }
}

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
