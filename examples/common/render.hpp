#ifndef BRECCIA_EXAMPLES_RENDER_HPP
#define BRECCIA_EXAMPLES_RENDER_HPP

// Pictures of sphere packings: an orthographic view along +y (x to the right, z up), each sphere
// shaded by a head-on light and hidden by a depth buffer, coloured by a value per particle.

#include "image.hpp"

#include <breccia/core/particles.hpp>
#include <breccia/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstdio>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace breccia::examples {

struct View {
  Vec3 lo;                  ///< corner of the region shown (m)
  Vec3 hi;
  int width = 800;          ///< picture width (pixels); the height follows the region's aspect
  std::string caption;
  bool from_top = false;    ///< look down along -z (x to the right, y up) instead of along +y
};

/// Renders the particles seen from -y looking along +y (or from above, view.from_top); colour_of(a)
/// gives each particle's colour; show(a), when given, picks the particles drawn (a section, say).
[[nodiscard]] inline Image render_front(const ParticleStore& particles, const View& view,
                                        const std::function<Colour(std::size_t)>& colour_of,
                                        const std::function<bool(std::size_t)>& show = {}) {
  const int up = view.from_top ? 1 : 2;       // the picture's vertical axis
  const int deep = view.from_top ? 2 : 1;     // the viewing direction's axis
  const double toward = view.from_top ? -1.0 : 1.0;  // depth grows away from the viewer
  const double scale = view.width / (view.hi.x() - view.lo.x());
  const int height = std::max(1, static_cast<int>(std::lround((view.hi[up] - view.lo[up]) * scale)));
  const int caption_height = view.caption.empty() ? 0 : 30;
  Image image(view.width, height + caption_height, Colour{245, 245, 245});
  std::vector<double> depth(static_cast<std::size_t>(view.width * height), std::numeric_limits<double>::infinity());
  const Vec3 to_light = Vec3(-0.4, -1.0, 0.6).normalized();  // from the surface to a light above left, in front
  const auto x = particles.position();
  const auto r = particles.radius();
  for (std::size_t a = 0; a < particles.size(); ++a) {
    if (show && !show(a)) {
      continue;
    }
    const double cx = (x[a].x() - view.lo.x()) * scale;
    const double cz = (view.hi[up] - x[a][up]) * scale;
    const double pr = r[a] * scale;
    const Colour base = colour_of(a);
    for (int py = std::max(0, static_cast<int>(cz - pr)); py <= std::min(height - 1, static_cast<int>(cz + pr)); ++py) {
      for (int px = std::max(0, static_cast<int>(cx - pr)); px <= std::min(view.width - 1, static_cast<int>(cx + pr));
           ++px) {
        const double dx = (px + 0.5 - cx) / pr;
        const double dz = -(py + 0.5 - cz) / pr;
        const double rr = dx * dx + dz * dz;
        if (rr > 1.0) {
          continue;
        }
        const double dy = -std::sqrt(1.0 - rr);  // surface facing the viewer
        const double surface = toward * x[a][deep] + dy * r[a];
        double& d = depth[static_cast<std::size_t>(py * view.width + px)];
        if (surface >= d) {
          continue;
        }
        d = surface;
        const double brightness = 0.3 + 0.8 * std::max(0.0, Vec3(dx, dy, dz).dot(to_light));
        image.set(px, py, shade(base, brightness));
      }
    }
  }
  if (!view.caption.empty()) {
    image.text(10, height + 8, view.caption, black);
  }
  return image;
}

/// Draws a horizontal colour bar with its range, at the top-left of an image.
inline void colour_bar(Image& image, double lo, double hi, const std::string& label) {
  const int x0 = 10, y0 = 10, w = 200, h = 14;
  for (int k = 0; k < w; ++k) {
    image.fill_rectangle(x0 + k, y0, x0 + k + 1, y0 + h, colour_map(static_cast<double>(k) / (w - 1)));
  }
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%.3g", lo);
  image.text(x0, y0 + h + 4, buffer, black);
  std::snprintf(buffer, sizeof buffer, "%.3g", hi);
  const auto size = Image::text_size(buffer);
  image.text(x0 + w - size[0], y0 + h + 4, buffer, black);
  image.text(x0 + w + 10, y0, label, black);
}

}  // namespace breccia::examples

#endif  // BRECCIA_EXAMPLES_RENDER_HPP
