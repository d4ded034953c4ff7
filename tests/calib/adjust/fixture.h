// SPDX-License-Identifier: Apache-2.0
#pragma once
// A tiny hand-made fixture for the closed forms: points on three faces of a
// box and a few cameras looking at it. The accuracy tests use calib/sim.

#include <Eigen/Core>
#include <vector>

#include "calib/model/rig.h"
#include "calib/model/rotation.h"

namespace rigcal::testing {

// 7 x 5 points on each of the planes z = 0 (back wall), x = 0 and x = 1200
// (side walls): a non-coplanar field, mm.
inline std::vector<Eigen::Vector3d> BoxPoints() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 5; ++j) {
      points.emplace_back(200.0 * i, 200.0 * j, 0.0);
      if (i > 0 && i < 6) {
        points.emplace_back(0.0, 200.0 * j, 200.0 * i);
        points.emplace_back(1200.0, 200.0 * j, 200.0 * i);
      }
    }
  }
  return points;
}

// A webcam's interior orientation with every distortion term non-zero
// (camera_model.h order and units).
inline CameraInterior WebcamInterior(double f_mm) {
  CameraInterior c{};
  c[kX0] = 0.02;
  c[kY0] = -0.015;
  c[kF] = f_mm;
  c[kK1] = -0.012;
  c[kK2] = 4e-4;
  c[kP1] = 1e-4;
  c[kP2] = -8e-5;
  c[kB1] = 2e-4;
  c[kB2] = -1e-4;
  return c;
}

// A camera at `centre` looking at `target` with y roughly up (+Y).
inline Rigid3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d back = (centre - target).normalized();  // camera +z
  const Eigen::Vector3d right = Eigen::Vector3d::UnitY().cross(back).normalized();
  const Eigen::Vector3d up = back.cross(right);
  Rigid3d world_from_cam;
  world_from_cam.rotation.col(0) = right;
  world_from_cam.rotation.col(1) = up;
  world_from_cam.rotation.col(2) = back;
  world_from_cam.translation = centre;
  return world_from_cam;
}

}  // namespace rigcal::testing
