// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/too_small.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "calib/decode/regions.h"

namespace rigcal {
namespace {

// Mean grey level of `gray` over the pixels of `mask` (CV_8U, same size).
double MeanUnder(const cv::Mat& gray, const cv::Mat& mask) { return cv::mean(gray, mask)[0]; }

}  // namespace

std::vector<TooSmallMarker> FindTooSmallMarkers(const cv::Mat& gray, const ImageDetections& found,
                                                const DecodeOptions& options) {
  std::vector<TooSmallMarker> out;
  if (static_cast<int>(found.markers.size()) >= kTooSmallSearchBelowLabelled) return out;
  if (gray.empty() || gray.type() != CV_8UC1) return out;
  // The detector's local threshold, at full resolution: small markers are
  // lost in its downscaled copy.
  cv::Mat dark = decode::DarkPixels(gray, options);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(dark, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);

  std::vector<Eigen::Vector2d> detected;
  for (const auto* list : {&found.markers, &found.unlabelled, &found.rejected}) {
    for (const MarkerDetection& m : *list) detected.push_back(m.pixel);
  }
  struct Candidate {
    TooSmallMarker marker;
    cv::Rect box;
  };
  std::vector<Candidate> candidates;
  const int margin = 2;
  for (size_t i = 0; i < contours.size(); ++i) {
    if (hierarchy[i][3] >= 0) continue;  // a hole
    const std::vector<cv::Point>& contour = contours[i];
    if (contour.size() < 5) continue;
    const cv::Rect box = cv::boundingRect(contour);
    const double extent = std::max(box.width, box.height);
    if (extent < kSeenMarkerPx || extent >= std::max(kReadableCodedPx, kReadableCommonPx)) continue;
    if (box.x < margin || box.y < margin || box.x + box.width > gray.cols - margin ||
        box.y + box.height > gray.rows - margin)
      continue;
    const double area = cv::contourArea(contour) + 0.5 * static_cast<double>(contour.size());
    const cv::RotatedRect fit = cv::fitEllipse(contour);
    const double major = std::max(fit.size.width, fit.size.height) + 1.0;
    const double minor = std::min(fit.size.width, fit.size.height) + 1.0;
    if (!(minor > 0.25 * major)) continue;
    // A disk fills pi/4 of its ellipse's box; a square seen at any angle
    // fills more of its minimum-area rectangle than a blob of text does.
    const double ellipse_fill = area / (M_PI / 4.0 * major * minor);
    const cv::RotatedRect rect = cv::minAreaRect(contour);
    const double rect_area = (rect.size.width + 1.0) * (rect.size.height + 1.0);
    const double rect_fill = area / rect_area;
    TooSmallMarker m;
    if (ellipse_fill > 0.85 && ellipse_fill < 1.15 && rect_fill < 0.85) {
      m.kind = MarkerKind::kCoded;
      m.size_px = major;
      if (m.size_px >= kReadableCodedPx) continue;
    } else if (rect_fill > 0.85) {
      m.kind = MarkerKind::kCommon;
      m.size_px = std::max(rect.size.width, rect.size.height) + 1.0;
      if (m.size_px >= kReadableCommonPx) continue;
    } else {
      continue;
    }
    m.pixel = {fit.center.x, fit.center.y};
    // Dark on white, as printed: the ring around it clearly brighter.
    const cv::Rect ring_box =
        (box + cv::Size(box.width, box.height)) - cv::Point(box.width / 2, box.height / 2);
    const cv::Rect roi = ring_box & cv::Rect(0, 0, gray.cols, gray.rows);
    cv::Mat inside = cv::Mat::zeros(roi.size(), CV_8U), ring = cv::Mat::zeros(roi.size(), CV_8U);
    cv::drawContours(inside, contours, static_cast<int>(i), cv::Scalar(255), cv::FILLED, cv::LINE_8,
                     hierarchy, 0, -roi.tl());
    cv::dilate(inside, ring, cv::Mat(), cv::Point(-1, -1), std::max(2, box.width / 5));
    ring -= inside;
    cv::Mat eroded;
    cv::erode(inside, eroded, cv::Mat());
    if (cv::countNonZero(eroded) == 0 || cv::countNonZero(ring) == 0) continue;
    const cv::Mat patch = gray(roi);
    if (MeanUnder(patch, ring) - MeanUnder(patch, eroded) < options.min_contrast) continue;
    const bool near_detection = std::any_of(detected.begin(), detected.end(), [&](const auto& p) {
      return (p - m.pixel).norm() < std::max(major, 2.0 * kSeenMarkerPx);
    });
    if (near_detection) continue;
    candidates.push_back({m, box});
  }
  // Coded markers found but left unlabelled or rejected at a size below
  // the readable one: their dots are too small for the code they gave.
  for (const auto* list : {&found.unlabelled, &found.rejected}) {
    for (const MarkerDetection& d : *list) {
      const double size = 2.0 * std::max(d.outline.semi_axis_a, d.outline.semi_axis_b);
      if (d.kind == MarkerKind::kCoded && size >= kSeenMarkerPx && size < kReadableCodedPx)
        out.push_back({d.kind, d.pixel, size});
    }
  }
  // A marker's inner parts (a common marker's cross) are blobs of their own:
  // keep the outermost.
  for (const Candidate& c : candidates) {
    const bool inside_another =
        std::any_of(candidates.begin(), candidates.end(), [&](const auto& o) {
          return &o != &c && o.box.area() > c.box.area() &&
                 o.box.contains(
                     cv::Point(cvRound(c.marker.pixel.x()), cvRound(c.marker.pixel.y())));
        });
    if (!inside_another) out.push_back(c.marker);
  }
  return out;
}

std::string TooSmallWarning(const ImageDetections& detections) {
  if (detections.too_small.empty()) return {};
  std::vector<double> sizes;
  for (const TooSmallMarker& m : detections.too_small) sizes.push_back(m.size_px);
  std::nth_element(sizes.begin(), sizes.begin() + static_cast<std::ptrdiff_t>(sizes.size() / 2),
                   sizes.end());
  char line[256];
  std::snprintf(line, sizeof line,
                "%zu marker%s seen but too small to read: %.0f px across (median); coded markers "
                "are read from %.0f px, common markers from %.0f px",
                sizes.size(), sizes.size() == 1 ? "" : "s", sizes[sizes.size() / 2],
                kReadableCodedPx, kReadableCommonPx);
  return line;
}

}  // namespace rigcal
