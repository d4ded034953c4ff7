#pragma once
// The adjustment's outcome as result.json (docs/formats.md, "Calibration result"):
// the contract's fields and the extras that rigcal report and rigcal export
// read back. Units and frames are those of docs/camera-model.md.

#include "calib/adjust/calibrate.h"
#include "calib/observations/observations.h"
#include "calib/result/result.h"

namespace rigcal {

// result.json of docs/formats.md, with the extras: per camera its variance
// component, relative σ, correlations, images, down-weighted and rejected
// counts and check points; the rejected points; the batch analysis.
CalibrationResult MakeCalibrationResult(const CalibrationData& data,
                                        const CalibrationReport& report);

}  // namespace rigcal
