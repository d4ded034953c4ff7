// SPDX-License-Identifier: Apache-2.0
#pragma once
// The lens models of docs/camera-model.md, "Lens models", as one table: each model
// is a small struct of static members and templated functions that run on
// doubles and on Ceres Jets alike, and LensModelTable lists them once. Code
// that works on any model goes through VisitLensModel (a compile-time model
// for solver costs) or the runtime helpers at the end of this file.
//
// What every model M provides:
//   kId, kName                the model's id and its name in result.json, the
//                             command line and rigcald.conf ("kannala-brandt");
//   kNumParams, kParamNames   its interior parameters in their order (the keys
//                             of result.json's `interior`), kParamUnits their
//                             units for reports;
//   kImagePlane               whether its measured coordinates are rigcal's
//                             image plane (x right, y up, mm; the Fraser
//                             models) or pixels (col, row; every other model);
//   kPitchPower               per parameter, the power of the image-plane unit
//                             it carries (x0: 1, k1: -2; 0 for pixel models),
//                             to change a pixel pitch;
//   kLower, kUpper            bounds held during the adjustment (±inf: none);
//   Project(params, p_cam, u, v)    a point of rigcal's image space (camera
//                             frame, z towards the viewer, mm) to measured
//                             coordinates; false outside the model's domain
//                             (behind the lens, beyond a fold of its
//                             distortion, where an inverse does not converge);
//   Residual(params, measured, p_cam, r)   the adjustment's residual of one
//                             image point in measured units: for the Fraser
//                             models the collinearity equations in corrected
//                             coordinates (the paper's form), else measured
//                             minus projected;
//   Unproject(params, u, v, ray)    measured coordinates to the unit ray in
//                             rigcal's image space; false outside the domain;
//   kNumShapeStarts, ShapeStart(s, params)
//                             the shapes of the distortion terms from which
//                             the initialisation refines each camera (one,
//                             the pinhole's, for most models)
//   PriorSigma(k)             the σ of a weak prior of parameter k at 0, for
//                             terms that the rest of the model nearly
//                             repeats (0: none);
//   FromPinhole / ToPinhole   the parameters of an undistorted pinhole of
//                             principal distance f and principal point (x0,
//                             y0) in rigcal's image-plane mm, and back (the
//                             mean of fx and fy): the initialisation's start
//                             and the figures that need a focal length.
//
// The pixel models work in OpenCV's camera frame, P_cv = F P with F =
// diag(1, -1, -1), and in pixels with (0, 0) the centre of the top-left pixel.

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <type_traits>

#include "calib/model/camera_model.h"
#include "calib/model/lens_model_id.h"
#include "calib/model/scalar.h"

namespace rigcal {

// A pinhole in rigcal's image-plane terms (mm, or px when the pitch is 1).
struct PinholeInterior {
  double f = 0.0;
  double x0 = 0.0;
  double y0 = 0.0;
};

inline constexpr double kUnbounded = std::numeric_limits<double>::infinity();

namespace lens_internal {

// The Fraser models: camera_model.h's functions, with or without k3.
template <bool K3>
struct FraserFamily {
  static constexpr bool kImagePlane = true;
  static constexpr int kNumShapeStarts = 1;
  static void ShapeStart(int /*start*/, double* /*params*/) {}
  static constexpr double PriorSigma(int /*k*/) { return 0.0; }
  static constexpr int kNumParams = K3 ? kNumInteriorParams + 1 : kNumInteriorParams;

  template <typename T>
  static bool Project(const T* params, const Eigen::Matrix<T, 3, 1>& p_cam, T* u, T* v) {
    return MeasuredFromCamera<K3>(params, p_cam, u, v);
  }

