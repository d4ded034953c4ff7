// SPDX-License-Identifier: Apache-2.0
#pragma once
// rigcal's frames -> OpenCV's camera frame, that of every export and of
// calib/apply
// (docs/formats.md, "Exports").
//
// rigcal's image space has x right, y up and z towards the viewer (the camera
// looks along -z); OpenCV's has y down and z forward: P_cv = F P_rigcal with
// F = diag(1, -1, -1).

#include <Eigen/Core>

#include "calib/model/rigid3.h"

namespace rigcal {

inline Eigen::Matrix3d CvFromRigcalAxes() { return Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal(); }

// Camera i's OpenCV frame from the master's OpenCV frame, x_i = R x_0 + t,
// from the relative orientation of result.json (P_master = R_i P_i + T_i,
// T_i in mm): R = F R_iᵀ F, t = -F R_iᵀ T_i (mm). OpenCV stereoCalibrate's
// R, T.
inline Rigid3d CvCamFromCvMaster(const Rigid3d& master_from_cam) {
  const Eigen::Matrix3d f = CvFromRigcalAxes();
  const Eigen::Matrix3d rt = master_from_cam.rotation.transpose();
  return {f * rt * f, -(f * rt * master_from_cam.translation)};
}

}  // namespace rigcal
