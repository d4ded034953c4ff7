// SPDX-License-Identifier: Apache-2.0
#include "calib/apply/undistort.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/apply/projection.h"
#include "calib/model/frames.h"
#include "calib/model/lens_models.h"

namespace rigcal {

Eigen::Matrix3d IdealPinhole::K() const {
  Eigen::Matrix3d k;
  k << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

Status UndistortOptions::Validate() const {
  if (!(fov_deg == 0.0 || (fov_deg > 0.0 && fov_deg < 180.0))) {
    return MakeError(fmt::format("--fov {} is not between 0 and 180 degrees", fov_deg));
  }
  if (width < 0 || height < 0 || (width == 0) != (height == 0)) {
    return MakeError(
        fmt::format("--size {}x{}: give both a width and a height above 0", width, height));
  }
  return OkStatus();
}

Expected<IdealPinhole> UndistortedPinhole(const ResultCamera& camera,
                                          const UndistortOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s.failure();
  IdealPinhole pinhole;
  pinhole.width = options.width > 0 ? options.width : camera.geometry.width;
  pinhole.height = options.height > 0 ? options.height : camera.geometry.height;
  pinhole.cx = 0.5 * (pinhole.width - 1);
  pinhole.cy = 0.5 * (pinhole.height - 1);
  double f_px = 0.0;
  if (options.fov_deg > 0.0) {
    f_px = 0.5 * pinhole.width / std::tan(0.5 * options.fov_deg * std::numbers::pi / 180.0);
  } else {
    // The model's pinhole part, in image-plane mm for every model.
    f_px = PinholeOf(camera.interior, camera.geometry).f / camera.geometry.pixel_size_mm;
    if (pinhole.width != camera.geometry.width && camera.geometry.width > 0) {
      f_px *= static_cast<double>(pinhole.width) / camera.geometry.width;
    }
  }
  if (!(f_px > 0.0) || !std::isfinite(f_px)) {
    return MakeError(fmt::format("camera {}: its model gives no principal distance to undistort to",
                                 camera.index));
  }
  pinhole.fx = pinhole.fy = f_px;
  return pinhole;
}

PixelMap MakePixelMap(const ResultCamera& camera, const IdealPinhole& pinhole,
                      const Eigen::Matrix3d& pinhole_from_cam) {
  PixelMap map{cv::Mat(pinhole.height, pinhole.width, CV_32FC1),
               cv::Mat(pinhole.height, pinhole.width, CV_32FC1)};
  // Each target pixel's ray, turned into the camera's frame and into
  // rigcal's image space, is projected by the camera's own model; a row at
  // a time through ProjectPoints with the camera at the master's pose.
  ResultCamera at_origin = camera;
  at_origin.r.setIdentity();
  at_origin.t_mm.setZero();
  const Eigen::Matrix3d cam_from_pinhole = pinhole_from_cam.transpose();
  std::vector<double> rays(3 * static_cast<size_t>(pinhole.width));
  std::vector<double> pixels(2 * static_cast<size_t>(pinhole.width));
  for (int row = 0; row < pinhole.height; ++row) {
    for (int col = 0; col < pinhole.width; ++col) {
      const Eigen::Vector3d ray =
          cam_from_pinhole *
          Eigen::Vector3d((col - pinhole.cx) / pinhole.fx, (row - pinhole.cy) / pinhole.fy, 1.0);
      for (int c = 0; c < 3; ++c) rays[3 * static_cast<size_t>(col) + c] = ray[c];
    }
    ProjectPoints(at_origin, PointFrame::kOpenCv, rays.data(), static_cast<size_t>(pinhole.width),
                  pixels.data());
    float* mx = map.x.ptr<float>(row);
    float* my = map.y.ptr<float>(row);
    for (int col = 0; col < pinhole.width; ++col) {
      const double u = pixels[2 * static_cast<size_t>(col)];
      const double v = pixels[2 * static_cast<size_t>(col) + 1];
      const bool inside = std::isfinite(u) && std::isfinite(v);
      mx[col] = inside ? static_cast<float>(u) : -1.0f;
      my[col] = inside ? static_cast<float>(v) : -1.0f;
    }
  }
  return map;
}

Status CheckCalibratedSize(const ResultCamera& camera, int width, int height) {
  if (width == camera.geometry.width && height == camera.geometry.height) return OkStatus();
  return MakeError(fmt::format("{}x{}, but camera {} was calibrated at {}x{}", width, height,
                               camera.index, camera.geometry.width, camera.geometry.height));
}

cv::Mat RemapImage(const cv::Mat& image, const PixelMap& map) {
  cv::Mat out;
  cv::remap(image, out, map.x, map.y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

Expected<StereoRectification> RectifyStereoPair(const ResultCamera& a, const ResultCamera& b,
                                                const UndistortOptions& options) {
  const auto pinhole = UndistortedPinhole(a, options);
  if (!pinhole.ok()) return pinhole.failure();
  // b's OpenCV frame from a's: x_b = R x_a + t.
  const Rigid3d b_from_a =
      CamFromMaster(b, PointFrame::kOpenCv) * CamFromMaster(a, PointFrame::kOpenCv).Inverse();
  const double baseline = b_from_a.translation.norm();
  if (!(baseline > 1e-9)) {
    return MakeError(
        fmt::format("cameras {} and {} share their projection centre: no stereo pair to rectify",
                    a.index, b.index));
  }
  // OpenCV's rotations of the two frames onto a common image plane; the
  // projections are the pinhole's own (stereoRectify's scaling towards
  // "valid pixels only" degenerates, down to a negative focal length, for
  // cameras of a ring that turn far from one another).
  const Eigen::Matrix3d kk = pinhole->K();
  cv::Mat k, r, t;
  cv::eigen2cv(kk, k);
  cv::eigen2cv(b_from_a.rotation, r);
  cv::eigen2cv(Eigen::Vector3d(b_from_a.translation), t);
  cv::Mat r1, r2, p1, p2, q;
  const cv::Mat no_distortion = cv::Mat::zeros(1, 5, CV_64F);
  cv::stereoRectify(k, no_distortion, k, no_distortion, cv::Size(pinhole->width, pinhole->height),
                    r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY);
  StereoRectification out;
  cv::cv2eigen(r1, out.r_a);
  cv::cv2eigen(r2, out.r_b);
  // b's rectified frame is a's shifted along the baseline: (B, 0, 0) for a
  // side-by-side pair, (0, B, 0) for one above the other.
  const Eigen::Vector3d t_rect = out.r_b * b_from_a.translation;
  out.p_a.leftCols<3>() = kk;
  out.p_a.col(3).setZero();
  out.p_b.leftCols<3>() = kk;
  out.p_b.col(3) = kk * t_rect;
  const bool vertical = std::abs(t_rect.y()) > std::abs(t_rect.x());
  const double shift = vertical ? t_rect.y() : t_rect.x();
  // OpenCV's Q: (col, row, disparity, 1) -> homogeneous point of a's
  // rectified frame.
  out.q << 1.0, 0.0, 0.0, -pinhole->cx, 0.0, 1.0, 0.0, -pinhole->cy, 0.0, 0.0, 0.0, pinhole->fx,
      0.0, 0.0, -1.0 / shift, 0.0;
  out.baseline_mm = baseline;
  out.pinhole = *pinhole;
  out.map_a = MakePixelMap(a, out.pinhole, out.r_a);
  out.map_b = MakePixelMap(b, out.pinhole, out.r_b);
  return out;
}

}  // namespace rigcal
