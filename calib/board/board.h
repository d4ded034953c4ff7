// SPDX-License-Identifier: Apache-2.0
#pragma once
// Planar chessboard targets (docs/formats.md, "Planar boards"):
// --target chessboard:COLSxROWS:SQUARE_MM, COLS x ROWS inner corners.
//
// Board frame (mm): origin at the first inner corner, X along the corner
// columns, Y along the corner rows, Z = 0 on the board and Z = X x Y pointing
// into the board, away from the cameras (seen from the front, X right and Y
// down when the board is upright). Corner (c, r) lies at
// (c·square, r·square, 0) and is labelled with the external code
// MakeExternalCode(c, r), so the adjustment treats corners like markers.

#include <opencv2/core/mat.hpp>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "calib/observations/observations.h"
#include "util/expected.h"

namespace rigcal {

struct BoardSpec {
  int columns = 0;  // inner corners per row
  int rows = 0;     // inner corners per column
  double square_mm = 0.0;

  Status Validate() const;
};

// "chessboard:9x6:25" -> {9, 6, 25}.
Expected<BoardSpec> ParseBoardSpec(std::string_view text);

std::unordered_map<uint16_t, ControlPoint> BoardControlPoints(const BoardSpec& board);

// Inner corners found by OpenCV (findChessboardCorners, then cornerSubPix),
// labelled in the board frame's handedness. OpenCV's order is ambiguous by a
// half turn (the corner grid is symmetric under it); the order is fixed so
// that the last corner lies below (then right of) the first in the image,
// which makes every upright camera of a rig agree.
// An empty vector when the board is not found in the image.
Expected<std::vector<ImagePoint>> DetectChessboard(const cv::Mat& gray, const BoardSpec& board);

}  // namespace rigcal
