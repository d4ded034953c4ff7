// SPDX-License-Identifier: Apache-2.0
#include "calib/chain/calibration_chain.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "calib/model/lens_models.h"
#include "calib/present/calibration_result.h"
#include "calib/present/summary.h"
#include "calib/report/residuals.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"
#include "util/wrap.h"

namespace rigcal {
namespace {

// "export kalibr: /var/lib/rigcal/calibration/camchain.yaml, fit RMS <= 0.040 px,
// max <= 0.127 px (cam1)": the worst camera's figures.
std::string FormatExportFitLine(const PreparedExport& e, const std::filesystem::path& path) {
  double rms = 0.0, max = 0.0;
  int worst = 0;
  for (const ExportCamera& camera : e.rig.cameras) {
    rms = std::max(rms, camera.fit.rms_px);
    if (camera.fit.max_px >= max) {
      max = camera.fit.max_px;
      worst = camera.index;
    }
  }
  return fmt::format("export {}: {}, fit RMS <= {:.3f} px, max <= {:.3f} px (cam{})\n",
                     ExportFormatName(e.format), path.string(), rms, max, worst);
}

// result.json's `model_comparison`: per model its σ0 and per camera σ and
// the RMS by distance band; the pick per camera with its reason.
nlohmann::json ModelComparisonJson(const ModelComparison& c) {
  using nlohmann::json;
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json fits = json::array();
  for (const ModelFit& f : c.fits) {
    json cameras = json::array();
    for (const CameraModelFit& cam : f.cameras) {
      json bands = json::array();
      for (int b = 0; b < kNumRadiusBands; ++b) {
        bands.push_back({{"rms_px", number(cam.band_rms_px[static_cast<size_t>(b)])},
                         {"points", cam.band_points[static_cast<size_t>(b)]}});
      }
      cameras.push_back(
          {{"sigma_px", number(cam.sigma_px)}, {"rms_px", number(cam.rms_px)}, {"bands", bands}});
    }
    json fit = {{"model", std::string(LensModelName(f.model))}, {"ok", f.ok}};
    if (f.ok) {
      fit["sigma0_px"] = number(f.sigma0_px);
      fit["termination"] = f.termination;
      fit["cameras"] = cameras;
    } else {
      fit["error"] = f.error;
    }
    fits.push_back(fit);
  }
  json chosen = json::array();
  for (size_t i = 0; i < c.chosen.size(); ++i) {
    chosen.push_back(
        {{"camera", i}, {"model", std::string(LensModelName(c.chosen[i]))}, {"why", c.reasons[i]}});
  }
  return {{"bands", kNumRadiusBands}, {"fits", fits}, {"chosen", chosen}};
}

// result.json's adjustment `held_out` (docs/formats.md).
nlohmann::json HeldOutJson(const HeldOutFigures& h) {
  using nlohmann::json;
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json cameras = json::array();
  for (size_t i = 0; i < h.cameras.size(); ++i) {
    const HeldOutCamera& c = h.cameras[i];
    cameras.push_back({{"index", i},
                       {"images", c.images},
                       {"points", c.points},
                       {"images_failed", c.images_failed},
                       {"rms_px", number(c.rms_px)}});
  }
  return {{"epochs", h.epochs},
          {"images", h.images()},
          {"rms_px", number(h.rms_px)},
          {"cameras", cameras}};
}

// The summary's lines on the held-out epochs.
std::string FormatHeldOut(const HeldOutFigures& h, double sigma0_px) {
  std::string s = WrapText(
      fmt::format("Held out of the solve: {} epochs, {} images resected with the calibrated "
                  "interiors: RMS {:.4f} px (sigma0 of the solve {:.4f} px)",
                  h.epochs, h.images(), h.rms_px, sigma0_px),
      2);
  for (size_t i = 0; i < h.cameras.size(); ++i) {
    const HeldOutCamera& c = h.cameras[i];
    if (c.images == 0) {
      s += fmt::format("  camera {}: no image of it held out", i);
    } else {
      s += fmt::format("  camera {}: {} images, {} points, RMS {:.4f} px", i, c.images, c.points,
                       c.rms_px);
    }
    if (c.images_failed > 0) s += fmt::format(" ({} not resected)", c.images_failed);
    s += "\n";
  }
  return s;
}

}  // namespace

Expected<CalibrationChainOutcome> RunCalibrationChain(
    const CalibrationChainOptions& options, ImagePointSource& source,
    std::unordered_map<uint16_t, ControlPoint> control) {
  // Before the solve, not after it: a missing or read-only folder is said at
  // once, and what a killed run left beside the result goes.
  if (const Status s = CheckWritable(options.result_path); !s.ok()) return s.failure();
  RemoveStaleTemporariesOf(options.result_path);
  RemoveStaleTemporariesOf(ResidualsPathFor(options.result_path));
  if (!options.report_path.empty()) RemoveStaleTemporariesOf(options.report_path);

  const auto step = [&](std::string_view what) {
    if (options.on_step) options.on_step(what);
  };
  CalibrationChainOutcome out;
  std::vector<std::string> ingest_warnings;
  step(fmt::format("reading {} session{}", options.ingest.sessions.size(),
                   options.ingest.sessions.size() == 1 ? "" : "s"));
  auto data = IngestSessions(options.ingest, source, std::move(control), &ingest_warnings);
  if (!data.ok()) return data.failure();
  out.data = std::move(*data);
  out.data.planar_target = options.planar_target;
  if (options.unsurveyed_field) {
    out.data.planes = options.unsurveyed_field->planes;
    out.data.distances = options.unsurveyed_field->distances;
  }

  CalibrateOptions calibrate = options.calibrate;
  if (options.fit_options) {
    if (const Status s = options.fit_options(out.data, &calibrate); !s.ok()) {
      return MakeError(s.error(), kErrorInvalidOptions);
    }
  }
  if (const Status s = calibrate.Validate(out.data.num_cameras()); !s.ok()) {
    return MakeError(s.error(), kErrorInvalidOptions);
  }

  // The held-out epochs leave out.data before anything is solved: the
  // comparison of models, the solve, the batches, the sidecar and the report
  // are of the epochs solved (and index them so); the others are judged
  // afterwards, against the solve.
  std::optional<CalibrationData> held;
  if (options.holdout_share > 0.0) {
    const std::vector<bool> held_epochs =
        HeldOutEpochs(out.data.epochs.size(), options.holdout_share);
    held = EpochsOf(out.data, held_epochs, /*keep=*/false);
    out.data = EpochsOf(out.data, held_epochs, /*keep=*/true);
    if (held->epochs.empty()) {
      return MakeError(fmt::format("--holdout-epochs {:g}: {} epochs leave none to hold out",
                                   options.holdout_share, out.data.epochs.size()),
                       kErrorInvalidOptions);
    }
  }
  if (!options.compare_models.empty()) {
    step(fmt::format("comparing {} lens models", options.compare_models.size()));
    auto comparison = CompareLensModels(out.data, calibrate, options.compare_models);
    if (!comparison.ok()) return comparison.failure();
    out.model_comparison = std::move(*comparison);
  }
  // `more`: the calibration's warnings, which follow the ingest's.
  const auto fail_with_warnings = [&](const Error& error, const std::vector<std::string>& more) {
    std::vector<std::string> all = ingest_warnings;
    all.insert(all.end(), more.begin(), more.end());
    if (options.on_failure_warnings && !all.empty()) options.on_failure_warnings(all);
    return error;
  };
  step(fmt::format("calibrating ({} cameras, {} epochs)", out.data.num_cameras(),
                   out.data.epochs.size()));
  auto report = Calibrate(out.data, calibrate);
  if (!report.ok()) return fail_with_warnings(report.failure(), {});
  out.report = std::move(*report);
  if (!options.keep_undetermined) {
    const AdjustmentResult& a = out.report.adjustment;
    const char* keep = "; nothing written (--keep-undetermined writes it all the same)";
    if (!a.converged()) {
      return fail_with_warnings(
          MakeError("the adjustment did not converge (" + a.TerminationText() + ")" + keep),
          out.report.warnings);
    }
    if (calibrate.adjustment.compute_covariance && a.dof > 0 && !a.covariance_ok) {
      return fail_with_warnings(
          MakeError("the data do not determine every parameter (the normal matrix is rank "
                    "deficient: a camera or pose seen too little, or parameters that only move "
                    "together)" +
                    std::string(keep)),
          out.report.warnings);
    }
  }
  out.report.warnings.insert(out.report.warnings.begin(), ingest_warnings.begin(),
                             ingest_warnings.end());
  out.result = MakeCalibrationResult(out.data, out.report);
  if (held) {
    out.held_out = EvaluateHeldOut(*held, out.report.adjustment);
    out.result.adjustment.extra["held_out"] = HeldOutJson(*out.held_out);
  }
  if (out.model_comparison)
    out.result.extra["model_comparison"] = ModelComparisonJson(*out.model_comparison);

  // Before anything is written: a solve that left a value no calibration
  // has (a camera never tied to the master, f <= 0) is not a result.
  if (const Status s = CheckCalibrationResult(out.result, options.result_path.string()); !s.ok())
    return fail_with_warnings(
        MakeError("the data do not determine the calibration, nothing written: " + s.error()),
        {out.report.warnings.begin() + static_cast<long>(ingest_warnings.size()),
         out.report.warnings.end()});
  // Everything that replaces a file is made before any is replaced: a
  // report or survey that cannot be made leaves every file as it was.
  if (!options.exports.empty() || !options.report_path.empty()) step("exports and report");
  auto prepared = PrepareExports(out.result, options.exports);
  if (!prepared.ok()) return prepared.failure();
  const ResidualsData residuals = MakeResiduals(out.data, out.report);
  out.verdicts = MakeVerdicts(out.result, &residuals, options.report);
  std::string report_html;
  if (!options.report_path.empty()) {
    if (const Status s = CheckReportPath(options.report_path); !s.ok()) return s.failure();
    ReportOptions o = options.report;
    if (o.source.empty()) o.source = options.result_path.filename().string();
    report_html = MakeReportHtml(out.result, &residuals, o);
  }
  std::optional<Field> survey;
  if (!options.survey_out.empty()) {
    if (!out.report.adjustment.field || !options.unsurveyed_field)
      return MakeError("--survey-out: the field is surveyed; there is no field to write");
    survey = SurveyedFieldFromEstimate(*options.unsurveyed_field, *out.report.adjustment.field);
  }

  // result.json last: whoever finds the new one finds its exports, sidecar,
  // report and survey beside it (a kill before it leaves the old result, whose
  // sidecar a reader then tells apart, BelongsTo).
  if (options.on_write)
    options.on_write(CalibrationChainOptions::WriteStage::kReplacing, options.result_path);
  auto exports = WriteExportsBeside(options.result_path, *prepared);
  if (!exports.ok()) return exports.failure();
  out.exports = std::move(*exports);
  if (const Status s = WriteResiduals(ResidualsPathFor(options.result_path), residuals); !s.ok())
    return s.failure();
  if (!options.report_path.empty()) {
    if (const Status s = WriteFileAtomically(options.report_path, report_html); !s.ok())
      return s.failure();
  }
  if (survey) {
    if (const Status s = WriteFieldFile(options.survey_out, *survey); !s.ok()) return s.failure();
  }
  if (const Status s = WriteCalibrationResult(options.result_path, out.result); !s.ok())
    return s.failure();
  if (options.on_write)
    options.on_write(CalibrationChainOptions::WriteStage::kReplaced, options.result_path);

  out.summary = FormatSummary(out.data, out.report);
  if (out.held_out)
    out.summary += "\n" + FormatHeldOut(*out.held_out, out.report.adjustment.sigma0_px);
  if (out.model_comparison) out.summary += "\n" + out.model_comparison->Format();
  for (size_t i = 0; i < prepared->size(); ++i) {
    const PreparedExport& e = (*prepared)[i];
    out.summary += FormatExportFitLine(e, out.exports[i]);
    for (const std::string& warning : ExportFitWarnings(e.rig, e.format)) {
      out.export_warnings.push_back(std::string(ExportFormatName(e.format)) + ": " + warning);
    }
  }
  const ReportThresholds& t = options.report.thresholds;
  out.summary +=
      "\n" + WrapText(fmt::format("Verdict (as rigcal report's: --max-sigma0-px {:g} "
                                  "--max-rms-px {:g} --max-check-rms-mm {:g} "
                                  "--min-coverage {:g} --max-projection-sigma-px {:g} "
                                  "--uncertainty-distance-mm {:g}; coverage on a {} x {} grid)",
                                  t.max_sigma0_px, t.max_rms_px, t.max_check_rms_mm, t.min_coverage,
                                  t.max_projection_sigma_px, options.report.uncertainty_distance_mm,
                                  kCoverageCols, kCoverageRows),
                      2);
  out.summary += FormatVerdicts(out.verdicts);
  return out;
}

}  // namespace rigcal
