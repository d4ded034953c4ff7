// SPDX-License-Identifier: Apache-2.0
#pragma once
// OpenCV's pinhole camera with its distortion: the model every export target
// reads (OpenCV, ROS plumb_bob, Kalibr pinhole-radtan, COLMAP OPENCV, mrcal
// LENSMODEL_OPENCV8), templated so Ceres autodiff runs it.
//
// Frame: OpenCV's camera frame, x right, y down, z forward. A point p
// projects through its normalised point (x, y) = (p.x / p.z, p.y / p.z):
//   r² = x² + y²
//   radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
//   x_d = x radial + 2 p1 x y + p2 (r² + 2 x²)
//   y_d = y radial + p1 (r² + 2 y²) + 2 p2 x y
//   col = fx x_d + cx,   row = fy y_d + cy
// in OpenCV's pixel convention ((0, 0) the centre of the top-left pixel).
//
// Parameter order, everywhere (OpenCV's and mrcal's):
//   fx fy cx cy [px], k1 k2 p1 p2 k3 k4 k5 k6 [1].
// A model with fewer coefficients holds the others at 0.

#include <array>
#include <span>
#include <string_view>

namespace rigcal {

enum class DistortionModel {
  kRadTan4,    // k1 k2 p1 p2: Kalibr radtan, COLMAP OPENCV
  kPlumbBob5,  // k1 k2 p1 p2 k3: OpenCV's default, ROS plumb_bob
  kRational8,  // k1 k2 p1 p2 k3 k4 k5 k6: OpenCV CALIB_RATIONAL_MODEL, mrcal OPENCV8
};

inline constexpr int NumDistortionCoefficients(DistortionModel model) {
  switch (model) {
    case DistortionModel::kRadTan4:
      return 4;
    case DistortionModel::kPlumbBob5:
      return 5;
    case DistortionModel::kRational8:
      return 8;
  }
  return 0;
}

std::string_view DistortionModelName(DistortionModel model);

enum PinholeParam : int { kFx = 0, kFy, kCx, kCy, kDistortion0, kNumPinholeParams = 12 };

struct PinholeCamera {
  DistortionModel model = DistortionModel::kPlumbBob5;
  std::array<double, kNumPinholeParams> params{};

  double fx() const { return params[kFx]; }
  double fy() const { return params[kFy]; }
  double cx() const { return params[kCx]; }
  double cy() const { return params[kCy]; }
  // The model's coefficients in OpenCV's order (4, 5 or 8 of them).
  std::span<const double> distortion() const {
    return std::span<const double>(params).subspan(kDistortion0, NumDistortionCoefficients(model));
  }
};

// Normalised point (x, y) -> pixel (col, row); params in the order above.
template <typename T>
void PinholePixelFromNormalised(const T* params, const T& x, const T& y, T* col, T* row) {
  const T* d = params + kDistortion0;
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2;
  const T r6 = r4 * r2;
  const T radial =
      (1.0 + d[0] * r2 + d[1] * r4 + d[4] * r6) / (1.0 + d[5] * r2 + d[6] * r4 + d[7] * r6);
  const T& p1 = d[2];
  const T& p2 = d[3];
  const T xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const T yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  *col = params[kFx] * xd + params[kCx];
  *row = params[kFy] * yd + params[kCy];
}

}  // namespace rigcal
