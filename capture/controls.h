// SPDX-License-Identifier: Apache-2.0
#pragma once
// The camera controls calibration needs fixed: exposure, focus and white
// balance out of automatic mode, frame rate not traded for exposure, power
// line frequency set against flicker, gain fixed. Applied in dependency order
// (an automatic mode off before its manual value) and read back, because
// drivers clamp, round and sometimes ignore.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "capture/v4l2_device.h"

namespace rigcal::capture {

struct CameraControls {
  // V4L2_CID_EXPOSURE_ABSOLUTE in units of 100 µs; sets V4L2_CID_EXPOSURE_AUTO
  // to manual first.
  std::optional<int32_t> exposure_100us;
  // V4L2_CID_EXPOSURE_AUTO_PRIORITY off: the camera keeps its frame rate.
  bool exposure_auto_priority_off = true;
  // V4L2_CID_FOCUS_ABSOLUTE (driver units); sets V4L2_CID_FOCUS_AUTO off first.
  std::optional<int32_t> focus;
  // V4L2_CID_WHITE_BALANCE_TEMPERATURE in kelvin; sets
  // V4L2_CID_AUTO_WHITE_BALANCE off first.
  std::optional<int32_t> white_balance_kelvin;
  // V4L2_CID_POWER_LINE_FREQUENCY menu index: 0 off, 1 50 Hz, 2 60 Hz.
  std::optional<int32_t> power_line_frequency;
  // V4L2_CID_GAIN (driver units); sets V4L2_CID_AUTOGAIN off first when present.
  std::optional<int32_t> gain;
  // Any further controls by ID, applied last in the order given.
  std::vector<std::pair<uint32_t, int32_t>> extra;
};

struct ControlOutcome {
  uint32_t id = 0;
  std::string name;  // the driver's name, or the CID in hex when it has none
  int32_t requested = 0;
  int32_t actual = 0;  // read back (valid when error == 0)
  int error = 0;       // -errno of the set, -EINVAL when the camera lacks the control
  bool matches() const { return error == 0 && actual == requested; }
};

// Sets every control in `controls` that is given. Never stops at a failure:
// each control's outcome is reported, in the order applied.
std::vector<ControlOutcome> ApplyControls(V4l2Device& device, const CameraControls& controls);

// "Exposure Time, Absolute = 100 (asked 90)" / "Focus: no such control".
std::string DescribeOutcome(const ControlOutcome& outcome);

}  // namespace rigcal::capture
