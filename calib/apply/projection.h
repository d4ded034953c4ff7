// SPDX-License-Identifier: Apache-2.0
#pragma once
// A calibrated camera of result.json used for what comes next: points of the
// master camera's frame projected to the camera's pixels, and pixels back to
// rays, with exactly the lens model of the calibration (lens_models.h).
//
// Frames (docs/camera-model.md, docs/formats.md "Exports"):
//  - PointFrame::kOpenCv: OpenCV's camera frame, x right, y down, z forward,
//    as the exports; camera i's frame from the master's is x_i = R x_0 + t
//    (CvCamFromCvMaster);
//  - PointFrame::kRigcal: rigcal's image space, x right, y up, z towards the
//    viewer; P_master = R_i P_i + T_i.
// Points are in mm, pixels (col, row) with (0, 0) the centre of the top-left
// pixel. Arrays are row-major: n × 3 points or rays, n × 2 pixels.

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string_view>

#include "calib/model/rigid3.h"
#include "calib/result/result.h"

namespace rigcal {

enum class PointFrame { kOpenCv, kRigcal };

// "opencv" or "rigcal"; none for anything else.
std::optional<PointFrame> ParsePointFrame(std::string_view name);

// Camera i's frame from the master's, both in `frame`.
Rigid3d CamFromMaster(const ResultCamera& camera, PointFrame frame);

// Projects n points of the master's frame into `camera`: pixels[2k], [2k+1]
// are point k's (col, row), NaN where the point lies outside the lens
// model's domain (behind the camera, beyond a fold of its distortion).
// Returns how many were projected. `points` and `pixels` may not overlap.
size_t ProjectPoints(const ResultCamera& camera, PointFrame frame, const double* points, size_t n,
                     double* pixels);

// Unprojects n pixels of `camera` to unit rays of the camera's own frame:
// rays[3k..3k+2], NaN outside the model's domain. Returns how many were.
size_t UnprojectPixels(const ResultCamera& camera, PointFrame frame, const double* pixels, size_t n,
                       double* rays);

}  // namespace rigcal
