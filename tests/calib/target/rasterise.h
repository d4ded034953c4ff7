// SPDX-License-Identifier: Apache-2.0
#pragma once
// A sheet page as a printer would put it on paper, for the tests that show
// a print is found by the detectors.

#include <algorithm>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/target/sheet.h"

namespace rigcal {

// Rasterises a one-page sheet at `px_per_mm`: white paper, black shapes,
// the small print (OpenCV's Hershey font at the text's height) and the cut
// lines in grey dashes, then a slight blur.
inline cv::Mat Rasterise(const SheetPage& page, double px_per_mm) {
  cv::Mat image(static_cast<int>(page.height_mm * px_per_mm),
                static_cast<int>(page.width_mm * px_per_mm), CV_8UC1, cv::Scalar(255));
  for (const PrintedShape& s : page.shapes) {
    const cv::Scalar colour(s.black ? 0 : 255);
    const Eigen::Vector2d c = s.centre * px_per_mm;
    if (s.type == PrintedShape::Type::kDisk) {
      cv::circle(image, cv::Point(cvRound(c.x()), cvRound(c.y())), cvRound(s.radius * px_per_mm),
                 colour, cv::FILLED);
    } else {
      const Eigen::Vector2d lo = c - s.half_size * px_per_mm, hi = c + s.half_size * px_per_mm;
      cv::rectangle(image, cv::Point(cvRound(lo.x()), cvRound(lo.y())),
                    cv::Point(cvRound(hi.x()) - 1, cvRound(hi.y()) - 1), colour, cv::FILLED);
    }
  }
  for (const SheetText& t : page.texts) {
    const double scale = t.size_mm * px_per_mm / 22.0;  // the simplex font's cap height
    cv::putText(image, t.text,
                cv::Point(cvRound(t.position.x() * px_per_mm), cvRound(t.position.y() * px_per_mm)),
                cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0), std::max(1, cvRound(scale * 1.5)));
  }
  for (const SheetLine& l : page.cut_lines) {
    const Eigen::Vector2d step = (l.to - l.from).normalized();
    for (double at = 0.0; at < (l.to - l.from).norm(); at += 3.5) {
      const Eigen::Vector2d a = (l.from + at * step) * px_per_mm;
      const Eigen::Vector2d b =
          (l.from + std::min(at + 2.0, (l.to - l.from).norm()) * step) * px_per_mm;
      cv::line(image, cv::Point(cvRound(a.x()), cvRound(a.y())),
               cv::Point(cvRound(b.x()), cvRound(b.y())), cv::Scalar(128), 1);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  return image;
}

}  // namespace rigcal
