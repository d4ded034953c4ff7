// SPDX-License-Identifier: Apache-2.0
#include "calib/report/lens_model_section.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "calib/report/html.h"
#include "calib/report/json_values.h"
#include "calib/report/svg.h"

namespace rigcal {
namespace {

using nlohmann::json;
using report_html::Array;
using report_html::Figure;
using report_html::Fixed;
using report_html::Note;
using report_html::Number;
using report_html::Text;

// One colour per model, in the order the comparison lists them.
constexpr const char* kModelColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                                         "#ff7f0e", "#8c564b", "#17becf"};

std::string ModelColour(size_t k) { return kModelColours[k % std::size(kModelColours)]; }

// "0–25 %", ..., "75–100 %" of the half diagonal (the comparison's own names).
std::string BandName(int b, int bands) {
  return std::to_string(100 * b / bands) + "–" + std::to_string(100 * (b + 1) / bands) + " %";
}

// The camera's entry of a fit: {"sigma_px", "rms_px", "bands": [{rms_px, points}]}.
const json* CameraOf(const json& fit, size_t camera) {
  const json& cameras = Array(fit, "cameras");
  return camera < cameras.size() && cameras[camera].is_object() ? &cameras[camera] : nullptr;
}

// Residual RMS by band, one line per model that fitted, on a log scale: a
// model that follows the lens sits at the noise, one that does not a
// hundred times above it, and both must be read.
std::string BandsSvg(const json& fits, size_t camera, int bands) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const json& fit : fits) {
    const json* cam = CameraOf(fit, camera);
    if (cam == nullptr) continue;
    for (const json& band : Array(*cam, "bands")) {
      const double v = Number(band, "rms_px");
      if (std::isfinite(v) && v > 0.0) lo = std::min(lo, v), hi = std::max(hi, v);
    }
  }
  if (!(hi > 0.0)) return {};
  // Whole decades around the values.
  const double lo_decade = std::floor(std::log10(lo)), hi_decade = std::ceil(std::log10(hi));
  const double span = std::max(1.0, hi_decade - lo_decade);
  const Box area{64, 14, 240, 180};
  const auto x_of = [&](int b) { return area.x + area.width * (b + 0.5) / bands; };
  const auto y_of = [&](double v) {
    return area.y + area.height * (1.0 - (std::log10(v) - lo_decade) / span);
  };
  Canvas cv(440, 250, "camera " + std::to_string(camera) + " residual RMS by distance per model");
  cv.Rect(area.x, area.y, area.width, area.height, "none", "#888");
  for (double d = lo_decade; d <= lo_decade + span + 1e-9; d += 1.0) {
    const double y = y_of(std::pow(10.0, d));
    cv.Line(area.x, y, area.x + area.width, y, "#ddd");
    cv.Text(area.x - 6, y + 4, SvgNumber(std::pow(10.0, d), d < 0 ? static_cast<int>(-d) : 0), 10,
            "end");
  }
  cv.Text(16, area.y + area.height / 2, "residual RMS (px, log)", 11, "middle", -90.0);
  for (int b = 0; b < bands; ++b)
    cv.Text(x_of(b), area.y + area.height + 16, BandName(b, bands), 10, "middle");
  cv.Text(area.x + area.width / 2, area.y + area.height + 34,
          "distance from the principal point (share of the half diagonal)", 10, "middle");
  for (size_t k = 0; k < fits.size(); ++k) {
    const json* cam = CameraOf(fits[k], camera);
    if (cam == nullptr) continue;
    const json& band_list = Array(*cam, "bands");
    std::vector<std::pair<double, double>> line;
    const std::string model = Text(fits[k], "model");
    for (size_t b = 0; b < band_list.size() && static_cast<int>(b) < bands; ++b) {
      const double v = Number(band_list[b], "rms_px");
      if (!std::isfinite(v) || !(v > 0.0)) continue;
      const double x = x_of(static_cast<int>(b)), y = y_of(v);
      line.emplace_back(x, y);
      cv.Circle(x, y, 3.0, ModelColour(k), "none",
                model + ", " + BandName(static_cast<int>(b), bands) + ": " + Fixed(v, 3) + " px");
    }
    cv.Polyline(line, ModelColour(k), 1.5);
    const double ly = 24.0 + 16.0 * static_cast<double>(k);
    cv.Line(316, ly - 4, 334, ly - 4, ModelColour(k), 2.0);
    cv.Text(338, ly, model, 11);
  }
  return cv.Finish();
}

