// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one calibration chain, from epoch sessions to files on disk, that
// `rigcal calibrate`, `rigcal capture --calibrate` and rigcald's on-board
// calibrator all run:
//
//   check that result.json can be written (and remove what a killed run left
//   beside it) -> ingest the sessions -> fit the options to the data ->
//   calibrate -> result.json's content -> fit and format the exports ->
//   write the exports -> write result.json -> write the residuals sidecar
//   and the report -> the summary
//
// Everything that can fail on the calibration itself (an export whose fit
// diverges) is done before any file is replaced, so a failed run leaves the
// previous calibration whole; the exports are written before result.json,
// so a new result.json always has its exports beside it. Every file is
// written atomically (util/atomic_file.h). Nothing is logged: the caller
// reports the outcome, and errors are one line naming the session, epoch,
// camera or file.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "calib/adjust/calibrate.h"
#include "calib/adjust/holdout.h"
#include "calib/adjust/model_comparison.h"
#include "calib/export/export.h"
#include "calib/ingest/ingest.h"
#include "calib/observations/observations.h"
#include "calib/report/report.h"
#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

struct CalibrationChainOptions {
  IngestOptions ingest;        // the sessions (one batch each), pixel size, limits
  bool planar_target = false;  // a board: object space is the board frame of each epoch
  CalibrateOptions calibrate;  // method, master, check points, threads, ...
  // Options that depend on the ingested data (parameters held fixed for
  // camera N), set once the data is in; its error is an option error.
  std::function<Status(const CalibrationData& data, CalibrateOptions* options)> fit_options;
  // Lens models to compare on the same observations before the calibration
  // (model_comparison.h); empty: none. The comparison goes into the summary
  // and result.json's `model_comparison`; the calibration keeps the models
  // of `calibrate`.
  std::vector<LensModelId> compare_models;
  // An unsurveyed field (docs/formats.md, "Unsurveyed fields"): its planes
  // and distances go into the data for the self-calibrating adjustment, and
  // with survey_out the field as found is written there (a surveyed field
  // file) once the result is.
  std::optional<Field> unsurveyed_field;
  std::filesystem::path survey_out;
  // A solve that did not converge or whose data do not fix every parameter
  // (the normal matrix rank deficient) fails the chain, nothing written,
  // unless the caller keeps it (`--keep-undetermined`).
  bool keep_undetermined = false;
  // A share of the epochs (0 to 0.5) kept out of the solve and used to
  // validate it (holdout.h); 0: none.
  double holdout_share = 0.0;
  // Told, where the chain fails once the sessions are in, what it had to
  // warn about by then (images left out, solves stopped short): the reasons
  // behind a failure, which a caller shows before the error.
  std::function<void(const std::vector<std::string>& warnings)> on_failure_warnings;
  std::filesystem::path result_path;  // result.json
  std::vector<ExportFormat> exports;  // written beside result.json (DefaultExportName)
  std::filesystem::path report_path;  // the HTML report; empty: none (the sidecar always)
  ReportOptions report;
  // Told when the files beside result.json start to be replaced and when
  // result.json is, with result_path: the window a power cut must not break
  // (the power-cut test times its cuts by it).
  enum class WriteStage { kReplacing, kReplaced };
  // Told as each long step starts ("reading 2 sessions", "calibrating (method
  // B, 8 cameras, 40 epochs)", ...), for a command's progress lines.
  std::function<void(std::string_view step)> on_step;
  std::function<void(WriteStage stage, const std::filesystem::path& result_path)> on_write;
};

struct CalibrationChainOutcome {
  CalibrationData data;
  CalibrationReport report;                         // its warnings start with the ingest's
  std::optional<ModelComparison> model_comparison;  // with compare_models
  std::optional<HeldOutFigures> held_out;           // with holdout_share
  CalibrationResult result;                         // as written to result_path
  std::vector<std::filesystem::path> exports;       // written, in the order asked
  std::vector<std::string> export_warnings;         // fits worth a look (ExportFitWarnings)
  // The report's verdicts (MakeVerdicts, options.report's thresholds) on the
  // result: per camera, then the rig.
  std::vector<Verdict> verdicts;
  // FormatSummary (the paper's Tables 3 and 4 layout), one line per export
  // with its fit figures, then the verdicts with what to do about a FAIL.
  std::string summary;

  bool passed() const {
    for (const Verdict& v : verdicts) {
      if (!v.pass) return false;
    }
    return true;
  }
};

// Runs the chain. `source` gives every image's points (stored detections, a
// decoder, a chessboard); `control` becomes data.control. Options that do not
// fit the ingested data (a master or a camera with fixed parameters that is
// not one of the cameras) fail with kErrorInvalidOptions, which a command
// line answers as a usage error.
Expected<CalibrationChainOutcome> RunCalibrationChain(
    const CalibrationChainOptions& options, ImagePointSource& source,
    std::unordered_map<uint16_t, ControlPoint> control);

}  // namespace rigcal
