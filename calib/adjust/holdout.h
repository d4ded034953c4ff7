// SPDX-License-Identifier: Apache-2.0
#pragma once
// Validation on data the solve did not see (`rigcal calibrate
// --holdout-epochs SHARE`): a share of the epochs, spread evenly through the
// sessions in capture order, is kept out of the adjustment; afterwards each
// of their images is resected with its camera's calibrated interior held
// (the robust resection of initialise.h), and the RMS of its image points'
// residuals says how well the interior predicts views it was not fitted to.
// Beside σ0 it tells a model that fits from one that follows the noise of
// its own data (too many parameters, too few views): BabelCalib and mrcal
// judge a calibration so.
//
// Points are the field's control points where the adjustment put them
// (weighted ones adjusted, fixed ones as surveyed; for an unsurveyed field
// the positions it found, points it did not find left out); a board's
// corners in each epoch's board frame.

#include <limits>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/observations/observations.h"

namespace rigcal {

// The epochs of `data` held out for `share` (0 to 0.5): epoch e is held out
// when floor((e + 1) share) > floor(e share), that is every (1/share)-th.
std::vector<bool> HeldOutEpochs(size_t epochs, double share);

// `data` with only the epochs `keep` marks (true) or does not (false).
CalibrationData EpochsOf(const CalibrationData& data, const std::vector<bool>& held, bool keep);

struct HeldOutCamera {
  int images = 0;                                            // resected
  int points = 0;                                            // image points of those
  int images_failed = 0;                                     // too few points, or no resection
  double rms_px = std::numeric_limits<double>::quiet_NaN();  // sqrt(mean vx² + vy²)
};

struct HeldOutFigures {
  int epochs = 0;
  std::vector<HeldOutCamera> cameras;                        // [camera]
  double rms_px = std::numeric_limits<double>::quiet_NaN();  // over every held-out point
  int images() const;
};

// Resects every image of `held` with the interiors of `adjustment`.
HeldOutFigures EvaluateHeldOut(const CalibrationData& held, const AdjustmentResult& adjustment);

}  // namespace rigcal
