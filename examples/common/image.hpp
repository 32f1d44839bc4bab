#ifndef BRECCIA_EXAMPLES_IMAGE_HPP
#define BRECCIA_EXAMPLES_IMAGE_HPP

// A small RGB raster for the example programs' pictures and plots, written as PNG with stb_image_write
// (Debian's libstb-dev), with text from stb_easy_font.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <type_traits>
#include <string>
#include <vector>

namespace breccia::examples {

struct Colour {
  std::uint8_t r = 0, g = 0, b = 0;
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {  // for checkpoints (breccia/core/archive.hpp)
    a(s.r, s.g, s.b);
  }
};

inline constexpr Colour white{255, 255, 255};
inline constexpr Colour black{0, 0, 0};
inline constexpr Colour grey{128, 128, 128};
inline constexpr Colour light_grey{220, 220, 220};

/// Linear blend a -> b at t in [0, 1].
[[nodiscard]] inline Colour mix(Colour a, Colour b, double t) {
  t = std::clamp(t, 0.0, 1.0);
  const auto lerp = [t](std::uint8_t x, std::uint8_t y) {
    return static_cast<std::uint8_t>(std::lround((1.0 - t) * x + t * y));
  };
  return {lerp(a.r, b.r), lerp(a.g, b.g), lerp(a.b, b.b)};
}

/// A perceptually ordered colour map (dark blue - teal - green - yellow, in the manner of viridis), t in [0, 1].
[[nodiscard]] inline Colour colour_map(double t) {
  static constexpr std::array<Colour, 5> stops{{{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};
  t = std::clamp(t, 0.0, 1.0) * (stops.size() - 1);
  const auto k = std::min<std::size_t>(static_cast<std::size_t>(t), stops.size() - 2);
  return mix(stops[k], stops[k + 1], t - static_cast<double>(k));
}

[[nodiscard]] inline Colour shade(Colour c, double factor) {
  const auto s = [factor](std::uint8_t x) {
    return static_cast<std::uint8_t>(std::clamp(std::lround(factor * x), 0L, 255L));
  };
  return {s(c.r), s(c.g), s(c.b)};
}

class Image {
 public:
  Image(int width, int height, Colour background = white)
      : width_(width), height_(height), pixels_(static_cast<std::size_t>(width * height), background) {}

  Image() : Image(0, 0) {}

  [[nodiscard]] int width() const noexcept { return width_; }

  /// Size and pixels, for checkpoints of the programs that hold pictures (breccia/core/archive.hpp).
  template <class Archive, class Self>
  static void fields(Archive& a, Self& s) {
    a(s.width_, s.height_, s.pixels_);
    if constexpr (!std::is_const_v<Self>) {  // reading: a damaged size is the checkpoint's error
      if (s.width_ < 0 || s.height_ < 0 ||
          s.pixels_.size() != static_cast<std::size_t>(s.width_) * static_cast<std::size_t>(s.height_)) {
        a.fail("holds a picture of " + std::to_string(s.pixels_.size()) + " pixels for " + std::to_string(s.width_) +
               " x " + std::to_string(s.height_));
      }
    }
  }
  [[nodiscard]] int height() const noexcept { return height_; }

  void set(int x, int y, Colour c) {
    if (x >= 0 && y >= 0 && x < width_ && y < height_) {
      pixels_[static_cast<std::size_t>(y * width_ + x)] = c;
    }
  }
  [[nodiscard]] Colour get(int x, int y) const { return pixels_[static_cast<std::size_t>(y * width_ + x)]; }

  void fill_rectangle(double x0, double y0, double x1, double y1, Colour c) {
    const int ax = static_cast<int>(std::floor(std::min(x0, x1)));
    const int bx = static_cast<int>(std::ceil(std::max(x0, x1)));
    const int ay = static_cast<int>(std::floor(std::min(y0, y1)));
    const int by = static_cast<int>(std::ceil(std::max(y0, y1)));
    for (int y = std::max(ay, 0); y < std::min(by, height_); ++y) {
      for (int x = std::max(ax, 0); x < std::min(bx, width_); ++x) {
        set(x, y, c);
      }
    }
  }

  /// A line of the given width (pixels).
  void line(double x0, double y0, double x1, double y1, Colour c, double thickness = 1.0) {
    const double length = std::hypot(x1 - x0, y1 - y0);
    const int steps = std::max(1, static_cast<int>(std::ceil(length * 2)));
    const double half = 0.5 * thickness;
    for (int s = 0; s <= steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      const double x = x0 + t * (x1 - x0);
      const double y = y0 + t * (y1 - y0);
      fill_rectangle(x - half, y - half, x + half, y + half, c);
    }
  }

  void circle(double cx, double cy, double radius, Colour c, double thickness = 1.0) {
    const int steps = std::max(16, static_cast<int>(radius * 8));
    for (int s = 0; s < steps; ++s) {
      const double a0 = 2 * 3.14159265358979 * s / steps;
      const double a1 = 2 * 3.14159265358979 * (s + 1) / steps;
      line(cx + radius * std::cos(a0), cy + radius * std::sin(a0), cx + radius * std::cos(a1),
           cy + radius * std::sin(a1), c, thickness);
    }
  }

  /// Copies another image with its top-left corner at (x, y).
  void paste(const Image& other, int x, int y) {
    for (int j = 0; j < other.height(); ++j) {
      for (int i = 0; i < other.width(); ++i) {
        set(x + i, y + j, other.get(i, j));
      }
    }
  }

  /// Text with its top-left corner at (x, y); scale 2 gives letters about 14 pixels high.
  void text(double x, double y, const std::string& words, Colour c, double scale = 2.0);
  /// Width and height of a text in pixels at the given scale.
  [[nodiscard]] static std::array<double, 2> text_size(const std::string& words, double scale = 2.0);

  /// Writes the image as PNG; throws std::runtime_error on failure.
  void write_png(const std::filesystem::path& path) const;

 private:
  int width_;
  int height_;
  std::vector<Colour> pixels_;
};

}  // namespace breccia::examples

#endif  // BRECCIA_EXAMPLES_IMAGE_HPP
