// SPDX-License-Identifier: Apache-2.0
#pragma once
// A calibrated camera's images resampled to an ideal pinhole (undistortion),
// and a pair of cameras to a rectified stereo pair, with exactly the lens
// model of the calibration: each pixel of the pinhole looks along a ray
// that the camera's model projects to the source pixel it is read from.
//
// The pinhole is OpenCV's: K = [fx 0 cx; 0 fy cy; 0 0 1] in pixels, (0, 0)
// the centre of the top-left pixel, the camera frame x right, y down, z
// forward (PointFrame::kOpenCv of projection.h).

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

struct IdealPinhole {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // px

  Eigen::Matrix3d K() const;
};

struct UndistortOptions {
  // The pinhole's horizontal field of view, degrees (0 < fov < 180); 0: the
  // camera's own principal distance (its model's pinhole part), which keeps
  // the centre's scale and crops a wide lens's edges.
  double fov_deg = 0.0;
  // The pinhole's image size; 0: the camera's.
  int width = 0;
  int height = 0;

  // Empty when usable; otherwise what is wrong, in the option's words.
  Status Validate() const;
};

// The pinhole an undistortion of `camera` resamples to: square pixels, the
// principal point at the image centre.
Expected<IdealPinhole> UndistortedPinhole(const ResultCamera& camera,
                                          const UndistortOptions& options);

// For every pixel of a target image, the source pixel it is read from
// (CV_32FC1 each, cv::remap's maps); -1 where the target's ray lies outside
// the source model's domain.
struct PixelMap {
  cv::Mat x;
  cv::Mat y;
};

// The map from `camera`'s images to `pinhole`, whose frame is turned by
// `pinhole_from_cam` (OpenCV frames) from the camera's: the identity for an
// undistortion, a rectifying rotation for a stereo pair.
PixelMap MakePixelMap(const ResultCamera& camera, const IdealPinhole& pinhole,
                      const Eigen::Matrix3d& pinhole_from_cam = Eigen::Matrix3d::Identity());

// Whether an image of width x height is one of `camera`'s: the message says
// "WxH, but camera I was calibrated at WxH".
Status CheckCalibratedSize(const ResultCamera& camera, int width, int height);

// `image` resampled through `map`, bilinear, black outside the source.
cv::Mat RemapImage(const cv::Mat& image, const PixelMap& map);

// Two cameras of one result rectified: OpenCV's stereoRectify turns their
// frames onto one image plane (r_a, r_b: each camera's OpenCV frame to its
// rectified frame), and both rectified images are the undistorted pinhole
// of camera a (`options`). After it a point's rows agree in the two images
// (its columns, for a pair one above the other). p_a = K [I | 0] and
// p_b = K [I | r_b t] project points of a's rectified frame (OpenCV's
// convention, mm), q is OpenCV's disparity-to-depth matrix.
struct StereoRectification {
  IdealPinhole pinhole;  // the rectified images' size and K
  Eigen::Matrix3d r_a, r_b;
  Eigen::Matrix<double, 3, 4> p_a, p_b;
  Eigen::Matrix4d q;
  double baseline_mm = 0.0;
  PixelMap map_a, map_b;
};

Expected<StereoRectification> RectifyStereoPair(const ResultCamera& a, const ResultCamera& b,
                                                const UndistortOptions& options);

}  // namespace rigcal
