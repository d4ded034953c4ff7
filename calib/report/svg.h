// SPDX-License-Identifier: Apache-2.0
#pragma once
// A small SVG writer for the calibration report: a canvas of primitives,
// plot areas with linear scales, ticks and labels, arrows grouped by colour,
// a perceptual colour scale and its bar. Every text that reaches the SVG is
// escaped. The output is inline SVG for an HTML page (no xmlns, no external
// reference of any kind).
//
// Units: canvas coordinates are SVG user units (CSS px at 100 %), x right,
// y down. A Plot maps data coordinates onto a rectangle of the canvas, with
// the data's y up (charts) or down (images: pixel rows).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rigcal {

// XML/HTML text and attribute escaping: & < > " '.
std::string XmlEscape(std::string_view text);

// A number for a coordinate or label: at most `decimals` decimals, trailing
// zeros dropped, "-0" written as "0"; NaN/inf as "-".
std::string SvgNumber(double v, int decimals = 1);

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  std::string Hex() const;  // "#rrggbb"
  bool operator==(const Rgb&) const = default;
};

// The viridis colour scale at t in [0, 1] (clamped; NaN gives grey),
// interpolated between 9 of matplotlib's viridis samples.
Rgb Viridis(double t);

// Up to about `target` round tick values (1, 2, 5 x 10^k steps) within
// [lo, hi]; empty for an empty or non-finite range.
std::vector<double> NiceTicks(double lo, double hi, int target = 5);

struct Box {
  double x = 0, y = 0, width = 0, height = 0;
};

class Canvas {
 public:
  // `label` is the figure's accessible name (aria-label and <title>).
  Canvas(double width, double height, std::string_view label);

  double width() const { return width_; }
  double height() const { return height_; }

  void Line(double x1, double y1, double x2, double y2, std::string_view stroke,
            double stroke_width = 1.0, std::string_view dash = {});
  void Polyline(const std::vector<std::pair<double, double>>& points, std::string_view stroke,
                double stroke_width = 1.0, std::string_view dash = {}, bool closed = false,
                std::string_view fill = "none");
  void Rect(double x, double y, double w, double h, std::string_view fill,
            std::string_view stroke = "none", std::string_view tooltip = {});
  void Circle(double cx, double cy, double r, std::string_view fill,
              std::string_view stroke = "none", std::string_view tooltip = {});
  // anchor: "start", "middle" or "end"; rotate in degrees about (x, y).
  void Text(double x, double y, std::string_view text, double size = 11.0,
            std::string_view anchor = "start", double rotate = 0.0, std::string_view fill = "#222");
  // A raw path; `d` is built by the caller from numbers only.
  void Path(const std::string& d, std::string_view stroke, double stroke_width = 1.0,
            std::string_view fill = "none");

  // "<svg ...>...</svg>" with a viewBox, so the figure scales with the page.
  std::string Finish() const;

 private:
  double width_, height_;
  std::string label_;
  std::string body_;
};

// Many arrows in one colour as one path: each from (x, y) by (dx, dy) in
// canvas units, with a head of `head` units when the arrow is longer than
// twice that.
class ArrowPath {
 public:
  explicit ArrowPath(double head = 4.0) : head_(head) {}
  void Add(double x, double y, double dx, double dy);
  bool empty() const { return d_.empty(); }
  const std::string& d() const { return d_; }

 private:
  double head_;
  std::string d_;
};

// A rectangle of the canvas with linear data scales, axes, ticks and labels.
class Plot {
 public:
  // y_down: data y grows downwards (image rows); otherwise upwards.
  Plot(Canvas* canvas, Box area, double x_lo, double x_hi, double y_lo, double y_hi,
       bool y_down = false);

  double X(double x) const;
  double Y(double y) const;
  const Box& area() const { return area_; }
  // Canvas units per data unit along x (the same along y when the caller
  // chose equal ranges per unit).
  double XScale() const;

  // Frame, ticks with their values, axis labels; a light grid when asked.
  void Axes(std::string_view x_label, std::string_view y_label, bool grid = false);

 private:
  Canvas* canvas_;
  Box area_;
  double x_lo_, x_hi_, y_lo_, y_hi_;
  bool y_down_;
};

// Ranges for a Plot with equal scales on x and y fitted in `area`: the data
// box [x_lo, x_hi] x [y_lo, y_hi] is centred and grown along one axis.
void EqualAspect(const Box& area, double* x_lo, double* x_hi, double* y_lo, double* y_hi);

// The width of `text` at font `size` in the report's sans-serif, roughly
// (0.62 em a glyph; UTF-8 sequences count once): where a label fits.
double EstimatedTextWidth(std::string_view text, double size);

// A vertical colour bar of the viridis scale from `lo` (bottom) to `hi`
// with ticks and a label.
void ColourBar(Canvas* canvas, Box area, double lo, double hi, std::string_view label);

}  // namespace rigcal
