#include "tools/daemon/onboard_calibrator.h"

#include <fmt/format.h>

#include "calib/adjust/calibrate.h"
#include "calib/field/field.h"
#include "calib/ingest/ingest.h"
#include "calib/report/report.h"
#include "calib/result/result.h"

namespace rigcal::daemon {

Calibrator MakeOnBoardCalibrator(const DaemonConfig& config) {
  const std::filesystem::path field_path = config.field;
  const int master = config.master;
  const double pixel_size_mm = config.pixel_size_mm;
  return [field_path, master, pixel_size_mm](
             const std::vector<std::filesystem::path>& sessions,
             const std::filesystem::path& result_path) -> Expected<CalibrationOutcome> {
    // Re-read the field: a reload may have changed it, and the calibration
    // must use the survey the detections were labelled against.
    auto field = ReadFieldFile(field_path);
    if (!field.ok()) return MakeError(field.error());
    IngestOptions ingest;
    ingest.sessions = sessions;
    if (pixel_size_mm > 0) ingest.pixel_size_mm = pixel_size_mm;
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
    if (Status st = WriteCalibrationResult(result_path, result); !st.ok()) {
      return MakeError(st.error());
    }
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
    return outcome;
  };
}

}  // namespace rigcal::daemon
