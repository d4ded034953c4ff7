// SPDX-License-Identifier: Apache-2.0
#pragma once
// The libcamera backend (built when Debian's libcamera-dev is found): the
// same MultiCamera interface as V4l2Grabber, for cameras that libcamera's
// pipeline handlers drive (UVC webcams among them). CameraConfig::id is the
// libcamera camera id; CameraConfig::path is not used.
//
// What it does: configures one stream per camera at the requested format
// (MJPG, YUYV, GREY as libcamera's R8, packed 24-bit RGB3 and BGR3) and size,
// sets the frame duration and a manual exposure when the camera has those
// controls, streams into libcamera-allocated buffers, counts error frames and
// sequence gaps, marks a removed camera lost. What it does not (use the V4L2
// backend for these): re-open a camera that comes back, focus, white balance,
// power-line frequency and gain.

#include <memory>
#include <string>
#include <vector>

#include "capture/grabber.h"
#include "util/expected.h"

namespace rigcal::capture {

struct LibcameraCamera {
  std::string id;
  std::string model;  // properties::Model, when the pipeline says
};

// Starts a libcamera CameraManager and lists its cameras (empty: none).
// Fails only when the manager cannot start.
Expected<std::vector<LibcameraCamera>> ListLibcameraCameras();

class LibcameraGrabber final : public MultiCamera {
 public:
  explicit LibcameraGrabber(std::vector<CameraConfig> cameras, GrabberOptions options = {});
  ~LibcameraGrabber() override;

  // Fails with "libcamera: no camera found" when libcamera sees none.
  Status Start() override;
  int GrabEpoch(GrabbedEpoch* epoch, int64_t timeout_ns) override;
  // Requeues completed requests (libcamera completes them on its own thread).
  void Service(int timeout_ms) override;
  void Stop() override;
  int camera_count() const override;
  std::vector<CameraStats> Stats() const override;
  int64_t tolerance_ns() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rigcal::capture
