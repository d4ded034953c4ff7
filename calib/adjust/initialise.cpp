// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/initialise.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <optional>
#include <queue>
#include <tuple>

#include "calib/adjust/cost.h"
#include "calib/adjust/dlt.h"
#include "calib/adjust/quiet_logging.h"
#include "calib/adjust/rotation_average.h"
#include "calib/adjust/unsurveyed_start.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// A shot's points lie on one plane when their scatter is flat; then the DLT
// has no solution and the plane's homography is used instead.
constexpr double kCoplanarBelow = 0.02;
constexpr double kCollinearBelow = 0.02;

// Object points of a planar shot in a frame of their own plane: (u, v) on it.
struct PlaneFrame {
  Eigen::Vector3d origin;
  Eigen::Matrix3d axes;  // columns: u, v, normal
};

PlaneFrame FitPlane(const std::vector<Eigen::Vector3d>& world) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : world) c += p;
  c /= static_cast<double>(world.size());
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& p : world) s += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
  Eigen::Matrix3d axes;
  axes.col(0) = eig.eigenvectors().col(2);
  axes.col(1) = eig.eigenvectors().col(1);
  axes.col(2) = axes.col(0).cross(axes.col(1));
  return {c, axes};
}

}  // namespace

ShotCorrespondences Correspondences(const CalibrationData& data, const Shot& shot) {
  ShotCorrespondences c;
  const ImageGeometry& g = data.cameras.at(static_cast<size_t>(shot.camera));
  c.geometry = g;
  for (const ImagePoint& p : shot.points) {
    const ControlPoint* cp = data.FindControl(p.code);
    if (!cp) continue;
    Eigen::Vector2d mm;
    ImagePlaneFromPixel(g, p.pixel.x(), p.pixel.y(), &mm.x(), &mm.y());
    c.codes.push_back(p.code);
    c.world.push_back(cp->position);
    c.pixel.push_back(p.pixel);
    c.image_mm.push_back(mm);
  }
  return c;
}

namespace {

Rigid3d WorldFromCamFromOpenCv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r_cv;
  cv::Rodrigues(rvec, r_cv);
  Eigen::Matrix3d cam_cv_from_world;
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) cam_cv_from_world(i, j) = r_cv.at<double>(i, j);
    t(i) = tvec.at<double>(i);
  }
  // OpenCV's camera looks along +z with y down: p_cv = diag(1,-1,-1) p_cam.
  const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  Rigid3d world_from_cam;
  world_from_cam.rotation = cam_cv_from_world.transpose() * flip;
  world_from_cam.translation = -cam_cv_from_world.transpose() * t;
  return world_from_cam;
}

}  // namespace

Expected<Rigid3d> PoseFromCorrespondences(const CameraInterior& interior,
                                          const ShotCorrespondences& c) {
  // Normalised OpenCV coordinates of the rays, (x / -z, -y / -z): for fraser
  // the corrected points over f. The error below is in the same terms
  // times f, the corrected points' (mm for fraser).
  const double cos_widest = std::cos(85.0 * M_PI / 180.0);
  const double f = PinholeOf(interior, c.geometry).f;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> normalised;
  std::vector<Eigen::Vector2d> corrected;
  std::vector<Eigen::Vector3d> world;
  for (size_t k = 0; k < c.world.size(); ++k) {
    Eigen::Vector3d ray;
    if (!UnprojectPixel(interior, c.geometry, c.pixel[k], &ray) || !(-ray.z() > cos_widest))
      continue;
    const Eigen::Vector2d n(ray.x() / -ray.z(), -ray.y() / -ray.z());
    object.emplace_back(c.world[k].x(), c.world[k].y(), c.world[k].z());
    normalised.emplace_back(n.x(), n.y());
    corrected.emplace_back(f * n.x(), -f * n.y());
    world.push_back(c.world[k]);
  }
  if (world.size() < 4) return MakeError("too few points for a resection");
  if (NonCollinearity(world) < kCollinearBelow)
    return MakeError("the points lie on one line: no pose follows from them");
  // SQPnP is the global minimiser of its object-space error, but on a few
  // points of one plane seen obliquely the minimum can be the mirror pose
  // with points behind the camera. The candidates of every solver that
  // applies are checked for cheirality and the best fitting one is kept.
  const bool planar = NonCoplanarity(world) < kCoplanarBelow;
  std::vector<int> methods = {cv::SOLVEPNP_SQPNP, cv::SOLVEPNP_EPNP};
  if (planar) methods.push_back(cv::SOLVEPNP_IPPE);
  std::optional<Rigid3d> best;
  double best_error = std::numeric_limits<double>::infinity();
  int most_behind = 0;
  for (const int method : methods) {
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      cv::solvePnPGeneric(object, normalised, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvecs, tvecs,
                          false, static_cast<cv::SolvePnPMethod>(method));
    } catch (const cv::Exception&) {
      continue;  // this solver does not apply to these points; others may
    }
    for (size_t s = 0; s < rvecs.size(); ++s) {
      const Rigid3d pose = WorldFromCamFromOpenCv(rvecs[s], tvecs[s]);
      int behind = 0;
      double error = 0.0;
      for (size_t k = 0; k < world.size(); ++k) {
        const Eigen::Vector3d p = pose.rotation.transpose() * (world[k] - pose.translation);
        if (!(p.z() < 0.0)) {
          ++behind;
          continue;
        }
        error +=
            (Eigen::Vector2d(-f * p.x() / p.z(), -f * p.y() / p.z()) - corrected[k]).squaredNorm();
      }
      if (behind > 0) {
        most_behind = std::max(most_behind, behind);
        continue;
      }
      if (error < best_error) {
        best_error = error;
        best = pose;
      }
    }
  }
  if (!best) {
    return MakeError("no resection puts all " + std::to_string(world.size()) +
                     " points in front of the camera (" + std::to_string(most_behind) +
                     " behind in a candidate)" + (planar ? "; the points lie on one plane" : ""));
  }
  return *best;
}

