// The parts of Image that need stb (compiled once for all examples).
#include "image.hpp"

#include <breccia/io/atomic_file.hpp>

#include <stdexcept>
#include <vector>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#include <stb_easy_font.h>

namespace breccia::examples {

namespace {

struct FontVertex {
  float x, y, z;
  unsigned char colour[4];
};

void append_to_vector(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<unsigned char>*>(context);
  const auto* bytes = static_cast<const unsigned char*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

}  // namespace

void Image::text(double x, double y, const std::string& words, Colour c, double scale) {
  std::vector<char> buffer(words.begin(), words.end());
  buffer.push_back('\0');
  std::vector<FontVertex> vertices(words.size() * 300 + 64);
  const int quads = stb_easy_font_print(0.0F, 0.0F, buffer.data(), nullptr, vertices.data(),
                                        static_cast<int>(vertices.size() * sizeof(FontVertex)));
  for (int q = 0; q < quads; ++q) {
    const FontVertex& a = vertices[static_cast<std::size_t>(4 * q)];
    const FontVertex& b = vertices[static_cast<std::size_t>(4 * q + 2)];
    fill_rectangle(x + scale * a.x, y + scale * a.y, x + scale * b.x, y + scale * b.y, c);
  }
}

std::array<double, 2> Image::text_size(const std::string& words, double scale) {
  std::vector<char> buffer(words.begin(), words.end());
  buffer.push_back('\0');
  return {scale * stb_easy_font_width(buffer.data()), scale * stb_easy_font_height(buffer.data())};
}

void Image::write_png(const std::filesystem::path& path) const {
  std::vector<unsigned char> rgb;
  rgb.reserve(pixels_.size() * 3);
  for (const Colour& p : pixels_) {
    rgb.push_back(p.r);
    rgb.push_back(p.g);
    rgb.push_back(p.b);
  }
  std::vector<unsigned char> png;
  if (stbi_write_png_to_func(append_to_vector, &png, width_, height_, 3, rgb.data(), width_ * 3) == 0) {
    throw std::runtime_error("cannot encode PNG " + path.string());
  }
  io::write_atomically(path, [&png](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  });
}

}  // namespace breccia::examples
