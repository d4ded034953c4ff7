// SPDX-License-Identifier: Apache-2.0
#pragma once
// Stage 2 of the detector: each candidate region measured at full resolution
// and accepted only when it really is a marker of docs/markers.md.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <optional>

#include "calib/decode/detections.h"
#include "calib/decode/regions.h"

namespace rigcal::decode {

struct MeasuredMarker {
  MarkerKind kind = MarkerKind::kCommon;
  int internal = -1;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // the marker point, (col, row)
  // Marker plane -> image. Coded: lattice units (p = R / 2) of the printed
  // frame (u, v). Common: units of S, with u and v known only up to a
  // quarter turn (the square looks the same four ways).
  Eigen::Matrix3d image_from_marker = Eigen::Matrix3d::Identity();
  MarkerOutline outline;
};

// The printed lattice (docs/markers.md), in units of p, indexed by code bit.
inline constexpr double kCodeDotLattice[6][2] = {{0, -1}, {-1, 0}, {0, 0}, {-1, 1}, {0, 1}, {1, 1}};
inline constexpr double kD1[2] = {1, 0};
inline constexpr double kD2[2] = {1, -1};
inline constexpr double kD3[2] = {-1, -1};
// Dot radii in units of p: orientation dots 0.15 R, code dots 0.09 R.
inline constexpr double kOrientationDotRadius = 0.30;
inline constexpr double kCodeDotRadius = 0.18;

std::optional<MeasuredMarker> MeasureCodedMarker(const cv::Mat& gray, const Ellipse& initial,
                                                 const DecodeOptions& options);

std::optional<MeasuredMarker> MeasureCommonMarker(const cv::Mat& gray,
                                                  const std::array<Eigen::Vector2d, 4>& corners,
                                                  const DecodeOptions& options);

}  // namespace rigcal::decode