Status ResectionOptions::Validate() const {
  if (const Status s = ValidateLoss(loss, loss_scale, "resection"); !s.ok()) return s;
  if (max_num_iterations < 1) return MakeError("resection: the iteration count must be positive");
  return ValidateTolerances(function_tolerance, gradient_tolerance, parameter_tolerance,
                            "resection");
}

Expected<Rigid3d> ResectShot(const CameraInterior& interior, const ImageGeometry& geometry,
                             const ShotCorrespondences& c, const Rigid3d& start, double* rms_px,
                             const ResectionOptions& options) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  QuietCeresLogging();
  double pose[kPoseSize];
  PoseFromRigid(start, pose);
  CameraInterior fixed = interior;
  // One loss object for every residual block; it outlives the problem.
  const std::unique_ptr<ceres::LossFunction> loss =
      MakeLossFunction(options.loss, options.loss_scale);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  const double scale = PixelsPerMeasuredUnit(interior.model, geometry);
  std::vector<Eigen::Vector2d> measured;
  for (const Eigen::Vector2d& pixel : c.pixel)
    measured.push_back(MeasuredFromPixel(interior.model, geometry, pixel));
  VisitLensModel(interior.model, [&]<typename Lens>(LensTag<Lens>) {
    for (size_t k = 0; k < c.world.size(); ++k) {
      problem.AddResidualBlock(new FixedPointShotChainCostT<Lens>(measured[k], scale, c.world[k]),
                               loss.get(), fixed.data(), pose);
    }
  });
  problem.SetParameterBlockConstant(fixed.data());
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_num_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.gradient_tolerance = options.gradient_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable()) {
    return MakeError("resection did not converge: " + summary.message);
  }
  const Rigid3d result = RigidFromPose(pose);
  double sum = 0.0;
  for (size_t k = 0; k < c.world.size(); ++k) {
    double r[2];
    const bool projects = VisitLensModel(interior.model, [&]<typename Lens>(LensTag<Lens>) {
      const FixedPointShotCostT<Lens> cost{{measured[k], scale}, c.world[k]};
      return cost(fixed.data(), pose, r);
    });
    if (!projects) return MakeError("resection puts a point behind the camera");
    sum += r[0] * r[0] + r[1] * r[1];
  }
  if (rms_px) *rms_px = std::sqrt(sum / static_cast<double>(c.world.size()));
  return result;
}

namespace {

// What stages 1-2 gather from the images, per camera (and per image).
struct ShotStarts {
  ShotStarts(size_t ne, size_t m)
      : corr(ne), f_dlt(m), x0_dlt(m), y0_dlt(m), homographies(m), usable(m, 0), few_points(m) {}