  template <typename T>
  static bool Residual(const T* params, const Eigen::Vector2d& measured,
                       const Eigen::Matrix<T, 3, 1>& p_cam, T* r) {
    T proj_x, proj_y;
    if (!CorrectedFromCamera(params, p_cam, &proj_x, &proj_y)) return false;
    T obs_x, obs_y;
    CorrectedFromMeasured<K3>(params, T(measured.x()), T(measured.y()), &obs_x, &obs_y);
    r[0] = obs_x - proj_x;
    r[1] = obs_y - proj_y;
    return true;
  }

  static bool Unproject(const double* params, double u, double v, Eigen::Vector3d* ray) {
    *ray = RayFromMeasured<K3>(params, u, v);
    return std::isfinite(ray->x()) && std::isfinite(ray->y()) && std::isfinite(ray->z());
  }

  static void FromPinhole(const ImageGeometry& /*g*/, const PinholeInterior& p, double* params) {
    for (int k = 0; k < kNumParams; ++k) params[k] = 0.0;
    params[kX0] = p.x0;
    params[kY0] = p.y0;
    params[kF] = p.f;
  }
  static PinholeInterior ToPinhole(const ImageGeometry& /*g*/, const double* params) {
    return {params[kF], params[kX0], params[kY0]};
  }
};

// The pixel models share fx fy cx cy as their first four parameters.
template <int N>
struct PixelFamily {
  static constexpr bool kImagePlane = false;
  static constexpr int kNumShapeStarts = 1;
  static void ShapeStart(int /*start*/, double* /*params*/) {}
  static constexpr double PriorSigma(int /*k*/) { return 0.0; }
  static constexpr std::array<int, N> kPitchPower{};

  static void FromPinhole(const ImageGeometry& g, const PinholeInterior& p, double* params) {
    for (int k = 0; k < N; ++k) params[k] = 0.0;
    params[0] = params[1] = p.f / g.pixel_size_mm;
    PixelFromImagePlane(g, p.x0, p.y0, &params[2], &params[3]);
  }
  static PinholeInterior ToPinhole(const ImageGeometry& g, const double* params) {
    PinholeInterior p;
    p.f = 0.5 * (params[0] + params[1]) * g.pixel_size_mm;
    ImagePlaneFromPixel(g, params[2], params[3], &p.x0, &p.y0);
    return p;
  }
};

// measured - projected, for models whose residual is a reprojection error.
template <typename M, typename T>
bool ReprojectionResidual(const T* params, const Eigen::Vector2d& measured,
                          const Eigen::Matrix<T, 3, 1>& p_cam, T* r) {
  T u, v;
  if (!M::Project(params, p_cam, &u, &v)) return false;
  r[0] = measured.x() - u;
  r[1] = measured.y() - v;
  return true;
}

// Newton's method on the 2-D map `forward` ((a, b) -> (u, v), with its
// Jacobian) from (a, b) = start: the (a, b) it maps to target to 1e-12 of
// the target's scale, in a region where the map keeps its orientation.
template <typename Forward>
bool InvertMap(const Forward& forward, const Eigen::Vector2d& target, Eigen::Vector2d* ab) {
  const double tolerance = 1e-13 * std::max(1.0, target.norm());
  for (int it = 0; it < 60; ++it) {
    Eigen::Vector2d value;
    Eigen::Matrix2d jacobian;
    if (!forward(*ab, &value, &jacobian)) return false;
    const Eigen::Vector2d g = value - target;
    const double det = jacobian.determinant();
    if (!(det > 0.0)) return false;
    if (g.norm() <= tolerance) return true;
    const Eigen::Vector2d step = jacobian.inverse() * g;
    *ab -= step;
    if (!std::isfinite(ab->x()) || !std::isfinite(ab->y())) return false;
  }
  return false;
}

// OpenCV's pinhole with polynomial (and rational) radial and tangential
// distortion: params fx fy cx cy k1 k2 p1 p2 k3 [k4 k5 k6].
template <bool Rational>
struct OpenCvFamily : PixelFamily<Rational ? 12 : 9> {
  static constexpr int kNumParams = Rational ? 12 : 9;

