// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/detect.h"

#include <array>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "calib/decode/label.h"
#include "calib/decode/markers.h"
#include "calib/decode/regions.h"
#include "calib/decode/too_small.h"

namespace rigcal {

Status DecodeOptions::Validate() const {
  if (downscale != 0 && downscale != 1 && downscale != 2 && downscale != 4) {
    return MakeError("downscale must be 0 (automatic), 1, 2 or 4");
  }
  if (!(threshold_ratio > 0.2 && threshold_ratio < 1.0))
    return MakeError("threshold_ratio must be in (0.2, 1)");
  if (!(threshold_window_fraction > 0.0 && threshold_window_fraction <= 1.0)) {
    return MakeError("threshold_window_fraction must be in (0, 1]");
  }
  if (!(min_marker_px >= 8.0)) return MakeError("min_marker_px must be at least 8");
  if (!(min_contrast > 0.0 && min_contrast < 255.0))
    return MakeError("min_contrast must be in (0, 255)");
  if (!(match_tolerance > 0.0 && match_tolerance <= 0.4))
    return MakeError("match_tolerance must be in (0, 0.4]");
  return OkStatus();
}

namespace {

// DetectMarkers; without a field (nullptr) nothing is labelled.
Expected<ImageDetections> Detect(const cv::Mat& image, const Field* field,
                                 const DecodeOptions& options) {
  if (const Status bad = options.Validate(); !bad.ok()) {
    return MakeError("decode options: " + bad.error());
  }
  if (image.empty()) return MakeError("empty image");
  if (image.dims != 2) return MakeError("not a 2-D image");
  if (image.depth() != CV_8U) {
    return MakeError("unsupported pixel depth (" + std::to_string(8 * image.elemSize1()) +
                     "-bit): the detector takes 8-bit gray images");
  }
  cv::Mat gray;
  try {
    if (image.channels() == 1) {
      gray = image;
    } else if (image.channels() == 3) {
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    } else if (image.channels() == 4) {
      cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
    } else {
      return MakeError("unsupported number of channels (" + std::to_string(image.channels()) + ")");
    }
    ImageDetections out;
    out.width = gray.cols;
    out.height = gray.rows;
    if (gray.cols < 2 * options.min_marker_px || gray.rows < 2 * options.min_marker_px) {
      return out;  // too small to hold a marker
    }
    int downscale = options.downscale;
    if (downscale == 0) downscale = gray.cols >= 1280 && gray.rows >= 720 ? 2 : 1;

    std::vector<decode::MeasuredMarker> found;
    for (const decode::RegionCandidate& c : decode::FindMarkerRegions(gray, options, downscale)) {
      auto m = c.kind == MarkerKind::kCoded ? decode::MeasureCodedMarker(gray, c.ellipse, options)
                                            : decode::MeasureCommonMarker(gray, c.corners, options);
      if (m) found.push_back(std::move(*m));
    }
    ImageDetections result;
    if (field) {
      result = decode::LabelMarkers(found, *field, options, gray.size());
    } else {
      result = std::move(out);
      for (const decode::MeasuredMarker& m : found) {
        result.unlabelled.push_back({m.kind, std::nullopt, m.internal, m.pixel, {}, m.outline});
      }
    }
    result.too_small = FindTooSmallMarkers(gray, result, options);
    return result;
  } catch (const cv::Exception& e) {
    return MakeError("OpenCV: " + e.err + " (in " + e.func + ")");
  }
}

// Colours of the overlay (BGR) and its legend's lines.
const cv::Scalar kLabelledColour(0, 200, 0), kUnlabelledColour(0, 200, 255),
    kRejectedColour(0, 0, 255), kTooSmallColour(224, 64, 224);

// A legend in the top-left corner: what the colours and marks mean, with
// the counts.
void DrawLegend(const ImageDetections& d, cv::Mat* out) {
  const int scale = std::max(1, out->cols / 960);
  const double font = 0.45 * scale;
  const int line = 18 * scale, pad = 6 * scale;
  const std::array<std::pair<cv::Scalar, std::string>, 5> lines = {{
      {kLabelledColour,
       "labelled: " + std::to_string(d.markers.size()) + " (external code #internal)"},
      {kUnlabelledColour, "unlabelled: " + std::to_string(d.unlabelled.size()) + " (? #internal)"},
      {kRejectedColour, "rejected: " + std::to_string(d.rejected.size()) + " (coding error)"},
      {kTooSmallColour,
       "too small to read: " + std::to_string(d.too_small.size()) + " (ring around each)"},
      {cv::Scalar(255, 255, 255), "+ image point; outline as measured"},
  }};
  int width = 0;
  for (const auto& [colour, text] : lines) {
    int baseline = 0;
    width = std::max(width,
                     cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, scale, &baseline).width);
  }
  const cv::Rect box(0, 0, std::min(out->cols, width + 3 * pad + line),
                     std::min(out->rows, static_cast<int>(lines.size()) * line + 2 * pad));
  cv::Mat area = (*out)(box);
  area *= 0.25;  // darkened, the image still faintly visible
  for (size_t i = 0; i < lines.size(); ++i) {
    const int y = pad + static_cast<int>(i) * line;
    cv::rectangle(*out, cv::Rect(pad, y + line / 4, line / 2, line / 2), lines[i].first,
                  cv::FILLED);
    cv::putText(*out, lines[i].second, cv::Point(2 * pad + line / 2, y + (3 * line) / 4),
                cv::FONT_HERSHEY_SIMPLEX, font, lines[i].first, scale, cv::LINE_AA);
  }
}

}  // namespace