  std::vector<std::vector<ShotCorrespondences>> corr;  // [epoch][shot]; empty: not used
  std::vector<std::vector<double>> f_dlt, x0_dlt, y0_dlt;
  std::vector<std::vector<Eigen::Matrix3d>> homographies;
  std::vector<int> usable;
  std::vector<std::string> few_points;  // the images left out, for the error message
};

// Whether an image has enough labelled control points, not all on one line,
// to start from; an image that has not is left out with a warning.
bool ShotUsable(const CalibrationData& data, const ObservedEpoch& epoch, const Shot& shot,
                const ShotCorrespondences& c, size_t cam, InitialState* state, ShotStarts* starts) {
  if (static_cast<int>(c.world.size()) < kMinPointsPerShot) {
    state->warnings.push_back(ShotName(data, epoch, shot) + ": " + std::to_string(c.world.size()) +
                              " labelled control points, fewer than " +
                              std::to_string(kMinPointsPerShot) + "; image not used");
    if (!starts->few_points[cam].empty()) starts->few_points[cam] += ", ";
    starts->few_points[cam] += ShotName(data, epoch, shot) + ": " + std::to_string(c.world.size());
    return false;
  }
  if (NonCollinearity(c.world) < kCollinearBelow) {
    // One column or row of markers at the edge of the view: the rotation
    // about that line is free.
    state->warnings.push_back(ShotName(data, epoch, shot) + ": the " +
                              std::to_string(c.world.size()) +
                              " labelled control points lie on one line; image not used");
    if (!starts->few_points[cam].empty()) starts->few_points[cam] += ", ";
    starts->few_points[cam] +=
        ShotName(data, epoch, shot) + ": " + std::to_string(c.world.size()) + " on one line";
    return false;
  }
  return true;
}

// Stage 1 for one usable image: its DLT, or its plane's homography.
void AddShotStart(const ShotCorrespondences& c, size_t cam, ShotStarts* starts) {
  if (NonCoplanarity(c.world) >= kCoplanarBelow) {
    const auto dlt = SolveDlt(c.world, c.image_mm);
    if (dlt.ok()) {
      starts->f_dlt[cam].push_back(dlt->f);
      starts->x0_dlt[cam].push_back(dlt->x0);
      starts->y0_dlt[cam].push_back(dlt->y0);
    }
  } else {
    const PlaneFrame plane = FitPlane(c.world);
    std::vector<Eigen::Vector2d> uv;
    for (const auto& p : c.world)
      uv.push_back((plane.axes.transpose() * (p - plane.origin)).head<2>());
    const auto h = SolveHomography(uv, c.image_mm);
    if (h.ok()) starts->homographies[cam].push_back(*h);
  }
}

// Stage 1: per image DLT or homography.
Status GatherShotStarts(const CalibrationData& data, int m, InitialState* state,
                        ShotStarts* starts) {
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    const ObservedEpoch& epoch = data.epochs[e];
    starts->corr[e].resize(epoch.shots.size());
    for (size_t s = 0; s < epoch.shots.size(); ++s) {
      const Shot& shot = epoch.shots[s];
      if (shot.camera < 0 || shot.camera >= m) {
        return MakeError(ShotName(data, epoch, shot) + ": camera " + std::to_string(shot.camera) +
                         " is not one of the " + std::to_string(m) + " cameras");
      }
      ShotCorrespondences c = Correspondences(data, shot);
      const auto cam = static_cast<size_t>(shot.camera);
      if (c.world.empty()) continue;  // looking away from the field
      if (!ShotUsable(data, epoch, shot, c, cam, state, starts)) continue;
      ++starts->usable[cam];
      AddShotStart(c, cam, starts);
      starts->corr[e][s] = std::move(c);
    }
  }
  return OkStatus();
}

// Stage 2: each camera's interior from its DLTs, or Zhang's closed form.
Status StartInteriors(const CalibrationData& data, int m, const ShotStarts& starts,
                      const std::vector<LensModelId>& lens_models, InitialState* state) {
  for (int i = 0; i < m; ++i) {
    const auto cam = static_cast<size_t>(i);
    if (starts.usable[cam] == 0) {
      return MakeError("camera " + std::to_string(i) +
                       " never sees the field: no image with at least " +
                       std::to_string(kMinPointsPerShot) + " labelled control points" +
                       (starts.few_points[cam].empty()
                            ? std::string(" (no control point in any image)")
                            : " (labelled control points: " + starts.few_points[cam] + ")"));
    }
    CameraInterior& interior = state->interiors[cam];
    if (!starts.f_dlt[cam].empty()) {
      interior[kF] = Median(starts.f_dlt[cam]);
      // A single DLT's principal point is poor; many agree on the median.
      if (starts.f_dlt[cam].size() >= 3) {
        interior[kX0] = Median(starts.x0_dlt[cam]);
        interior[kY0] = Median(starts.y0_dlt[cam]);
      }
    } else {
      const auto zhang = InteriorFromHomographies(starts.homographies[cam]);
      if (!zhang.ok()) {
        return MakeError("camera " + std::to_string(i) + ": degenerate geometry: " + zhang.error());
      }
      interior = *zhang;
    }
    const ImageGeometry& g = data.cameras[cam];
    const double half_diag = 0.5 * std::hypot(g.width, g.height) * g.pixel_size_mm;
    if (!(interior[kF] > 0.05 * half_diag && interior[kF] < 50.0 * half_diag)) {
      return MakeError("camera " + std::to_string(i) +
                       ": degenerate geometry: the start of its principal distance (" +
                       std::to_string(interior[kF] / g.pixel_size_mm) + " px) is implausible");
    }
    if (std::abs(interior[kX0]) > half_diag || std::abs(interior[kY0]) > half_diag) {
      interior[kX0] = interior[kY0] = 0.0;
    }
    if (cam < lens_models.size() && lens_models[cam] != LensModelId::kFraser)
      interior = InteriorFromPinhole(lens_models[cam], g, PinholeOf(interior, g));
  }
  return OkStatus();
}

