// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the marker detector delivers for one image, and its JSON form
// (`rigcal.detections/1` of docs/formats.md).
//
// Points are pixel coordinates (col, row) as in docs/camera-model.md: (0, 0) is the
// centre of the top-left pixel. A labelled marker carries an external code
// that is present in the field it was decoded against; an unlabelled one has
// none; a rejected one (a coding gross error) carries the reason and is never
// to be used as an observation.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/field/field.h"
#include "util/expected.h"

namespace rigcal {

// Where the marker's outline lies in the image, for overlays and for the
// labeller's local predictions. Not part of the JSON.
struct MarkerOutline {
  // Coded: the outline ellipse (centre, semi-axes in px, angle of the first
  // axis from +col towards +row, radians).
  Eigen::Vector2d ellipse_centre = Eigen::Vector2d::Zero();
  double semi_axis_a = 0.0;
  double semi_axis_b = 0.0;
  double angle_rad = 0.0;
  // Common: the square's corners, in order around the square.
  std::array<Eigen::Vector2d, 4> corners{};
};

struct MarkerDetection {
  MarkerKind kind = MarkerKind::kCommon;
  std::optional<uint16_t> code;  // external code; absent when unlabelled
  int internal = -1;             // internal code 0-63 of a coded marker, -1 otherwise
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // (col, row)
  std::string why;                                  // why it was rejected; empty otherwise
  MarkerOutline outline;
};

// A region that looks like a marker but is too small to read (too_small.h).
struct TooSmallMarker {
  MarkerKind kind = MarkerKind::kCommon;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // (col, row) of its outline's centre
  double size_px = 0.0;                             // across the outline, the longer way
};

struct ImageDetections {
  std::string image;  // as given by the caller (a path, a camera name)
  int width = 0;
  int height = 0;
  std::vector<MarkerDetection> markers;     // labelled: code set
  std::vector<MarkerDetection> unlabelled;  // found and measured, no code
  std::vector<MarkerDetection> rejected;    // coding gross errors, with `why`
  std::vector<TooSmallMarker> too_small;    // seen, too small to read
};

struct Detections {
  std::vector<ImageDetections> images;
};

inline constexpr std::string_view kDetectionsFormat = "rigcal.detections/1";

// JSON text of docs/formats.md. Coordinates are rounded to 1e-4 px.
std::string FormatDetections(const Detections& detections);

// Parses the JSON text; `source` names it in error messages, which read
// "<source>: <key>: <what is wrong>". Outlines are not in the JSON and come
// back empty.
Expected<Detections> ParseDetections(std::string_view text, const std::string& source);

}  // namespace rigcal
