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
/// A default x86-64 build with GCC also has VectorLanes<N> (Wide: 8, Wide4: 4) for kernels compiled for
/// AVX-512F or AVX2 and chosen at run time (see "wide lanes" below).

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
[[nodiscard, gnu::always_inline]] inline stdx::simd<double, Abi> sqrt(const stdx::simd<double, Abi>& v) noexcept {
  return stdx::sqrt(v);
}
template <class Abi>
[[nodiscard, gnu::always_inline]] inline stdx::simd<double, Abi> abs(const stdx::simd<double, Abi>& v) noexcept {
  return stdx::abs(v);
}
/// max(a, b) lane by lane as std::max takes it: b where a < b, else a.
template <class Abi>
[[nodiscard, gnu::always_inline]] inline stdx::simd<double, Abi> max(const stdx::simd<double, Abi>& a,
                                                 const stdx::simd<double, Abi>& b) noexcept {
  stdx::simd<double, Abi> r = a;
  stdx::where(a < b, r) = b;
  return r;
}
template <class Abi>
[[nodiscard, gnu::always_inline]] inline stdx::simd<double, Abi> select(const stdx::simd_mask<double, Abi>& take_a,
                                                    const stdx::simd<double, Abi>& a,
                                                    const stdx::simd<double, Abi>& b) noexcept {
  stdx::simd<double, Abi> r = b;
  stdx::where(take_a, r) = a;
  return r;
}
template <class Abi>
[[nodiscard, gnu::always_inline]] inline bool any(const stdx::simd_mask<double, Abi>& m) noexcept {
  return stdx::any_of(m);
}
template <class Abi>
[[nodiscard, gnu::always_inline]] inline bool lane(const stdx::simd_mask<double, Abi>& m, std::size_t k) noexcept {
  return m[k];
}
template <class Abi>
[[nodiscard, gnu::always_inline]] inline double lane(const stdx::simd<double, Abi>& v, std::size_t k) noexcept {
  return v[k];
}
#endif

// ---------------------------------------------------------------- wide lanes, chosen at run time
//
// A default x86-64 build targets SSE2: DoubleLanes holds two doubles. Many x86-64 processors (Intel since
// Skylake-SP, AMD since Zen 4) also have AVX-512, whose registers hold eight, and most have AVX2, whose
// registers hold four. VectorLanes<N> (Wide = 8, Wide4 = 4) is written with GCC's vector extensions,
// which name no instruction set. A kernel instantiated on Wide inside a function marked
// BRECCIA_WIDE_TARGET is compiled for AVX-512F and runs on its registers (on Wide4 inside one marked
// BRECCIA_AVX2_TARGET, for AVX2), while the rest of the program stays plain x86-64; the caller calls that
// function only where wide_lanes() (avx2_lanes()) holds, checked at run time.
// Each lane performs the scalar kernel's IEEE operations in the same order: add, subtract, multiply,
// divide and square root are correctly rounded at every width, and the target forbids fusing a multiply
// with an add (fp-contract=off; AVX-512F brings FMA instructions with it). So the wide results are the
// scalar and two-lane results to the last bit, and the choice changes the speed, never a number.
// Every operation on them is always inlined: wide lanes passed by value between functions of different
// targets would change the calling convention (GCC's -Wpsabi).
// GCC only (Clang has no optimize attribute for fp-contract), on x86-64, and only where the build's own
// target is narrower (with -march=native on an AVX-512 machine DoubleLanes is eight wide already).
#if BRECCIA_HAS_SIMD && defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(BRECCIA_NO_WIDE_LANES) && !defined(__AVX512F__)
#define BRECCIA_HAS_WIDE_LANES 1
#define BRECCIA_WIDE_TARGET [[gnu::target("avx512f"), gnu::optimize("fp-contract=off")]]
#if !defined(__AVX2__)
// The same kernel on four lanes for processors with AVX2 but not AVX-512 (AVX2 brings no FMA in GCC's
// target options; fp-contract=off all the same, for the same bits).
#define BRECCIA_HAS_AVX2_LANES 1
#define BRECCIA_AVX2_TARGET [[gnu::target("avx2"), gnu::optimize("fp-contract=off")]]
#else
#define BRECCIA_HAS_AVX2_LANES 0
#endif
#else
#define BRECCIA_HAS_WIDE_LANES 0
#define BRECCIA_HAS_AVX2_LANES 0
#endif

