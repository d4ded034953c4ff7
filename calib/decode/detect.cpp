#include "calib/decode/detect.h"

#include <opencv2/imgproc.hpp>

#include "calib/decode/label.h"
#include "calib/decode/markers.h"
#include "calib/decode/regions.h"
#include "calib/decode/too_small.h"

namespace rigcal {

std::string DecodeOptions::Validate() const {
  if (downscale != 0 && downscale != 1 && downscale != 2 && downscale != 4) {
    return "downscale must be 0 (automatic), 1, 2 or 4";
  }
  if (!(threshold_ratio > 0.2 && threshold_ratio < 1.0))
    return "threshold_ratio must be in (0.2, 1)";
  if (!(threshold_window_fraction > 0.0 && threshold_window_fraction <= 1.0)) {
    return "threshold_window_fraction must be in (0, 1]";
  }
  if (!(min_marker_px >= 8.0)) return "min_marker_px must be at least 8";
  if (!(min_contrast > 0.0 && min_contrast < 255.0)) return "min_contrast must be in (0, 255)";
  if (!(match_tolerance > 0.0 && match_tolerance <= 0.4))
    return "match_tolerance must be in (0, 0.4]";
  return {};
}

Expected<ImageDetections> DetectMarkers(const cv::Mat& image, const Field& field,
                                        const DecodeOptions& options) {
  if (const std::string bad = options.Validate(); !bad.empty()) {
    return MakeError("decode options: " + bad);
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
    ImageDetections labelled = decode::LabelMarkers(found, field, options, gray.size());
    labelled.too_small = FindTooSmallMarkers(gray, labelled, options);
    return labelled;
  } catch (const cv::Exception& e) {
    return MakeError("OpenCV: " + e.err + " (in " + e.func + ")");
  }
}

cv::Mat DrawDetections(const cv::Mat& gray, const ImageDetections& detections) {
  cv::Mat out;
  if (gray.channels() == 1) {
    cv::cvtColor(gray, out, cv::COLOR_GRAY2BGR);
  } else {
    out = gray.clone();
  }
  const cv::Scalar labelled(0, 200, 0), unlabelled(0, 200, 255), rejected(0, 0, 255);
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
  for (const auto& m : detections.markers) draw(m, labelled);
  for (const auto& m : detections.unlabelled) draw(m, unlabelled);
  for (const auto& m : detections.rejected) draw(m, rejected);
  // Seen but too small to read: a ring around each, the field page's magenta.
  const cv::Scalar too_small(224, 64, 224);
  for (const TooSmallMarker& m : detections.too_small) {
    const cv::Point centre(cvRound(m.pixel.x()), cvRound(m.pixel.y()));
    cv::circle(out, centre, std::max(3, cvRound(0.5 * m.size_px) + 2), too_small,
               std::max(1, out.cols / 960), cv::LINE_AA);
  }
  return out;
}

}  // namespace rigcal
