// SPDX-License-Identifier: Apache-2.0
#include "calib/board/board.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace rigcal {

Status BoardSpec::Validate() const {
  if (columns < 2 || rows < 2) return MakeError("a chessboard needs at least 2x2 inner corners");
  if (columns > 255 || rows > 255)
    return MakeError("a chessboard has at most 255 corners per side");
  if (!(square_mm > 0.0)) return MakeError("the square size must be positive");
  return OkStatus();
}

Expected<BoardSpec> ParseBoardSpec(std::string_view text) {
  const std::string bad = "target '" + std::string(text) +
                          "' is not chessboard:COLSxROWS:SQUARE_MM (e.g. chessboard:9x6:25)";
  constexpr std::string_view prefix = "chessboard:";
  if (text.substr(0, prefix.size()) != prefix) return MakeError(bad);
  const std::string_view rest = text.substr(prefix.size());
  const size_t x = rest.find('x');
  const size_t colon = rest.find(':');
  if (x == std::string_view::npos || colon == std::string_view::npos || colon < x)
    return MakeError(bad);
  BoardSpec spec;
  const auto parse_int = [](std::string_view s, int* v) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
  };
  if (!parse_int(rest.substr(0, x), &spec.columns) ||
      !parse_int(rest.substr(x + 1, colon - x - 1), &spec.rows)) {
    return MakeError(bad);
  }
  const std::string square(rest.substr(colon + 1));
  try {
    size_t used = 0;
    spec.square_mm = std::stod(square, &used);
    if (used != square.size()) return MakeError(bad);
  } catch (const std::exception&) {
    return MakeError(bad);
  }
  if (const Status s = spec.Validate(); !s.ok())
    return MakeError("target '" + std::string(text) + "': " + s.error());
  return spec;
}

std::unordered_map<uint16_t, ControlPoint> BoardControlPoints(const BoardSpec& board) {
  std::unordered_map<uint16_t, ControlPoint> control;
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.columns; ++c) {
      const uint16_t code = MakeExternalCode(c, r);
      control[code] =
          ControlPoint{code, Eigen::Vector3d(c * board.square_mm, r * board.square_mm, 0.0), {}};
    }
  }
  return control;
}

Expected<std::vector<ImagePoint>> DetectChessboard(const cv::Mat& gray, const BoardSpec& board) {
  if (gray.empty() || gray.type() != CV_8UC1)
    return MakeError("chessboard detection needs an 8-bit grey image");
  std::vector<cv::Point2f> corners;
  const cv::Size size(board.columns, board.rows);
  bool found = false;
  try {
    // The classic detector with its fast check first: quick on images
    // without the board, where the classic one alone takes seconds. The
    // fast check also turns away small boards (squares of about 10 px, as a
    // rig's cameras see a board in their overlap) that the detector would
    // find; the sector-based detector (findChessboardCornersSB) finds them,
    // in some 60 ms per 960x540 image.
    found = cv::findChessboardCorners(
        gray, size, corners,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
    const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3);
    if (found) {
      // Its raw corners can sit 4 px off on an oblique board; the 11 x 11
      // window brings them in.
      cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1), criteria);
    } else {
      // Above 1280 px it runs on a copy scaled down to that (some 130 ms
      // in place of 320 ms on an empty 1920x1080 image); squares small
      // enough to need the full resolution pass the fast check there.
      corners.clear();
      const double scale = std::min(1.0, 1280.0 / std::max(gray.cols, gray.rows));
      if (scale < 1.0) {
        cv::Mat small;
        cv::resize(gray, small, cv::Size(), scale, scale, cv::INTER_AREA);
        found = cv::findChessboardCornersSB(small, size, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
        // Pixel centres: (col + 0.5) / scale - 0.5 at full resolution.
        for (cv::Point2f& p : corners) {
          p.x = static_cast<float>((p.x + 0.5) / scale - 0.5);
          p.y = static_cast<float>((p.y + 0.5) / scale - 0.5);
        }
      } else {
        found = cv::findChessboardCornersSB(gray, size, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
      }
      if (found && corners.size() == static_cast<size_t>(board.columns * board.rows)) {
        // Its corners are close already and the squares small: a window
        // inside one square takes them from 0.12 to 0.08 px RMS on the
        // simulator's renders.
        double square_px = std::numeric_limits<double>::infinity();
        for (int r = 0; r < board.rows; ++r) {
          for (int c = 0; c + 1 < board.columns; ++c) {
            const size_t k = static_cast<size_t>(r * board.columns + c);
            square_px =
                std::min(square_px, static_cast<double>(cv::norm(corners[k + 1] - corners[k])));
          }
        }
        const int half = std::clamp(static_cast<int>(0.4 * square_px), 2, 5);
        cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1), criteria);
      }
    }
  } catch (const cv::Exception& e) {
    return MakeError(std::string("chessboard detection failed: ") + e.err + " (in " + e.func + ")");
  }
  std::vector<ImagePoint> points;
  if (!found || corners.size() != static_cast<size_t>(board.columns * board.rows)) return points;
  // Handedness: the board frame of board.h has Z = X x Y pointing away from
  // the viewer, so X (along a row of corners) and Y (down the rows) appear
  // clockwise in the image (as right and down). OpenCV may return a mirrored
  // order; reversing every row mends it.
  const auto at = [&](int c, int r) { return corners[static_cast<size_t>(r * board.columns + c)]; };
  const cv::Point2f dx = at(board.columns - 1, 0) - at(0, 0);
  const cv::Point2f dy = at(0, board.rows - 1) - at(0, 0);
  if (dx.x * dy.y - dx.y * dy.x < 0.0f) {
    for (int r = 0; r < board.rows; ++r) {
      std::reverse(corners.begin() + r * board.columns, corners.begin() + (r + 1) * board.columns);
    }
  }
  const cv::Point2f d = corners.back() - corners.front();
  if (d.y < 0.0f || (d.y == 0.0f && d.x < 0.0f)) std::reverse(corners.begin(), corners.end());
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.columns; ++c) {
      const cv::Point2f& p = corners[static_cast<size_t>(r * board.columns + c)];
      points.push_back({MakeExternalCode(c, r), Eigen::Vector2d(p.x, p.y)});
    }
  }
  return points;
}

}  // namespace rigcal
