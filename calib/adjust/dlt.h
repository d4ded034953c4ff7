// SPDX-License-Identifier: Apache-2.0
#pragma once
// Direct linear transformation and the closed-form starts of a camera.
//
// All image coordinates here are image-plane mm (docs/camera-model.md: x right,
// y up, origin at the image centre); distortion is ignored, which is what
// makes these closed forms and why they are only starting values.

#include <Eigen/Core>
#include <vector>

#include "calib/model/camera_model.h"
#include "calib/model/rigid3.h"
#include "util/expected.h"

namespace rigcal {

// A pinhole camera recovered from a 3x4 projection: principal point (x0, y0)
// and principal distance f in image-plane mm, world_from_cam as in rigid3.h.
struct PinholeStart {
  double x0 = 0.0;
  double y0 = 0.0;
  double f = 0.0;
  Rigid3d world_from_cam;
};

// The smallest singular value of the centred points over the largest: 0 for
// points on one plane (or line), about 1 for a well spread cloud.
double NonCoplanarity(const std::vector<Eigen::Vector3d>& world);

// The middle singular value of the centred points over the largest: 0 for
// points on one line, from which no pose can be resected.
double NonCollinearity(const std::vector<Eigen::Vector3d>& world);

// DLT (11 parameters, Hartley-normalised) from at least 6 correspondences of
// non-coplanar object points, decomposed by RQ into interior and exterior
// orientation. Fails on coplanar points, too few points, or a decomposition
// that puts the points behind the camera.
Expected<PinholeStart> SolveDlt(const std::vector<Eigen::Vector3d>& world,
                                const std::vector<Eigen::Vector2d>& image_mm);

// The plane-to-image homography of a planar view: object points given by
// their (X, Y) with Z = 0. At least 4 points.
Expected<Eigen::Matrix3d> SolveHomography(const std::vector<Eigen::Vector2d>& plane,
                                          const std::vector<Eigen::Vector2d>& image_mm);

// Zhang's closed form for square pixels without skew: principal point and f
// from the homographies of several views of a plane. With one view (or when
// the principal point is not recoverable) the principal point is taken at the
// image centre and only f is solved.
Expected<CameraInterior> InteriorFromHomographies(const std::vector<Eigen::Matrix3d>& homographies);

}  // namespace rigcal