Expected<ImageDetections> DetectMarkers(const cv::Mat& image, const Field& field,
                                        const DecodeOptions& options) {
  return Detect(image, &field, options);
}

Expected<ImageDetections> DetectMarkersWithoutField(const cv::Mat& image,
                                                    const DecodeOptions& options) {
  return Detect(image, nullptr, options);
}

cv::Mat DrawDetections(const cv::Mat& gray, const ImageDetections& detections, bool legend) {
  cv::Mat out;
  if (gray.channels() == 1) {
    cv::cvtColor(gray, out, cv::COLOR_GRAY2BGR);
  } else {
    out = gray.clone();
  }
  auto draw = [&](const MarkerDetection& m, const cv::Scalar& colour) {
    const int thickness = std::max(1, out.cols / 960);
    if (m.kind == MarkerKind::kCoded) {
      const MarkerOutline& o = m.outline;
      cv::ellipse(out,
                  cv::RotatedRect(cv::Point2f(static_cast<float>(o.ellipse_centre.x()),
                                              static_cast<float>(o.ellipse_centre.y())),
                                  cv::Size2f(static_cast<float>(2 * o.semi_axis_a),
                                             static_cast<float>(2 * o.semi_axis_b)),
                                  static_cast<float>(o.angle_rad * 180.0 / M_PI)),
                  colour, thickness, cv::LINE_AA);
    } else {
      std::vector<cv::Point> poly;
      for (const auto& c : m.outline.corners) poly.emplace_back(cvRound(c.x()), cvRound(c.y()));
      cv::polylines(out, poly, true, colour, thickness, cv::LINE_AA);
    }
    const cv::Point centre(cvRound(m.pixel.x()), cvRound(m.pixel.y()));
    cv::drawMarker(out, centre, colour, cv::MARKER_CROSS, 8, thickness);
    std::string text = m.code ? FormatExternalCode(*m.code) : std::string("?");
    if (m.kind == MarkerKind::kCoded) text += " #" + std::to_string(m.internal);
    cv::putText(out, text, centre + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4 * thickness,
                colour, thickness, cv::LINE_AA);
  };
  for (const auto& m : detections.markers) draw(m, kLabelledColour);
  for (const auto& m : detections.unlabelled) draw(m, kUnlabelledColour);
  for (const auto& m : detections.rejected) draw(m, kRejectedColour);
  // Seen but too small to read: a ring around each, the field page's magenta.
  for (const TooSmallMarker& m : detections.too_small) {
    const cv::Point centre(cvRound(m.pixel.x()), cvRound(m.pixel.y()));
    cv::circle(out, centre, std::max(3, cvRound(0.5 * m.size_px) + 2), kTooSmallColour,
               std::max(1, out.cols / 960), cv::LINE_AA);
  }
  if (legend) DrawLegend(detections, &out);
  return out;
}

}  // namespace rigcal
