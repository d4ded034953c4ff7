// SPDX-License-Identifier: Apache-2.0
// rigcal report: result.json (and its residuals sidecar) -> one
// self-contained HTML page (docs/formats.md, "Calibration report").

#include <CLI/CLI.hpp>
#include <ostream>

#include "calib/report/residuals.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "tools/rigcal/report_options.h"
#include "util/checked_file.h"

namespace rigcal::cli {

void AddReportOptions(CLI::App& app, ReportOptions* o) {
  ReportThresholds& t = o->thresholds;
  app.add_option("--max-sigma0-px", t.max_sigma0_px, "verdict: largest sigma0 of the adjustment")
      ->capture_default_str();
  app.add_option("--max-rms-px", t.max_rms_px, "verdict: largest back-projection RMS xy per camera")
      ->capture_default_str();
  app.add_option("--max-check-rms-mm", t.max_check_rms_mm,
                 "verdict: largest check point RMS in X, Y or Z")
      ->capture_default_str();
  app.add_option("--min-coverage", t.min_coverage,
                 "verdict: smallest share of the image's 16 x 9 cells holding an image point")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--max-projection-sigma-px", t.max_projection_sigma_px,
                 "verdict: largest projection uncertainty of a camera (px, worst direction; the "
                 "median over its image) of a point --uncertainty-distance-mm away")
      ->check(Above(0))
      ->capture_default_str();
  app.add_option("--uncertainty-distance-mm", o->uncertainty_distance_mm,
                 "distance of the point whose projection uncertainty is mapped and judged")
      ->check(Above(0))
      ->capture_default_str();
}

int RunReportCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Writes the calibration report: one self-contained HTML page (no network, no files beside "
      "it; it prints) with a verdict per camera and for the rig, residual, coverage, distortion "
      "and projection-uncertainty figures per camera, the rig's views, relative orientations, "
      "batch stability and check points. Reads RESULT.json and, when present, the "
      "RESULT.residuals.json that rigcal calibrate writes beside it.",
      "report");
  std::string result, out;
  ReportOptions options;
  app.add_option("RESULT", result, "result.json of rigcal calibrate")->required();
  app.add_option("--out", out, "HTML file to write")->required();
  app.add_option("--title", options.title, "page title (default: rigcal calibration report)");
  AddReportOptions(app, &options);
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  if (const Status s = RefuseOutputOverInput(
          "--out", out, {{"RESULT", result}, {"its residuals sidecar", ResidualsPathFor(result)}});
      !s.ok()) {
    io.err << "rigcal report: " << s.error() << '\n';
    return kExitUsage;
  }
  if (const Status s = WriteReport(result, out, options); !s.ok()) {
    io.err << "rigcal report: " << s.error() << '\n';
    return kExitFailed;
  }
  io.out << "report written to " << out << '\n';
  return kExitOk;
}

}  // namespace rigcal::cli
