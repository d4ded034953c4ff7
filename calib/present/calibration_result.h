// SPDX-License-Identifier: Apache-2.0
#pragma once
// The adjustment's outcome as result.json (docs/formats.md, "Calibration result"):
// the contract's fields and the extras that rigcal report and rigcal export
// read back. Units and frames are those of docs/camera-model.md.

#include <nlohmann/json.hpp>

#include "calib/adjust/calibrate.h"
#include "calib/field/field.h"
#include "calib/observations/observations.h"
#include "calib/result/result.h"

namespace rigcal {

// result.json of docs/formats.md, with the extras: per camera its variance
// component, relative σ, correlations, images, down-weighted and rejected
// counts and check points; the rejected points; the batch analysis.
CalibrationResult MakeCalibrationResult(const CalibrationData& data,
                                        const CalibrationReport& report);

// result.json's `field` of an unsurveyed field (docs/formats.md, "Unsurveyed
// fields"): its points (code, xyz_mm, sigma_mm per axis, off_nominal_mm, rays),
// planes (name, R, T_mm, flatness_rms_mm) and distances.
nlohmann::json FieldEstimateJson(const CalibrationData& data, const FieldEstimate& field);

// `--survey-out`: the field as found as a surveyed field file: every
// estimated point's x, y, z with sigma_mm the RMS of its three axes' σ (and
// sx_mm, sy_mm, sz_mm), a plane marker's normal and u axis from its plane;
// coded markers never seen keep no coordinates.
Field SurveyedFieldFromEstimate(const Field& nominal, const FieldEstimate& estimate);

}  // namespace rigcal
