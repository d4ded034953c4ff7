// SPDX-License-Identifier: Apache-2.0
#include "calib/report/svg.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace rigcal {
namespace {

std::string Attr(std::string_view name, std::string_view value) {
  return " " + std::string(name) + "=\"" + XmlEscape(value) + "\"";
}

std::string Tooltip(std::string_view tooltip) {
  return tooltip.empty() ? std::string() : "<title>" + XmlEscape(tooltip) + "</title>";
}

}  // namespace

std::string XmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string SvgNumber(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", std::clamp(decimals, 0, 12), v);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::string Rgb::Hex() const {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", r, g, b);
  return buf;
}

Rgb Viridis(double t) {
  static constexpr std::array<std::array<int, 3>, 9> kSamples = {{{68, 1, 84},
                                                                  {71, 45, 123},
                                                                  {59, 82, 139},
                                                                  {44, 114, 142},
                                                                  {33, 145, 140},
                                                                  {40, 174, 128},
                                                                  {94, 201, 98},
                                                                  {173, 220, 48},
                                                                  {253, 231, 37}}};
  if (std::isnan(t)) return {160, 160, 160};
  const double u = std::clamp(t, 0.0, 1.0) * (kSamples.size() - 1);
  const auto i = std::min(static_cast<size_t>(u), kSamples.size() - 2);
  const double f = u - static_cast<double>(i);
  auto mix = [&](int k) {
    return static_cast<uint8_t>(std::lround(kSamples[i][static_cast<size_t>(k)] * (1.0 - f) +
                                            kSamples[i + 1][static_cast<size_t>(k)] * f));
  };
  return {mix(0), mix(1), mix(2)};
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo) || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double v = first; v <= hi + step * 1e-9; v += step) {
    ticks.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
    if (ticks.size() > 100) break;
  }
  return ticks;
}

Canvas::Canvas(double width, double height, std::string_view label)
    : width_(width), height_(height), label_(label) {}

void Canvas::Line(double x1, double y1, double x2, double y2, std::string_view stroke,
                  double stroke_width, std::string_view dash) {
  body_ += "<line x1=\"" + SvgNumber(x1) + "\" y1=\"" + SvgNumber(y1) + "\" x2=\"" + SvgNumber(x2) +
           "\" y2=\"" + SvgNumber(y2) + "\"" + Attr("stroke", stroke) +
           Attr("stroke-width", SvgNumber(stroke_width, 2)) +
           (dash.empty() ? std::string() : Attr("stroke-dasharray", dash)) + "/>";
}

void Canvas::Polyline(const std::vector<std::pair<double, double>>& points, std::string_view stroke,
                      double stroke_width, std::string_view dash, bool closed,
                      std::string_view fill) {
  if (points.empty()) return;
  std::string p;
  for (const auto& [x, y] : points) p += SvgNumber(x) + "," + SvgNumber(y) + " ";
  p.pop_back();
  body_ += std::string(closed ? "<polygon" : "<polyline") + " points=\"" + p + "\"" +
           Attr("fill", fill) + Attr("stroke", stroke) +
           Attr("stroke-width", SvgNumber(stroke_width, 2)) +
           (dash.empty() ? std::string() : Attr("stroke-dasharray", dash)) + "/>";
}

void Canvas::Rect(double x, double y, double w, double h, std::string_view fill,
                  std::string_view stroke, std::string_view tooltip) {
  body_ += "<rect x=\"" + SvgNumber(x) + "\" y=\"" + SvgNumber(y) + "\" width=\"" + SvgNumber(w) +
           "\" height=\"" + SvgNumber(h) + "\"" + Attr("fill", fill) +
           (stroke == "none" ? std::string() : Attr("stroke", stroke)) +
           (tooltip.empty() ? "/>" : ">" + Tooltip(tooltip) + "</rect>");
}

void Canvas::Circle(double cx, double cy, double r, std::string_view fill, std::string_view stroke,
                    std::string_view tooltip) {
  body_ += "<circle cx=\"" + SvgNumber(cx) + "\" cy=\"" + SvgNumber(cy) + "\" r=\"" + SvgNumber(r) +
           "\"" + Attr("fill", fill) + (stroke == "none" ? std::string() : Attr("stroke", stroke)) +
           (tooltip.empty() ? "/>" : ">" + Tooltip(tooltip) + "</circle>");
}

void Canvas::Text(double x, double y, std::string_view text, double size, std::string_view anchor,
                  double rotate, std::string_view fill) {
  body_ += "<text x=\"" + SvgNumber(x) + "\" y=\"" + SvgNumber(y) + "\"" +
           Attr("font-size", SvgNumber(size)) +
           (anchor == "start" ? std::string() : Attr("text-anchor", anchor)) +
           (fill == "#222" ? std::string() : Attr("fill", fill)) +
           (rotate == 0.0 ? std::string()
                          : Attr("transform", "rotate(" + SvgNumber(rotate) + " " + SvgNumber(x) +
                                                  " " + SvgNumber(y) + ")")) +
           ">" + XmlEscape(text) + "</text>";
}

void Canvas::Path(const std::string& d, std::string_view stroke, double stroke_width,
                  std::string_view fill) {
  if (d.empty()) return;
  body_ += "<path" + Attr("d", d) + Attr("fill", fill) + Attr("stroke", stroke) +
           Attr("stroke-width", SvgNumber(stroke_width, 2)) + "/>";
}

