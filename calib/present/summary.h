// SPDX-License-Identifier: Apache-2.0
#pragma once
// The calibration's outcome for a person: the text `rigcal calibrate` prints
// and rigcald logs, laid out like the paper's Tables 3 and 4.

#include <string>

#include "calib/adjust/calibrate.h"
#include "calib/observations/observations.h"

namespace rigcal {

// Per camera interior ± σ, relative orientation ± σ (or spread), then the
// table of the paper's Tables 3/4 (RMS x, y, xy in µm and px; check point
// RMS X, Y, Z in mm), the adjustment figures and, with batches, the relative
// elements per batch and their spread for A and B.
std::string FormatSummary(const CalibrationData& data, const CalibrationReport& report);

}  // namespace rigcal
