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
//             master_from_cam relative orientation (R_i, T_i);
//   point:    3 doubles, the object point (mm): a block only where it is
//             estimated (weighted control points, check point intersection);
//             fixed points live in the functor (the FixedPoint costs).

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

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

// A point in the frame of a pose block: for world_from_cam, the camera-frame
// point p_cam = R^T (x - Xs); for master_from_cam, the slave-frame point
// from a master-frame one. R^T is the rotation by the negated angle-axis,
// which costs less than building R in Jets.
template <typename T>
Eigen::Matrix<T, 3, 1> PointInPoseFrame(const T* pose, const Eigen::Matrix<T, 3, 1>& x) {
  const T inverse[3] = {-pose[0], -pose[1], -pose[2]};
  const T d[3] = {x[0] - pose[3], x[1] - pose[4], x[2] - pose[5]};
  Eigen::Matrix<T, 3, 1> p;
  ceres::AngleAxisRotatePoint(inverse, d, p.data());
  return p;
}

// The weighted collinearity residual of one image point, in pixels, from the
// object point in camera coordinates.
struct CollinearityResidual {
  Eigen::Vector2d observed_mm;  // measured image-plane point
  double scale = 1.0;           // sqrt(weight) / pixel pitch

  template <typename T>
  bool operator()(const T* interior, const Eigen::Matrix<T, 3, 1>& p_cam, T* residual) const {
    T proj_x, proj_y;
    if (!CorrectedFromCamera(interior, p_cam, &proj_x, &proj_y)) return false;
    T obs_x, obs_y;
    CorrectedFromMeasured(interior, T(observed_mm.x()), T(observed_mm.y()), &obs_x, &obs_y);
    residual[0] = (obs_x - proj_x) * scale;
    residual[1] = (obs_y - proj_y) * scale;
    return true;
  }

  // The same from a world_from_cam transform (reports, evaluation).
  bool operator()(const double* interior, const Rigid3d& world_from_cam,
                  const Eigen::Vector3d& x_world, double* residual) const {
    const Eigen::Vector3d p_cam =
        world_from_cam.rotation.transpose() * (x_world - world_from_cam.translation);
    return (*this)(interior, p_cam, residual);
  }
};

// An image point of a camera whose own exterior orientation is a block:
// method A, and the master in method B. Blocks: interior, pose, point (a
// weighted control point or an intersected check point).
struct ShotCost {
  CollinearityResidual residual;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_cam, const T* point, T* r) const {
    return residual(
        interior,
        PointInPoseFrame(world_from_cam, Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval()),
        r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale) {
    return new ceres::AutoDiffCostFunction<ShotCost, 2, kNumInteriorParams, kPoseSize, 3>(
        new ShotCost{{observed_mm, scale}});
  }
};

// ShotCost of a point held fixed: the point is kept in the functor, so no
// derivatives are taken with respect to it. Blocks: interior, pose.
struct FixedPointShotCost {
  CollinearityResidual residual;
  Eigen::Vector3d point;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_cam, T* r) const {
    return residual(interior, PointInPoseFrame(world_from_cam, point.cast<T>().eval()), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale,
                                     const Eigen::Vector3d& point) {
    return new ceres::AutoDiffCostFunction<FixedPointShotCost, 2, kNumInteriorParams, kPoseSize>(
        new FixedPointShotCost{{observed_mm, scale}, point});
  }
};

// An image point of a slave in method B (eq. 3): its exterior orientation is
// world_from_master_k * master_from_cam_i. Blocks: interior, master pose of
// the epoch, relative orientation of the slave, point.
struct SlaveCost {
  CollinearityResidual residual;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_master, const T* master_from_cam,
                  const T* point, T* r) const {
    const Eigen::Matrix<T, 3, 1> p_master =
        PointInPoseFrame(world_from_master, Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval());
    return residual(interior, PointInPoseFrame(master_from_cam, p_master), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale) {
    return new ceres::AutoDiffCostFunction<SlaveCost, 2, kNumInteriorParams, kPoseSize, kPoseSize,
                                           3>(new SlaveCost{{observed_mm, scale}});
  }
};

// SlaveCost of a point held fixed. Blocks: interior, master pose, relative
// orientation.
struct FixedPointSlaveCost {
  CollinearityResidual residual;
  Eigen::Vector3d point;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_master, const T* master_from_cam,
                  T* r) const {
    const Eigen::Matrix<T, 3, 1> p_master =
        PointInPoseFrame(world_from_master, point.cast<T>().eval());
    return residual(interior, PointInPoseFrame(master_from_cam, p_master), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale,
                                     const Eigen::Vector3d& point) {
    return new ceres::AutoDiffCostFunction<FixedPointSlaveCost, 2, kNumInteriorParams, kPoseSize,
                                           kPoseSize>(
        new FixedPointSlaveCost{{observed_mm, scale}, point});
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