std::string CameraTable(const json& fits, size_t camera, int bands, const std::string& chosen) {
  std::string s = "<table class=\"num\"><thead><tr><th>model</th><th>σ px</th><th>RMS px</th>";
  for (int b = 0; b < bands; ++b) s += "<th>" + XmlEscape(BandName(b, bands)) + "</th>";
  s += "</tr></thead><tbody>";
  for (const json& fit : fits) {
    const std::string model = Text(fit, "model");
    const json* cam = CameraOf(fit, camera);
    const bool picked = model == chosen;
    s += std::string("<tr") + (picked ? " class=\"pass\"" : "") + "><td>" + XmlEscape(model) +
         (picked ? " ✓" : "") + "</td>";
    if (cam == nullptr) {
      s += "<td colspan=\"" + std::to_string(2 + bands) + "\">" +
           XmlEscape(Text(fit, "error").empty() ? "no figures" : Text(fit, "error")) + "</td></tr>";
      continue;
    }
    s += "<td>" + Fixed(Number(*cam, "sigma_px"), 3) + "</td><td>" +
         Fixed(Number(*cam, "rms_px"), 3) + "</td>";
    const json& band_list = Array(*cam, "bands");
    for (int b = 0; b < bands; ++b) {
      const json& band =
          static_cast<size_t>(b) < band_list.size() ? band_list[static_cast<size_t>(b)] : json();
      const double points = Number(band, "points");
      s += "<td title=\"" + (std::isfinite(points) ? Fixed(points, 0) : std::string("-")) +
           " points\">" + Fixed(Number(band, "rms_px"), 3) + "</td>";
    }
    s += "</tr>";
  }
  return s + "</tbody></table>\n";
}

}  // namespace

std::string LensModelSection(const json& comparison) {
  const json& fits = Array(comparison, "fits");
  const json& chosen = Array(comparison, "chosen");
  const double band_count = Number(comparison, "bands");
  const int bands = std::isfinite(band_count) && band_count >= 1 && band_count <= 16
                        ? static_cast<int>(band_count)
                        : 4;
  std::string s = "<section id=\"lens-models\"><h2>Lens models</h2>\n";
  std::string names;
  for (const json& fit : fits) names += (names.empty() ? "" : ", ") + Text(fit, "model");
  s += Note("Each model (" + names +
            ") was adjusted on the same observations; per camera its σ, its residual RMS and "
            "the RMS by distance of the image point from the principal point, as a share of the "
            "image's half diagonal. A model that cannot follow the lens leaves its error in the "
            "outer bands.");
  size_t cameras = 0;
  for (const json& fit : fits) cameras = std::max(cameras, Array(fit, "cameras").size());
  for (size_t c = 0; c < std::max(cameras, chosen.size()); ++c) {
    std::string pick, why;
    for (const json& entry : chosen) {
      if (Number(entry, "camera") == static_cast<double>(c)) {
        pick = Text(entry, "model");
        why = Text(entry, "why");
      }
    }
    s += "<h3>Camera " + std::to_string(c) + (pick.empty() ? "" : ": " + XmlEscape(pick)) +
         "</h3>\n";
    if (!why.empty()) s += "<p>" + XmlEscape(why) + "</p>\n";
    s += "<div class=\"row\">";
    const std::string svg = BandsSvg(fits, c, bands);
    if (!svg.empty()) {
      s += Figure("lens-models-cam" + std::to_string(c),
                  "Residual RMS by distance from the principal point, per model", svg);
    }
    s += "<div>" + CameraTable(fits, c, bands, pick) + "</div></div>\n";
  }
  return s + "</section>\n";
}

}  // namespace rigcal
