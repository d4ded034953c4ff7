// SPDX-License-Identifier: Apache-2.0
#include "calib/export/pinhole_fit.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "calib/model/lens_models.h"

namespace rigcal {
namespace {

// One grid pixel: the pinhole model must project the ray rigcal's model
// images there (as its OpenCV normalised point) back onto the pixel.
struct PinholeGridResidual {
  PinholeGridResidual(const Eigen::Vector2d& normalised, const Eigen::Vector2d& pixel)
      : normalised_(normalised), pixel_(pixel) {}

  template <typename T>
  bool operator()(const T* params, T* residual) const {
    T col, row;
    PinholePixelFromNormalised(params, T(normalised_.x()), T(normalised_.y()), &col, &row);
    residual[0] = col - pixel_.x();
    residual[1] = row - pixel_.y();
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& normalised,
                                     const Eigen::Vector2d& pixel) {
    return new ceres::AutoDiffCostFunction<PinholeGridResidual, 2, kNumPinholeParams>(
        new PinholeGridResidual(normalised, pixel));
  }

 private:
  Eigen::Vector2d normalised_;
  Eigen::Vector2d pixel_;
};

struct GridPoint {
  Eigen::Vector2d pixel;
  Eigen::Vector2d normalised;
};

// Grid over the whole image, from pixel centre (0, 0) to (W-1, H-1): the
// corners are nodes. `intervals` along the longer side.
std::vector<GridPoint> ImageGrid(const CameraInterior& interior, const ImageGeometry& geometry,
                                 int intervals, int* folded) {
  const double w = geometry.width - 1.0;
  const double h = geometry.height - 1.0;
  const double step = std::max(w, h) / intervals;
  const int nx = std::max(1, static_cast<int>(std::lround(w / step)));
  const int ny = std::max(1, static_cast<int>(std::lround(h / step)));
  std::vector<GridPoint> grid;
  grid.reserve(static_cast<size_t>((nx + 1) * (ny + 1)));
  *folded = 0;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      GridPoint p;
      p.pixel = {w * i / nx, h * j / ny};
      if (CvNormalisedFromPixel(interior, geometry, p.pixel.x(), p.pixel.y(), &p.normalised)) {
        grid.push_back(p);
      } else {
        ++*folded;
      }
    }
  }
  return grid;
}

}  // namespace

std::string_view DistortionModelName(DistortionModel model) {
  switch (model) {
    case DistortionModel::kRadTan4:
      return "k1 k2 p1 p2";
    case DistortionModel::kPlumbBob5:
      return "k1 k2 p1 p2 k3";
    case DistortionModel::kRational8:
      return "k1 k2 p1 p2 k3 k4 k5 k6";
  }
  return "";
}

Status PinholeFitOptions::Validate() const {
  if (fit_intervals < 8) return MakeError("pinhole fit: fit_intervals must be >= 8");
  if (check_intervals < fit_intervals) {
    return MakeError("pinhole fit: check_intervals must be >= fit_intervals");
  }
  if (max_iterations < 1) return MakeError("pinhole fit: max_iterations must be >= 1");
  return OkStatus();
}

bool CvNormalisedFromPixel(const CameraInterior& interior, const ImageGeometry& geometry,
                           double col, double row, Eigen::Vector2d* normalised) {
  if (interior.model != LensModelId::kFraser) {
    // Any other model through its own unprojection; a pinhole holds only
    // the rays in front of the camera.
    Eigen::Vector3d ray;
    if (!UnprojectPixel(interior, geometry, Eigen::Vector2d(col, row), &ray) || !(ray.z() < 0.0))
      return false;
    *normalised = {ray.x() / -ray.z(), -ray.y() / -ray.z()};
    return true;
  }
  double x, y;
  ImagePlaneFromPixel(geometry, col, row, &x, &y);
  const double xb = x - interior[kX0];
  const double yb = y - interior[kY0];
  double j[4];
  DistortionJacobian(interior.data(), xb, yb, j);
  if (!((1.0 - j[0]) * (1.0 - j[3]) - j[1] * j[2] > 0.0)) return false;
  double xc, yc;
  CorrectedFromMeasured(interior.data(), x, y, &xc, &yc);
  // The ray is (xc, yc, -f) in image space, F·ray = (xc, -yc, f) in OpenCV's.
  *normalised = {xc / interior[kF], -yc / interior[kF]};
  return true;
}

PinholeCamera InitialPinhole(const CameraInterior& interior, const ImageGeometry& geometry,
                             DistortionModel model) {
  PinholeCamera camera;
  camera.model = model;
  const PinholeInterior pinhole = PinholeOf(interior, geometry);
  const double s = geometry.pixel_size_mm;
  camera.params[kFx] = pinhole.f / s;
  camera.params[kFy] = pinhole.f / s;
  PixelFromImagePlane(geometry, pinhole.x0, pinhole.y0, &camera.params[kCx], &camera.params[kCy]);
  return camera;
}

