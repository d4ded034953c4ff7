// SPDX-License-Identifier: Apache-2.0
#pragma once
// Markers seen but too small to read: dark disks and squares on white, the
// outlines of docs/markers.md, smaller than the sizes at which the detector reads
// them, and not among its detections. A camera that labels nothing because
// its markers are a dozen pixels across says so instead of only "never sees
// the field" (rigcal decode, rigcal capture, the field page).
//
// Sizes are image pixels across the marker's outline: a coded marker's disk
// diameter (2 R), a common marker's square side (S), the longer way where
// the view is oblique. The limits are those measured head-on by
// tests/calib/decode/min_size_test.cpp on the simulator's renders (blur
// 0.7 px, noise 2 DN), which checks them: from kReadableCodedPx a coded
// marker's internal code is read, from kReadableCommonPx a common marker's
// cross is found and measured.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/decode/detections.h"

namespace rigcal {

inline constexpr double kReadableCodedPx = 32.0;
inline constexpr double kReadableCommonPx = 28.0;
// Smaller dark blobs are not told apart from noise and texture.
inline constexpr double kSeenMarkerPx = 6.0;
// The search runs only on images with fewer labelled markers than this (an
// image that labels enough for a resection needs no excuse, and decoding
// such frames costs nothing more).
inline constexpr int kTooSmallSearchBelowLabelled = 6;

// Marker-like regions in `gray` (CV_8UC1, the image `found` was detected
// in) between kSeenMarkerPx and the readable size of their kind, away from
// every detection in `found`, and the coded markers `found` left unlabelled
// or rejected below the readable size; empty when `found` labels enough
// markers. Uses the detector's threshold settings of `options`.
std::vector<TooSmallMarker> FindTooSmallMarkers(const cv::Mat& gray, const ImageDetections& found,
                                                const DecodeOptions& options);

// One line for an image whose markers are seen but too small ("12 markers
// seen but too small to read: 17 px across (median); coded markers are read
// from 32 px, common markers from 28 px"); empty when there are none.
std::string TooSmallWarning(const ImageDetections& detections);

}  // namespace rigcal
