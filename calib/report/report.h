// SPDX-License-Identifier: Apache-2.0
#pragma once
// The calibration report (docs/formats.md, "Calibration report"): one
// self-contained HTML page with inline SVG figures and no reference to
// anything outside it (no script, no font, no image file, no network), that
// prints. Built from result.json and, where present, its residuals sidecar
// (residuals.h); without the sidecar the figures that need it say so.
//
// The page: a summary verdict per camera and for the rig against
// thresholds; per camera the residual vector field, the residual histogram
// with its normal curve, the coverage map, the distortion field, the
// projection-uncertainty map, per-image RMS, the worst observations, the
// interior parameters with σ and the strongest correlations; for the rig a
// top and a side view, the relative orientations with σ, the batch
// stability (paper's Fig. 5) and the check points.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/quality/coverage.h"
#include "calib/report/residuals.h"
#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

// A verdict passes when every figure is within its threshold.
struct ReportThresholds {
  double max_sigma0_px = 0.5;  // σ0 of the adjustment
  double max_rms_px = 0.5;     // a camera's back-projection RMS xy
  // Largest of the check points' RMS X, Y, Z: of the rig's intersections,
  // and of each camera's own (a weaker geometry, as the paper's tables show).
  double max_check_rms_mm = 2.0;
  // Share of the coverage grid's cells with an image point (calib/quality/coverage.h).
  double min_coverage = kEnoughCoverage;
  // Precision: the median over the coverage grid's cell centres of the
  // projection uncertainty (σ px, worst direction; figures.h,
  // ProjectionSigmaPx) of a point at the options' uncertainty_distance_mm.
  // Judged where the sidecar carries the camera's covariance. The median,
  // not the worst: the corners of a wide lens stay less certain than its
  // middle in every calibration, and the coverage criterion asks for points
  // there.
  double max_projection_sigma_px = kEnoughProjectionSigmaPx;
};

struct ReportOptions {
  ReportThresholds thresholds;
  double uncertainty_distance_mm = kUncertaintyDistanceMm;  // where the projection σ is stated
  int worst_observations = 20;
  std::string title;          // default: "rigcal calibration report"
  std::string source;         // shown on the page: where the result came from
  std::string stale_sidecar;  // set by WriteReport: a sidecar of another result
};

// The projection σ (px, worst direction) over the coverage grid's cell
// centres of a point `distance_mm` away: its median, its largest, the pixel
// of the largest and the part of the image that holds it (PartOfImage).
struct ProjectionSigmaOverImage {
  double median_px = 0;
  double worst_px = 0;
  Eigen::Vector2d worst_pixel = Eigen::Vector2d::Zero();
  std::string worst_part;
};

// One verdict line.
struct Verdict {
  std::string subject;  // "camera 3", "rig"
  int camera = -1;      // the camera's index; -1 for the rig
  // A camera's precision figure where its covariance was there to judge it.
  std::optional<ProjectionSigmaOverImage> projection;
  bool pass = true;
  std::string text;  // "σ0 0.101 px ≤ 0.5; ..."
  // For a FAIL: what to do about each criterion it fails, one sentence each.
  std::vector<std::string> advice;
};

// The verdicts as lines for a terminal: "PASS camera 0: ...", then for each
// FAIL its advice, indented.
std::string FormatVerdicts(const std::vector<Verdict>& verdicts);
std::vector<Verdict> MakeVerdicts(const CalibrationResult& result, const ResidualsData* residuals,
                                  const ReportOptions& options);

// ProjectionSigmaOverTheImage below.
std::optional<ProjectionSigmaOverImage> ProjectionSigmaOverTheImage(
    const ResultCamera& camera, const ParameterCovariance& covariance, double distance_mm);

// Share of coverage cells holding an observation used in the adjustment.
double CoverageFraction(const ResidualsData& residuals, const ImageGeometry& g, int camera);

std::string MakeReportHtml(const CalibrationResult& result, const ResidualsData* residuals,
                           const ReportOptions& options);

// The note every report ends with; what marks a file as one (an existing
// --out that lacks it is not replaced).
inline constexpr std::string_view kReportMark = "Written by rigcal report";

// Whether a report may be written at `out`: nothing there, or a report.
Status CheckReportPath(const std::filesystem::path& out);

// Reads result.json and its sidecar (when there and written with this
// result; otherwise the page says so) and writes the page atomically. The
// error names the file.
Status WriteReport(const std::filesystem::path& result_path, const std::filesystem::path& out,
                   const ReportOptions& options);

}  // namespace rigcal