struct ShotIndex {
  size_t epoch, shot;
};

// Stage 3's resections. The images are independent, so they are resected in
// parallel (a third of the initialisation's time on one thread); the
// outcomes come back in image order, so the warnings and the start do not
// depend on the threads.
std::vector<Expected<Rigid3d>> ResectInParallel(
    const CalibrationData& data, const std::vector<std::vector<ShotCorrespondences>>& corr,
    const std::vector<ShotIndex>& to_resect, const ResectionOptions& resection,
    const InitialState& state) {
  std::vector<Expected<Rigid3d>> poses(to_resect.size(), MakeError("not resected"));
  cv::parallel_for_(cv::Range(0, static_cast<int>(to_resect.size())), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      const auto [e, s] = to_resect[static_cast<size_t>(k)];
      const ShotCorrespondences& c = corr[e][s];
      const auto cam = static_cast<size_t>(data.epochs[e].shots[s].camera);
      auto start = PoseFromCorrespondences(state.interiors[cam], c);
      poses[static_cast<size_t>(k)] =
          start.ok()
              ? ResectShot(state.interiors[cam], data.cameras[cam], c, *start, nullptr, resection)
              : Expected<Rigid3d>(start.failure());
    }
  });
  return poses;
}

// Stage 3: resection of every usable image.
Status ResectShots(const CalibrationData& data, int m,
                   const std::vector<std::vector<ShotCorrespondences>>& corr,
                   const ResectionOptions& resection, InitialState* state) {
  std::vector<ShotIndex> to_resect;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (size_t s = 0; s < corr[e].size(); ++s) {
      if (!corr[e][s].world.empty()) to_resect.push_back({e, s});
    }
  }
  const std::vector<Expected<Rigid3d>> poses =
      ResectInParallel(data, corr, to_resect, resection, *state);
  std::vector<int> resected(static_cast<size_t>(m), 0);
  std::vector<std::string> resection_failures(static_cast<size_t>(m));
  for (size_t k = 0; k < to_resect.size(); ++k) {
    const ObservedEpoch& epoch = data.epochs[to_resect[k].epoch];
    const Shot& shot = epoch.shots[to_resect[k].shot];
    const auto cam = static_cast<size_t>(shot.camera);
    const Expected<Rigid3d>& pose = poses[k];
    // One image that cannot be resected is left out with a warning; only a
    // camera left with no image fails the initialisation.
    if (!pose.ok()) {
      state->warnings.push_back(ShotName(data, epoch, shot) + ": " + pose.error() +
                                "; image not used");
      resection_failures[cam] += (resection_failures[cam].empty() ? "" : "; ") +
                                 ShotName(data, epoch, shot) + ": " + pose.error();
      continue;
    }
    state->world_from_cam[to_resect[k].epoch][cam] = *pose;
    ++resected[cam];
  }
  for (int i = 0; i < m; ++i) {
    if (resected[static_cast<size_t>(i)] == 0) {
      return MakeError("camera " + std::to_string(i) + ": no image could be resected (" +
                       resection_failures[static_cast<size_t>(i)] + ")");
    }
  }
  return OkStatus();
}

// Stage 3b, for every model but the paper's fraser: each camera's interior
// refined on its own resected images (control points held, the images'
// poses free). A pinhole start leaves a wide lens's distortion to the rig
// adjustment, whose first reweighting can reject the wide points that would
// have pulled the shape right; here the camera's own images settle it
// before the cameras are tied together. Kannala-Brandt's polynomial in the
// angle, linear in its terms, descends from the equidistant start to the
// lens on 60-200 deg lenses alike; every other model starts from the
// Kannala-Brandt solution: fitted to the rays it gives the camera's own
// image points (from each of the model's shape starts, lens_models.h, the
// closest kept), then refined on the images. A camera whose refinement fails
// keeps its start.
struct OwnImages {
  std::vector<size_t> epochs;                      // where the camera was resected
  std::vector<const ShotCorrespondences*> points;  // its points there
};

