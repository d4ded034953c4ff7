#pragma once
// The whole calibration of `rigcal calibrate`: initialisation, the chosen
// method's adjustment (check points withheld), check point evaluation, and,
// with several batches, the relative orientation per batch for both methods
// with its spread over batches (the paper's Fig. 5 in numbers). Then the
// result file of formats.md and a summary laid out like the paper's Tables 3
// and 4.

#include <optional>
#include <string>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/check_points.h"
#include "calib/adjust/observations.h"
#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

struct CalibrateOptions {
  AdjustmentOptions adjustment;
  int check_points = 0;  // K common markers withheld
  CheckPointMode check_mode = CheckPointMode::kAllImages;
  bool batch_stability = true;  // with more than one batch

  Status Validate(int num_cameras) const;
};

// Relative orientation elements of every camera to the master per batch:
// T (mm) then φ, ω, κ (deg); none where a camera has none in that batch.
using RelativeElements = Eigen::Matrix<double, 6, 1>;
RelativeElements ElementsFromRigid(const Rigid3d& master_from_cam);

struct BatchStability {
  struct PerMethod {
    std::vector<std::vector<std::optional<RelativeElements>>> per_batch;  // [batch][camera]
    std::vector<RelativeElements> spread;  // [camera]: standard deviation over batches
    std::vector<double> sigma0_px;         // [batch]
  };
  std::vector<std::string> batches;
  PerMethod rig;     // method B
  PerMethod single;  // method A
};

struct CalibrationReport {
  AdjustmentResult adjustment;
  std::vector<uint16_t> check_codes;
  std::optional<CheckPointReport> check_points;
  std::optional<BatchStability> batches;
  std::vector<std::string> warnings;  // shots left out, rank deficiency, ...
};

Expected<CalibrationReport> Calibrate(const CalibrationData& data, const CalibrateOptions& options);

// The same per-batch analysis on its own (Calibrate calls it).
Expected<BatchStability> AnalyseBatches(const CalibrationData& data,
                                        const AdjustmentOptions& options);

// result.json of formats.md, with the extras: per camera its variance
// component, relative σ, correlations, images, down-weighted and rejected
// counts and check points; the rejected points; the batch analysis.
CalibrationResult MakeCalibrationResult(const CalibrationData& data,
                                        const CalibrationReport& report);

// Human summary: per camera interior ± σ, relative orientation ± σ (or
// spread), then the table of the paper's Tables 3/4 (RMS x, y, xy in µm and
// px; check point RMS X, Y, Z in mm), the adjustment figures and, with
// batches, the relative elements per batch and their spread for A and B.
std::string FormatSummary(const CalibrationData& data, const CalibrationReport& report);

}  // namespace rigcal
