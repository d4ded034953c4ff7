// SPDX-License-Identifier: Apache-2.0
#include "capture/controls.h"

#include <cerrno>
#include <cstring>
#include <sstream>

namespace rigcal::capture {
namespace {

ControlOutcome Set(V4l2Device& device, uint32_t id, int32_t value) {
  ControlOutcome outcome;
  outcome.id = id;
  outcome.requested = value;
  ControlInfo info;
  if (const int r = device.QueryControl(id, &info); r < 0) {
    std::ostringstream hex;
    hex << "control 0x" << std::hex << id;
    outcome.name = hex.str();
    outcome.error = r;
    return outcome;
  }
  outcome.name = info.name;
  int32_t v = value;
  outcome.error = device.SetControl(id, &v);
  outcome.actual = v;
  return outcome;
}

bool Has(V4l2Device& device, uint32_t id) {
  ControlInfo info;
  return device.QueryControl(id, &info) == 0;
}

}  // namespace

std::vector<ControlOutcome> ApplyControls(V4l2Device& device, const CameraControls& c) {
  std::vector<ControlOutcome> out;
  if (c.exposure_100us) {
    out.push_back(Set(device, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL));
  }
  if (c.exposure_auto_priority_off && Has(device, V4L2_CID_EXPOSURE_AUTO_PRIORITY)) {
    out.push_back(Set(device, V4L2_CID_EXPOSURE_AUTO_PRIORITY, 0));
  }
  if (c.exposure_100us) out.push_back(Set(device, V4L2_CID_EXPOSURE_ABSOLUTE, *c.exposure_100us));
  if (c.focus) {
    out.push_back(Set(device, V4L2_CID_FOCUS_AUTO, 0));
    out.push_back(Set(device, V4L2_CID_FOCUS_ABSOLUTE, *c.focus));
  }
  if (c.white_balance_kelvin) {
    out.push_back(Set(device, V4L2_CID_AUTO_WHITE_BALANCE, 0));
    out.push_back(Set(device, V4L2_CID_WHITE_BALANCE_TEMPERATURE, *c.white_balance_kelvin));
  }
  if (c.power_line_frequency) {
    out.push_back(Set(device, V4L2_CID_POWER_LINE_FREQUENCY, *c.power_line_frequency));
  }
  if (c.gain) {
    if (Has(device, V4L2_CID_AUTOGAIN)) out.push_back(Set(device, V4L2_CID_AUTOGAIN, 0));
    out.push_back(Set(device, V4L2_CID_GAIN, *c.gain));
  }
  for (const auto& [id, value] : c.extra) out.push_back(Set(device, id, value));
  return out;
}

std::string DescribeOutcome(const ControlOutcome& o) {
  if (o.error == -EINVAL && o.name.rfind("control 0x", 0) == 0) return o.name + ": no such control";
  if (o.error != 0) return o.name + ": " + std::strerror(-o.error);
  std::string s = o.name + " = " + std::to_string(o.actual);
  if (o.actual != o.requested) s += " (asked " + std::to_string(o.requested) + ")";
  return s;
}

}  // namespace rigcal::capture