// The camera's own images: least robust cost per point, poses updated.
template <typename Lens>
std::optional<double> RefineOnOwnImages(const ImageGeometry& g, const OwnImages& own,
                                        const ResectionOptions& resection, CameraInterior* interior,
                                        std::vector<std::array<double, kPoseSize>>* poses) {
  const double scale = PixelsPerMeasuredUnit(Lens::kId, g);
  const std::unique_ptr<ceres::LossFunction> loss =
      MakeLossFunction(resection.loss, resection.loss_scale);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  int points = 0;
  for (size_t k = 0; k < own.points.size(); ++k) {
    const ShotCorrespondences& sc = *own.points[k];
    for (size_t p = 0; p < sc.world.size(); ++p) {
      const FixedPointShotCostT<Lens> cost{{MeasuredFromPixel(Lens::kId, g, sc.pixel[p]), scale},
                                           sc.world[p]};
      double r[2];
      // A point out of the start's domain would fail the first evaluation.
      if (!cost(interior->data(), (*poses)[k].data(), r)) continue;
      problem.AddResidualBlock(
          FixedPointShotCostT<Lens>::Create(cost.residual.observed, scale, sc.world[p]), loss.get(),
          interior->data(), (*poses)[k].data());
      ++points;
    }
  }
  if (points < Lens::kNumParams + kPoseSize) return std::nullopt;
  for (int k = 0; k < Lens::kNumParams; ++k) {
    if (std::isfinite(Lens::kLower[static_cast<size_t>(k)]))
      problem.SetParameterLowerBound(interior->data(), k, Lens::kLower[static_cast<size_t>(k)]);
    if (std::isfinite(Lens::kUpper[static_cast<size_t>(k)]))
      problem.SetParameterUpperBound(interior->data(), k, Lens::kUpper[static_cast<size_t>(k)]);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = 200;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) return std::nullopt;
  return summary.final_cost / points;
}

// An image point against a fixed ray of the camera frame.
template <typename Lens>
struct RayCost {
  LensResidual<Lens> residual;
  Eigen::Vector3d ray;

  template <typename T>
  bool operator()(const T* interior, T* r) const {
    return residual(interior, ray.cast<T>().eval(), r);
  }
};

// The interior of model Lens closest to `rays` -> `pixels` (pixel error),
// from each of its shape starts about `start`; the best one.
template <typename Lens>
std::optional<CameraInterior> FitToRays(const ImageGeometry& g, const CameraInterior& start,
                                        const std::vector<Eigen::Vector3d>& rays,
                                        const std::vector<Eigen::Vector2d>& pixels) {
  const double scale = PixelsPerMeasuredUnit(Lens::kId, g);
  std::optional<CameraInterior> best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int shape = 0; shape < Lens::kNumShapeStarts; ++shape) {
    CameraInterior interior = start;
    Lens::ShapeStart(shape, interior.data());
    ceres::Problem problem;
    int used = 0;
    for (size_t k = 0; k < rays.size(); ++k) {
      const LensResidual<Lens> residual{MeasuredFromPixel(Lens::kId, g, pixels[k]), scale};
      double r[2];
      if (!residual(interior.data(), rays[k], r)) continue;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RayCost<Lens>, 2, Lens::kNumParams>(
                                   new RayCost<Lens>{residual, rays[k]}),
                               nullptr, interior.data());
      ++used;
    }
    if (used < Lens::kNumParams) continue;
    for (int k = 0; k < Lens::kNumParams; ++k) {
      if (std::isfinite(Lens::kLower[static_cast<size_t>(k)]))
        problem.SetParameterLowerBound(interior.data(), k, Lens::kLower[static_cast<size_t>(k)]);
      if (std::isfinite(Lens::kUpper[static_cast<size_t>(k)]))
        problem.SetParameterUpperBound(interior.data(), k, Lens::kUpper[static_cast<size_t>(k)]);
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.max_num_iterations = 200;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (!summary.IsSolutionUsable()) continue;
    const double cost = summary.final_cost / used;
    if (cost < best_cost) {
      best_cost = cost;
      best = interior;
    }
  }
  return best;
}

