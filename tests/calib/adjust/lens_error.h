// SPDX-License-Identifier: Apache-2.0
#pragma once
// How far an estimated lens is from the true one, whatever its parameters.

#include <Eigen/SVD>
#include <cmath>
#include <vector>

#include "calib/model/lens_models.h"
#include "calib/sim/rig_generator.h"

namespace rigcal::testing {

// RMS over the camera's own image points of the pixel that the estimated
// lens gives the true lens's ray through each, after the rotation that best
// maps the true rays onto the estimated ones (a principal point traded for
// a turn of the camera projects the same; mrcal's projection difference):
// how far the model is off where it was measured, whatever its parameters.
// A ray the estimate cannot project counts as 1e3 px.
inline double ModelRmsPx(const CameraInterior& estimate, const SimCamera& truth,
                         const std::vector<Eigen::Vector2d>& pixels) {
  std::vector<Eigen::Vector3d> a, b;
  std::vector<Eigen::Vector2d> at;
  for (const Eigen::Vector2d& pixel : pixels) {
    Eigen::Vector3d ray_true, ray_estimate;
    if (!UnprojectPixel(truth.interior, truth.geometry, pixel, &ray_true) ||
        !UnprojectPixel(estimate, truth.geometry, pixel, &ray_estimate))
      continue;
    a.push_back(ray_true);
    b.push_back(ray_estimate);
    at.push_back(pixel);
  }
  if (a.empty()) return 1e3;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < a.size(); ++k) h += b[k] * a[k].transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  double sum = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    Eigen::Vector2d back;
    sum += ProjectCameraPoint(estimate, truth.geometry, rotation * a[k], &back)
               ? (back - at[k]).squaredNorm()
               : 1e6;
  }
  return std::sqrt(sum / static_cast<double>(a.size()));
}

}  // namespace rigcal::testing
