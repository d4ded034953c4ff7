#pragma once
// Cost functors of the adjustment (camera-model.md, paper eq. 1).
//
// The residual is the collinearity equation in corrected coordinates, as the
// paper writes it: the measured point corrected by the distortion evaluated
// at the measured point, minus the projection of the object point,
//   r = ((x̄ - Δx) - (-f X_cam/Z_cam), (ȳ - Δy) - (-f Y_cam/Z_cam)) / s,
// divided by the pixel pitch s so it reads in pixels, and multiplied by the
// observation's square-root weight.
//
// Parameter blocks:
//   interior: 9 doubles in the order of camera_model.h;
//   pose:     6 doubles, world_from_cam angle-axis (3, radians) then the
//             projection centre Xs (3, mm) - an exterior orientation, or a
//             master_from_slave relative orientation (R_i, T_i);
//   point:    3 doubles, the object point (mm), constant unless weighted.

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "calib/model/camera_model.h"
#include "calib/model/rig.h"
#include "calib/model/rotation.h"

namespace rigcal {

inline constexpr int kPoseSize = 6;

template <typename T>
Rigid3T<T> RigidFromPose(const T* pose) {
  return {RotationFromAngleAxis(pose), Eigen::Map<const Eigen::Matrix<T, 3, 1>>(pose + 3)};
}

inline void PoseFromRigid(const Rigid3d& rigid, double* pose) {
  const Eigen::Vector3d aa = AngleAxisFromRotation(rigid.rotation);
  for (int k = 0; k < 3; ++k) {
    pose[k] = aa(k);
    pose[3 + k] = rigid.translation(k);
  }
}

// The weighted collinearity residual of one image point, in pixels.
struct CollinearityResidual {
  Eigen::Vector2d observed_mm;  // measured image-plane point
  double scale = 1.0;           // sqrt(weight) / pixel pitch

  template <typename T>
  bool operator()(const T* interior, const Rigid3T<T>& world_from_cam,
                  const Eigen::Matrix<T, 3, 1>& x_world, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p_cam =
        world_from_cam.rotation.transpose() * (x_world - world_from_cam.translation);
    T proj_x, proj_y;
    if (!CorrectedFromCamera(interior, p_cam, &proj_x, &proj_y)) return false;
    T obs_x, obs_y;
    CorrectedFromMeasured(interior, T(observed_mm.x()), T(observed_mm.y()), &obs_x, &obs_y);
    residual[0] = (obs_x - proj_x) * scale;
    residual[1] = (obs_y - proj_y) * scale;
    return true;
  }
};

// An image point of a camera whose own exterior orientation is a block:
// method A, and the master in method B. Blocks: interior, pose, point.
struct ShotCost {
  CollinearityResidual residual;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_cam, const T* point, T* r) const {
    return residual(interior, RigidFromPose(world_from_cam),
                    Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval(), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale) {
    return new ceres::AutoDiffCostFunction<ShotCost, 2, kNumInteriorParams, kPoseSize, 3>(
        new ShotCost{{observed_mm, scale}});
  }
};

// An image point of a slave in method B (eq. 3): its exterior orientation is
// world_from_master_k * master_from_slave_i. Blocks: interior, master pose of
// the epoch, relative orientation of the slave, point.
struct SlaveCost {
  CollinearityResidual residual;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_master, const T* master_from_slave,
                  const T* point, T* r) const {
    return residual(interior,
                    WorldFromSlave(RigidFromPose(world_from_master), RigidFromPose(master_from_slave)),
                    Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval(), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale) {
    return new ceres::AutoDiffCostFunction<SlaveCost, 2, kNumInteriorParams, kPoseSize,
                                           kPoseSize, 3>(new SlaveCost{{observed_mm, scale}});
  }
};

// A surveyed control point with a-priori standard deviation sigma_mm, as a
// weighted observation of the point block: r = (X - X_surveyed) / sigma.
struct ControlPointPrior {
  Eigen::Vector3d surveyed;
  double sigma_mm = 1.0;

  template <typename T>
  bool operator()(const T* point, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (point[k] - surveyed(k)) / sigma_mm;
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& surveyed, double sigma_mm) {
    return new ceres::AutoDiffCostFunction<ControlPointPrior, 3, 3>(
        new ControlPointPrior{surveyed, sigma_mm});
  }
};

}  // namespace rigcal