/// The most lanes a kernel may take where the processor has them: 8 by default. Tests and benchmarks
/// lower it (to 4 or to 2) to run the narrower paths on the same machine (not while another thread runs
/// a kernel); every path gives the same bits.
inline std::size_t& lane_limit() noexcept {
  static std::size_t limit = 8;
  return limit;
}
/// Sets lane_limit() for its lifetime, then restores what it was.
class LaneLimit {
 public:
  explicit LaneLimit(std::size_t limit) noexcept : before_(lane_limit()) { lane_limit() = limit; }
  ~LaneLimit() { lane_limit() = before_; }
  LaneLimit(const LaneLimit&) = delete;
  LaneLimit& operator=(const LaneLimit&) = delete;

 private:
  std::size_t before_;
};

#if BRECCIA_HAS_WIDE_LANES
namespace detail {
template <std::size_t N>
struct VectorTypes {
  typedef double values __attribute__((vector_size(8 * N)));
  typedef long long mask __attribute__((vector_size(8 * N)));
};
}  // namespace detail

/// N booleans, as all-ones or all-zeros 64-bit lanes (what a vector comparison gives).
template <std::size_t N>
struct VectorMask {
  using bits_type = typename detail::VectorTypes<N>::mask;
  bits_type m;
  VectorMask() = default;
  [[gnu::always_inline]] explicit VectorMask(bool b) : m(bits_type{} - static_cast<long long>(b)) {}
  [[gnu::always_inline]] explicit VectorMask(const bits_type& bits) : m(bits) {}
  [[nodiscard, gnu::always_inline]] VectorMask operator!() const { return VectorMask(m == 0); }
};

/// N doubles (N = 4 or 8).
template <std::size_t N>
struct VectorLanes {
  using values_type = typename detail::VectorTypes<N>::values;
  [[nodiscard]] static constexpr std::size_t size() noexcept { return N; }
  values_type v;
  VectorLanes() = default;
  [[gnu::always_inline]] VectorLanes(double s) : v(values_type{} + s) {}  // NOLINT: broadcast, as simd's
  [[gnu::always_inline]] explicit VectorLanes(const values_type& values) : v(values) {}
};
/// Eight lanes for AVX-512, four for AVX2.
using Wide = VectorLanes<8>;
using Wide4 = VectorLanes<4>;
using WideMask = VectorMask<8>;