std::optional<PinholeCamera> ExactPinhole(const CameraInterior& interior, DistortionModel model) {
  const bool rational = interior.model == LensModelId::kOpenCvRational;
  if (interior.model != LensModelId::kOpenCv && !rational) return std::nullopt;
  // The opencv models' parameters are fx fy cx cy k1 k2 p1 p2 k3 [k4 k5 k6],
  // PinholeCamera's order.
  PinholeCamera camera;
  camera.model = model;
  for (int k = 0; k < interior.size(); ++k) camera.params[static_cast<size_t>(k)] = interior[k];
  // What the target model lacks must be zero for the copy to be exact.
  for (int k = kDistortion0 + NumDistortionCoefficients(model); k < kNumPinholeParams; ++k) {
    if (camera.params[static_cast<size_t>(k)] != 0.0) return std::nullopt;
  }
  return camera;
}

Expected<PinholeFit> FitPinhole(const CameraInterior& interior, const ImageGeometry& geometry,
                                DistortionModel model, const PinholeFitOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s.failure();
  if (geometry.width < 2 || geometry.height < 2 || !(geometry.pixel_size_mm > 0.0)) {
    return MakeError(fmt::format("pinhole fit: bad image geometry {}x{} px, pixel {} mm",
                                 geometry.width, geometry.height, geometry.pixel_size_mm));
  }
  if (const auto exact = ExactPinhole(interior, model)) {
    PinholeFit fit;
    fit.camera = *exact;
    fit.termination = "EXACT";
    return fit;
  }
  if (const double f = PinholeOf(interior, geometry).f; !(f > 0.0)) {
    return MakeError(fmt::format("pinhole fit: principal distance f = {} mm is not positive", f));
  }

  PinholeFit fit;
  fit.camera = InitialPinhole(interior, geometry, model);
  std::optional<PinholeFit> plumb_bob;
  if (model == DistortionModel::kRational8) {
    // The rational model is started from the 5-coefficient fit (k4 = k5 =
    // k6 = 0, a rational model too): from nothing it can settle in a worse
    // minimum.
    auto five = FitPinhole(interior, geometry, DistortionModel::kPlumbBob5, options);
    if (!five.ok()) return five;
    plumb_bob = *five;
    plumb_bob->camera.model = model;
    fit.camera.params = plumb_bob->camera.params;
  }
  int folded = 0;
  const std::vector<GridPoint> grid = ImageGrid(interior, geometry, options.fit_intervals, &folded);
  if (grid.size() < 2 * kNumPinholeParams) {
    return MakeError(fmt::format(
        "pinhole fit: rigcal's distortion folds the image over at {} of its grid pixels; it "
        "cannot be converted",
        folded));
  }

  ceres::Problem problem;
  double* params = fit.camera.params.data();
  for (const GridPoint& p : grid) {
    problem.AddResidualBlock(PinholeGridResidual::Create(p.normalised, p.pixel), nullptr, params);
  }
  // The coefficients the model does not have stay at 0.
  std::vector<int> held;
  for (int k = kDistortion0 + NumDistortionCoefficients(model); k < kNumPinholeParams; ++k) {
    held.push_back(k);
  }
  if (!held.empty()) {
    problem.SetManifold(params, new ceres::SubsetManifold(kNumPinholeParams, held));
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  // The data are exact: the fit's error is the models' difference, far below
  // Ceres's default tolerances, which would stop at ~1e-3 px.
  solver.function_tolerance = 1e-16;
  solver.gradient_tolerance = 1e-16;
  solver.parameter_tolerance = 1e-14;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  fit.termination = ceres::TerminationTypeToString(summary.termination_type);
  if (!summary.IsSolutionUsable()) {
    return MakeError("pinhole fit: the solver failed: " + summary.message);
  }

  const std::vector<GridPoint> check =
      ImageGrid(interior, geometry, options.check_intervals, &fit.folded_points);
  double sum2 = 0.0;
  for (const GridPoint& p : check) {
    double col, row;
    PinholePixelFromNormalised(params, p.normalised.x(), p.normalised.y(), &col, &row);
    const double e2 =
        (col - p.pixel.x()) * (col - p.pixel.x()) + (row - p.pixel.y()) * (row - p.pixel.y());
    sum2 += e2;
    fit.max_px = std::max(fit.max_px, std::sqrt(e2));
  }
  fit.points = static_cast<int>(check.size());
  fit.rms_px = check.empty() ? 0.0 : std::sqrt(sum2 / static_cast<double>(check.size()));
  // Where the shear b2, which no pinhole model has, dominates, the rational
  // fit can trade it for a denominator that nearly vanishes between the fit
  // grid's nodes: a spike the check grid sees. Its 5-coefficient start is
  // then the better rational model.
  if (plumb_bob && !(fit.max_px <= plumb_bob->max_px)) return *plumb_bob;
  return fit;
}

}  // namespace rigcal
