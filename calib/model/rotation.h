// SPDX-License-Identifier: Apache-2.0
#pragma once
// Rotations of docs/camera-model.md: R = R_φ(about Y) · R_ω(about X) · R_κ(about Z)
// turns image space into object space (R = world_from_cam rotation). Angles
// in radians; reports convert to degrees. φωκ is a report format only; the
// solver works with angle-axis or quaternions, converted here.

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace rigcal {

//   a1 = cosφ cosκ - sinφ sinω sinκ   a2 = -cosφ sinκ - sinφ sinω cosκ   a3 = -sinφ cosω
//   b1 =  cosω sinκ                   b2 =  cosω cosκ                    b3 = -sinω
//   c1 = sinφ cosκ + cosφ sinω sinκ   c2 = -sinφ sinκ + cosφ sinω cosκ   c3 =  cosφ cosω
//   R = [[a1 a2 a3], [b1 b2 b3], [c1 c2 c3]]
template <typename T>
Eigen::Matrix<T, 3, 3> RotationFromPhiOmegaKappa(const T& phi, const T& omega, const T& kappa) {
  using std::cos;
  using std::sin;
  const T sp = sin(phi), cp = cos(phi);
  const T so = sin(omega), co = cos(omega);
  const T sk = sin(kappa), ck = cos(kappa);
  Eigen::Matrix<T, 3, 3> r;
  r(0, 0) = cp * ck - sp * so * sk;
  r(0, 1) = -cp * sk - sp * so * ck;
  r(0, 2) = -sp * co;
  r(1, 0) = co * sk;
  r(1, 1) = co * ck;
  r(1, 2) = -so;
  r(2, 0) = sp * ck + cp * so * sk;
  r(2, 1) = -sp * sk + cp * so * ck;
  r(2, 2) = cp * co;
  return r;
}

// (φ, ω, κ) in radians with ω in [-π/2, π/2] and φ, κ in (-π, π]. At
// ω = ±π/2 (gimbal lock) only φ ± κ is defined; κ = 0 is returned.
inline Eigen::Vector3d PhiOmegaKappaFromRotation(const Eigen::Matrix3d& r) {
  const double sin_omega = std::clamp(-r(1, 2), -1.0, 1.0);
  const double omega = std::asin(sin_omega);
  const double cos_omega = std::hypot(r(1, 0), r(1, 1));
  if (cos_omega < 1e-12) {
    // a1 = cos(φ ± κ), c1 = sin(φ ± κ) with κ = 0.
    return {std::atan2(r(2, 0), r(0, 0)), omega, 0.0};
  }
  return {std::atan2(-r(0, 2), r(2, 2)), omega, std::atan2(r(1, 0), r(1, 1))};
}

inline Eigen::Vector3d PhiOmegaKappaDegFromRotation(const Eigen::Matrix3d& r) {
  return PhiOmegaKappaFromRotation(r) * (180.0 / M_PI);
}

// Angle-axis vector (axis times angle, radians) -> rotation matrix.
template <typename T>
Eigen::Matrix<T, 3, 3> RotationFromAngleAxis(const T* angle_axis) {
  Eigen::Matrix<T, 3, 3> r;
  ceres::AngleAxisToRotationMatrix(angle_axis, ceres::ColumnMajorAdapter3x3(r.data()));
  return r;
}

inline Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& r) {
  Eigen::Vector3d aa;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(r.data()), aa.data());
  return aa;
}

// Quaternion in Eigen's storage order (x, y, z, w), as
// ceres::EigenQuaternionManifold expects.
template <typename T>
Eigen::Matrix<T, 3, 3> RotationFromQuaternion(const T* xyzw) {
  const Eigen::Map<const Eigen::Quaternion<T>> q(xyzw);
  return q.normalized().toRotationMatrix();
}

inline Eigen::Vector4d QuaternionFromRotation(const Eigen::Matrix3d& r) {
  const Eigen::Quaterniond q(r);
  return q.normalized().coeffs();
}

// The nearest rotation to a 3x3 matrix (Frobenius norm), via SVD.
inline Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace rigcal
