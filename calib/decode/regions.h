// SPDX-License-Identifier: Apache-2.0
#pragma once
// Stage 1 of the detector: candidate marker regions from a downscaled,
// locally thresholded copy of the image. Candidates are rough; the
// measurement stage (markers.h) accepts or drops each one at full resolution.

#include <Eigen/Core>
#include <array>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/decode/geometry.h"

namespace rigcal::decode {

struct RegionCandidate {
  MarkerKind kind = MarkerKind::kCommon;
  Ellipse ellipse;                         // coded: outline ellipse, full-res px
  std::array<Eigen::Vector2d, 4> corners;  // common: square corners, full-res px,
                                           // positive (clockwise on screen) order
};

// The pixels of `gray` (CV_8UC1) darker than threshold_ratio times their
// local mean over a box of threshold_window_fraction of the shorter side
// (at least 15 px): 255 where dark, else 0.
cv::Mat DarkPixels(const cv::Mat& gray, const DecodeOptions& options);

// `downscale` is the resolved factor (1, 2 or 4).
std::vector<RegionCandidate> FindMarkerRegions(const cv::Mat& gray, const DecodeOptions& options,
                                               int downscale);

}  // namespace rigcal::decode
