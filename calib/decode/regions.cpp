// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/regions.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace rigcal::decode {
namespace {

// Full-resolution pixel of a downscaled pixel centre (INTER_AREA averaging
// `f` x `f` blocks).
Eigen::Vector2d FullRes(double x, double y, int f) {
  const double offset = 0.5 * (f - 1);
  return {f * x + offset, f * y + offset};
}

double PolygonArea(const std::vector<cv::Point>& poly) {
  double area = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const cv::Point& p = poly[i];
    const cv::Point& q = poly[(i + 1) % poly.size()];
    area += static_cast<double>(p.x) * q.y - static_cast<double>(q.x) * p.y;
  }
  return 0.5 * area;
}

// RMS of the normalised radial deviation of the contour from its fitted
// ellipse: a few percent for a disk's outline, ~0.08 for a square's.
double EllipseMisfit(const std::vector<cv::Point>& contour, const Ellipse& e) {
  double sum = 0.0;
  for (const cv::Point& p : contour) {
    const double r = e.Normalise(Eigen::Vector2d(p.x, p.y)).norm();
    sum += (r - 1.0) * (r - 1.0);
  }
  return std::sqrt(sum / static_cast<double>(contour.size()));
}

// Corners of a quadrilateral outline: straight lines fitted to the middle of
// each side (the blurred corners themselves are rounded), intersected.
bool RefineQuadCorners(const std::vector<cv::Point>& contour, const std::vector<cv::Point>& approx,
                       std::array<Eigen::Vector2d, 4>* corners) {
  std::array<size_t, 4> index{};
  for (size_t k = 0; k < 4; ++k) {
    const auto it = std::find(contour.begin(), contour.end(), approx[k]);
    if (it == contour.end()) return false;
    index[k] = static_cast<size_t>(it - contour.begin());
  }
  const size_t n = contour.size();
  std::array<Line2, 4> sides;
  for (size_t k = 0; k < 4; ++k) {
    const size_t begin = index[k];
    const size_t length = (index[(k + 1) % 4] + n - begin) % n;
    if (length < 4) return false;
    std::vector<Eigen::Vector2d> pts;
    for (size_t i = length / 5; i <= length - length / 5; ++i) {
      const cv::Point& p = contour[(begin + i) % n];
      pts.emplace_back(p.x, p.y);
    }
    const auto line = FitLine(pts);
    if (!line) return false;
    sides[k] = *line;
  }
  for (size_t k = 0; k < 4; ++k) {
    const auto corner = Intersect(sides[(k + 3) % 4], sides[k]);
    if (!corner) return false;
    (*corners)[k] = *corner;
  }
  return true;
}

}  // namespace

cv::Mat DarkPixels(const cv::Mat& gray, const DecodeOptions& options) {
  const int window = std::max(
      15, static_cast<int>(options.threshold_window_fraction * std::min(gray.cols, gray.rows)) | 1);
  cv::Mat mean;
  cv::blur(gray, mean, cv::Size(window, window), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::Mat threshold;
  mean.convertTo(threshold, CV_8U, options.threshold_ratio);
  cv::Mat dark;
  cv::compare(gray, threshold, dark, cv::CMP_LT);
  return dark;
}

std::vector<RegionCandidate> FindMarkerRegions(const cv::Mat& gray, const DecodeOptions& options,
                                               int downscale) {
  cv::Mat small;
  if (downscale > 1) {
    cv::resize(gray, small, cv::Size(gray.cols / downscale, gray.rows / downscale), 0, 0,
               cv::INTER_AREA);
  } else {
    small = gray;
  }
  cv::Mat dark = DarkPixels(small, options);

  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(dark, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);

  const double min_side = options.min_marker_px / downscale;
  const double min_area = 0.6 * min_side * min_side;
  const int margin = 2;
  std::vector<RegionCandidate> out;
  for (size_t i = 0; i < contours.size(); ++i) {
    if (hierarchy[i][3] >= 0) continue;  // a hole, not an outer boundary
    const int first_hole = hierarchy[i][2];
    if (first_hole < 0) continue;  // every marker has white inside
    const std::vector<cv::Point>& contour = contours[i];
    if (contour.size() < 12) continue;
    const cv::Rect box = cv::boundingRect(contour);
    if (box.x < margin || box.y < margin || box.x + box.width > small.cols - margin ||
        box.y + box.height > small.rows - margin) {
      continue;  // cut by (or touching) the image border
    }
    const double area = std::abs(PolygonArea(contour));
    if (area < min_area) continue;
    double largest_hole = 0.0;
    for (int h = first_hole; h >= 0; h = hierarchy[static_cast<size_t>(h)][0]) {
      largest_hole =
          std::max(largest_hole, std::abs(PolygonArea(contours[static_cast<size_t>(h)])));
    }
    const double hole_ratio = largest_hole / area;

    std::vector<Eigen::Vector2d> pts;
    pts.reserve(contour.size());
    for (const cv::Point& p : contour) pts.emplace_back(p.x, p.y);
    const auto ellipse = FitEllipse(pts);
    if (ellipse && ellipse->b > 0.25 * ellipse->a && hole_ratio < 0.12 &&
        EllipseMisfit(contour, *ellipse) < 0.04) {
      RegionCandidate c;
      c.kind = MarkerKind::kCoded;
      c.ellipse = *ellipse;
      c.ellipse.centre = FullRes(ellipse->centre.x(), ellipse->centre.y(), downscale);
      // The contour runs through the boundary pixels' centres, half a pixel
      // inside the edge.
      c.ellipse.a = (ellipse->a + 0.5) * downscale;
      c.ellipse.b = (ellipse->b + 0.5) * downscale;
      out.push_back(c);
      continue;
    }
    if (hole_ratio < 0.1 || hole_ratio > 0.5) continue;
    std::vector<cv::Point> approx;
    cv::approxPolyDP(contour, approx, 0.05 * cv::arcLength(contour, true), true);
    if (approx.size() != 4 || !cv::isContourConvex(approx)) continue;
    std::array<Eigen::Vector2d, 4> corners;
    if (!RefineQuadCorners(contour, approx, &corners)) continue;
    RegionCandidate c;
    c.kind = MarkerKind::kCommon;
    // Positive orientation in (col, row), the printed frame's order.
    double signed_area = 0.0;
    for (size_t k = 0; k < 4; ++k) {
      const Eigen::Vector2d& p = corners[k];
      const Eigen::Vector2d& q = corners[(k + 1) % 4];
      signed_area += p.x() * q.y() - q.x() * p.y();
    }
    if (signed_area < 0.0) std::swap(corners[1], corners[3]);
    // Corners move out by half a (downscaled) pixel along both diagonals.
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const auto& p : corners) centre += p / 4.0;
    for (size_t k = 0; k < 4; ++k) {
      const Eigen::Vector2d d = corners[k] - centre;
      const Eigen::Vector2d p = corners[k] + 0.7 * d.normalized();
      c.corners[k] = FullRes(p.x(), p.y(), downscale);
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace rigcal::decode
