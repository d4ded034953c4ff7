// SPDX-License-Identifier: Apache-2.0
#pragma once
// A rigid transform b_from_a: x_b = rotation · x_a + translation.
//
// An exterior orientation is world_from_cam: rotation = R of docs/camera-model.md
// (image space -> object space) and translation = the projection centre Xs in
// object space. A slave's relative orientation is master_from_cam with the
// master's image space as rig frame: rotation = R_i, translation = T_i.

#include <Eigen/Core>
#include <Eigen/LU>

namespace rigcal {

template <typename T>
struct Rigid3T {
  Eigen::Matrix<T, 3, 3> rotation = Eigen::Matrix<T, 3, 3>::Identity();
  Eigen::Matrix<T, 3, 1> translation = Eigen::Matrix<T, 3, 1>::Zero();

  Eigen::Matrix<T, 3, 1> operator*(const Eigen::Matrix<T, 3, 1>& x) const {
    return rotation * x + translation;
  }

  // (c_from_b * b_from_a) = c_from_a.
  Rigid3T operator*(const Rigid3T& b_from_a) const {
    return {rotation * b_from_a.rotation, rotation * b_from_a.translation + translation};
  }

  Rigid3T Inverse() const {
    const Eigen::Matrix<T, 3, 3> rt = rotation.transpose();
    return {rt, -(rt * translation)};
  }
};

using Rigid3d = Rigid3T<double>;

}  // namespace rigcal
