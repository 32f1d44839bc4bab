#ifndef BRECCIA_CORE_ARCHIVE_HPP
#define BRECCIA_CORE_ARCHIVE_HPP

/// The binary archive behind checkpoints (Simulation::checkpoint and restore, io/checkpoint.hpp).
///
/// A type is written field by field, never as raw struct bytes, so that padding never reaches the
/// file and two equal states give equal bytes. One function lists a type's fields for both
/// directions:
///
///     template <class Archive, class Self>
///     static void fields(Archive& archive, Self& self) { archive(self.a, self.b, self.c); }
///
/// With archive::Writer, Self is const and each field is appended; with archive::Reader each field is
/// read back in the same order. Numbers are stored little-endian in their native width (this
/// implementation assumes a little-endian host, as x86-64 and AArch64 are); a vector is its length
/// (u64) then its elements. A file is a header (magic, format version, payload length, payload
/// checksum, the writer's type tag) and the payload, which is a sequence of sections, each a four-letter
/// tag, a u64 length and its bytes. The reader checks every length against what is left before it
/// allocates, so a damaged file gives a CheckpointError and never a crash or a huge allocation.

#include "breccia/core/error.hpp"
#include "breccia/core/types.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

namespace breccia {

/// A checkpoint that cannot be read: truncated, corrupted, of another format version, or written by
/// another kind of simulation.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace archive {

static_assert(std::endian::native == std::endian::little, "breccia checkpoints assume a little-endian host");

/// The file's first eight bytes.
inline constexpr std::array<char, 8> magic{'B', 'R', 'E', 'C', 'K', 'P', 'T', '\n'};
/// Version of the layout; a reader accepts only its own.
inline constexpr std::uint32_t format_version = 3;
/// Bytes before the payload: magic, version (u32), reserved (u32), payload length, checksum (u64 each),
/// then the type tag as a length-prefixed string.
inline constexpr std::size_t fixed_header_bytes = 8 + 4 + 4 + 8 + 8;

/// FNV-1a, 64 bits (Fowler, Noll and Vo): a checksum that finds any changed byte with probability
/// 1 - 2^-64 per damage, not a cryptographic one.
[[nodiscard]] inline std::uint64_t fnv1a(std::string_view bytes) noexcept {
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

template <class T>
concept Number = std::is_arithmetic_v<T> || std::is_enum_v<T>;

template <class T, class Archive>
concept HasFields = requires(Archive& a, T& t) { T::fields(a, t); };

class Writer {
 public:
  template <class... T>
  void operator()(const T&... values) {
    (put(values), ...);
  }

  /// Starts a section with a four-letter tag; end_section() closes it.
  void begin_section(std::string_view tag) {
    put_tag(tag);
    section_start_ = bytes_.size();
    put(std::uint64_t{0});  // the length, filled in by end_section
  }
  void end_section() {
    const std::uint64_t length = bytes_.size() - section_start_ - sizeof(std::uint64_t);
    std::memcpy(bytes_.data() + section_start_, &length, sizeof length);
  }

  [[nodiscard]] const std::string& bytes() const noexcept { return bytes_; }

  /// The whole file: header, then the payload written so far.
  [[nodiscard]] std::string file(std::string_view type_tag) const {
    Writer header;
    header.bytes_.append(magic.data(), magic.size());
    header.put(format_version);
    header.put(std::uint32_t{0});
    header.put(static_cast<std::uint64_t>(bytes_.size()));
    header.put(fnv1a(bytes_));
    header.put(std::string(type_tag));
    return header.bytes_ + bytes_;
  }

 private:
  template <class T>
  void put(const T& value) {
    if constexpr (std::same_as<T, bool>) {
      put(static_cast<std::uint8_t>(value ? 1 : 0));
    } else if constexpr (Number<T>) {
      bytes_.append(reinterpret_cast<const char*>(&value), sizeof value);
    } else if constexpr (requires { value.coeffs(); }) {  // quaternions: x, y, z, w
      put_doubles(value.coeffs().data(), 4);
    } else if constexpr (requires { T::RowsAtCompileTime; value.data(); }) {  // fixed-size Eigen matrices
      static_assert(T::SizeAtCompileTime > 0, "archive: only fixed-size Eigen types");
      put_doubles(value.data(), static_cast<std::size_t>(T::SizeAtCompileTime));
    } else if constexpr (std::same_as<T, std::string>) {
      put(static_cast<std::uint64_t>(value.size()));
      bytes_.append(value);
    } else if constexpr (requires { value.size(); value.begin(); typename T::value_type; }) {
      using E = typename T::value_type;
      if constexpr (!requires { std::tuple_size<T>::value; }) {
        put(static_cast<std::uint64_t>(value.size()));
      }
      if constexpr (Number<E> && !std::same_as<E, bool>) {
        if (!value.empty()) {
          bytes_.append(reinterpret_cast<const char*>(value.data()), value.size() * sizeof(E));
        }
      } else {
        for (const auto& e : value) {
          put(e);
        }
      }
    } else {
      static_assert(HasFields<const T, Writer>, "archive: the type needs a static fields(archive, self)");
      T::fields(*this, value);
    }
  }
  void put_doubles(const double* d, std::size_t n) { bytes_.append(reinterpret_cast<const char*>(d), n * sizeof(double)); }
  void put_tag(std::string_view tag) {
    char t[4] = {' ', ' ', ' ', ' '};
    std::memcpy(t, tag.data(), std::min<std::size_t>(4, tag.size()));
    bytes_.append(t, 4);
  }

  std::string bytes_;
  std::size_t section_start_ = 0;
};

class Reader {
 public:
  /// Checks the header of `file` (named `source` in messages) and the payload's checksum; reads the
  /// writer's type tag, which the caller compares with its own.
  Reader(std::string_view file, std::string source) : source_(std::move(source)) {
    if (file.size() < magic.size()) {
      fail("is too short to be a breccia checkpoint (" + std::to_string(file.size()) + " bytes)");
    }
    if (std::memcmp(file.data(), magic.data(), magic.size()) != 0) {
      fail("is not a breccia checkpoint (its first bytes are not 'BRECKPT')");
    }
    if (file.size() < fixed_header_bytes) {
      fail("is truncated in its header (" + std::to_string(file.size()) + " bytes)");
    }
    data_ = file;
    at_ = magic.size();
    std::uint32_t version = 0, reserved = 0;
    std::uint64_t length = 0, checksum = 0;
    (*this)(version, reserved);
    if (version != format_version) {
      fail("has format version " + std::to_string(version) + "; this breccia reads version " +
           std::to_string(format_version) + " only");
    }
    (*this)(length, checksum, type_tag_);
    const std::size_t payload_start = at_;
    if (file.size() - payload_start != length) {
      fail(file.size() - payload_start < length
               ? "is truncated: its payload has " + std::to_string(file.size() - payload_start) + " of " +
                     std::to_string(length) + " bytes"
               : "has " + std::to_string(file.size() - payload_start - length) + " bytes after its payload");
    }
    if (fnv1a(file.substr(payload_start)) != checksum) {
      fail("is corrupted: the checksum of its payload does not match its header");
    }
  }

  [[nodiscard]] const std::string& type_tag() const noexcept { return type_tag_; }
  [[nodiscard]] const std::string& source() const noexcept { return source_; }

  template <class... T>
  void operator()(T&... values) {
    (get(values), ...);
  }

  /// Reads a section header and checks its tag; end_section() checks that all of it was read.
  void begin_section(std::string_view tag) {
    std::string expected(4, ' ');
    std::memcpy(expected.data(), tag.data(), std::min<std::size_t>(4, tag.size()));
    section_ = expected;
    in_section_ = false;  // the tag and the length lie outside the section
    char t[4];
    take(t, 4);
    if (std::string_view(t, 4) != expected) {
      fail("has section '" + printable(std::string_view(t, 4)) + "' where section '" + expected + "' belongs");
    }
    std::uint64_t length = 0;
    get(length);
    if (length > data_.size() - at_) {
      fail("is truncated in section '" + section_ + "'");
    }
    section_end_ = at_ + length;
    in_section_ = true;
  }
  void end_section() {
    if (at_ != section_end_) {
      fail("has a section '" + section_ + "' of another length than its contents (" + std::to_string(section_end_ - at_) +
           " bytes left over)");
    }
    in_section_ = false;
  }
  /// Skips the rest of the section begun last.
  void skip_section() noexcept {
    if (in_section_) {
      at_ = section_end_;
    }
  }
  [[nodiscard]] bool at_end() const noexcept { return at_ == data_.size(); }

  /// Throws CheckpointError naming the source: "checkpoint <source> <what>".
  [[noreturn]] void fail(const std::string& what) const {
    throw CheckpointError("breccia: checkpoint " + source_ + " " + what);
  }

 private:
  template <class T>
  void get(T& value) {
    if constexpr (std::same_as<T, bool>) {
      std::uint8_t b = 0;
      get(b);
      if (b > 1) {
        fail("holds " + std::to_string(b) + " where a true/false flag belongs (section '" + section_ + "')");
      }
      value = b == 1;
    } else if constexpr (Number<T>) {
      take(&value, sizeof value);
    } else if constexpr (requires { value.coeffs(); }) {
      take(value.coeffs().data(), 4 * sizeof(double));
    } else if constexpr (requires { T::RowsAtCompileTime; value.data(); }) {
      take(value.data(), static_cast<std::size_t>(T::SizeAtCompileTime) * sizeof(double));
    } else if constexpr (std::same_as<T, std::string>) {
      const std::size_t n = length(1);
      value.assign(data_.substr(at_, n));
      at_ += n;
    } else if constexpr (requires { value.size(); value.begin(); typename T::value_type; }) {
      using E = typename T::value_type;
      if constexpr (requires { std::tuple_size<T>::value; }) {
        for (auto& e : value) {
          get(e);
        }
      } else {
        const std::size_t n = length(minimum_bytes<E>());
        value.resize(n);
        if constexpr (Number<E> && !std::same_as<E, bool>) {
          take(value.data(), n * sizeof(E));
        } else {
          for (auto& e : value) {
            get(e);
          }
        }
      }
    } else {
      static_assert(HasFields<T, Reader>, "archive: the type needs a static fields(archive, self)");
      T::fields(*this, value);
    }
  }

  /// The four letters of a tag, non-printing bytes as '?'.
  [[nodiscard]] static std::string printable(std::string_view tag) {
    std::string out(tag);
    for (char& c : out) {
      c = c >= 32 && c < 127 ? c : '?';
    }
    return out;
  }

  /// Bytes one element takes at least in the archive, for the check before a vector is allocated:
  /// a default element's (its containers empty, so any other takes as many or more).
  template <class E>
  static std::size_t minimum_bytes() {
    if constexpr (Number<E>) {
      return std::same_as<E, bool> ? 1 : sizeof(E);
    } else {
      static const std::size_t bytes = [] {
        Writer w;
        w(E{});
        return std::max<std::size_t>(1, w.bytes().size());
      }();
      return bytes;
    }
  }

  /// Reads a u64 count and checks that count * element bytes fit in what is left.
  std::size_t length(std::size_t element_bytes) {
    std::uint64_t n = 0;
    get(n);
    const std::size_t end = in_section_ ? section_end_ : data_.size();
    if (n > (end - at_) / element_bytes) {
      fail("is damaged: " + (in_section_ ? "section '" + section_ + "'" : std::string("its header")) +
           " gives a length of " + std::to_string(n) + ", more than the file holds");
    }
    return static_cast<std::size_t>(n);
  }

  void take(void* into, std::size_t n) {
    if (n == 0) {
      return;  // an empty vector's data() may be null, which memcpy must not see
    }
    const std::size_t end = in_section_ ? section_end_ : data_.size();
    if (n > end - at_) {
      fail(section_.empty() ? "is truncated in its header" : "is truncated in section '" + section_ + "'");
    }
    std::memcpy(into, data_.data() + at_, n);
    at_ += n;
  }

  std::string_view data_;
  std::size_t at_ = 0;
  std::string source_;
  std::string type_tag_;
  std::string section_;
  std::size_t section_end_ = 0;
  bool in_section_ = false;
};

}  // namespace archive
}  // namespace breccia

#endif  // BRECCIA_CORE_ARCHIVE_HPP