  // (a, b) = (X/Z, Y/Z) of the OpenCV frame -> distorted normalised point.
  template <typename T>
  static bool Distort(const T* q, const T& a, const T& b, T* ad, T* bd) {
    const T r2 = a * a + b * b;
    const T r4 = r2 * r2;
    const T r6 = r4 * r2;
    T g = 1.0 + q[4] * r2 + q[5] * r4 + q[8] * r6;
    double slope = 1.0 + 3.0 * ScalarValue(q[4]) * ScalarValue(r2) +
                   5.0 * ScalarValue(q[5]) * ScalarValue(r4) +
                   7.0 * ScalarValue(q[8]) * ScalarValue(r6);  // d(r g)/dr
    if constexpr (Rational) {
      const T den = 1.0 + q[9] * r2 + q[10] * r4 + q[11] * r6;
      if (!(ScalarValue(den) > 0.0)) return false;
      const double n = ScalarValue(g), d = ScalarValue(den), rr = ScalarValue(r2);
      const double dn = 2.0 * ScalarValue(q[4]) + 4.0 * ScalarValue(q[5]) * rr +
                        6.0 * ScalarValue(q[8]) * rr * rr;  // dN/dr / r
      const double dd = 2.0 * ScalarValue(q[9]) + 4.0 * ScalarValue(q[10]) * rr +
                        6.0 * ScalarValue(q[11]) * rr * rr;
      slope = n / d + rr * (dn * d - n * dd) / (d * d);
      g = g / den;
    }
    // Beyond the radius where r g(r) turns back, two rays share a pixel.
    if (!(slope > 0.0)) return false;
    const T& p1 = q[6];
    const T& p2 = q[7];
    *ad = a * g + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a);
    *bd = b * g + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b;
    return true;
  }

  template <typename T>
  static bool Project(const T* q, const Eigen::Matrix<T, 3, 1>& p_cam, T* u, T* v) {
    // OpenCV frame: (X, -Y, -Z) of rigcal's image space.
    const T z = -p_cam.z();
    if (!(ScalarValue(z) > 0.0)) return false;
    const T a = p_cam.x() / z;
    const T b = -p_cam.y() / z;
    T ad, bd;
    if (!Distort(q, a, b, &ad, &bd)) return false;
    *u = q[0] * ad + q[2];
    *v = q[1] * bd + q[3];
    return true;
  }

  template <typename T>
  static bool Residual(const T* q, const Eigen::Vector2d& measured,
                       const Eigen::Matrix<T, 3, 1>& p_cam, T* r) {
    return ReprojectionResidual<OpenCvFamily>(q, measured, p_cam, r);
  }

  static bool Unproject(const double* q, double u, double v, Eigen::Vector3d* ray) {
    const Eigen::Vector2d target((u - q[2]) / q[0], (v - q[3]) / q[1]);
    Eigen::Vector2d ab = target;
    const auto forward = [q](const Eigen::Vector2d& x, Eigen::Vector2d* value,
                             Eigen::Matrix2d* jacobian) {
      using J = ceres::Jet<double, 2>;
      J qj[kNumParams];
      for (int k = 0; k < kNumParams; ++k) qj[k] = J(q[k]);
      J ad, bd;
      if (!Distort(qj, J(x.x(), 0), J(x.y(), 1), &ad, &bd)) return false;
      *value << ad.a, bd.a;
      *jacobian << ad.v[0], ad.v[1], bd.v[0], bd.v[1];
      return true;
    };
    if (!InvertMap(forward, target, &ab)) return false;
    *ray = Eigen::Vector3d(ab.x(), -ab.y(), -1.0).normalized();
    return true;
  }
};

}  // namespace lens_internal

