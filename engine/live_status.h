// SPDX-License-Identifier: Apache-2.0
#pragma once
// What tells the operator in the field whether a camera is done: per camera,
// from the latest preview (a recent frame decoded at a low rate while the rig
// streams) and from the stored epochs, and a verdict for the rig.
//
// Verdicts, with the defaults of LiveOptions, which are those of
// calib/quality/coverage.h (the same "enough" as the calibration's verdict):
//   enough  the camera saw at least `points_needed` (6) labelled points in
//           at least `enough_epochs` (5) stored epochs, its stored labelled
//           points cover at least `enough_coverage` (50 %) of the coverage
//           grid's 16 x 9 cells (together: its counts are enough), and, with
//           `judge_precision`, it is precise: a calibration over the stored
//           epochs, which the engine runs once every camera's counts are
//           enough, found the median over the cell centres of its projection
//           σ at `uncertainty_distance_mm` (2 m) at most
//           `max_projection_sigma_px` (0.4 px), the calibration's own
//           precision criterion (a calibration that gives no figure for the
//           camera leaves the counts to judge);
//   ok      not enough yet, but what it sees now (the latest preview, or the
//           last stored epoch before any preview) has >= 6 labelled points:
//           it is aimed; keep taking epochs, moving the rig or the field;
//   aim     otherwise: fewer than 6 labelled points in view, so an epoch
//           now would give this camera nothing (aim it, light it, focus it).
// The rig is `enough` when every camera is, `aim` when any camera is, else
// `ok`.
//
// Clipped pixels: the share of luma at or below `clip_dark` (under-exposed)
// and at or above `clip_bright` (over-exposed), on every 4th pixel of every
// 4th row.

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/decode/detections.h"
#include "calib/field/field.h"
#include "calib/quality/coverage.h"
#include "capture/luma.h"

namespace rigcal::engine {

struct LiveOptions {
  double preview_hz = 2.0;  // previews decoded per second; 0: none
  int points_needed = kPointsPerImage;
  int enough_epochs = kEnoughEpochs;
  double enough_coverage = kEnoughCoverage;
  bool judge_precision = true;
  double max_projection_sigma_px = kEnoughProjectionSigmaPx;
  double uncertainty_distance_mm = kUncertaintyDistanceMm;
  int clip_dark = 5;
  int clip_bright = 250;
  int thumbnail_width = 640;  // px of the preview JPEG

  // Empty when usable; otherwise what is wrong.
  Status Validate() const;
};

// Where a preview's markers lie, for the heat map's overlay.
struct PreviewMark {
  float col = 0, row = 0;
  char kind = 'l';  // 'l' labelled, 'u' unlabelled, 'r' rejected, 's' too small
};

// One camera's latest preview.
struct CameraPreview {
  uint64_t seq = 0;  // counts previews, from 1
  int width = 0, height = 0;
  int labelled = 0, coded = 0, unlabelled = 0, rejected = 0, too_small = 0;
  // With fewer than points_needed labelled and markers too small to read:
  // how small, against what the decoder reads (calib/decode/too_small.h).
  std::string too_small_note;
  double clipped_over = 0.0, clipped_under = 0.0;
  std::vector<PreviewMark> marks;
  std::shared_ptr<const std::string> jpeg;  // thumbnail with detections drawn
};

// Builds a preview from a decoded frame: counts, clipping, marks and the
// JPEG thumbnail (DrawDetections on a copy scaled to thumbnail_width).
// `labelled` counts the control points of `field` (the markers whose image
// points the adjustment uses, calib/observations IsControlPoint); `coded`
// every coded marker read.
CameraPreview MakePreview(const capture::LumaImage& luma, const ImageDetections& detections,
                          const Field& field, const LiveOptions& options);

// Shares of clipped pixels (see above), 0..1 each.
void MeasureClipping(const capture::LumaImage& luma, int dark, int bright, double* over,
                     double* under);

// A camera's precision as a calibration found it: the median over the
// coverage grid's cell centres of the projection σ (px) of a point at the
// stated distance, its worst and the part of the image that holds it
// (calib/report/report.h, ProjectionSigmaOverImage).
struct CameraPrecision {
  int camera = 0;
  double median_px = 0.0;
  double worst_px = 0.0;
  std::string worst_part;
};

// One camera's live figures: the stored epochs' coverage, the latest
// preview and the precision the last calibration found. Not thread-safe
// (the daemon holds its lock).
class CameraLive {
 public:
  explicit CameraLive(const LiveOptions& options);
  // A stored epoch's detections for this camera: its control points of
  // `field` count as labelled and for the coverage, as in the calibration.
  void AddStored(const ImageDetections& detections, const Field& field, int width, int height);
  void SetPreview(CameraPreview preview) { preview_ = std::move(preview); }
  const std::optional<CameraPreview>& preview() const { return preview_; }
  std::string Verdict() const;
  // What to do before this camera is enough, one sentence ("" when it is):
  // how many more usable epochs, where in its image markers are missing, or
  // how far its precision is from the threshold.
  std::string Advice() const;
  // Its stored epochs and coverage are enough (the verdict's counts).
  bool CountsEnough() const;
  // Its precision passes, or is not judged here (no judge_precision, or the
  // calibration gave no figure for it).
  bool PreciseEnough() const;
  // A calibration over `epochs` stored epochs that will judge the precision
  // has started, has given `figure` (nullopt: none for this camera), or has
  // failed with `why`.
  void StartJudging(int epochs);
  void SetJudged(std::optional<CameraPrecision> figure, int epochs);
  void SetJudgingFailed(const std::string& why);
  // The stored labelled points per cell; nullopt before the first epoch.
  const std::optional<CoverageGrid>& coverage() const { return grid_; }
  int usable_epochs() const { return usable_epochs_; }
  // The camera's live fields of the status JSON: labelled, coded,
  // unlabelled, rejected, too_small, clipped_over, clipped_under, coverage,
  // coverage_grid {cols, rows, counts}, usable_epochs, stored_labelled,
  // stored_coded, stored_too_small (of the last stored epoch),
  // precision {state: "not judged" | "judging" | "judged" | "no figure" |
  // "failed", epochs, median_px, worst_px, worst_part, message}, verdict,
  // advice, preview {seq, width, height, markers: [[col, row, kind]...]}.
  nlohmann::json ToJson() const;

 private:
  LiveOptions options_;
  std::optional<CoverageGrid> grid_;  // made at the first stored epoch, at its image size
  int usable_epochs_ = 0;
  std::optional<int> stored_labelled_;  // in the last stored epoch
  int stored_coded_ = 0;
  int stored_too_small_ = 0;           // markers seen but too small to read, last stored epoch
  std::string stored_too_small_note_;  // as CameraPreview::too_small_note, last stored epoch
  std::optional<CameraPreview> preview_;
  enum class Judging { kNotJudged, kJudging, kJudged, kNoFigure, kFailed };
  Judging judging_ = Judging::kNotJudged;
  int judging_epochs_ = 0;                    // of the calibration running or last run
  std::optional<CameraPrecision> precision_;  // the last figure found
  std::string judging_failure_;
};

// "enough" when every camera is, "aim" when any is, else "ok"; "aim" for none.
std::string RigVerdict(const std::vector<std::string>& camera_verdicts);

// The thresholds as the status JSON states them.
nlohmann::json ThresholdsJson(const LiveOptions& options);

}  // namespace rigcal::engine
