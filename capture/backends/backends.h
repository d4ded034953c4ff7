// SPDX-License-Identifier: Apache-2.0
#pragma once
// The capture backends of this build, by name: "v4l2" always (V4l2Grabber,
// capture/grabber.h), "libcamera" when Debian's libcamera-dev was found at
// build time (capture/libcamera/). Callers ask here instead of testing the
// build themselves; without libcamera every libcamera call fails with one
// line that says so.

#include <memory>
#include <string>
#include <vector>

#include "capture/grabber.h"
#include "capture/libcamera/libcamera_backend.h"  // LibcameraCamera; no libcamera header
#include "util/expected.h"

namespace rigcal::capture {

// Whether this build has the libcamera backend.
bool HaveLibcameraBackend();

// libcamera's cameras (empty: none). Fails when the backend is missing or
// its camera manager cannot start.
Expected<std::vector<LibcameraCamera>> ListLibcameraBackendCameras();

// A grabber over libcamera cameras (CameraConfig::id is the libcamera id).
// Fails when the backend is missing.
Expected<std::unique_ptr<MultiCamera>> MakeLibcameraGrabber(std::vector<CameraConfig> cameras,
                                                            GrabberOptions options);

}  // namespace rigcal::capture