struct FraserLens : lens_internal::FraserFamily<false> {
  static constexpr LensModelId kId = LensModelId::kFraser;
  static constexpr std::string_view kName = "fraser";
  static constexpr std::array<std::string_view, kNumParams> kParamNames = kInteriorParamNames;
  static constexpr std::array<std::string_view, kNumParams> kParamUnits = {
      "mm", "mm", "mm", "mm^-2", "mm^-4", "mm^-1", "mm^-1", "", ""};
  static constexpr std::array<int, kNumParams> kPitchPower = {1, 1, 1, -2, -4, -1, -1, 0, 0};
  static constexpr std::array<double, kNumParams> kLower = {-kUnbounded, -kUnbounded, -kUnbounded,
                                                            -kUnbounded, -kUnbounded, -kUnbounded,
                                                            -kUnbounded, -kUnbounded, -kUnbounded};
  static constexpr std::array<double, kNumParams> kUpper = {kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, kUnbounded, kUnbounded};
};

struct FraserK3Lens : lens_internal::FraserFamily<true> {
  static constexpr LensModelId kId = LensModelId::kFraserK3;
  static constexpr std::string_view kName = "fraser-k3";
  static constexpr std::array<std::string_view, kNumParams> kParamNames = {
      "x0", "y0", "f", "k1", "k2", "p1", "p2", "b1", "b2", "k3"};
  static constexpr std::array<std::string_view, kNumParams> kParamUnits = {
      "mm", "mm", "mm", "mm^-2", "mm^-4", "mm^-1", "mm^-1", "", "", "mm^-6"};
  static constexpr std::array<int, kNumParams> kPitchPower = {1, 1, 1, -2, -4, -1, -1, 0, 0, -6};
  static constexpr std::array<double, kNumParams> kLower = {
      -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded,
      -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded};
  static constexpr std::array<double, kNumParams> kUpper = {
      kUnbounded, kUnbounded, kUnbounded, kUnbounded, kUnbounded,
      kUnbounded, kUnbounded, kUnbounded, kUnbounded, kUnbounded};
};

struct OpenCvLens : lens_internal::OpenCvFamily<false> {
  static constexpr LensModelId kId = LensModelId::kOpenCv;
  static constexpr std::string_view kName = "opencv";
  static constexpr std::array<std::string_view, kNumParams> kParamNames = {
      "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  static constexpr std::array<std::string_view, kNumParams> kParamUnits = {"px", "px", "px", "px"};
  static constexpr std::array<double, kNumParams> kLower = {0.0,         0.0,         -kUnbounded,
                                                            -kUnbounded, -kUnbounded, -kUnbounded,
                                                            -kUnbounded, -kUnbounded, -kUnbounded};
  static constexpr std::array<double, kNumParams> kUpper = {kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, kUnbounded, kUnbounded};
};

struct OpenCvRationalLens : lens_internal::OpenCvFamily<true> {
  static constexpr LensModelId kId = LensModelId::kOpenCvRational;
  static constexpr std::string_view kName = "opencv-rational";
  // The numerator's and the denominator's radial terms describe nearly the
  // same curves over any real field of view (their normal equations are
  // singular to double precision on a 120° lens); a weak prior on the
  // denominator's, k4-k6 at 0 with σ 1 (mrcal's regularisation), picks one
  // of the equal fits and leaves the projection to the data: the data's
  // weight on these terms is some 1e8 times the prior's.
  static constexpr double PriorSigma(int k) { return k >= 9 ? 1.0 : 0.0; }
  static constexpr std::array<std::string_view, kNumParams> kParamNames = {
      "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
  static constexpr std::array<std::string_view, kNumParams> kParamUnits = {"px", "px", "px", "px"};
  static constexpr std::array<double, kNumParams> kLower = {
      0.0,         0.0,         -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded,
      -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded};
  static constexpr std::array<double, kNumParams> kUpper = {
      kUnbounded, kUnbounded, kUnbounded, kUnbounded, kUnbounded, kUnbounded,
      kUnbounded, kUnbounded, kUnbounded, kUnbounded, kUnbounded, kUnbounded};
};

// Kannala-Brandt (OpenCV fisheye): params fx fy cx cy k1 k2 k3 k4.
struct KannalaBrandtLens : lens_internal::PixelFamily<8> {
  static constexpr LensModelId kId = LensModelId::kKannalaBrandt;
  static constexpr std::string_view kName = "kannala-brandt";
  static constexpr int kNumParams = 8;
  static constexpr std::array<std::string_view, kNumParams> kParamNames = {"fx", "fy", "cx", "cy",
                                                                           "k1", "k2", "k3", "k4"};
  static constexpr std::array<std::string_view, kNumParams> kParamUnits = {"px", "px", "px", "px"};
  static constexpr std::array<double, kNumParams> kLower = {
      0.0, 0.0, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded, -kUnbounded};
  static constexpr std::array<double, kNumParams> kUpper = {kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, kUnbounded};

