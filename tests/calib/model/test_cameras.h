// SPDX-License-Identifier: Apache-2.0
#pragma once
// Cameras shared by the model tests: the default webcam of the simulator
// (1920x1080, 2.5 µm, ~60° horizontal field of view) with strong distortion.

#include "calib/model/camera_model.h"

namespace rigcal::testing {

inline ImageGeometry WebcamGeometry() { return {1920, 1080, 0.0025}; }

// About 12% barrel at the corners, plus decentring and affinity well above
// what a real webcam shows.
inline CameraInterior StronglyDistortedWebcam() {
  CameraInterior c;
  c[kX0] = 0.021;
  c[kY0] = -0.013;
  c[kF] = 4.16;
  c[kK1] = -0.016;
  c[kK2] = 0.0006;
  c[kP1] = 2.0e-4;
  c[kP2] = -1.5e-4;
  c[kB1] = 3.0e-4;
  c[kB2] = -2.0e-4;
  return c;
}

}  // namespace rigcal::testing