template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> operator+(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorLanes<N>(a.v + b.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> operator-(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorLanes<N>(a.v - b.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> operator*(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorLanes<N>(a.v * b.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> operator/(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorLanes<N>(a.v / b.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> operator-(const VectorLanes<N>& a) {
  return VectorLanes<N>(-a.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorMask<N> operator<(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorMask<N>(a.v < b.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorMask<N> operator>(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorMask<N>(a.v > b.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorMask<N> operator>=(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorMask<N>(a.v >= b.v);
}
/// Correctly rounded, lane by lane, on one whole register, for the kernels compiled for AVX-512F (Wide)
/// and AVX2 (Wide4), where alone these types appear (the vector extensions have no square root). In
/// two-lane SSE2 pieces (an earlier version) each cost extractions and insertions besides its four
/// instructions. Marked with their instruction set (the builtins need it) and so not forced
/// inline: GCC will not force a function of a wider target into the generic kernel before that kernel
/// has reached the function of the same target; there it inlines them (objdump: no calls), and unoptimised
/// builds call them from that function, both sides of one target.
[[nodiscard, gnu::target("avx512f")]] inline VectorLanes<8> sqrt(const VectorLanes<8>& a) {
  return VectorLanes<8>(__builtin_ia32_sqrtpd512_mask(a.v, a.v, static_cast<unsigned char>(0xff), 4));  // 4: as MXCSR rounds
}
[[nodiscard, gnu::target("avx")]] inline VectorLanes<4> sqrt(const VectorLanes<4>& a) {
  return VectorLanes<4>(__builtin_ia32_sqrtpd256(a.v));
}
/// |a|: the sign bit cleared, as std::abs does.
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> abs(const VectorLanes<N>& a) {
  using Types = detail::VectorTypes<N>;
  return VectorLanes<N>(reinterpret_cast<typename Types::values>(reinterpret_cast<typename Types::mask>(a.v) &
                                                                 0x7fffffffffffffffLL));
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> max(const VectorLanes<N>& a, const VectorLanes<N>& b) {
  return VectorLanes<N>(a.v < b.v ? b.v : a.v);
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> select(const VectorMask<N>& take_a, const VectorLanes<N>& a,
                                                               const VectorLanes<N>& b) {
  return VectorLanes<N>(take_a.m ? a.v : b.v);
}
/// Whether any lane holds: one test of the register (an OR of its lanes took seven instructions); marked
/// with its instruction set as sqrt above.
[[nodiscard, gnu::target("avx512f")]] inline bool any(const VectorMask<8>& m) {
  return __builtin_ia32_ptestmq512(m.m, m.m, static_cast<unsigned char>(0xff)) != 0;
}
[[nodiscard, gnu::target("avx")]] inline bool any(const VectorMask<4>& m) {
  return __builtin_ia32_ptestz256(m.m, m.m) == 0;
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline bool lane(const VectorMask<N>& m, std::size_t k) {
  return m.m[k] != 0;
}
template <std::size_t N>
[[nodiscard, gnu::always_inline]] inline double lane(const VectorLanes<N>& v, std::size_t k) {
  return v.v[k];
}

/// The VectorLanes whose lane k is get(k): the values stored in turn, then loaded as one register
/// (measured faster than inserting them into the register one by one, which GCC makes a chain of masked
/// moves).
template <std::size_t N, class Get>
[[nodiscard, gnu::always_inline]] inline VectorLanes<N> make_vector(Get&& get) {
  alignas(8 * N) double values[N];
  for (std::size_t k = 0; k < N; ++k) {
    values[k] = get(k);
  }
  VectorLanes<N> w;
  __builtin_memcpy(&w.v, values, sizeof(values));
  return w;
}
template <class T>
inline constexpr bool is_vector_lanes = false;
template <std::size_t N>
inline constexpr bool is_vector_lanes<VectorLanes<N>> = true;

/// Whether a kernel takes the eight-lane path here: the processor has AVX-512F (and the operating system
/// saves its registers; libgcc checks both) and lane_limit() allows 8.
[[nodiscard]] inline bool wide_lanes() noexcept { return lane_limit() >= 8 && __builtin_cpu_supports("avx512f"); }
/// Whether it takes the four-lane path (where it takes no wider one): AVX2, and lane_limit() allows 4.
[[nodiscard]] inline bool avx2_lanes() noexcept {
#if BRECCIA_HAS_AVX2_LANES
  return lane_limit() >= 4 && __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}
/// Items a batched kernel takes at once: eight, on one Wide, on two Wide4 or on DoubleLanes in turn.
inline constexpr std::size_t wide_width = Wide::size();
#else
[[nodiscard]] inline bool wide_lanes() noexcept { return false; }
[[nodiscard]] inline bool avx2_lanes() noexcept { return false; }
inline constexpr std::size_t wide_width = width;
#endif

/// How many lanes T (double, DoubleLanes, Wide or Wide4) has.
template <class T>
[[nodiscard]] constexpr std::size_t lane_count() noexcept {
  if constexpr (std::is_same_v<T, double>) {
    return 1;
  } else {
    return T::size();
  }
}

/// The T (double, DoubleLanes, Wide or Wide4) whose lane k is get(k).
template <class T, class Get>
[[nodiscard, gnu::always_inline]] inline T make(Get&& get) {
  if constexpr (std::is_same_v<T, double>) {
    return get(std::size_t{0});
#if BRECCIA_HAS_WIDE_LANES
  } else if constexpr (is_vector_lanes<T>) {
    return make_vector<T::size()>(get);
#endif
  } else {
    return T([&](auto k) { return get(static_cast<std::size_t>(k)); });  // simd's generator constructor
  }
}

/// Three components of type T. Its operations are always inlined: out of line, one on Vec<Wide> would be
/// compiled for the plain target and return its lanes by another convention than the AVX-512 caller
/// expects (a build without optimisation then computed wrong bond loads).
template <class T>
struct Vec {
  T x, y, z;
};
template <class T>
[[nodiscard, gnu::always_inline]] inline Vec<T> operator+(const Vec<T>& a, const Vec<T>& b) noexcept {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
[[nodiscard, gnu::always_inline]] inline Vec<T> operator-(const Vec<T>& a, const Vec<T>& b) noexcept {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T>
[[nodiscard, gnu::always_inline]] inline Vec<T> operator-(const Vec<T>& a) noexcept {
  return {-a.x, -a.y, -a.z};
}
template <class T>
[[nodiscard, gnu::always_inline]] inline Vec<T> operator*(const Vec<T>& a, const T& s) noexcept {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
[[nodiscard, gnu::always_inline]] inline T dot(const Vec<T>& a, const Vec<T>& b) noexcept {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
[[nodiscard, gnu::always_inline]] inline Vec<T> cross(const Vec<T>& a, const Vec<T>& b) noexcept {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// The mask type of T's comparisons: bool for one double.
template <class T>
using Mask = decltype(T{} < T{});
/// a where take_a holds, else b, component by component.
template <class T>
[[nodiscard, gnu::always_inline]] inline Vec<T> select(const Mask<T>& take_a, const Vec<T>& a, const Vec<T>& b) noexcept {
  return {select(take_a, a.x, b.x), select(take_a, a.y, b.y), select(take_a, a.z, b.z)};
}

}  // namespace breccia::lanes

#endif  // BRECCIA_CORE_LANES_HPP
