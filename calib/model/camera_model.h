// SPDX-License-Identifier: Apache-2.0
#pragma once
// The 9-parameter camera of docs/camera-model.md.
//
// Frames and units:
//  - pixel (col, row): (0,0) is the centre of the top-left pixel, col right,
//    row down;
//  - image plane (x, y) in mm: origin at the image centre, x right, y up,
//    x = (col - (W-1)/2) s, y = ((H-1)/2 - row) s, pitch s in mm (s = 1 makes
//    every "mm" read "px");
//  - camera (image space): origin at the projection centre, axes parallel to
//    x, y, z towards the viewer; the camera looks along -z.
//
// Interior parameter order, everywhere (solver blocks, files, reports):
//   x0, y0 [mm], f [mm], k1 [mm^-2], k2 [mm^-4], p1, p2 [mm^-1], b1, b2 [1].
//
// Distortion is evaluated at the measured (distorted) point (Fraser 1997):
//   x̄ = x - x0, ȳ = y - y0, r² = x̄² + ȳ²
//   Δx = x̄ (k1 r² + k2 r⁴) + p1 (r² + 2 x̄²) + 2 p2 x̄ ȳ + b1 x̄ + b2 ȳ
//   Δy = ȳ (k1 r² + k2 r⁴) + 2 p1 x̄ ȳ + p2 (r² + 2 ȳ²)
// and the corrected point, relative to the principal point, is
// (x̄ - Δx, ȳ - Δy). Collinearity: x̄ - Δx = -f X_cam / Z_cam,
// ȳ - Δy = -f Y_cam / Z_cam.
//
// Every function is templated on the scalar so Ceres autodiff runs this code,
// and on K3: with K3 the radial term gains k3 r⁶, k3 (mm⁻⁶) at index kK3
// after b2 (`fraser-k3` of lens_models.h; the other models live there).

#include <Eigen/Core>
#include <array>
#include <string_view>

#include "calib/model/lens_model_id.h"
#include "calib/model/scalar.h"

namespace rigcal {

enum InteriorParam : int { kX0 = 0, kY0, kF, kK1, kK2, kP1, kP2, kB1, kB2, kNumInteriorParams };
// fraser-k3's tenth parameter.
inline constexpr int kK3 = kNumInteriorParams;

inline constexpr std::array<std::string_view, kNumInteriorParams> kInteriorParamNames = {
    "x0", "y0", "f", "k1", "k2", "p1", "p2", "b1", "b2"};

// Interior orientation and distortion of one camera: its lens model and that
// model's parameters in the model's order (lens_models.h; for `fraser` the
// order above), the rest of `params` zero.
struct CameraInterior {
  LensModelId model = LensModelId::kFraser;
  std::array<double, kMaxInteriorParams> params{};

  int size() const { return NumInteriorParams(model); }
  double* data() { return params.data(); }
  const double* data() const { return params.data(); }
  double& operator[](int i) { return params[static_cast<size_t>(i)]; }
  double operator[](int i) const { return params[static_cast<size_t>(i)]; }

