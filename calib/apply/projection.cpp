// SPDX-License-Identifier: Apache-2.0
#include "calib/apply/projection.h"

#include <cmath>
#include <limits>

#include "calib/model/frames.h"
#include "calib/model/lens_models.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

std::optional<PointFrame> ParsePointFrame(std::string_view name) {
  if (name == "opencv") return PointFrame::kOpenCv;
  if (name == "rigcal") return PointFrame::kRigcal;
  return std::nullopt;
}

Rigid3d CamFromMaster(const ResultCamera& camera, PointFrame frame) {
  const Rigid3d master_from_cam{camera.r, camera.t_mm};
  if (frame == PointFrame::kOpenCv) return CvCamFromCvMaster(master_from_cam);
  return master_from_cam.Inverse();
}

size_t ProjectPoints(const ResultCamera& camera, PointFrame frame, const double* points, size_t n,
                     double* pixels) {
  // The model's own frame is rigcal's image space: an OpenCV point goes
  // through F = diag(1, -1, -1) after the pose, folded into it here.
  Rigid3d cam_from_master = CamFromMaster(camera, frame);
  if (frame == PointFrame::kOpenCv) {
    const Eigen::Matrix3d f = CvFromRigcalAxes();
    cam_from_master = {f * cam_from_master.rotation, f * cam_from_master.translation};
  }
  const CameraInterior& interior = camera.interior;
  const ImageGeometry& g = camera.geometry;
  // The model is chosen once, outside the loop: the loop body is the
  // model's own inlined projection.
  return VisitLensModel(interior.model, [&]<typename M>(LensTag<M>) {
    size_t projected = 0;
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Vector3d p_cam =
          cam_from_master * Eigen::Vector3d(points[3 * k], points[3 * k + 1], points[3 * k + 2]);
      double u = kNaN, v = kNaN;
      if (M::Project(interior.data(), p_cam, &u, &v) && std::isfinite(u) && std::isfinite(v)) {
        if constexpr (M::kImagePlane) {
          PixelFromImagePlane(g, u, v, &pixels[2 * k], &pixels[2 * k + 1]);
        } else {
          pixels[2 * k] = u;
          pixels[2 * k + 1] = v;
        }
        ++projected;
      } else {
        pixels[2 * k] = kNaN;
        pixels[2 * k + 1] = kNaN;
      }
    }
    return projected;
  });
}

size_t UnprojectPixels(const ResultCamera& camera, PointFrame frame, const double* pixels, size_t n,
                       double* rays) {
  const Eigen::Matrix3d axes =
      frame == PointFrame::kOpenCv ? CvFromRigcalAxes() : Eigen::Matrix3d::Identity();
  size_t unprojected = 0;
  for (size_t k = 0; k < n; ++k) {
    Eigen::Vector3d ray;
    if (UnprojectPixel(camera.interior, camera.geometry,
                       Eigen::Vector2d(pixels[2 * k], pixels[2 * k + 1]), &ray)) {
      ray = axes * ray;
      for (int c = 0; c < 3; ++c) rays[3 * k + c] = ray[c];
      ++unprojected;
    } else {
      for (int c = 0; c < 3; ++c) rays[3 * k + c] = kNaN;
    }
  }
  return unprojected;
}

}  // namespace rigcal
