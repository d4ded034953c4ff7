// SPDX-License-Identifier: Apache-2.0
#include "engine/onboard_calibrator.h"

#include "calib/adjust/camera_options.h"
#include "calib/chain/calibration_chain.h"
#include "calib/field/field.h"
#include "util/log.h"

namespace rigcal::engine {

Calibrator MakeOnBoardCalibrator(const DaemonConfig& config) {
  const std::filesystem::path field_path = config.field;
  const int master = config.master;
  const double pixel_size_mm = config.pixel_size_mm;
  const std::vector<ExportFormat> exports = config.exports;
  const std::vector<std::string> lens_models = config.lens_models;
  const std::filesystem::path survey_out = config.survey_out;
  const LiveOptions live = config.live;
  return [field_path, master, pixel_size_mm, exports, lens_models, survey_out, live](
             const std::vector<std::filesystem::path>& sessions,
             const std::filesystem::path& result_path) -> Expected<CalibrationOutcome> {
    // Re-read the field: a reload may have changed it, and the calibration
    // must use the survey the detections were labelled against.
    auto field = ReadFieldFile(field_path);
    if (!field.ok()) return field.failure();
    CalibrationChainOptions chain;
    if (!field->surveyed()) {
      // Plane rows: the self-calibration, the field measured with the rig.
      chain.unsurveyed_field = *field;
      chain.survey_out = survey_out;
    } else if (!survey_out.empty()) {
      Log()->warn("calibration: {} is surveyed; [calibration] survey_out is not written",
                  field_path.string());
    }
    chain.ingest.sessions = sessions;
    chain.ingest.num_threads = 1;  // as the adjustment: the capture loop keeps the other core
    if (pixel_size_mm > 0) chain.ingest.pixel_size_mm = pixel_size_mm;
    TakeCodesFrom(*field, &chain.ingest);
    chain.calibrate.adjustment.method = Method::kRig;
    chain.calibrate.adjustment.master = master;
    chain.calibrate.adjustment.num_threads = 1;  // the capture loop keeps the other core
    chain.fit_options = [&lens_models](const CalibrationData& data,
                                       CalibrateOptions* fitted) -> Status {
      for (const std::string& choice : lens_models) {
        if (Status s = ParseLensModelChoice(choice, data.num_cameras(), fitted); !s.ok()) return s;
      }
      return OkStatus();
    };
    chain.result_path = result_path;
    chain.exports = exports;
    // report.html beside each new result.json: a reader sees the previous
    // page until the new one is whole.
    chain.report_path = result_path.parent_path() / "report.html";
    // The report's precision criterion is the live verdict's.
    chain.report.uncertainty_distance_mm = live.uncertainty_distance_mm;
    chain.report.thresholds.max_projection_sigma_px = live.max_projection_sigma_px;
    chain.on_write = [](CalibrationChainOptions::WriteStage stage,
                        const std::filesystem::path& path) {
      if (stage == CalibrationChainOptions::WriteStage::kReplacing) {
        Log()->debug("calibration: writing {} and the files beside it", path.string());
      } else {
        Log()->debug("calibration: {} replaced", path.string());
      }
    };
    chain.on_failure_warnings = [](const std::vector<std::string>& warnings) {
      for (const std::string& w : warnings) Log()->warn("calibration: {}", w);
    };
    StoredDetections stored;
    auto run = RunCalibrationChain(chain, stored, ControlPointsFromField(*field));
    if (!run.ok()) return run.failure();
    for (const std::string& warning : run->export_warnings) Log()->warn("export {}", warning);
    CalibrationOutcome outcome;
    outcome.result = result_path;
    outcome.report = chain.report_path;
    outcome.sigma0_px = run->report.adjustment.sigma0_px;
    outcome.summary = std::move(run->summary);
    outcome.exports = std::move(run->exports);
    for (const Verdict& v : run->verdicts) {
      if (v.camera < 0 || !v.projection) continue;
      outcome.precision.push_back(
          {v.camera, v.projection->median_px, v.projection->worst_px, v.projection->worst_part});
    }
    return outcome;
  };
}

}  // namespace rigcal::engine