  static CameraInterior Ideal(double f) {
    CameraInterior c;
    c[kF] = f;
    return c;
  }
};

// Size and pixel pitch of an image. pixel_size_mm = 1 when the pitch is
// unknown: image-plane "mm" are then pixels.
struct ImageGeometry {
  int width = 0;
  int height = 0;
  double pixel_size_mm = 1.0;
};

template <typename T>
void ImagePlaneFromPixel(const ImageGeometry& g, const T& col, const T& row, T* x, T* y) {
  *x = (col - 0.5 * (g.width - 1)) * g.pixel_size_mm;
  *y = (0.5 * (g.height - 1) - row) * g.pixel_size_mm;
}

template <typename T>
void PixelFromImagePlane(const ImageGeometry& g, const T& x, const T& y, T* col, T* row) {
  *col = x / g.pixel_size_mm + 0.5 * (g.width - 1);
  *row = 0.5 * (g.height - 1) - y / g.pixel_size_mm;
}

// Δx, Δy at the point (x̄, ȳ) relative to the principal point.
template <bool K3 = false, typename T>
void Distortion(const T* interior, const T& xb, const T& yb, T* dx, T* dy) {
  const T r2 = xb * xb + yb * yb;
  T radial = interior[kK1] * r2 + interior[kK2] * r2 * r2;
  if constexpr (K3) radial += interior[kK3] * r2 * r2 * r2;
  const T& p1 = interior[kP1];
  const T& p2 = interior[kP2];
  *dx = xb * radial + p1 * (r2 + 2.0 * xb * xb) + 2.0 * p2 * xb * yb + interior[kB1] * xb +
        interior[kB2] * yb;
  *dy = yb * radial + 2.0 * p1 * xb * yb + p2 * (r2 + 2.0 * yb * yb);
}

// Jacobian of (Δx, Δy) with respect to (x̄, ȳ), row-major [dΔx/dx̄, dΔx/dȳ,
// dΔy/dx̄, dΔy/dȳ].
template <bool K3 = false, typename T>
void DistortionJacobian(const T* interior, const T& xb, const T& yb, T* j) {
  const T r2 = xb * xb + yb * yb;
  const T& k1 = interior[kK1];
  const T& k2 = interior[kK2];
  const T& p1 = interior[kP1];
  const T& p2 = interior[kP2];
  T radial = k1 * r2 + k2 * r2 * r2;
  T dradial_dr2 = k1 + 2.0 * k2 * r2;  // d(radial)/d(r²)
  if constexpr (K3) {
    radial += interior[kK3] * r2 * r2 * r2;
    dradial_dr2 += 3.0 * interior[kK3] * r2 * r2;
  }
  j[0] = radial + 2.0 * xb * xb * dradial_dr2 + 6.0 * p1 * xb + 2.0 * p2 * yb + interior[kB1];
  j[1] = 2.0 * xb * yb * dradial_dr2 + 2.0 * p1 * yb + 2.0 * p2 * xb + interior[kB2];
  j[2] = 2.0 * xb * yb * dradial_dr2 + 2.0 * p1 * yb + 2.0 * p2 * xb;
  j[3] = radial + 2.0 * yb * yb * dradial_dr2 + 2.0 * p1 * xb + 6.0 * p2 * yb;
}

// Measured image-plane point (x, y) -> corrected point (x̄ - Δx, ȳ - Δy),
// relative to the principal point. Closed form: the spec evaluates the
// distortion at the measured point.
template <bool K3 = false, typename T>
void CorrectedFromMeasured(const T* interior, const T& x, const T& y, T* xc, T* yc) {
  const T xb = x - interior[kX0];
  const T yb = y - interior[kY0];
  T dx, dy;
  Distortion<K3>(interior, xb, yb, &dx, &dy);
  *xc = xb - dx;
  *yc = yb - dy;
}

struct NewtonOptions {
  double tolerance_mm = 1e-9;
  int max_iterations = 50;
};

// Corrected point (relative to the principal point) -> measured image-plane
// point (x, y), by Newton iteration on x̄ - Δx(x̄, ȳ) = xc (and for y).
// Returns false when the iteration does not converge to tolerance, or when it
// lands where the distortion folds the image over (Jacobian determinant <= 0),
// since such a point cannot be imaged. For a Jet, one step beyond value
// convergence makes the derivatives those of the implicit function.
template <bool K3 = false, typename T>
bool MeasuredFromCorrected(const T* interior, const T& xc, const T& yc, T* x, T* y,
                           const NewtonOptions& options = {}) {
  T xb = xc;
  T yb = yc;
  for (int it = 0; it < options.max_iterations; ++it) {
    T dx, dy, j[4];
    Distortion<K3>(interior, xb, yb, &dx, &dy);
    DistortionJacobian<K3>(interior, xb, yb, j);
    const T gx = xb - dx - xc;
    const T gy = yb - dy - yc;
    // J_g = I - dΔ/d(x̄, ȳ).
    const T a = 1.0 - j[0], b = -j[1], c = -j[2], d = 1.0 - j[3];
    const T det = a * d - b * c;
    if (!(ScalarValue(det) > 0.0)) return false;
    const T step_x = (d * gx - b * gy) / det;
    const T step_y = (a * gy - c * gx) / det;
    xb -= step_x;
    yb -= step_y;
    if (std::abs(ScalarValue(step_x)) < options.tolerance_mm &&
        std::abs(ScalarValue(step_y)) < options.tolerance_mm) {
      // The residual at the new point must be within tolerance as well, and
      // the point must lie inside the fold.
      Distortion<K3>(interior, xb, yb, &dx, &dy);
      DistortionJacobian<K3>(interior, xb, yb, j);
      const T det_end = (1.0 - j[0]) * (1.0 - j[3]) - j[1] * j[2];
      const double rx = ScalarValue(xb - dx - xc);
      const double ry = ScalarValue(yb - dy - yc);
      if (!(ScalarValue(det_end) > 0.0) || std::abs(rx) > options.tolerance_mm ||
          std::abs(ry) > options.tolerance_mm) {
        return false;
      }
      *x = xb + interior[kX0];
      *y = yb + interior[kY0];
      return true;
    }
  }
  return false;
}

// Point in camera (image space) coordinates -> corrected image point
// (relative to the principal point) by the collinearity equations. Returns
// false for a point on or behind the projection centre's plane (Z_cam >= 0).
template <typename T>
bool CorrectedFromCamera(const T* interior, const Eigen::Matrix<T, 3, 1>& p_cam, T* xc, T* yc) {
  if (!(ScalarValue(p_cam.z()) < 0.0)) return false;
  *xc = -interior[kF] * p_cam.x() / p_cam.z();
  *yc = -interior[kF] * p_cam.y() / p_cam.z();
  return true;
}

// Point in camera coordinates -> measured image-plane point (x, y) in mm.
template <bool K3 = false, typename T>
bool MeasuredFromCamera(const T* interior, const Eigen::Matrix<T, 3, 1>& p_cam, T* x, T* y,
                        const NewtonOptions& options = {}) {
  T xc, yc;
  if (!CorrectedFromCamera(interior, p_cam, &xc, &yc)) return false;
  return MeasuredFromCorrected<K3>(interior, xc, yc, x, y, options);
}

// Measured image-plane point -> unit ray in camera coordinates.
template <bool K3 = false, typename T>
Eigen::Matrix<T, 3, 1> RayFromMeasured(const T* interior, const T& x, const T& y) {
  T xc, yc;
  CorrectedFromMeasured<K3>(interior, x, y, &xc, &yc);
  Eigen::Matrix<T, 3, 1> ray(xc, yc, -interior[kF]);
  return ray.normalized();
}

}  // namespace rigcal
