#ifndef BRECCIA_CORE_TYPES_HPP
#define BRECCIA_CORE_TYPES_HPP

/// Basic types shared by every part of breccia. All quantities are SI (m, kg, s, N, Pa).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <limits>

/// Asks the compiler to inline a function into its caller. For a contact law's evaluate(), called once
/// per touching pair: out of line it returns its forces through the stack, written as single doubles and
/// read back as pairs, a stalled store-to-load forwarding on every pair; inlined, the loads go straight
/// to the caller's buffer. Inlining changes no result: the same operations run in the same order.
#if defined(__GNUC__) || defined(__clang__)
#define BRECCIA_ALWAYS_INLINE [[gnu::always_inline]] inline
#elif defined(_MSC_VER)
#define BRECCIA_ALWAYS_INLINE __forceinline
#else
#define BRECCIA_ALWAYS_INLINE inline
#endif

/// The same for a lambda's call operator (written after its parameter list). The bond law's lane loads
/// build their lanes through lambdas; out of line, a lambda returning AVX-512 lanes would be compiled for
/// the plain target (core/lanes.hpp, wide lanes).
#if defined(__GNUC__) || defined(__clang__)
#define BRECCIA_LAMBDA_INLINE __attribute__((always_inline))
#else
#define BRECCIA_LAMBDA_INLINE
#endif

/// Asks the processor to bring the cache line at `address` into its caches, ahead of its use; it changes
/// nothing else. The pair, bond and wall loops reach the particles of the entry a few ahead of the one
/// they evaluate (an entry's other particle lies anywhere in the arrays, where the processor's own
/// prefetchers cannot guess it). Nothing where the compiler has no such builtin.
#if defined(__GNUC__) || defined(__clang__)
#define BRECCIA_PREFETCH(address) __builtin_prefetch(address)
#else
#define BRECCIA_PREFETCH(address) static_cast<void>(address)
#endif

namespace breccia {

/// How many entries ahead of the one evaluated the loops ask for its particles' cache lines
/// (BRECCIA_PREFETCH): about the entries the core works on while a line arrives from memory.
inline constexpr std::size_t prefetch_distance = 8;

/// Asks for the cache line of element `index` of each of `arrays` (BRECCIA_PREFETCH).
template <class... Arrays>
BRECCIA_ALWAYS_INLINE void prefetch_element(std::size_t index, const Arrays&... arrays) noexcept {
  (BRECCIA_PREFETCH(&arrays[index]), ...);
}

/// Asks for every cache line of `object` (a bond record spans four). The bond loop reads the higher
/// particle of the bond prefetch_distance ahead from its record, which stalled the loop until that
/// record arrived; asking for the records twice as far ahead took the bonded step's time down by 6-14 %
/// (in-process A/B against the code without it).
template <class T>
BRECCIA_ALWAYS_INLINE void prefetch_record(const T& object) noexcept {
  const char* first = reinterpret_cast<const char*>(&object);
  for (std::size_t offset = 0; offset < sizeof(T); offset += 64) {
    BRECCIA_PREFETCH(first + offset);
  }
  BRECCIA_PREFETCH(first + sizeof(T) - 1);
}

using Vec3 = Eigen::Vector3d;
using Quaternion = Eigen::Quaterniond;

/// A particle's permanent label. It stays with the particle when storage is reordered, and it decides
/// the orientation of every pair (the lower id is side i), so results never depend on storage order.
using ParticleId = std::uint32_t;

/// Index of a material in a MaterialTable.
using MaterialIndex = std::uint32_t;

inline constexpr double pi = 3.14159265358979323846;
inline constexpr double infinity = std::numeric_limits<double>::infinity();

/// Key of an unordered pair of particles: lower id in the high 32 bits. Sorting pairs by key gives an
/// order that depends on ids only.
[[nodiscard]] constexpr std::uint64_t pair_key(ParticleId a, ParticleId b) noexcept {
  const ParticleId lo = a < b ? a : b;
  const ParticleId hi = a < b ? b : a;
  return (static_cast<std::uint64_t>(lo) << 32U) | static_cast<std::uint64_t>(hi);
}

}  // namespace breccia

#endif  // BRECCIA_CORE_TYPES_HPP
