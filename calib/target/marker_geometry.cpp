// SPDX-License-Identifier: Apache-2.0
#include "calib/target/marker_geometry.h"

#include <algorithm>
#include <cmath>

namespace rigcal {
namespace {

PrintedShape Disk(double u, double v, double radius, bool black) {
  PrintedShape s;
  s.type = PrintedShape::Type::kDisk;
  s.centre = {u, v};
  s.radius = radius;
  s.black = black;
  return s;
}

PrintedShape Rect(double half_u, double half_v, bool black) {
  PrintedShape s;
  s.type = PrintedShape::Type::kRect;
  s.half_size = {half_u, half_v};
  s.black = black;
  return s;
}

}  // namespace

bool PrintedShape::Contains(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d d = uv - centre;
  if (type == Type::kDisk) return d.squaredNorm() <= radius * radius;
  return std::abs(d.x()) <= half_size.x() && std::abs(d.y()) <= half_size.y();
}

double PrintedShape::DistanceToOutline(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d d = uv - centre;
  if (type == Type::kDisk) return std::abs(d.norm() - radius);
  const double ex = std::abs(d.x()) - half_size.x();
  const double ey = std::abs(d.y()) - half_size.y();
  if (ex <= 0.0 && ey <= 0.0) return std::min(-ex, -ey);
  return std::hypot(std::max(ex, 0.0), std::max(ey, 0.0));
}

double PrintedMarker::HalfExtent() const {
  double extent = 0.0;
  for (const PrintedShape& s : shapes) {
    const double e = s.type == PrintedShape::Type::kDisk
                         ? std::max(std::abs(s.centre.x()), std::abs(s.centre.y())) + s.radius
                         : std::max(std::abs(s.centre.x()) + s.half_size.x(),
                                    std::abs(s.centre.y()) + s.half_size.y());
    extent = std::max(extent, e);
  }
  return extent;
}

bool PrintedMarker::BlackAt(const Eigen::Vector2d& uv) const {
  for (auto it = shapes.rbegin(); it != shapes.rend(); ++it) {
    if (it->Contains(uv)) return it->black;
  }
  return false;
}

double PrintedMarker::DistanceToNearestOutline(const Eigen::Vector2d& uv) const {
  double best = INFINITY;
  for (const PrintedShape& s : shapes) best = std::min(best, s.DistanceToOutline(uv));
  return best;
}

PrintedMarker CodedMarkerPrint(int internal, double radius_mm) {
  PrintedMarker m;
  const double p = kLatticePitchPerRadius * radius_mm;
  m.shapes.push_back(Disk(0.0, 0.0, radius_mm, true));
  for (const auto& [u, v] : kOrientationDotLattice) {
    m.shapes.push_back(Disk(u * p, v * p, kOrientationDotPerRadius * radius_mm, false));
  }
  for (int q = 0; q < kNumCodeDots; ++q) {
    if (!CodeDotPrinted(internal, q)) continue;
    const auto& [u, v] = kCodeDotLattice[static_cast<size_t>(q)];
    m.shapes.push_back(Disk(u * p, v * p, kCodeDotPerRadius * radius_mm, false));
  }
  return m;
}

PrintedMarker CommonMarkerPrint(double side_mm) {
  PrintedMarker m;
  const double half_bar_length = kCommonBarHalfLengthPerSide * side_mm;
  const double half_bar_width = 0.5 * kCommonBarWidthPerSide * side_mm;
  m.shapes.push_back(Rect(0.5 * side_mm, 0.5 * side_mm, true));
  m.shapes.push_back(Disk(0.0, 0.0, kCommonDiskPerSide * side_mm, false));
  m.shapes.push_back(Rect(half_bar_length, half_bar_width, true));
  m.shapes.push_back(Rect(half_bar_width, half_bar_length, true));
  return m;
}

}  // namespace rigcal
