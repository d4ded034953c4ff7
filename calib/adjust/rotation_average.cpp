// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/rotation_average.h"

#include <algorithm>
#include <cmath>

#include "calib/model/rotation.h"

namespace rigcal {

double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return AngleAxisFromRotation(a.transpose() * b).norm();
}

Eigen::Matrix3d AverageRotations(const std::vector<Eigen::Matrix3d>& rotations) {
  if (rotations.empty()) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& r : rotations) sum += r;
  Eigen::Matrix3d mean = NearestRotation(sum);
  for (int it = 0; it < 20; ++it) {
    Eigen::Vector3d num = Eigen::Vector3d::Zero();
    double den = 0.0;
    for (const auto& r : rotations) {
      const Eigen::Vector3d v = AngleAxisFromRotation(mean.transpose() * r);
      const double w = 1.0 / std::max(v.norm(), 1e-9);
      num += w * v;
      den += w;
    }
    const Eigen::Vector3d step = num / den;
    mean = mean * RotationFromAngleAxis(step.data());
    if (step.norm() < 1e-12) break;
  }
  return mean;
}

Rigid3d AverageRigid(const std::vector<Rigid3d>& transforms) {
  Rigid3d mean;
  if (transforms.empty()) return mean;
  std::vector<Eigen::Matrix3d> rotations;
  for (const auto& t : transforms) rotations.push_back(t.rotation);
  mean.rotation = AverageRotations(rotations);
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> v;
    for (const auto& t : transforms) v.push_back(t.translation(axis));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    double med = v[v.size() / 2];
    if (v.size() % 2 == 0) {
      med = 0.5 * (med + *std::max_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2)));
    }
    mean.translation(axis) = med;
  }
  return mean;
}

}  // namespace rigcal
