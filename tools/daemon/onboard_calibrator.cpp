#include "tools/daemon/onboard_calibrator.h"

#include <fmt/format.h>

#include "calib/adjust/calibrate.h"
#include "calib/export/export.h"
#include "calib/field/field.h"
#include "calib/ingest/ingest.h"
#include "calib/report/report.h"
#include "calib/result/result.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"
#include "util/log.h"

namespace rigcal::daemon {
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

}  // namespace

Calibrator MakeOnBoardCalibrator(const DaemonConfig& config) {
  const std::filesystem::path field_path = config.field;
  const int master = config.master;
  const double pixel_size_mm = config.pixel_size_mm;
  const std::vector<ExportFormat> exports = config.exports;
  return [field_path, master, pixel_size_mm, exports](
             const std::vector<std::filesystem::path>& sessions,
             const std::filesystem::path& result_path) -> Expected<CalibrationOutcome> {
    // Re-read the field: a reload may have changed it, and the calibration
    // must use the survey the detections were labelled against.
    auto field = ReadFieldFile(field_path);
    if (!field.ok()) return MakeError(field.error());
    if (const Status s = CheckWritable(result_path); !s.ok()) return MakeError(s.error());
    RemoveStaleTemporariesOf(result_path);  // a calibration killed while writing
    IngestOptions ingest;
    ingest.sessions = sessions;
    if (pixel_size_mm > 0) ingest.pixel_size_mm = pixel_size_mm;
    ingest.field_codes.emplace();
    for (const FieldMarker& m : field->markers) ingest.field_codes->insert(m.code);
    StoredDetections stored;
    std::vector<std::string> warnings;
    auto data = IngestSessions(ingest, stored, ControlPointsFromField(*field), &warnings);
    if (!data.ok()) return MakeError(data.error());
    CalibrateOptions options;
    options.adjustment.method = Method::kRig;
    options.adjustment.master = master;
    options.adjustment.num_threads = 1;  // the capture loop keeps the other core
    auto report = Calibrate(*data, options);
    if (!report.ok()) return MakeError(report.error());
    const CalibrationResult result = MakeCalibrationResult(*data, *report);
    // The exports are fitted before anything is replaced (a fit that fails
    // leaves the previous calibration whole, exports and all) and written
    // before result.json, so a new result.json has its exports beside it.
    auto prepared = PrepareExports(result, exports);
    if (!prepared.ok()) return MakeError(prepared.error());
    // From here the files beside result.json are replaced; the power-cut
    // test times its cuts into this window from this line.
    Log()->debug("calibration: writing {} and the files beside it", result_path.string());
    auto export_paths = WriteExportsBeside(result_path, *prepared);
    if (!export_paths.ok()) return MakeError(export_paths.error());
    if (Status st = WriteCalibrationResult(result_path, result); !st.ok()) {
      return MakeError(st.error());
    }
    Log()->debug("calibration: {} replaced", result_path.string());
    // report.html beside each new result.json (and the residuals it is
    // drawn from), atomically: a reader sees the previous page until the
    // new one is whole.
    const std::filesystem::path report_path = result_path.parent_path() / "report.html";
    if (Status st = WriteResidualsAndReport(*data, *report, result, result_path, report_path, {});
        !st.ok()) {
      return MakeError(st.error());
    }
    CalibrationOutcome outcome;
    outcome.result = result_path;
    outcome.report = report_path;
    outcome.sigma0_px = report->adjustment.sigma0_px;
    outcome.summary = FormatSummary(*data, *report);
    outcome.exports = *export_paths;
    for (size_t i = 0; i < prepared->size(); ++i) {
      const PreparedExport& e = (*prepared)[i];
      outcome.summary += FormatExportFitLine(e, (*export_paths)[i]);
      for (const std::string& warning : ExportFitWarnings(e.rig, e.format)) {
        Log()->warn("export: {}", warning);
      }
    }
    return outcome;
  };
}

}  // namespace rigcal::daemon