std::string Canvas::Finish() const {
  return "<svg viewBox=\"0 0 " + SvgNumber(width_) + " " + SvgNumber(height_) + "\" width=\"" +
         SvgNumber(width_) + "\" height=\"" + SvgNumber(height_) + "\" role=\"img\"" +
         Attr("aria-label", label_) + " font-family=\"sans-serif\"><title>" + XmlEscape(label_) +
         "</title>" + body_ + "</svg>";
}

void ArrowPath::Add(double x, double y, double dx, double dy) {
  if (!std::isfinite(x + y + dx + dy)) return;
  d_ += "M" + SvgNumber(x) + " " + SvgNumber(y) + "l" + SvgNumber(dx) + " " + SvgNumber(dy);
  const double len = std::hypot(dx, dy);
  if (len <= 2.0 * head_) return;
  // Two barbs at ±25° back from the tip, drawn from the tip.
  const double ux = dx / len, uy = dy / len;
  const double c = std::cos(0.436), s = std::sin(0.436);
  const double ax = -head_ * (ux * c - uy * s), ay = -head_ * (uy * c + ux * s);
  const double bx = -head_ * (ux * c + uy * s), by = -head_ * (uy * c - ux * s);
  d_ += "l" + SvgNumber(ax) + " " + SvgNumber(ay) + "m" + SvgNumber(-ax) + " " + SvgNumber(-ay) +
        "l" + SvgNumber(bx) + " " + SvgNumber(by);
}

Plot::Plot(Canvas* canvas, Box area, double x_lo, double x_hi, double y_lo, double y_hi,
           bool y_down)
    : canvas_(canvas),
      area_(area),
      x_lo_(x_lo),
      x_hi_(x_hi > x_lo ? x_hi : x_lo + 1.0),
      y_lo_(y_lo),
      y_hi_(y_hi > y_lo ? y_hi : y_lo + 1.0),
      y_down_(y_down) {}

double Plot::X(double x) const { return area_.x + (x - x_lo_) / (x_hi_ - x_lo_) * area_.width; }

double Plot::Y(double y) const {
  const double t = (y - y_lo_) / (y_hi_ - y_lo_);
  return y_down_ ? area_.y + t * area_.height : area_.y + area_.height - t * area_.height;
}

double Plot::XScale() const { return area_.width / (x_hi_ - x_lo_); }

void Plot::Axes(std::string_view x_label, std::string_view y_label, bool grid) {
  const Box& a = area_;
  for (const double t : NiceTicks(x_lo_, x_hi_, std::max(2, static_cast<int>(a.width / 80)))) {
    const double x = X(t);
    if (grid) canvas_->Line(x, a.y, x, a.y + a.height, "#e4e4e4", 0.7);
    canvas_->Line(x, a.y + a.height, x, a.y + a.height + 4, "#444");
    canvas_->Text(x, a.y + a.height + 15, SvgNumber(t, 4), 10, "middle");
  }
  for (const double t : NiceTicks(y_lo_, y_hi_, std::max(2, static_cast<int>(a.height / 50)))) {
    const double y = Y(t);
    if (grid) canvas_->Line(a.x, y, a.x + a.width, y, "#e4e4e4", 0.7);
    canvas_->Line(a.x - 4, y, a.x, y, "#444");
    canvas_->Text(a.x - 6, y + 3.5, SvgNumber(t, 4), 10, "end");
  }
  canvas_->Rect(a.x, a.y, a.width, a.height, "none", "#444");
  if (!x_label.empty())
    canvas_->Text(a.x + a.width / 2, a.y + a.height + 30, x_label, 11, "middle");
  if (!y_label.empty()) {
    canvas_->Text(a.x - 40, a.y + a.height / 2, y_label, 11, "middle", -90.0);
  }
}

void EqualAspect(const Box& area, double* x_lo, double* x_hi, double* y_lo, double* y_hi) {
  double w = std::max(*x_hi - *x_lo, 1e-9), h = std::max(*y_hi - *y_lo, 1e-9);
  const double want = area.width / area.height;
  if (w / h < want) {
    const double grow = (h * want - w) / 2;
    *x_lo -= grow;
    *x_hi += grow;
  } else {
    const double grow = (w / want - h) / 2;
    *y_lo -= grow;
    *y_hi += grow;
  }
}

double EstimatedTextWidth(std::string_view text, double size) {
  size_t glyphs = 0;
  for (const char c : text) glyphs += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return 0.62 * size * static_cast<double>(glyphs);
}

void ColourBar(Canvas* canvas, Box area, double lo, double hi, std::string_view label) {
  constexpr int kSteps = 24;
  const double step = area.height / kSteps;
  for (int i = 0; i < kSteps; ++i) {
    const double t = (i + 0.5) / kSteps;
    canvas->Rect(area.x, area.y + area.height - (i + 1) * step, area.width, step + 0.3,
                 Viridis(t).Hex());
  }
  canvas->Rect(area.x, area.y, area.width, area.height, "none", "#444");
  if (hi > lo) {
    for (const double t : NiceTicks(lo, hi, 4)) {
      const double y = area.y + area.height - (t - lo) / (hi - lo) * area.height;
      canvas->Line(area.x + area.width, y, area.x + area.width + 3, y, "#444");
      canvas->Text(area.x + area.width + 5, y + 3.5, SvgNumber(t, 4), 9.5);
    }
  }
  // Above the bar, clear of the top tick's label (its text reaches ~7
  // units above the tick) and inside the canvas.
  constexpr double kSize = 10;
  const double half = EstimatedTextWidth(label, kSize) / 2;
  const double x = std::clamp(area.x + area.width / 2, half + 1, canvas->width() - half - 1);
  canvas->Text(x, area.y - 10, label, kSize, "middle");
}

}  // namespace rigcal