template <typename Lens>
void RefineCameraInterior(const CalibrationData& data, int cam,
                          const std::vector<std::vector<ShotCorrespondences>>& corr,
                          const ResectionOptions& resection, InitialState* state) {
  const auto c = static_cast<size_t>(cam);
  const ImageGeometry& g = data.cameras[c];
  OwnImages own;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    if (!state->world_from_cam[e][c]) continue;
    for (size_t s = 0; s < corr[e].size(); ++s) {
      if (data.epochs[e].shots[s].camera == cam && !corr[e][s].world.empty()) {
        own.epochs.push_back(e);
        own.points.push_back(&corr[e][s]);
      }
    }
  }
  if (own.points.empty()) return;
  std::vector<std::array<double, kPoseSize>> poses(own.points.size());
  for (size_t k = 0; k < own.points.size(); ++k)
    PoseFromRigid(*state->world_from_cam[own.epochs[k]][c], poses[k].data());
  const PinholeInterior pinhole = PinholeOf(state->interiors[c], g);
  CameraInterior kb = InteriorFromPinhole(LensModelId::kKannalaBrandt, g, pinhole);
  if (!RefineOnOwnImages<KannalaBrandtLens>(g, own, resection, &kb, &poses)) return;
  CameraInterior interior = kb;
  if constexpr (Lens::kId != LensModelId::kKannalaBrandt) {
    std::vector<Eigen::Vector3d> rays;
    std::vector<Eigen::Vector2d> pixels;
    for (const ShotCorrespondences* sc : own.points) {
      for (const Eigen::Vector2d& pixel : sc->pixel) {
        Eigen::Vector3d ray;
        if (!UnprojectPixel(kb, g, pixel, &ray)) continue;
        rays.push_back(ray);
        pixels.push_back(pixel);
      }
    }
    const auto fitted =
        FitToRays<Lens>(g, InteriorFromPinhole(Lens::kId, g, PinholeOf(kb, g)), rays, pixels);
    if (!fitted) return;
    interior = *fitted;
    if (!RefineOnOwnImages<Lens>(g, own, resection, &interior, &poses)) return;
  }
  state->interiors[c] = interior;
  for (size_t k = 0; k < own.points.size(); ++k)
    state->world_from_cam[own.epochs[k]][c] = RigidFromPose(poses[k].data());
}

void RefineInteriors(const CalibrationData& data, int m,
                     const std::vector<std::vector<ShotCorrespondences>>& corr,
                     const ResectionOptions& resection, InitialState* state) {
  cv::parallel_for_(cv::Range(0, m), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const LensModelId model = state->interiors[static_cast<size_t>(i)].model;
      if (model == LensModelId::kFraser) continue;
      VisitLensModel(model, [&]<typename Lens>(LensTag<Lens>) {
        RefineCameraInterior<Lens>(data, i, corr, resection, state);
      });
    }
  });
}

using PairRelatives = std::map<std::pair<int, int>, std::vector<Rigid3d>>;  // (u, v): v_from_u

// Stage 4's relative orientations between every pair of cameras seen together.
PairRelatives RelativeOrientations(int m, const InitialState& state) {
  PairRelatives pair_relatives;
  for (size_t e = 0; e < state.world_from_cam.size(); ++e) {
    for (int u = 0; u < m; ++u) {
      const auto& wu = state.world_from_cam[e][static_cast<size_t>(u)];
      if (!wu) continue;
      for (int v = 0; v < m; ++v) {
        const auto& wv = state.world_from_cam[e][static_cast<size_t>(v)];
        if (u == v || !wv) continue;
        pair_relatives[{u, v}].push_back(RelativeOrientation(*wu, *wv));
      }
    }
  }
  return pair_relatives;
}

// Stage 4: a spanning tree from the master through the best-linked pairs.
void PlaceCameras(int m, int master, PairRelatives& pair_relatives, InitialState* state) {
  std::vector<bool> placed(static_cast<size_t>(m), false);
  placed[static_cast<size_t>(master)] = true;
  state->master_from_cam[static_cast<size_t>(master)] = Rigid3d();
  for (int round = 1; round < m; ++round) {
    // The unplaced camera with the most epochs shared with a placed one.
    int best_u = -1, best_v = -1;
    size_t best_count = 0;
    for (const auto& [key, rel] : pair_relatives) {
      const auto [u, v] = key;
      if (!placed[static_cast<size_t>(u)] && placed[static_cast<size_t>(v)] &&
          rel.size() > best_count) {
        best_u = u;
        best_v = v;
        best_count = rel.size();
      }
    }
    if (best_u < 0) break;
    // master_from_u = master_from_v * v_from_u.
    state->master_from_cam[static_cast<size_t>(best_u)] =
        *state->master_from_cam[static_cast<size_t>(best_v)] *
        AverageRigid(pair_relatives[{best_u, best_v}]);
    placed[static_cast<size_t>(best_u)] = true;
  }
}

// Stage 4: each epoch's master orientation from whichever cameras saw the field.
void PlaceMasterPerEpoch(int m, InitialState* state) {
  for (size_t e = 0; e < state->world_from_master.size(); ++e) {
    std::vector<Rigid3d> candidates;
    for (int i = 0; i < m; ++i) {
      const auto& w = state->world_from_cam[e][static_cast<size_t>(i)];
      const auto& rel = state->master_from_cam[static_cast<size_t>(i)];
      if (w && rel) candidates.push_back(*w * rel->Inverse());
    }
    if (!candidates.empty()) state->world_from_master[e] = AverageRigid(candidates);
  }
}

