// SPDX-License-Identifier: Apache-2.0
#pragma once
// The labeller's camera model: field points (mm) -> image (px), fitted to
// labelled markers. A 3x4 DLT projection when the points span space, a
// plane homography when they are coplanar; either one after a radial
// undistortion of the measured points about the image centre,
//
//   undistorted = c + (measured - c) (1 + k |measured - c|² / d²),
//
// (c the image centre, d its half diagonal), the form of docs/camera-model.md's
// radial term, which is computed from the measured point. With k, a
// 100-degree lens's 10 % of barrel distortion at the corners leaves residuals
// of a pixel or two, not tens; guided matching needs no more.

#include <Eigen/Core>
#include <opencv2/core/types.hpp>
#include <optional>
#include <vector>

namespace rigcal::decode {

class Resection {
 public:
  // Fits with the radial coefficient `k` given. nullopt with fewer than four
  // points or a degenerate set. With `physical`, the DLT (or, for points
  // on one plane, the plane's homography) is then refined as a camera with
  // square pixels, no skew and its principal point at the image centre (7
  // parameters: pose and focal length; robust, Huber-weighted): the DLT's 11
  // can absorb a group of wrong labels on a second plane, such a camera
  // cannot, and from one plane it still predicts the others, as well as
  // PredictionSigma says. It stays the DLT (the homography) when the
  // refinement fails.
  static std::optional<Resection> Fit(const std::vector<Eigen::Vector3d>& world,
                                      const std::vector<Eigen::Vector2d>& image, cv::Size size,
                                      double k, bool physical = false);

  // The radial coefficient that minimises the median reprojection residual
  // (robust to a minority of wrong labels), searched over [-0.3, 0.5]; 0
  // when the points leave it undetermined. With `about` (the estimate from
  // a subset of these points), only within 0.05 of it.
  static double EstimateRadial(const std::vector<Eigen::Vector3d>& world,
                               const std::vector<Eigen::Vector2d>& image, cv::Size size,
                               std::optional<double> about = std::nullopt);

  // Image (measured, px) of a field point; nullopt behind the camera or,
  // for a plane model, off its plane.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& world) const;

  // The projection centre in field coordinates (mm); nullopt for a plane
  // model, which does not fix it.
  std::optional<Eigen::Vector3d> CameraCentre() const;

  bool planar() const { return planar_; }
  bool physical() const { return physical_; }

  // For a physical camera: the standard deviation (px, both axes together)
  // of the image of `world` from the fitted parameters' covariance, that is
  // how well the points the fit rests on fix it there. 0 for other models.
  double PredictionSigma(const Eigen::Vector3d& world) const;
  double radial() const { return k_; }

 private:
  Eigen::Vector3d PlaneCoords(const Eigen::Vector3d& world) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& measured) const;
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const;
  // Replaces p_ by the refined camera; false when it does not converge to one.
  bool RefinePhysical(const std::vector<Eigen::Vector3d>& world,
                      const std::vector<Eigen::Vector2d>& undistorted);

  Eigen::Vector3d mean_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d basis_ = Eigen::Matrix3d::Identity();
  double scale_ = 1.0;
  bool planar_ = true;
  bool physical_ = false;
  Eigen::Matrix3d cam_r_ = Eigen::Matrix3d::Identity();  // physical: world -> camera
  Eigen::Vector3d cam_t_ = Eigen::Vector3d::Zero();
  double cam_f_ = 0.0;
  Eigen::Matrix<double, 7, 7> cov_ = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix3d h_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 3, 4> p_ = Eigen::Matrix<double, 3, 4>::Zero();
  Eigen::Vector2d centre_ = Eigen::Vector2d::Zero();
  double inv_d2_ = 1.0;
  double k_ = 0.0;
};

}  // namespace rigcal::decode
