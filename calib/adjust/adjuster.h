// SPDX-License-Identifier: Apache-2.0
#pragma once
// The adjustment's worker, shared by adjustment.cpp (the solves and the
// reweighting), adjustment_problem.cpp (the observations, the Ceres problem
// and its determinacy) and adjustment_collect.cpp (the result, its
// precision). Private to calib/adjust: nothing outside it includes this.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/cost.h"

namespace rigcal::adjust_internal {

// One image point taking part in the adjustment.
struct Observation {
  int epoch = 0;
  int camera = 0;
  uint16_t code = 0;
  Eigen::Vector2d pixel;
  Eigen::Vector2d measured;    // in the camera's lens model's coordinates (MeasuredFromPixel)
  double robust_weight = 1.0;  // 0 = rejected
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();
  bool projects = true;  // whether the model held the point at the last ComputeResiduals
};

// The unknowns, in the blocks cost.h describes.
struct Unknowns {
  std::vector<CameraInterior> interiors;
  std::vector<std::vector<std::array<double, kPoseSize>>> shot_poses;  // [epoch][camera], method A
  std::vector<std::array<double, kPoseSize>> master_poses;             // [epoch], method B
  std::vector<std::array<double, kPoseSize>> relative;                 // [camera], method B
  std::map<uint16_t, Eigen::Vector3d> points;
  std::vector<std::array<double, kPoseSize>> planes;  // world_from_plane, unsurveyed fields
};

class Adjuster {
 public:
  Adjuster(const CalibrationData& data, const InitialState& start, const AdjustmentOptions& options)
      : data_(data), start_(start), options_(options), m_(data.num_cameras()) {}

  Expected<AdjustmentResult> Run();

 private:
  bool rig() const { return options_.method == Method::kRig; }
  Status Setup();
  double* PoseOf(const Observation& o);
  // Takes out of the adjustment every pose left with fewer than
  // min_pose_points image points in use, with its image points (adjustment.h),
  // warning about each; *dropped says whether any was. Fails when a camera
  // loses its every image so.
  Status DropUndeterminedPoses(std::vector<std::string>* warnings, bool* dropped);
  // A problem of the current weights, with `loss` (or none) on every image
  // point; the problem does not own it.
  std::unique_ptr<ceres::Problem> Build(ceres::LossFunction* loss);
  Status CheckDetermined(ceres::Problem* problem, std::vector<std::string>* warnings);
  void ComputeResiduals();
  bool Reweight(const std::vector<double>& sigma_before);
  // The variance components of an unsurveyed field's nominal positions
  // (in the plane, across it) from the current residuals; true when they
  // moved by more than 1 %.
  bool ReweightNominal();
  // The σ a nominal position is weighted with: as stated, times its
  // variance component (mm).
  double NominalSigmaIn(const ControlPoint& cp) const;
  double NominalSigmaAcross(const ControlPoint& cp) const;
  void Collect(ceres::Problem* problem, AdjustmentResult* result);
  // Collect's stages, in its order (adjustment_collect.cpp).
  void CollectPoses(AdjustmentResult* result) const;
  void CollectSigma0(ceres::Problem* problem, AdjustmentResult* result) const;
  void CollectCameras(AdjustmentResult* result) const;
  void CollectResiduals(AdjustmentResult* result) const;
  void CollectField(ceres::Problem* problem, AdjustmentResult* result) const;
  // Q's blocks (tangent space, row-major) of the unknowns a and b.
  using CovarianceBlock = std::function<void(const double*, const double*, double*)>;
  void CollectCovariance(ceres::Problem* problem, AdjustmentResult* result);
  void CovarianceUnknowns(ceres::Problem* problem, std::vector<double*>* poses,
                          std::vector<double*>* cameras);
  bool ComputeSparseCovariance(ceres::Problem* problem, const AdjustmentResult& result,
                               ceres::Covariance* covariance);
  // Fills c's interior σ, covariance and correlations; *free gets the
  // interior's free parameters (none when it is held).
  void InteriorCovariance(ceres::Problem* problem, int i, const CovarianceBlock& block, double s0sq,
                          CameraAdjustment* c, std::vector<int>* free);
  void RelativeCovariance(int i, const CovarianceBlock& block, double s0sq,
                          const std::vector<int>& free, CameraAdjustment* c);

  const CalibrationData& data_;
  const InitialState& start_;
  const AdjustmentOptions& options_;
  const int m_;
  std::vector<Observation> obs_;
  Unknowns x_;
  std::vector<double> sigma_;           // per camera, px, as weighted (not below min_sigma_px)
  std::vector<double> sigma_estimate_;  // per camera, px, the last estimate (Reweight)
  double sigma_ref_ = 1.0;
  // An unsurveyed field's nominal positions: a-posteriori σ over the stated
  // one, in the plane and across it; their redundancy (ReweightNominal).
  double nominal_factor_in_ = 1.0, nominal_factor_across_ = 1.0;
  double nominal_redundancy_in_ = 0.0, nominal_redundancy_across_ = 0.0;
  int redundancy_ = 0;  // T
  int equations_ = 0;   // n
  int unknowns_ = 0;    // h
  std::vector<bool> epoch_used_;
  std::vector<std::vector<bool>> shot_used_;
  // Per camera, from the last Build: its image residual blocks and equations.
  std::vector<std::vector<ceres::ResidualBlockId>> camera_blocks_;
  std::vector<int> camera_equations_;
  std::vector<int> images_;
  // The rotations of the pose blocks at the point being evaluated, shared
  // by the image points' costs (cost.h); it outlives the problems.
  PoseFrames frames_;
};

}  // namespace rigcal::adjust_internal
