// SPDX-License-Identifier: Apache-2.0
#pragma once
// Small plane-geometry tools of the detector: bilinear sampling, homographies
// and conics in pixel coordinates (col, row).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <span>

namespace rigcal::decode {

// Bilinear value of a CV_8UC1 image at (col, row); false outside the area
// where all four neighbours exist.
inline bool SampleBilinear(const cv::Mat& img, double x, double y, double* value) {
  if (!(x >= 0.0 && y >= 0.0 && x < img.cols - 1 && y < img.rows - 1)) return false;
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const double fx = x - x0;
  const double fy = y - y0;
  const uchar* p = img.ptr<uchar>(y0) + x0;
  const size_t step = img.step;
  const double top = p[0] + fx * (p[1] - p[0]);
  const double bottom = p[step] + fx * (p[step + 1] - p[step]);
  *value = top + fy * (bottom - top);
  return true;
}

inline Eigen::Vector2d Apply(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

// Homography mapping `from[i]` to `to[i]` (at least 4 points, least squares
// over more; coordinates normalised first). nullopt when degenerate.
std::optional<Eigen::Matrix3d> FitHomography(std::span<const Eigen::Vector2d> from,
                                             std::span<const Eigen::Vector2d> to);

// Centre of the image, under `h`, of the circle of radius `radius` about the
// origin of the plane. Differs from h(0, 0) under perspective.
std::optional<Eigen::Vector2d> ProjectedCircleCentre(const Eigen::Matrix3d& h, double radius);

struct Ellipse {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double a = 0.0;      // semi-axis along `angle`
  double b = 0.0;      // the other semi-axis
  double angle = 0.0;  // radians, from +col towards +row
  Eigen::Vector2d PointAt(double t) const;
  Eigen::Vector2d NormalAt(double t) const;  // unit, outward
  // Frame in which the ellipse is the unit circle (rotation then scaling).
  Eigen::Vector2d Normalise(const Eigen::Vector2d& p) const;
};

// Algebraic conic fit (normalised coordinates); nullopt unless an ellipse.
std::optional<Ellipse> FitEllipse(std::span<const Eigen::Vector2d> points);

// Total-least-squares line: point on it and unit direction.
struct Line2 {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();
  double Distance(const Eigen::Vector2d& p) const;
};
std::optional<Line2> FitLine(std::span<const Eigen::Vector2d> points);
std::optional<Eigen::Vector2d> Intersect(const Line2& l1, const Line2& l2);

}  // namespace rigcal::decode