// RMS (px) of camera `cam`'s points in `c` seen from `world_from_cam`; NaN
// where a point falls outside the lens's domain.
double ReprojectionRmsPx(const CameraInterior& interior, const ShotCorrespondences& c,
                         const Rigid3d& world_from_cam) {
  const Rigid3d cam_from_world = world_from_cam.Inverse();
  double sum = 0.0;
  for (size_t k = 0; k < c.world.size(); ++k) {
    Eigen::Vector2d pixel;
    if (!ProjectCameraPoint(interior, c.geometry, cam_from_world * c.world[k], &pixel))
      return std::numeric_limits<double>::quiet_NaN();
    sum += (pixel - c.pixel[k]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(std::max<size_t>(c.world.size(), 1)));
}

// Stage 4b: an image whose own pose does not fit the rig in its epoch. The
// cameras of an epoch expose one after another (free-running webcams); a
// frame of another moment (a rig carried on while a camera still delivered
// the old view, an interval trigger on a moving rig) puts that camera where
// the rig is not, and in the adjustment it would drag the epoch's master
// pose off the other cameras' images (on 9 epochs of two cameras, one such
// image made a camera miss by 12-38 px, or sigma0 3.9 px).
//
// Each camera's resection proposes the epoch's master pose, and each other
// camera's points are reprojected through it and their start relative
// orientations. How far they land off varies from epoch to epoch even on
// consistent images (the start's interiors are a pinhole's: 100-200 px on
// the ring in a dense room), so the measure is against what is usual for
// that pair of cameras: an image fits a proposal when it lands within
// kOffRigTimesUsual x the pair's median over the epochs, or within
// kOffRigFraction of the image diagonal, or 4x its own resection's RMS. The
// proposal that the most images fit is kept (on a tie, the one whose images
// hold more points, then the master's); an image that does not fit it is
// left out with a warning. A pair seen together in fewer than
// kOffRigMinEpochs epochs has no usual and is not judged.
constexpr double kOffRigFraction = 0.03;
constexpr double kOffRigTimesUsual = 4.0;
constexpr int kOffRigMinEpochs = 3;

void LeaveOutImagesOffTheRig(const CalibrationData& data, int master,
                             const std::vector<std::vector<ShotCorrespondences>>& corr,
                             InitialState* state) {
  struct Judged {
    int cam;
    size_t shot;
    double own_rms;
  };
  const size_t ne = data.epochs.size();
  std::vector<std::vector<Judged>> judged(ne);
  // off[e][j][i]: camera judged[e][i]'s image reprojected through judged[e][j]'s proposal.
  std::vector<std::vector<std::vector<double>>> off(ne);
  std::map<std::pair<int, int>, std::vector<double>> pair_offs;  // (proposer, judged)
  for (size_t e = 0; e < ne; ++e) {
    const ObservedEpoch& epoch = data.epochs[e];
    for (size_t s = 0; s < epoch.shots.size(); ++s) {
      const auto cam = static_cast<size_t>(epoch.shots[s].camera);
      const auto& w = state->world_from_cam[e][cam];
      if (!w || !state->master_from_cam[cam] || corr[e][s].world.empty()) continue;
      judged[e].push_back(
          {static_cast<int>(cam), s, ReprojectionRmsPx(state->interiors[cam], corr[e][s], *w)});
    }
    const std::vector<Judged>& J = judged[e];
    off[e].assign(J.size(), std::vector<double>(J.size(), 0.0));
    for (size_t j = 0; j < J.size() && J.size() >= 2; ++j) {
      const auto cj = static_cast<size_t>(J[j].cam);
      const Rigid3d world_from_master =
          *state->world_from_cam[e][cj] * state->master_from_cam[cj]->Inverse();
      for (size_t i = 0; i < J.size(); ++i) {
        if (i == j) continue;
        const auto ci = static_cast<size_t>(J[i].cam);
        off[e][j][i] = ReprojectionRmsPx(state->interiors[ci], corr[e][J[i].shot],
                                         world_from_master * *state->master_from_cam[ci]);
        pair_offs[{J[j].cam, J[i].cam}].push_back(
            std::isfinite(off[e][j][i]) ? off[e][j][i] : std::numeric_limits<double>::max());
      }
    }
  }
  std::map<std::pair<int, int>, double> usual;
  for (auto& [pair, v] : pair_offs) {
    if (static_cast<int>(v.size()) >= kOffRigMinEpochs) usual[pair] = Median(v);
  }
  for (size_t e = 0; e < ne; ++e) {
    const std::vector<Judged>& J = judged[e];
    if (J.size() < 2) continue;
    const ObservedEpoch& epoch = data.epochs[e];
    // fits[j][i]: camera i's image fits proposal j.
    std::vector<std::vector<bool>> fits(J.size(), std::vector<bool>(J.size(), true));
    size_t best = 0;
    std::tuple<int, size_t, bool> best_score{-1, 0, false};
    for (size_t j = 0; j < J.size(); ++j) {
      int count = 0;
      size_t points = 0;
      for (size_t i = 0; i < J.size(); ++i) {
        const ShotCorrespondences& c = corr[e][J[i].shot];
        const auto it = usual.find({J[j].cam, J[i].cam});
        if (i != j && it != usual.end()) {
          const double diagonal = std::hypot(c.geometry.width, c.geometry.height);
          fits[j][i] = off[e][j][i] <= std::max({kOffRigTimesUsual * it->second,
                                                 kOffRigFraction * diagonal, 4.0 * J[i].own_rms});
        }
        if (fits[j][i]) {
          ++count;
          points += c.world.size();
        }
      }
      const std::tuple<int, size_t, bool> score{count, points, J[j].cam == master};
      if (score > best_score) {
        best_score = score;
        best = j;
      }
    }
    for (size_t i = 0; i < J.size(); ++i) {
      if (fits[best][i]) continue;
      const Shot& shot = epoch.shots[J[i].shot];
      const double px = off[e][best][i];
      state->warnings.push_back(fmt::format(
          "{}: does not fit the rig in its epoch ({} where cam{} puts it, {:.0f} px usual; a "
          "frame of another moment, or the rig moved while the cameras exposed?); image not used",
          ShotName(data, epoch, shot),
          std::isfinite(px) ? fmt::format("{:.0f} px off", px) : std::string("not in view"),
          J[best].cam, usual.at({J[best].cam, J[i].cam})));
      state->world_from_cam[e][static_cast<size_t>(J[i].cam)].reset();
    }
  }
}

}  // namespace

