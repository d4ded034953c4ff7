// SPDX-License-Identifier: Apache-2.0
#include "capture/backends/backends.h"

// The one place that knows whether libcamera was built in.

namespace rigcal::capture {

#if RIGCAL_HAVE_LIBCAMERA

bool HaveLibcameraBackend() { return true; }

Expected<std::vector<LibcameraCamera>> ListLibcameraBackendCameras() {
  return ListLibcameraCameras();
}

Expected<std::unique_ptr<MultiCamera>> MakeLibcameraGrabber(std::vector<CameraConfig> cameras,
                                                            GrabberOptions options) {
  return std::unique_ptr<MultiCamera>(
      std::make_unique<LibcameraGrabber>(std::move(cameras), std::move(options)));
}

#else

namespace {

Error NoLibcamera() {
  return MakeError("this rigcal was built without libcamera (install libcamera-dev and rebuild)");
}

}  // namespace

bool HaveLibcameraBackend() { return false; }

Expected<std::vector<LibcameraCamera>> ListLibcameraBackendCameras() { return NoLibcamera(); }

Expected<std::unique_ptr<MultiCamera>> MakeLibcameraGrabber(std::vector<CameraConfig>,
                                                            GrabberOptions) {
  return NoLibcamera();
}

#endif

}  // namespace rigcal::capture
