// SPDX-License-Identifier: Apache-2.0
#include "calib/report/field_section.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "calib/report/html.h"
#include "calib/report/json_values.h"
#include "calib/report/svg.h"

namespace rigcal {
namespace {

using nlohmann::json;
using report_html::Figure;
using report_html::Fixed;
using report_html::Note;
using report_html::Number;
using report_html::Text;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The colour scales end at this quantile of their values, so that one
// poorly seen point does not wash out the rest (it is drawn at the top).
constexpr double kScaleQuantile = 0.95;
// The markers farthest from their nominal places listed in a table.
constexpr size_t kFarthestListed = 10;

std::optional<Eigen::Vector3d> Triple(const json& j, const char* key) {
  if (!j.is_object()) return std::nullopt;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array() || it->size() != 3) return std::nullopt;
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    const json& e = (*it)[static_cast<size_t>(k)];
    if (!e.is_number()) return std::nullopt;
    v(k) = e.get<double>();
  }
  return v;
}

struct FieldPoint {
  std::string code;
  Eigen::Vector3d xyz;
  double sigma = kNaN;  // the largest axis's σ (mm)
  double off = kNaN;    // |off_nominal_mm|
  int rays = 0;
};

std::vector<FieldPoint> ReadPoints(const json& field) {
  std::vector<FieldPoint> out;
  const auto points = field.find("points");
  if (points == field.end() || !points->is_array()) return out;
  for (const json& p : *points) {
    const auto xyz = Triple(p, "xyz_mm");
    if (!xyz) continue;
    FieldPoint f;
    f.code = Text(p, "code");
    f.xyz = *xyz;
    if (const auto s = Triple(p, "sigma_mm")) f.sigma = s->maxCoeff();
    if (const auto d = Triple(p, "off_nominal_mm")) f.off = d->norm();
    const double rays = Number(p, "rays");
    f.rays = std::isfinite(rays) ? static_cast<int>(rays) : 0;
    out.push_back(f);
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  if (v.empty()) return kNaN;
  const auto k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The points seen from above, the first plane at the top: X right, the
// object frame's Z (towards the viewer of the first plane) down. Coloured
// by `value` on viridis from 0 to the 95th percentile.
std::string TopViewSvg(const std::vector<FieldPoint>& points, double FieldPoint::*value,
                       const std::string& label, const std::string& unit_label) {
  Canvas cv(500, 360, label);
  const Box area{64, 12, 360, 300};
  double x_lo = 0, x_hi = 1, z_lo = 0, z_hi = 1;
  if (!points.empty()) {
    x_lo = x_hi = points[0].xyz.x();
    z_lo = z_hi = points[0].xyz.z();
    for (const FieldPoint& p : points) {
      x_lo = std::min(x_lo, p.xyz.x());
      x_hi = std::max(x_hi, p.xyz.x());
      z_lo = std::min(z_lo, p.xyz.z());
      z_hi = std::max(z_hi, p.xyz.z());
    }
  }
  const double pad = 0.06 * std::max({x_hi - x_lo, z_hi - z_lo, 1.0});
  x_lo -= pad, x_hi += pad, z_lo -= pad, z_hi += pad;
  EqualAspect(area, &x_lo, &x_hi, &z_lo, &z_hi);
  Plot plot(&cv, area, x_lo, x_hi, z_lo, z_hi, /*y_down=*/true);
  std::vector<double> values;
  for (const FieldPoint& p : points) values.push_back(p.*value);
  double top = Quantile(values, kScaleQuantile);
  if (!(top > 0.0)) top = 1.0;
  // Largest last: the points that matter are drawn over the others.
  std::vector<const FieldPoint*> order;
  for (const FieldPoint& p : points) order.push_back(&p);
  std::sort(order.begin(), order.end(), [value](const FieldPoint* a, const FieldPoint* b) {
    const double va = std::isfinite(a->*value) ? a->*value : -1.0;
    const double vb = std::isfinite(b->*value) ? b->*value : -1.0;
    return va < vb;
  });
  for (const FieldPoint* p : order) {
    const double v = p->*value;
    const std::string tip = p->code + ": σ " + Fixed(p->sigma, 3) + " mm, off its nominal place " +
                            Fixed(p->off, 2) + " mm, " + std::to_string(p->rays) + " rays";
    cv.Circle(plot.X(p->xyz.x()), plot.Y(p->xyz.z()), 3.2,
              std::isfinite(v) ? Viridis(v / top).Hex() : "#c8c8c8", "none", tip);
  }
  plot.Axes("X (mm)", "Z (mm)", true);
  ColourBar(&cv, {area.x + area.width + 24, area.y + 14, 10, area.height - 40}, 0.0, top,
            unit_label);
  return cv.Finish();
}

std::string PlanesTable(const json& field) {
  const auto planes = field.find("planes");
  if (planes == field.end() || !planes->is_array() || planes->empty()) return {};
  std::string s =
      "<table class=\"num\"><thead><tr><th>plane</th><th>points</th><th>flatness mm RMS</th>"
      "<th>normal (X, Y, Z)</th></tr></thead><tbody>";
  for (const json& p : *planes) {
    std::string normal = "-";
    const auto r = p.is_object() ? p.find("R") : p.end();
    if (r != p.end() && r->is_array() && r->size() == 3) {
      normal.clear();
      for (size_t row = 0; row < 3; ++row) {
        const json& e = (*r)[row];
        const bool ok = e.is_array() && e.size() == 3 && e[2].is_number();
        normal += (row ? ", " : "") + (ok ? Fixed(e[2].get<double>(), 3) : std::string("-"));
      }
    }
    const double points = Number(p, "points");
    s += "<tr><td>" + XmlEscape(Text(p, "name")) + "</td><td>" +
         (std::isfinite(points) ? std::to_string(static_cast<int>(points)) : "-") + "</td><td>" +
         Fixed(Number(p, "flatness_rms_mm"), 3) + "</td><td>" + normal + "</td></tr>";
  }
  return s + "</tbody></table>\n";
}

std::string DistancesTable(const json& field) {
  const auto distances = field.find("distances");
  if (distances == field.end() || !distances->is_array() || distances->empty()) {
    return Note("No measured distance: the field's scale rests on the nominal positions alone.");
  }
  std::string s =
      "<table class=\"num\"><thead><tr><th>distance</th><th>given mm</th><th>σ mm</th>"
      "<th>estimated mm</th><th>residual mm</th><th>residual ppm</th></tr></thead><tbody>";
  for (const json& d : *distances) {
    const double given = Number(d, "given_mm"), residual = Number(d, "residual_mm");
    s += "<tr><td>" + XmlEscape(Text(d, "a")) + "–" + XmlEscape(Text(d, "b")) + "</td><td>" +
         Fixed(given, 3) + "</td><td>" + Fixed(Number(d, "sigma_mm"), 3) + "</td><td>" +
         Fixed(Number(d, "estimated_mm"), 3) + "</td><td>" + Fixed(residual, 3) + "</td><td>" +
         Fixed(1e6 * residual / given, 1) + "</td></tr>";
  }
  return s + "</tbody></table>\n";
}

std::string FarthestTable(std::vector<FieldPoint> points) {
  std::erase_if(points, [](const FieldPoint& p) { return !std::isfinite(p.off); });
  if (points.empty()) return {};
  std::sort(points.begin(), points.end(),
            [](const FieldPoint& a, const FieldPoint& b) { return a.off > b.off; });
  if (points.size() > kFarthestListed) points.resize(kFarthestListed);
  std::string s =
      "<table class=\"num\"><thead><tr><th>marker</th><th>off its nominal place mm</th>"
      "<th>σ mm</th><th>rays</th></tr></thead><tbody>";
  for (const FieldPoint& p : points) {
    s += "<tr><td>" + XmlEscape(p.code) + "</td><td>" + Fixed(p.off, 2) + "</td><td>" +
         Fixed(p.sigma, 3) + "</td><td>" + std::to_string(p.rays) + "</td></tr>";
  }
  return s + "</tbody></table>\n";
}

}  // namespace

std::string FieldSection(const json& field) {
  std::string s = "<section id=\"field\"><h2>Field (self-calibrated)</h2>\n";
  if (!field.is_object()) return s + Note("result.json's field is not an object.") + "</section>\n";
  const std::vector<FieldPoint> points = ReadPoints(field);
  double largest_sigma = kNaN;
  for (const FieldPoint& p : points) {
    if (std::isfinite(p.sigma) && !(p.sigma <= largest_sigma)) largest_sigma = p.sigma;
  }
  s += "<p>" + std::to_string(points.size()) +
       " points estimated with the rig, in the object "
       "frame of " +
       XmlEscape(Text(field, "frame")) + ". Largest point σ " + Fixed(largest_sigma, 3) +
       " mm, scale σ " + Fixed(Number(field, "scale_sigma_ppm"), 1) + " ppm (" +
       XmlEscape(Text(field, "sigma")) + ").</p>\n";
  if (const auto k = field.find("nominal_sigma_factor"); k != field.end() && k->is_object()) {
    const auto factor = [&](const char* key, const char* redundancy) {
      return Number(*k, redundancy) >= 10.0 ? Fixed(Number(*k, key), 2) + " × stated"
                                            : std::string("not estimated");
    };
    s += "<p>Nominal positions (variance components): a-posteriori σ " +
         factor("in_plane", "redundancy_in_plane") + " in the plane, " +
         factor("across", "redundancy_across") + " across.</p>\n";
  }
  if (points.empty()) return s + Note("The field block lists no point.") + "</section>\n";
  s += "<div class=\"row\">";
  s += Figure("field-sigma",
              "The points from above (X right, Z towards the viewer of the first plane down), "
              "coloured by the largest σ of their axes; hover for each marker.",
              TopViewSvg(points, &FieldPoint::sigma, "field points by sigma", "σ mm"));
  s += Figure(
      "field-off-nominal",
      "The same, coloured by how far each marker sits from where the field file meant it "
      "to be (its nominal position mapped by its plane's pose).",
      TopViewSvg(points, &FieldPoint::off, "field points by distance from nominal", "off mm"));
  s += "</div>\n<div class=\"row tables\"><div><h3>Planes</h3>" + PlanesTable(field) +
       "</div><div><h3>Distances</h3>" + DistancesTable(field) +
       "</div><div><h3>Farthest from their nominal places</h3>" + FarthestTable(points) +
       "</div></div>\n";
  return s + "</section>\n";
}

}  // namespace rigcal
