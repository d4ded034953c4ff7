#pragma once
// The daemon's calibrator: method B (the rig) over the stored epochs of the
// given sessions, from the detections the daemon stored in epoch.json; the
// result written atomically, so the previous calibration stays in force
// until the new one is whole.

#include "tools/daemon/config.h"
#include "tools/daemon/rig_daemon.h"

namespace rigcal::daemon {

Calibrator MakeOnBoardCalibrator(const DaemonConfig& config);

}  // namespace rigcal::daemon
