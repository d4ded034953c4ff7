// SPDX-License-Identifier: Apache-2.0
#pragma once
// The whole calibration of `rigcal calibrate`: initialisation, the chosen
// method's adjustment (check points withheld), check point evaluation, and,
// with several batches, the relative orientation per batch for both methods
// with its spread over batches (the paper's Fig. 5 in numbers). It computes;
// calib/present turns its report into result.json and the summary.

#include <optional>
#include <string>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/check_points.h"
#include "calib/observations/observations.h"
#include "util/expected.h"

namespace rigcal {

struct CalibrateOptions {
  ResectionOptions resection;  // the initialisation's resections
  AdjustmentOptions adjustment;
  // Each camera's lens model (lens_models.h), by index; cameras beyond the
  // list carry the default, fraser.
  std::vector<LensModelId> lens_models;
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
                                        const AdjustmentOptions& options,
                                        const ResectionOptions& resection = {},
                                        const std::vector<LensModelId>& lens_models = {});

}  // namespace rigcal