  // θd(θ) and dθd/dθ.
  template <typename T>
  static T DistortedAngle(const T* q, const T& theta) {
    const T t2 = theta * theta;
    return theta * (1.0 + t2 * (q[4] + t2 * (q[5] + t2 * (q[6] + t2 * q[7]))));
  }
  static double DistortedAngleSlope(const double* q, double theta) {
    const double t2 = theta * theta;
    return 1.0 + t2 * (3.0 * q[4] + t2 * (5.0 * q[5] + t2 * (7.0 * q[6] + t2 * 9.0 * q[7])));
  }

  template <typename T>
  static bool Project(const T* q, const Eigen::Matrix<T, 3, 1>& p_cam, T* u, T* v) {
    using std::atan2;
    using std::sqrt;
    const T x = p_cam.x(), y = -p_cam.y(), z = -p_cam.z();
    const T rho2 = x * x + y * y;
    const double rho2_value = ScalarValue(rho2);
    const double z_value = ScalarValue(z);
    if (!(rho2_value > 1e-18 * z_value * z_value)) {
      // On the axis: θd/ρ -> 1/Z (1 + k1 θ² ...) -> 1/Z; behind it no direction.
      if (!(z_value > 0.0)) return false;
      *u = q[0] * x / z + q[2];
      *v = q[1] * y / z + q[3];
      return true;
    }
    const T rho = sqrt(rho2);
    const T theta = atan2(rho, z);
    // Where θd stops increasing, the model folds: no pixel beyond.
    double qv[kNumParams];
    for (int k = 0; k < kNumParams; ++k) qv[k] = ScalarValue(q[k]);
    if (!(DistortedAngleSlope(qv, ScalarValue(theta)) > 0.0)) return false;
    const T scale = DistortedAngle(q, theta) / rho;
    *u = q[0] * scale * x + q[2];
    *v = q[1] * scale * y + q[3];
    return true;
  }

  template <typename T>
  static bool Residual(const T* q, const Eigen::Vector2d& measured,
                       const Eigen::Matrix<T, 3, 1>& p_cam, T* r) {
    return lens_internal::ReprojectionResidual<KannalaBrandtLens>(q, measured, p_cam, r);
  }

  static bool Unproject(const double* q, double u, double v, Eigen::Vector3d* ray) {
    const double mx = (u - q[2]) / q[0], my = (v - q[3]) / q[1];
    const double theta_d = std::hypot(mx, my);
    if (!std::isfinite(theta_d)) return false;
    if (theta_d < 1e-15) {
      *ray = Eigen::Vector3d(0.0, 0.0, -1.0);
      return true;
    }
    // Newton on θd(θ) = theta_d, from θ = theta_d, within [0, π] where θd rises.
    double theta = std::min(theta_d, M_PI);
    bool converged = false;
    for (int it = 0; it < 60 && !converged; ++it) {
      const double slope = DistortedAngleSlope(q, theta);
      if (!(slope > 0.0)) return false;
      const double step = (DistortedAngle(q, theta) - theta_d) / slope;
      theta -= step;
      if (!(theta >= 0.0 && theta <= M_PI)) return false;
      converged = std::abs(step) < 1e-15 * std::max(1.0, theta);
    }
    if (!converged || !(DistortedAngleSlope(q, theta) > 0.0)) return false;
    const double s = std::sin(theta) / theta_d;
    *ray = Eigen::Vector3d(s * mx, -s * my, -std::cos(theta));
    return true;
  }
};

// Double sphere (Usenko, Demmel, Cremers 2018): params fx fy cx cy xi alpha.
struct DoubleSphereLens : lens_internal::PixelFamily<6> {
  static constexpr LensModelId kId = LensModelId::kDoubleSphere;
  static constexpr std::string_view kName = "double-sphere";
  static constexpr int kNumParams = 6;
  static constexpr std::array<std::string_view, kNumParams> kParamNames = {"fx", "fy", "cx",
                                                                           "cy", "xi", "alpha"};
  static constexpr std::array<std::string_view, kNumParams> kParamUnits = {"px", "px", "px", "px"};
  static constexpr std::array<double, kNumParams> kLower = {0.0,         0.0,  -kUnbounded,
                                                            -kUnbounded, -1.0, 0.0};
  static constexpr std::array<double, kNumParams> kUpper = {kUnbounded, kUnbounded, kUnbounded,
                                                            kUnbounded, 1.0,        1.0};

