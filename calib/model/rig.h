// SPDX-License-Identifier: Apache-2.0
#pragma once
// The rig of docs/camera-model.md (paper eqs. 3-4): master and slaves.
//
// For epoch k the master has exterior orientation world_from_master_k =
// (R_0k, Xs_0k); slave i has the constant relative orientation
// master_from_cam_i = (R_i, T_i), T_i in mm in the master's image space (one
// vocabulary throughout: a_from_b maps b's coordinates into a's frame).

#include "calib/model/camera_model.h"
#include "calib/model/lens_models.h"
#include "calib/model/rigid3.h"
#include "calib/model/rotation.h"

namespace rigcal {

// Eq. 3: Xs_ik = R_0k T_i + Xs_0k, R_ik = R_0k R_i.
template <typename T>
Rigid3T<T> WorldFromCam(const Rigid3T<T>& world_from_master, const Rigid3T<T>& master_from_cam) {
  return world_from_master * master_from_cam;
}

// Eq. 4: camera u relative to camera v, v_from_u: T_u^v = R_v^T (Xs_u - Xs_v),
// R_u^v = R_v^T R_u.
template <typename T>
Rigid3T<T> RelativeOrientation(const Rigid3T<T>& world_from_u, const Rigid3T<T>& world_from_v) {
  return world_from_v.Inverse() * world_from_u;
}

// Object point -> measured image-plane point (mm) of a camera with exterior
// orientation world_from_cam. False when the point is behind the camera or
// the distortion cannot be inverted there.
template <typename T>
bool ProjectToMeasured(const T* interior, const Rigid3T<T>& world_from_cam,
                       const Eigen::Matrix<T, 3, 1>& x_world, T* x, T* y,
                       const NewtonOptions& options = {}) {
  // p_cam = R^T (X - Xs): (a1 ΔX + b1 ΔY + c1 ΔZ, ...), the collinearity terms.
  const Eigen::Matrix<T, 3, 1> p_cam =
      world_from_cam.rotation.transpose() * (x_world - world_from_cam.translation);
  return MeasuredFromCamera(interior, p_cam, x, y, options);
}

// Object point -> pixel of a camera of any lens model (lens_models.h); for
// fraser with the given Newton options.
inline bool ProjectToPixel(const CameraInterior& interior, const ImageGeometry& geometry,
                           const Rigid3d& world_from_cam, const Eigen::Vector3d& x_world,
                           Eigen::Vector2d* pixel, const NewtonOptions& options = {}) {
  if (interior.model != LensModelId::kFraser) {
    const Eigen::Vector3d p_cam =
        world_from_cam.rotation.transpose() * (x_world - world_from_cam.translation);
    return ProjectCameraPoint(interior, geometry, p_cam, pixel);
  }
  double x, y;
  if (!ProjectToMeasured(interior.data(), world_from_cam, x_world, &x, &y, options)) return false;
  PixelFromImagePlane(geometry, x, y, &pixel->x(), &pixel->y());
  return true;
}

}  // namespace rigcal
