// SPDX-License-Identifier: Apache-2.0
#pragma once
// The embedded default, end to end: rigcald on a virtual 8-camera rig
// (mock V4L2 webcams serving MJPEG renders of the simulated field). The rig
// is carried through the stations and headings of the synthetic network; at
// each pose the daemon's still trigger takes an epoch, the markers are
// decoded on the "device" and the epoch stored; once every pose is taken the
// on-board calibration (method B) runs and its summary is printed with where
// the result is.

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>

#include "engine/rig_engine.h"
#include "engine/virtual_rig/virtual_rig.h"
#include "util/expected.h"

namespace rigcal::engine {

struct DemoOptions {
  std::filesystem::path dir;  // field.csv, sessions/, calibration/, control.sock
  engine::VirtualRigOptions rig = engine::DefaultVirtualRig();
  double still_s = 0.4;      // the still trigger's wait at each pose
  double timeout_s = 600.0;  // the whole run
  bool live = true;          // a line per epoch on `out`
  // Called on the demo's thread once the daemon runs (finished false), and
  // once more when the calibration is written, before the daemon goes
  // (finished true): `rigcal demo --web` serves its page from the first call
  // and keeps it up in the second until the user ends it.
  std::function<void(engine::RigEngine& rigcald, bool finished)> attach;
};

struct DemoReport {
  int epochs = 0;
  std::filesystem::path session;
  std::filesystem::path result;
  std::filesystem::path truth;  // the virtual rig's cameras ("rigcal.sim-truth/1")
  double sigma0_px = 0.0;
  std::string summary;
};

Expected<DemoReport> RunDemo(const DemoOptions& options, std::ostream& out);

}  // namespace rigcal::engine
