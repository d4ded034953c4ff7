// SPDX-License-Identifier: Apache-2.0
#include "engine/camera_setup.h"

#include <cmath>

namespace rigcal::engine {
namespace {

std::string ResolvePath(const std::string& id, capture::V4l2Io& io,
                        const capture::DiscoveryOptions& discovery) {
  return !id.empty() && id.front() == '/' ? id : capture::FindCameraPath(io, discovery, id);
}

}  // namespace

capture::CameraControls ToCameraControls(const CameraSettings& c) {
  capture::CameraControls controls;
  if (c.exposure_us) controls.exposure_100us = (*c.exposure_us + 50) / 100;
  controls.focus = c.focus;
  controls.white_balance_kelvin = c.white_balance_k;
  controls.gain = c.gain;
  if (c.power_line_hz) {
    controls.power_line_frequency = *c.power_line_hz == 50 ? 1 : *c.power_line_hz == 60 ? 2 : 0;
  }
  return controls;
}

capture::CameraConfig ToCaptureConfig(const CameraSettings& c, capture::V4l2Io& io,
                                      const capture::DiscoveryOptions& discovery) {
  capture::CameraConfig out;
  out.id = c.id;
  out.path = ResolvePath(c.id, io, discovery);
  out.pixel_format = capture::FourCcFromString(c.pixel_format);
  out.width = static_cast<uint32_t>(c.width);
  out.height = static_cast<uint32_t>(c.height);
  // Time per frame as a fraction: 1/30 s, or 1000/29970 s for 29.97 fps.
  if (std::abs(c.fps - std::round(c.fps)) < 1e-6) {
    out.interval = {1, static_cast<uint32_t>(std::lround(c.fps))};
  } else {
    out.interval = {1000, static_cast<uint32_t>(std::lround(c.fps * 1000))};
  }
  out.controls = ToCameraControls(c);
  return out;
}

std::unique_ptr<capture::MultiCamera> MakeGrabber(const DaemonConfig& config, capture::V4l2Io& io,
                                                  const capture::DiscoveryOptions& discovery) {
  std::vector<capture::CameraConfig> cameras;
  for (const CameraSettings& c : config.cameras)
    cameras.push_back(ToCaptureConfig(c, io, discovery));
  capture::GrabberOptions options;
  options.tolerance_ns = static_cast<int64_t>(config.sync_tolerance_ms * 1e6);
  options.resolve_path = [&io, discovery](const std::string& id) {
    return ResolvePath(id, io, discovery);
  };
  return std::make_unique<capture::V4l2Grabber>(io, std::move(cameras), options);
}

}  // namespace rigcal::engine