Expected<InitialState> Initialise(const CalibrationData& input, int master,
                                  const ResectionOptions& resection,
                                  const std::vector<LensModelId>& lens_models) {
  if (const Status s = resection.Validate(); !s.ok()) return s.failure();
  std::optional<ProvisionalField> provisional;
  if (input.self_calibrating()) {
    auto started = StartUnsurveyedField(input);
    if (!started.ok()) return started.failure();
    provisional = std::move(*started);
  }
  const CalibrationData& data = provisional ? provisional->data : input;
  const int m = data.num_cameras();
  if (m < 1) return MakeError("no camera to calibrate");
  if (master < 0 || master >= m) {
    return MakeError("master camera " + std::to_string(master) + " is not one of the " +
                     std::to_string(m) + " cameras");
  }
  const size_t ne = data.epochs.size();
  InitialState state;
  state.interiors.resize(static_cast<size_t>(m));
  state.world_from_cam.assign(ne, std::vector<std::optional<Rigid3d>>(static_cast<size_t>(m)));
  state.master_from_cam.resize(static_cast<size_t>(m));
  state.world_from_master.resize(ne);

  // 1-2: per image DLT or homography, then each camera's interior.
  ShotStarts starts(ne, static_cast<size_t>(m));
  if (const Status s = GatherShotStarts(data, m, &state, &starts); !s.ok()) return s.failure();
  if (const Status s = StartInteriors(data, m, starts, lens_models, &state); !s.ok())
    return s.failure();
  // 3: resection of every usable image.
  if (const Status s = ResectShots(data, m, starts.corr, resection, &state); !s.ok()) {
    return s.failure();
  }
  RefineInteriors(data, m, starts.corr, resection, &state);
  // 4: relative orientations between every pair of cameras seen together,
  // then a spanning tree from the master through the best-linked pairs.
  PairRelatives pair_relatives = RelativeOrientations(m, state);
  PlaceCameras(m, master, pair_relatives, &state);
  // 4b: images off the rig left out, the rig placed again without them.
  const size_t warned = state.warnings.size();
  LeaveOutImagesOffTheRig(data, master, starts.corr, &state);
  if (state.warnings.size() > warned) {
    pair_relatives = RelativeOrientations(m, state);
    state.master_from_cam.assign(static_cast<size_t>(m), std::nullopt);
    PlaceCameras(m, master, pair_relatives, &state);
  }
  PlaceMasterPerEpoch(m, &state);
  if (provisional) {
    state.world_from_plane = provisional->world_from_plane;
    for (const auto& [code, cp] : data.control) {
      if (cp.unknown()) state.point_starts[code] = cp.position;
    }
    state.warnings.insert(state.warnings.begin(), provisional->warnings.begin(),
                          provisional->warnings.end());
  }
  return state;
}

}  // namespace rigcal