  // The start is the stereographic lens (xi 0, alpha 0.5), whose domain is
  // every direction but straight back, so that no ray of a lens wider than
  // 180° is out of it before the adjustment has moved; a pinhole (alpha 0)
  // would leave every ray past 90° out. Near the axis the model is a
  // pinhole of focal length fx / (1 + xi).
  static void FromPinhole(const ImageGeometry& g, const PinholeInterior& p, double* params) {
    lens_internal::PixelFamily<6>::FromPinhole(g, p, params);
    params[4] = 0.0;
    params[5] = 0.5;
  }
  static PinholeInterior ToPinhole(const ImageGeometry& g, const double* params) {
    PinholeInterior p = lens_internal::PixelFamily<6>::ToPinhole(g, params);
    p.f /= std::max(1.0 + params[4], 1e-6);
    return p;
  }

  // xi, alpha and fx are nearly redundant near the equidistant lens (a
  // valley of almost equal projections from (-0.2, 0.58) to (0.8, 0.72)),
  // and a descent from one start can stop on the valley's far side once
  // the wide points it needs are rejected; the initialisation tries these
  // shapes, each with the same focal length near the axis, and keeps the best.
  static constexpr int kNumShapeStarts = 3;
  static void ShapeStart(int start, double* params) {
    static constexpr double kXi[kNumShapeStarts] = {0.0, -0.2, 0.5};
    static constexpr double kAlpha[kNumShapeStarts] = {0.5, 0.58, 0.7};
    const double axis_scale = (1.0 + kXi[start]) / (1.0 + params[4]);
    params[0] *= axis_scale;
    params[1] *= axis_scale;
    params[4] = kXi[start];
    params[5] = kAlpha[start];
  }

  // The paper's w2 of the projection's domain, Z > -w2 d1.
  static double DomainW2(double xi, double alpha) {
    const double w1 = alpha <= 0.5 ? alpha / (1.0 - alpha) : (1.0 - alpha) / alpha;
    return (w1 + xi) / std::sqrt(2.0 * w1 * xi + xi * xi + 1.0);
  }

  template <typename T>
  static bool Project(const T* q, const Eigen::Matrix<T, 3, 1>& p_cam, T* u, T* v) {
    using std::sqrt;
    const T x = p_cam.x(), y = -p_cam.y(), z = -p_cam.z();
    const T& xi = q[4];
    const T& alpha = q[5];
    const T d1 = sqrt(x * x + y * y + z * z);
    const double d1_value = ScalarValue(d1);
    if (!(d1_value > 0.0)) return false;
    if (!(ScalarValue(z) > -DomainW2(ScalarValue(xi), ScalarValue(alpha)) * d1_value)) return false;
    const T k = xi * d1 + z;
    const T d2 = sqrt(x * x + y * y + k * k);
    const T m = alpha * d2 + (1.0 - alpha) * k;
    if (!(ScalarValue(m) > 0.0)) return false;
    *u = q[0] * x / m + q[2];
    *v = q[1] * y / m + q[3];
    return true;
  }

