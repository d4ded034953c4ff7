// SPDX-License-Identifier: Apache-2.0
#pragma once
// The cameras of a daemon config as a grabber over the kernel's V4L2 (or any
// V4l2Io): ids resolved to nodes by stable id (capture/discovery.h), format,
// rate and controls carried over. rigcald and `rigcal capture` share it.

#include <memory>

#include "capture/discovery.h"
#include "capture/grabber.h"
#include "capture/v4l2_io.h"
#include "engine/config.h"

namespace rigcal::engine {

// The controls a camera's settings ask for (exposure in 100 µs units, power
// line frequency as the V4L2 menu index).
capture::CameraControls ToCameraControls(const CameraSettings& camera);

// Daemon camera settings -> the capture layer's (the node found now, by id;
// an id starting with '/' is a device path used as it is).
capture::CameraConfig ToCaptureConfig(const CameraSettings& camera, capture::V4l2Io& io,
                                      const capture::DiscoveryOptions& discovery);

std::unique_ptr<capture::MultiCamera> MakeGrabber(const DaemonConfig& config, capture::V4l2Io& io,
                                                  const capture::DiscoveryOptions& discovery = {});

}  // namespace rigcal::engine
