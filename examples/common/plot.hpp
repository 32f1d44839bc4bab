#ifndef BRECCIA_EXAMPLES_PLOT_HPP
#define BRECCIA_EXAMPLES_PLOT_HPP

// Line plots as PNG for the example programs: series, reference lines, linear or logarithmic y axis.

#include "image.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace breccia::examples {

struct Series {
  std::vector<double> x;
  std::vector<double> y;
  Colour colour{31, 119, 180};
  std::string label;
  double width = 2.0;
};

struct ReferenceLine {
  double y;
  Colour colour;
  std::string label;
};

class Plot {
 public:
  Plot(std::string title, std::string x_label, std::string y_label)
      : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)) {}

  void add(Series series) { series_.push_back(std::move(series)); }
  void add_reference(ReferenceLine line) { references_.push_back(std::move(line)); }
  void set_log_y(bool log_y) { log_y_ = log_y; }

  void write_png(const std::filesystem::path& path, int width = 900, int height = 600) const {
    Image image(width, height);
    const double left = 100, right = 30, top = 75, bottom = 70;  // the y label sits between title and plot
    const double x0 = left, x1 = width - right, y0 = height - bottom, y1 = top;
    // Data ranges.
    double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
    for (const Series& s : series_) {
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        const double y = transform(s.y[k]);
        if (!std::isfinite(y) || !std::isfinite(s.x[k])) {
          continue;
        }
        xmin = std::min(xmin, s.x[k]);
        xmax = std::max(xmax, s.x[k]);
        ymin = std::min(ymin, y);
        ymax = std::max(ymax, y);
      }
    }
    for (const ReferenceLine& r : references_) {
      ymin = std::min(ymin, transform(r.y));
      ymax = std::max(ymax, transform(r.y));
    }
    if (!(xmax > xmin)) {
      xmin -= 0.5;
      xmax += 0.5;
    }
    if (!(ymax > ymin)) {
      ymin -= 0.5;
      ymax += 0.5;
    }
    const double pad = 0.05 * (ymax - ymin);
    ymin -= pad;
    ymax += pad;
    const auto px = [&](double x) { return x0 + (x - xmin) / (xmax - xmin) * (x1 - x0); };
    const auto py = [&](double y) { return y0 + (y - ymin) / (ymax - ymin) * (y1 - y0); };

    // Grid, ticks and tick labels.
    for (const double t : ticks(xmin, xmax, false)) {
      image.line(px(t), y0, px(t), y1, light_grey);
      const std::string label = number(t);
      const auto size = Image::text_size(label);
      image.text(px(t) - size[0] / 2, y0 + 8, label, black);
    }
    for (const double t : ticks(ymin, ymax, log_y_)) {
      image.line(x0, py(t), x1, py(t), light_grey);
      const std::string label = log_y_ ? "1e" + number(t) : number(t);
      const auto size = Image::text_size(label);
      image.text(x0 - size[0] - 8, py(t) - size[1] / 2, label, black);
    }
    image.line(x0, y0, x1, y0, black, 1.5);
    image.line(x0, y0, x0, y1, black, 1.5);

    // Curves.
    for (const ReferenceLine& r : references_) {
      const double y = py(transform(r.y));
      for (double x = x0; x < x1; x += 12) {
        image.line(x, y, std::min(x + 7, x1), y, r.colour, 2.0);
      }
    }
    for (const Series& s : series_) {
      bool have = false;
      double lx = 0, ly = 0;
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        const double y = transform(s.y[k]);
        if (!std::isfinite(y)) {
          have = false;
          continue;
        }
        const double cx = px(s.x[k]), cy = py(y);
        if (have) {
          image.line(lx, ly, cx, cy, s.colour, s.width);
        } else if (s.x.size() == 1) {
          image.fill_rectangle(cx - 3, cy - 3, cx + 3, cy + 3, s.colour);
        }
        lx = cx;
        ly = cy;
        have = true;
      }
    }

    // Labels and legend.
    const auto title_size = Image::text_size(title_, 2.5);
    image.text((width - title_size[0]) / 2, 12, title_, black, 2.5);
    const auto xl = Image::text_size(x_label_);
    image.text((x0 + x1 - xl[0]) / 2, height - 30, x_label_, black);
    image.text(10, top - Image::text_size(y_label_)[1] - 8, y_label_, black);
    // The legend goes in the top or bottom right corner, whichever covers fewer of the data's points
    // (the reference lines count too); a white box under it keeps it legible.
    std::vector<std::pair<std::string, Colour>> entries;
    for (const Series& s : series_) {
      entries.emplace_back(s.label, s.colour);
    }
    for (const ReferenceLine& r : references_) {
      entries.emplace_back(r.label, r.colour);
    }
    double legend_w = 0.0, legend_h = 0.0;
    for (const auto& [label, colour] : entries) {
      if (!label.empty()) {
        const auto size = Image::text_size(label);
        legend_w = std::max(legend_w, size[0] + 50);
        legend_h += size[1] + 8;
      }
    }
    const auto covered = [&](double top_y) {
      std::size_t n = 0;
      const auto inside = [&](double x, double y) {
        return x >= x1 - legend_w - 5 && y >= top_y - 3 && y <= top_y + legend_h + 3;
      };
      for (const Series& s : series_) {
        for (std::size_t k = 0; k < s.x.size(); ++k) {
          n += inside(px(s.x[k]), py(transform(s.y[k]))) ? 1 : 0;
        }
      }
      for (const ReferenceLine& r : references_) {
        n += inside(x1 - 1, py(transform(r.y))) ? 10 : 0;  // a line hidden counts as ten points
      }
      return n;
    };
    const double top_legend = y1 + 10, bottom_legend = y0 - 10 - legend_h;
    double legend_y = covered(bottom_legend) < covered(top_legend) ? bottom_legend : top_legend;
    for (const auto& [label, colour] : entries) {
      if (label.empty()) {
        continue;
      }
      const auto size = Image::text_size(label);
      image.fill_rectangle(x1 - size[0] - 55, legend_y - 3, x1 - 5, legend_y + size[1] + 3, white);
      image.fill_rectangle(x1 - size[0] - 50, legend_y + 5, x1 - size[0] - 25, legend_y + 9, colour);
      image.text(x1 - size[0] - 15, legend_y, label, black);
      legend_y += size[1] + 8;
    }
    image.write_png(path);
  }

 private:
  [[nodiscard]] double transform(double y) const {
    if (!log_y_) {
      return y;
    }
    return y > 0.0 ? std::log10(y) : -std::numeric_limits<double>::infinity();
  }

  static std::vector<double> ticks(double lo, double hi, bool decades) {
    std::vector<double> out;
    double step = 0;
    if (decades) {
      step = std::max(1.0, std::ceil((hi - lo) / 8.0));
    } else {
      const double raw = (hi - lo) / 6.0;
      const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
      step = magnitude * (raw / magnitude < 2 ? 2 : raw / magnitude < 5 ? 5 : 10);
      if (raw / magnitude < 1.5) {
        step = magnitude;
      }
    }
    for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) {
      out.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
    }
    return out;
  }

  static std::string number(double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.4g", v);
    return buffer;
  }

  std::string title_;
  std::string x_label_;
  std::string y_label_;
  std::vector<Series> series_;
  std::vector<ReferenceLine> references_;
  bool log_y_ = false;
};

}  // namespace breccia::examples

#endif  // BRECCIA_EXAMPLES_PLOT_HPP