  template <typename T>
  static bool Residual(const T* q, const Eigen::Vector2d& measured,
                       const Eigen::Matrix<T, 3, 1>& p_cam, T* r) {
    return lens_internal::ReprojectionResidual<DoubleSphereLens>(q, measured, p_cam, r);
  }

  // The paper's closed form (eqs. 47-50).
  static bool Unproject(const double* q, double u, double v, Eigen::Vector3d* ray) {
    const double xi = q[4], alpha = q[5];
    const double mx = (u - q[2]) / q[0], my = (v - q[3]) / q[1];
    const double r2 = mx * mx + my * my;
    if (!std::isfinite(r2)) return false;
    const double under = 1.0 - (2.0 * alpha - 1.0) * r2;
    if (alpha > 0.5 && !(under >= 0.0)) return false;
    const double mz = (1.0 - alpha * alpha * r2) / (alpha * std::sqrt(under) + 1.0 - alpha);
    const double disc = mz * mz + (1.0 - xi * xi) * r2;
    if (!(disc >= 0.0)) return false;
    const double k = (mz * xi + std::sqrt(disc)) / (mz * mz + r2);
    const Eigen::Vector3d p_cv(k * mx, k * my, k * mz - xi);
    if (!(p_cv.z() > -DomainW2(xi, alpha) * p_cv.norm())) return false;
    *ray = Eigen::Vector3d(p_cv.x(), -p_cv.y(), -p_cv.z()).normalized();
    return true;
  }
};

// Every model, in LensModelId's order.
template <typename... Models>
struct LensModelList {};
using LensModelTable = LensModelList<FraserLens, FraserK3Lens, OpenCvLens, OpenCvRationalLens,
                                     KannalaBrandtLens, DoubleSphereLens>;

template <typename Model>
struct LensTag {
  using type = Model;
};

// Calls f(LensTag<M>{}) for the model M of `id`, returning what it returns.
template <typename F>
decltype(auto) VisitLensModel(LensModelId id, F&& f) {
  switch (id) {
    case LensModelId::kFraserK3:
      return f(LensTag<FraserK3Lens>{});
    case LensModelId::kOpenCv:
      return f(LensTag<OpenCvLens>{});
    case LensModelId::kOpenCvRational:
      return f(LensTag<OpenCvRationalLens>{});
    case LensModelId::kKannalaBrandt:
      return f(LensTag<KannalaBrandtLens>{});
    case LensModelId::kDoubleSphere:
      return f(LensTag<DoubleSphereLens>{});
    case LensModelId::kFraser:
      break;
  }
  return f(LensTag<FraserLens>{});
}

// Calls f(LensTag<M>{}) for every model of the table, in order.
template <typename F>
constexpr void ForEachLensModel(F&& f) {
  [&]<typename... Models>(LensModelList<Models...>) {
    (f(LensTag<Models>{}), ...);
  }(LensModelTable{});
}

inline std::string_view LensModelName(LensModelId id) {
  return VisitLensModel(id, []<typename M>(LensTag<M>) { return M::kName; });
}

static_assert([] {
  bool ok = true;
  ForEachLensModel([&]<typename M>(LensTag<M>) {
    ok = ok && NumInteriorParams(M::kId) == M::kNumParams && M::kNumParams <= kMaxInteriorParams;
  });
  return ok;
}());

inline std::span<const std::string_view> InteriorParamNames(LensModelId id) {
  return VisitLensModel(
      id, []<typename M>(LensTag<M>) { return std::span<const std::string_view>(M::kParamNames); });
}

inline std::span<const std::string_view> InteriorParamUnits(LensModelId id) {
  return VisitLensModel(
      id, []<typename M>(LensTag<M>) { return std::span<const std::string_view>(M::kParamUnits); });
}

inline bool MeasuresImagePlane(LensModelId id) {
  return VisitLensModel(id, []<typename M>(LensTag<M>) { return M::kImagePlane; });
}

// The model named `name` ("kannala-brandt"), or none.
inline std::optional<LensModelId> ParseLensModel(std::string_view name) {
  std::optional<LensModelId> found;
  ForEachLensModel([&]<typename M>(LensTag<M>) {
    if (M::kName == name) found = M::kId;
  });
  return found;
}

// "fraser, fraser-k3, opencv, ..." for messages and help texts.
inline std::string LensModelNames() {
  std::string names;
  ForEachLensModel([&]<typename M>(LensTag<M>) {
    if (!names.empty()) names += ", ";
    names += M::kName;
  });
  return names;
}

// The index of parameter `name` of model `id`, or -1.
inline int InteriorParamIndex(LensModelId id, std::string_view name) {
  const auto names = InteriorParamNames(id);
  for (size_t k = 0; k < names.size(); ++k) {
    if (names[k] == name) return static_cast<int>(k);
  }
  return -1;
}

// A camera's measured coordinates of a pixel: image-plane mm for the Fraser
// models, the pixel itself for the others; and back.
inline Eigen::Vector2d MeasuredFromPixel(LensModelId id, const ImageGeometry& g,
                                         const Eigen::Vector2d& pixel) {
  if (!MeasuresImagePlane(id)) return pixel;
  Eigen::Vector2d m;
  ImagePlaneFromPixel(g, pixel.x(), pixel.y(), &m.x(), &m.y());
  return m;
}
inline Eigen::Vector2d PixelFromMeasured(LensModelId id, const ImageGeometry& g,
                                         const Eigen::Vector2d& measured) {
  if (!MeasuresImagePlane(id)) return measured;
  Eigen::Vector2d p;
  PixelFromImagePlane(g, measured.x(), measured.y(), &p.x(), &p.y());
  return p;
}
// The factor that turns a residual in measured units into pixels.
inline double PixelsPerMeasuredUnit(LensModelId id, const ImageGeometry& g) {
  return MeasuresImagePlane(id) ? 1.0 / g.pixel_size_mm : 1.0;
}

// A point of the camera's image space to its pixel; false outside the
// model's domain.
inline bool ProjectCameraPoint(const CameraInterior& interior, const ImageGeometry& g,
                               const Eigen::Vector3d& p_cam, Eigen::Vector2d* pixel) {
  Eigen::Vector2d m;
  const bool ok = VisitLensModel(interior.model, [&]<typename M>(LensTag<M>) {
    return M::Project(interior.data(), p_cam, &m.x(), &m.y());
  });
  if (!ok) return false;
  *pixel = PixelFromMeasured(interior.model, g, m);
  return true;
}

// A pixel to the unit ray of the camera's image space (z towards the viewer);
// false outside the model's domain.
inline bool UnprojectPixel(const CameraInterior& interior, const ImageGeometry& g,
                           const Eigen::Vector2d& pixel, Eigen::Vector3d* ray) {
  const Eigen::Vector2d m = MeasuredFromPixel(interior.model, g, pixel);
  return VisitLensModel(interior.model, [&]<typename M>(LensTag<M>) {
    return M::Unproject(interior.data(), m.x(), m.y(), ray);
  });
}

// The camera's parameters of an undistorted pinhole in model `id`.
inline CameraInterior InteriorFromPinhole(LensModelId id, const ImageGeometry& g,
                                          const PinholeInterior& pinhole) {
  CameraInterior c;
  c.model = id;
  VisitLensModel(id, [&]<typename M>(LensTag<M>) { M::FromPinhole(g, pinhole, c.data()); });
  return c;
}
inline PinholeInterior PinholeOf(const CameraInterior& c, const ImageGeometry& g) {
  return VisitLensModel(c.model, [&]<typename M>(LensTag<M>) { return M::ToPinhole(g, c.data()); });
}

}  // namespace rigcal
