// SPDX-License-Identifier: Apache-2.0
#pragma once
// The daemon's calibrator: method B (the rig) over the stored epochs of the
// given sessions, from the detections the daemon stored in epoch.json; the
// result written atomically, so the previous calibration stays in force
// until the new one is whole.

#include "engine/config.h"
#include "engine/rig_engine.h"

namespace rigcal::engine {

Calibrator MakeOnBoardCalibrator(const DaemonConfig& config);

}  // namespace rigcal::engine
