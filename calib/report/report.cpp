// SPDX-License-Identifier: Apache-2.0
#include "calib/report/report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"
#include "calib/report/field_section.h"
#include "calib/report/figures.h"
#include "calib/report/html.h"
#include "calib/report/json_values.h"
#include "calib/report/lens_model_section.h"
#include "calib/report/svg.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"
#include "util/wrap.h"

namespace rigcal {
namespace {

using nlohmann::json;
using report_html::Figure;
using report_html::Fixed;
using report_html::Note;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Eight distinguishable colours for cameras (Okabe-Ito, then greys).
const char* CameraColour(int index) {
  static constexpr const char* kColours[] = {"#0072b2", "#d55e00", "#009e73", "#cc79a7",
                                             "#e69f00", "#56b4e9", "#8c6d1f", "#000000"};
  return kColours[static_cast<size_t>(index) % 8];
}

std::string Sci(double v, int digits = 4) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

double JsonNumber(const json& j, const char* key, double fallback = kNaN) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return fallback;
  return j[key].get<double>();
}

// Observations of one camera, split by use.
struct CameraObservations {
  std::vector<const ResidualObservation*> used, rejected;
};

std::vector<CameraObservations> SplitByCamera(const ResidualsData& r, size_t cameras) {
  std::vector<CameraObservations> out(cameras);
  for (const ResidualObservation& o : r.observations) {
    if (o.camera < 0 || static_cast<size_t>(o.camera) >= cameras) continue;
    (o.weight > 0.0 ? out[static_cast<size_t>(o.camera)].used
                    : out[static_cast<size_t>(o.camera)].rejected)
        .push_back(&o);
  }
  return out;
}

double Percentile(std::vector<double> v, double p) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  const auto k = static_cast<size_t>(std::clamp(p, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// A round number near v (1, 2, 5 x 10^k) at or below it.
double RoundDown(double v) {
  if (!(v > 0.0)) return 1.0;
  const double mag = std::pow(10.0, std::floor(std::log10(v)));
  for (const double m : {5.0, 2.0, 1.0}) {
    if (m * mag <= v) return m * mag;
  }
  return mag;
}

// Image-shaped plot area: `width` canvas units wide with margins for axes.
// The plot draws on the frame's own canvas, so a frame is never copied.
struct ImageFrame {
  ImageFrame(const ImageGeometry& g, const std::string& label, double width = 440,
             double right_margin = 70)
      : canvas(width, PlotHeight(g, width, right_margin) + 54, label),
        plot(&canvas, {52, 14, width - 52 - right_margin, PlotHeight(g, width, right_margin)}, -0.5,
             g.width - 0.5, -0.5, g.height - 0.5, /*y_down=*/true) {}
  ImageFrame(const ImageFrame&) = delete;
  ImageFrame& operator=(const ImageFrame&) = delete;

  static double PlotHeight(const ImageGeometry& g, double width, double right_margin) {
    return (width - 52 - right_margin) * g.height / std::max(g.width, 1);
  }

  Canvas canvas;
  Plot plot;
};

// The canvas box of cell (c, r) of `grid` (cell edges at pixel -0.5 + k * size).
Box CellBox(const Plot& plot, const Grid& grid, int c, int r) {
  const double x0 = plot.X(c * grid.cell_width - 0.5), x1 = plot.X((c + 1) * grid.cell_width - 0.5);
  const double y0 = plot.Y(r * grid.cell_height - 0.5),
               y1 = plot.Y((r + 1) * grid.cell_height - 0.5);
  return {x0, y0, x1 - x0, y1 - y0};
}

void DrawSegments(Canvas* canvas, const Plot& plot, const std::vector<Segment>& segments,
                  std::string_view stroke, double width) {
  std::string d;
  for (const auto& [a, b] : segments) {
    d += "M" + SvgNumber(plot.X(a.x())) + " " + SvgNumber(plot.Y(a.y())) + "L" +
         SvgNumber(plot.X(b.x())) + " " + SvgNumber(plot.Y(b.y()));
  }
  canvas->Path(d, stroke, width);
}

// Labels a contour where its text fits: on the segment nearest the middle
// of the contour whose label box lies inside the plot and clear of every
// label placed before (`placed`, which it extends); no label where none
// fits, rather than one over another.
void LabelContour(Canvas* canvas, const Plot& plot, const std::vector<Segment>& segments,
                  const std::string& text, std::vector<Box>* placed) {
  constexpr double kSize = 9.5, kGap = 2.0;
  const double width = EstimatedTextWidth(text, kSize), height = kSize;
  const Box& area = plot.area();
  auto clear = [&](const Box& b) {
    if (b.x < area.x || b.y < area.y || b.x + b.width > area.x + area.width ||
        b.y + b.height > area.y + area.height)
      return false;
    for (const Box& p : *placed) {
      if (b.x < p.x + p.width + kGap && p.x < b.x + b.width + kGap && b.y < p.y + p.height + kGap &&
          p.y < b.y + b.height + kGap)
        return false;
    }
    return true;
  };
  const size_t n = segments.size();
  for (size_t k = 0; k < n; ++k) {
    // The middle first, then outwards on alternate sides.
    const size_t half = k / 2;
    const size_t i = k % 2 == 0 ? n / 2 + half : n / 2 - half - 1;
    if (i >= n) continue;
    const double x = plot.X(segments[i].first.x()) + 2, y = plot.Y(segments[i].first.y()) - 2;
    const Box box{x, y - height + 2, width, height};
    if (!clear(box)) continue;
    placed->push_back(box);
    canvas->Text(x, y, text, kSize, "start", 0.0, "#000");
    return;
  }
}

}  // namespace

namespace {

// The camera's image points in use, counted per cell of the coverage grid.
CoverageGrid CameraCoverage(const ResidualsData& residuals, const ImageGeometry& g, int camera) {
  CoverageGrid grid(g.width, g.height);
  for (const ResidualObservation& o : residuals.observations) {
    if (o.camera == camera && o.weight > 0.0) grid.Add(o.pixel.x(), o.pixel.y());
  }
  return grid;
}

// The counts as the plotted numbers' grid (cell boxes and centres).
Grid AsGrid(const CoverageGrid& coverage) {
  Grid grid = SampleGrid(coverage.width(), coverage.height(), coverage.cols(), coverage.rows(),
                         [](const Eigen::Vector2d&) { return 0.0; });
  for (size_t k = 0; k < grid.values.size(); ++k) grid.values[k] = coverage.counts()[k];
  return grid;
}

}  // namespace

double CoverageFraction(const ResidualsData& residuals, const ImageGeometry& g, int camera) {
  return CameraCoverage(residuals, g, camera).Fraction();
}

namespace {

// The relative orientation the uncertainty is propagated through; the
// identity for the master, method A, or a camera without one.
Rigid3d MasterFromCam(const ResultCamera& c) {
  const Rigid3d master_from_cam{c.r, c.t_mm};
  if (!master_from_cam.rotation.allFinite() || !master_from_cam.translation.allFinite())
    return Rigid3d();
  return master_from_cam;
}

}  // namespace

std::optional<ProjectionSigmaOverImage> ProjectionSigmaOverTheImage(
    const ResultCamera& c, const ParameterCovariance& covariance, double distance_mm) {
  const ImageGeometry& g = c.geometry;
  const Rigid3d master_from_cam = MasterFromCam(c);
  std::vector<double> sigmas;
  ProjectionSigmaOverImage out;
  for (int r = 0; r < kCoverageRows; ++r) {
    for (int col = 0; col < kCoverageCols; ++col) {
      Eigen::Vector2d pixel;
      CellCentre(g.width, g.height, kCoverageCols, kCoverageRows, col, r, &pixel.x(), &pixel.y());
      const std::optional<double> sigma =
          ProjectionSigmaPx(c.interior, g, master_from_cam, covariance, pixel, distance_mm);
      if (!sigma || !std::isfinite(*sigma)) continue;
      if (sigmas.empty() || *sigma > out.worst_px) {
        out.worst_px = *sigma;
        out.worst_pixel = pixel;
      }
      sigmas.push_back(*sigma);
    }
  }
  if (sigmas.empty()) return std::nullopt;
  out.median_px = Percentile(sigmas, 0.5);
  out.worst_part = PartOfImage(g.width, g.height, out.worst_pixel.x(), out.worst_pixel.y());
  return out;
}

std::vector<Verdict> MakeVerdicts(const CalibrationResult& result, const ResidualsData* residuals,
                                  const ReportOptions& options) {
  const ReportThresholds& t = options.thresholds;
  std::vector<Verdict> out;
  for (const ResultCamera& c : result.cameras) {
    Verdict v;
    v.subject = "camera " + std::to_string(c.index);
    v.camera = c.index;
    auto add = [&](bool ok, const std::string& text, const std::string& advice = {}) {
      v.pass = v.pass && ok;
      v.text += (v.text.empty() ? "" : "; ") + text + (ok ? "" : " ✗");
      if (!ok && !advice.empty()) v.advice.push_back(advice);
    };
    add(c.rms_xy_px <= t.max_rms_px,
        "RMS xy " + Fixed(c.rms_xy_px, 3) + " px (≤ " + SvgNumber(t.max_rms_px, 3) + ")",
        "its image points miss by more than the noise: see the report's residual field; where "
        "they grow towards the edges the lens model may not follow the lens (rigcal calibrate "
        "--compare-models)");
    if (c.extra.contains("check_points")) {
      const json& cp = c.extra["check_points"];
      const json& rms = cp.value("rms_mm", json::object());
      const double worst =
          std::max({JsonNumber(rms, "X", 0), JsonNumber(rms, "Y", 0), JsonNumber(rms, "Z", 0)});
      if (cp.value("count", 0) > 0) {
        add(worst <= t.max_check_rms_mm,
            "check points " + std::to_string(cp.value("count", 0)) + ", worst RMS " +
                Fixed(worst, 3) + " mm (≤ " + SvgNumber(t.max_check_rms_mm, 3) + ")",
            "its own intersections of the check points are weak: take epochs in which it sees "
            "them from further apart");
      }
    }
    if (residuals) {
      const CoverageGrid coverage = CameraCoverage(*residuals, c.geometry, c.index);
      const double cov = coverage.Fraction();
      const std::string empty = coverage.EmptiestParts();
      add(cov >= t.min_coverage,
          "coverage " + Fixed(100 * cov, 0) + " % of cells (≥ " +
              SvgNumber(100 * t.min_coverage, 1) + " %)",
          "take more epochs with markers in the " + (empty.empty() ? "parts" : empty) +
              " of its image, where it has none (the report's coverage figure shows them), "
              "then calibrate again");
    }
    const std::optional<ParameterCovariance> covariance =
        residuals && static_cast<size_t>(c.index) < residuals->covariance.size()
            ? residuals->covariance[static_cast<size_t>(c.index)]
            : std::nullopt;
    if (covariance) {
      if (const auto sigma =
              ProjectionSigmaOverTheImage(c, *covariance, options.uncertainty_distance_mm)) {
        v.projection = *sigma;
        const std::string at = SvgNumber(options.uncertainty_distance_mm / 1000.0, 3) + " m";
        add(sigma->median_px <= t.max_projection_sigma_px,
            "projection σ at " + at + " " + Fixed(sigma->median_px, 3) + " px (≤ " +
                SvgNumber(t.max_projection_sigma_px, 3) + "; median over the image, worst " +
                Fixed(sigma->worst_px, 3) + ")",
            "its calibration is uncertain (σ " + Fixed(sigma->median_px, 2) + " px at " + at +
                " over most of its image, " + Fixed(sigma->worst_px, 2) + " px in the " +
                PartOfImage(c.geometry.width, c.geometry.height, sigma->worst_pixel.x(),
                            sigma->worst_pixel.y()) +
                "): take more epochs, with markers in every part of its image, from nearer and "
                "farther and with the rig turned and tilted, then calibrate again");
      }
    }
    add(c.observations > 0, std::to_string(c.observations) + " image points",
        "it saw no marker that could be used: check its view and focus (rigcal decode on one of "
        "its images)");
    out.push_back(v);
  }
  Verdict rig;
  rig.subject = "rig";
  auto add = [&](bool ok, const std::string& text, const std::string& advice = {}) {
    rig.pass = rig.pass && ok;
    rig.text += (rig.text.empty() ? "" : "; ") + text + (ok ? "" : " ✗");
    if (!ok && !advice.empty()) rig.advice.push_back(advice);
  };
  const double s0 = result.adjustment.sigma0_px;
  add(s0 <= t.max_sigma0_px, "σ0 " + Fixed(s0, 4) + " px (≤ " + SvgNumber(t.max_sigma0_px, 3) + ")",
      "the image points miss by more than the noise: see the warnings and each camera's "
      "residuals (a lens model that does not fit, cameras that moved in the rig, blur)");
  double worst_rms = 0;
  for (const ResultCamera& c : result.cameras) worst_rms = std::max(worst_rms, c.rms_xy_px);
  add(worst_rms <= t.max_rms_px, "worst camera RMS xy " + Fixed(worst_rms, 3) + " px");
  if (result.check_points.count > 0) {
    const double worst = result.check_points.rms_mm.maxCoeff();
    add(worst <= t.max_check_rms_mm, "check points " + std::to_string(result.check_points.count) +
                                         ", RMS X/Y/Z " + Fixed(result.check_points.rms_mm(0), 3) +
                                         "/" + Fixed(result.check_points.rms_mm(1), 3) + "/" +
                                         Fixed(result.check_points.rms_mm(2), 3) + " mm (≤ " +
                                         SvgNumber(t.max_check_rms_mm, 3) + ")");
  }
  const std::string termination = result.adjustment.extra.value("termination", std::string());
  if (!termination.empty()) {
    add(termination == "CONVERGENCE", "solver " + termination,
        "the adjustment stopped short: take more epochs, or see the warnings for a camera the "
        "data leave undetermined");
  }
  bool all = true;
  std::string failing;
  for (const Verdict& v : out) {
    all = all && v.pass;
    if (!v.pass) failing += (failing.empty() ? "" : ", ") + v.subject;
  }
  add(all, all ? "every camera passes" : "a camera fails", "see " + failing);
  out.push_back(rig);
  return out;
}

std::string FormatVerdicts(const std::vector<Verdict>& verdicts) {
  std::string s;
  for (const Verdict& v : verdicts) {
    s += WrapText(std::string(v.pass ? "PASS " : "FAIL ") + v.subject + ": " + v.text, 5);
    for (const std::string& a : v.advice) s += WrapText("     - " + a, 7);
  }
  return s;
}

namespace {

// Residual vectors over the image, coloured by magnitude; rejected points
// as red crosses.
std::string ResidualFieldSvg(const ImageGeometry& g, const CameraObservations& obs, int index) {
  ImageFrame f(g, "camera " + std::to_string(index) + " residual vectors");
  Canvas& cv = f.canvas;
  const Plot& plot = f.plot;
  std::vector<double> mags;
  for (const auto* o : obs.used) mags.push_back(o->residual_px.norm());
  const double p95 = Percentile(mags, 0.95);
  const double top = std::max(Percentile(mags, 0.99), 1e-6);
  // An arrow of the 95th percentile is 4 % of the image width.
  const double image_per_px = std::isfinite(p95) && p95 > 0 ? 0.04 * g.width / p95 : 1.0;
  const double scale = image_per_px * plot.XScale();  // canvas units per px of residual
  constexpr int kClasses = 8;
  std::vector<ArrowPath> paths(kClasses, ArrowPath(3.0));
  for (const auto* o : obs.used) {
    const double m = o->residual_px.norm();
    const int k = std::clamp(static_cast<int>(m / top * kClasses), 0, kClasses - 1);
    paths[static_cast<size_t>(k)].Add(plot.X(o->pixel.x()), plot.Y(o->pixel.y()),
                                      o->residual_px.x() * scale, o->residual_px.y() * scale);
  }
  for (int k = 0; k < kClasses; ++k) {
    cv.Path(paths[static_cast<size_t>(k)].d(), Viridis((k + 0.5) / kClasses).Hex(), 0.8);
  }
  std::string crosses;
  for (const auto* o : obs.rejected) {
    const double x = plot.X(o->pixel.x()), y = plot.Y(o->pixel.y());
    crosses += "M" + SvgNumber(x - 3) + " " + SvgNumber(y - 3) + "l6 6m0 -6l-6 6";
  }
  cv.Path(crosses, "#d00000", 1.2);
  f.plot.Axes("col (px)", "row (px)");
  const Box& a = plot.area();
  ColourBar(&cv, {a.x + a.width + 12, a.y + 14, 10, a.height - 60}, 0.0, top, "|v| px");
  // The scale arrow: a round residual and its length.
  const double legend = RoundDown(std::isfinite(p95) ? p95 : 1.0);
  ArrowPath key(3.0);
  const double lx = a.x + a.width + 8, ly = a.y + a.height - 14;
  key.Add(lx, ly, std::min(legend * scale, 60.0), 0);
  cv.Path(key.d(), "#000", 1.2);
  cv.Text(lx, ly + 12, SvgNumber(std::min(legend * scale, 60.0) / scale, 4) + " px", 9.5);
  return cv.Finish();
}

std::string HistogramSvg(const CameraObservations& obs, int index, double* sigma_out) {
  std::vector<double> v;
  for (const auto* o : obs.used) {
    v.push_back(o->residual_px.x());
    v.push_back(o->residual_px.y());
  }
  double sq = 0;
  size_t n = 0;
  for (const double x : v) {
    if (std::isfinite(x)) {
      sq += x * x;
      ++n;
    }
  }
  const double sigma = n > 0 ? std::sqrt(sq / static_cast<double>(n)) : kNaN;
  *sigma_out = sigma;
  const double range = std::isfinite(sigma) && sigma > 0 ? 4.0 * sigma : 1.0;
  constexpr int kBins = 40;
  const Histogram h = MakeHistogram(v, -range, range, kBins);
  double peak = 1;
  for (const int c : h.counts) peak = std::max(peak, static_cast<double>(c));
  peak = std::max(peak, NormalBinCount(0, sigma, h.width, n)) * 1.08;
  Canvas cv(440, 260, "camera " + std::to_string(index) + " residual histogram");
  Plot plot(&cv, {60, 12, 360, 204}, -range, range, 0, peak);
  for (size_t b = 0; b < h.counts.size(); ++b) {
    const double x0 = h.lo + static_cast<double>(b) * h.width;
    const double y = plot.Y(h.counts[b]);
    cv.Rect(plot.X(x0), y, plot.X(x0 + h.width) - plot.X(x0), plot.Y(0) - y, "#8fb3d9", "#5a7fa8");
  }
  std::vector<std::pair<double, double>> curve;
  for (int i = 0; i <= 120; ++i) {
    const double x = -range + 2 * range * i / 120.0;
    curve.emplace_back(plot.X(x), plot.Y(NormalBinCount(x, sigma, h.width, n)));
  }
  cv.Polyline(curve, "#c00000", 1.5);
  plot.Axes("residual vx and vy (px)", "count");
  cv.Text(416, 28, "N(0, " + Sci(sigma, 3) + " px)", 10, "end", 0.0, "#c00000");
  return cv.Finish();
}

std::string CoverageSvg(const ImageGeometry& g, const CameraObservations& obs, int index,
                        double* fraction) {
  CoverageGrid coverage(g.width, g.height);
  for (const auto* o : obs.used) coverage.Add(o->pixel.x(), o->pixel.y());
  const Grid grid = AsGrid(coverage);
  double peak = 1;
  for (const double v : grid.values) peak = std::max(peak, v);
  ImageFrame f(g, "camera " + std::to_string(index) + " coverage");
  Canvas& cv = f.canvas;
  const Plot& plot = f.plot;
  int filled = 0;
  for (int r = 0; r < grid.rows; ++r) {
    for (int c = 0; c < grid.cols; ++c) {
      const double v = grid.at(c, r);
      const Box box = CellBox(plot, grid, c, r);
      const double x0 = box.x, x1 = box.x + box.width, y0 = box.y, y1 = box.y + box.height;
      const std::string tip = "cell " + std::to_string(c) + "," + std::to_string(r) + ": " +
                              SvgNumber(v, 0) + " points";
      if (v > 0) {
        ++filled;
        cv.Rect(x0, y0, x1 - x0, y1 - y0, Viridis(v / peak).Hex(), "#fff", tip);
        cv.Text((x0 + x1) / 2, (y0 + y1) / 2 + 3, SvgNumber(v, 0), 8, "middle", 0.0,
                v / peak > 0.6 ? "#000" : "#fff");
      } else {
        cv.Rect(x0, y0, x1 - x0, y1 - y0, "#fff", "#ddd", tip);
        cv.Path("M" + SvgNumber(x0 + 3) + " " + SvgNumber(y0 + 3) + "L" + SvgNumber(x1 - 3) + " " +
                    SvgNumber(y1 - 3) + "M" + SvgNumber(x1 - 3) + " " + SvgNumber(y0 + 3) + "L" +
                    SvgNumber(x0 + 3) + " " + SvgNumber(y1 - 3),
                "#d00000", 1.0);
      }
    }
  }
  *fraction = static_cast<double>(filled) / static_cast<double>(grid.values.size());
  f.plot.Axes("col (px)", "row (px)");
  const Box& a = plot.area();
  ColourBar(&cv, {a.x + a.width + 12, a.y + 14, 10, a.height - 20}, 0, peak, "points");
  return cv.Finish();
}

// Contour levels: round values inside (lo, hi), at most ~6.
std::vector<double> Levels(const Grid& grid) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const double v : grid.values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  std::vector<double> levels;
  for (const double t : NiceTicks(lo, hi, 6)) {
    if (t > lo && t < hi) levels.push_back(t);
  }
  return levels;
}

std::string DistortionSvg(const ResultCamera& c) {
  const ImageGeometry& g = c.geometry;
  const Grid mag = SampleGrid(g.width, g.height, 48, 27, [&](const Eigen::Vector2d& p) {
    return DistortionPx(c.interior, g, p).norm();
  });
  ImageFrame f(g, "camera " + std::to_string(c.index) + " distortion");
  Canvas& cv = f.canvas;
  const Plot& plot = f.plot;
  double peak = 0;
  for (const double v : mag.values) peak = std::max(peak, v);
  const Grid arrows_at =
      SampleGrid(g.width, g.height, 16, 9, [](const Eigen::Vector2d&) { return 0.0; });
  // The longest arrow spans a cell.
  const double cell = plot.XScale() * arrows_at.cell_width;
  const double scale = peak > 0 ? 0.95 * cell / peak : 0.0;
  ArrowPath arrows(3.0);
  for (int r = 0; r < arrows_at.rows; ++r) {
    for (int col = 0; col < arrows_at.cols; ++col) {
      const Eigen::Vector2d p = arrows_at.Centre(col, r);
      const Eigen::Vector2d d = DistortionPx(c.interior, g, p);
      arrows.Add(plot.X(p.x()), plot.Y(p.y()), d.x() * scale, d.y() * scale);
    }
  }
  cv.Path(arrows.d(), "#3b528b", 0.9);
  std::vector<Box> labels;
  for (const double level : Levels(mag)) {
    const auto segments = ContourSegments(mag, level);
    DrawSegments(&cv, plot, segments, "#c00000", 1.0);
    LabelContour(&cv, plot, segments, SvgNumber(level, 3) + " px", &labels);
  }
  f.plot.Axes("col (px)", "row (px)");
  const Box& a = plot.area();
  cv.Text(a.x + a.width + 6, a.y + 20, "max |Δ|", 9.5);
  cv.Text(a.x + a.width + 6, a.y + 33, SvgNumber(peak, 2) + " px", 9.5);
  return cv.Finish();
}

std::string UncertaintySvg(const ResultCamera& c, const ParameterCovariance& cov,
                           const ReportOptions& options, double* at_centre) {
  const ImageGeometry& g = c.geometry;
  const Rigid3d master_from_cam = MasterFromCam(c);
  const Grid sigma = SampleGrid(g.width, g.height, 40, 24, [&](const Eigen::Vector2d& p) {
    return ProjectionSigmaPx(c.interior, g, master_from_cam, cov, p,
                             options.uncertainty_distance_mm)
        .value_or(kNaN);
  });
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (const double v : sigma.values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!std::isfinite(lo)) lo = 0;
  ImageFrame f(g, "camera " + std::to_string(c.index) + " projection uncertainty");
  Canvas& cv = f.canvas;
  const Plot& plot = f.plot;
  for (int r = 0; r < sigma.rows; ++r) {
    for (int col = 0; col < sigma.cols; ++col) {
      const double v = sigma.at(col, r);
      const Box box = CellBox(plot, sigma, col, r);
      // A little overlap hides the seams between cells.
      cv.Rect(box.x, box.y, box.width + 0.4, box.height + 0.4,
              Viridis(hi > lo ? (v - lo) / (hi - lo) : 0.0).Hex());
    }
  }
  std::vector<Box> labels;
  for (const double level : Levels(sigma)) {
    const auto segments = ContourSegments(sigma, level);
    DrawSegments(&cv, plot, segments, "#fff", 0.9);
    LabelContour(&cv, plot, segments, SvgNumber(level, 4), &labels);
  }
  // The principal point and its σ.
  double pc = 0, pr = 0;
  PixelFromImagePlane(g, c.interior[kX0], c.interior[kY0], &pc, &pr);
  *at_centre = ProjectionSigmaPx(c.interior, g, master_from_cam, cov, {pc, pr},
                                 options.uncertainty_distance_mm)
                   .value_or(kNaN);
  cv.Circle(plot.X(pc), plot.Y(pr), 3, "#fff", "#000",
            "principal point: sigma " + Sci(*at_centre, 3) + " px");
  f.plot.Axes("col (px)", "row (px)");
  const Box& a = plot.area();
  ColourBar(&cv, {a.x + a.width + 12, a.y + 14, 10, a.height - 20}, lo, hi, "σ px");
  return cv.Finish();
}

struct ImageRms {
  int epoch = 0;
  double rms = 0;
  int count = 0;
};

std::vector<ImageRms> PerImageRms(const CameraObservations& obs) {
  std::map<int, std::pair<double, int>> acc;
  for (const auto* o : obs.used) {
    if (!o->residual_px.allFinite()) continue;
    auto& [sum, n] = acc[o->epoch];
    sum += o->residual_px.squaredNorm();
    ++n;
  }
  std::vector<ImageRms> out;
  for (const auto& [epoch, sn] : acc)
    out.push_back({epoch, std::sqrt(sn.first / sn.second), sn.second});
  return out;
}

std::string PerImageSvg(const std::vector<ImageRms>& rms, const ResidualsData& r, int index) {
  Canvas cv(440, 220, "camera " + std::to_string(index) + " RMS per image");
  double peak = 1e-9;
  for (const ImageRms& i : rms) peak = std::max(peak, i.rms);
  const double n = std::max<double>(static_cast<double>(rms.size()), 1);
  Plot plot(&cv, {60, 12, 360, 164}, 0, n, 0, peak * 1.1);
  const double w = 360 / n;
  for (size_t i = 0; i < rms.size(); ++i) {
    const double y = plot.Y(rms[i].rms);
    const auto& e = r.epochs[static_cast<size_t>(rms[i].epoch)];
    cv.Rect(plot.X(static_cast<double>(i)) + w * 0.1, y, w * 0.8, plot.Y(0) - y,
            CameraColour(index), "none",
            e.batch + "/" + e.id + ": RMS " + Sci(rms[i].rms, 3) + " px, " +
                std::to_string(rms[i].count) + " points");
  }
  plot.Axes("image (in capture order)", "RMS |v| (px)");
  return cv.Finish();
}

std::string ImageName(const ResidualsData& r, int epoch, int camera) {
  for (const ResidualShot& s : r.shots) {
    if (s.epoch == epoch && s.camera == camera && !s.image.empty()) return s.image;
  }
  const auto& e = r.epochs[static_cast<size_t>(epoch)];
  return (e.batch.empty() ? "" : e.batch + "/") + e.id + "/cam" + std::to_string(camera);
}

std::string WorstTable(const CameraObservations& obs, const ResidualsData& r, int camera,
                       int count) {
  std::vector<const ResidualObservation*> all = obs.used;
  all.insert(all.end(), obs.rejected.begin(), obs.rejected.end());
  std::sort(all.begin(), all.end(), [](const auto* a, const auto* b) {
    const double na = a->residual_px.allFinite() ? a->residual_px.norm() : 1e300;
    const double nb = b->residual_px.allFinite() ? b->residual_px.norm() : 1e300;
    return na > nb;
  });
  if (all.size() > static_cast<size_t>(count)) all.resize(static_cast<size_t>(count));
  std::string s =
      "<table class=\"num\"><thead><tr><th>image</th><th>code</th><th>col</th><th>row</th>"
      "<th>|v| px</th><th>vx px</th><th>vy px</th><th>weight</th></tr></thead><tbody>";
  for (const auto* o : all) {
    s += std::string("<tr") + (o->weight <= 0 ? " class=\"rejected\"" : "") + "><td>" +
         XmlEscape(ImageName(r, o->epoch, camera)) + "</td><td>" + XmlEscape(o->code) +
         "</td><td>" + Fixed(o->pixel.x(), 1) + "</td><td>" + Fixed(o->pixel.y(), 1) + "</td><td>" +
         Fixed(o->residual_px.norm(), 3) + "</td><td>" + Fixed(o->residual_px.x(), 3) +
         "</td><td>" + Fixed(o->residual_px.y(), 3) + "</td><td>" +
         (o->weight <= 0 ? std::string("rejected") : Fixed(o->weight, 2)) + "</td></tr>";
  }
  return s + "</tbody></table>\n";
}

std::string InteriorTable(const ResultCamera& c) {
  const auto names = InteriorParamNames(c.interior.model);
  const auto units = InteriorParamUnits(c.interior.model);
  std::string s =
      "<table class=\"num\"><thead><tr><th>parameter</th><th>value</th><th>σ</th><th>unit</th>"
      "</tr></thead><tbody>";
  for (int k = 0; k < c.interior.size(); ++k) {
    const auto uk = static_cast<size_t>(k);
    std::string unit = uk < units.size() ? std::string(units[uk]) : std::string();
    for (const auto& [ascii, pretty] : {std::pair<std::string, std::string>{"^-1", "⁻¹"},
                                        {"^-2", "⁻²"},
                                        {"^-4", "⁻⁴"},
                                        {"^-6", "⁻⁶"}}) {
      if (const size_t at = unit.find(ascii); at != std::string::npos)
        unit.replace(at, ascii.size(), pretty);
    }
    s += "<tr><td>" + std::string(names[uk]) + "</td><td>" + Sci(c.interior[k], 7) + "</td><td>" +
         Sci(c.interior_sigma[uk], 3) + "</td><td>" + unit + "</td></tr>";
  }
  if (!MeasuresImagePlane(c.interior.model)) {
    s += "<tr class=\"derived\"><td>lens model</td><td>" +
         std::string(LensModelName(c.interior.model)) + "</td><td></td><td></td></tr>";
    return s + "</tbody></table>\n";
  }
  const double s_mm = c.geometry.pixel_size_mm;
  double pc = 0, pr = 0;
  PixelFromImagePlane(c.geometry, c.interior[kX0], c.interior[kY0], &pc, &pr);
  s += "<tr class=\"derived\"><td>f / s</td><td>" + Fixed(c.interior[kF] / s_mm, 2) + "</td><td>" +
       Sci(c.interior_sigma[kF] / s_mm, 3) + "</td><td>px</td></tr>";
  s += "<tr class=\"derived\"><td>principal point</td><td>" + Fixed(pc, 2) + ", " + Fixed(pr, 2) +
       "</td><td></td><td>col, row px</td></tr>";
  return s + "</tbody></table>\n";
}

std::string CorrelationTable(const ResultCamera& c) {
  if (!c.extra.contains("interior_correlation") || !c.extra["interior_correlation"].is_array())
    return Note("no correlations in the result");
  const json& m = c.extra["interior_correlation"];
  const auto names = InteriorParamNames(c.interior.model);
  const int n = c.interior.size();
  struct Pair {
    int a, b;
    double v;
  };
  std::vector<Pair> pairs;
  for (int a = 0; a < n && static_cast<size_t>(a) < m.size(); ++a) {
    if (!m[static_cast<size_t>(a)].is_array()) continue;
    for (int b = a + 1; b < n && static_cast<size_t>(b) < m[static_cast<size_t>(a)].size(); ++b) {
      const json& v = m[static_cast<size_t>(a)][static_cast<size_t>(b)];
      if (v.is_number() && c.interior_sigma[static_cast<size_t>(a)] > 0 &&
          c.interior_sigma[static_cast<size_t>(b)] > 0)
        pairs.push_back({a, b, v.get<double>()});
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const Pair& x, const Pair& y) { return std::abs(x.v) > std::abs(y.v); });
  if (pairs.size() > 6) pairs.resize(6);
  std::string s = "<table class=\"num\"><thead><tr><th>pair</th><th>ρ</th></tr></thead><tbody>";
  for (const Pair& p : pairs) {
    s += std::string("<tr") + (std::abs(p.v) > 0.9 ? " class=\"warn\"" : "") + "><td>" +
         std::string(names[static_cast<size_t>(p.a)]) + " / " +
         std::string(names[static_cast<size_t>(p.b)]) + "</td><td>" + Fixed(p.v, 3) + "</td></tr>";
  }
  return s + "</tbody></table>\n";
}

// The corners of a camera's image as unit rays in its own frame.
std::vector<Eigen::Vector3d> CornerRays(const ResultCamera& c) {
  std::vector<Eigen::Vector3d> rays;
  const ImageGeometry& g = c.geometry;
  for (const auto& [col, row] : std::vector<std::pair<double, double>>{
           {0, 0}, {g.width - 1.0, 0}, {g.width - 1.0, g.height - 1.0}, {0, g.height - 1.0}}) {
    double x = 0, y = 0;
    ImagePlaneFromPixel(g, col, row, &x, &y);
    rays.push_back(RayFromMeasured(c.interior.data(), x, y));
  }
  return rays;
}

// Two orthographic views (top, side) of points, frusta and labels.
struct Scene3d {
  struct Frustum {
    Rigid3d frame_from_cam;
    double length = 1;
    std::string colour;
    std::string label;
    const ResultCamera* camera = nullptr;
  };
  struct Point {
    Eigen::Vector3d x;
    std::string colour;
    double r;
    std::string tip;
  };
  std::vector<Frustum> frusta;
  std::vector<Point> points;
};

// axes: indices into (x, y, z) for the view's horizontal and vertical axes,
// with signs.
std::string ViewSvg(const Scene3d& scene, int h, double hs, int v, double vs,
                    const std::string& label, const std::string& h_name,
                    const std::string& v_name) {
  std::vector<Eigen::Vector2d> all;
  auto proj = [&](const Eigen::Vector3d& x) { return Eigen::Vector2d(hs * x(h), vs * x(v)); };
  for (const auto& p : scene.points) all.push_back(proj(p.x));
  std::vector<std::vector<Eigen::Vector2d>> frusta;
  for (const auto& f : scene.frusta) {
    std::vector<Eigen::Vector2d> pts = {proj(f.frame_from_cam.translation)};
    for (const Eigen::Vector3d& r : CornerRays(*f.camera))
      pts.push_back(proj(f.frame_from_cam * (f.length * r)));
    for (const auto& p : pts) all.push_back(p);
    frusta.push_back(pts);
  }
  double x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  if (!all.empty()) {
    x_lo = x_hi = all[0].x();
    y_lo = y_hi = all[0].y();
    for (const auto& p : all) {
      x_lo = std::min(x_lo, p.x());
      x_hi = std::max(x_hi, p.x());
      y_lo = std::min(y_lo, p.y());
      y_hi = std::max(y_hi, p.y());
    }
  }
  const double pad = 0.06 * std::max({x_hi - x_lo, y_hi - y_lo, 1e-6});
  x_lo -= pad;
  x_hi += pad;
  y_lo -= pad;
  y_hi += pad;
  Canvas cv(440, 340, label);
  const Box area{64, 12, 360, 284};
  EqualAspect(area, &x_lo, &x_hi, &y_lo, &y_hi);
  Plot plot(&cv, area, x_lo, x_hi, y_lo, y_hi);
  for (const auto& p : scene.points) {
    const auto q = proj(p.x);
    cv.Circle(plot.X(q.x()), plot.Y(q.y()), p.r, p.colour, "none", p.tip);
  }
  for (size_t i = 0; i < frusta.size(); ++i) {
    const auto& pts = frusta[i];
    const auto& f = scene.frusta[i];
    std::string d;
    for (int k = 1; k <= 4; ++k) {
      d += "M" + SvgNumber(plot.X(pts[0].x())) + " " + SvgNumber(plot.Y(pts[0].y())) + "L" +
           SvgNumber(plot.X(pts[static_cast<size_t>(k)].x())) + " " +
           SvgNumber(plot.Y(pts[static_cast<size_t>(k)].y()));
    }
    d += "M" + SvgNumber(plot.X(pts[1].x())) + " " + SvgNumber(plot.Y(pts[1].y()));
    for (int k : {2, 3, 4, 1}) {
      d += "L" + SvgNumber(plot.X(pts[static_cast<size_t>(k)].x())) + " " +
           SvgNumber(plot.Y(pts[static_cast<size_t>(k)].y()));
    }
    cv.Path(d, f.colour, 1.1);
    if (!f.label.empty()) {
      const Eigen::Vector2d mid = (pts[1] + pts[2] + pts[3] + pts[4]) / 4.0;
      cv.Text(plot.X(mid.x()), plot.Y(mid.y()) + 4, f.label, 11, "middle", 0.0, f.colour);
    }
  }
  plot.Axes(h_name, v_name, true);
  return cv.Finish();
}

std::string RelativeTable(const CalibrationResult& result) {
  const bool rig = result.method == "rig";
  std::string s = "<table class=\"num\"><thead><tr><th>camera</th>";
  for (const char* n : {"Tx mm", "Ty mm", "Tz mm", "φ °", "ω °", "κ °"})
    s += "<th>" + std::string(n) + "</th>";
  s += "</tr></thead><tbody>";
  for (const ResultCamera& c : result.cameras) {
    Eigen::Matrix<double, 6, 1> e, sd = Eigen::Matrix<double, 6, 1>::Constant(kNaN);
    e.head<3>() = c.t_mm;
    e.tail<3>() = c.phi_omega_kappa_deg;
    if (rig && c.extra.contains("relative_sigma")) {
      const json& rs = c.extra["relative_sigma"];
      for (int k = 0; k < 3; ++k) {
        const json& t = rs["T_mm"][static_cast<size_t>(k)];
        const json& a = rs["phi_omega_kappa_deg"][static_cast<size_t>(k)];
        if (t.is_number()) sd(k) = t.get<double>();
        if (a.is_number()) sd(3 + k) = a.get<double>();
      }
    } else if (c.spread) {
      sd.head<3>() = c.spread->t_mm;
      sd.tail<3>() = c.spread->phi_omega_kappa_deg;
    }
    s += "<tr><td>" + std::to_string(c.index) + (c.index == result.master ? " (master)" : "") +
         "</td>";
    for (int k = 0; k < 6; ++k) {
      s += "<td>" + Fixed(e(k), k < 3 ? 3 : 4) + " ± " + Sci(sd(k), 2) + "</td>";
    }
    s += "</tr>";
  }
  return s + "</tbody></table>\n<p class=\"note\">" +
         (rig ? "± σ from the adjustment's covariance (method B)."
              : "± spread over epochs of the per-epoch relative orientations (method A).") +
         "</p>\n";
}

// Paper's Fig. 5: each relative element per batch and camera, as the
// deviation from that camera's mean over batches (method B), for B and A.
std::string BatchStabilitySvg(const CalibrationResult& result) {
  const json& b = result.extra["batches"];
  const auto names = b.value("names", std::vector<std::string>());
  static constexpr const char* kElements[] = {"Tx (mm)", "Ty (mm)", "Tz (mm)",
                                              "φ (°)",   "ω (°)",   "κ (°)"};
  // values[method][camera][batch][element]
  std::map<std::string, std::map<int, std::map<size_t, Eigen::Matrix<double, 6, 1>>>> values;
  for (const char* method : {"rig", "single"}) {
    if (!b.contains(method)) continue;
    const json& per = b[method].value("per_batch", json::array());
    for (size_t bi = 0; bi < per.size(); ++bi) {
      for (const json& cam : per[bi].value("cameras", json::array())) {
        const int index = cam.value("index", -1);
        if (index < 0 || index == result.master) continue;
        Eigen::Matrix<double, 6, 1> e;
        for (int k = 0; k < 3; ++k) {
          const json& t = cam["T_mm"][static_cast<size_t>(k)];
          const json& a = cam["phi_omega_kappa_deg"][static_cast<size_t>(k)];
          e(k) = t.is_number() ? t.get<double>() : kNaN;
          e(3 + k) = a.is_number() ? a.get<double>() : kNaN;
        }
        values[method][index][bi] = e;
      }
    }
  }
  // Reference: the camera's mean over batches in method B (else A).
  std::map<int, Eigen::Matrix<double, 6, 1>> mean;
  for (const char* method : {"single", "rig"}) {
    for (const auto& [cam, per_batch] : values[method]) {
      Eigen::Matrix<double, 6, 1> m = Eigen::Matrix<double, 6, 1>::Zero();
      for (const auto& [bi, e] : per_batch) m += e;
      mean[cam] = m / static_cast<double>(std::max<size_t>(per_batch.size(), 1));
    }
  }
  Canvas cv(900, 560, "batch stability of the relative orientations");
  for (int k = 0; k < 6; ++k) {
    double lo = 0, hi = 0;
    for (const auto& [method, cams] : values) {
      for (const auto& [cam, per_batch] : cams) {
        for (const auto& [bi, e] : per_batch) {
          double d = e(k) - mean[cam](k);
          if (k >= 3) d = std::remainder(d, 360.0);
          if (std::isfinite(d)) {
            lo = std::min(lo, d);
            hi = std::max(hi, d);
          }
        }
      }
    }
    const double pad = std::max(0.08 * (hi - lo), 1e-6);
    const Box area{62.0 + (k % 3) * 290.0, 22.0 + (k / 3) * 262.0, 210, 196};
    Plot plot(&cv, area, -0.5, std::max<double>(static_cast<double>(names.size()), 1) - 0.5,
              lo - pad, hi + pad);
    cv.Text(area.x + area.width / 2, area.y - 6, std::string("Δ") + kElements[k], 11, "middle");
    for (const auto& [method, cams] : values) {
      const bool rig = method == "rig";
      for (const auto& [cam, per_batch] : cams) {
        std::vector<std::pair<double, double>> line;
        for (const auto& [bi, e] : per_batch) {
          double d = e(k) - mean[cam](k);
          if (k >= 3) d = std::remainder(d, 360.0);
          if (!std::isfinite(d)) continue;
          const double x = plot.X(static_cast<double>(bi)) + (rig ? -3.0 : 3.0);
          line.emplace_back(x, plot.Y(d));
        }
        cv.Polyline(line, CameraColour(cam), rig ? 1.4 : 1.0, rig ? "" : "4 3");
        for (const auto& [x, y] : line) {
          if (rig) {
            cv.Circle(x, y, 2.6, CameraColour(cam));
          } else {
            cv.Rect(x - 2.4, y - 2.4, 4.8, 4.8, "#fff", CameraColour(cam));
          }
        }
      }
    }
    plot.Axes(k / 3 == 1 ? "batch" : "", "", true);
    for (size_t bi = 0; bi < names.size() && names.size() <= 12; ++bi) {
      cv.Text(plot.X(static_cast<double>(bi)), area.y + area.height + 26, names[bi], 9, "middle");
    }
  }
  return cv.Finish();
}

std::string BatchLegend(const CalibrationResult& result) {
  std::string s = "<p class=\"legend\">";
  for (const ResultCamera& c : result.cameras) {
    if (c.index == result.master) continue;
    s += "<span style=\"color:" + std::string(CameraColour(c.index)) + "\">■ camera " +
         std::to_string(c.index) + "</span> ";
  }
  return s +
         "— ● solid: method B (rig), □ dashed: method A (single cameras); each element as the "
         "deviation from the camera's mean over batches.</p>\n";
}

std::string SpreadTable(const CalibrationResult& result) {
  const json& b = result.extra["batches"];
  std::string s =
      "<table class=\"num\"><thead><tr><th>camera</th><th>method</th><th>sd Tx mm</th><th>sd Ty "
      "mm</th><th>sd Tz mm</th><th>sd φ °</th><th>sd ω °</th><th>sd κ °</th></tr></thead><tbody>";
  for (const ResultCamera& c : result.cameras) {
    if (c.index == result.master) continue;
    for (const char* method : {"rig", "single"}) {
      if (!b.contains(method)) continue;
      for (const json& sp : b[method].value("spread", json::array())) {
        if (sp.value("index", -1) != c.index) continue;
        s += "<tr><td>" + std::to_string(c.index) + "</td><td>" +
             (std::string(method) == "rig" ? "B" : "A") + "</td>";
        for (const char* key : {"T_mm", "phi_omega_kappa_deg"}) {
          for (int k = 0; k < 3; ++k) {
            const json& v = sp[key][static_cast<size_t>(k)];
            s += "<td>" + (v.is_number() ? Sci(v.get<double>(), 3) : std::string("-")) + "</td>";
          }
        }
        s += "</tr>";
      }
    }
  }
  return s + "</tbody></table>\n";
}

std::string CheckPointSection(const CalibrationResult& result, const ResidualsData* residuals) {
  std::string s = "<h3>Check points</h3>\n";
  const json& cp = result.check_points.extra;
  const json points = cp.value("points", json::array());
  if (result.check_points.count == 0 && points.empty()) {
    return s + Note("No check points were withheld (rigcal calibrate --check-points K).");
  }
  s += "<p>" + std::to_string(result.check_points.count) + " intersections, RMS X " +
       Fixed(result.check_points.rms_mm(0), 3) + " Y " + Fixed(result.check_points.rms_mm(1), 3) +
       " Z " + Fixed(result.check_points.rms_mm(2), 3) + " mm (mode " +
       XmlEscape(cp.value("mode", std::string("all"))) + ").</p>\n";
  // The field with the check points coloured by their error.
  std::map<std::string, Eigen::Vector3d> diff;
  for (const json& p : points) {
    if (!p.is_object() || !p.contains("code") || !p.contains("diff_mm") ||
        !p["diff_mm"].is_array() || p["diff_mm"].size() != 3)
      continue;
    Eigen::Vector3d d;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const json& v = p["diff_mm"][static_cast<size_t>(k)];
      ok = ok && v.is_number();
      d(k) = ok ? v.get<double>() : kNaN;
    }
    if (ok) diff[p["code"].get<std::string>()] = d;
  }
  if (residuals) {
    double peak = 1e-9;
    for (const auto& [code, d] : diff) peak = std::max(peak, d.norm());
    const std::set<std::string> checks(residuals->check_codes.begin(),
                                       residuals->check_codes.end());
    Scene3d scene;
    for (const auto& [code, x] : residuals->control_points) {
      const auto it = diff.find(code);
      if (it != diff.end()) {
        scene.points.push_back({x, Viridis(it->second.norm() / peak).Hex(), 5.0,
                                code + ": |d| " + Fixed(it->second.norm(), 3) + " mm"});
      } else if (checks.count(code)) {
        scene.points.push_back({x, "#d00000", 4.0, code + " (check point)"});
      } else {
        scene.points.push_back({x, "#c8c8c8", 1.6, code});
      }
    }
    s += Figure("check-points-top",
                "Check points on the field (view along Z), coloured by the "
                "length of intersected − surveyed (yellow = " +
                    Fixed(peak, 3) + " mm); grey: control points.",
                ViewSvg(scene, 0, 1, 1, 1, "check points on the field", "X (mm)", "Y (mm)"));
  }
  if (points.empty()) {
    return s + Note("result.json carries no per-point check point list; codes: " +
                    cp.value("codes", json::array()).dump());
  }
  s += "<table class=\"num\"><thead><tr><th>code</th><th>surveyed X, Y, Z mm</th><th>dX mm</th>"
       "<th>dY mm</th><th>dZ mm</th><th>|d| mm</th><th>rays</th><th>rejected</th></tr></thead>"
       "<tbody>";
  for (const json& p : points) {
    if (!p.is_object()) continue;
    const std::string code = p.value("code", std::string("?"));
    std::string surveyed = "-";
    if (p.contains("surveyed_mm") && p["surveyed_mm"].is_array() && p["surveyed_mm"].size() == 3) {
      surveyed.clear();
      for (int k = 0; k < 3; ++k) {
        const json& v = p["surveyed_mm"][static_cast<size_t>(k)];
        surveyed += (k ? ", " : "") + (v.is_number() ? Fixed(v.get<double>(), 1) : "-");
      }
    }
    s += "<tr><td>" + XmlEscape(code) + "</td><td>" + surveyed + "</td>";
    const auto it = diff.find(code);
    if (it != diff.end()) {
      for (int k = 0; k < 3; ++k) s += "<td>" + Fixed(it->second(k), 3) + "</td>";
      s += "<td>" + Fixed(it->second.norm(), 3) + "</td>";
    } else {
      s +=
          "<td colspan=\"4\">not intersected" +
          (p.contains("why") && p["why"].is_string() ? ": " + XmlEscape(p["why"].get<std::string>())
                                                     : std::string()) +
          "</td>";
    }
    const json rays = p.value("rays", json());
    const std::string ray_count = rays.is_number_integer() ? std::to_string(rays.get<int>())
                                  : rays.is_array()        ? std::to_string(rays.size())
                                                           : std::string("-");
    s += "<td>" + ray_count + "</td><td>" +
         std::to_string(p.contains("rejected") && p["rejected"].is_array() ? p["rejected"].size()
                                                                           : 0) +
         "</td></tr>";
  }
  return s + "</tbody></table>\n";
}

std::string RigSection(const CalibrationResult& result, const ResidualsData* residuals) {
  std::string s = "<section id=\"rig\"><h2>Rig</h2>\n";
  // The rig alone in the master's frame: x right, y up, z backwards.
  double extent = 0;
  for (const ResultCamera& c : result.cameras) {
    if (c.t_mm.allFinite()) extent = std::max(extent, c.t_mm.norm());
  }
  const double length = extent > 0 ? 0.45 * extent : 50.0;
  Scene3d rig;
  for (const ResultCamera& c : result.cameras) {
    if (!c.r.allFinite() || !c.t_mm.allFinite()) continue;
    rig.frusta.push_back(
        {Rigid3d{c.r, c.t_mm}, length, CameraColour(c.index), std::to_string(c.index), &c});
  }
  s += "<div class=\"row\">";
  s += Figure("rig-top", "The rig seen from above (master frame: x right, −z forward).",
              ViewSvg(rig, 0, 1, 2, -1, "rig, top view", "x (mm)", "−z (mm)"));
  s += Figure("rig-side", "The rig from the side (master frame: x right, y up).",
              ViewSvg(rig, 0, 1, 1, 1, "rig, side view", "x (mm)", "y (mm)"));
  s += "</div>\n";
  if (residuals) {
    // The scene: the field's points (or the board's) and every station.
    Scene3d scene;
    for (const auto& [code, x] : residuals->control_points)
      scene.points.push_back({x, "#9a9a9a", 1.5, code});
    const ResultCamera* master = nullptr;
    for (const ResultCamera& c : result.cameras) {
      if (c.index == result.master) master = &c;
    }
    double field_extent = 0;
    if (!residuals->control_points.empty()) {
      Eigen::Vector3d lo = residuals->control_points[0].second, hi = lo;
      for (const auto& [code, x] : residuals->control_points) {
        lo = lo.cwiseMin(x);
        hi = hi.cwiseMax(x);
      }
      field_extent = (hi - lo).norm();
    }
    for (const ResidualShot& shot : residuals->shots) {
      if (shot.camera < 0 || static_cast<size_t>(shot.camera) >= result.cameras.size()) continue;
      const ResultCamera& c = result.cameras[static_cast<size_t>(shot.camera)];
      if (residuals->planar_target || shot.camera == result.master) {
        scene.points.push_back({shot.world_from_cam.translation, CameraColour(shot.camera), 2.5,
                                ImageName(*residuals, shot.epoch, shot.camera)});
      }
      // The whole rig at the first epoch that has the master.
      if (master && shot.epoch == residuals->shots.front().epoch && !residuals->planar_target)
        scene.frusta.push_back({shot.world_from_cam, std::max(0.06 * field_extent, length),
                                CameraColour(c.index), "", &c});
    }
    if (residuals->planar_target) {
      for (const ResidualShot& shot : residuals->shots) {
        if (shot.epoch != residuals->shots.front().epoch) continue;
        const ResultCamera& c = result.cameras[static_cast<size_t>(shot.camera)];
        scene.frusta.push_back({shot.world_from_cam, std::max(0.15 * field_extent, 1.0),
                                CameraColour(c.index), std::to_string(c.index), &c});
      }
    }
    const std::string what = residuals->planar_target
                                 ? "the board (grey, board frame) and every camera's position "
                                   "relative to it in each epoch (dots); frusta: the first epoch"
                                 : "the field's points (grey) and the master's station in every "
                                   "epoch (dots); frusta: the rig at its first epoch";
    s += "<div class=\"row\">";
    s += Figure("scene-top", "Top view (along Z) of " + what + ".",
                ViewSvg(scene, 0, 1, 1, 1, "stations and target, top view", "X (mm)", "Y (mm)"));
    s += Figure("scene-side", "Side view (along Y).",
                ViewSvg(scene, 0, 1, 2, 1, "stations and target, side view", "X (mm)", "Z (mm)"));
    s += "</div>\n";
  } else {
    s += Note("No residuals sidecar: stations and field are not shown.");
  }
  s += "<h3>Relative orientations (camera in the master's image space)</h3>\n" +
       RelativeTable(result);
  s += "<h3>Batch stability (paper's Fig. 5)</h3>\n";
  if (result.extra.contains("batches") && result.extra["batches"].is_object()) {
    s += Figure("batch-stability", "Relative orientation elements per batch.",
                BatchStabilitySvg(result));
    s += BatchLegend(result) + SpreadTable(result);
  } else {
    s += Note("One batch only (or --no-batches): no per-batch analysis.");
  }
  s += CheckPointSection(result, residuals);
  return s + "</section>\n";
}

std::string CameraSection(const CalibrationResult& result, const ResultCamera& c,
                          const ResidualsData* residuals, const CameraObservations* obs,
                          const ReportOptions& options) {
  const std::string id = "cam" + std::to_string(c.index);
  std::string s = "<section class=\"camera\" id=\"" + id + "\"><h2>Camera " +
                  std::to_string(c.index) + (c.index == result.master ? " (master)" : "") +
                  "</h2>\n";
  s += "<p>" + std::to_string(c.geometry.width) + " × " + std::to_string(c.geometry.height) +
       " px, pixel " + Sci(c.geometry.pixel_size_mm * 1000, 4) + " µm; " +
       std::to_string(c.observations) + " image points; RMS x " + Fixed(c.rms_x_px, 3) + ", y " +
       Fixed(c.rms_y_px, 3) + ", xy " + Fixed(c.rms_xy_px, 3) + " px";
  if (c.extra.contains("sigma_px") && c.extra["sigma_px"].is_number())
    s += "; variance component σ " + Fixed(c.extra["sigma_px"].get<double>(), 4) + " px";
  if (c.extra.contains("rejected") && c.extra["rejected"].is_number())
    s += "; " + std::to_string(c.extra["rejected"].get<int>()) + " rejected";
  s += ".</p>\n<div class=\"row\">";
  if (residuals && obs) {
    s += Figure(id + "-residuals",
                "Residual vectors (projected − measured) at the measured points, scaled as the "
                "key arrow shows, coloured by length; red ×: rejected.",
                ResidualFieldSvg(c.geometry, *obs, c.index));
    double sigma = kNaN;
    const std::string hist = HistogramSvg(*obs, c.index, &sigma);
    s += Figure(id + "-histogram",
                "Residual components vx, vy with the normal curve of their RMS (σ " +
                    Sci(sigma, 3) + " px).",
                hist);
    double fraction = 0;
    const std::string cov = CoverageSvg(c.geometry, *obs, c.index, &fraction);
    s += Figure(id + "-coverage",
                "Image points per cell (" + std::to_string(kCoverageCols) + " × " +
                    std::to_string(kCoverageRows) + "); red ×: empty cells. Coverage " +
                    Fixed(100 * fraction, 0) + " %.",
                cov);
  }
  s += Figure(id + "-distortion",
              "Distortion Δ (docs/camera-model.md) at the measured point: arrows (longest = one "
              "cell) and contours of |Δ| in px.",
              DistortionSvg(c));
  const std::optional<ParameterCovariance> cov =
      residuals && static_cast<size_t>(c.index) < residuals->covariance.size()
          ? residuals->covariance[static_cast<size_t>(c.index)]
          : std::nullopt;
  if (cov) {
    double centre = kNaN;
    const std::string map = UncertaintySvg(c, *cov, options, &centre);
    s += Figure(id + "-uncertainty",
                "Projection uncertainty: σ (px, worst direction) of the image of a point " +
                    SvgNumber(options.uncertainty_distance_mm / 1000.0, 3) +
                    " m away, fixed in the rig frame, propagated from the covariance of the "
                    "interior" +
                    std::string(result.method == "rig" && c.index != result.master
                                    ? " and relative orientation"
                                    : "") +
                    "; ○ principal point (σ " + Sci(centre, 3) + " px).",
                map);
  } else {
    s += Note("No covariance for this camera: no projection-uncertainty map.");
  }
  if (residuals && obs) {
    s += Figure(id + "-per-image", "RMS of |v| per image.",
                PerImageSvg(PerImageRms(*obs), *residuals, c.index));
  }
  s += "</div>\n<div class=\"row tables\"><div><h3>Interior orientation</h3>" + InteriorTable(c) +
       "</div><div><h3>Strongest correlations</h3>" + CorrelationTable(c) + "</div></div>\n";
  if (residuals && obs) {
    s += "<h3>The " + std::to_string(options.worst_observations) + " worst observations</h3>\n" +
         WorstTable(*obs, *residuals, c.index, options.worst_observations);
  }
  return s + "</section>\n";
}

constexpr const char* kStyle = R"(
body{font-family:sans-serif;margin:1.2em auto;max-width:1400px;color:#222;padding:0 1em}
h1{font-size:1.5em;margin-bottom:.2em}h2{border-bottom:2px solid #345;margin-top:1.6em}
h3{font-size:1.05em;margin:1em 0 .4em}
.row{display:flex;flex-wrap:wrap;gap:12px}.tables>div{flex:1;min-width:320px}
figure{margin:0;border:1px solid #ddd;padding:6px;background:#fff;break-inside:avoid}
figure svg{display:block;max-width:100%;height:auto}
figcaption{font-size:.82em;color:#444;max-width:440px;margin-top:4px}
#batch-stability figcaption{max-width:none}
table{border-collapse:collapse;font-size:.85em;margin:.3em 0}
td,th{border:1px solid #ccc;padding:2px 6px}th{background:#eef2f6}
table.num td{text-align:right;font-variant-numeric:tabular-nums}
table.num td:first-child{text-align:left}
tr.rejected td{color:#a00}tr.warn td{background:#fff3d6}
.verdict td:first-child{font-weight:bold;text-align:center;width:4em}
.pass td:first-child{background:#d9f2d9;color:#145214}.fail td:first-child{background:#f8d7d7;color:#8a1010}
.note{color:#666;font-size:.9em}.legend{font-size:.9em}
nav a{margin-right:.8em}
@media print{body{max-width:none;margin:0}nav{display:none}section{break-before:page}
figure{border:none}h2{break-after:avoid}}
)";

}  // namespace

std::string MakeReportHtml(const CalibrationResult& result, const ResidualsData* residuals,
                           const ReportOptions& options) {
  const std::string title =
      options.title.empty() ? std::string("rigcal calibration report") : options.title;
  std::string s =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
      "<title>" +
      XmlEscape(title) + "</title><style>" + kStyle + "</style></head><body>\n";
  s += "<h1>" + XmlEscape(title) + "</h1>\n<p>";
  if (!options.source.empty()) s += "<code>" + XmlEscape(options.source) + "</code>: ";
  s +=
      result.method == "rig" ? "method B (rig, implicit constraints)" : "method A (single cameras)";
  s += ", " + std::to_string(result.cameras.size()) + " cameras, master " +
       std::to_string(result.master);
  if (residuals) {
    std::set<std::string> batches;
    for (const auto& e : residuals->epochs) batches.insert(e.batch);
    s += ", " + std::to_string(residuals->epochs.size()) + " epochs in " +
         std::to_string(batches.size()) + " batch(es), " +
         (residuals->planar_target ? "planar board" : "surveyed field");
  }
  const ResultAdjustment& a = result.adjustment;
  s += ". n = " + std::to_string(a.observations) + ", h = " + std::to_string(a.unknowns) +
       ", T = " + std::to_string(a.dof) + ", σ0 = " + Fixed(a.sigma0_px, 4) + " px, " +
       std::to_string(a.iterations) + " iterations, " + std::to_string(a.rejected) + " rejected";
  const std::string termination = a.extra.value("termination", std::string());
  if (!termination.empty()) s += ", solver: " + XmlEscape(termination);
  if (const auto held = a.extra.find("held_out"); held != a.extra.end()) {
    const double rms = report_html::Number(*held, "rms_px");
    const double epochs = report_html::Number(*held, "epochs");
    const double images = report_html::Number(*held, "images");
    s += "; held out of the solve: " + Fixed(epochs, 0) + " epochs, " + Fixed(images, 0) +
         " images resected with the calibrated interiors, RMS " + Fixed(rms, 4) + " px";
  }
  s += ".</p>\n<nav><a href=\"#summary\">summary</a>";
  for (const ResultCamera& c : result.cameras)
    s += "<a href=\"#cam" + std::to_string(c.index) + "\">camera " + std::to_string(c.index) +
         "</a>";
  s += "<a href=\"#rig\">rig</a>";
  if (result.extra.contains("model_comparison")) s += "<a href=\"#lens-models\">lens models</a>";
  if (result.extra.contains("field")) s += "<a href=\"#field\">field</a>";
  s += "</nav>\n";

  s += "<section id=\"summary\"><h2>Summary</h2><table class=\"verdict\"><tbody>";
  for (const Verdict& v : MakeVerdicts(result, residuals, options)) {
    s += std::string("<tr class=\"") + (v.pass ? "pass" : "fail") + "\"><td>" +
         (v.pass ? "PASS" : "FAIL") + "</td><td>" + XmlEscape(v.subject) + "</td><td>" +
         XmlEscape(v.text);
    for (const std::string& line : v.advice)
      s += "<br><span class=\"note\">" + XmlEscape(line) + "</span>";
    s += "</td></tr>";
  }
  const ReportThresholds& t = options.thresholds;
  s += "</tbody></table><p class=\"note\">Thresholds (rigcal report --max-sigma0-px " +
       SvgNumber(t.max_sigma0_px, 4) + " --max-rms-px " + SvgNumber(t.max_rms_px, 4) +
       " --max-check-rms-mm " + SvgNumber(t.max_check_rms_mm, 4) + " --min-coverage " +
       SvgNumber(t.min_coverage, 3) + "). Coverage: share of the " + std::to_string(kCoverageCols) +
       " × " + std::to_string(kCoverageRows) +
       " cells of the image holding an image point used in the adjustment.</p>";
  if (!residuals && !options.stale_sidecar.empty()) {
    s += Note(options.stale_sidecar +
              " was written with another result (its n, h or sigma0 differ): the "
              "per-observation figures are left out.");
  } else if (!residuals) {
    s += Note(
        "No residuals sidecar beside the result: the per-observation figures are missing "
        "(rigcal calibrate writes it).");
  }
  const json warnings = a.extra.value("warnings", json::array());
  if (warnings.is_array() && !warnings.empty()) {
    s += "<details><summary>" + std::to_string(warnings.size()) +
         " warning(s) of the calibration</summary><ul>";
    for (const json& w : warnings) {
      if (w.is_string()) s += "<li>" + XmlEscape(w.get<std::string>()) + "</li>";
    }
    s += "</ul></details>";
  }
  s += "</section>\n";

  std::vector<CameraObservations> obs;
  if (residuals) obs = SplitByCamera(*residuals, result.cameras.size());
  for (const ResultCamera& c : result.cameras) {
    const CameraObservations* o = residuals && static_cast<size_t>(c.index) < obs.size()
                                      ? &obs[static_cast<size_t>(c.index)]
                                      : nullptr;
    s += CameraSection(result, c, residuals, o, options);
  }
  s += RigSection(result, residuals);
  if (const auto comparison = result.extra.find("model_comparison");
      comparison != result.extra.end()) {
    s += LensModelSection(*comparison);
  }
  if (const auto field = result.extra.find("field"); field != result.extra.end())
    s += FieldSection(*field);
  s += "<p class=\"note\">" + std::string(kReportMark) +
       ". Units and frames: docs/camera-model.md "
       "(pixel col right, row down; image space y up, z towards the viewer).</p>\n";
  return s + "</body></html>\n";
}

Status CheckReportPath(const std::filesystem::path& out) {
  return RefuseToReplaceForeign(out, kReportMark, "a rigcal report");
}

Status WriteReport(const std::filesystem::path& result_path, const std::filesystem::path& out,
                   const ReportOptions& options) {
  const auto result = ReadCalibrationResult(result_path);
  if (!result.ok()) return result.failure();
  std::optional<ResidualsData> residuals;
  ReportOptions o = options;
  if (o.source.empty()) o.source = result_path.filename().string();
  const std::filesystem::path sidecar = ResidualsPathFor(result_path);
  std::error_code ec;
  if (std::filesystem::exists(sidecar, ec)) {
    auto r = ReadResiduals(sidecar);
    if (!r.ok()) return r.failure();
    if (BelongsTo(*r, *result)) {
      residuals = std::move(*r);
    } else {
      o.stale_sidecar = sidecar.filename().string();
    }
  }
  if (const Status s = CheckReportPath(out); !s.ok()) return s;
  return WriteFileAtomically(out, MakeReportHtml(*result, residuals ? &*residuals : nullptr, o));
}

}  // namespace rigcal
